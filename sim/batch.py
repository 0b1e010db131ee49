"""Many throws at once: the lane-vectorised event engine and :func:`simulate_batch`.

The engine (:func:`run_lanes`) runs N independent simulations ("lanes") of K stones in one numpy
loop. Each iteration advances every unfinished lane to its own next event (contact, leaving
play, rest; see :mod:`sim.multistone` for the rules) and lanes whose stones are all at rest or
out drop out, so the work follows the busiest lane only in the number of iterations. A pair's
predicted contact time is kept until one of its stones changes state (an impact, coming to rest,
leaving play), so a step re-solves only the pairs of the stones it changed.

Impacts of isolated pairs are the closed form, vectorised over lanes; an impact where a third
stone touches the pair is a cluster impact (:mod:`sim.cluster_impact`); the cluster impacts of
one step are solved together, one call per cluster size.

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

from robots.errors import EventLimitExceeded, InvalidParameter, OverlappingStones
from sim.cluster_impact import TOUCH_TOL_M, ClusterImpact, resolve_clusters
from sim.dynamics import StoneDynamics, StraightLineDynamics
from sim.params import PAPER_SHEET, PAPER_STONE, Sheet, Stone

__all__ = [
    "BatchResult",
    "Impact",
    "LaneStep",
    "simulate_batch",
    "run_lanes",
    "check_stones",
    "as_points",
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


def run_lanes(
    position: NDArray,
    velocity: NDArray,
    sheet: Sheet,
    stone: Stone,
    dynamics: StoneDynamics,
    max_events: int,
    record: list[LaneStep] | None = None,
) -> BatchResult:
    """Run N lanes of K stones, ``position``/``velocity`` (N, K, 2) [m], [m/s], to rest.

    Inputs must already be valid (:func:`check_stones`). With ``record`` (for N = 1) every step
    of lane 0 is appended to it. Raises :class:`EventLimitExceeded` once a lane needs more than
    ``max_events`` events (its steps plus the work units of its cluster impacts).
    """
    if (
        isinstance(max_events, bool)
        or not isinstance(max_events, int | np.integer)
        or max_events < 1
    ):
        raise InvalidParameter("max_events", max_events, "an integer >= 1")
    n, k = position.shape[:2]
    final_xy = np.array(position, dtype=float)
    in_play = np.ones((n, k), dtype=bool)
    clock = np.zeros(n)
    hits = np.zeros(n, dtype=int)
    first, second = np.triu_indices(k, 1)
    radius, e = stone.radius_m, stone.restitution
    side_level, back_level = sheet.half_width_m - radius, sheet.back_line_m + radius
    lanes = np.arange(n)
    p, v = final_xy.copy(), np.array(velocity, dtype=float)
    live, t, c = in_play.copy(), clock.copy(), hits.copy()
    work: NDArray = np.zeros(n, dtype=np.int64)  # units of cluster-impact work of each lane
    # Contact predictions are absolute times, kept until a stone of the pair changes state
    # (an impact, coming to rest, leaving play): the glides they were computed from still hold.
    predicted = np.full((n, first.size), np.inf)
    stale = np.ones((n, first.size), dtype=bool)
    steps = 0
    while lanes.size:
        moving = live & ((v[..., 0] != 0.0) | (v[..., 1] != 0.0))
        busy = np.any(moving, axis=1)
        if not np.all(busy):
            done = lanes[~busy]
            final_xy[done], in_play[done], clock[done], hits[done] = (
                x[~busy] for x in (p, live, t, c)
            )
            lanes, p, v, live, t, c, work, moving, predicted, stale = (
                x[busy] for x in (lanes, p, v, live, t, c, work, moving, predicted, stale)
            )
            if not lanes.size:
                break
        if steps + work.max() >= max_events:
            q = int(np.argmax(work))
            raise EventLimitExceeded(max_events, float(t[q]), int(lanes[q]))
        steps += 1
        rest = np.where(moving, dynamics.rest_time(v), np.inf)
        towards_side = np.zeros_like(v)
        towards_side[..., 1] = np.sign(v[..., 1])
        side = np.where(moving, dynamics.crossing_time(p, v, towards_side, side_level), np.inf)
        back = dynamics.crossing_time(p, v, (1.0, 0.0), back_level)
        back = np.where(moving & (back < rest), back, np.inf)
        leave = np.minimum(side, back)
        rows = np.arange(lanes.size)
        pair, t_hit = np.zeros(lanes.size, dtype=int), np.full(lanes.size, np.inf)
        if first.size:
            predicted[stale] = np.inf
            todo = stale & live[:, first] & live[:, second] & (moving[:, first] | moving[:, second])
            lane_of, pair_of = np.nonzero(todo)
            if lane_of.size:
                i, j = first[pair_of], second[pair_of]
                predicted[lane_of, pair_of] = t[lane_of] + dynamics.contact_time(
                    p[lane_of, i], v[lane_of, i], p[lane_of, j], v[lane_of, j], 2.0 * radius
                )
            pair = np.argmin(predicted, axis=1)
            t_hit = np.maximum(predicted[rows, pair] - t, 0.0)
        dt = np.minimum(np.minimum(np.min(rest, axis=1), np.min(leave, axis=1)), t_hit)
        p, v = dynamics.advance(p, v, dt[:, None])
        t = t + dt
        struck = np.flatnonzero(t_hit <= dt)
        moved = np.zeros(moving.shape, dtype=bool)
        normal, w = np.zeros((struck.size, 2)), np.zeros(struck.size)
        clusters: dict[int, ClusterImpact] = {}
        if struck.size:
            hit_i, hit_j = first[pair[struck]], second[pair[struck]]
            normal = p[struck, hit_j] - p[struck, hit_i]
            normal /= np.hypot(normal[:, 0], normal[:, 1])[:, None]
            closing = v[struck, hit_i] - v[struck, hit_j]
            w = np.maximum(closing[:, 0] * normal[:, 0] + closing[:, 1] * normal[:, 1], 0.0)
            # A third live stone touching i or j makes the impact a cluster impact.
            reach = 2.0 * radius + TOUCH_TOL_M
            near = np.zeros((struck.size, k), dtype=bool)
            for hit in (hit_i, hit_j):
                gap = p[struck] - p[struck, hit][:, None, :]
                near |= np.hypot(gap[..., 0], gap[..., 1]) <= reach
            near &= live[struck]
            group = np.count_nonzero(near, axis=1) > 2
            binary = ~group & (w > 0.0)
            change = (0.5 * (1.0 + e) * w[binary])[:, None] * normal[binary]
            v[struck[binary], hit_i[binary]] -= change
            v[struck[binary], hit_j[binary]] += change
            c[struck[binary]] += 1
            # Cluster impacts of the same size are solved together (sim.cluster_impact); the
            # work of each counts against the cap of its lane.
            cq = np.flatnonzero(group & (w > 0.0))
            if cq.size:
                cast = struck[cq]
                member = _clusters(p[cast], live[cast], hit_i[cq], hit_j[cq], radius)
                size = np.count_nonzero(member, axis=1)
                for count in np.unique(size):
                    pick = np.flatnonzero(size == count)
                    lane_of = cast[pick]
                    index = np.nonzero(member[pick])[1].reshape(pick.size, count)
                    solved = resolve_clusters(
                        p[lane_of[:, None], index],
                        v[lane_of[:, None], index],
                        radius,
                        e,
                        max_events - steps - work[lane_of],
                    )
                    work[lane_of] += solved.work
                    if np.any(solved.failed):
                        bad = lane_of[int(np.argmax(solved.failed))]
                        raise EventLimitExceeded(max_events, float(t[bad]), int(lanes[bad]))
                    v[lane_of[:, None], index] = solved.velocity
                    c[lane_of] += np.count_nonzero(solved.impulse_per_mass_m_s > 0.0, axis=1)
                    moved[lane_of[:, None], index] = True
                    if record is not None and lane_of[0] == 0 and cq[pick[0]] == 0:
                        impact = solved.impact(0)
                        clusters[0] = impact._replace(pairs=index[0][impact.pairs])
        gone = leave <= dt[:, None]
        v[gone] = 0.0
        live &= ~gone
        changed = moved | (moving & (v[..., 0] == 0.0) & (v[..., 1] == 0.0))
        if struck.size:
            changed[struck, hit_i] = changed[struck, hit_j] = True
        stale = changed[:, first] | changed[:, second]
        if record is not None:
            impacts: tuple[Impact, ...] = ()
            if struck.size and struck[0] == 0 and w[0] > 0.0:
                if 0 in clusters:
                    cluster = clusters[0]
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
                    impacts = (
                        Impact(
                            int(hit_i[0]),
                            int(hit_j[0]),
                            normal[0].copy(),
                            float(w[0]),
                            0.5 * (1.0 + e) * float(w[0]),
                        ),
                    )
            out = np.flatnonzero(gone[0])
            record.append(
                LaneStep(
                    float(t[0]),
                    p[0].copy(),
                    v[0].copy(),
                    impacts,
                    tuple(int(s) for s in out),
                    tuple("side" if side[0, s] <= back[0, s] else "back" for s in out),
                )
            )
    return BatchResult(final_xy, in_play, hits, clock)


def _clusters(position: NDArray, live: NDArray, i: NDArray, j: NDArray, radius: float) -> NDArray:
    """(L, K) members of the touching cluster of the pair (i, j) in each of L lanes (L, K, 2):
    the live stones connected to i or j through centres within 2r + TOUCH_TOL_M."""
    gap = position[:, :, None, :] - position[:, None, :, :]
    touch = np.hypot(gap[..., 0], gap[..., 1]) <= 2.0 * radius + TOUCH_TOL_M
    touch &= live[:, :, None] & live[:, None, :]
    rows = np.arange(len(position))
    member = np.zeros(live.shape, dtype=bool)
    member[rows, i] = member[rows, j] = True
    while True:
        grown = member | np.any(touch & member[:, :, None], axis=1)
        if np.array_equal(grown, member):
            return member
        member = grown


def as_points(name: str, value: ArrayLike) -> NDArray:
    """``value`` as a float array (M, 2); an empty sequence gives shape (0, 2)."""
    array = np.asarray(value, dtype=float)
    if array.size == 0:
        return np.zeros((0, 2))
    if array.ndim != 2 or array.shape[1] != 2:
        raise InvalidParameter(name, f"an array of shape {array.shape}", "shape (M, 2)")
    return array


def check_stones(
    position: NDArray,
    velocity: NDArray,
    sheet: Sheet,
    stone: Stone,
    names: tuple[str, str] = ("positions", "velocities"),
    pairwise: bool = True,
) -> None:
    """Validate an initial layout: finite, in play, no two stones overlapping.

    Args:
        position: Centres (M, 2) in [m], sheet frame.
        velocity: Velocities (M, 2) in [m/s].
        sheet: The sheet.
        stone: The stones.
        names: Names of ``position`` and ``velocity`` used in error messages.
        pairwise: Whether to check that no two of them overlap (False: independent stones).

    Raises:
        InvalidParameter: A value is NaN/inf, or a stone is already out of play.
        OverlappingStones: Two centres are closer than 2 r - 1e-9 m.
    """
    for name, array in zip(names, (position, velocity), strict=True):
        bad = np.flatnonzero(~np.all(np.isfinite(array), axis=1))
        if bad.size:
            q = int(bad[0])
            raise InvalidParameter(f"{name}[{q}]", tuple(array[q].tolist()), "finite numbers")
    r, half, back = stone.radius_m, sheet.half_width_m, sheet.back_line_m
    # The same comparisons as the event loop's, so a stone left in play passes them again.
    for out, bound in (
        (np.abs(position[:, 1]) >= half - r, f"|y| + r < {half:g} m (else it touches a side line)"),
        (position[:, 0] > back + r, f"x - r <= {back:g} m (else it is beyond the back line)"),
    ):
        if np.any(out):
            q = int(np.argmax(out))
            raise InvalidParameter(f"{names[0]}[{q}]", tuple(position[q].tolist()), bound)
    if pairwise and len(position) > 1:
        i, j = np.triu_indices(len(position), 1)
        gap = np.hypot(*(position[i] - position[j]).T)
        close = gap < 2.0 * r - OVERLAP_TOL_M
        if np.any(close):
            q = int(np.argmax(close))
            raise OverlappingStones(int(i[q]), int(j[q]), float(gap[q]), 2.0 * r)


def _throws(y0, speed, heading, x0) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    arrays = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (y0, speed, heading, x0)))
    if arrays[0].ndim > 1:
        raise InvalidParameter("y0", f"an array of shape {arrays[0].shape}", "scalars or 1-D")
    arrays = [np.atleast_1d(a).astype(float) for a in arrays]
    for name, a in zip(("y0", "speed", "heading", "x0"), arrays, strict=True):
        bad = ~np.isfinite(a) | ((a < 0.0) if name == "speed" else False)
        if np.any(bad):
            q = int(np.argmax(bad))
            bound = "a finite number >= 0" if name == "speed" else "a finite number"
            raise InvalidParameter(f"{name}[{q}]", float(a[q]), bound)
    return tuple(arrays)


def simulate_batch(
    y0: ArrayLike,
    speed: ArrayLike,
    heading: ArrayLike,
    layout_xy: ArrayLike = (),
    sheet: Sheet = PAPER_SHEET,
    stone: Stone = PAPER_STONE,
    x0: ArrayLike | None = None,
    *,
    dynamics: StoneDynamics | None = None,
    max_events: int = 5_000,
) -> BatchResult:
    """Simulate N throws, each against the same resting layout, exactly as :func:`simulate`.

    Args:
        y0: Release y of each throw in [m], shape (N,) or scalar (broadcast together).
        speed: Release speed U0 in [m/s], >= 0.
        heading: Release heading phi0 in [rad] from +x, counter-clockwise positive.
        layout_xy: Centres (M, 2) of the resting stones in [m]; may be empty.
        sheet: Sheet parameters (the paper's by default).
        stone: Stone parameters (the paper's by default).
        x0: Release x in [m]; default ``sheet.throw_line_m``.
        dynamics: Stone motion model; default the straight-line glide of ``stone``.
        max_events: Cap on the events of each throw: its event steps plus the units of work of
            its cluster impacts (:mod:`sim.cluster_impact`); :class:`EventLimitExceeded` beyond.

    Returns:
        BatchResult with the thrown stone at index 0 and the layout stones after it in order.

    Raises:
        InvalidParameter: Bad shapes, NaN/inf, negative speed, a stone out of play at the start.
        OverlappingStones: Two layout stones, or a thrown stone and a layout stone, overlap (the
            error's note names the throw).
    """
    x0 = sheet.throw_line_m if x0 is None else x0
    y0, speed, heading, x0 = _throws(y0, speed, heading, x0)
    layout = as_points("layout_xy", layout_xy)
    check_stones(layout, np.zeros_like(layout), sheet, stone, ("layout_xy", "layout velocity"))
    start = np.stack([x0, y0], axis=-1)
    check_stones(start, np.zeros_like(start), sheet, stone, ("release (x0, y0)", "v"), False)
    if len(layout):
        gap = np.hypot(*(start[:, None, :] - layout[None, :, :]).transpose(2, 0, 1))
        close = gap < 2.0 * stone.radius_m - OVERLAP_TOL_M
        if np.any(close):
            q, m = np.unravel_index(int(np.argmax(close)), close.shape)
            error = OverlappingStones(0, int(m) + 1, float(gap[q, m]), 2.0 * stone.radius_m)
            error.add_note(f"throw {q}: release ({x0[q]:g}, {y0[q]:g}) m")
            raise error
    dynamics = dynamics or StraightLineDynamics.for_stone(stone)
    n, k = len(y0), len(layout) + 1
    if k == 1 and isinstance(dynamics, StraightLineDynamics):
        return _straight_glide(x0, y0, speed, heading, sheet, stone, dynamics.deceleration_m_s2)
    position = np.empty((n, k, 2))
    position[:, 0], position[:, 1:] = start[:, :], layout
    velocity = np.zeros((n, k, 2))
    velocity[:, 0, 0], velocity[:, 0, 1] = speed * np.cos(heading), speed * np.sin(heading)
    if k == 1:
        return _free_glide(position, velocity, sheet, stone, dynamics)
    chunk = max(1, _PAIRS_PER_CHUNK // (k * (k - 1) // 2))
    parts = [
        run_lanes(
            position[s : s + chunk], velocity[s : s + chunk], sheet, stone, dynamics, max_events
        )
        for s in range(0, n, chunk)
    ]
    return BatchResult(*(np.concatenate(field) for field in zip(*parts, strict=True)))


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
    leave = np.minimum(side, np.where(back < rest, back, np.inf))
    duration = np.minimum(rest, leave)
    final_xy, _ = dynamics.advance(position, velocity, duration)
    in_play = ~(leave <= duration)
    return BatchResult(final_xy, in_play, np.zeros(len(position), dtype=int), duration[:, 0])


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
    w/2 - r, at s = (w/2 - r - y0 sign(u_y)) / |u_y| <= S) or passes wholly beyond the back line
    (x - r reaches the back line at s = (back + r - x0) / u_x < S); then it stays there.
    """
    ux, uy = np.cos(heading), np.sin(heading)
    rest_path = speed * speed / (2.0 * deceleration)
    moving = speed > 0.0
    sideways = np.abs(uy)
    to_side = sheet.half_width_m - stone.radius_m - y0 * np.sign(uy)
    side = np.divide(to_side, sideways, out=np.full_like(y0, np.inf), where=moving & (uy != 0))
    to_back = sheet.back_line_m + stone.radius_m - x0
    back = np.divide(to_back, ux, out=np.full_like(x0, np.inf), where=moving & (ux > 0.0))
    leaves_side = side <= rest_path
    leaves_back = back < rest_path
    path = np.where(leaves_side, side, rest_path)
    path = np.where(leaves_back & (back < path), back, path)
    out = leaves_side | leaves_back
    final_xy = np.stack([x0 + ux * path, y0 + uy * path], axis=-1)[:, None, :]
    root = np.sqrt(np.maximum(speed * speed - 2.0 * deceleration * path, 0.0))
    time = np.divide(2.0 * path, speed + root, out=speed / deceleration, where=out)
    return BatchResult(final_xy, ~out[:, None], np.zeros(len(x0), dtype=int), time)
