"""The whole throw: push (optimised), release, braking and arm retraction (TOPPRA), as one plan.

:func:`plan_throw` is the one public verb. It checks the necessary conditions
(:mod:`planning.feasibility`), optimises the push (:mod:`planning.optimize`), then appends

* braking: after the release the base decelerates straight along phi0 at a constant rate chosen
  so that the most loaded wheel uses ``BRAKE_TRACTION_FRACTION`` of the traction its load
  allows (:mod:`planning.wheels`; arm held in the grasp configuration, stone gone), until it
  stops; the stone glides on ahead, so the gap grows;
* retraction: with the base at rest, the arm lifts the open hand ``RETRACT_LIFT_M`` straight up
  from the handle through IK waypoints, retimed by TOPPRA under the URDF's velocity and torque
  limits and ``ARM_ACCELERATION_LIMIT_RAD_S2`` (the URDF gives no acceleration limit).

:meth:`ThrowPlan.check` re-evaluates the plan from its segments, densely, with Pinocchio (not
the optimiser's twin) and reports the largest ratio to every limit, the release errors and how
far the base's footprint stays from the side lines.

Every throw :func:`planning.feasibility.check_throw` accepts (with the optimiser's margin and
side clearance, as :class:`ThrowPlanner` calls it) has a feasible push, and the planner keeps
trying until it has solved it: a :class:`ThrowPlanner` remembers the pushes it solved and starts
each new one from the solution of the nearest throw it has (warm start); if that fails, or there
is none, it solves from the straight-push start (cold); if the cold solve fails too and a
neighbour exists, from the neighbour. Only when all of them fail does it raise PlanningFailed.

The robot stands on the sheet from start to stop: the feasibility check keeps its footprint
within the side lines at the start, at the release and where the braking ends (the push and the
braking are straight), the optimiser at every knot; behind the bottom line it stands partly at
the start (see :mod:`planning.feasibility`).
"""

from __future__ import annotations

import dataclasses
import math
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
    Segment,
    check_segments,
    sample_series,
)
from planning.feasibility import BRAKE_TRACTION_FRACTION, check_throw
from planning.optimize import (
    SOLVERS,
    OptimizerOptions,
    PlanningRobot,
    PushOptimizer,
    PushSolution,
    check_push_speed,
)
from planning.plan_file import save_plan_file
from planning.retime import JointLimits, RetimedSegment, retime_path
from planning.states import LineState, push_length_m
from planning.wrist import WRIST_JOINT
from robots.angles import q_from_angles, v_from_angle_rates
from robots.errors import InfeasibleThrow, InvalidParameter, PlanningFailed
from robots.ik import solve_handle_ik
from robots.model import STONE_FRAME, build_arm_model
from robots.params import PAPER_ROBOT, RobotSpec
from robots.trajectory import ReleaseState, Trajectory
from sim.params import PAPER_SHEET, PAPER_STONE, Sheet, Stone, require_sheet, require_stone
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
    "WRIST_FOLLOW_GAP_M",
]

