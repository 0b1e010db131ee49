"""The time series a robot executes: base pose, arm joint angles and the held stone.

A :class:`Trajectory` is what the planner hands to an executor (the Drake validation in ``sim``,
a viewer, a real robot): samples at strictly increasing times ``t`` [s] of

* the base pose (x [m], y [m], heading [rad]) in the sheet frame S, the heading unwrapped
  (continuous, no 2 pi jumps);
* the arm joint angles [rad], one plain angle per joint (continuous joints too);
* optionally their time derivatives (base: dx/dt, dy/dt [m/s], d heading/dt [rad/s], all in S;
  arm: [rad/s]);
* the held stone's centre (x, y) [m] at the first M samples, up to and including the release,
  and the planned release state of the stone.

Between samples :meth:`Trajectory.sample` interpolates: piecewise-linearly without velocities, by
cubic Hermite segments when velocities are given. A cubic Hermite segment reproduces exactly any
motion that is quadratic in time over the segment (constant acceleration), which is how the
planner's knots are joined.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from robots._validate import finite, non_negative
from robots.errors import InvalidParameter

__all__ = ["ReleaseState", "Trajectory", "TrajectorySample"]

_TIME_TOL_S = 1e-9
"""Tolerance in [s] when matching the release time to a sample time and bounding queries."""


@dataclass(frozen=True)
class ReleaseState:
    """The stone's planned state at the release, in the sheet frame S.

    Attributes:
        x_m, y_m: Stone centre at the release in [m].
        speed_m_s: Stone speed at the release in [m/s], >= 0.
        heading_rad: Direction of the stone's velocity in [rad], from +x, counter-clockwise.
    """

    x_m: float
    y_m: float
    speed_m_s: float
    heading_rad: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "x_m", finite("x_m", self.x_m))
        object.__setattr__(self, "y_m", finite("y_m", self.y_m))
        object.__setattr__(self, "speed_m_s", non_negative("speed_m_s", self.speed_m_s))
        object.__setattr__(self, "heading_rad", finite("heading_rad", self.heading_rad))


class TrajectorySample(NamedTuple):
    """A trajectory evaluated at K query times (a leading axis of length K on every array).

    Attributes:
        t: Query times in [s], shape (K,).
        base_pose: Base (x [m], y [m], heading [rad]) in S, shape (K, 3).
        arm_q: Arm joint angles in [rad], shape (K, n).
        base_velocity: d/dt of ``base_pose`` ([m/s], [m/s], [rad/s]), shape (K, 3).
        arm_dq: Arm joint velocities in [rad/s], shape (K, n).
    """

    t: np.ndarray
    base_pose: np.ndarray
    arm_q: np.ndarray
    base_velocity: np.ndarray
    arm_dq: np.ndarray


def _array(name: str, value, ncols: int | None, nrows: int | None = None) -> np.ndarray:
    try:
        kind = np.asarray(value).dtype.kind
        if kind in "cSUV":  # complex, text, structured: float() would convert or truncate them
            raise TypeError(f"dtype kind {kind!r}")
        a = np.array(value, dtype=float)
    except (TypeError, ValueError) as e:
        raise InvalidParameter(name, type(value).__name__, "an array of real numbers") from e
    if ncols is None:
        ok = a.ndim == 1 and (nrows is None or a.shape[0] == nrows)
        expected = f"shape ({nrows if nrows is not None else 'N'},)"
    else:
        ok = a.ndim == 2 and a.shape[1] == ncols and (nrows is None or a.shape[0] == nrows)
        expected = f"shape ({nrows if nrows is not None else 'N'}, {ncols})"
    if not ok:
        raise InvalidParameter(name, f"array of shape {a.shape}", expected)
    if not np.all(np.isfinite(a)):
        raise InvalidParameter(name, "array with NaN or inf", "finite values")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A validated, sampleable time series of base pose, arm joints and held stone.

    Attributes:
        t: Sample times in [s], shape (N,), N >= 2, strictly increasing.
        base_pose: Base (x [m], y [m], heading [rad]) in S at each sample, shape (N, 3); the
            heading is unwrapped: consecutive samples differ by less than pi.
        arm_q: Arm joint angles in [rad], shape (N, n), n >= 1.
        stone_xy: Held stone centre (x, y) in [m] at the first M samples, shape (M, 2),
            1 <= M <= N; sample M - 1 is the release.
        release_time_s: Release time in [s]; equals ``t[M - 1]``.
        release: The planned stone state at the release.
        base_velocity: Optional d/dt of ``base_pose`` at each sample, shape (N, 3).
        arm_dq: Optional arm joint velocities in [rad/s], shape (N, n).

    Velocities are given both or neither; with them, sampling is cubic Hermite.
    """

    t: np.ndarray
    base_pose: np.ndarray
    arm_q: np.ndarray
    stone_xy: np.ndarray
    release_time_s: float
    release: ReleaseState
    base_velocity: np.ndarray | None = None
    arm_dq: np.ndarray | None = None

    def __post_init__(self) -> None:
        t = _array("t", self.t, None)
        if t.shape[0] < 2:
            raise InvalidParameter("t", f"{t.shape[0]} samples", "at least 2 samples")
        if np.any(np.diff(t) <= 0.0):
            k = int(np.argmax(np.diff(t) <= 0.0))
            raise InvalidParameter(
                "t", f"t[{k}]={t[k]:.9g}, t[{k + 1}]={t[k + 1]:.9g}", "strictly increasing times"
            )
        n = t.shape[0]
        base_pose = _array("base_pose", self.base_pose, 3, n)
        jumps = np.abs(np.diff(base_pose[:, 2]))
        if np.any(jumps >= np.pi):
            raise InvalidParameter(
                "base_pose",
                f"heading jump of {jumps.max():.6g} rad",
                "an unwrapped heading (steps < pi)",
            )
        try:
            arm = np.shape(self.arm_q)
        except ValueError:  # ragged: _array reports it
            arm = ()
        n_arm = arm[1] if len(arm) == 2 and arm[1] >= 1 else 1
        arm_q = _array("arm_q", self.arm_q, n_arm, n)
        stone = _array("stone_xy", self.stone_xy, 2)
        m = stone.shape[0]
        if not 1 <= m <= n:
            raise InvalidParameter("stone_xy", f"{m} rows", f"between 1 and {n} rows")
        release_time = finite("release_time_s", self.release_time_s)
        if abs(release_time - t[m - 1]) > _TIME_TOL_S * max(1.0, abs(t[m - 1])):
            raise InvalidParameter(
                "release_time_s",
                release_time,
                f"== t[M-1] = {t[m - 1]:.9g} (the last stone sample)",
            )
        if not isinstance(self.release, ReleaseState):
            raise InvalidParameter("release", type(self.release).__name__, "a ReleaseState")
        if (self.base_velocity is None) != (self.arm_dq is None):
            raise InvalidParameter(
                "base_velocity",
                "given without arm_dq (or vice versa)",
                "both velocities or neither",
            )
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "base_pose", base_pose)
        object.__setattr__(self, "arm_q", arm_q)
        object.__setattr__(self, "stone_xy", stone)
        object.__setattr__(self, "release_time_s", release_time)
        if self.base_velocity is not None:
            object.__setattr__(
                self, "base_velocity", _array("base_velocity", self.base_velocity, 3, n)
            )
            object.__setattr__(self, "arm_dq", _array("arm_dq", self.arm_dq, n_arm, n))

    @property
    def duration_s(self) -> float:
        """Time from the first to the last sample in [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def n_arm_joints(self) -> int:
        """Number of arm joints (columns of ``arm_q``)."""
        return int(self.arm_q.shape[1])

    @property
    def release_index(self) -> int:
        """Index of the release sample, ``M - 1``."""
        return int(self.stone_xy.shape[0] - 1)

    def _segments(self, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        tq = np.atleast_1d(np.asarray(times, dtype=float))
        lo, hi = self.t[0], self.t[-1]
        tol = _TIME_TOL_S * max(1.0, abs(hi))
        if tq.ndim != 1 or not np.all(np.isfinite(tq)) or np.any((tq < lo - tol) | (tq > hi + tol)):
            raise InvalidParameter("times", tq, f"finite times in [{lo:.9g}, {hi:.9g}] s")
        tq = np.clip(tq, lo, hi)
        k = np.clip(np.searchsorted(self.t, tq, side="right") - 1, 0, len(self.t) - 2)
        h = self.t[k + 1] - self.t[k]
        return tq, k, (tq - self.t[k]) / h

    def _interp(self, y: np.ndarray, dy: np.ndarray | None, k, s) -> tuple[np.ndarray, np.ndarray]:
        h = (self.t[k + 1] - self.t[k])[:, None]
        s = s[:, None]
        y0, y1 = y[k], y[k + 1]
        if dy is None:
            slope = (y1 - y0) / h
            return y0 + s * (y1 - y0), slope
        v0, v1 = dy[k] * h, dy[k + 1] * h
        s2, s3 = s * s, s * s * s
        value = (
            (2 * s3 - 3 * s2 + 1) * y0
            + (s3 - 2 * s2 + s) * v0
            + (-2 * s3 + 3 * s2) * y1
            + (s3 - s2) * v1
        )
        deriv = (
            (6 * s2 - 6 * s) * y0
            + (3 * s2 - 4 * s + 1) * v0
            + (-6 * s2 + 6 * s) * y1
            + (3 * s2 - 2 * s) * v1
        ) / h
        return value, deriv

    def sample(self, times) -> TrajectorySample:
        """Evaluate the trajectory at ``times`` [s] (a scalar or a 1-D array).

        Raises:
            InvalidParameter: if a time lies outside ``[t[0], t[-1]]`` (beyond 1e-9 s).
        """
        tq, k, s = self._segments(times)
        pose, dpose = self._interp(self.base_pose, self.base_velocity, k, s)
        q, dq = self._interp(self.arm_q, self.arm_dq, k, s)
        return TrajectorySample(tq, pose, q, dpose, dq)

    def stone_xy_at(self, times) -> np.ndarray:
        """The held stone's centre (x, y) in [m] at ``times`` [s] up to the release, shape (K, 2).

        Interpolated piecewise-linearly between the stone samples.

        Raises:
            InvalidParameter: if a time lies outside ``[t[0], release_time_s]``.
        """
        tq = np.atleast_1d(np.asarray(times, dtype=float))
        lo, hi = self.t[0], self.release_time_s
        tol = _TIME_TOL_S * max(1.0, abs(hi))
        if tq.ndim != 1 or not np.all(np.isfinite(tq)) or np.any((tq < lo - tol) | (tq > hi + tol)):
            raise InvalidParameter("times", tq, f"finite times in [{lo:.9g}, {hi:.9g}] s (held)")
        ts = self.t[: self.stone_xy.shape[0]]
        if ts.shape[0] == 1:
            return np.repeat(self.stone_xy, tq.shape[0], axis=0)
        tq = np.clip(tq, lo, hi)
        return np.column_stack([np.interp(tq, ts, self.stone_xy[:, i]) for i in range(2)])
