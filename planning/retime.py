"""Time-optimal retiming (TOPPRA) of arm-only joint paths under velocity, acceleration and torque
limits, checked densely afterwards.

The geometric path q(s) is a clamped cubic spline through the waypoints (plain joint angles in
[rad], one per degree of freedom; continuous joints as one angle), s the cumulative chord length
in joint space. TOPPRA finds the fastest rest-to-rest path velocity s'(t) subject to

    |q'(s) s'| <= v_max,     |q'(s) s'' + q''(s) s'^2| <= a_max,
    |tau| <= tau_max,        tau = RNEA(q, q', q'')   (Pinocchio, gravity included),

imposed on a grid of ``n_grid + 1`` points with the *interpolation* discretisation (each stage's
constraints also hold at the next grid point under constant s'' over the stage). The result is
the constant-path-acceleration parameterisation TOPPRA itself solved for, so there is no
re-fitting. Between grid points the limits can still be exceeded slightly; TOPPRA is therefore
run on limits scaled by ``1 - margin`` and the result is re-sampled at ``dense_factor`` times
the grid (at least 2000 samples); every ratio |value| / limit must then be <= 1 + ``RATIO_TOL``.
If not, the margin is doubled and TOPPRA re-run, up to ``max_attempts`` times.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from robots.angles import q_from_angles
from robots.errors import InvalidParameter, RetimingFailed

__all__ = ["JointLimits", "LimitRatios", "RetimedSegment", "retime_path", "RATIO_TOL"]

RATIO_TOL = 1e-6
"""Largest accepted excess of a dense-sampled value over its limit, relative to the limit."""


@dataclass(frozen=True, eq=False)
class JointLimits:
    """Symmetric joint limits of an n-joint arm (arrays of shape (n,), all > 0).

    Attributes:
        velocity: Joint speed limits in [rad/s].
        acceleration: Joint acceleration limits in [rad/s^2].
        torque: Joint torque limits in [N m].
    """

    velocity: np.ndarray
    acceleration: np.ndarray
    torque: np.ndarray

    def __post_init__(self) -> None:
        n = np.asarray(self.velocity).shape
        for name in ("velocity", "acceleration", "torque"):
            a = np.array(getattr(self, name), dtype=float)
            if a.ndim != 1 or a.shape != n or not np.all(np.isfinite(a)) or np.any(a <= 0):
                raise InvalidParameter(name, a, f"finite positive values of shape {n}")
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    @classmethod
    def from_model(cls, model: pin.Model, acceleration_rad_s2) -> JointLimits:
        """Velocity and torque limits from a Pinocchio model (URDF); acceleration in [rad/s^2]."""
        accel = np.broadcast_to(np.asarray(acceleration_rad_s2, dtype=float), (model.nv,))
        return cls(np.array(model.velocityLimit), accel.copy(), np.array(model.effortLimit))


class LimitRatios(NamedTuple):
    """Largest |value| / limit over a dense re-sample (<= 1 means within the limit).

    ``position`` is max |q - mid| / half-range over the bounded (non-continuous) joints, 0 if none.
    """

    position: float
    velocity: float
    acceleration: float
    torque: float


@dataclass(frozen=True, eq=False)
class RetimedSegment:
    """A retimed rest-to-rest joint motion.

    Attributes:
        duration_s: Duration in [s].
        t: Output sample times in [s], shape (K,), from 0 to ``duration_s``.
        q, dq, ddq: Joint angles [rad], velocities [rad/s], accelerations [rad/s^2], (K, n).
        ratios: Largest ratios to the limits over the dense check.
        margin: The relative margin TOPPRA was given in the accepted attempt.
        n_grid: Number of TOPPRA stages.
    """

    duration_s: float
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    ratios: LimitRatios
    margin: float
    n_grid: int
    _path: Any = field(repr=False, default=None)

    def evaluate(self, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint angles, velocities, accelerations at ``times`` [s] in [0, duration_s], (K, n)."""
        ts = np.clip(np.atleast_1d(np.asarray(times, dtype=float)), 0.0, self.duration_s)
        return self._path(ts), self._path(ts, 1), self._path(ts, 2)


def _position_ratio(model: pin.Model, q: np.ndarray) -> float:
    bounded = [j.idx_v for j in model.joints[1:] if j.nq == 1]
    if not bounded:
        return 0.0
    idx_q = [j.idx_q for j in model.joints[1:] if j.nq == 1]
    lo, hi = model.lowerPositionLimit[idx_q], model.upperPositionLimit[idx_q]
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    return float(np.max(np.abs(q[:, bounded] - mid) / half))


def _ratios(model, data, limits: JointLimits, q, dq, ddq) -> LimitRatios:
    tau = np.array(
        [
            pin.rnea(model, data, q_from_angles(model, a), v, w)
            for a, v, w in zip(q, dq, ddq, strict=True)
        ]
    )
    return LimitRatios(
        _position_ratio(model, q),
        float(np.max(np.abs(dq) / limits.velocity)),
        float(np.max(np.abs(ddq) / limits.acceleration)),
        float(np.max(np.abs(tau) / limits.torque)),
    )