RETRACT_LIFT_M = 0.15
"""Height in [m] the hand lifts above the handle after the release."""
ARM_ACCELERATION_LIMIT_RAD_S2 = 2.0
"""Joint acceleration limit in [rad/s^2] for the arm's retimed motions (an assumption)."""
WRIST_FOLLOW_GAP_M = 0.15
"""How far [m] the released stone glides ahead of the hand before a turning wrist slows: the
open fingers keep turning with the handle until they are clear of it."""
_BRAKE_KNOTS = 20
_NEIGHBOUR_SCALES = np.array([1.0, 0.1])
"""Scales of the two numbers the scaled push problem depends on (:mod:`planning.optimize`):
ln(w_T d^2 / U0^4), the time weight against the effort, and U0^2 / (2 d a_max), the share of
the straight push's acceleration limit a constant acceleration uses. The planner warm-starts
from the solved throw nearest in these."""
DEFAULT_OPTIONS = OptimizerOptions()
"""The optimiser settings :func:`plan_throw` uses unless told otherwise."""
PLAN_ICES = ("paper", "paper_curl")
"""The ices of the paper's sheet (:mod:`sim.ice.presets`): the choices of the plan, best-shot
and studio commands' ``--ice``."""
SPIN_NLP_KNOTS, SPIN_NLP_SOLVER = 30, "fatrop"
"""What a planner with the arm fixed changes in its options for the straight push of a throw
with spin (the wrist's NLP, ``arm="wrist"``): 30 intervals, solved by fatrop (Ipopt where fatrop
fails). Its evaluations cost about twice the fixed arm's per interval, and fatrop's stage-wise
linear algebra costs a fraction of Ipopt's: cold solves of about 10 ms (``bench_spin``), each
plan densely checked like any other."""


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
        ice: The name of the ice the released stone glides on (:func:`sim.ice.get_ice`); the
            push does not depend on it, the stone's path after the release does.
    """

    throw: Throw
    start_state: LineState
    throw_state: LineState
    trajectory: Trajectory
    push: PushSolution
    retract: RetimedSegment
    segments: tuple[tuple[str, float, float], ...]
    _parts: tuple[Segment, ...] = dataclasses.field(repr=False, default=())
    _planner: Any = dataclasses.field(repr=False, default=None)
    ice: str = "paper"

    @property
    def release_time_s(self) -> float:
        """Release time in [s] from the start of the push."""
        return self.trajectory.release_time_s

    @property
    def release_spin_rad_s(self) -> float:
        """The stone's planned spin at the release [rad/s]: the base's yaw rate plus the
        wrist's rate (:mod:`planning.wrist`)."""
        return float(self.push.base_rate[-1, 2] + self.push.arm_dq[-1, WRIST_JOINT])

    @property
    def release(self) -> ReleaseState:
        """The stone's planned state at the release."""
        return self.trajectory.release

    @property
    def solver(self):
        """The push optimiser's :class:`~planning.optimize.SolverStats`."""
        return self.push.stats

    def check(self, samples_per_segment: int = 2000) -> PlanCheck:
        """Re-sample every segment densely and report limit ratios, release errors and the
        footprint's margin to the side lines."""
        p = self._planner
        return check_segments(p.robot, self._parts, self.throw, samples_per_segment, p.sheet)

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
        parts: tuple[Segment, ...] = self._parts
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
            "ice": self.ice,
        }

    def save(self, path: str | os.PathLike, approach: RetimedSegment | None = None) -> str:
        """Write the plan file (docs/design.md, section 8) and return its path.

        Args:
            path: Destination file name (``.npz`` appended if missing).
            approach: The arm's approach before the push (:mod:`planning.approach`), stored to
                end where the push starts; None for none.
        """
        return save_plan_file(
            path,
            self.trajectory,
            self.meta(),
            spin=self.throw.spin,
            ice=self.ice,
            approach=approach,
        )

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
        series: LimitSeries | None = None,
        stones: Sequence[tuple[float, float, str]] = (),
        title: str = "",
    ) -> str:
        """Write the plan's figure (sheet, speeds, traction, wheel and joint speeds against their
        limits; see :func:`planning.plan_plot.plot_plan`) and return its path."""
        from planning.plan_plot import plot_plan

        return plot_plan(self, path, approach=approach, series=series, stones=stones, title=title)

    def glide(self, layout_xy=()):
        """The released stone's glide to rest on the plan's ice with its planned spin, among
        resting stones at ``layout_xy`` (M, 2) [m] (a :class:`sim.multistone.SimulationResult`,
        the thrown stone first)."""
        from sim.ice import get_ice
        from sim.multistone import simulate_throw

        rel = self.release
        released = Throw(rel.x_m, rel.y_m, rel.speed_m_s, rel.heading_rad, self.release_spin_rad_s)
        return simulate_throw(released, layout_xy, self.sheet, self.stone, ice=get_ice(self.ice))

    def glide_track(self, samples: int = 600):
        """The released stone's glide on the plan's ice with its spin (a
        :class:`~sim.view_plan.GlideTrack`, the turn integrated from the spin); None for the
        paper's ice without spin (the straight glide, no turning)."""
        if self.ice == "paper" and self.throw.spin == 0.0:
            return None
        from sim.view_plan import GlideTrack

        result = self.glide()
        t = np.linspace(0.0, float(result.rest_time_s), int(samples))
        spin = result.sample_spin(t)[:, 0]
        turn = np.concatenate([[0.0], np.cumsum(0.5 * (spin[1:] + spin[:-1]) * np.diff(t))])
        return GlideTrack(t, result.sample(t)[:, 0], turn)

    def to_html(
        self,
        path: str | os.PathLike,
        *,
        approach: RetimedSegment | None = None,
        stones_xy: Sequence[Sequence[float]] = (),
    ):
        """Write the plan's meshcat animation as a standalone HTML file (the robot from the
        trajectory, the stone held until the release then gliding to rest on the plan's ice,
        turning with its spin); return its :class:`~sim.view_plan.PlanAnimation`."""
        from sim.view_plan import export_plan_html

        return export_plan_html(
            path,
            self.trajectory,
            approach_t_s=None if approach is None else approach.t - approach.duration_s,
            approach_arm_q=None if approach is None else approach.q,
            stones_xy=stones_xy,
            sheet=self.sheet,
            stone=self.stone,
            glide=self.glide_track(),
        )


