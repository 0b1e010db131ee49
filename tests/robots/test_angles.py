"""Tests of robots.angles: Pinocchio (q, v, a) against plain joint angles and world rates."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from robots.angles import (
    a_from_angle_accelerations,
    angle_accelerations_from_a,
    angle_rates_from_v,
    angles_from_q,
    q_from_angles,
    v_from_angle_rates,
)
from robots.errors import InvalidParameter, UnsupportedJoint
from robots.model import BASE_FRAME, build_arm_model, build_robot_model

ROBOT = build_robot_model(geometry=False)
MODEL = ROBOT.model
ARM = build_arm_model(geometry=False).model

_angles = arrays(np.float64, MODEL.nv, elements=st.floats(-np.pi + 1e-9, np.pi))


@settings(max_examples=200, deadline=None)
@given(_angles)
def test_angles_round_trip_through_q(angles):
    """q_from_angles then angles_from_q returns angles in (-π, π] unchanged (to 1e-12)."""
    back = angles_from_q(MODEL, q_from_angles(MODEL, angles))
    np.testing.assert_allclose(back, angles, atol=1e-12)


def test_q_round_trips_through_angles():
    """angles_from_q then q_from_angles returns a normalised Pinocchio configuration."""
    pin.seed(3)
    lower = np.maximum(MODEL.lowerPositionLimit, -5.0)
    upper = np.minimum(MODEL.upperPositionLimit, 5.0)
    for _ in range(50):
        q = pin.randomConfiguration(MODEL, lower, upper)
        np.testing.assert_allclose(q_from_angles(MODEL, angles_from_q(MODEL, q)), q, atol=1e-12)


def test_q_places_the_base_and_joints_as_the_angles_say():
    """The base frame sits at (x, y) with heading ψ; continuous joints get (cos θ, sin θ)."""
    angles = np.array([1.2, -0.3, 2.5, 0.4, 3.0, 1.0, -2.0, 2.0, 3.1])
    q = q_from_angles(MODEL, angles)
    data = MODEL.createData()
    pin.framesForwardKinematics(MODEL, data, q)
    base = data.oMf[ROBOT.frame_id(BASE_FRAME)]
    np.testing.assert_allclose(base.translation, [1.2, -0.3, 0.0], atol=1e-15)
    np.testing.assert_allclose(base.rotation, pin.utils.rotate("z", 2.5), atol=1e-15)
    np.testing.assert_allclose(q[4:6], [np.cos(0.4), np.sin(0.4)], atol=1e-15)
    assert q[6] == 3.0  # joint 2 is a bounded revolute: one coordinate


def test_arm_alone_angles_are_the_six_joint_angles():
    """For the arm alone the plain vector is θ1..θ6 and round-trips."""
    angles = np.array([0.4, 3.0, 1.0, -2.0, 2.0, 3.1])
    assert q_from_angles(ARM, angles).shape == (9,)
    np.testing.assert_allclose(angles_from_q(ARM, q_from_angles(ARM, angles)), angles, atol=1e-15)


def _trajectory(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A smooth trajectory of plain coordinates with its exact first and second derivatives."""
    w = np.linspace(0.7, 1.9, MODEL.nv)
    phase = np.linspace(0.0, 2.0, MODEL.nv)
    t = np.atleast_1d(t)[:, None]
    x = np.sin(w * t + phase) + 0.3 * w * t
    dx = w * np.cos(w * t + phase) + 0.3 * w
    ddx = -w * w * np.sin(w * t + phase)
    return x, dx, ddx


def test_velocity_conversion_matches_pinocchio_finite_differences():
    """v_from_angle_rates equals pin.difference(q(t-h), q(t+h)) / 2h along a smooth path.

    Central differences have error O(h²) (≈ 1e-10 for h = 1e-5 and unit-size derivatives),
    above rounding (eps/h ≈ 1e-11): tolerance 1e-8.
    """
    h = 1e-5
    times = np.linspace(0.0, 3.0, 20)
    x, dx, _ = _trajectory(times)
    v = v_from_angle_rates(MODEL, x, dx)
    for k, t in enumerate(times):
        q_minus = q_from_angles(MODEL, _trajectory(np.array([t - h]))[0][0])
        q_plus = q_from_angles(MODEL, _trajectory(np.array([t + h]))[0][0])
        fd = pin.difference(MODEL, q_minus, q_plus) / (2 * h)
        np.testing.assert_allclose(v[k], fd, atol=1e-8)
    np.testing.assert_allclose(
        angle_rates_from_v(MODEL, q_from_angles(MODEL, x), v), dx, atol=1e-12
    )


def test_acceleration_conversion_matches_finite_differences_of_v():
    """a_from_angle_accelerations equals (v(t+h) - v(t-h)) / 2h of the converted velocity."""
    h = 1e-5
    times = np.linspace(0.0, 3.0, 20)
    x, dx, ddx = _trajectory(times)
    a = a_from_angle_accelerations(MODEL, x, dx, ddx)
    xm, dxm, _ = _trajectory(times - h)
    xp, dxp, _ = _trajectory(times + h)
    fd = (v_from_angle_rates(MODEL, xp, dxp) - v_from_angle_rates(MODEL, xm, dxm)) / (2 * h)
    np.testing.assert_allclose(a, fd, atol=1e-8)
    q = q_from_angles(MODEL, x)
    v = v_from_angle_rates(MODEL, x, dx)
    np.testing.assert_allclose(angle_accelerations_from_a(MODEL, q, v, a), ddx, atol=1e-12)


def test_base_velocity_is_expressed_in_the_base_frame():
    """A base heading +90° moving along world +x has Pinocchio v = (0, -speed, 0)."""
    angles = np.zeros(MODEL.nv)
    angles[2] = 0.5 * np.pi
    rates = np.zeros(MODEL.nv)
    rates[0] = 2.0
    v = v_from_angle_rates(MODEL, angles, rates)
    np.testing.assert_allclose(v[:3], [0.0, -2.0, 0.0], atol=1e-15)


def test_single_vectors_and_batches_agree():
    """A batch (N, n) gives row by row what single vectors give."""
    x, dx, _ = _trajectory(np.linspace(0, 1, 5))
    batch = q_from_angles(MODEL, x)
    assert batch.shape == (5, MODEL.nq)
    for k in range(5):
        np.testing.assert_array_equal(batch[k], q_from_angles(MODEL, x[k]))
        assert q_from_angles(MODEL, x[k]).shape == (MODEL.nq,)


@pytest.mark.parametrize("bad", [np.zeros(8), np.zeros((2, 10)), np.full(9, np.nan)])
def test_bad_shapes_and_values_raise_invalid_parameter(bad):
    """Arrays of the wrong length or with NaN raise InvalidParameter stating the expected shape."""
    with pytest.raises(
        InvalidParameter, match=r"expected (shape \(9,\) or \(N, 9\)|finite values)"
    ):
        q_from_angles(MODEL, bad)


def test_unsupported_joint_is_named():
    """A model with a spherical joint raises UnsupportedJoint naming the joint and its type."""
    model = pin.Model()
    model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    with pytest.raises(UnsupportedJoint, match="'ball' has unsupported type JointModelSpherical"):
        angles_from_q(model, pin.neutral(model))
