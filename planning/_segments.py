"""Segments of a throw plan, evaluated exactly, and the dense check of a plan against its limits.

Every segment (:class:`Segment`) maps times [s] to plain whole-body coordinates, a
:class:`SegmentSample`: base (x, y, psi) in the sheet frame and six arm angles, with their rates
and accelerations.

The dense check evaluates Pinocchio's RNEA at every sample: the planar joint's force gives the
wheels' horizontal forces (least-norm split) and the joint's whole support wrench their loads
(rigid chassis on four equal springs), :mod:`planning.wheels`; the base's footprint
(:func:`planning.feasibility.base_footprint`) is placed at every sampled pose and measured
against the side lines. Behind the bottom line nothing is checked (see
:mod:`planning.feasibility`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple, Protocol

import numpy as np
import pinocchio as pin

from planning.retime import RetimedSegment
from planning.wheels import wheel_force_sum, wheel_traction_ratios
from planning.wrist import WRIST_JOINT, band_torque_n_m
from robots.angles import a_from_angle_accelerations, q_from_angles, v_from_angle_rates
from robots.model import STONE_FRAME
from sim.params import GRAVITY, Sheet
from sim.throw import Throw

_BASE = slice(0, 3)
"""Columns of the base (x, y, psi) in a plain whole-body coordinate row; the arm follows."""
_ARM = slice(3, 9)
"""Columns of the six arm joints in a plain whole-body coordinate row."""


class SegmentSample(NamedTuple):
    """A segment evaluated at K times: the whole body in plain coordinates (sheet frame S).

    Attributes:
        base_pose: Base x [m], y [m] and heading psi [rad], shape (K, 3).
        base_rate: Their rates [m/s, m/s, rad/s], shape (K, 3).
        base_acc: Their accelerations [m/s^2, m/s^2, rad/s^2], shape (K, 3).
        arm_q: Arm joint angles [rad] (continuous joints as one angle), shape (K, 6).
        arm_dq: Arm joint velocities [rad/s], shape (K, 6).
        arm_ddq: Arm joint accelerations [rad/s^2], shape (K, 6).
    """

    base_pose: np.ndarray
    base_rate: np.ndarray
    base_acc: np.ndarray
    arm_q: np.ndarray
    arm_dq: np.ndarray
    arm_ddq: np.ndarray

    @classmethod
    def from_plain(cls, pos: np.ndarray, rate: np.ndarray, acc: np.ndarray) -> SegmentSample:
        """Split whole-body rows (K, 9) of base (x, y, psi) then arm angles, their rates and
        accelerations."""
        return cls(
            pos[:, _BASE], rate[:, _BASE], acc[:, _BASE], pos[:, _ARM], rate[:, _ARM], acc[:, _ARM]
        )


class Segment(Protocol):
    """A part of a throw plan in time: the push, the braking, the retraction, an approach."""

    @property
    def name(self) -> str:
        """The segment's name, e.g. ``"push"``."""

    @property
    def held(self) -> bool:
        """Whether the robot holds the stone over the segment (its payload and the ice's force
        on it enter the dynamics)."""

    @property
    def t0(self) -> float:
        """Start time in [s]."""

    @property
    def t1(self) -> float:
        """End time in [s]."""

    def sample_times(self) -> np.ndarray:
        """The times [s] at which the segment is defined by data (its knots or output
        samples), from ``t0`` to ``t1``; a plan's trajectory samples it there."""

    def evaluate(self, ts) -> SegmentSample:
        """The whole body at times ``ts`` [s] within [``t0``, ``t1``]."""


