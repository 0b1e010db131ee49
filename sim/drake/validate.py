"""Validate a throw in Drake: execute the robot's trajectory, glide the stones, compare, judge.

:func:`validate` runs the robot scene and the stones' scene (:mod:`sim.drake.execute`) through
the push, the release and the braking, runs the stones to rest (:mod:`sim.drake.glide`) and
compares

* Drake's release (speed, heading, position) with the trajectory's planned release;
* the stones' rest positions in Drake with the exact analytic model
  (:func:`sim.multistone.simulate`) started from the release state Drake produced
  (``final_analytic``: the gap is Drake's contact physics alone) and from the planned release
  (``final_planned``: the gap adds the robot's execution error).

Given the planner's normal load on each wheel (``planned_wheel_loads``, a function of time: the
planning layer's, e.g. :func:`planning._file_check.planned_wheel_loads`), it also compares each
wheel's normal contact force in Drake at every step of the push with the planned one
(:class:`WheelLoadGap`), as a fraction of the mean planned wheel load.

The report carries a :class:`Verdict`: every check of :class:`VerdictBounds` with its value and
bound, and "pass" only if all pass. A failed verdict is a result, not an error.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from robots._validate import non_negative
from robots.errors import InvalidParameter
from robots.params import PAPER_ROBOT, WHEEL_NAMES, RobotSpec
from robots.trajectory import ReleaseState, Trajectory
from sim.batch import as_points
from sim.drake.control import DEFAULT_CONTROL, ControlParams
from sim.drake.execute import (
    PHASES,
    ExecutionResult,
    ReleaseMeasurement,
    TrackingErrors,
    WheelForceLog,
    execute,
)
from sim.drake.glide import GlideResult
from sim.drake.scene import DEFAULT_CONTACT, ContactParams
from sim.ice import get_ice
from sim.ice.params import IceModel, PaperIce
from sim.multistone import SimulationResult, simulate
from sim.params import PAPER_SHEET, PAPER_STONE, Sheet, Stone, real
from sim.throw import MAX_SPIN_RAD_S

__all__ = [
    "Check",
    "Verdict",
    "VerdictBounds",
    "DEFAULT_BOUNDS",
    "ValidationReport",
    "WheelLoadGap",
    "wheel_load_gap",
    "validate",
    "analytic_finals",
    "judge",
]


@dataclass(frozen=True)
class VerdictBounds:
    """The bounds of a passing throw.

    Attributes:
        release_speed_rel: Largest |Drake's release speed / planned - 1|.
        release_heading_rad: Largest |heading error| at the release [rad].
        release_position_m: Largest distance of Drake's release point from the plan's [m].
        release_spin_rel, release_spin_rad_s: Largest |Drake's release spin - planned|: the
            larger of ``release_spin_rel`` times the planned |spin| and ``release_spin_rad_s``
            [rad/s] (2 % or 0.01 rad/s: a plan without spin has the absolute bound).
        wheel_slip_s: Longest time [s] any wheel may slide, per phase (:data:`PHASES`): none
            in the push (a slide there changes the throw), a transient of 0.1 s in the braking
            and at rest (it moves the stopped base by millimetres; what it touches is the
            contact check's).
        wheel_speed_limit_s: Longest time [s] a wheel motor may be held at the speed limit.
        joint_rate_ratio: Largest |q'| / limit of an arm joint.
        base_tracking_m: Largest base position error to the release [m].
        arm_tracking_rad: Largest arm joint error to the release [rad].
        rest_gap_m: Largest distance [m] of a stone's rest position in Drake from the model's
            (started from Drake's release).
        robot_stone_impulse_n_s: Largest impulse [N s] a robot body may give a stone (0: any
            contact fails).
        wheel_load_rel: Largest gap between a wheel's normal load in Drake and the planned one
            at any step of the push, as a fraction of the mean planned wheel load (checked
            when the planned loads are given).
    """

    release_speed_rel: float = 0.01
    release_heading_rad: float = 0.005
    release_position_m: float = 0.01
    release_spin_rel: float = 0.02
    release_spin_rad_s: float = 0.01
    wheel_slip_s: tuple[float, float, float] = (0.0, 0.1, 0.1)
    wheel_speed_limit_s: float = 0.0
    joint_rate_ratio: float = 1.0
    base_tracking_m: float = 0.01
    arm_tracking_rad: float = 0.01
    rest_gap_m: float = 0.05
    robot_stone_impulse_n_s: float = 0.0
    wheel_load_rel: float = 0.1

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            if name != "wheel_slip_s":
                object.__setattr__(self, name, non_negative(name, getattr(self, name)))
        slip = tuple(non_negative("wheel_slip_s", float(b)) for b in self.wheel_slip_s)
        if len(slip) != len(PHASES):
            raise InvalidParameter("wheel_slip_s", slip, f"{len(PHASES)} bounds, {PHASES}")
        object.__setattr__(self, "wheel_slip_s", slip)


DEFAULT_BOUNDS = VerdictBounds()
"""The default bounds (the validation study's, ``docs/drake_validation.md``)."""


@dataclass(frozen=True)
class Check:
    """One check of a verdict: ``value`` against ``bound`` (passes if ``value <= bound``).

    Attributes:
        name: The check (e.g. ``robot_stone_contact``, ``wheel_slip``, ``wheel_speed_limit``).
        value: The measured value, in ``unit``.
        bound: Its bound.
        unit: The unit of both.
        passed: ``value <= bound``.
        details: What it concerns (a phase, a body and a stone, a joint, ...).
    """

    name: str
    value: float
    bound: float
    unit: str
    passed: bool
    details: dict = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """The check as JSON types: name, value, bound, unit, passed and the details."""
        return {
            "name": self.name,
            "value": self.value,
            "bound": self.bound,
            "unit": self.unit,
            "passed": self.passed,
            **self.details,
        }

    def as_text(self) -> str:
        """One line: name, details, value and bound."""
        if self.name == "in_play":
            d = self.details
            return f"in_play (stone {d['stone']}): Drake {d['drake']}, model {d['model']}"
        extra = ", ".join(f"{k} {v}" for k, v in self.details.items())
        where = f" ({extra})" if extra else ""
        return f"{self.name}{where}: {self.value:.4g} {self.unit} (bound {self.bound:.4g})"


def _check(name: str, value: float, bound: float, unit: str, **details) -> Check:
    return Check(name, float(value), float(bound), unit, bool(value <= bound), details)


@dataclass(frozen=True)
class Verdict:
    """Pass or fail, with every check.

    Attributes:
        checks: Every check made.
    """

    checks: tuple[Check, ...]

    @property
    def passed(self) -> bool:
        """True if every check passed."""
        return all(c.passed for c in self.checks)

    @property
    def reasons(self) -> tuple[Check, ...]:
        """The checks that failed (the verdict's reasons)."""
        return tuple(c for c in self.checks if not c.passed)

    @property
    def name(self) -> str:
        """``"pass"`` or ``"fail"``."""
        return "pass" if self.passed else "fail"

    def as_dict(self) -> dict[str, Any]:
        """``{"verdict": "pass" | "fail", "reasons": [...], "checks": [...]}``."""
        return {
            "verdict": self.name,
            "reasons": [c.as_dict() for c in self.reasons],
            "checks": [c.as_dict() for c in self.checks],
        }


class WheelLoadGap(NamedTuple):
    """Each wheel's normal load in Drake during the push against the planned one.

    Attributes:
        t: (K,) the push's step times [s].
        planned_n: (K, 4) the planned loads [N], wheels in ``WHEEL_NAMES`` order.
        executed_n: (K, 4) Drake's normal contact forces [N] (:class:`WheelForceLog`).
        mean_load_n: The mean planned wheel load over the push [N] (a quarter of the weight the
            wheels carry).
        max_gap_rel: Largest |executed - planned| over the steps and wheels / ``mean_load_n``.
        rms_gap_rel: Root mean square of executed - planned over the steps and wheels /
            ``mean_load_n``.
        worst_wheel: The wheel of the largest gap (``WHEEL_NAMES``).
        worst_time_s: Its time [s].
    """

    t: np.ndarray
    planned_n: np.ndarray
    executed_n: np.ndarray
    mean_load_n: float
    max_gap_rel: float
    rms_gap_rel: float
    worst_wheel: str
    worst_time_s: float

    def as_dict(self) -> dict[str, Any]:
        """The summary as JSON types (without the time series)."""
        return {
            "max_gap_rel": self.max_gap_rel,
            "rms_gap_rel": self.rms_gap_rel,
            "mean_load_n": self.mean_load_n,
            "worst_wheel": self.worst_wheel,
            "worst_time_s": self.worst_time_s,
            "steps": int(self.t.size),
        }


def wheel_load_gap(
    forces: WheelForceLog, planned_wheel_loads: Callable[[np.ndarray], np.ndarray]
) -> WheelLoadGap:
    """Compare Drake's wheel loads during the push with ``planned_wheel_loads`` (times (K,) [s]
    to loads (K, 4) [N], ``WHEEL_NAMES`` order) at the push's steps.

    Raises:
        InvalidParameter: if the planned loads are not finite and positive of shape (K, 4).
    """
    push = forces.in_phase("push")
    t, executed = forces.t[push], forces.normal_n[push]
    planned = np.asarray(planned_wheel_loads(t), dtype=float)
    if planned.shape != executed.shape or not np.all(np.isfinite(planned)) or t.size == 0:
        raise InvalidParameter(
            "planned_wheel_loads",
            f"shape {planned.shape}",
            f"finite loads of shape {executed.shape}",
        )
    mean = float(np.mean(planned))
    if mean <= 0.0:
        raise InvalidParameter("planned_wheel_loads", mean, "a positive mean load [N]")
    gap = np.abs(executed - planned)
    k, i = np.unravel_index(int(np.argmax(gap)), gap.shape)
    return WheelLoadGap(
        t,
        planned,
        executed,
        mean,
        float(gap[k, i]) / mean,
        float(np.sqrt(np.mean(gap**2))) / mean,
        WHEEL_NAMES[i],
        float(t[k]),
    )


@dataclass(frozen=True, eq=False)
class ValidationReport:
    """Drake's execution of a throw against the plan and the analytic model.

    Attributes:
        release_planned: The trajectory's planned release.
        release_drake: The stone's state in Drake at the release.
        speed_rel_error: Drake's release speed / planned speed - 1.
        heading_error_rad: Drake's release heading - planned heading, wrapped [rad].
        release_position_error_m: Distance of Drake's release point from the planned one [m].
        final_drake: (K, 2) rest positions in Drake [m], thrown stone first, then the layout.
        in_play_drake: (K,) flags.
        final_analytic: (K, 2) analytic rest positions from Drake's release state [m].
        in_play_analytic: (K,) flags.
        final_planned: (K, 2) analytic rest positions from the planned release [m].
        in_play_planned: (K,) flags.
        max_final_error_m: Largest |final_drake - final_analytic| over the stones [m].
        max_planned_gap_m: Largest |final_drake - final_planned| over the stones [m].
        collisions_drake, collisions_analytic: Stone-stone impacts in each.
        tracking: The robot's tracking errors.
        peak_traction_ratio: Largest total horizontal wheel force / F_m_h.
        peak_wheel_friction_ratio: Largest |f_t| / (mu f_n) of one wheel (1: sliding).
        max_penetration_m: Deepest stone-stone overlap in the glide [m].
        final_min_gap_m: Smallest distance between two resting stones' edges [m] (< 0:
            overlapping at rest; inf for one stone).
        max_tilt_rad: Largest tilt of a stone in the glide [rad].
        sim_time_s: Simulated time, push to rest [s].
        wall_time_s: Wall-clock time of both Drake scenes [s].
        verdict: Pass or fail, with every check (:func:`judge`).
        execution, glide: The two scenes' full results (logs for replays).
        spec, sheet, stone: The parameters the throw was validated with.
        layout_xy: (M, 2) the resting stones it was validated among [m].
        wheel_loads: Drake's wheel loads during the push against the planned ones (None if the
            planned loads were not given).
        ice: The ice the free stones glided on (Drake's stones' scene and the model).
        spin_planned_rad_s: The planned release spin [rad/s] (``release_drake.yaw_rate_rad_s``
            is Drake's).
    """

    release_planned: ReleaseState
    release_drake: ReleaseMeasurement
    speed_rel_error: float
    heading_error_rad: float
    release_position_error_m: float
    final_drake: np.ndarray
    in_play_drake: np.ndarray
    final_analytic: np.ndarray
    in_play_analytic: np.ndarray
    final_planned: np.ndarray
    in_play_planned: np.ndarray
    max_final_error_m: float
    max_planned_gap_m: float
    collisions_drake: int
    collisions_analytic: int
    tracking: TrackingErrors
    peak_traction_ratio: float
    peak_wheel_friction_ratio: float
    max_penetration_m: float
    final_min_gap_m: float
    max_tilt_rad: float
    sim_time_s: float
    wall_time_s: float
    verdict: Verdict
    execution: ExecutionResult = field(repr=False)
    glide: GlideResult = field(repr=False)
    spec: RobotSpec = field(default=PAPER_ROBOT, repr=False)
    sheet: Sheet = field(default=PAPER_SHEET, repr=False)
    stone: Stone = field(default=PAPER_STONE, repr=False)
    layout_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)), repr=False)
    wheel_loads: WheelLoadGap | None = field(default=None, repr=False)
    ice: IceModel = field(default=PaperIce(), repr=False)
    spin_planned_rad_s: float = 0.0

    @property
    def rest_gaps_m(self) -> np.ndarray:
        """(K,) each stone's distance [m] between its rest in Drake and in the model from
        Drake's release (for a stone out of play: where each says it left play)."""
        return _gaps(self.final_drake, self.final_analytic)

    def write_replay_html(self, path: str | os.PathLike, frames_per_second: float = 30.0) -> str:
        """Write Drake's meshcat replay of this throw (push, release, braking, glide) to
        ``path`` as one standalone HTML page; returns the path (:mod:`sim.drake.replay`)."""
        from sim.drake.replay import write_replay_html

        return write_replay_html(
            self,
            path,
            spec=self.spec,
            sheet=self.sheet,
            stone=self.stone,
            frames_per_second=frames_per_second,
        )

    @property
    def real_time_factor(self) -> float:
        """Simulated time per wall-clock time (> 1: faster than real time)."""
        return self.sim_time_s / self.wall_time_s

    def as_dict(self) -> dict[str, Any]:
        """The report as JSON types (the ``curlbot validate --json`` object): the verdict and
        its reasons first, then the figures."""
        d = self.release_drake
        run = self.execution
        return {
            **self.verdict.as_dict(),
            "release": {
                "speed_rel_error": self.speed_rel_error,
                "heading_error_rad": self.heading_error_rad,
                "position_error_m": self.release_position_error_m,
                "drake": {
                    "x": d.x_m,
                    "y": d.y_m,
                    "speed": d.speed_m_s,
                    "heading": d.heading_rad,
                    "spin": d.yaw_rate_rad_s,
                },
                "planned": {
                    "x": self.release_planned.x_m,
                    "y": self.release_planned.y_m,
                    "speed": self.release_planned.speed_m_s,
                    "heading": self.release_planned.heading_rad,
                    "spin": self.spin_planned_rad_s,
                },
                "spin_error_rad_s": d.yaw_rate_rad_s - self.spin_planned_rad_s,
            },
            "ice": self.ice.name,
            "final_drake": self.final_drake.tolist(),
            "in_play_drake": self.in_play_drake.tolist(),
            "final_analytic": self.final_analytic.tolist(),
            "in_play_analytic": self.in_play_analytic.tolist(),
            "final_planned": self.final_planned.tolist(),
            "in_play_planned": self.in_play_planned.tolist(),
            "max_final_error_m": self.max_final_error_m,
            "max_planned_gap_m": self.max_planned_gap_m,
            "collisions": {"drake": self.collisions_drake, "analytic": self.collisions_analytic},
            "tracking": self.tracking._asdict(),
            "peak_traction_ratio": self.peak_traction_ratio,
            "peak_wheel_friction_ratio": self.peak_wheel_friction_ratio,
            "max_penetration_m": self.max_penetration_m,
            "final_min_gap_m": self.final_min_gap_m
            if math.isfinite(self.final_min_gap_m)
            else None,
            "limits": {
                **run.limits._asdict(),
                "wheel_slip_s": dict(run.limits.wheel_slip_s),
            },
            "robot_stone_contacts": [c._asdict() for c in run.contacts],
            "min_robot_stone_clearance_m": run.min_clearance_m
            if math.isfinite(run.min_clearance_m)
            else None,
            "rest_gaps_m": self.rest_gaps_m.tolist(),
            "wheel_loads": None if self.wheel_loads is None else self.wheel_loads.as_dict(),
            "sim_time_s": self.sim_time_s,
            "wall_time_s": self.wall_time_s,
            "real_time_factor": self.real_time_factor,
        }