class ThrowPlanner:
    """Builds the push optimiser once and plans throws with it.

    The planner keeps the last ``memory`` pushes it solved; a new throw starts from the nearest
    of them (in the two numbers the scaled push problem depends on, see ``_NEIGHBOUR_SCALES``),
    falling back to a cold start if that warm start fails.

    Args:
        spec: Platform parameters.
        sheet: Sheet geometry.
        stone: Stone parameters.
        options: Optimiser settings.
        memory: How many solved pushes to keep for warm starts (0: always solve cold).
        spin_solver: The solver of the straight push of a throw with spin when the arm is
            fixed (:data:`SPIN_NLP_SOLVER` unless given: ``"ipopt"`` or ``"fatrop"``); a curved
            push, and a planner whose options already turn the wrist, use ``options.solver``.
    """

    def __init__(
        self,
        spec: RobotSpec = PAPER_ROBOT,
        sheet: Sheet = PAPER_SHEET,
        stone: Stone = PAPER_STONE,
        options: OptimizerOptions = DEFAULT_OPTIONS,
        memory: int = 256,
        spin_solver: str = SPIN_NLP_SOLVER,
    ):
        _check_planner_arguments(spec, sheet, stone, options, spin_solver)
        self.spin_solver = spin_solver
        self.robot = PlanningRobot(spec, stone)
        self.sheet, self.options = sheet, options
        self.optimizer = PushOptimizer(self.robot, sheet, options)
        self._optimizers: dict[tuple[str, bool], PushOptimizer] = {
            (options.arm, options.push == "curved"): self.optimizer
        }
        self.limits = self.robot.limits
        self.arm = build_arm_model(spec, payload=None, geometry=False)
        self.arm_data = self.arm.model.createData()
        self.arm_limits = JointLimits.from_model(self.arm.model, ARM_ACCELERATION_LIMIT_RAD_S2)
        self._retract = self._retract_path()
        self._brake_rate = float(self.limits.brake_deceleration_m_s2 or 0.0)
        if int(memory) < 0:
            raise InvalidParameter("memory", memory, ">= 0")
        self.memory = int(memory)
        self._solved: list[tuple[np.ndarray, PushSolution]] = []

    def check(self, throw: Throw, straight_start: bool = True):
        """:func:`planning.feasibility.check_throw` with the optimiser's traction margin and side
        clearance (the wheel-speed limit exactly: see :mod:`planning.feasibility`);
        ``straight_start`` False for a curved push (its start is the optimiser's).

        Returns:
            The throw's :class:`~planning.feasibility.PushRequirements`.

        Raises:
            InfeasibleThrow: for the first violated bound.
        """
        o = self.options
        return check_throw(
            throw,
            self.limits,
            self.sheet,
            self.robot.stone,
            margin=o.margin,
            side_clearance_m=o.side_clearance_m,
            wheel_speed_margin=0.0,
            straight_start=straight_start,
        )

    def curves(self, throw: Throw) -> bool:
        """Check ``throw`` and say whether its push curves: with ``options.push == "auto"``
        (the default) a throw whose straight start (eq 31) puts the stone or the robot off the
        sheet is pushed along a curve instead; ``"straight"`` never curves (the paper's push),
        ``"curved"`` always does.

        Raises:
            InfeasibleThrow: for the first violated bound (of the curved push's conditions
                where the straight start was the only one that failed).
        """
        return self._curve_refusal(throw)[0]

    def _curve_refusal(self, throw: Throw) -> tuple[bool, InfeasibleThrow | None]:
        """:meth:`curves`, and the straight push's refusal that made the push curve (if any)."""
        push = self.options.push
        if push == "curved":
            self.check(throw, straight_start=False)
            return True, None
        try:
            self.check(throw)
        except InfeasibleThrow as e:
            if push == "straight" or e.bound != "start_point_on_sheet":
                raise
            self.check(throw, straight_start=False)
            return True, e
        return False, None

    def optimizer_for(self, throw: Throw, curved: bool | None = None) -> PushOptimizer:
        """The push optimiser for ``throw``: the planner's own, or the same NLP with the wrist
        turning (a throw with spin on a planner with the arm fixed, ``arm="wrist"``, with
        :data:`SPIN_NLP_KNOTS` and the planner's ``spin_solver`` for a straight push) or with the
        push curved (``curved``; None: as the planner's options say), each built on first use
        (about two seconds).

        Raises:
            InvalidParameter: for a throw with spin and ``options.arm == "free"`` (the free
                arm's NLP does not fix the hand's yaw rate at the release).
        """
        arm = self.options.arm
        if throw.spin != 0.0 and arm == "fixed":
            arm = "wrist"
        if throw.spin != 0.0 and arm == "free":
            raise InvalidParameter(
                "options.arm", "free", "'fixed' or 'wrist' to plan a throw with spin"
            )
        curved = self.options.push == "curved" if curved is None else bool(curved)
        key = (arm, curved)
        if key not in self._optimizers:
            push = "curved" if curved else "straight"
            options = dataclasses.replace(self.options, arm=arm, push=push)
            if arm != self.options.arm and not curved:
                options = dataclasses.replace(
                    options, n_knots=SPIN_NLP_KNOTS, solver=self.spin_solver
                )
            self._optimizers[key] = PushOptimizer(self.robot, self.sheet, options)
        return self._optimizers[key]

    def _features(self, throw: Throw) -> np.ndarray:
        d, u0 = push_length_m(throw, self.sheet), throw.speed
        weight = np.log(self.options.time_weight * d * d / u0**4)
        share = u0 * u0 / (2.0 * d * self.optimizer.straight_accel_max_m_s2)
        if throw.spin == 0.0 and self.options.arm != "wrist":
            return np.array([weight, share]) / _NEIGHBOUR_SCALES
        # the wrist's scaled end rate omega0 d / U0 is the third number of its NLP
        return np.array([weight, share, throw.spin * d / u0]) / np.r_[_NEIGHBOUR_SCALES, 0.1]

    def nearest_solved(self, throw: Throw, curved: bool | None = None) -> PushSolution | None:
        """The remembered push of the same NLP (:meth:`optimizer_for`) whose throw is nearest
        to ``throw`` (None if none is)."""
        z = self._features(throw)
        nlp = self.optimizer_for(throw, curved).name
        same = [(f, push) for f, push in self._solved if push.nlp == nlp]
        if not same:
            return None
        distances = [float(np.sum((f - z) ** 2)) for f, _ in same]
        return same[int(np.argmin(distances))][1]

    def _remember(self, throw: Throw, push: PushSolution) -> None:
        if self.memory == 0:
            return
        self._solved.append((self._features(throw), push))
        del self._solved[: max(0, len(self._solved) - self.memory)]

    def solve_push(
        self,
        throw: Throw,
        warm_start: ThrowPlan | PushSolution | None = None,
        curved: bool | None = None,
    ) -> PushSolution:
        """Optimise the push of an accepted throw: warm, then cold, then from the neighbour
        (with Ipopt; fatrop takes no warm start: one cold solve, Ipopt's if fatrop fails).

        Args:
            throw: A throw that passed :meth:`check` (or, curved, its curved conditions).
            warm_start: The solution to start from; None for the nearest remembered one.
            curved: Whether the push curves (:meth:`curves`); None as the options say.

        Raises:
            PlanningFailed: if every start fails (the last solver statistics attached).
        """
        if isinstance(warm_start, ThrowPlan):
            warm_start = warm_start.push
        optimizer = self.optimizer_for(throw, curved)
        nearest = self.nearest_solved(throw, curved)
        first = warm_start if warm_start is not None else nearest
        starts: list[PushSolution | None] = [first, None] if first is not None else [None]
        if nearest is not None and nearest is not first:
            starts.append(nearest)
        if optimizer.options.solver != "ipopt":  # fatrop starts every solve from its guess
            starts = [None]
        failures: list[PlanningFailed] = []
        for start in starts:
            try:
                push = optimizer.solve(throw, warm_start=start)
            except PlanningFailed as e:
                failures.append(e)
                continue
            if failures:
                push = dataclasses.replace(
                    push,
                    stats=dataclasses.replace(
                        push.stats, after_failures=push.stats.after_failures + len(failures)
                    ),
                )
            self._remember(throw, push)
            return push
        last = failures[-1]
        raise PlanningFailed(
            f"{last} (and {len(failures) - 1} other start(s) failed)", last.stats
        ) from last

    def _retract_path(self) -> RetimedSegment:
        return retract_path(self.robot, self.arm.model, self.arm_data, self.arm_limits)

    def plan(
        self,
        throw: Throw,
        warm_start: ThrowPlan | PushSolution | None = None,
        ice: str = "paper",
    ) -> ThrowPlan:
        """Plan ``throw`` (see :func:`plan_throw`); without ``warm_start`` the push starts from
        the nearest remembered solution, if any (see the class docstring). ``ice`` names the
        ice the released stone glides on (kept with the plan and in its file)."""
        throw = require_throw(throw)
        check_push_speed(throw)
        ice = _ice_name(ice)
        if warm_start is not None and not isinstance(warm_start, ThrowPlan | PushSolution):
            raise InvalidParameter(
                "warm_start", type(warm_start).__name__, "a ThrowPlan, a PushSolution or None"
            )
        curved, refusal = self._curve_refusal(throw)
        try:
            push = self.solve_push(throw, warm_start, curved)
        except PlanningFailed as e:
            if refusal is None:
                raise
            # the curved push was the fallback of a straight start off the sheet: none exists
            # either way, so the straight push's refusal stands, the curve's failure with it
            raise InfeasibleThrow(
                refusal.bound,
                refusal.value,
                refusal.limit,
                f"{refusal.detail}; and no curved push was found: "
                f"{e.stats.get('return_status', 'no convergence')}",
            ) from e
        grasp = self.robot.grasp.arm_angles_rad
        push_seg = KnotSegment(
            "push",
            push.t,
            np.hstack([push.base_pose, push.arm_q]),
            np.hstack([push.base_rate, push.arm_dq]),
            np.hstack([push.base_acc, push.arm_ddq]),
            held=True,
        )
        brake_seg = self._brake_segment(push, throw)
        turned = float(brake_seg.pos[-1, 3 + WRIST_JOINT] - grasp[WRIST_JOINT])
        retract_seg = RetractSegment(
            "retract", brake_seg.t1, brake_seg.pos[-1, :3], self._retract, turned
        )
        parts: tuple[Segment, ...] = (push_seg, brake_seg, retract_seg)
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
            ice,
        )

    def _brake_segment(self, push: PushSolution, throw: Throw) -> KnotSegment:
        """The braking after the release (module docstring): the base straight along phi0 at a
        constant deceleration until it stops; the arm in the grasp. A wrist turning at the
        release spin keeps turning with the released stone until the stone is
        ``WRIST_FOLLOW_GAP_M`` ahead of the hand (the fingers clear the turning handle), then
        slows to rest at ``ARM_ACCELERATION_LIMIT_RAD_S2``, the base at rest meanwhile if it has
        stopped. Knots: the braking's, and where the wrist starts slowing and stops; every
        interval's accelerations are constant, so the knots integrate exactly."""
        u0, phi = throw.speed, throw.heading
        e = np.array([np.cos(phi), np.sin(phi)])
        brake = self._brake_rate
        t_stop = u0 / brake
        knots = np.linspace(0.0, t_stop, _BRAKE_KNOTS + 1)
        spin = float(push.arm_dq[-1, WRIST_JOINT])
        slow, t_follow, t_turned = 0.0, 0.0, 0.0
        if spin != 0.0:
            glide = self.robot.stone.deceleration_m_s2
            t_follow = math.sqrt(2.0 * WRIST_FOLLOW_GAP_M / (brake - glide))
            t_turned = t_follow + abs(spin) / ARM_ACCELERATION_LIMIT_RAD_S2
            knots = np.unique(np.r_[knots, t_follow, t_turned])
            slow = -math.copysign(ARM_ACCELERATION_LIMIT_RAD_S2, spin)
        mid = 0.5 * (knots[1:] + knots[:-1])
        acc = np.zeros((mid.size, 9))
        acc[:, :2] = np.where(mid[:, None] < t_stop, -brake * e, 0.0)
        if spin != 0.0:
            acc[:, 3 + WRIST_JOINT] = np.where((mid > t_follow) & (mid < t_turned), slow, 0.0)
        pos = np.zeros((knots.size, 9))
        rate = np.zeros((knots.size, 9))
        pos[0] = np.r_[push.base_pose[-1], push.arm_q[-1]]
        rate[0, :2] = u0 * e
        rate[0, 3 + WRIST_JOINT] = spin
        for k, h in enumerate(np.diff(knots)):
            pos[k + 1] = pos[k] + rate[k] * h + 0.5 * acc[k] * h * h
            rate[k + 1] = rate[k] + acc[k] * h
        rate[-1] = 0.0  # at rest (the integration leaves round-off)
        return KnotSegment("brake", float(push.t[-1]) + knots, pos, rate, acc, held=False)

    def _trajectory(self, parts: Sequence[Segment], push: PushSolution, throw: Throw) -> Trajectory:
        times, poses, rates, qs, dqs = [], [], [], [], []
        for i, part in enumerate(parts):
            t = part.sample_times()
            if i > 0:
                t = t[1:]
            sample = part.evaluate(t)
            times.append(t)
            poses.append(sample.base_pose)
            rates.append(sample.base_rate)
            qs.append(sample.arm_q)
            dqs.append(sample.arm_dq)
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


