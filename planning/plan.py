"""The whole throw: push (optimised), release, braking and arm retraction (TOPPRA), as one plan.

:func:`plan_throw` is the one public verb. It checks the necessary conditions
(:mod:`planning.feasibility`), optimises the push (:mod:`planning.optimize`), then appends

* braking: after the release the base decelerates straight along phi0 at a constant rate chosen
  so that the wheel forces use ``BRAKE_TRACTION_FRACTION`` of the traction limit (arm held in the
  grasp configuration, stone gone), until it stops; the stone glides on ahead, so the gap grows;
* retraction: with the base at rest, the arm lifts the open hand ``RETRACT_LIFT_M`` straight up
  from the handle through IK waypoints, retimed by TOPPRA under the URDF's velocity and torque
  limits and ``ARM_ACCELERATION_LIMIT_RAD_S2`` (the URDF gives no acceleration limit).

:meth:`ThrowPlan.check` re-evaluates the plan from its segments, densely, with Pinocchio (not
the optimiser's twin) and reports the largest ratio to every limit and the release errors.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
import pinocchio as pin

from planning._checks import require_throw
from planning._segments import (
    KnotSegment,
    LimitSeries,
    PlanCheck,
    RetractSegment,
    check_segments,
    sample_series,
)
from planning.feasibility import RobotLimits, check_throw
from planning.optimize import OptimizerOptions, PlanningRobot, PushOptimizer, PushSolution
from planning.plan_file import save_plan_file
from planning.retime import JointLimits, RetimedSegment, retime_path
from planning.states import LineState
from planning.wheels import wheel_force_sum
from robots.angles import q_from_angles, v_from_angle_rates
from robots.errors import InvalidParameter
from robots.ik import solve_handle_ik
from robots.model import STONE_FRAME, build_arm_model
from robots.params import PAPER_ROBOT, RobotSpec
from robots.trajectory import ReleaseState, Trajectory
from sim.params import PAPER_SHEET, PAPER_STONE, Sheet, Stone
from sim.throw import Throw

__all__ = [
    "ThrowPlan",
    "ThrowPlanner",
    "plan_throw",
    "PlanCheck",
    "LimitSeries",
    "BRAKE_TRACTION_FRACTION",
    "RETRACT_LIFT_M",
    "ARM_ACCELERATION_LIMIT_RAD_S2",
]

BRAKE_TRACTION_FRACTION = 0.9
"""Fraction of the traction limit the constant braking deceleration uses."""
RETRACT_LIFT_M = 0.15
"""Height in [m] the hand lifts above the handle after the release."""
ARM_ACCELERATION_LIMIT_RAD_S2 = 2.0
"""Joint acceleration limit in [rad/s^2] for the arm's retimed motions (an assumption)."""
_BRAKE_KNOTS = 20
DEFAULT_OPTIONS = OptimizerOptions()
"""The optimiser settings :func:`plan_throw` uses unless told otherwise."""