def _toppra(model, data, limits: JointLimits, path, n_grid: int, scale: float):
    import toppra
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    interp = constraint.DiscretizationType.Interpolation

    def inverse_dynamics(q, dq, ddq):
        return pin.rnea(model, data, q_from_angles(model, q), dq, ddq)

    tau = scale * limits.torque
    constraints = [
        constraint.JointVelocityConstraint(
            np.c_[-scale * limits.velocity, scale * limits.velocity]
        ),
        constraint.JointAccelerationConstraint(scale * limits.acceleration, interp),
        constraint.JointTorqueConstraint(
            inverse_dynamics, np.c_[-tau, tau], np.zeros(model.nv), interp
        ),
    ]
    grid = np.linspace(path.path_interval[0], path.path_interval[1], n_grid + 1)
    instance = algo.TOPPRA(constraints, path, gridpoints=grid, parametrizer="ParametrizeConstAccel")
    try:
        result = instance.compute_trajectory(0.0, 0.0)
    except (ValueError, toppra.exceptions.ToppraError) as e:
        raise RetimingFailed(f"TOPPRA raised: {e}") from e
    if result is None:
        code = instance.problem_data.return_code
        raise RetimingFailed(
            f"TOPPRA found no admissible parameterisation (return code {code}) with limits "
            f"scaled by {scale:.4g}: velocity {limits.velocity}, acceleration {limits.acceleration}"
            f", torque {limits.torque}"
        )
    return result


def retime_path(
    waypoints,
    model: pin.Model,
    data: pin.Data,
    limits: JointLimits,
    *,
    n_grid: int = 100,
    margin: float = 0.01,
    dense_factor: int = 20,
    sample_dt_s: float = 0.01,
    max_attempts: int = 4,
) -> RetimedSegment:
    """Time-optimal rest-to-rest retiming of a joint path (see module docstring).

    Args:
        waypoints: Joint angles in [rad], shape (W, n), W >= 2, n = ``model.nv``.
        model: Pinocchio model of the arm (fixed base; revolute/continuous joints).
        data: A ``pin.Data`` of ``model``, the workspace of the inverse dynamics (torques).
        limits: Joint velocity, acceleration and torque limits.
        n_grid: Number of TOPPRA stages.
        margin: Initial relative margin from the limits given to TOPPRA, in [0, 0.5).
        dense_factor: Dense check samples per TOPPRA stage (>= 10).
        sample_dt_s: Largest spacing of the output samples in [s].
        max_attempts: TOPPRA runs with doubling margins before giving up.

    Raises:
        InvalidParameter: for malformed waypoints or a path of zero length.
        RetimingFailed: if TOPPRA fails, or no attempt passes the dense check (ratios given).
    """
    import toppra

    w = np.array(waypoints, dtype=float)
    if w.ndim != 2 or w.shape[0] < 2 or w.shape[1] != model.nv or not np.all(np.isfinite(w)):
        raise InvalidParameter(
            "waypoints", f"array of shape {w.shape}", f"finite angles of shape (W >= 2, {model.nv})"
        )
    if limits.velocity.shape != (model.nv,):
        raise InvalidParameter("limits", limits.velocity.shape, f"arrays of shape ({model.nv},)")
    if dense_factor < 10:
        raise InvalidParameter("dense_factor", dense_factor, ">= 10")
    steps = np.linalg.norm(np.diff(w, axis=0), axis=1)
    if np.any(steps <= 1e-12):
        raise InvalidParameter("waypoints", "repeated consecutive waypoints", "distinct waypoints")
    ss = np.r_[0.0, np.cumsum(steps)]
    path = toppra.SplineInterpolator(ss, w, bc_type="clamped")
    position = _position_ratio(model, path(np.linspace(0.0, ss[-1], dense_factor * n_grid + 1)))
    if position > 1.0:
        raise RetimingFailed(
            f"the joint path leaves the joint position limits (ratio {position:.6g} > 1)"
        )
    ratios = None
    for _ in range(max_attempts):
        traj = _toppra(model, data, limits, path, n_grid, 1.0 - margin)
        duration = float(traj.duration)
        dense_t = np.linspace(0.0, duration, max(2000, dense_factor * n_grid + 1))
        ratios = _ratios(model, data, limits, traj(dense_t), traj(dense_t, 1), traj(dense_t, 2))
        if max(ratios) <= 1.0 + RATIO_TOL:
            k = max(2, int(np.ceil(duration / sample_dt_s)) + 1)
            t = np.linspace(0.0, duration, k)
            return RetimedSegment(
                duration, t, traj(t), traj(t, 1), traj(t, 2), ratios, margin, n_grid, traj
            )
        margin = min(2.0 * margin, 0.5)
    raise RetimingFailed(
        f"dense check failed after {max_attempts} attempts (last margin {margin:.3g}): "
        f"largest ratios {ratios} exceed 1 + {RATIO_TOL:g}"
    )
