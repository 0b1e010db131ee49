"""The dense check of a plan read from its file: the segments rebuilt from the samples and meta.

A plan file (:mod:`planning.plan_file`) holds the samples a robot executes and the parameters
the plan was made with, not the plan's segments. :func:`check_plan_file` rebuilds them and runs
the dense check of :meth:`planning.plan.ThrowPlan.check`
(:func:`planning._segments.check_segments`) on the robot, stone and sheet of the file's
``meta``, against its ``throw``:

* the push and the braking (``meta["segments"]`` names their times, which are samples of the
  file) have constant accelerations between their samples (their knots): the samples give the
  positions and rates there, and each interval's acceleration follows from the rates at its
  two ends, (v_(k+1) - v_k) / h, exact but for round-off;
* the retraction is the arm's motion of :func:`planning.plan.retract_path`, which depends on the
  robot alone: it is rebuilt from the robot model, with the base at rest where the file's
  retraction samples hold it (and the wrist turned as the braking left it, after a throw with
  spin);
* the approach before the push (format version 2, optional) is the arm's motion of
  :func:`planning.approach.approach_segment` from the home in its first sample, which depends on
  the robot and that home alone: it is rebuilt the same way (:func:`plan_file_approach`), with
  the base at rest at the plan's first pose. It must end where the push starts. The check
  verifies it but leaves it out of the :class:`~planning._segments.PlanCheck`, as
  :meth:`planning.plan.ThrowPlan.check` does.

The file's samples must be that motion: positions that the rates and constant accelerations
join within ``MOTION_TOL`` (a file whose positions and rates disagree does not say what happens
between its samples), and retraction (and approach) samples on the rebuilt motion within the
same tolerance. Otherwise, or without the velocities or the meta a check needs,
:class:`~robots.errors.PlanFileError` says what is missing or inconsistent. Limits the samples
violate are what the check reports, not errors.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from planning._segments import KnotSegment, PlanCheck, RetractSegment, Segment, check_segments
from planning.optimize import PlanningRobot
from planning.plan import ARM_ACCELERATION_LIMIT_RAD_S2, retract_path
from planning.retime import JointLimits, RetimedSegment
from planning.wheels import wheel_loads
from planning.wrist import WRIST_JOINT
from robots.angles import a_from_angle_accelerations, q_from_angles, v_from_angle_rates
from robots.errors import InvalidParameter, PlanFileError, RetimingFailed
from robots.model import STONE_FRAME, build_arm_model
from robots.params import RobotSpec
from sim.params import GRAVITY, Sheet, Stone
from sim.throw import Throw

if TYPE_CHECKING:
    from planning.plan_file import PlanFile

__all__ = [
    "MOTION_TOL",
    "check_plan_file",
    "plan_file_segments",
    "plan_file_approach",
    "planned_wheel_loads",
]

MOTION_TOL = 1e-6
"""Largest disagreement, in [m] or [rad] for positions and [m/s] or [rad/s] for rates, between
a file's samples and the motion rebuilt from them (and in [s] between the retraction's end and
the file's last sample). A planned file's disagree by round-off (about 1e-15); anything that
moves the robot measurably is far above."""
_SEGMENTS = ("push", "brake", "retract")
"""The segments of a plan, in time order (:meth:`planning.plan.ThrowPlan.meta`)."""
_TIME_TOL_S = 1e-9
"""Largest distance [s] between a segment's start or end in ``meta`` and the file's sample."""


def _refused(reason: str) -> PlanFileError:
    return PlanFileError(f"cannot check the plan file: {reason}")


def _parameters(meta: Mapping[str, Any], key: str, kind: type) -> Any:
    """``kind(**meta[key])``, or PlanFileError naming what is missing or invalid."""
    value = meta.get(key)
    if not isinstance(value, dict):
        raise _refused(f"its meta has no {key!r} object (the {kind.__name__} it was planned with)")
    try:
        return kind(**value)
    except (TypeError, ValueError, OverflowError) as e:  # InvalidParameter is a ValueError
        raise _refused(f"its meta's {key!r} is not a valid {kind.__name__}: {e}") from e


def _boundaries(meta: Mapping[str, Any], t: np.ndarray) -> list[int]:
    """Sample indices of the push's start and of the ends of the push, braking and retraction."""
    segments = meta.get("segments")
    spans = []
    for name, segment in zip(
        _SEGMENTS, segments if isinstance(segments, list) else [], strict=False
    ):
        numbers = segment[1:] if isinstance(segment, list) and segment[:1] == [name] else []
        if len(numbers) != 2 or not all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in numbers
        ):
            break
        spans.append((float(numbers[0]), float(numbers[1])))
    if not isinstance(segments, list) or len(segments) != len(_SEGMENTS) or len(spans) != 3:
        raise _refused(
            f"its meta's 'segments' are not {list(_SEGMENTS)}, each [name, start [s], end [s]]"
        )
    if any(abs(spans[i][0] - spans[i - 1][1]) > _TIME_TOL_S for i in range(1, len(spans))):
        raise _refused("its meta's segments do not follow one another")
    index = []
    for mark in (spans[0][0], *(end for _, end in spans)):
        i = int(np.argmin(np.abs(t - mark)))
        if abs(t[i] - mark) > _TIME_TOL_S:
            raise _refused(f"the segment boundary {mark:.9g} s is not one of its sample times")
        index.append(i)
    if index[0] != 0 or index[-1] != t.size - 1 or np.any(np.diff(index) < 1):
        raise _refused("its meta's segments do not span its samples from the first to the last")
    return index