@dataclass(frozen=True, eq=False)
class ThrowPlan:
    """A planned throw.

    Attributes:
        throw: The requested release state.
        start_state, throw_state: Base states at the start line (eq 31) and throw line (eq 30).
        trajectory: The whole time series (push, braking, retraction) with the release.
        push: The optimised push (knots and solver statistics).
        retract: The TOPPRA-retimed arm retraction.
        segments: (name, start [s], end [s]) of ``"push"``, ``"brake"``, ``"retract"``.
    """

    throw: Throw
    start_state: LineState
    throw_state: LineState
    trajectory: Trajectory
    push: PushSolution
    retract: RetimedSegment
    segments: tuple[tuple[str, float, float], ...]
    _parts: tuple = dataclasses.field(repr=False, default=())
    _planner: Any = dataclasses.field(repr=False, default=None)

    @property
    def release_time_s(self) -> float:
        """Release time in [s] from the start of the push."""
        return self.trajectory.release_time_s

    @property
    def release(self) -> ReleaseState:
        """The stone's planned state at the release."""
        return self.trajectory.release

    @property
    def solver(self):
        """The push optimiser's :class:`~planning.optimize.SolverStats`."""
        return self.push.stats

    def check(self, samples_per_segment: int = 2000) -> PlanCheck:
        """Re-sample every segment densely and report limit ratios and release errors."""
        return check_segments(self._planner.robot, self._parts, self.throw, samples_per_segment)

    def series(
        self, samples_per_segment: int = 400, approach: RetimedSegment | None = None
    ) -> LimitSeries:
        """Traction, wheel speeds, arm joint speeds and torques over time, for plots.

        Args:
            samples_per_segment: Uniform samples per segment (>= 2).
            approach: An arm-only motion before the push (see :mod:`planning.approach`); if
                given it becomes a first segment ``"approach"`` at negative times, ending at 0
                [s], with the base at rest at the start-line state.
        """
        if int(samples_per_segment) < 2:
            raise InvalidParameter("samples_per_segment", samples_per_segment, ">= 2")
        parts = self._parts
        if approach is not None:
            start = self.trajectory.base_pose[0]
            first = RetractSegment("approach", -approach.duration_s, start, approach)
            parts = (first, *parts)
        return sample_series(self._planner.robot, parts, self.throw, int(samples_per_segment))

    def meta(self) -> dict[str, Any]:
        """The planning parameters as a JSON-serialisable dict (stored in plan files)."""
        p = self._planner
        return {
            "throw": self.throw.as_dict(),
            "start_state": self.start_state.as_dict(),
            "throw_state": self.throw_state.as_dict(),
            "solver": self.solver.as_dict(),
            "segments": [list(s) for s in self.segments],
            "options": dataclasses.asdict(p.options),
            "robot": dataclasses.asdict(p.robot.spec),
            "sheet": dataclasses.asdict(p.sheet),
            "stone": dataclasses.asdict(p.robot.stone),
        }

    def save(self, path: str | os.PathLike) -> str:
        """Write the plan file (docs/design.md, section 8) and return its path."""
        return save_plan_file(path, self.trajectory, self.meta())

    @property
    def sheet(self) -> Sheet:
        """The sheet the throw was planned on."""
        return self._planner.sheet

    @property
    def stone(self) -> Stone:
        """The stone the robot throws."""
        return self._planner.robot.stone

    def plot(
        self,
        path: str | os.PathLike,
        *,
        approach: RetimedSegment | None = None,
        stones: Sequence[tuple[float, float, str]] = (),
        title: str = "",
    ) -> str:
        """Write the plan's figure (sheet, speeds, traction, wheel and joint speeds against their
        limits; see :func:`planning.plan_plot.plot_plan`) and return its path."""
        from planning.plan_plot import plot_plan

        return plot_plan(self, path, approach=approach, stones=stones, title=title)

    def to_html(
        self,
        path: str | os.PathLike,
        *,
        approach: RetimedSegment | None = None,
        stones_xy: Sequence[Sequence[float]] = (),
    ):
        """Write the plan's meshcat animation as a standalone HTML file (the robot from the
        trajectory, the stone held until the release then gliding to rest); return its
        :class:`~sim.view_plan.PlanAnimation`."""
        from sim.view_plan import export_plan_html

        return export_plan_html(
            path,
            self.trajectory,
            approach_t_s=None if approach is None else approach.t - approach.duration_s,
            approach_arm_q=None if approach is None else approach.q,
            stones_xy=stones_xy,
            sheet=self.sheet,
            stone=self.stone,
        )