class KnotSegment:
    """Knots with positions and rates, accelerations constant over each interval (exact).

    Args:
        name: The segment's name.
        t: Knot times in [s], (K,), increasing.
        pos, rate: Whole-body coordinates at the knots (base x, y, psi, then six arm angles)
            and their rates, (K, 9).
        acc: Accelerations over each interval, (K - 1, 9).
        held: Whether the robot holds the stone.
    """

    def __init__(self, name: str, t, pos, rate, acc, held: bool) -> None:
        self.name, self.held = name, held
        self.t, self.pos, self.rate, self.acc = (
            np.asarray(a, dtype=float) for a in (t, pos, rate, acc)
        )
        self.t0, self.t1 = float(self.t[0]), float(self.t[-1])

    def sample_times(self) -> np.ndarray:
        """The knot times in [s]."""
        return self.t

    def evaluate(self, ts) -> SegmentSample:
        """The whole body at times ``ts`` [s] (the knots' quadratic motion)."""
        ts = np.atleast_1d(ts)
        k = np.clip(np.searchsorted(self.t, ts, side="right") - 1, 0, len(self.t) - 2)
        tau = (ts - self.t[k])[:, None]
        a = self.acc[k]
        pos = self.pos[k] + self.rate[k] * tau + 0.5 * a * tau * tau
        rate = self.rate[k] + a * tau
        return SegmentSample.from_plain(pos, rate, a)


class RetractSegment:
    """The base at rest, the arm following a TOPPRA-retimed path from time ``t0`` [s], the
    wrist (joint 6) turned by ``wrist_turn`` [rad] from the path all along: a throw with spin
    leaves it turned, and as its axis passes vertically through the handle the same lift with
    the hand turned about it is the same motion of the arm."""

    def __init__(
        self, name: str, t0: float, base_pose, retimed: RetimedSegment, wrist_turn: float = 0.0
    ) -> None:
        self.name, self.held, self.retimed = name, False, retimed
        self.t0, self.t1 = float(t0), float(t0 + retimed.duration_s)
        self.base_pose = np.asarray(base_pose, dtype=float)
        self.wrist_turn = float(wrist_turn)

    def sample_times(self) -> np.ndarray:
        """The retimed segment's output times, shifted to start at ``t0``."""
        return self.t0 + self.retimed.t

    def evaluate(self, ts) -> SegmentSample:
        """The whole body at times ``ts`` [s]: the base still, the arm on its retimed path."""
        ts = np.atleast_1d(ts)
        q, dq, ddq = self.retimed.evaluate(ts - self.t0)
        if self.wrist_turn != 0.0:
            q = q.copy()
            q[:, WRIST_JOINT] += self.wrist_turn
        zeros = np.zeros((ts.size, 3))
        return SegmentSample(np.tile(self.base_pose, (ts.size, 1)), zeros, zeros, q, dq, ddq)


class PlanCheck(NamedTuple):
    """A plan re-evaluated densely with Pinocchio. Ratios are largest |value| / limit.

    Attributes:
        traction_ratio: The most loaded wheel's traction ratio, |f_i| / (mu N_i)
            (:mod:`planning.wheels`); it bounds ``total_traction_ratio``.
        wheel_speed_ratio: Largest wheel rolling speed |v -+ psi' w/2| over v_mobile_max.
        joint_position_ratio: max |q - mid| / half-range over the bounded arm joints.
        joint_velocity_ratio: Arm joint speed over its URDF limit.
        joint_torque_ratio: Arm joint torque over its URDF limit.
        release_position_error_m: Stone centre at the release from (x0, y0), in [m].
        release_speed_error_m_s: |stone speed - U0| at the release in [m/s].
        release_heading_error_rad: |stone heading - phi0| at the release in [rad].
        max_stone_height_m: Largest |height| of the held stone's centre above the ice [m].
        min_stone_gap_m: Smallest separation along phi0, after the release, from the hand's
            stone point to the gliding stone's centre (>= 0: the hand never moves into it).
        total_traction_ratio: Sum of the four wheel-force norms over F_m_h.
        footprint_margin_m: Smallest distance [m] from the base's footprint (wheels and
            chassis) to a side line over the whole plan; >= 0 while it stays on the sheet.
        release_spin_error_rad_s: |stone spin - omega0| at the release in [rad/s] (the held
            stone's angular velocity about the vertical).
    """

    traction_ratio: float
    wheel_speed_ratio: float
    joint_position_ratio: float
    joint_velocity_ratio: float
    joint_torque_ratio: float
    release_position_error_m: float
    release_speed_error_m_s: float
    release_heading_error_rad: float
    max_stone_height_m: float
    min_stone_gap_m: float
    total_traction_ratio: float
    footprint_margin_m: float
    release_spin_error_rad_s: float = 0.0

    @property
    def max_ratio(self) -> float:
        """The largest of the five limit ratios."""
        return max(self[:5])