def analytic_finals(
    release_xy,
    release_velocity,
    layout_xy,
    sheet: Sheet = PAPER_SHEET,
    stone: Stone = PAPER_STONE,
    *,
    spin: float = 0.0,
    ice: IceModel | str = "paper",
) -> SimulationResult:
    """The exact analytic model from a release at ``release_xy`` [m] with ``release_velocity``
    [m/s] and ``spin`` [rad/s] among resting stones at ``layout_xy`` (M, 2) [m] on ``ice``; the
    thrown stone is index 0."""
    layout = as_points("layout_xy", layout_xy)
    positions = np.vstack([np.reshape(np.asarray(release_xy, dtype=float), (1, 2)), layout])
    velocities = np.zeros_like(positions)
    velocities[0] = release_velocity
    spins = np.zeros(positions.shape[0])
    spins[0] = spin
    return simulate(positions, velocities, sheet, stone, spins=spins, ice=ice)


def _gaps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.hypot(*(np.asarray(a) - np.asarray(b)).T)


def _release_checks(
    planned: ReleaseState, rel: ReleaseMeasurement, bounds: VerdictBounds, spin: float
):
    speed = rel.speed_m_s / planned.speed_m_s - 1.0 if planned.speed_m_s > 0 else 0.0
    heading = math.remainder(rel.heading_rad - planned.heading_rad, 2.0 * math.pi)
    position = math.hypot(rel.x_m - planned.x_m, rel.y_m - planned.y_m)
    spin_bound = max(bounds.release_spin_rel * abs(spin), bounds.release_spin_rad_s)
    return [
        _check("release_speed", abs(speed), bounds.release_speed_rel, "relative"),
        _check("release_heading", abs(heading), bounds.release_heading_rad, "rad"),
        _check("release_position", position, bounds.release_position_m, "m"),
        _check(
            "release_spin",
            abs(rel.yaw_rate_rad_s - spin),
            spin_bound,
            "rad/s",
            planned_rad_s=spin,
            drake_rad_s=rel.yaw_rate_rad_s,
        ),
    ]


