"""The wrist gives the stone its spin: the robot with its last arm joint turning.

Geometry. In the grasp configuration the Jaco2's joint 6 (continuous, speed limit 0.8378 rad/s,
torque limit 20 N m in the URDF) turns about a vertical axis that passes through the held
stone's centre (the IK puts the handle on it; measured offset about 1e-12 m). Turning it by
beta turns the hand and the stone about the stone's own vertical axis and moves nothing else:
the stone stays on the ice, the handle level and the stone centre where the grasp put it. So a
push that turns only that joint keeps every grip condition of the full arm exactly, and the
stone's spin is the base's yaw rate plus the wrist's rate, omega = psi' + beta'. The planner
releases with the base's yaw rate at 0 (the release state of eq 30 fixes it: with the stone
l_b-h ahead of a base that cannot slide sideways, a yaw rate would move the stone across its
line), so the release spin is the wrist's rate, |omega0| <= 0.8378 rad/s.

Dynamics. The robot is then two rigid bodies, A (the base and the arm up to joint 6's parent,
fixed in the grasp) and B (joint 6's link, the hand and the stone), B turning about an axis
fixed in A. Every output of the inverse dynamics (the support wrench the ice applies to the base
through the wheels and the six arm torques) is linear in B's inertial parameters seen in A's
axes, which rotate with beta, so it is a trigonometric polynomial of degree 2 in beta: a
combination of (1, cos beta, sin beta, cos 2 beta, sin 2 beta). For each basis term it is, as
for a rigid body, affine in the accelerations (the planar base's and beta''), in the ice's
friction force direction and in the ice's friction torque on the stone, and quadratic in the
velocities (the planar base's and beta'). :class:`WristModel` takes these coefficients from
Pinocchio's RNEA at five wrist angles (one per basis term), so its outputs are Pinocchio's own
for any beta, velocity and acceleration (checked against RNEA to round-off in the tests).

The ice on a turning stone. A stone slides on its running band, a thin ring of radius b. With
the stone's centre moving at speed v and turning at omega (rim speed s = omega b), the ring's
friction (total F_s_h, each point's force against that point's velocity) acts on the stone with
the torque

    tau = -F_s_h b f(s / v),   f(x) = dM/dx,   M(x) = (2 / pi) (1 + x) E(4 x / (1 + x)^2),

M the mean distance from a point at distance x to the points of a unit circle and E the
complete elliptic integral of the second kind (:func:`band_torque_n_m`; it equals the ring's
average taken numerically, :func:`ring_torque_n_m`, to round-off). f runs from x / 2 for slow
turning (tau = -F_s_h b^2 omega / (2 v)) through 2 / pi at s = v to 1 for a stone turning in
place (tau = -F_s_h b sgn(omega)). The optimiser, which needs a smooth expression, uses

    tau_opt = -F_s_h b s / sqrt(s^2 + 4 v^2 + eps^2)    (:func:`ice_torque_n_m`),

exact in both limits and at most 0.30 F_s_h b below the band's torque in between (near s = v);
eps = ``ICE_TORQUE_SMOOTHING_M_S`` keeps it smooth where the stone neither moves nor turns (the
start of the push). The plan's dense check (:mod:`planning._segments`) uses the band's torque.
b = ``RUNNING_BAND_FRACTION`` R: a curling stone of radius 0.145 m runs on a band about 0.125 m
across (World Curling's stone specification; Penner, "The physics of sliding cylinders and
curling rocks", Am. J. Phys. 69, 2001), b / R = 0.43, kept for the paper's smaller stone. The
band's friction force itself is kept at F_s_h against the push, as without spin. The torque is
small (at most F_s_h b, 0.013 N m for the paper's stone, so the optimiser's approximation is off
by at most 0.004 N m), but it is carried through the arm into the base's yaw moment and the
wheels, like the held stone's inertia.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import casadi as ca
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from robots.angles import q_from_angles
from robots.model import ARM_JOINTS, STONE_FRAME
from sim.params import GRAVITY, Stone

__all__ = [
    "RUNNING_BAND_FRACTION",
    "ICE_TORQUE_SMOOTHING_M_S",
    "WRIST_JOINT",
    "ice_torque_n_m",
    "band_torque_n_m",
    "ring_torque_n_m",
    "WristModel",
]

RUNNING_BAND_FRACTION = 0.43
"""Radius of the stone's running band over the stone's radius (module docstring)."""
ICE_TORQUE_SMOOTHING_M_S = 1e-4
"""eps of :func:`ice_torque_n_m` in [m/s]: below this rim and centre speed the torque fades."""
WRIST_JOINT = 5
"""Index of the arm joint that turns the stone (joint 6, continuous)."""
_BASIS_ANGLES = 2.0 * np.pi * np.arange(5) / 5.0
_ROUND_OFF = 1e-9


def ice_torque_n_m(speed, spin, stone: Stone, lib=np):
    """The ice's friction torque [N m] on a stone moving at ``speed`` [m/s] and turning at
    ``spin`` [rad/s] (counter-clockwise positive), the smooth ring law of the module docstring.

    Works on floats, numpy arrays (``lib=np``) and CasADi expressions (``lib=ca``).
    """
    b = RUNNING_BAND_FRACTION * stone.radius_m
    s = b * spin
    eps2 = ICE_TORQUE_SMOOTHING_M_S**2
    return -stone.friction_force_n * b * s / lib.sqrt(s * s + 4.0 * speed * speed + eps2)


def band_torque_n_m(speed, spin, stone: Stone) -> np.ndarray:
    """The running band's friction torque [N m] on a stone moving at ``speed`` [m/s] and turning
    at ``spin`` [rad/s] (closed form of the module docstring; numpy, broadcasting)."""
    from scipy.special import ellipe, ellipk  # type: ignore[import-untyped]

    b = RUNNING_BAND_FRACTION * stone.radius_m
    v, s = np.broadcast_arrays(np.abs(np.asarray(speed, float)), b * np.asarray(spin, float))
    rim = np.abs(s)
    with np.errstate(divide="ignore", invalid="ignore"):
        x = np.where(v > 0.0, rim / np.where(v > 0.0, v, 1.0), np.inf)
        m = np.where(np.isfinite(x), 4.0 * x / (1.0 + x) ** 2, 1.0)
        e, k = ellipe(m), ellipk(np.minimum(m, 1.0 - 1e-16))
        f = (2.0 / np.pi) * (e + (e - k) * (1.0 - x) / (2.0 * x))
    f = np.where(np.abs(x - 1.0) < 1e-9, 2.0 / np.pi, f)
    # slow turning: the closed form cancels (e - k ~ x); its series x/2 + x^3/16 + 3 x^5/128
    # is exact to 1e-16 there
    small = np.where(x < 1e-2, x, 0.0)
    f = np.where(x < 1e-2, small / 2.0 + small**3 / 16.0 + 3.0 * small**5 / 128.0, f)
    f = np.where(np.isinf(x), 1.0, np.where(rim > 0.0, f, 0.0))
    return -stone.friction_force_n * b * np.sign(s) * f


def ring_torque_n_m(speed: float, spin: float, stone: Stone, samples: int = 20000) -> float:
    """The exact running-band torque [N m] (the average over the ring, midpoint rule with
    ``samples`` points), for checking :func:`ice_torque_n_m`."""
    b = RUNNING_BAND_FRACTION * stone.radius_m
    s = b * spin
    th = (np.arange(samples) + 0.5) * (2.0 * np.pi / samples)
    # point velocity v x + s (-sin, cos); the lever b (cos, sin); (r x v_p)_z = b (s - v sin th)
    vx, vy = speed - s * np.sin(th), s * np.cos(th)
    moment = b * (s - speed * np.sin(th))
    norm = np.hypot(vx, vy)
    ratio = np.divide(moment, norm, out=np.zeros_like(norm), where=norm > 0.0)
    return float(-stone.friction_force_n * np.mean(ratio))


class WristModel:
    """Inverse dynamics of the held robot with joint 6 turning (module docstring).

    Args:
        model: Pinocchio model of the robot holding the stone (planar base, six arm joints).
        grasp_angles: The six arm angles [rad] of the grasp; joint 6 turns by beta from it.
        stone: The held stone (its friction F_s_h acts at its centre).

    The generalised velocity is ``v4 = (vx, vy, psi', beta')`` (the base's in its own axes,
    as Pinocchio's planar joint has it) and the acceleration ``a4`` likewise (Pinocchio's planar
    acceleration). ``ice = (fx, fy, tau)``: the direction of the stone's motion in base axes
    (the sliding friction F_s_h acts against it) and the ice's torque on the stone [N m].
    Outputs (12,): the support wrench (Fx, Fy, Fz, Mx, My, Mz) the ice applies to the base at
    its origin in base axes, then the six arm torques.
    """

    def __init__(self, model: pin.Model, grasp_angles: ArrayLike, stone: Stone) -> None:
        self.model, self.stone = model, stone
        self.grasp = np.asarray(grasp_angles, dtype=float)
        self._data = model.createData()
        self._frame = model.getFrameId(STONE_FRAME)
        self._joint = model.frames[self._frame].parentJoint
        self._arm_v = [model.joints[model.getJointId(n)].idx_v for n in ARM_JOINTS]
        phi = np.array([_basis(b) for b in _BASIS_ANGLES])
        tables = [self._tables(b) for b in _BASIS_ANGLES]
        solve = np.linalg.inv(phi)
        c0, acc, ice, hess = (
            np.einsum("bk,k...->b...", solve, np.array([t[i] for t in tables])) for i in range(4)
        )
        self._c0, self._acc, self._ice, self._hess = c0, acc, ice, hess

    def reference(self, beta: float, v4, a4, ice) -> np.ndarray:
        """The outputs (12,) from Pinocchio's RNEA directly."""
        model, data = self.model, self._data
        angles = self.grasp.copy()
        angles[WRIST_JOINT] += beta
        q = q_from_angles(model, np.r_[0.0, 0.0, 0.0, angles])
        v, a = np.zeros(model.nv), np.zeros(model.nv)
        v[:3], a[:3] = v4[:3], a4[:3]
        v[self._arm_v[WRIST_JOINT]], a[self._arm_v[WRIST_JOINT]] = v4[3], a4[3]
        pin.framesForwardKinematics(model, data, q)
        point = data.oMf[self._frame].translation.copy()
        stone = self.stone
        force = np.r_[-stone.friction_force_n * np.asarray(ice[:2], float), stone.mass_kg * GRAVITY]
        moment = np.cross(point, force) + np.array([0.0, 0.0, float(ice[2])])
        fext = pin.StdVec_Force()
        for _ in range(model.njoints):
            fext.append(pin.Force.Zero())
        fext[self._joint] = data.oMi[self._joint].actInv(pin.Force(force, moment))
        tau = pin.rnea(model, data, q, v, a, fext)
        support = data.f[1]
        return np.r_[support.linear, support.angular, tau[3:]]

    def _tables(self, beta: float):
        """Coefficients at one wrist angle: constant (12,), accelerations (12, 4), ice (12, 3)
        and the velocity Hessians (12, 4, 4)."""
        z4, z3 = np.zeros(4), np.zeros(3)
        c0 = self.reference(beta, z4, z4, z3)
        e4, e3 = np.eye(4), np.eye(3)
        acc = np.column_stack([self.reference(beta, z4, e, z3) - c0 for e in e4])
        ice = np.column_stack([self.reference(beta, z4, z4, e) - c0 for e in e3])
        diag = [2.0 * (self.reference(beta, e, z4, z3) - c0) for e in e4]
        hess = np.zeros((c0.size, 4, 4))
        for i in range(4):
            hess[:, i, i] = diag[i]
            for j in range(i + 1, 4):
                both = self.reference(beta, e4[i] + e4[j], z4, z3) - c0
                hess[:, i, j] = hess[:, j, i] = both - 0.5 * (diag[i] + diag[j])
        return c0, acc, ice, hess

    def outputs(self, beta, v4, a4, ice, rows: Sequence[int] | None = None, lib=np):
        """The outputs ``rows`` (default all 12) at wrist angle ``beta``; numpy (``lib=np``,
        1-d inputs) or CasADi (``lib=ca``, column expressions)."""
        rows = list(range(12)) if rows is None else list(rows)
        if lib is ca:
            return self.function(tuple(rows))(beta, v4, a4, ice)
        v4, a4, ice = (np.asarray(x, dtype=float) for x in (v4, a4, ice))
        out = np.zeros(len(rows))
        for b, weight in enumerate(_basis(float(beta))):
            c0, acc, fi, hess = (t[b][rows] for t in (self._c0, self._acc, self._ice, self._hess))
            out += weight * (c0 + acc @ a4 + fi @ ice + 0.5 * np.einsum("ikl,k,l->i", hess, v4, v4))
        return out

    @functools.lru_cache(maxsize=8)  # noqa: B019 (one model per planner, kept as long)
    def function(self, rows: tuple[int, ...]) -> ca.Function:
        """The outputs ``rows`` as a CasADi Function of (beta, v4, a4, ice)."""
        beta, v4, a4, ice = (
            ca.SX.sym("beta"),
            ca.SX.sym("v", 4),
            ca.SX.sym("a", 4),
            ca.SX.sym("ice", 3),
        )
        phi = [1.0, ca.cos(beta), ca.sin(beta), ca.cos(2 * beta), ca.sin(2 * beta)]
        total = 0
        for b, weight in enumerate(phi):
            tables = (self._c0[b], self._acc[b], self._ice[b], self._hess[b])
            if b > 0 and max(float(np.max(np.abs(t[list(rows)]))) for t in tables) < _ROUND_OFF:
                continue  # a term of round-off only (the hand is symmetric about the axis)
            total = total + weight * self._casadi_term(b, v4, a4, ice, list(rows))
        return ca.Function("wrist_dynamics", [beta, v4, a4, ice], [total])

    def _casadi_term(self, b: int, v4, a4, ice, rows):
        def dm(array):
            array = np.where(np.abs(array) < _ROUND_OFF, 0.0, array)
            return ca.sparsify(ca.DM(array))

        quad = [0.5 * ca.mtimes([v4.T, dm(self._hess[b][i]), v4]) for i in rows]
        return (
            dm(self._c0[b][rows])
            + ca.mtimes(dm(self._acc[b][rows]), a4)
            + ca.mtimes(dm(self._ice[b][rows]), ice)
            + ca.vertcat(*quad)
        )

    def wrist_inertia_kg_m2(self) -> float:
        """B's moment of inertia about the wrist axis [kg m^2] (the hand and the stone):
        d tau_6 / d beta'' at rest."""
        return float(self._acc[0][6 + WRIST_JOINT, 3])


def _basis(beta: float) -> np.ndarray:
    return np.array([1.0, math.cos(beta), math.sin(beta), math.cos(2 * beta), math.sin(2 * beta)])
