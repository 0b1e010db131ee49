"""Stones gliding and colliding on the ice in Drake: the stones-only glide scene.

Once the robot has released the stone and braked, it no longer matters, so the glide is run in
a plant of the ice and the stones alone, in continuous time with an error-controlled integrator
(``ContactParams.glide_integrator``): the integrator takes long steps while the stones slide and
short ones through an impact, and a stone-stone contact with zero Hunt & Crossley dissipation
then returns the energy it stores (restitution 1 to within ~1e-4; a fixed-step discrete scheme
damps the contact spring by its own implicitness, see ``docs/drake_validation.md``).

Each integrator step is watched: the run ends when every stone is slower than
``ContactParams.rest_speed_m_s`` or out of play; centre distances give the deepest stone-stone
penetration and the number of impacts. Out of play is as in :mod:`sim.multistone`: a stone
touching a side line (|y| + r >= w/2) or wholly beyond the back line is out from the first step
it does so, and its final position is where it crossed (interpolated between steps).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from robots._validate import positive
from robots.errors import InvalidParameter, SimulationFailed
from sim.drake.scene import (
    DEFAULT_CONTACT,
    ContactParams,
    add_ice,
    add_stone,
    filter_stone_sides_from_ice,
)
from sim.params import PAPER_SHEET, PAPER_STONE, Sheet, Stone

__all__ = ["GlideResult", "glide", "planar_states"]

_MAX_PENETRATION_M = 0.01
"""Deepest stone-stone penetration [m] a glide may show before it counts as failed (tunnelling)."""


@dataclass(frozen=True, eq=False)
class GlideResult:
    """Outcome of a Drake glide.

    Attributes:
        final_xy: (K, 2) rest positions [m]; a stone out of play stays where it left play.
        in_play: (K,) flags.
        rest_time_s: Time [s] when the last stone in play fell below the rest speed.
        collisions: Number of stone-stone impacts (contact episodes).
        max_penetration_m: Deepest stone-stone overlap 2r - |p_i - p_j| seen [m].
        final_min_gap_m: Smallest |p_i - p_j| - 2r of two stones at rest [m] (< 0: they
            rest overlapping; inf for one stone).
        max_tilt_rad: Largest tilt of a stone's axis from vertical [rad].
        max_height_error_m: Largest |z - rest height| of a stone [m].
        steps: Integrator steps taken.
        wall_time_s: Wall-clock time [s].
        t: (S,) times of the integrator steps [s]; xy: (S, K, 2) centres at them [m].
        poses: (S, K, 7) full poses [qw, qx, qy, qz, x, y, z] at them (for replays).
    """

    final_xy: np.ndarray
    in_play: np.ndarray
    rest_time_s: float
    collisions: int
    max_penetration_m: float
    final_min_gap_m: float
    max_tilt_rad: float
    max_height_error_m: float
    steps: int
    wall_time_s: float
    t: np.ndarray = field(repr=False)
    xy: np.ndarray = field(repr=False)
    poses: np.ndarray = field(repr=False)


def planar_states(positions, velocities, rest_height_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Poses (K, 7) and spatial velocities (K, 6) of stones upright at rest height.

    Args:
        positions: (K, 2) centres [m].
        velocities: (K, 2) centre velocities [m/s].
        rest_height_m: Height of the body origin [m] (``StoneBody.rest_height_m``).
    """
    p = np.asarray(positions, dtype=float).reshape(-1, 2)
    v = np.asarray(velocities, dtype=float).reshape(-1, 2)
    if p.shape != v.shape:
        raise InvalidParameter("velocities", f"shape {v.shape}", f"shape {p.shape} (as positions)")
    k = len(p)
    poses = np.zeros((k, 7))
    poses[:, 0] = 1.0
    poses[:, 4:6], poses[:, 6] = p, rest_height_m
    twists = np.zeros((k, 6))
    twists[:, 3:5] = v
    return poses, twists


def _out_of_play(t, xy, sheet: Sheet, radius: float):
    """First crossing of each stone out of play: (index of the step or -1, interpolated xy)."""
    side = np.abs(xy[..., 1]) + radius - sheet.half_width_m
    back = xy[..., 0] - radius - sheet.back_line_m
    worst = np.maximum(side, back)
    firsts, points = [], []
    for s in range(xy.shape[1]):
        hits = np.flatnonzero(worst[:, s] >= 0.0)
        if not hits.size:
            firsts.append(-1)
            points.append(xy[-1, s])
            continue
        j = int(hits[0])
        if j == 0:
            firsts.append(0)
            points.append(xy[0, s])
            continue
        a, b = worst[j - 1, s], worst[j, s]
        f = a / (a - b) if a != b else 1.0
        firsts.append(j)
        points.append(xy[j - 1, s] + f * (xy[j, s] - xy[j - 1, s]))
    return np.array(firsts), np.array(points)