def _robot_checks(run: ExecutionResult, bounds: VerdictBounds) -> list[Check]:
    limits = run.limits
    checks = [
        _check("wheel_slip", limits.wheel_slip_s[phase], bound, "s", phase=phase)
        for phase, bound in zip(PHASES, bounds.wheel_slip_s, strict=True)
    ]
    checks.append(
        _check(
            "wheel_speed_limit",
            limits.wheel_speed_limit_s,
            bounds.wheel_speed_limit_s,
            "s",
            peak_wheel_speed_m_s=limits.peak_wheel_speed_m_s,
            limit_m_s=limits.wheel_speed_limit_m_s,
        )
    )
    checks.append(
        _check(
            "joint_rate_limit",
            limits.peak_joint_rate_ratio,
            bounds.joint_rate_ratio,
            "of the limit",
            joint=limits.peak_joint,
            time_beyond_s=limits.joint_rate_limit_s,
        )
    )
    checks.append(
        _check("base_tracking", run.tracking.base_position_m, bounds.base_tracking_m, "m")
    )
    checks.append(
        _check("arm_tracking", run.tracking.arm_joint_rad, bounds.arm_tracking_rad, "rad")
    )
    if not run.contacts:
        checks.append(_check("robot_stone_contact", 0.0, bounds.robot_stone_impulse_n_s, "N s"))
    for c in run.contacts:
        checks.append(
            _check(
                "robot_stone_contact",
                c.impulse_n_s,
                bounds.robot_stone_impulse_n_s,
                "N s",
                body=c.body,
                stone=c.stone,
                phase=c.phase,
                time_s=c.first_time_s,
                after_release=c.after_release,
                peak_force_n=c.peak_force_n,
            )
        )
    return checks