def retract_path(
    robot: PlanningRobot, arm: pin.Model, arm_data: pin.Data, arm_limits: JointLimits
) -> RetimedSegment:
    """The arm's retraction after the release (see the module docstring), retimed by TOPPRA.

    It depends on the robot alone (its grasp, handle and arm), not on the throw.

    Args:
        robot: The planning robot (grasp configuration, the model without the stone for IK).
        arm: The arm's own Pinocchio model (fixed base, no stone).
        arm_data: A ``pin.Data`` of ``arm``.
        arm_limits: Its joint limits (``ARM_ACCELERATION_LIMIT_RAD_S2`` for the accelerations).
    """
    grasp = robot.grasp.arm_angles_rad
    waypoints, seed = [grasp], grasp
    handle = robot.spec.handle_position_in_base
    for lift in np.linspace(0.0, RETRACT_LIFT_M, 4)[1:]:
        target = pin.SE3(np.eye(3), handle + np.array([0.0, 0.0, lift]))
        seed = solve_handle_ik(robot.empty, target, seeds=[seed]).arm_angles_rad
        waypoints.append(seed)
    return retime_path(np.array(waypoints), arm, arm_data, arm_limits)


def _check_planner_arguments(spec, sheet, stone, options, spin_solver) -> None:
    """A planner's arguments of the right types (InvalidParameter naming the first that is
    not), before they key a cache or build anything."""
    if not isinstance(spec, RobotSpec):
        raise InvalidParameter("spec", type(spec).__name__, "a robots.params.RobotSpec")
    require_sheet(sheet)
    require_stone(stone)
    if not isinstance(options, OptimizerOptions):
        raise InvalidParameter("options", type(options).__name__, "an OptimizerOptions")
    if not isinstance(spin_solver, str) or spin_solver not in SOLVERS:
        raise InvalidParameter("spin_solver", spin_solver, f"one of {SOLVERS}")