def glide(
    poses,
    velocities,
    *,
    t_start_s: float = 0.0,
    sheet: Sheet = PAPER_SHEET,
    stone: Stone = PAPER_STONE,
    contact: ContactParams = DEFAULT_CONTACT,
    max_time_s: float = 120.0,
) -> GlideResult:
    """Simulate K stones from full rigid-body states until all are at rest.

    Args:
        poses: (K, 7) each stone's [qw, qx, qy, qz, x, y, z] (body origin at the bottom
            centre), e.g. from :func:`planar_states` or the robot scene's handoff.
        velocities: (K, 6) spatial velocities [wx, wy, wz, vx, vy, vz] in the world.
        t_start_s: Time of the given state [s] (times in the result continue from it).
        sheet: Sheet geometry (a stone beyond its side or back line is out of play).
        stone: Stone parameters (radius, mass and friction of every stone).
        contact: Contact and integrator parameters.
        max_time_s: Longest simulated glide [s].

    Raises:
        SimulationFailed: ``"time_limit"`` if a stone still moves after ``max_time_s``,
            ``"penetration"`` if two stones overlap by more than 1 cm (tunnelling),
            ``"integrator"`` if Drake's integrator fails.
    """
    from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
    from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
    from pydrake.systems.framework import DiagramBuilder, EventStatus

    positive("max_time_s", max_time_s)
    poses = np.asarray(poses, dtype=float).reshape(-1, 7)
    twists = np.asarray(velocities, dtype=float).reshape(-1, 6)
    if twists.shape[0] != poses.shape[0]:
        raise InvalidParameter(
            "velocities", f"{twists.shape[0]} rows", f"{poses.shape[0]} (as poses)"
        )
    wall = time.perf_counter()
    k = poses.shape[0]
    builder = DiagramBuilder()
    config = MultibodyPlantConfig(
        time_step=0.0, contact_model="point", stiction_tolerance=contact.stiction_tolerance_m_s
    )
    plant, scene_graph = AddMultibodyPlant(config, builder)
    ice = add_ice(plant, sheet, contact, visuals=False)
    stones = [add_stone(plant, f"stone_{i}", stone, contact) for i in range(k)]
    plant.Finalize()
    filter_stone_sides_from_ice(scene_graph, ice, stones)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    root.SetTime(t_start_s)
    ctx = plant.GetMyMutableContextFromRoot(root)
    plant.SetPositions(ctx, poses.reshape(-1))
    plant.SetVelocities(ctx, twists.reshape(-1))
    ResetIntegratorFromFlags(simulator, contact.glide_integrator, contact.glide_max_step_s)
    simulator.get_mutable_integrator().set_target_accuracy(contact.glide_accuracy)

    radius, rest_z = stone.radius_m, stones[0].rest_height_m
    pairs = np.triu_indices(k, 1)
    times, states = [], []
    touching = np.zeros(len(pairs[0]), dtype=bool)
    out = np.zeros(k, dtype=bool)
    collisions, min_gap = 0, math.inf
    rest_sq = contact.rest_speed_m_s**2
    side_level, back_level = sheet.half_width_m - radius, sheet.back_line_m + radius

    def monitor(context):
        nonlocal collisions, min_gap
        q = plant.GetPositions(ctx).reshape(k, 7)
        v = plant.GetVelocities(ctx).reshape(k, 6)
        times.append(context.get_time())
        states.append(q.copy())
        if len(pairs[0]):
            d = np.hypot(*(q[pairs[0], 4:6] - q[pairs[1], 4:6]).T)
            now = d < 2.0 * radius
            collisions += int(np.count_nonzero(now & ~touching))
            touching[:] = now
            min_gap = min(min_gap, float(d.min()) - 2.0 * radius)
        out[:] |= (np.abs(q[:, 5]) >= side_level) | (q[:, 4] > back_level)
        if np.all(out | (np.sum(v[:, 3:5] ** 2, axis=1) < rest_sq)):
            return EventStatus.ReachedTermination(diagram, "all stones at rest")
        return EventStatus.Succeeded()

    simulator.set_monitor(monitor)
    simulator.Initialize()
    try:
        status = simulator.AdvanceTo(t_start_s + max_time_s)
    except RuntimeError as e:
        raise SimulationFailed("integrator", root.get_time() - t_start_s, max_time_s, str(e)) from e
    if status.reason() != status.ReturnReason.kReachedTerminationCondition:
        raise SimulationFailed("time_limit", max_time_s, max_time_s, "a stone still moves")
    penetration = max(0.0, -min_gap)
    if penetration > _MAX_PENETRATION_M:
        raise SimulationFailed("penetration", penetration, _MAX_PENETRATION_M, "stones tunnel")
    t, q = np.array(times), np.array(states)
    xy = q[..., 4:6]
    first, points = _out_of_play(t, xy, sheet, radius)
    final_gap = math.inf
    if len(pairs[0]):
        final_gap = float(np.min(np.hypot(*(xy[-1, pairs[0]] - xy[-1, pairs[1]]).T)) - 2 * radius)
    tilt = 2.0 * np.arcsin(np.clip(np.hypot(q[..., 1], q[..., 2]), 0.0, 1.0))
    return GlideResult(
        final_xy=points,
        in_play=first < 0,
        rest_time_s=float(root.get_time()),
        collisions=collisions,
        max_penetration_m=penetration,
        final_min_gap_m=final_gap,
        max_tilt_rad=float(tilt.max()),
        max_height_error_m=float(np.abs(q[..., 6] - rest_z).max()),
        steps=len(times),
        wall_time_s=time.perf_counter() - wall,
        t=t,
        xy=xy,
        poses=q,
    )