def _stone_checks(drake: GlideResult, model: SimulationResult, bounds: VerdictBounds):
    gaps = _gaps(drake.final_xy, model.final_xy)
    checks = []
    for i, (gap, in_drake, in_model) in enumerate(
        zip(gaps, drake.in_play, np.asarray(model.in_play), strict=True)
    ):
        checks.append(_check("rest_gap", gap, bounds.rest_gap_m, "m", stone=i))
        checks.append(
            Check(
                "in_play",
                float(bool(in_drake)),
                float(bool(in_model)),
                "flag",
                bool(in_drake) == bool(in_model),
                {"stone": i, "drake": bool(in_drake), "model": bool(in_model)},
            )
        )
    return checks


def judge(
    planned: ReleaseState,
    run: ExecutionResult,
    drake: GlideResult,
    model: SimulationResult,
    bounds: VerdictBounds = DEFAULT_BOUNDS,
    wheel_loads: WheelLoadGap | None = None,
    spin: float = 0.0,
) -> Verdict:
    """The verdict on a run: the release against the plan, the robot against its limits and
    the stones, each stone's rest and in-play flag against the model from Drake's release, and
    (if given) the wheels' loads during the push against the planned ones.

    Args:
        planned: The planned release.
        run: The execution (release, tracking, limits, contacts).
        drake: The stones' run to rest.
        model: The analytic model from Drake's release.
        bounds: The bounds.
        wheel_loads: The wheel loads' gap to the plan (:func:`wheel_load_gap`), or None.
        spin: The planned release spin [rad/s], against Drake's stone's at the release.
    """
    checks = _release_checks(planned, run.release, bounds, spin)
    checks += _robot_checks(run, bounds)
    if wheel_loads is not None:
        checks.append(
            _check(
                "wheel_load",
                wheel_loads.max_gap_rel,
                bounds.wheel_load_rel,
                "of the mean wheel load",
                wheel=wheel_loads.worst_wheel,
                time_s=wheel_loads.worst_time_s,
                rms_gap_rel=wheel_loads.rms_gap_rel,
                mean_load_n=wheel_loads.mean_load_n,
            )
        )
    checks += _stone_checks(drake, model, bounds)
    return Verdict(tuple(checks))