def _knots(name: str, t, pos, rate, held: bool) -> KnotSegment:
    """The constant-acceleration segment through the samples (positions and rates at knots)."""
    h = np.diff(t)[:, None]
    joined = pos[:-1] + 0.5 * h * (rate[:-1] + rate[1:])
    gap = float(np.max(np.abs(joined - pos[1:])))
    if gap > MOTION_TOL:
        raise _refused(
            f"its {name} samples are no motion with constant accelerations between them: the "
            f"rates join the positions only within {gap:.3g} (m or rad), more than {MOTION_TOL:g}"
        )
    return KnotSegment(name, t, pos, rate, np.diff(rate, axis=0) / h, held=held)


def plan_file_segments(plan: PlanFile, robot: PlanningRobot) -> tuple[Segment, ...]:
    """The push, braking and retraction of ``plan`` for ``robot`` (see the module docstring).

    Raises:
        PlanFileError: if the file has no velocities, its meta no segments that match its
            samples, or its samples are not the motion rebuilt from them.
    """
    traj = plan.trajectory
    if traj.base_velocity is None or traj.arm_dq is None:
        raise _refused("it holds no velocities ('base_velocity', 'arm_dq'), which a check needs")
    t = traj.t
    _, release, stop, end = _boundaries(plan.meta, t)
    if release != traj.stone_xy.shape[0] - 1:
        raise _refused("its push does not end at the release (the last 'stone_xy' sample)")
    pos = np.hstack([traj.base_pose, traj.arm_q])
    rate = np.hstack([traj.base_velocity, traj.arm_dq])
    push = _knots("push", t[: release + 1], pos[: release + 1], rate[: release + 1], True)
    brake = _knots(
        "brake", t[release : stop + 1], pos[release : stop + 1], rate[release : stop + 1], False
    )
    arm = build_arm_model(robot.spec, payload=None, geometry=False)
    limits = JointLimits.from_model(arm.model, ARM_ACCELERATION_LIMIT_RAD_S2)
    retimed = retract_path(robot, arm.model, arm.model.createData(), limits)
    turn = float(traj.arm_q[stop, WRIST_JOINT] - robot.grasp.arm_angles_rad[WRIST_JOINT])
    retract = RetractSegment("retract", t[stop], traj.base_pose[stop + 1], retimed, turn)
    sample = retract.evaluate(t[stop:])
    rebuilt = np.hstack([sample.base_pose, sample.arm_q, sample.base_rate, sample.arm_dq])
    saved = np.hstack([pos[stop:], rate[stop:]])
    gap = max(float(np.max(np.abs(rebuilt - saved))), abs(retract.t1 - float(t[end])))
    if gap > MOTION_TOL:
        raise _refused(
            f"its retraction samples are not the robot's retraction (the arm's motion after "
            f"the braking, base at rest): they differ by {gap:.3g}, more than {MOTION_TOL:g}"
        )
    return push, brake, retract


def plan_file_approach(plan: PlanFile) -> RetimedSegment:
    """The approach of ``plan`` rebuilt from its robot and its first sample (the home), checked
    against the file's samples (see the module docstring); its times run from 0, as
    :func:`planning.approach.approach_segment`'s do.

    Raises:
        PlanFileError: if the file has no approach or no robot in its meta, the approach cannot
            be rebuilt from its home, or the samples are not the rebuilt approach (or it does not
            end where the push starts) within ``MOTION_TOL``.
    """
    from planning.approach import approach_segment

    saved = plan.approach
    if saved is None:
        raise _refused("it holds no approach ('approach_t', 'approach_arm_q', 'approach_arm_dq')")
    spec = _parameters(plan.meta, "robot", RobotSpec)
    try:
        rebuilt = approach_segment(spec, home_arm_angles_rad=saved.arm_q[0])
    except (InvalidParameter, RetimingFailed) as e:
        raise _refused(f"its approach cannot be rebuilt from its first sample: {e}") from e
    local = saved.t - saved.t[-1] + rebuilt.duration_s
    q, dq, _ = rebuilt.evaluate(local)
    gaps = {
        "samples": max(
            float(np.max(np.abs(q - saved.arm_q))), float(np.max(np.abs(dq - saved.arm_dq)))
        ),
        "duration": abs(rebuilt.duration_s - saved.duration_s),
        "end": float(np.max(np.abs(saved.arm_q[-1] - plan.trajectory.arm_q[0]))),
    }
    if gaps["samples"] > MOTION_TOL or gaps["duration"] > MOTION_TOL:
        raise _refused(
            f"its approach samples are not the robot's approach from their home (the arm's "
            f"motion to the grasp, base at rest): they differ by "
            f"{max(gaps['samples'], gaps['duration']):.3g}, more than {MOTION_TOL:g}"
        )
    if gaps["end"] > MOTION_TOL:
        raise _refused(
            f"its approach ends {gaps['end']:.3g} rad from where the push starts, more than "
            f"{MOTION_TOL:g}"
        )
    return rebuilt