def _wheel_force_sum(tau_base: np.ndarray, xy: np.ndarray) -> np.ndarray:
    return wheel_force_sum(xy, tau_base[:, 0], tau_base[:, 1], tau_base[:, 2])


def footprint_y(robot, pose: np.ndarray) -> np.ndarray:
    """Sheet y [m] of the footprint corners at base poses (K, 3): shape (K, corners)."""
    corners = robot.footprint_xy
    c, s = np.cos(pose[:, 2:3]), np.sin(pose[:, 2:3])
    return pose[:, 1:2] + s * corners[:, 0] + c * corners[:, 1]


class PartSamples(NamedTuple):
    """One segment evaluated with Pinocchio at K times (a leading axis of length K).

    Attributes:
        t: Sample times in [s], shape (K,).
        arm_q, arm_dq: Arm joint angles [rad] and velocities [rad/s], shape (K, 6).
        wheel_speed_m_s: Rolling speeds v - psi' w/2 (left) and v + psi' w/2 (right) of the
            wheels in [m/s], shape (K, 2).
        traction_force_n: Sum of the four wheel-force norms in [N], shape (K,).
        arm_torque_n_m: Arm joint torques in [N m], shape (K, 6).
        stone_xyz_m: The stone-centre frame (the held stone, or where the open hand would hold
            it) in the sheet frame [m], shape (K, 3).
        stone_velocity_m_s: Its velocity in the sheet frame [m/s], shape (K, 3).
        stone_spin_rad_s: Its angular velocity about the vertical [rad/s], shape (K,).
        wheel_traction_ratio: Each wheel's traction ratio |f_i| / (mu N_i), its scrub counted when
            the base yaws (:mod:`planning.wheels`), shape (K, 4).
        footprint_y_m: Sheet y of the base's footprint corners [m], shape (K, corners).
    """

    t: np.ndarray
    arm_q: np.ndarray
    arm_dq: np.ndarray
    wheel_speed_m_s: np.ndarray
    traction_force_n: np.ndarray
    arm_torque_n_m: np.ndarray
    stone_xyz_m: np.ndarray
    stone_velocity_m_s: np.ndarray
    stone_spin_rad_s: np.ndarray
    wheel_traction_ratio: np.ndarray
    footprint_y_m: np.ndarray