class ThrowPlanner:
    """Builds the push optimiser once and plans throws with it.

    Args:
        spec: Platform parameters.
        sheet: Sheet geometry.
        stone: Stone parameters.
        options: Optimiser settings.
    """

    def __init__(
        self,
        spec: RobotSpec = PAPER_ROBOT,
        sheet: Sheet = PAPER_SHEET,
        stone: Stone = PAPER_STONE,
        options: OptimizerOptions = DEFAULT_OPTIONS,
    ):
        self.robot = PlanningRobot(spec, stone)
        self.sheet, self.options = sheet, options
        self.optimizer = PushOptimizer(self.robot, sheet, options)
        self.limits = RobotLimits(
            self.robot.mass_kg,
            spec.handle_distance_m,
            spec.max_wheel_speed_m_s,
            spec.traction_limit_n,
        )
        self.arm = build_arm_model(spec, payload=None, geometry=False)
        self.arm_data = self.arm.model.createData()
        self.arm_limits = JointLimits.from_model(self.arm.model, ARM_ACCELERATION_LIMIT_RAD_S2)
        self._retract = self._retract_path()
        self._brake_rate = self._brake_deceleration()

    def _retract_path(self) -> RetimedSegment:
        grasp = self.robot.grasp.arm_angles_rad
        waypoints, seed = [grasp], grasp
        handle = self.robot.spec.handle_position_in_base
        for lift in np.linspace(0.0, RETRACT_LIFT_M, 4)[1:]:
            target = pin.SE3(np.eye(3), handle + np.array([0.0, 0.0, lift]))
            seed = solve_handle_ik(self.robot.empty, target, seeds=[seed]).arm_angles_rad
            waypoints.append(seed)
        return retime_path(np.array(waypoints), self.arm.model, self.arm_data, self.arm_limits)

    def _brake_deceleration(self) -> float:
        """Constant deceleration [m/s^2] using BRAKE_TRACTION_FRACTION of the traction limit."""
        model = self.robot.empty.model
        plain = np.r_[0.0, 0.0, 0.0, self.robot.grasp.arm_angles_rad]
        q = q_from_angles(model, plain)
        data = model.createData()
        a = np.zeros(model.nv)
        a[0] = -1.0
        g = pin.rnea(model, data, q, np.zeros(model.nv), np.zeros(model.nv))
        tau = pin.rnea(model, data, q, np.zeros(model.nv), a) - g
        per_unit = wheel_force_sum(self.robot.contacts_xy, tau[0], tau[1], tau[2])
        return BRAKE_TRACTION_FRACTION * self.robot.spec.traction_limit_n / per_unit

    def plan(self, throw: Throw, warm_start: ThrowPlan | PushSolution | None = None) -> ThrowPlan:
        """Plan ``throw`` (see :func:`plan_throw`)."""
        throw = require_throw(throw)
        check_throw(throw, self.limits, self.sheet, self.robot.stone)
        if isinstance(warm_start, ThrowPlan):
            warm_start = warm_start.push
        push = self.optimizer.solve(throw, warm_start=warm_start)
        grasp = self.robot.grasp.arm_angles_rad
        t_rel = float(push.t[-1])
        push_seg = KnotSegment(
            "push",
            push.t,
            np.hstack([push.base_pose, push.arm_q]),
            np.hstack([push.base_rate, push.arm_dq]),
            np.hstack([push.base_acc, push.arm_ddq]),
            held=True,
        )
        # braking: straight along phi0 at constant deceleration, arm fixed
        u0, phi = throw.speed, throw.heading
        e = np.array([np.cos(phi), np.sin(phi)])
        t_stop = u0 / self._brake_rate
        tb = np.linspace(0.0, t_stop, _BRAKE_KNOTS + 1)
        s = u0 * tb - 0.5 * self._brake_rate * tb**2
        end_pose = push.base_pose[-1]
        pose = np.column_stack([end_pose[:2] + np.outer(s, e), np.full(tb.size, end_pose[2])])
        rate = np.column_stack([np.outer(u0 - self._brake_rate * tb, e), np.zeros(tb.size)])
        acc = np.tile(np.r_[-self._brake_rate * e, 0.0], (_BRAKE_KNOTS, 1))
        arm = np.tile(grasp, (tb.size, 1))
        brake_seg = KnotSegment(
            "brake",
            t_rel + tb,
            np.hstack([pose, arm]),
            np.hstack([rate, np.zeros_like(arm)]),
            np.hstack([acc, np.zeros((_BRAKE_KNOTS, 6))]),
            held=False,
        )
        t_ret = t_rel + t_stop
        retract_seg = RetractSegment("retract", t_ret, pose[-1], self._retract)
        parts = (push_seg, brake_seg, retract_seg)
        trajectory = self._trajectory(parts, push, throw)
        segments = tuple((p.name, p.t0, p.t1) for p in parts)
        return ThrowPlan(
            throw,
            push.start_state,
            push.throw_state,
            trajectory,
            push,
            self._retract,
            segments,
            parts,
            self,
        )

    def _trajectory(self, parts, push: PushSolution, throw: Throw) -> Trajectory:
        times, poses, rates, qs, dqs = [], [], [], [], []
        for i, part in enumerate(parts):
            t = part.sample_times()
            if i > 0:
                t = t[1:]
            pose, rate, _, q, dq, _ = part.evaluate(t)
            times.append(t)
            poses.append(pose)
            rates.append(rate)
            qs.append(q)
            dqs.append(dq)
        model, data = self.robot.held.model, self.robot.held.model.createData()
        frame = model.getFrameId(STONE_FRAME)
        stone_xy = []
        for pose, q in zip(push.base_pose, push.arm_q, strict=True):
            pin.framesForwardKinematics(model, data, q_from_angles(model, np.r_[pose, q]))
            stone_xy.append(data.oMf[frame].translation[:2].copy())
        plain = np.r_[push.base_pose[-1], push.arm_q[-1]]
        qp = q_from_angles(model, plain)
        vp = v_from_angle_rates(model, plain, np.r_[push.base_rate[-1], push.arm_dq[-1]])
        pin.forwardKinematics(model, data, qp, vp)
        pin.updateFramePlacements(model, data)
        vel = pin.getFrameVelocity(model, data, frame, pin.LOCAL_WORLD_ALIGNED).linear
        release_x, release_y = stone_xy[-1]
        release = ReleaseState(
            release_x, release_y, float(np.hypot(*vel[:2])), float(np.arctan2(vel[1], vel[0]))
        )
        return Trajectory(
            t=np.concatenate(times),
            base_pose=np.vstack(poses),
            arm_q=np.vstack(qs),
            stone_xy=np.array(stone_xy),
            release_time_s=float(push.t[-1]),
            release=release,
            base_velocity=np.vstack(rates),
            arm_dq=np.vstack(dqs),
        )


@lru_cache(maxsize=4)
def _default_planner(
    spec: RobotSpec, sheet: Sheet, stone: Stone, options: OptimizerOptions
) -> ThrowPlanner:
    return ThrowPlanner(spec, sheet, stone, options)


def plan_throw(
    throw: Throw,
    *,
    spec: RobotSpec = PAPER_ROBOT,
    sheet: Sheet = PAPER_SHEET,
    stone: Stone = PAPER_STONE,
    options: OptimizerOptions = DEFAULT_OPTIONS,
    warm_start: ThrowPlan | None = None,
) -> ThrowPlan:
    """Plan the whole-body throw that releases the stone in the state ``throw``.

    The planner for (spec, sheet, stone, options) is built on first use (about a second) and
    reused. Pass a previous plan as ``warm_start`` to re-solve from it.

    Raises:
        InfeasibleThrow: if a necessary condition fails (the bound is named).
        PlanningFailed: if the optimiser does not converge.
        RetimingFailed: if the arm retraction cannot be retimed.
    """
    throw = require_throw(throw)
    planner = _default_planner(spec, sheet, stone, options)
    return planner.plan(throw, warm_start)