def check_plan_file(plan: PlanFile, samples_per_segment: int = 2000) -> PlanCheck:
    """The dense check of the plan in ``plan`` (see :meth:`planning.plan.ThrowPlan.check`).

    Raises:
        PlanFileError: if the file lacks what the check needs (velocities; the throw, segments,
            robot, sheet or stone in its meta) or its samples (the approach's too, if it has
            one) are not the motion rebuilt from them (see the module docstring).
    """
    meta = plan.meta
    throw = _parameters(meta, "throw", Throw)
    spec = _parameters(meta, "robot", RobotSpec)
    sheet = _parameters(meta, "sheet", Sheet)
    stone = _parameters(meta, "stone", Stone)
    robot = PlanningRobot(spec, stone)
    parts = plan_file_segments(plan, robot)
    if plan.approach is not None:
        plan_file_approach(plan)
    return check_segments(robot, parts, throw, int(samples_per_segment), sheet)


def planned_wheel_loads(plan: PlanFile) -> Callable[[np.ndarray], np.ndarray]:
    """The planner's normal load on each wheel during the push of ``plan``, as a function of time.

    The loads are those of the dense check (:func:`planning._segments.sample_part`): the support
    wrench of Pinocchio's inverse dynamics of the robot holding the stone (its weight on the
    ice, its sliding friction against phi0) on the push rebuilt from the file, split over the
    wheels as a rigid chassis on four equal springs (:func:`planning.wheels.wheel_loads`). A
    torque about the vertical (the stone's running band) moves only the wrench's Mz, which no
    load depends on.

    Returns:
        A function of times (K,) [s] (clipped to the push) giving the loads (K, 4) [N], wheels in
        ``robots.params.WHEEL_NAMES`` order.

    Raises:
        PlanFileError: if the file lacks what the rebuilt push needs (see
            :func:`plan_file_segments`; the throw, robot and stone in its meta).
    """
    meta = plan.meta
    throw = _parameters(meta, "throw", Throw)
    robot = PlanningRobot(_parameters(meta, "robot", RobotSpec), _parameters(meta, "stone", Stone))
    push = plan_file_segments(plan, robot)[0]
    model = robot.held.model
    data = model.createData()
    frame = model.getFrameId(STONE_FRAME)
    joint = model.frames[frame].parentJoint
    e = np.array(throw.velocity) / max(throw.speed, 1e-300)
    f = np.r_[-robot.stone.friction_force_n * e, robot.stone.mass_kg * GRAVITY]

    def loads(times) -> np.ndarray:
        ts = np.clip(np.atleast_1d(np.asarray(times, dtype=float)), push.t0, push.t1)
        sample = push.evaluate(ts)
        plain = np.hstack([sample.base_pose, sample.arm_q])
        rate = np.hstack([sample.base_rate, sample.arm_dq])
        acc = np.hstack([sample.base_acc, sample.arm_ddq])
        qs = q_from_angles(model, plain)
        vs = v_from_angle_rates(model, plain, rate)
        accs = a_from_angle_accelerations(model, plain, rate, acc)
        support = []
        for qi, vi, ai in zip(qs, vs, accs, strict=True):
            pin.forwardKinematics(model, data, qi, vi, ai)
            pin.updateFramePlacements(model, data)
            p_stone = data.oMf[frame].translation
            fext = pin.StdVec_Force()
            for _ in range(model.njoints):
                fext.append(pin.Force.Zero())
            fext[joint] = data.oMi[joint].actInv(pin.Force(f, np.cross(p_stone, f)))
            pin.rnea(model, data, qi, vi, ai, fext)
            wrench = data.f[1]  # what the ice applies to the base, base axes at its origin
            support.append(np.r_[wrench.linear, wrench.angular])
        w = np.array(support).reshape(-1, 6)
        return np.column_stack(wheel_loads(robot.contacts_xy, w[:, 2], w[:, 3], w[:, 4]))

    return loads