@lru_cache(maxsize=4)
def _default_planner(
    spec: RobotSpec, sheet: Sheet, stone: Stone, options: OptimizerOptions, spin_solver: str
) -> ThrowPlanner:
    return ThrowPlanner(spec, sheet, stone, options, spin_solver=spin_solver)


def plan_throw(
    throw: Throw,
    *,
    spec: RobotSpec = PAPER_ROBOT,
    sheet: Sheet = PAPER_SHEET,
    stone: Stone = PAPER_STONE,
    options: OptimizerOptions = DEFAULT_OPTIONS,
    warm_start: ThrowPlan | None = None,
    ice: str = "paper",
    spin_solver: str = SPIN_NLP_SOLVER,
) -> ThrowPlan:
    """Plan the whole-body throw that releases the stone in the state ``throw`` (its spin
    given by the wrist, :mod:`planning.wrist`), to glide on the ice named ``ice``.

    The planner for (spec, sheet, stone, options, spin_solver: see :class:`ThrowPlanner`) is
    built on first use (about two seconds) and reused; it starts each push from the nearest
    throw it solved before (or cold), unless a previous plan is passed as ``warm_start``; a
    failed warm start falls back to a cold solve (see :class:`ThrowPlanner`).

    Raises:
        InfeasibleThrow: if a condition of :meth:`ThrowPlanner.check` fails (the bound is named).
        PlanningFailed: if the optimiser converges from no start.
        RetimingFailed: if the arm retraction cannot be retimed.
    """
    throw = require_throw(throw)
    _check_planner_arguments(spec, sheet, stone, options, spin_solver)
    planner = _default_planner(spec, sheet, stone, options, spin_solver)
    return planner.plan(throw, warm_start, ice)


def _ice_name(ice: str) -> str:
    """``ice`` if it names a registered ice model (:data:`sim.ice.ICE_MODELS`)."""
    from sim.ice import get_ice

    get_ice(ice)  # InvalidParameter naming the choices otherwise
    return str(ice)
