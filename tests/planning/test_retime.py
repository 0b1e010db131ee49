"""Tests of planning.retime: TOPPRA retiming of arm paths, checked on a dense re-sample."""

from __future__ import annotations

import pathlib

import numpy as np
import pinocchio as pin
import pytest

from planning.retime import RATIO_TOL, JointLimits, retime_path
from robots.errors import InvalidParameter, RetimingFailed

_URDF = next(
    pathlib.Path(pin.__file__)
    .parents[4]
    .glob("**/example-robot-data/robots/kinova_description/robots/kinova.urdf")
)


@pytest.fixture(scope="module")
def arm():
    model = pin.buildModelFromUrdf(str(_URDF))
    return model, model.createData()


GRASP = np.array([0.0, 2.9, 1.3, -2.07, 1.4, 0.0])
RETRACT = np.array([0.3, 3.6, 2.2, -1.5, 2.0, 1.0])


def _dense_check(model, data, seg, limits, n=4000):
    """Recompute every ratio independently from the segment's own evaluation."""
    t = np.linspace(0.0, seg.duration_s, n)
    q, dq, ddq = seg.evaluate(t)
    tau = []
    for a, v, w in zip(q, dq, ddq, strict=True):
        qp = np.r_[
            np.cos(a[0]),
            np.sin(a[0]),
            a[1],
            a[2],
            np.cos(a[3]),
            np.sin(a[3]),
            a[4],
            np.cos(a[5]),
            np.sin(a[5]),
        ]
        tau.append(pin.rnea(model, data, qp, v, w))
    return (
        np.max(np.abs(dq) / limits.velocity),
        np.max(np.abs(ddq) / limits.acceleration),
        np.max(np.abs(np.array(tau)) / limits.torque),
        q,
    )


def test_retimed_segment_respects_limits_densely(arm):
    """A three-waypoint retract path stays within velocity, acceleration and torque limits on a
    4000-sample re-sample (40x the grid), to 1 + RATIO_TOL, and the ends are at rest."""
    model, data = arm
    limits = JointLimits.from_model(model, 2.0)
    w = np.array([GRASP, 0.5 * (GRASP + RETRACT) + 0.1, RETRACT])
    seg = retime_path(w, model, data, limits, n_grid=100)
    v, a, tau, q = _dense_check(model, data, seg, limits)
    assert max(v, a, tau) <= 1.0 + RATIO_TOL
    assert max(seg.ratios) <= 1.0 + RATIO_TOL
    assert max(v, a) > 0.9  # time-optimal: some limit is nearly reached, not a slow crawl
    np.testing.assert_allclose(q[0], GRASP, atol=1e-9)
    np.testing.assert_allclose(q[-1], RETRACT, atol=1e-9)
    np.testing.assert_allclose(seg.dq[[0, -1]], 0.0, atol=1e-9)


def test_torque_limit_binds_when_kinematic_limits_are_loose(arm):
    """With velocity and acceleration limits of 10 rad/s and 100 rad/s^2, torque limits of 0.3x
    the URDF bind: the dense torque ratio is within 1 + RATIO_TOL yet above 0.9, and the motion
    is slower than with the torque limits raised 100-fold."""
    model, data = arm
    w = np.array([GRASP, RETRACT])
    tight = JointLimits(np.full(6, 10.0), np.full(6, 100.0), 0.3 * model.effortLimit)
    loose = JointLimits(np.full(6, 10.0), np.full(6, 100.0), 30.0 * model.effortLimit)
    slow = retime_path(w, model, data, tight, n_grid=60)
    fast = retime_path(w, model, data, loose, n_grid=60)
    _, _, tau, _ = _dense_check(model, data, slow, tight)
    assert 0.9 < tau <= 1.0 + RATIO_TOL
    assert slow.duration_s > fast.duration_s


def test_infeasible_torque_raises_retiming_failed(arm):
    """Torque limits below the static gravity load admit no motion: RetimingFailed, not None."""
    model, data = arm
    limits = JointLimits(model.velocityLimit, np.full(6, 2.0), np.full(6, 0.01))
    with pytest.raises(RetimingFailed, match="no admissible parameterisation"):
        retime_path(np.array([GRASP, RETRACT]), model, data, limits, n_grid=30)


def test_path_outside_position_limits_raises(arm):
    """A waypoint beyond joint 2's lower limit (0.82 rad) is reported, not retimed."""
    model, data = arm
    bad = GRASP.copy()
    bad[1] = 0.5
    with pytest.raises(RetimingFailed, match="position limits"):
        retime_path(np.array([GRASP, bad]), model, data, JointLimits.from_model(model, 2.0))


def test_bad_waypoints_rejected(arm):
    """Repeated waypoints and wrong widths raise InvalidParameter."""
    model, data = arm
    limits = JointLimits.from_model(model, 2.0)
    with pytest.raises(InvalidParameter, match="distinct"):
        retime_path(np.array([GRASP, GRASP]), model, data, limits)
    with pytest.raises(InvalidParameter, match=r"\(W >= 2, 6\)"):
        retime_path(np.zeros((3, 5)), model, data, limits)