def sample_part(robot, part: Segment, throw: Throw, ts) -> PartSamples:
    """Evaluate ``part`` at times ``ts`` [s] with Pinocchio's inverse dynamics.

    ``robot`` is a PlanningRobot. A held part includes the stone's payload and the ice's force
    on it (weight up, sliding friction F_s_h against phi0 of ``throw``) and, when it turns, the
    running band's friction torque (:func:`planning.wrist.band_torque_n_m`).
    """
    spec, stone = robot.spec, robot.stone
    e = np.array(throw.velocity) / max(throw.speed, 1e-300)
    ts = np.atleast_1d(np.asarray(ts, dtype=float))
    sample = part.evaluate(ts)
    pose, rate, acc = sample.base_pose, sample.base_rate, sample.base_acc
    q, dq, ddq = sample.arm_q, sample.arm_dq, sample.arm_ddq
    rm = robot.held if part.held else robot.empty
    model, data = rm.model, rm.model.createData()
    frame = model.getFrameId(STONE_FRAME)
    plain, prate, pacc = np.hstack([pose, q]), np.hstack([rate, dq]), np.hstack([acc, ddq])
    qs = q_from_angles(model, plain)
    vs = v_from_angle_rates(model, plain, prate)
    accs = a_from_angle_accelerations(model, plain, prate, pacc)
    forward = rate[:, 0] * np.cos(pose[:, 2]) + rate[:, 1] * np.sin(pose[:, 2])
    w_half = 0.5 * spec.track_width_m
    wheel = np.column_stack([forward - w_half * rate[:, 2], forward + w_half * rate[:, 2]])
    taus, stone_pts, stone_vel, stone_spin, support = [], [], [], [], []
    for qi, vi, ai in zip(qs, vs, accs, strict=True):
        pin.forwardKinematics(model, data, qi, vi, ai)
        pin.updateFramePlacements(model, data)
        p_stone = data.oMf[frame].translation.copy()
        stone_pts.append(p_stone)
        motion = pin.getFrameVelocity(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
        stone_vel.append(motion.linear.copy())
        stone_spin.append(float(motion.angular[2]))
        if part.held:
            f = np.r_[-stone.friction_force_n * e, stone.mass_kg * GRAVITY]
            speed = float(np.hypot(*motion.linear[:2]))
            torque = np.array([0.0, 0.0, float(band_torque_n_m(speed, stone_spin[-1], stone))])
            joint = model.frames[frame].parentJoint
            fext = pin.StdVec_Force()
            for _ in range(model.njoints):
                fext.append(pin.Force.Zero())
            wrench = pin.Force(f, np.cross(p_stone, f) + torque)
            fext[joint] = data.oMi[joint].actInv(wrench)
            taus.append(pin.rnea(model, data, qi, vi, ai, fext))
        else:
            taus.append(pin.rnea(model, data, qi, vi, ai))
        wrench = data.f[1]  # what the ice applies to the base, base axes at its origin
        support.append(np.r_[wrench.linear, wrench.angular])
    tau = np.array(taus)
    w = np.array(support).T
    lateral = -np.sin(pose[:, 2]) * rate[:, 0] + np.cos(pose[:, 2]) * rate[:, 1]
    ratios = wheel_traction_ratios(
        robot.contacts_xy,
        tuple(w),
        robot.friction_coefficient,
        yaw_rate=rate[:, 2],
        lateral_speed=lateral,
    )
    return PartSamples(
        ts,
        q,
        dq,
        wheel,
        _wheel_force_sum(tau[:, :3], robot.contacts_xy),
        tau[:, 3:],
        np.array(stone_pts),
        np.array(stone_vel),
        np.array(stone_spin),
        np.column_stack(ratios),
        footprint_y(robot, pose),
    )


class LimitSeries(NamedTuple):
    """A plan's limit quantities over time, every segment sampled uniformly (for plots).

    Consecutive segments share their boundary time, so ``t`` is non-decreasing (each boundary
    appears twice, once per side: the release is a jump in the forces).

    Attributes:
        t: Sample times in [s], shape (K,).
        segment: Index into ``names`` of the segment of each sample, shape (K,).
        names: Segment names, in time order.
        held: Whether the stone is held at each sample, shape (K,).
        traction_ratio: The most loaded wheel's traction ratio (:mod:`planning.wheels`),
            shape (K,).
        wheel_speed_m_s: Left and right wheel rolling speeds in [m/s], shape (K, 2).
        arm_dq_rad_s: Arm joint velocities in [rad/s], shape (K, 6).
        torque_ratio: |arm joint torque| over its limit, shape (K, 6).
        stone_speed_m_s: Speed of the stone-centre frame (the held stone) in [m/s], shape (K,).
        wheel_speed_limit_m_s: v_mobile_max in [m/s].
        arm_velocity_limit_rad_s: Arm joint speed limits in [rad/s], shape (6,).
        total_traction_ratio: Sum of the wheel-force norms over F_m_h, shape (K,).
        wheel_traction_ratio: Each wheel's force over its own grip, |f_i| / (mu N_i), the
            scrub counted, shape (K, 4) in WHEEL_NAMES order.
    """

    t: np.ndarray
    segment: np.ndarray
    names: tuple[str, ...]
    held: np.ndarray
    traction_ratio: np.ndarray
    wheel_speed_m_s: np.ndarray
    arm_dq_rad_s: np.ndarray
    torque_ratio: np.ndarray
    stone_speed_m_s: np.ndarray
    wheel_speed_limit_m_s: float
    arm_velocity_limit_rad_s: np.ndarray
    total_traction_ratio: np.ndarray
    wheel_traction_ratio: np.ndarray


def sample_series(robot, parts: Sequence[Segment], throw: Throw, samples: int) -> LimitSeries:
    """Sample each of ``parts`` at ``samples`` uniform times (see :class:`LimitSeries`)."""
    spec = robot.spec
    pieces = [sample_part(robot, p, throw, np.linspace(p.t0, p.t1, samples)) for p in parts]
    return LimitSeries(
        np.concatenate([s.t for s in pieces]),
        np.repeat(np.arange(len(parts)), samples),
        tuple(p.name for p in parts),
        np.repeat([p.held for p in parts], samples),
        np.concatenate([np.max(s.wheel_traction_ratio, axis=1) for s in pieces]),
        np.vstack([s.wheel_speed_m_s for s in pieces]),
        np.vstack([s.arm_dq for s in pieces]),
        np.vstack([np.abs(s.arm_torque_n_m) for s in pieces]) / robot.arm_torque_limit,
        np.concatenate([np.hypot(*s.stone_velocity_m_s[:, :2].T) for s in pieces]),
        float(spec.max_wheel_speed_m_s),
        np.array(robot.arm_velocity_limit),
        np.concatenate([s.traction_force_n for s in pieces]) / spec.traction_limit_n,
        np.vstack([s.wheel_traction_ratio for s in pieces]),
    )


def check_segments(
    robot, parts: Sequence[Segment], throw: Throw, samples: int, sheet: Sheet
) -> PlanCheck:
    """Dense check of ``parts`` on ``sheet`` (see :class:`PlanCheck`); ``robot`` is a
    PlanningRobot."""
    spec, stone = robot.spec, robot.stone
    ratios = np.zeros(5)
    total, footprint = 0.0, 0.0
    stone_height, gaps = 0.0, [np.inf]
    e = np.array(throw.velocity) / max(throw.speed, 1e-300)
    release_xy: np.ndarray | None = None
    bounded = ~robot.arm_continuous
    lower, upper = robot.arm_lower[bounded], robot.arm_upper[bounded]
    mid, half = 0.5 * (lower + upper), 0.5 * (upper - lower)
    for part in parts:
        n = max(samples, 10 * len(part.sample_times()))
        ts = np.linspace(part.t0, part.t1, n)
        s = sample_part(robot, part, throw, ts)
        total = max(total, float(np.max(s.traction_force_n)) / spec.traction_limit_n)
        footprint = max(footprint, float(np.max(np.abs(s.footprint_y_m))))
        part_ratios = [
            np.max(s.wheel_traction_ratio),
            np.max(np.abs(s.wheel_speed_m_s)) / spec.max_wheel_speed_m_s,
            np.max(np.abs(s.arm_q[:, bounded] - mid) / half),
            np.max(np.abs(s.arm_dq) / robot.arm_velocity_limit),
            np.max(np.abs(s.arm_torque_n_m) / robot.arm_torque_limit),
        ]
        ratios = np.maximum(ratios, part_ratios)
        if part.held:
            stone_height = max(stone_height, float(np.max(np.abs(s.stone_xyz_m[:, 2]))))
            release_xy = s.stone_xyz_m[-1, :2]
            v_rel = s.stone_velocity_m_s[-1]
            spin_rel = float(s.stone_spin_rad_s[-1])
            t_release = part.t1
        else:
            dt = np.clip(ts - t_release, 0.0, throw.speed / stone.deceleration_m_s2)
            glide = throw.speed * dt - 0.5 * stone.deceleration_m_s2 * dt * dt
            free_stone = release_xy + np.outer(glide, e)
            gaps.append(float(np.min((free_stone - s.stone_xyz_m[:, :2]) @ e)))
    assert release_xy is not None  # the push part holds the stone until the release
    heading_err = np.arctan2(v_rel[1], v_rel[0]) - throw.heading
    traction, wheel_speed, joint_position, joint_velocity, joint_torque = map(float, ratios)
    return PlanCheck(
        traction,
        wheel_speed,
        joint_position,
        joint_velocity,
        joint_torque,
        float(np.hypot(*(release_xy - [throw.x0, throw.y0]))),
        float(abs(np.hypot(v_rel[0], v_rel[1]) - throw.speed)),
        float(abs(np.arctan2(np.sin(heading_err), np.cos(heading_err)))),
        stone_height,
        float(min(gaps)),
        total,
        sheet.half_width_m - footprint,
        abs(spin_rel - throw.spin),
    )
