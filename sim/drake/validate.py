"""Validate a throw in Drake: execute the robot's trajectory, glide the stones, compare.

:func:`validate` runs the robot scene (:mod:`sim.drake.execute`) through the push, the release
and the braking, hands the stones' states to the stones-only glide scene (:mod:`sim.drake.glide`)
and compares

* Drake's release (speed, heading, position) with the trajectory's planned release;
* the stones' rest positions in Drake with the exact analytic model
  (:func:`sim.multistone.simulate`) started from the release state Drake produced
  (``final_analytic``: the gap is Drake's contact physics alone) and from the planned release
  (``final_planned``: the gap adds the robot's execution error).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robots.params import PAPER_ROBOT, RobotSpec
from robots.trajectory import ReleaseState, Trajectory
from sim.batch import as_points
from sim.drake.control import DEFAULT_CONTROL, ControlParams
from sim.drake.execute import (
    ExecutionResult,
    ReleaseMeasurement,
    TrackingErrors,
    execute,
)
from sim.drake.glide import GlideResult
from sim.drake.scene import DEFAULT_CONTACT, ContactParams
from sim.multistone import SimulationResult, simulate
from sim.params import PAPER_SHEET, PAPER_STONE, Sheet, Stone

__all__ = ["ValidationReport", "validate", "analytic_finals"]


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
        execution, glide: The two scenes' full results (logs for replays).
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
    execution: ExecutionResult = field(repr=False)
    glide: GlideResult = field(repr=False)

    @property
    def real_time_factor(self) -> float:
        """Simulated time per wall-clock time (> 1: faster than real time)."""
        return self.sim_time_s / self.wall_time_s

    def as_dict(self) -> dict[str, Any]:
        """The report as JSON types (the ``curlbot validate --json`` object)."""
        d = self.release_drake
        return {
            "release": {
                "speed_rel_error": self.speed_rel_error,
                "heading_error_rad": self.heading_error_rad,
                "position_error_m": self.release_position_error_m,
                "drake": {"x": d.x_m, "y": d.y_m, "speed": d.speed_m_s, "heading": d.heading_rad},
                "planned": {
                    "x": self.release_planned.x_m,
                    "y": self.release_planned.y_m,
                    "speed": self.release_planned.speed_m_s,
                    "heading": self.release_planned.heading_rad,
                },
            },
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
            "sim_time_s": self.sim_time_s,
            "wall_time_s": self.wall_time_s,
            "real_time_factor": self.real_time_factor,
        }


def analytic_finals(
    release_xy, release_velocity, layout_xy, sheet: Sheet = PAPER_SHEET, stone: Stone = PAPER_STONE
) -> SimulationResult:
    """The exact analytic model from a release at ``release_xy`` [m] with ``release_velocity``
    [m/s] among resting stones at ``layout_xy`` (M, 2) [m]; the thrown stone is index 0."""
    layout = as_points("layout_xy", layout_xy)
    positions = np.vstack([np.reshape(np.asarray(release_xy, dtype=float), (1, 2)), layout])
    velocities = np.zeros_like(positions)
    velocities[0] = release_velocity
    return simulate(positions, velocities, sheet, stone)


def _gaps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.hypot(*(np.asarray(a) - np.asarray(b)).T)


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
) -> ValidationReport:
    """Execute ``trajectory`` in Drake among resting ``stones`` and compare with the models.

    Args:
        trajectory: The robot's trajectory with the planned release (``robots.trajectory``).
        stones: (M, 2) resting stones [m], sheet frame.
        spec: Robot parameters.
        sheet: Sheet geometry.
        stone: Stone parameters (the thrown and the resting stones).
        contact: Drake contact parameters.
        control: Executor gains and limits.
        meshes: Load the arm's visual meshes (for a replay).

    Raises:
        InvalidParameter: see :func:`sim.drake.execute.execute`; OverlappingStones or
            InvalidParameter for a bad layout (checked by the analytic model first).
        SimulationFailed: see :func:`sim.drake.glide.glide`.
    """
    wall = time.perf_counter()
    layout = as_points("stones", stones)
    planned = trajectory.release
    u_plan = planned.speed_m_s * np.array(
        [math.cos(planned.heading_rad), math.sin(planned.heading_rad)]
    )
    model_plan = analytic_finals((planned.x_m, planned.y_m), u_plan, layout, sheet, stone)
    run = execute(
        trajectory,
        layout,
        spec=spec,
        sheet=sheet,
        stone=stone,
        contact=contact,
        control=control,
        meshes=meshes,
    )
    rest = run.stones.run_to_rest()
    rel = run.release
    model = analytic_finals((rel.x_m, rel.y_m), rel.velocity, layout, sheet, stone)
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
        wall_time_s=time.perf_counter() - wall,
        execution=run,
        glide=rest,
    )
