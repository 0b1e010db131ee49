"""Tests of robots.trajectory: validation and interpolation of the executed time series."""

from __future__ import annotations

import numpy as np
import pytest

from robots.errors import InvalidParameter
from robots.trajectory import ReleaseState, Trajectory

RELEASE = ReleaseState(x_m=3.3, y_m=0.0, speed_m_s=1.0, heading_rad=0.0)


def _quadratic_trajectory(n: int = 6) -> tuple[Trajectory, np.ndarray, np.ndarray]:
    """A trajectory whose every coordinate is p0 + v0 t + a t^2 / 2, sampled at uneven times."""
    t = np.cumsum(np.r_[0.0, np.linspace(0.1, 0.4, n - 1)])
    p0, v0, a = np.arange(9.0) * 0.1, np.linspace(-1, 1, 9), np.linspace(0.5, -0.5, 9)
    p = p0 + np.outer(t, v0) + 0.5 * np.outer(t * t, a)
    v = v0 + np.outer(t, a)
    traj = Trajectory(
        t=t,
        base_pose=p[:, :3],
        arm_q=p[:, 3:],
        stone_xy=p[:3, :2],
        release_time_s=t[2],
        release=RELEASE,
        base_velocity=v[:, :3],
        arm_dq=v[:, 3:],
    )
    return traj, (p0, v0, a), t


def test_hermite_sampling_is_exact_for_constant_acceleration():
    """Cubic Hermite sampling reproduces a constant-acceleration motion to rounding (1e-12)."""
    traj, (p0, v0, a), t = _quadratic_trajectory()
    tq = np.linspace(t[0], t[-1], 997)
    s = traj.sample(tq)
    p = p0 + np.outer(tq, v0) + 0.5 * np.outer(tq * tq, a)
    v = v0 + np.outer(tq, a)
    np.testing.assert_allclose(np.hstack([s.base_pose, s.arm_q]), p, atol=1e-12)
    np.testing.assert_allclose(np.hstack([s.base_velocity, s.arm_dq]), v, atol=1e-12)


def test_sampling_at_knots_returns_knots():
    """Sampling at the sample times returns the stored samples (both interpolation kinds)."""
    traj, _, t = _quadratic_trajectory()
    linear = Trajectory(
        t=traj.t,
        base_pose=traj.base_pose,
        arm_q=traj.arm_q,
        stone_xy=traj.stone_xy,
        release_time_s=traj.release_time_s,
        release=RELEASE,
    )
    for tr in (traj, linear):
        s = tr.sample(t)
        np.testing.assert_allclose(s.base_pose, tr.base_pose, atol=1e-12)
        np.testing.assert_allclose(s.arm_q, tr.arm_q, atol=1e-12)


def test_linear_sampling_midpoint_and_slope():
    """Without velocities a midpoint is the mean of its neighbours and the rate is their slope."""
    traj, _, t = _quadratic_trajectory()
    linear = Trajectory(
        t=t,
        base_pose=traj.base_pose,
        arm_q=traj.arm_q,
        stone_xy=traj.stone_xy,
        release_time_s=t[2],
        release=RELEASE,
    )
    s = linear.sample(0.5 * (t[1] + t[2]))
    np.testing.assert_allclose(s.arm_q[0], 0.5 * (traj.arm_q[1] + traj.arm_q[2]), atol=1e-12)
    slope = (traj.arm_q[2] - traj.arm_q[1]) / (t[2] - t[1])
    np.testing.assert_allclose(s.arm_dq[0], slope, atol=1e-12)


def test_stone_xy_at_release_and_beyond():
    """The held stone is sampleable up to the release and not after it."""
    traj, _, t = _quadratic_trajectory()
    np.testing.assert_allclose(traj.stone_xy_at(t[2])[0], traj.stone_xy[2], atol=1e-12)
    assert traj.release_index == 2
    with pytest.raises(InvalidParameter, match="held"):
        traj.stone_xy_at(t[3])


@pytest.mark.parametrize(
    "change, message",
    [
        (dict(t=[0.0, 0.2, 0.1, 0.3, 0.4, 0.5]), "strictly increasing"),
        (dict(base_pose=np.zeros((6, 2))), r"shape \(6, 3\)"),
        (dict(arm_q=np.full((6, 6), np.nan)), "finite"),
        (dict(release_time_s=0.05), "last stone sample"),
        (dict(stone_xy=np.zeros((7, 2))), "between 1 and 6"),
        (dict(base_pose=np.c_[np.zeros((6, 2)), [0, 0, 4, 4, 4, 4]]), "unwrapped"),
        (dict(arm_dq=None), "both velocities or neither"),
    ],
)
def test_invalid_inputs_are_rejected_with_reason(change, message):
    """Each malformed field raises InvalidParameter naming what was expected."""
    traj, _, _ = _quadratic_trajectory()
    fields = dict(
        t=traj.t,
        base_pose=traj.base_pose,
        arm_q=traj.arm_q,
        stone_xy=traj.stone_xy,
        release_time_s=traj.release_time_s,
        release=RELEASE,
        base_velocity=traj.base_velocity,
        arm_dq=traj.arm_dq,
    )
    fields.update(change)
    with pytest.raises(InvalidParameter, match=message):
        Trajectory(**fields)


def test_query_outside_time_range_is_rejected():
    """Sampling before the first or after the last sample raises instead of extrapolating."""
    traj, _, t = _quadratic_trajectory()
    with pytest.raises(InvalidParameter, match="finite times in"):
        traj.sample(t[-1] + 1e-3)