def _initial_loads(planned_wheel_loads, t0: float) -> np.ndarray | None:
    """The planned wheel loads (4,) [N] at ``t0``, the base's start in Drake; None without."""
    if planned_wheel_loads is None:
        return None
    return np.asarray(planned_wheel_loads(np.array([t0])), dtype=float)[0]


def validate(
    trajectory: Trajectory,
    stones=(),
    *,
    spec: RobotSpec = PAPER_ROBOT,
    sheet: Sheet = PAPER_SHEET,
    stone: Stone = PAPER_STONE,
    contact: ContactParams = DEFAULT_CONTACT,
    control: ControlParams = DEFAULT_CONTROL,
    meshes: bool = False,
    bounds: VerdictBounds = DEFAULT_BOUNDS,
    handoff_s: float | None = None,
    planned_wheel_loads: Callable[[np.ndarray], np.ndarray] | None = None,
    ice: IceModel | str = "paper",
    spin: float = 0.0,
) -> ValidationReport:
    """Execute ``trajectory`` in Drake among resting ``stones``, compare with the models, judge.

    Args:
        trajectory: The robot's trajectory with the planned release (``robots.trajectory``).
        stones: (M, 2) resting stones [m], sheet frame.
        spec: Robot parameters.
        sheet: Sheet geometry.
        stone: Stone parameters (the thrown and the resting stones).
        contact: Drake contact parameters.
        control: Executor gains and limits.
        meshes: Load the arm's visual meshes (for a replay).
        bounds: The verdict's bounds.
        handoff_s: When the robot scene ends (see :func:`sim.drake.execute.execute`).
        planned_wheel_loads: The planner's normal load on each wheel during the push: times
            (K,) [s] to loads (K, 4) [N] in ``WHEEL_NAMES`` order; if given, each wheel's load
            in Drake is compared with it (:class:`WheelLoadGap`, the ``wheel_load`` check).
        ice: The ice the free stones glide on, a model or its name (:func:`sim.ice.get_ice`),
            in Drake's stones' scene and in the analytic model.
        spin: The planned release spin [rad/s] (the analytic model from the planned release
            starts with it; the one from Drake's release with Drake's spin); the verdict's
            ``release_spin`` check compares Drake's with it, so a trajectory whose wrist turns
            the stone is validated with its plan's spin (0 fails it).

    Raises:
        InvalidParameter: see :func:`sim.drake.execute.execute`; OverlappingStones or
            InvalidParameter for a bad layout (checked by the analytic model first); an
            unknown ice or a spin beyond ``sim.throw.MAX_SPIN_RAD_S``.
        SimulationFailed: see :func:`sim.drake.glide.glide`.
    """
    wall = time.perf_counter()
    layout = as_points("stones", stones)
    ice_model = get_ice(ice) if isinstance(ice, str) else ice
    spin = real("spin", spin)
    if abs(spin) > MAX_SPIN_RAD_S:
        raise InvalidParameter("spin", spin, f"|spin| <= {MAX_SPIN_RAD_S:g} rad/s")
    planned = trajectory.release
    u_plan = planned.speed_m_s * np.array(
        [math.cos(planned.heading_rad), math.sin(planned.heading_rad)]
    )
    model_plan = analytic_finals(
        (planned.x_m, planned.y_m), u_plan, layout, sheet, stone, spin=spin, ice=ice_model
    )
    run = execute(
        trajectory,
        layout,
        spec=spec,
        sheet=sheet,
        stone=stone,
        contact=contact,
        control=control,
        meshes=meshes,
        handoff_s=handoff_s,
        ice=ice_model,
        initial_wheel_loads_n=_initial_loads(planned_wheel_loads, float(trajectory.t[0])),
    )
    loads = (
        None
        if planned_wheel_loads is None
        else wheel_load_gap(run.wheel_forces, planned_wheel_loads)
    )
    rest = run.stones.run_to_rest()
    rel = run.release
    model = analytic_finals(
        (rel.x_m, rel.y_m),
        rel.velocity,
        layout,
        sheet,
        stone,
        spin=rel.yaw_rate_rad_s,
        ice=ice_model,
    )
    return _report(
        trajectory,
        run,
        rest,
        (model, model_plan),
        judge(planned, run, rest, model, bounds, loads, spin),
        wall_start=wall,
        parameters=(spec, sheet, stone),
        layout=layout,
        loads=loads,
        ice=ice_model,
        spin=spin,
    )


