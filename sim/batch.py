"""Many throws at once: the lane-vectorised event engine and :func:`simulate_batch`.

The engine (:func:`run_lanes`) runs N independent simulations ("lanes") of K stones in one numpy
loop. Each iteration advances every unfinished lane to its own next event (contact, leaving
play, rest; see :mod:`sim.multistone` for the rules) and lanes whose stones are all at rest or
out drop out, so the work follows the busiest lane only in the number of iterations. A pair's
predicted contact time is kept until one of its stones changes state (an impact, coming to rest,
leaving play), so a step re-solves only the pairs of the stones it changed.

Impacts of isolated pairs are the closed form, vectorised over lanes; an impact where a third
stone is within a gap of the pair the stones may close while a contact is loaded
(:func:`sim.cluster_impact.cluster_reach_m`) is a cluster impact (:mod:`sim.cluster_impact`,
with finite stiffness, each gap closing in time); the cluster impacts of one step are solved
together, one call per cluster size.

Bounded work: every lane counts its event steps and the units of work of its cluster impacts
(changes of the contact set inside an impact) against ``max_events``, so the cap trips after a
bounded amount of computation whatever the layout (a touching pack with e < 1 can make endless
ever smaller impacts, and each impact of a large cluster is itself many contact changes).

It is the same engine :func:`sim.multistone.simulate` runs with one lane, so a batch equals the
per-throw results (to ~1e-13 m: numpy rounds some operations differently on other array
shapes). A lone stone on an empty sheet of the straight-line model is a closed form (glide to
rest, or to the line where it leaves play).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robots.errors import (
    EventLimitExceeded,
    InvalidParameter,
    OverlappingStones,
    ResourceLimitExceeded,
)
from sim.cluster_impact import (
    CLUSTER_WORKING_MB,
    STONE_STIFFNESS_N_M,
    TOUCH_TOL_M,
    ClusterImpact,
    cluster_reach_m,
    impact_memory_mb,
    resolve_clusters,
)
from sim.dynamics import SpinCarried, SpinDynamics, StoneDynamics, StraightLineDynamics
from sim.ice.dynamics import Sweep
from sim.ice.impact import pair_impact
from sim.ice.params import CurlingIce, IceModel
from sim.params import (
    MAX_SPEED_M_S,
    PAPER_SHEET,
    PAPER_STONE,
    Sheet,
    Stone,
    real,
    require_sheet,
    require_stone,
)
from sim.throw import MAX_HEADING_RAD, MAX_SPIN_RAD_S

__all__ = [
    "BatchResult",
    "Impact",
    "LaneStep",
    "simulate_batch",
    "run_lanes",
    "check_stones",
    "as_points",
    "real_array",
    "max_stones",
    "position_bounds",
    "batch_memory_mb",
    "throws_within",
    "batch_dynamics",
    "BATCH_MEMORY_LIMIT_MB",
    "short_of_hog",
    "check_contact_grid",
    "stepped_offset_m",
    "MAX_CONTACT_GRID_S",
]

OVERLAP_TOL_M = 1e-9
"""Centres closer than two radii by more than this [m] overlap; by less, they touch."""

_PAIRS_PER_CHUNK = 1 << 21
"""Lanes are run in chunks of about this many stone pairs, to bound memory."""


class BatchResult(NamedTuple):
    """Outcomes of N throws against one layout of M stones (thrown stone first).

    Attributes:
        final_xy: Final centres (N, M + 1, 2) in [m], sheet frame; a stone out of play stays
            where it left play.
        in_play: (N, M + 1) flags, False for stones out of play.
        collisions: (N,) number of stone-stone impacts of each throw.
        rest_time_s: (N,) time in [s] until every stone is at rest or out.
    """

    final_xy: NDArray
    in_play: NDArray
    collisions: NDArray
    rest_time_s: NDArray


class Impact(NamedTuple):
    """One pair's share of an impact instant, for :class:`sim.multistone.CollisionEvent`.

    Attributes:
        i, j: The stones, i < j.
        normal: Unit normal (2,) from i to j.
        normal_speed_m_s: Relative normal speed (v_i - v_j) . n before the instant [m/s].
        impulse_per_mass_m_s: The pair's impulse divided by the stone mass [m/s].
    """

    i: int
    j: int
    normal: NDArray
    normal_speed_m_s: float
    impulse_per_mass_m_s: float


class LaneStep(NamedTuple):
    """One event step of lane 0, recorded for :class:`sim.multistone.SimulationResult`.

    Attributes:
        time_s: Time after the step in [s].
        position, velocity: State (K, 2) after the step in [m], [m/s].
        impacts: The impacts of this step: one binary impact, every loaded pair of a cluster
            impact (:mod:`sim.cluster_impact`), or none.
        gone: Indices of stones that left play at this step, with ``lines`` "side"/"back".
    """

    time_s: float
    position: NDArray
    velocity: NDArray
    impacts: tuple[Impact, ...]
    gone: tuple[int, ...]
    lines: tuple[str, ...]
    spin: NDArray | None = None


def run_lanes(
    position: NDArray,
    velocity: NDArray,
    sheet: Sheet,
    stone: Stone,
    dynamics: StoneDynamics | SpinDynamics,
    max_events: int,
    record: list[LaneStep] | None = None,
    cluster_memory_mb: float = CLUSTER_WORKING_MB,
    spin: NDArray | None = None,
    contact_grid_s: float | None = None,
) -> BatchResult:
    """Run N lanes of K stones, ``position``/``velocity`` (N, K, 2) [m], [m/s], to rest.

    ``spin`` (N, K) [rad/s] (default 0) is carried through the glides of a
    :class:`sim.dynamics.SpinDynamics` (a plain :class:`StoneDynamics` ignores it) and through
    impacts with friction (``stone.contact_friction``); a stone at rest stops turning. Inputs
    must already be valid (:func:`check_stones`). With ``record`` (for N = 1) every step of lane
    0 is appended to it. Raises :class:`EventLimitExceeded` once a lane needs more than
    ``max_events`` events (its steps plus the work units of its cluster impacts). Cluster
    impacts are solved within ``cluster_memory_mb`` of working memory. ``contact_grid_s``: see
    :func:`simulate_batch` (each lane's clock starts at 0 with the given state).
    """
    dyn = as_spin_dynamics(dynamics)
    max_events, grid = check_max_events(max_events), _contact_grid(contact_grid_s, dyn, velocity)
    n, k = position.shape[:2]
    final_xy = np.array(position, dtype=float)
    in_play = np.ones((n, k), dtype=bool)
    clock = np.zeros(n)
    hits = np.zeros(n, dtype=int)
    first, second = np.triu_indices(k, 1)
    radius = stone.radius_m
    # Where a centre leaves play [m]: |y| = w/2 - r, x = back line + r, -x = r (bottom line x = 0)
    levels = (sheet.half_width_m - radius, sheet.back_line_m + radius, radius)
    lanes: NDArray = np.arange(n)
    p: NDArray = final_xy.copy()
    v: NDArray = np.array(velocity, dtype=float)
    w: NDArray = np.zeros((n, k)) if spin is None else np.array(spin, dtype=float)
    live: NDArray = in_play.copy()
    t: NDArray = clock.copy()
    c: NDArray = hits.copy()
    work: NDArray = np.zeros(n, dtype=np.int64)  # units of cluster-impact work of each lane
    # Contact predictions are absolute times, kept until a stone of the pair changes state
    # (an impact, coming to rest, leaving play): the glides they were computed from still hold.
    predicted: NDArray = np.full((n, first.size), np.inf)
    stale: NDArray = np.ones((n, first.size), dtype=bool)
    # Line crossings on a sweep (side, back, bottom) are absolute times too, kept likewise.
    crossing: NDArray = np.full((n, k, 3), np.inf)
    fresh: NDArray = np.zeros((n, k), dtype=bool)
    steps = 0
    while lanes.size:
        moving = live & ((v[..., 0] != 0.0) | (v[..., 1] != 0.0))
        busy = np.any(moving, axis=1)
        if not np.all(busy):
            done = lanes[~busy]
            final_xy[done], in_play[done], clock[done], hits[done] = (
                x[~busy] for x in (p, live, t, c)
            )
            lanes, p, v, w, live, t, c, work, moving, predicted, stale, crossing, fresh = (
                x[busy]
                for x in (
                    lanes, p, v, w, live, t, c, work, moving, predicted, stale, crossing, fresh
                )
            )  # fmt: skip
            if not lanes.size:
                break
        if steps + work.max() >= max_events:
            q = int(np.argmax(work))
            raise EventLimitExceeded(max_events, float(t[q]), int(lanes[q]))
        steps += 1
        swept = _lane_sweep(dyn, p, v, w, moving)
        if swept is None:
            rest, side, back, bottom = _line_times(p, v, w, moving, levels, dyn)
        else:
            rest, side, back, bottom = _swept_line_times(swept, t, moving, crossing, fresh, levels)
        leave = np.minimum(np.minimum(side, back), bottom)
        pair, t_hit = _next_contact(
            p, v, w, t, live, moving, predicted, stale, first, second, radius, dyn, swept
        )
        dt = np.minimum(np.minimum(np.min(rest, axis=1), np.min(leave, axis=1)), t_hit)
        p, v, w = _advance(dyn, swept, p, v, w, dt)
        t = t + dt
        struck = np.flatnonzero(t_hit <= dt)
        strikes = _impacts(
            p, v, w, live, c, work, struck, first[pair[struck]], second[pair[struck]], stone,
            lanes=lanes, clock=t, max_events=max_events, steps=steps, memory_mb=cluster_memory_mb,
            keep_lane0=record is not None, grid=grid,
        )  # fmt: skip
        gone = leave <= dt[:, None]
        v[gone] = 0.0
        w[gone | ((v[..., 0] == 0.0) & (v[..., 1] == 0.0))] = 0.0
        live &= ~gone
        changed = strikes.moved | (moving & (v[..., 0] == 0.0) & (v[..., 1] == 0.0))
        if struck.size:
            changed[struck, strikes.i] = changed[struck, strikes.j] = True
        stale = changed[:, first] | changed[:, second]
        fresh &= ~changed
        if record is not None:
            record.append(_lane0_step(t, p, v, w, strikes, gone, (side, back, bottom), stone))
    return BatchResult(final_xy, in_play & ~short_of_hog(final_xy, sheet, radius), hits, clock)


def short_of_hog(final_xy: NDArray, sheet: Sheet, radius: float) -> NDArray:
    """(..., ) True for stones at rest at ``final_xy`` (..., 2) [m] that are not wholly beyond
    the sheet's far hog line (x - r <= hog line), which are out of play; all False on a sheet
    without one."""
    if sheet.hog_line_m is None:
        return np.zeros(final_xy.shape[:-1], dtype=bool)
    return final_xy[..., 0] - radius <= sheet.hog_line_m


def _line_times(
    p: NDArray,
    v: NDArray,
    w: NDArray,
    moving: NDArray,
    levels: tuple[float, float, float],
    dynamics: SpinDynamics,
    swept: _LaneSweep | None = None,
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Times [s] (N, K) from now until each stone comes to rest, and until it leaves play
    across the side line it heads for, the back line and the bottom line.

    ``levels`` are the centre's side, back and bottom levels [m] where it leaves play
    (w/2 - r, back line + r, and r behind the bottom line). Every time is inf for a stone that
    does not move; a back or bottom crossing is inf unless it comes before rest. On curved
    paths (``dynamics.curved``) both side lines are searched, for the moving stones only, on
    the lanes' sweep ``swept`` when there is one (:func:`_lane_sweep`).
    """
    if dynamics.curved:
        return _curved_line_times(p, v, w, moving, levels, dynamics, swept)
    side_level, back_level, bottom_level = levels
    rest = np.where(moving, dynamics.rest_time(v, w), np.inf)
    towards_side = np.zeros_like(v)
    towards_side[..., 1] = np.sign(v[..., 1])
    side = np.where(moving, dynamics.crossing_time(p, v, w, towards_side, side_level), np.inf)
    back = dynamics.crossing_time(p, v, w, (1.0, 0.0), back_level)
    back = np.where(moving & (back < rest), back, np.inf)
    bottom = dynamics.crossing_time(p, v, w, (-1.0, 0.0), bottom_level)
    bottom = np.where(moving & (bottom < rest), bottom, np.inf)
    return rest, side, back, bottom


def _curved_line_times(
    p: NDArray,
    v: NDArray,
    w: NDArray,
    moving: NDArray,
    levels: tuple[float, float, float],
    dynamics: SpinDynamics,
    swept: _LaneSweep | None = None,
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """:func:`_line_times` for paths that curve: each line is searched for the moving stones
    (whose searches end at rest), the others get inf."""
    side_level, back_level, bottom_level = levels
    times = [np.full(moving.shape, np.inf) for _ in range(4)]
    if swept is not None and np.any(moving):
        rows, sweep = swept.rows[moving], swept.sweep
        times[0][moving] = sweep.rest_time()[rows]
        times[1][moving], times[2][moving], times[3][moving] = sweep.play_lines(rows, *levels)
    elif np.any(moving):
        pm, vm, wm = p[moving], v[moving], w[moving]
        times[0][moving] = dynamics.rest_time(vm, wm)
        left = dynamics.crossing_time(pm, vm, wm, (0.0, 1.0), side_level)
        right = dynamics.crossing_time(pm, vm, wm, (0.0, -1.0), side_level)
        times[1][moving] = np.minimum(left, right)
        times[2][moving] = dynamics.crossing_time(pm, vm, wm, (1.0, 0.0), back_level)
        times[3][moving] = dynamics.crossing_time(pm, vm, wm, (-1.0, 0.0), bottom_level)
    rest, side, back, bottom = times
    return rest, side, back, bottom


def _swept_line_times(
    swept: _LaneSweep,
    t: NDArray,
    moving: NDArray,
    crossing: NDArray,
    fresh: NDArray,
    levels: tuple[float, float, float],
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """:func:`_curved_line_times` on the lanes' sweep, from now (clock ``t`` (N,) [s]).

    ``crossing`` (N, K, 3) holds each stone's absolute times [s] of reaching its side, back
    and bottom levels, valid where ``fresh`` (N, K): a glide that has not changed still
    reaches its lines when it did. The moving stones without them are searched, in place.
    Only the moving stones are read and written (flat indices: most stones of a lane rest).
    """
    k = moving.shape[1]
    at = np.flatnonzero(moving)
    rows = np.take(swept.rows, at)
    need = ~np.take(fresh, at)
    if np.any(need):
        where = np.compress(need, at)
        side, back, bottom = swept.sweep.play_lines(np.compress(need, rows), *levels)
        now = np.take(t, where // k)[:, None]
        cells = (3 * where[:, None] + np.arange(3)).ravel()
        np.put(crossing, cells, (now + np.stack([side, back, bottom], axis=-1)).ravel())
        np.put(fresh, where, True)
    times = [np.full(moving.shape, np.inf) for _ in range(4)]
    np.put(times[0], at, np.take(swept.sweep.rest_time(), rows))
    kept = np.take(crossing.reshape(-1, 3), at, axis=0)
    ahead = np.maximum(kept - np.take(t, at // k)[:, None], 0.0)
    for line in range(3):
        np.put(times[line + 1], at, ahead[:, line])
    rest, side, back, bottom = times
    return rest, side, back, bottom


def _next_contact(
    p: NDArray,
    v: NDArray,
    w: NDArray,
    t: NDArray,
    live: NDArray,
    moving: NDArray,
    predicted: NDArray,
    stale: NDArray,
    first: NDArray,
    second: NDArray,
    radius: float,
    dynamics: SpinDynamics,
    swept: _LaneSweep | None = None,
) -> tuple[NDArray, NDArray]:
    """(N,) index into ``first``/``second`` of each lane's first pair to touch, and (N,) the
    time [s] from now until it does (>= 0; inf if no pair will).

    ``predicted`` (N, P) holds each pair's absolute contact time [s] (clock ``t`` (N,)); the
    ``stale`` pairs are re-solved in place, and only those of two live stones one of which
    moves can touch (the rest are inf). With the lanes' sweep ``swept`` the pairs are solved
    on it (:func:`_swept_contacts`).
    """
    rows = np.arange(len(t))
    pair, t_hit = np.zeros(len(t), dtype=int), np.full(len(t), np.inf)
    if first.size:
        predicted[stale] = np.inf
        todo = stale & live[:, first] & live[:, second] & (moving[:, first] | moving[:, second])
        lane_of, pair_of = np.nonzero(todo)
        if lane_of.size:
            i, j = first[pair_of], second[pair_of]
            if swept is not None:
                found = _swept_contacts(swept, p, moving, lane_of, i, j, 2.0 * radius)
            else:
                found = dynamics.contact_time(
                    p[lane_of, i],
                    v[lane_of, i],
                    w[lane_of, i],
                    p[lane_of, j],
                    v[lane_of, j],
                    w[lane_of, j],
                    2.0 * radius,
                )
            predicted[lane_of, pair_of] = t[lane_of] + found
        pair = np.argmin(predicted, axis=1)
        t_hit = np.maximum(predicted[rows, pair] - t, 0.0)
    return pair, t_hit


class _LaneSweep(NamedTuple):
    """The sweep of one step (:class:`sim.ice.dynamics.Sweep`) over the stones of N lanes of K
    that move or turn.

    Attributes:
        sweep: The sweep, one row per such stone (in the order of ``at``).
        rows: (N, K) each stone's row in it, -1 for stones at rest without spin.
        at: (B,) the flat indices of the stones in it (moving, or at rest with a spin that
            decays) into (N, K) (lane * K + stone), in the sweep's order.
        lanes: (B,) their lanes.
    """

    sweep: Sweep
    rows: NDArray
    at: NDArray
    lanes: NDArray


def _lane_sweep(
    dynamics: SpinDynamics, p: NDArray, v: NDArray, w: NDArray, moving: NDArray
) -> _LaneSweep | None:
    """The sweep of the stones of the lanes (N, K) that move (``moving``) or turn, for this
    step's line times, contacts and advance; None unless ``dynamics`` has one (the exact
    curled glide, :meth:`sim.ice.dynamics.CurlDynamics.sweep`)."""
    make = getattr(dynamics, "sweep", None)
    if make is None:
        return None
    turning = moving | (w != 0.0)
    at = np.flatnonzero(turning)
    k = moving.shape[1]
    sweep = make(
        np.take(p.reshape(-1, 2), at, axis=0),
        np.take(v.reshape(-1, 2), at, axis=0),
        np.take(w, at),
    )
    if sweep is None:
        return None
    rows = np.full(moving.shape, -1)
    np.put(rows, at, np.arange(len(sweep)))
    return _LaneSweep(sweep, rows, at, at // k)


def _swept_contacts(
    swept: _LaneSweep,
    p: NDArray,
    moving: NDArray,
    lane_of: NDArray,
    i: NDArray,
    j: NDArray,
    distance: float,
) -> NDArray:
    """Contact times [s] from now (Q,) of the pairs (``i``, ``j``) of the lanes ``lane_of``
    (each (Q,)), one stone of which moves (``moving`` (N, K)), on the sweep ``swept``: the
    moving stone first, a stone at rest as its position in ``p`` (N, K, 2) [m]."""
    k = moving.shape[1]
    fi, fj = lane_of * k + i, lane_of * k + j
    mi, mj = np.take(moving, fi), np.take(moving, fj)
    ri, rj = np.take(swept.rows, fi), np.take(swept.rows, fj)
    mover = np.where(mi, ri, rj)
    other = np.where(mi & mj, rj, -1)
    point = np.take(p.reshape(-1, 2), np.where(mi, fj, fi), axis=0)
    return swept.sweep.contact_times(mover, other, point, distance)


def _advance(
    dynamics: SpinDynamics,
    swept: _LaneSweep | None,
    p: NDArray,
    v: NDArray,
    w: NDArray,
    dt: NDArray,
) -> tuple[NDArray, NDArray, NDArray]:
    """The lanes' state (N, K) after ``dt`` (N,) [s] of free glide: on the sweep for the
    stones in it (the others keep their state, as the glide leaves it), else by
    ``dynamics.advance``."""
    if swept is None:
        return dynamics.advance(p, v, w, dt[:, None])
    p, v, w = p.copy(), v.copy(), w.copy()
    q, u, spin = swept.sweep.state(np.take(dt, swept.lanes))
    at = swept.at
    cells = (2 * at[:, None] + np.arange(2)).ravel()
    np.put(p, cells, q.ravel())
    np.put(v, cells, u.ravel())
    np.put(w, at, spin)
    return p, v, w


class _Strikes(NamedTuple):
    """The pairs that met at one event step, in S struck lanes.

    Attributes:
        rows: (S,) the struck lanes (rows of the running lanes), ascending.
        i, j: (S,) the stones of each lane's pair, i < j.
        normal: (S, 2) unit normals from i to j.
        speed: (S,) closing normal speeds (v_i - v_j) . n before the impact [m/s], 0 if the
            stones do not approach (then nothing happens).
        moved: (N, K) the stones a cluster impact set moving (every member of its cluster).
        cluster: The cluster impact of lane 0 (its pairs as stone indices), when it had one and
            the steps are recorded; else None.
    """

    rows: NDArray
    i: NDArray
    j: NDArray
    normal: NDArray
    speed: NDArray
    moved: NDArray
    cluster: ClusterImpact | None


def _impacts(
    p: NDArray,
    v: NDArray,
    w: NDArray,
    live: NDArray,
    c: NDArray,
    work: NDArray,
    struck: NDArray,
    hit_i: NDArray,
    hit_j: NDArray,
    stone: Stone,
    *,
    lanes: NDArray,
    clock: NDArray,
    max_events: int,
    steps: int,
    memory_mb: float,
    keep_lane0: bool,
    grid: _ContactGrid | None = None,
) -> _Strikes:
    """Resolve the impacts of the ``struck`` lanes (S,), whose pairs (``hit_i``, ``hit_j``)
    touch, in place: the velocities ``v`` (N, K, 2) [m/s], spins ``w`` (N, K) [rad/s], the
    impact counts ``c`` (N,) and the units of cluster-impact work ``work`` (N,) of the N running
    lanes of K stones.

    An isolated pair takes the closed-form binary impact (with ``stone.contact_friction``, the
    impact of two spinning stones, :func:`sim.ice.impact.pair_impact`) along the line of centres
    now, or with ``grid`` along a stepped simulator's normal (:func:`_grid_normals`, which
    follows each stone's launch velocity in ``grid.launch``); a pair with a third live stone
    within reach (:func:`_crowded`) is a cluster impact (:func:`_cluster_impacts`, which the
    keyword arguments bound and report on; its stones' spins are kept; ``grid`` does not change
    it). Returns the struck pairs (:class:`_Strikes`).
    """
    moved = np.zeros(live.shape, dtype=bool)
    if not struck.size:
        return _Strikes(struck, hit_i, hit_j, np.zeros((0, 2)), np.zeros(0), moved, None)
    normal = p[struck, hit_j] - p[struck, hit_i]
    normal /= np.hypot(normal[:, 0], normal[:, 1])[:, None]
    closing = v[struck, hit_i] - v[struck, hit_j]
    speed = np.maximum(closing[:, 0] * normal[:, 0] + closing[:, 1] * normal[:, 1], 0.0)
    group = _crowded(p, v, live, struck, hit_i, hit_j, stone)
    binary = ~group & (speed > 0.0)
    lane, bi, bj = struck[binary], hit_i[binary], hit_j[binary]
    if grid is not None and lane.size:
        normal[binary], speed[binary] = _grid_normals(
            p, v, w, clock, (lanes[lane], lane, bi, bj), normal[binary], stone, grid
        )
    if stone.contact_friction > 0.0:
        v[lane, bi], w[lane, bi], v[lane, bj], w[lane, bj], _, _ = pair_impact(
            v[lane, bi], w[lane, bi], v[lane, bj], w[lane, bj], normal[binary],
            stone.radius_m, stone.restitution, stone.contact_friction,
        )  # fmt: skip
    else:
        change = (0.5 * (1.0 + stone.restitution) * speed[binary])[:, None] * normal[binary]
        v[lane, bi] -= change
        v[lane, bj] += change
    c[lane] += 1
    cq = np.flatnonzero(group & (speed > 0.0))
    cluster = None
    if cq.size:
        cluster = _cluster_impacts(
            p, v, live, c, work, moved, struck[cq], hit_i[cq], hit_j[cq], stone,
            lanes=lanes, clock=clock, max_events=max_events, steps=steps, memory_mb=memory_mb,
            keep_lane0=keep_lane0,
        )  # fmt: skip
    if grid is not None:
        grid.launch[lanes[lane], bi] = grid.launch[lanes[lane], bj] = np.nan
        if np.any(moved):
            grid.launch[lanes] = np.where(moved[..., None], np.nan, grid.launch[lanes])
    return _Strikes(struck, hit_i, hit_j, normal, speed, moved, cluster)


class _ContactGrid(NamedTuple):
    """What the isolated impacts of :func:`run_lanes` need to take a stepped simulator's normal
    (``contact_grid_s``, :func:`simulate_batch`).

    Attributes:
        step: The simulator's step [s]; its steps are at the multiples of it on the lanes'
            clocks.
        dynamics: The lanes' dynamics, for the stones' states at a step time.
        ice: The ice of the FCV1 family the glides follow, or None (a constant deceleration).
        launch: (N, K, 2) each stone's velocity [m/s] at the start, by the lanes' first
            index; NaN once the stone has been in an impact (written by :func:`_impacts`).
    """

    step: float
    dynamics: SpinDynamics
    ice: CurlingIce | None
    launch: NDArray


def _contact_grid(
    contact_grid_s: float | None, dynamics: SpinDynamics, velocity: NDArray
) -> _ContactGrid | None:
    """The :class:`_ContactGrid` of ``contact_grid_s`` (checked), ``dynamics`` and the initial
    ``velocity`` (N, K, 2) [m/s] of :func:`run_lanes`, or None for None."""
    step = check_contact_grid(contact_grid_s)
    if step is None:
        return None
    ice = getattr(getattr(dynamics, "glide", None), "ice", None)
    launch = np.array(velocity, dtype=float)
    return _ContactGrid(step, dynamics, ice if isinstance(ice, CurlingIce) else None, launch)


def stepped_offset_m(
    step: float, launch: NDArray, velocity: NDArray, ice: CurlingIce | None
) -> NDArray:
    """Where a stone launched at ``launch`` (..., 2) [m/s] is (..., 2) [m] relative to its exact
    glide, when that glide has reached ``velocity`` (..., 2) [m/s], in a simulator whose steps
    of ``step`` [s] update the velocity first and then move the stone by the new one (Digital
    Curling 3, :mod:`sim.ice.stepped`), to first order in the step.

    The steps' positions ``sum dt v_m`` trail the exact path by the trapezoid's end correction
    ``(v - v0) dt / 2`` (a vector: the curl's turn included), and Euler's speeds ``v_m`` gain on
    the exact ones: where the deceleration is ``f(v)``, by ``(dt / 2) integral from |v| to |v0|
    of ln(f(u) / f(|v0|)) du`` along the path, closed on FCV1's ``f = g (a / (v + b) + c)``
    (``ice``; with ``ice`` None the deceleration is taken constant and there is no gain). From
    2.402 m/s to rest on FCV1: 0.94 mm short, as Digital Curling's draw to the tee measures
    against the exact glide (along the path within 0.04 mm, and sideways, at every step of the
    check shot within 0.07 mm in all).
    """
    v0, v = np.asarray(launch, dtype=float), np.asarray(velocity, dtype=float)
    offset = 0.5 * step * (v - v0)
    if ice is None:
        return offset
    a, b, c = ice.friction_a_m_s, ice.friction_b_m_s, ice.friction_c
    s0, s = np.hypot(v0[..., 0], v0[..., 1]), np.hypot(v[..., 0], v[..., 1])
    gain = _log_integral(s0, a, b, c) - _log_integral(s, a, b, c)
    gain -= (s0 - s) * (np.log(c * (s0 + b) + a) - np.log(s0 + b))
    # Along the path: the heading now, or the launch's once the stone has stopped.
    heading, size = np.where((s > 0.0)[..., None], v, v0), np.where(s > 0.0, s, s0)
    along = np.divide(
        heading, size[..., None], out=np.zeros_like(heading), where=size[..., None] > 0
    )
    return offset + (0.5 * step * gain)[..., None] * along


def _log_integral(u: NDArray, a: float, b: float, c: float) -> NDArray:
    """An antiderivative of ``ln((c (u + b) + a) / (u + b))`` (FCV1's ``ln(f / g)``) in ``u``."""
    outer = c * (u + b) + a
    first = (outer * np.log(outer) - outer) / c if c > 0.0 else u * np.log(a)
    inner = u + b
    return first - (inner * np.log(inner) - inner)


_GRID_SEARCH_STEPS = 16
"""Steps after the touch :func:`_stepped_centres` looks through for the stepped stones' overlap:
their offsets from the exact glides are under a millimetre, which 16 steps close at 6 cm/s."""


def _stepped_centres(
    p: NDArray,
    v: NDArray,
    w: NDArray,
    clock: NDArray,
    pairs: tuple[NDArray, NDArray, NDArray, NDArray],
    grid: _ContactGrid,
    distance: float,
) -> tuple[NDArray, NDArray]:
    """Where a simulator stepping by ``grid.step`` from clock 0 has the B pairs touching now
    (``pairs``: their lanes' first indices, their rows and stones i, j) when it finds their
    contact: (B, 2, 2) the stones' centres [m] at the first step time at or after the lanes'
    ``clock`` [s] at which they are at most ``distance`` [m] apart, and (B,) whether there is
    one within :data:`_GRID_SEARCH_STEPS` steps (else the centres of the last step looked at).

    The centres are the stones' free glides from now (``dynamics.advance``; nothing is moved),
    each moved by its stepped glide's offset (:func:`stepped_offset_m`) while it is on its first
    glide (``launch``; after an impact the offset is not followed): a stepped stone trails its
    exact glide, so its contact may begin a step or more after the first step time."""
    first, lane, i, j = pairs
    t = clock[lane]
    ahead = np.maximum(np.ceil(t / grid.step) * grid.step - t, 0.0)
    both = (lane[:, None], np.stack([i, j], axis=1))
    launch = grid.launch[first[:, None], both[1]]
    known = np.all(np.isfinite(launch), axis=-1)
    launch = np.where(known[..., None], launch, 0.0)
    found = np.zeros(lane.size, dtype=bool)
    centres = np.zeros((lane.size, 2, 2))
    for _ in range(_GRID_SEARCH_STEPS):
        todo = np.flatnonzero(~found)
        duration = np.repeat(ahead[todo, None], 2, axis=1)
        q, u, _ = grid.dynamics.advance(p[both][todo], v[both][todo], w[both][todo], duration)
        offset = stepped_offset_m(grid.step, launch[todo], u, grid.ice)
        centres[todo] = q + np.where(known[todo, :, None], offset, 0.0)
        gap = centres[todo, 1] - centres[todo, 0]
        found[todo] = np.hypot(gap[:, 0], gap[:, 1]) <= distance
        ahead[todo] += grid.step
        if np.all(found):
            break
    return centres, found


def _grid_normals(
    p: NDArray,
    v: NDArray,
    w: NDArray,
    clock: NDArray,
    pairs: tuple[NDArray, NDArray, NDArray, NDArray],
    exact: NDArray,
    stone: Stone,
    grid: _ContactGrid,
) -> tuple[NDArray, NDArray]:
    """The normals (B, 2) and closing normal speeds (B,) [m/s] of B isolated pairs touching
    now at the lanes' ``clock`` t (``pairs``: their lanes' first indices, their rows and stones
    i, j) as a simulator stepping by ``grid.step`` from clock 0 takes them: along the line of
    centres where it finds the contact (:func:`_stepped_centres`: the first step time at or after
    t at which its stones overlap). The impact itself stays at t, from the velocities now (a
    stepped simulator's are those after its step's friction: a step or two of the glide later).

    A pair keeps its ``exact`` normal (the line of centres now) where the step's normal would
    not do as an impact at t: where the stepped stones do not overlap within the steps looked
    at, or the pair does not close along it (a graze past its nearest point by the step, which
    a stepped simulator finds separating or misses), or where the impact along it would leave
    the touching pair closing along ``exact``.
    """
    _, lane, i, j = pairs
    centres, found = _stepped_centres(p, v, w, clock, pairs, grid, 2.0 * stone.radius_m)
    normal = centres[:, 1] - centres[:, 0]
    normal /= np.hypot(normal[:, 0], normal[:, 1])[:, None]
    closing = v[lane, i] - v[lane, j]
    along = closing[:, 0] * normal[:, 0] + closing[:, 1] * normal[:, 1]
    after_i, _, after_j, _, _, _ = pair_impact(
        v[lane, i], w[lane, i], v[lane, j], w[lane, j], normal, stone.radius_m,
        stone.restitution, stone.contact_friction,
    )  # fmt: skip
    still = after_i - after_j
    parts = still[:, 0] * exact[:, 0] + still[:, 1] * exact[:, 1] <= 0.0
    keep = found & (along > 0.0) & parts & np.all(np.isfinite(normal), axis=1)
    exact_speed = closing[:, 0] * exact[:, 0] + closing[:, 1] * exact[:, 1]
    return np.where(keep[:, None], normal, exact), np.where(keep, along, exact_speed)


def _crowded(
    p: NDArray,
    v: NDArray,
    live: NDArray,
    struck: NDArray,
    hit_i: NDArray,
    hit_j: NDArray,
    stone: Stone,
) -> NDArray:
    """(S,) True where a third live stone is within the reach of i or j of a struck pair: a
    gap the stones may close while the contact is loaded (centres within 2r plus
    :func:`sim.cluster_impact.cluster_reach_m` of the speeds of i and j), which makes the
    impact a cluster impact."""
    speed = np.sqrt(np.sum(v[struck, hit_i] ** 2 + v[struck, hit_j] ** 2, axis=1))
    reach = (2.0 * stone.radius_m + _gap_reach(speed, stone.mass_kg))[:, None]
    near = np.zeros((struck.size, p.shape[1]), dtype=bool)
    for hit in (hit_i, hit_j):
        gap = p[struck] - p[struck, hit][:, None, :]
        near |= np.hypot(gap[..., 0], gap[..., 1]) <= reach
    near &= live[struck]
    return np.count_nonzero(near, axis=1) > 2


def _cluster_impacts(
    p: NDArray,
    v: NDArray,
    live: NDArray,
    c: NDArray,
    work: NDArray,
    moved: NDArray,
    cast: NDArray,
    hit_i: NDArray,
    hit_j: NDArray,
    stone: Stone,
    *,
    lanes: NDArray,
    clock: NDArray,
    max_events: int,
    steps: int,
    memory_mb: float,
    keep_lane0: bool,
) -> ClusterImpact | None:
    """Resolve the cluster impacts of the lanes ``cast`` (Q,) set off by the pairs
    (``hit_i``, ``hit_j``), in place on ``v``, ``c`` (one impact per loaded contact), ``work``
    and ``moved`` (N, K), where it marks the members of each cluster; see :func:`_impacts`.

    The impacts of clusters of the same size are solved together (:mod:`sim.cluster_impact`),
    within ``memory_mb`` of working memory. Each impact may use what is left of ``max_events``
    after the ``steps`` and earlier work of its lane; one beyond it raises
    :class:`EventLimitExceeded` naming the lane (``lanes``) and its ``clock`` [s]. Returns the
    impact of lane 0 (its pairs as stone indices) when ``keep_lane0`` and it is among them.
    """
    radius = stone.radius_m
    member, gap_reach = _clusters(p[cast], v[cast], live[cast], hit_i, hit_j, radius, stone.mass_kg)
    size = np.count_nonzero(member, axis=1)
    kept = None
    for count in np.unique(size):
        pick = np.flatnonzero(size == count)
        lane_of = cast[pick]
        index = np.nonzero(member[pick])[1].reshape(pick.size, count)
        solved = resolve_clusters(
            p[lane_of[:, None], index],
            v[lane_of[:, None], index],
            radius,
            stone.restitution,
            max_events - steps - work[lane_of],
            tol=min(float(np.max(gap_reach[pick])), radius),
            memory_mb=memory_mb,
            stiffness_per_mass=STONE_STIFFNESS_N_M / stone.mass_kg,
        )
        work[lane_of] += solved.work
        if np.any(solved.failed):
            bad = lane_of[int(np.argmax(solved.failed))]
            raise EventLimitExceeded(max_events, float(clock[bad]), int(lanes[bad]))
        v[lane_of[:, None], index] = solved.velocity
        c[lane_of] += np.count_nonzero(solved.impulse_per_mass_m_s > 0.0, axis=1)
        moved[lane_of[:, None], index] = True
        if keep_lane0 and lane_of[0] == 0:
            impact = solved.impact(0)
            kept = impact._replace(pairs=index[0][impact.pairs])
    return kept


def _lane0_step(
    t: NDArray,
    p: NDArray,
    v: NDArray,
    w: NDArray,
    strikes: _Strikes,
    gone: NDArray,
    lines: tuple[NDArray, NDArray, NDArray],
    stone: Stone,
) -> LaneStep:
    """The step lane 0 just took: its clock [s], state, impacts, and the stones that left play
    (``gone`` (N, K)) with the line each crossed first (``lines``: the side, back and bottom
    crossing times (N, K) [s] of :func:`_line_times`)."""
    impacts: tuple[Impact, ...] = ()
    if strikes.rows.size and strikes.rows[0] == 0 and strikes.speed[0] > 0.0:
        cluster = strikes.cluster
        if cluster is not None:
            impacts = tuple(
                Impact(int(a), int(b), nn.copy(), float(ww), float(jj))
                for (a, b), nn, ww, jj in zip(
                    cluster.pairs,
                    cluster.normal,
                    cluster.normal_speed_m_s,
                    cluster.impulse_per_mass_m_s,
                    strict=True,
                )
                if jj > 0.0
            )
        else:
            closing = float(strikes.speed[0])
            impacts = (
                Impact(
                    int(strikes.i[0]),
                    int(strikes.j[0]),
                    strikes.normal[0].copy(),
                    closing,
                    0.5 * (1.0 + stone.restitution) * closing,
                ),
            )
    side, back, bottom = lines
    out = np.flatnonzero(gone[0])
    return LaneStep(
        float(t[0]),
        p[0].copy(),
        v[0].copy(),
        impacts,
        tuple(int(s) for s in out),
        tuple(_line(side[0, s], back[0, s], bottom[0, s]) for s in out),
        w[0].copy(),
    )


def _line(side: float, back: float, bottom: float) -> str:
    """Which line a stone that left play crossed first: ``"side"``, ``"back"`` or ``"bottom"``."""
    if side <= back and side <= bottom:
        return "side"
    return "back" if back <= bottom else "bottom"


def _gap_reach(speed: NDArray, mass_kg: float) -> NDArray:
    """Gap [m] a stone joins an impact across, for a bound ``speed`` on the speeds in it (at
    least the contact tolerance)."""
    return np.maximum(cluster_reach_m(speed, mass_kg), TOUCH_TOL_M)


def _clusters(
    position: NDArray,
    velocity: NDArray,
    live: NDArray,
    i: NDArray,
    j: NDArray,
    radius: float,
    mass_kg: float,
) -> tuple[NDArray, NDArray]:
    """(L, K) members of the cluster of the pair (i, j) in each of L lanes (L, K, 2), and (L,)
    the reach [m] they were gathered with: the live stones connected to i or j through gaps
    within the reach of the members' speeds (:func:`sim.cluster_impact.cluster_reach_m` of the
    root of their sum of |v|^2, which bounds every member's speed through the impact). The reach
    grows with the members, so this is repeated until no stone joins."""
    gap = position[:, :, None, :] - position[:, None, :, :]
    dist = np.hypot(gap[..., 0], gap[..., 1])
    both = live[:, :, None] & live[:, None, :]
    rows = np.arange(len(position))
    member = np.zeros(live.shape, dtype=bool)
    member[rows, i] = member[rows, j] = True
    square = np.sum(velocity**2, axis=2)
    while True:
        reach = _gap_reach(np.sqrt(np.sum(np.where(member, square, 0.0), axis=1)), mass_kg)
        touch = both & (dist <= 2.0 * radius + reach[:, None, None])
        grown = member | np.any(touch & member[:, :, None], axis=1)
        if np.array_equal(grown, member):
            return member, reach
        member = grown


def real_array(name: str, value: ArrayLike) -> NDArray:
    """``value`` as a float array; ``InvalidParameter`` naming ``name`` unless every element is
    a real number (bool, complex, strings and objects are refused; NaN/inf are checked later)."""
    if isinstance(value, str | bytes):
        raise InvalidParameter(name, value, "real numbers, not a string")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as error:
        raise InvalidParameter(name, _brief(value), "an array of real numbers") from error
    if raw.dtype.kind not in "iuf":
        raise InvalidParameter(
            name, f"an array of dtype {raw.dtype}", "real numbers (int or float)"
        )
    return raw.astype(float, copy=False)


def _brief(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def as_points(name: str, value: ArrayLike) -> NDArray:
    """``value`` as a float array (M, 2); an empty sequence gives shape (0, 2).

    Raises:
        InvalidParameter: Not real numbers, or not of shape (M, 2) (an empty (0, 3) included).
    """
    array = real_array(name, value)
    if array.size == 0 and array.ndim == 1:
        return np.zeros((0, 2))
    if array.ndim != 2 or array.shape[1] != 2:
        raise InvalidParameter(name, f"an array of shape {array.shape}", "shape (M, 2)")
    return array


def position_bounds(sheet: Sheet, stone: Stone) -> tuple[float, float, float]:
    """(x_min, x_max, y_max) [m]: a stone centred at (x, y) is in play if and only if
    x_min <= x <= x_max and |y| < y_max, i.e. not wholly behind the bottom line (x + r >= 0),
    not wholly beyond the back line (x - r <= back line) and clear of the side lines
    (|y| + r < w/2). The one rule for every position a caller gives (:func:`check_stones`,
    :func:`sim.inverse.check_in_play`), and the event loop's rule for leaving play."""
    r = stone.radius_m
    return -r, sheet.back_line_m + r, sheet.half_width_m - r


def max_stones(sheet: Sheet, stone: Stone) -> int:
    """Most stones that fit in play without overlapping: discs of radius r with centres in play
    lie inside the rectangle x in [-2r, back + 2r], |y| < w/2, so N pi r^2 <= its area."""
    r = stone.radius_m
    area = (sheet.back_line_m + 4.0 * r) * sheet.width_m
    return int(area / (np.pi * r * r))


def check_stones(
    position: NDArray,
    velocity: NDArray,
    sheet: Sheet,
    stone: Stone,
    names: tuple[str, str] = ("positions", "velocities"),
    pairwise: bool = True,
    *,
    first_index: int = 0,
) -> None:
    """Validate an initial layout: finite, in play, not too fast, no two stones overlapping.

    In play is one rule for every position a caller gives (layouts, releases, targets): clear
    of both side lines (|y| + r < w/2), not wholly beyond the back line (x - r <= back line) and
    not wholly behind the bottom line (x + r >= 0), the same comparisons as the event loop's, so
    a stone left in play passes them again.

    Args:
        position: Centres (M, 2) in [m], sheet frame.
        velocity: Velocities (M, 2) in [m/s].
        sheet: The sheet.
        stone: The stones.
        names: Names of ``position`` and ``velocity`` used in error messages.
        pairwise: Whether to check that no two of them overlap (False: independent stones).
        first_index: Index of the first row in error messages (for a chunk of a longer array).

    Raises:
        InvalidParameter: A value is NaN/inf, a speed exceeds MAX_SPEED_M_S, a stone is already
            out of play, or more stones than fit on the sheet.
        OverlappingStones: Two centres are closer than 2 r - 1e-9 m.
    """
    for name, array in zip(names, (position, velocity), strict=True):
        bad = np.flatnonzero(~np.all(np.isfinite(array), axis=1))
        if bad.size:
            q = int(bad[0])
            raise InvalidParameter(
                f"{name}[{q + first_index}]", tuple(array[q].tolist()), "finite numbers"
            )
    fast = np.hypot(velocity[:, 0], velocity[:, 1]) > MAX_SPEED_M_S
    if np.any(fast):
        q = int(np.argmax(fast))
        raise InvalidParameter(
            f"{names[1]}[{q + first_index}]",
            tuple(velocity[q].tolist()),
            f"a speed <= {MAX_SPEED_M_S:g} m/s (see sim.params.MAX_SPEED_M_S)",
        )
    r, half, back = stone.radius_m, sheet.half_width_m, sheet.back_line_m
    x_min, x_max, y_max = position_bounds(sheet, stone)
    # The same comparisons as the event loop's, so a stone left in play passes them again.
    for out, bound in (
        (np.abs(position[:, 1]) >= y_max, f"|y| + r < {half:g} m (else it touches a side line)"),
        (position[:, 0] > x_max, f"x - r <= {back:g} m (else it is beyond the back line)"),
        (position[:, 0] < x_min, "x + r >= 0 m (else it is behind the bottom line)"),
    ):
        if np.any(out):
            q = int(np.argmax(out))
            raise InvalidParameter(
                f"{names[0]}[{q + first_index}]", tuple(position[q].tolist()), bound
            )
    if pairwise and len(position) > max_stones(sheet, stone):
        raise InvalidParameter(
            names[0],
            f"{len(position)} stones",
            f"at most {max_stones(sheet, stone)} (no more fit in play without overlapping)",
        )
    if pairwise and len(position) > 1:
        i, j = np.triu_indices(len(position), 1)
        gap = np.hypot(*(position[i] - position[j]).T)
        close = gap < 2.0 * r - OVERLAP_TOL_M
        if np.any(close):
            q = int(np.argmax(close))
            raise OverlappingStones(int(i[q]), int(j[q]), float(gap[q]), 2.0 * r)


def check_max_events(max_events: object) -> int:
    """``max_events`` if it is an integer >= 1, else ``InvalidParameter``."""
    if (
        isinstance(max_events, bool)
        or not isinstance(max_events, int | np.integer)
        or max_events < 1
    ):
        raise InvalidParameter("max_events", max_events, "an integer >= 1")
    return int(max_events)


def check_memory_limit(memory_limit_mb: object) -> float:
    """``memory_limit_mb`` as a float if it is a finite number > 0, else ``InvalidParameter``."""
    limit = real("memory_limit_mb", memory_limit_mb)
    if limit <= 0.0:
        raise InvalidParameter("memory_limit_mb", memory_limit_mb, "> 0 [MB]")
    return limit


MAX_CONTACT_GRID_S = 0.01
"""Coarsest step [s] ``contact_grid_s`` accepts: ten of Digital Curling's 1 ms steps. A contact
found one such step late has the stones overlapping by up to 4 cm at 4 m/s, well past what a
stepped simulator of stones is built for."""


def check_contact_grid(contact_grid_s: object) -> float | None:
    """``contact_grid_s`` itself for None, else as a float if it is a real number in
    (0, :data:`MAX_CONTACT_GRID_S`] [s]; ``InvalidParameter`` naming the value and the bound
    (a bool, a string, NaN or inf included)."""
    if contact_grid_s is None:
        return None
    real_number = isinstance(contact_grid_s, int | float | np.integer | np.floating)
    if (
        isinstance(contact_grid_s, bool | np.bool_)
        or not real_number
        or not 0.0 < float(contact_grid_s) <= MAX_CONTACT_GRID_S  # type: ignore[arg-type]
    ):
        raise InvalidParameter(
            "contact_grid_s",
            contact_grid_s,
            f"None, or a step in (0, {MAX_CONTACT_GRID_S:g}] s (see sim.batch.MAX_CONTACT_GRID_S)",
        )
    return float(contact_grid_s)  # type: ignore[arg-type]


def require_dynamics(dynamics: object, stone: Stone) -> StoneDynamics:
    """``dynamics``, or the straight-line glide of ``stone`` for None; ``InvalidParameter``
    unless it has the four methods the engine asks."""
    if dynamics is None:
        return StraightLineDynamics.for_stone(stone)
    needed = ("rest_time", "advance", "crossing_time", "contact_time")
    if not all(callable(getattr(dynamics, m, None)) for m in needed):
        raise InvalidParameter(
            "dynamics", type(dynamics).__name__, "a StoneDynamics (rest_time, advance, ...)"
        )
    return dynamics  # type: ignore[return-value]


def as_spin_dynamics(dynamics: StoneDynamics | SpinDynamics) -> SpinDynamics:
    """``dynamics`` itself if it carries spins (it has ``curved``), else its
    :class:`sim.dynamics.SpinCarried` wrapping."""
    if hasattr(dynamics, "curved"):
        return dynamics  # type: ignore[return-value]
    return SpinCarried(dynamics)  # type: ignore[arg-type]


BATCH_MEMORY_LIMIT_MB = 1024.0
"""Default bound on the memory one :func:`simulate_batch` call holds at once [MB = 1e6 bytes]:
its outputs, its copies of the inputs and the working memory of the lanes it runs together
(lanes are run in chunks so that this holds; the chunks change nothing in the results). A batch
whose outputs alone exceed it raises :class:`robots.errors.ResourceLimitExceeded` before
allocating anything; pass ``memory_limit_mb`` to allow more."""

_MB = 1e6


def _lane_bytes(k: int) -> tuple[int, int]:
    """(held, working): bytes per lane of a batch of K stones that stay allocated for the whole
    call (outputs: final_xy 16 K, in_play K, collisions and rest time 16; float copies of y0,
    speed, heading, x0, spin and the release 56), and bytes per lane while a chunk runs (its
    positions and velocities 32 K, and the engine's arrays: ~0.7 kB per stone and ~0.1 kB per
    pair measured with tracemalloc, bounded here by 1 kB per stone and 128 B per pair, plus
    1 kB)."""
    pairs = k * (k - 1) // 2
    return 17 * k + 72, 32 * k + 1024 * k + 128 * pairs + 1024


def _cluster_mb(k: int, memory_limit_mb: float) -> float:
    """Working memory [MB] set aside for cluster impacts in a batch of ``k`` stones: a quarter
    of the limit, at most CLUSTER_WORKING_MB, at least what one impact of all k stones needs."""
    if k <= 2:
        return 0.0
    return max(min(CLUSTER_WORKING_MB, 0.25 * memory_limit_mb), impact_memory_mb(k))


def batch_memory_mb(n: int, k: int, memory_limit_mb: float = BATCH_MEMORY_LIMIT_MB) -> float:
    """Memory [MB] :func:`simulate_batch` needs for ``n`` throws of ``k`` stones (thrown one
    included) under ``memory_limit_mb``, run one lane at a time: the least any chunking holds."""
    held, working = _lane_bytes(k)
    return (n * held + working) / _MB + _cluster_mb(k, memory_limit_mb)


def throws_within(memory_limit_mb: float, k: int, extra_bytes_per_throw: int = 0) -> int:
    """Most throws of ``k`` stones one :func:`simulate_batch` call can take within
    ``memory_limit_mb`` [MB], when the caller holds ``extra_bytes_per_throw`` more per throw
    (0 if not even one fits)."""
    held, working = _lane_bytes(k)
    room = (memory_limit_mb - _cluster_mb(k, memory_limit_mb)) * _MB - working
    return max(int(room // (held + extra_bytes_per_throw)), 0)


_THROW_ARGUMENTS = ("y0", "speed", "heading", "x0", "spin")


def _throws(
    y0: ArrayLike, speed: ArrayLike, heading: ArrayLike, x0: ArrayLike, spin: ArrayLike
) -> tuple[tuple[NDArray, ...], int]:
    """The five arguments as real arrays (no copy of broadcast scalars) and their common
    length N; ``InvalidParameter`` for non-real values, more than one dimension, or lengths
    that do not broadcast."""
    names = _THROW_ARGUMENTS
    arrays = tuple(
        real_array(name, a) for name, a in zip(names, (y0, speed, heading, x0, spin), strict=True)
    )
    for name, a in zip(names, arrays, strict=True):
        if a.ndim > 1:
            raise InvalidParameter(name, f"an array of shape {a.shape}", "scalars or 1-D")
    try:
        (n,) = np.broadcast_shapes(*(np.atleast_1d(a).shape for a in arrays))
    except ValueError as error:
        shapes = ", ".join(f"{name} {np.shape(a)}" for name, a in zip(names, arrays, strict=True))
        raise InvalidParameter(
            ", ".join(names),
            f"shapes {shapes}",
            "lengths that broadcast together (each 1 or the same N)",
        ) from error
    return arrays, int(n)


def _chunk_of(arrays: tuple[NDArray, ...], n: int, start: int, stop: int) -> list[NDArray]:
    """Rows start..stop of the arguments broadcast to length ``n``, as float copies."""
    out = []
    for a in arrays:
        full = np.broadcast_to(np.atleast_1d(a), (n,))
        out.append(np.array(full[start:stop], dtype=float))
    return out


def _check_throws(arrays: list[NDArray], first_index: int) -> None:
    """Every value finite, speeds in [0, MAX_SPEED_M_S], spins within MAX_SPIN_RAD_S, headings
    within MAX_HEADING_RAD;
    ``InvalidParameter`` naming the first bad one (rows counted from ``first_index``)."""
    for name, a in zip(_THROW_ARGUMENTS, arrays, strict=True):
        bad = ~np.isfinite(a)
        bound = "a finite number"
        if name == "speed":
            bad |= (a < 0.0) | (a > MAX_SPEED_M_S)
            bound = f"a finite number in [0, {MAX_SPEED_M_S:g}] m/s (see sim.params.MAX_SPEED_M_S)"
        if name == "spin":
            bad |= np.abs(a) > MAX_SPIN_RAD_S
            bound = f"finite, |spin| <= {MAX_SPIN_RAD_S:g} rad/s (see sim.throw.MAX_SPIN_RAD_S)"
        if name == "heading":  # as a Throw: a larger float carries no heading at all
            bad |= np.abs(a) > MAX_HEADING_RAD
            bound = f"finite, |heading| <= {MAX_HEADING_RAD:g} rad (see sim.throw)"
        if np.any(bad):
            q = int(np.argmax(bad))
            raise InvalidParameter(f"{name}[{q + first_index}]", float(a[q]), bound)


def simulate_batch(
    y0: ArrayLike,
    speed: ArrayLike,
    heading: ArrayLike,
    layout_xy: ArrayLike = (),
    sheet: Sheet = PAPER_SHEET,
    stone: Stone = PAPER_STONE,
    x0: ArrayLike | None = None,
    *,
    spin: ArrayLike = 0.0,
    ice: IceModel | str | None = None,
    dynamics: StoneDynamics | SpinDynamics | None = None,
    max_events: int = 5_000,
    memory_limit_mb: float = BATCH_MEMORY_LIMIT_MB,
    contact_grid_s: float | None = None,
) -> BatchResult:
    """Simulate N throws, each against the same resting layout, exactly as :func:`simulate`.

    Args:
        y0: Release y of each throw in [m], shape (N,) or scalar (broadcast together).
        speed: Release speed U0 in [m/s], in [0, MAX_SPEED_M_S] (10 m/s).
        heading: Release heading phi0 in [rad] from +x, counter-clockwise positive.
        layout_xy: Centres (M, 2) of the resting stones in [m]; may be empty.
        sheet: Sheet parameters (the paper's by default).
        stone: Stone parameters (the paper's by default).
        x0: Release x in [m]; default ``sheet.throw_line_m``.
        spin: Release spin of each thrown stone in [rad/s], counter-clockwise positive,
            |spin| <= MAX_SPIN_RAD_S (10 rad/s); default 0. On an ice that curls a positive
            spin curls to the left; on the paper's ice it only enters impacts with friction.
        ice: An ice model or its registered name (:mod:`sim.ice`); default the paper's ice, on
            which a stone glides straight at ``stone.deceleration_m_s2``. Not with ``dynamics``.
        dynamics: Stone motion model; default the glide of ``ice``.
        max_events: Cap on the events of each throw: its event steps plus the units of work of
            its cluster impacts (:mod:`sim.cluster_impact`); :class:`EventLimitExceeded` beyond.
        memory_limit_mb: Bound on the memory the call holds at once [MB]
            (:data:`BATCH_MEMORY_LIMIT_MB`); the throws are run in chunks that keep to it.
        contact_grid_s: None (default) for the exact impact: an isolated pair's normal is the
            line of centres at the instant t_c the stones touch. A step [s] in
            (0, :data:`MAX_CONTACT_GRID_S`] gives the normal a simulator stepping by it from the
            release finds (Digital Curling 3: 1e-3): the line of centres at the first step time
            ``t_g = ceil(t_c / step) step`` at or after t_c, where the stones' free glides
            already overlap; the impact stays at t_c (kept exact where that normal would not
            part the pair: a graze past its nearest point at t_g). A thin hit's outcome turns
            on that normal. Cluster impacts (a third stone within reach) are unchanged.

    Returns:
        BatchResult with the thrown stone at index 0 and the layout stones after it in order;
        N = 0 throws give empty arrays of the same layout.

    Raises:
        InvalidParameter: Bad shapes or lengths, non-real values, NaN/inf, a speed or spin out
            of range, a stone out of play at the start; an unknown ice; both ``ice`` and
            ``dynamics``; a ``contact_grid_s`` that is neither None nor a step in range.
        OverlappingStones: Two layout stones, or a thrown stone and a layout stone, overlap (the
            error's note names the throw).
        ResourceLimitExceeded: The outputs alone would exceed ``memory_limit_mb`` (raised before
            anything is allocated; the message says how many throws fit).
        EventLimitExceeded: A throw needs more than ``max_events`` events (naming the throw).
    """
    require_sheet(sheet)
    require_stone(stone)
    max_events = check_max_events(max_events)
    limit_mb = check_memory_limit(memory_limit_mb)
    grid = check_contact_grid(contact_grid_s)
    model = batch_dynamics(dynamics, ice, stone)
    arrays, n = _throws(y0, speed, heading, sheet.throw_line_m if x0 is None else x0, spin)
    layout = as_points("layout_xy", layout_xy)
    check_stones(layout, np.zeros_like(layout), sheet, stone, ("layout_xy", "layout velocity"))
    k = len(layout) + 1
    _require_memory(n, k, limit_mb)
    cluster_mb = _cluster_mb(k, limit_mb)
    chunk = _chunk_length(n, k, limit_mb, cluster_mb)
    _check_releases(arrays, n, chunk, layout, sheet, stone)
    final_xy = np.empty((n, k, 2))
    in_play = np.empty((n, k), dtype=bool)
    collisions = np.empty(n, dtype=int)
    rest_time = np.empty(n)
    for s in range(0, n, chunk):
        y, u, h, x, w = _chunk_of(arrays, n, s, min(s + chunk, n))
        part = _simulate_chunk(
            x, y, u, h, w, layout, sheet, stone, model, max_events, cluster_mb, first_index=s,
            contact_grid_s=grid,
        )  # fmt: skip
        stop = s + len(y)
        final_xy[s:stop], in_play[s:stop] = part.final_xy, part.in_play
        collisions[s:stop], rest_time[s:stop] = part.collisions, part.rest_time_s
    return BatchResult(final_xy, in_play, collisions, rest_time)


def batch_dynamics(
    dynamics: StoneDynamics | SpinDynamics | None, ice: IceModel | str | None, stone: Stone
) -> StoneDynamics | SpinDynamics:
    """The motion model a batch runs: ``dynamics`` as given (checked), or the glide of ``ice``
    (an ice model or its registered name; default the paper's straight glide of ``stone``).

    Raises:
        InvalidParameter: Both given, an unknown ice name, or an object that is neither.
    """
    if dynamics is not None:
        if ice is not None:
            raise InvalidParameter("ice", ice, "None when dynamics is given (one motion model)")
        return require_dynamics(dynamics, stone)
    if ice is None:
        return StraightLineDynamics.for_stone(stone)
    from sim.ice import dynamics_for, get_ice

    return dynamics_for(get_ice(ice) if isinstance(ice, str) else ice, stone)


def _require_memory(n: int, k: int, limit_mb: float) -> None:
    """Raise :class:`ResourceLimitExceeded`, saying how many throws fit, unless ``n`` throws of
    ``k`` stones fit in ``limit_mb`` [MB] run one lane at a time (:func:`batch_memory_mb`)."""
    need_mb = batch_memory_mb(n, k, limit_mb)
    if need_mb > limit_mb:
        fit = throws_within(limit_mb, k)
        raise ResourceLimitExceeded(
            "batch memory",
            need_mb,
            limit_mb,
            "MB",
            f"{n} throws of {k} stones; at most {fit} fit, so simulate the throws in parts "
            "or pass memory_limit_mb to simulate_batch",
        )


def _chunk_length(n: int, k: int, limit_mb: float, cluster_mb: float) -> int:
    """Throws of ``k`` stones run together, of ``n``: as many as the working memory left in
    ``limit_mb`` [MB] by the outputs of all n and the cluster impacts' ``cluster_mb`` [MB] holds,
    at most about ``_PAIRS_PER_CHUNK`` stone pairs, at least one."""
    held, working = _lane_bytes(k)
    room = (limit_mb - cluster_mb) * _MB - n * held
    return max(1, min(n, int(room // working), _PAIRS_PER_CHUNK // max(k * (k - 1) // 2, 1)))


def _check_releases(
    arrays: tuple[NDArray, ...],
    n: int,
    chunk: int,
    layout: NDArray,
    sheet: Sheet,
    stone: Stone,
) -> None:
    """Validate all ``n`` throws (the five arguments of :func:`_throws`), ``chunk`` at a time,
    before any is simulated: finite, speeds and spins in range, releases in play and clear of
    every ``layout`` stone (M, 2) [m]. Errors name the first bad throw."""
    for s in range(0, n, chunk):
        part = _chunk_of(arrays, n, s, min(s + chunk, n))
        _check_throws(part, s)
        y, _, _, x, _ = part
        start = np.stack([x, y], axis=-1)
        check_stones(
            start, np.zeros_like(start), sheet, stone, ("release (x0, y0)", "v"), False,
            first_index=s,
        )  # fmt: skip
        if len(layout):
            gap = np.hypot(*(start[:, None, :] - layout[None, :, :]).transpose(2, 0, 1))
            close = gap < 2.0 * stone.radius_m - OVERLAP_TOL_M
            if np.any(close):
                q, m = np.unravel_index(int(np.argmax(close)), close.shape)
                error = OverlappingStones(0, int(m) + 1, float(gap[q, m]), 2.0 * stone.radius_m)
                error.add_note(f"throw {q + s}: release ({x[q]:g}, {y[q]:g}) m")
                raise error


def _simulate_chunk(
    x: NDArray,
    y: NDArray,
    u: NDArray,
    h: NDArray,
    w: NDArray,
    layout: NDArray,
    sheet: Sheet,
    stone: Stone,
    dynamics: StoneDynamics | SpinDynamics,
    max_events: int,
    cluster_mb: float,
    *,
    first_index: int,
    contact_grid_s: float | None = None,
) -> BatchResult:
    """Outcomes of L throws released at (``x``, ``y``) [m] with speed ``u`` [m/s], heading
    ``h`` [rad] and spin ``w`` [rad/s] (each (L,)) against the resting ``layout`` (M, 2) [m].

    A lone stone glides in closed form (:func:`_straight_glide` for the straight-line model,
    else :func:`_free_glide`, one step of the engine); with a layout the event engine runs, its
    cluster impacts within ``cluster_mb`` [MB], its isolated impacts' normals on
    ``contact_grid_s`` (:func:`simulate_batch`). :class:`EventLimitExceeded` names the throw
    counting from ``first_index``, the chunk's first throw.
    """
    k = len(layout) + 1
    if k == 1 and isinstance(dynamics, StraightLineDynamics):
        alone = _straight_glide(x, y, u, h, sheet, stone, dynamics.deceleration_m_s2)
        return alone._replace(
            in_play=alone.in_play & ~short_of_hog(alone.final_xy, sheet, stone.radius_m)
        )
    position = np.empty((len(y), k, 2))
    position[:, 0, 0], position[:, 0, 1] = x, y
    position[:, 1:] = layout
    velocity = np.zeros((len(y), k, 2))
    velocity[:, 0, 0], velocity[:, 0, 1] = u * np.cos(h), u * np.sin(h)
    spin = np.zeros((len(y), k))
    spin[:, 0] = w
    if k == 1:
        if hasattr(dynamics, "curved"):
            swirl = as_spin_dynamics(dynamics)
            alone = _spin_free_glide(position, velocity, spin, sheet, stone, swirl)
        else:
            alone = _free_glide(position, velocity, sheet, stone, dynamics)  # type: ignore[arg-type]
        return alone._replace(
            in_play=alone.in_play & ~short_of_hog(alone.final_xy, sheet, stone.radius_m)
        )
    try:
        return run_lanes(
            position, velocity, sheet, stone, dynamics, max_events,
            cluster_memory_mb=cluster_mb, spin=spin, contact_grid_s=contact_grid_s,
        )  # fmt: skip
    except EventLimitExceeded as error:
        raise EventLimitExceeded(
            error.limit, error.time_s, error.lane + first_index, error.argument
        ) from None


def _free_glide(
    position: NDArray, velocity: NDArray, sheet: Sheet, stone: Stone, dynamics: StoneDynamics
) -> BatchResult:
    """Lone stones (N, 1, 2) of any dynamics: glide to rest, or to where they leave play.

    The same primitives as one step of :func:`run_lanes`, so the result is identical.
    """
    side_level = sheet.half_width_m - stone.radius_m
    rest = dynamics.rest_time(velocity)
    side = np.minimum(
        dynamics.crossing_time(position, velocity, (0.0, 1.0), side_level),
        dynamics.crossing_time(position, velocity, (0.0, -1.0), side_level),
    )
    back = dynamics.crossing_time(
        position, velocity, (1.0, 0.0), sheet.back_line_m + stone.radius_m
    )
    bottom = dynamics.crossing_time(position, velocity, (-1.0, 0.0), stone.radius_m)
    leave = np.minimum(side, np.where(back < rest, back, np.inf))
    leave = np.minimum(leave, np.where(bottom < rest, bottom, np.inf))
    duration = np.minimum(rest, leave)
    final_xy, _ = dynamics.advance(position, velocity, duration)
    in_play = ~(leave <= duration)
    return BatchResult(final_xy, in_play, np.zeros(len(position), dtype=int), duration[:, 0])


def _spin_free_glide(
    position: NDArray,
    velocity: NDArray,
    spin: NDArray,
    sheet: Sheet,
    stone: Stone,
    dynamics: SpinDynamics,
) -> BatchResult:
    """Lone stones (N, 1, 2) with spins (N, 1) of a :class:`SpinDynamics`: glide to rest, or
    to where they leave play, in one step of :func:`run_lanes` (its line times on the sweep
    of the curled glide, whose capsules settle most lines without a search, and its advance),
    so the result is identical to the engine's."""
    radius = stone.radius_m
    levels = (sheet.half_width_m - radius, sheet.back_line_m + radius, radius)
    moving = (velocity[..., 0] != 0.0) | (velocity[..., 1] != 0.0)
    swept = _lane_sweep(dynamics, position, velocity, spin, moving)
    rest, side, back, bottom = _line_times(
        position, velocity, spin, moving, levels, dynamics, swept
    )
    leave = np.minimum(np.minimum(side, back), bottom)
    duration = np.where(moving[:, 0], np.minimum(rest, leave)[:, 0], 0.0)
    final_xy, _, _ = _advance(dynamics, swept, position, velocity, spin, duration)
    in_play = ~(leave <= duration[:, None])
    return BatchResult(final_xy, in_play, np.zeros(len(position), dtype=int), duration)


def _straight_glide(
    x0: NDArray,
    y0: NDArray,
    speed: NDArray,
    heading: NDArray,
    sheet: Sheet,
    stone: Stone,
    deceleration: float,
) -> BatchResult:
    """Closed form of lone straight-line glides, on the path length s along u = (cos, sin).

    The stone stops after S = U^2 / (2a) unless it first touches a side line (|y| reaches
    w/2 - r, at s = (w/2 - r - y0 sign(u_y)) / |u_y| <= S), passes wholly beyond the back line
    (x - r reaches the back line at s = (back + r - x0) / u_x < S) or wholly behind the bottom
    line (x + r reaches 0 at s = (x0 + r) / -u_x < S); then it stays there.
    """
    ux, uy = np.cos(heading), np.sin(heading)
    rest_path = speed * speed / (2.0 * deceleration)
    moving = speed > 0.0
    sideways = np.abs(uy)
    to_side = sheet.half_width_m - stone.radius_m - y0 * np.sign(uy)
    side = np.divide(to_side, sideways, out=np.full_like(y0, np.inf), where=moving & (uy != 0))
    to_back = sheet.back_line_m + stone.radius_m - x0
    back = np.divide(to_back, ux, out=np.full_like(x0, np.inf), where=moving & (ux > 0.0))
    to_bottom = x0 + stone.radius_m
    bottom = np.divide(to_bottom, -ux, out=np.full_like(x0, np.inf), where=moving & (ux < 0.0))
    leaves_side = side <= rest_path
    leaves_back = back < rest_path
    leaves_bottom = bottom < rest_path
    path = np.where(leaves_side, side, rest_path)
    path = np.where(leaves_back & (back < path), back, path)
    path = np.where(leaves_bottom & (bottom < path), bottom, path)
    out = leaves_side | leaves_back | leaves_bottom
    final_xy = np.stack([x0 + ux * path, y0 + uy * path], axis=-1)[:, None, :]
    root = np.sqrt(np.maximum(speed * speed - 2.0 * deceleration * path, 0.0))
    time = np.divide(2.0 * path, speed + root, out=speed / deceleration, where=out)
    return BatchResult(final_xy, ~out[:, None], np.zeros(len(x0), dtype=int), time)