def _report(
    trajectory: Trajectory,
    run: ExecutionResult,
    rest: GlideResult,
    models: tuple[SimulationResult, SimulationResult],
    verdict: Verdict,
    *,
    wall_start: float,
    parameters: tuple[RobotSpec, Sheet, Stone],
    layout: np.ndarray,
    loads: WheelLoadGap | None,
    ice: IceModel,
    spin: float,
) -> ValidationReport:
    """The report of :func:`validate`: the models from Drake's and the planned release, the
    run, the stones' rest, the verdict and what it was validated with."""
    planned, rel = trajectory.release, run.release
    model, model_plan = models
    spec, sheet, stone = parameters
    gaps, planned_gaps = (
        _gaps(rest.final_xy, model.final_xy),
        _gaps(rest.final_xy, model_plan.final_xy),
    )
    return ValidationReport(
        release_planned=planned,
        release_drake=rel,
        speed_rel_error=rel.speed_m_s / planned.speed_m_s - 1.0 if planned.speed_m_s > 0 else 0.0,
        heading_error_rad=math.remainder(rel.heading_rad - planned.heading_rad, 2.0 * math.pi),
        release_position_error_m=math.hypot(rel.x_m - planned.x_m, rel.y_m - planned.y_m),
        final_drake=rest.final_xy,
        in_play_drake=rest.in_play,
        final_analytic=np.asarray(model.final_xy),
        in_play_analytic=np.asarray(model.in_play),
        final_planned=np.asarray(model_plan.final_xy),
        in_play_planned=np.asarray(model_plan.in_play),
        max_final_error_m=float(gaps.max()),
        max_planned_gap_m=float(planned_gaps.max()),
        collisions_drake=rest.collisions,
        collisions_analytic=model.collisions,
        tracking=run.tracking,
        peak_traction_ratio=run.peak_traction_ratio,
        peak_wheel_friction_ratio=run.peak_wheel_friction_ratio,
        max_penetration_m=rest.max_penetration_m,
        final_min_gap_m=rest.final_min_gap_m,
        max_tilt_rad=rest.max_tilt_rad,
        sim_time_s=rest.rest_time_s - float(trajectory.t[0]),
        wall_time_s=time.perf_counter() - wall_start,
        verdict=verdict,
        execution=run,
        glide=rest,
        spec=spec,
        sheet=sheet,
        stone=stone,
        layout_xy=layout,
        wheel_loads=loads,
        ice=ice,
        spin_planned_rad_s=spin,
    )
