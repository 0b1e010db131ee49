"""Stones on an ice that curls, between events: curved paths and the first times they meet.

The event-driven simulator asks a dynamics model when each stone stops, where it is after a
time, when it reaches a line and when two stones first touch (:mod:`sim.dynamics`). On an ice
that curls (:class:`sim.ice.params.CurlingIce`) the free glide is exact (a table lookup,
:class:`sim.ice.glide.FreeGlide`), but the paths are curves, so the times at which a stone
reaches a line or another stone have no closed form. :class:`CurlDynamics` finds them by
*conservative advancement*: from a time at which the gap ``g`` (the distance to the line, or
between the two stones' surfaces) is positive, it steps to the first root of a quadratic that
is a proven lower bound of ``g`` over the step,

    g(t + h) >= g(t) + g'(t) h - B h^2 / 2,

where ``B`` bounds ``|g''|`` for the rest of the glide. Every step therefore ends at or before
the true first contact: none is ever stepped over, however the paths curve. Near a transversal
contact the steps converge quadratically (like Newton's method, from the safe side); a grazing
pass is crossed in a few steps of about ``sqrt(2 g / B)``.

The bounds. A stone's acceleration is the friction ``g mu(v)`` along its path and the curl
``v * yaw_rate`` across it, so ``|a| <= sqrt((g mu(0))^2 + (k v^(1 - p))^2)`` for every later
speed below the current one ``v`` (``mu`` falls with speed; ``v^(1-p)`` rises with it). For a
line, ``B = |a|``. For two stones, with ``r`` the vector between their centres and ``e`` its
direction at the step's start, ``|r| >= e . r`` at every later time, and ``e . r`` starts at
``|r|`` with the rate of ``|r|`` and has the second derivative ``e . (a_j - a_i)``: so the gap's
lower bound holds with ``B = |a_i| + |a_j|`` (the separating line through the pair's current
direction moves no faster than the stones' accelerations allow), as for a line.

The sweep (:class:`Sweep`, on the exact glide :class:`sim.ice.glide.FreeGlide`) makes the
searches cheap without giving up that guarantee. Three facts of a free glide are used, each a
proof, never a guess:

* *Path length.* From speed ``u`` down to ``u'`` a stone slides exactly ``S(u) - S(u')``
  (``S`` the closed-form distance to rest), whatever its curl or spin.
* *Capsules.* A curve of length ``l`` from ``A`` to ``B`` has ``|XA| + |XB| <= l`` at each of
  its points ``X``: it lies in the ellipse of foci ``A``, ``B`` and major axis ``l``, hence in
  the capsule (the points within ``sqrt(l^2 - |AB|^2) / 2`` of the segment ``AB``). Each glide
  is cut at the speeds ``u_k`` (``M`` = 8 pieces: 7 of about equal length where it turns, down
  to the speed ``u*`` at which its spin stops, and the straight rest below it) and
  each piece bounded by its capsule; the tables' error ``e`` (``1e-10`` m at the default
  resolution; ``e`` is taken as ``1e-9`` m scaled by the fourth power of the coarsening, so
  ten times that) widens ``l`` by ``4 e``, as the computed path may be ``e`` off the true one
  at both ends and in between. A stone cannot touch a line or another stone during a piece
  whose capsule stays farther from it than the contact distance: such pieces are skipped,
  and a search with no piece left is ``inf`` without a single step.
* *Speed as the clock.* The state at a speed is closed form; the time to reach it from the
  launch is ``T(V) - T(u)``, also closed form. A step that is safe for a time ``h`` (the
  quadratic bound above) is taken to the speed ``u - f(u) h``: as ``f`` grows when the stone
  slows, the true speed after ``h`` is at most that, so the time advanced is at most ``h`` and
  the step stays safe; no speed has to be found from a time inside the searches of one moving
  stone (a line, or a pair with one stone at rest). Pairs of two moving stones search in time,
  from the start, once their whole capsules come within reach.
* *Straight once the spin stops.* A stone whose spin has stopped (or one without spin) goes
  straight to rest: its contact with a line or a stone at rest is then the first root of a
  linear or quadratic equation in the path length, and the speed at which that much path is
  left follows from ``S`` by Newton's method, without a step.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robots.errors import InvalidParameter, ResourceLimitExceeded
from sim.dynamics import StraightLineDynamics
from sim.ice.glide import TABLE_INTERVALS, FreeGlide, _Launch
from sim.ice.params import CurlingIce, IceModel, PaperIce
from sim.params import Stone

__all__ = [
    "CurvedGlide",
    "CurlDynamics",
    "Sweep",
    "dynamics_for",
    "CONTACT_TOL_M",
    "CLOSING_TOL_M_S",
    "MAX_ADVANCEMENT_STEPS",
]

CONTACT_TOL_M = 1e-12
"""A gap [m] at or below which a stone touches a line or another stone (as in
:mod:`sim.dynamics`: the rounding of positions near 40 m is about 7e-15 m)."""

MAX_ADVANCEMENT_STEPS = 10_000
"""Most steps one root search may take. A transversal contact takes about 10-30, a grazing pass
a few more; a search that needs more than this is reported, never cut short silently."""

CLOSING_TOL_M_S = 1e-12
"""A touching gap closes (a contact) only if it closes faster than this [m/s]: slower, the rate
is rounding (two stones moving past each other, a normal speed of ~1e-17 m/s that the impact,
computed another way, may see with the other sign), and the impulse nothing; such a gap is
stepped past like a separating one."""

_SEPARATING_STEP_S = 1e-7
"""Smallest step [s] away from a touching, separating pair (or a stone on its line). In that
time the stones move apart by at most ``(v_i + v_j) * 1e-7`` <= 2e-6 m, so a contact they
could make in it would have a normal speed of that order: an impulse of nothing."""


class CurvedGlide(Protocol):
    """The free glide of a stone on an ice, as :class:`CurlDynamics` needs it (all vectorised:
    positions and velocities ``(..., 2)`` [m], [m/s], spins and times ``(...)`` [rad/s], [s])."""

    def rest_time(self, velocity: NDArray, spin: NDArray) -> NDArray:
        """Time [s] until each stone is at rest (0 if it is)."""

    def state_at(
        self, position: NDArray, velocity: NDArray, spin: NDArray, duration: NDArray
    ) -> tuple[NDArray, NDArray, NDArray]:
        """Position [m], velocity [m/s] and spin [rad/s] after ``duration`` [s] >= 0."""

    def acceleration_bound(self, speed: NDArray) -> NDArray:
        """An upper bound [m/s^2] of |acceleration| for the rest of a glide now at ``speed``."""


def _norm(a: NDArray) -> NDArray:
    return np.hypot(a[..., 0], a[..., 1])


def _safe_step(gap: NDArray, slope: NDArray, bound: NDArray) -> NDArray:
    """The first root h > 0 of ``gap + slope h - bound h^2 / 2`` for ``gap`` > 0 [m], written
    without cancellation as ``2 gap / (sqrt(slope^2 + 2 bound gap) - slope)``; inf where there
    is none (a negative ``bound``: the lower bound is convex and may stay positive)."""
    square = slope * slope + 2.0 * bound * gap
    root = np.sqrt(np.maximum(square, 0.0))
    below = root - slope
    ok = (square >= 0.0) & (below > 0.0)
    return np.where(ok, 2.0 * gap / np.where(ok, below, 1.0), np.inf)


Bounds = list[tuple[NDArray, NDArray]]
"""Bounds of a gap's second derivative [m/s^2], each with the longest step [s] it holds for."""


def _closing_time(gap: NDArray, slope: NDArray) -> NDArray:
    """The time [s] a gap [m] closing at ``slope`` [m/s] takes at that rate (inf if it does
    not close): the step a bound is fitted to."""
    return np.where(slope < 0.0, np.maximum(gap, 0.0) / np.minimum(slope, -1e-300) * -1.0, np.inf)


def _step(gap: NDArray, slope: NDArray, bounds: Bounds) -> NDArray:
    """The longest step [s] from a gap [m] with the rate ``slope`` [m/s] that the ``bounds``
    prove free of contact: for each bound, the first root of ``gap + slope h - bound h^2 / 2``
    capped at the step it holds for; the largest of them (each alone is safe).

    A touching gap that separates (or stays level) steps for as long as the bound proves it
    cannot close again: gap >= slope h - bound h^2 / 2 >= 0 for h <= 2 slope / bound, and at
    least ``_SEPARATING_STEP_S``.
    """
    touching = gap <= CONTACT_TOL_M
    any_touching = touching.any()
    out = np.zeros(gap.shape)
    for bound, longest in bounds:
        step = _safe_step(np.maximum(gap, CONTACT_TOL_M), slope, bound)
        if any_touching:
            # A bound <= 0 keeps a level or separating gap open for as long as it holds.
            apart = np.where(
                bound > 0.0, 2.0 * np.maximum(slope, 0.0) / np.maximum(bound, 1e-300), np.inf
            )
            apart = np.where((bound <= 0.0) & (slope < 0.0), 0.0, apart)
            step = np.where(touching, np.maximum(apart, _SEPARATING_STEP_S), step)
        out = np.maximum(out, np.minimum(step, longest))
    return out


def _advance_roots(
    gap_at: Callable[[NDArray, NDArray], tuple[NDArray, NDArray, Bounds]],
    horizon: NDArray,
    what: str,
    start: NDArray | None = None,
) -> NDArray:
    """First time in [``start``, ``horizon``] (P,) [s] (``start`` default 0) at which
    ``gap_at`` reports a touching, closing gap; ``inf`` where there is none.

    ``gap_at(rows, t)`` returns the gap [m], its rate [m/s] and bounds of the magnitude of its
    second derivative [m/s^2] with the longest steps [s] they hold for (:func:`_step`), for
    the searches ``rows`` at times ``t`` (both (Q,)). The caller proves that no contact comes
    before ``start``.
    """
    t = np.zeros(horizon.shape) if start is None else start.copy()
    found = np.full(horizon.shape, np.inf)
    rows = np.flatnonzero((horizon > 0.0) & (t <= horizon))
    for _ in range(MAX_ADVANCEMENT_STEPS):
        if not rows.size:
            return found
        gap, slope, bounds = gap_at(rows, t[rows])
        closing = (gap <= CONTACT_TOL_M) & (slope < -CLOSING_TOL_M_S)
        found[rows[closing]] = t[rows[closing]]
        t_next = t[rows] + _step(gap, slope, bounds)
        keep = ~closing & (t_next <= horizon[rows])
        rows = rows[keep]
        t[rows] = t_next[keep]
    raise ResourceLimitExceeded(
        what,
        MAX_ADVANCEMENT_STEPS + 1,
        MAX_ADVANCEMENT_STEPS,
        "steps",
        f"{rows.size} search(es) unresolved, the first at t = {float(t[rows[0]]):.6g} s",
    )


_PIECES = 8
"""Pieces of each glide in a :class:`Sweep` (module docstring)."""

_SLACK_M = 1e-9
"""Added to every distance a piece is pruned by [m]: far above the rounding of the distances
between points within 100 m of the origin (~1e-13 m), so no rounding can prune a contact."""

_SHARES = 1.0 - np.arange(_PIECES) / (_PIECES - 1)
"""The shares of ``V**2 - u*^2`` left at the ends of the turning pieces, from 1 down to 0."""


def _path_error_m(glide: FreeGlide) -> float:
    """A bound [m] of how far the computed path of ``glide`` may be from the true one: ten
    times the tables' measured 1e-10 m at the default resolution, scaled as their error (the
    fourth power of the interval) for coarser tables."""
    return 1e-9 * max(1.0, TABLE_INTERVALS / glide._intervals) ** 4


class _Pieces(NamedTuple):
    """The pieces of S glides (module docstring): piece k runs from speed ``speeds[:, k]``
    down to ``speeds[:, k + 1]``.

    Attributes:
        speeds: (S, M + 1) the pieces' end speeds [m/s], from the launch speed down to 0.
        x, y: (S, M + 1) the positions [m] there (launch position first, rest position last).
        vx, vy: (S, M + 1) the velocities [m/s] there.
        radius: (S, M) the radius [m] of each piece's capsule about its chord.
    """

    speeds: NDArray
    x: NDArray
    y: NDArray
    vx: NDArray
    vy: NDArray
    radius: NDArray


_BLOCK = 1 << 14
"""Glides or searches handled per block in a :class:`Sweep` (bounds its working memory to a
few MB and keeps the arrays in cache)."""


def _capsule_radius(path: NDArray, chord: NDArray, error: float) -> NDArray:
    """Radius [m] of the capsule about a chord of length ``chord`` [m] that contains every
    curve of length ``path`` [m] between its ends, when the computed curve and its ends may
    each be ``error`` [m] off the true ones (module docstring)."""
    longest = path + 4.0 * error
    return 0.5 * np.sqrt(np.maximum(longest * longest - chord * chord, 0.0))


class Sweep:
    """The free glides of B stones from one instant on :class:`sim.ice.glide.FreeGlide` ice,
    with the capsules that contain their paths (module docstring), for the event engine's
    questions about all of them at once.

    Built from positions (B, 2) [m], velocities (B, 2) [m/s] and spins (B,) [rad/s] that are
    already valid (finite, speeds within ``MAX_SPEED_M_S``: the engine's checks); nothing is
    checked again. Times are measured from the instant of the sweep. Each glide's rest
    position and whole capsule come with the sweep; its pieces are built the first time a
    search gets past the whole capsule.

    Attributes:
        launch: The glides' launch record (:meth:`FreeGlide._launch`).
        end_x, end_y: (B,) the rest positions [m].
        whole: (B,) the radius [m] of each whole glide's capsule, about the chord from the
            launch to the rest position.
    """

    def __init__(self, glide: FreeGlide, position: NDArray, velocity: NDArray, spin: NDArray):
        self.glide = glide
        self.launch: _Launch = glide._launch(position, velocity, spin)
        self.error_m = _path_error_m(glide)
        launch = self.launch
        count = len(launch.speed)
        self.end_x, self.end_y = glide._rest_xy(launch)
        chord = np.hypot(self.end_x - launch.x, self.end_y - launch.y)
        path = glide._distance_to_rest(launch.speed)
        self.whole = _capsule_radius(path, chord, self.error_m)
        # The whole capsules' bounding boxes (4, B): least and largest x, least and largest y.
        self.box = np.stack(
            [
                np.minimum(launch.x, self.end_x) - self.whole,
                np.maximum(launch.x, self.end_x) + self.whole,
                np.minimum(launch.y, self.end_y) - self.whole,
                np.maximum(launch.y, self.end_y) + self.whole,
            ]
        )
        m = _PIECES
        self._built = np.zeros(count, dtype=bool)
        grid = (count, m + 1)
        self._pieces = _Pieces(
            np.empty(grid), np.empty(grid), np.empty(grid), np.empty(grid), np.empty(grid),
            np.empty((count, m)),
        )  # fmt: skip

    def __len__(self) -> int:
        return len(self.launch.speed)

    def rest_time(self) -> NDArray:
        """(B,) time [s] until each stone is at rest."""
        return self.launch.rest

    def state(self, duration: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """Positions (B, 2) [m], velocities (B, 2) [m/s] and spins (B,) [rad/s] after
        ``duration`` (B,) [s] >= 0: exactly :meth:`FreeGlide.state_at`."""
        return self.glide._state(self.launch, duration)

    def pieces(self, rows: NDArray) -> _Pieces:
        """The pieces and capsules of all glides, built for ``rows`` (S,) where not yet (the
        arrays are indexed by the sweep's rows)."""
        missing = rows[~self._built[rows]]
        if missing.size:
            missing = np.unique(missing)
            for start in range(0, missing.size, _BLOCK):
                self._build(missing[start : start + _BLOCK])
        return self._pieces

    def _build(self, rows: NDArray) -> None:
        """Build the pieces of the glides ``rows``: the states at the speeds
        ``sqrt(u*^2 + (V^2 - u*^2) (1 - k / (M - 1)))``, k < M (the launch itself at k = 0,
        u* at k = M - 1: M - 1 pieces of about equal length where the stone turns) and 0
        (the rest position, at k = M: the last piece is the straight part below u*), the
        times and path lengths to them from the closed forms, and the capsules' radii."""
        glide = self.glide
        launch = _Launch(*(np.take(a, rows)[:, None] for a in self.launch))
        stop = np.minimum(launch.stop, launch.speed)
        turning = np.sqrt(stop * stop + (launch.speed**2 - stop * stop) * _SHARES[None, :])
        speeds = np.concatenate([turning, np.zeros((rows.size, 1))], axis=1)
        speeds[:, 0] = launch.speed[:, 0]
        x, y, vx, vy = self._interior(launch, speeds[:, 1:-1])
        # The launch state at k = 0 (exactly what _at_speed gives there), rest at k = M.
        x = np.concatenate([launch.x, x, self.end_x[rows, None]], axis=1)
        y = np.concatenate([launch.y, y, self.end_y[rows, None]], axis=1)
        stop = np.zeros((rows.size, 1))
        vx = np.concatenate([launch.speed * launch.c0, vx, stop], axis=1)
        vy = np.concatenate([launch.speed * launch.s0, vy, stop], axis=1)
        to_rest = glide._distance_to_rest(speeds)
        path = np.maximum(to_rest[:, :-1] - to_rest[:, 1:], 0.0)
        chord = np.hypot(x[:, 1:] - x[:, :-1], y[:, 1:] - y[:, :-1])
        built = self._pieces
        built.speeds[rows], built.x[rows], built.y[rows] = speeds, x, y
        built.vx[rows], built.vy[rows] = vx, vy
        built.radius[rows] = _capsule_radius(path, chord, self.error_m)
        self._built[rows] = True

    def _interior(self, launch: _Launch, end: NDArray) -> tuple[NDArray, ...]:
        """The states at the interior speeds ``end`` (S, M - 1) of the pieces of glides
        ``launch`` (fields (S, 1)): :meth:`FreeGlide._at_speed`, and for the glides without
        spin (all of them at the launch speed: pieces of no length) the same values without
        the tables (:meth:`FreeGlide._at_launch_speed`)."""
        glide = self.glide
        still = np.all(end == launch.speed, axis=1)
        if not still.any():
            return glide._at_speed(launch, end)
        if still.all():
            return glide._at_launch_speed(launch, end)
        out = [np.empty(end.shape) for _ in range(4)]
        for pick, at in ((still, glide._at_launch_speed), (~still, glide._at_speed)):
            part = _Launch(*(np.compress(pick, a, axis=0) for a in launch))
            for full, value in zip(out, at(part, np.compress(pick, end, axis=0)), strict=True):
                full[pick] = value
        return tuple(out)

    def line_times(self, rows: NDArray, normal: NDArray, offset: NDArray) -> NDArray:
        """First time [s] each stone ``rows`` (S,) reaches the line ``normal . x = offset``
        (normals (S, 2), unit vectors; offsets (S,) [m]) before rest, else inf; 0 for a stone
        already on or beyond its line. A glide whose whole capsule stays short of the line is
        inf at once; of the others, the pieces whose capsules do are skipped."""
        launch = self.launch
        nx, ny = normal[:, 0], normal[:, 1]
        ahead = offset - (nx * launch.x[rows] + ny * launch.y[rows])
        out = np.where(ahead <= 0.0, 0.0, np.inf)
        # The whole capsule reaches at most its higher end plus its radius along n.
        reach = np.maximum(
            nx * launch.x[rows] + ny * launch.y[rows], nx * self.end_x[rows] + ny * self.end_y[rows]
        )
        near = reach + self.whole[rows] >= offset - CONTACT_TOL_M - _SLACK_M
        todo = np.flatnonzero((ahead > 0.0) & (launch.speed[rows] > 0.0) & near)
        for start in range(0, todo.size, _BLOCK):
            block = todo[start : start + _BLOCK]
            out[block] = self._line_block(rows[block], normal[block], offset[block])
        return out

    def play_lines(
        self, rows: NDArray, side: float, back: float, bottom: float
    ) -> tuple[NDArray, NDArray, NDArray]:
        """Times [s] (S,) at which the stones ``rows`` (S,) reach a side level (``|y| = side``
        [m], either side line), the back level (``x = back``) and the bottom level
        (``x = -bottom``) before rest, else inf: :meth:`line_times`, all four lines of every
        stone in one search."""
        count = rows.size
        normal = np.repeat(np.array([[0.0, 1.0], [0.0, -1.0], [1.0, 0.0], [-1.0, 0.0]]), count, 0)
        offset = np.repeat(np.array([side, side, back, bottom]), count)
        left, right, far, near = self.line_times(np.tile(rows, 4), normal, offset).reshape(4, -1)
        return np.minimum(left, right), far, near

    def _line_block(self, rows: NDArray, n: NDArray, offset: NDArray) -> NDArray:
        """:meth:`line_times` of the moving stones ``rows`` (S,), short of their lines."""
        pc = self.pieces(rows)
        nx, ny = np.ascontiguousarray(n[:, 0]), np.ascontiguousarray(n[:, 1])
        x, y, radius = (np.take(a, rows, axis=0) for a in (pc.x, pc.y, pc.radius))
        level = nx[:, None] * x + ny[:, None] * y
        # The capsule of piece k reaches at most its higher end plus its radius along n.
        top = np.maximum(level[:, :-1], level[:, 1:]) + radius
        candidate = top >= offset[:, None] - CONTACT_TOL_M - _SLACK_M

        def gap_of(q, x, y, vx, vy):
            nqx, nqy = np.take(nx, q), np.take(ny, q)
            gap = np.take(offset, q) - (nqx * x + nqy * y)
            slope = -(nqx * vx + nqy * vy)
            return _Plane(gap, slope, nqx, nqy), _no_more_planes

        def straight_of(q, x, y, ux, uy):
            nqx, nqy = np.take(nx, q), np.take(ny, q)
            gap = np.maximum(np.take(offset, q) - (nqx * x + nqy * y), 0.0)
            rate = nqx * ux + nqy * uy
            return np.where(rate > 0.0, gap / np.where(rate > 0.0, rate, 1.0), np.inf)

        return _single_search(
            self, rows, pc, candidate, (gap_of, straight_of), "line crossing search"
        )

    def contact_times(self, i: NDArray, j: NDArray, point: NDArray, distance: float) -> NDArray:
        """First time [s] each pair's centres are ``distance`` [m] apart and approaching,
        within the first rest of a moving stone of the pair, else inf.

        Pair p is the stone ``i[p]`` (a row of the sweep, moving) and either the stone
        ``j[p]`` (a row, moving) or, where ``j[p] < 0``, a stone at rest at ``point[p]``
        (P, 2) [m]. Touching and separating at the start is not a contact. Pairs whose whole
        capsules (a stone at rest: a point) stay apart cannot touch before either rests: inf
        at once.
        """
        out = np.full(i.shape, np.inf)
        reach = distance + CONTACT_TOL_M + _SLACK_M
        # The bounding boxes first, the capsules of the pairs they leave (gathers of single
        # rows: np.take, np.compress).
        single = np.flatnonzero(self._in_box(i, j, point, reach))
        if single.size:
            a = np.take(i, single)
            x0, y0, x1, y1, whole = (
                np.take(r, a)
                for r in (self.launch.x, self.launch.y, self.end_x, self.end_y, self.whole)
            )
            px, py = np.take(point[:, 0], single), np.take(point[:, 1], single)
            square = _point_segment_square(px, py, x0, y0, x1, y1)
            single = np.compress(square <= (reach + whole) ** 2, single)
        for start in range(0, single.size, _BLOCK):
            block = single[start : start + _BLOCK]
            out[block] = self._contacts_at_rest(
                np.take(i, block), np.take(point, block, axis=0), distance
            )
        both = self._moving_pairs(i, j, reach)
        for start in range(0, both.size, _BLOCK):
            block = both[start : start + _BLOCK]
            out[block] = self._contacts_moving(np.take(i, block), np.take(j, block), distance)
        return out

    def _in_box(self, i: NDArray, j: NDArray, point: NDArray, reach: float) -> NDArray:
        """(P,) True for the pairs of :meth:`contact_times` with a stone at rest (``j < 0``)
        whose point lies within ``reach`` [m] of the moving stone's whole bounding box."""
        px, py = point[:, 0], point[:, 1]
        x_lo, x_hi, y_lo, y_hi = (
            self.box[0] - reach,
            self.box[1] + reach,
            self.box[2] - reach,
            self.box[3] + reach,
        )
        inside = j < 0
        inside &= px >= np.take(x_lo, i)
        inside &= px <= np.take(x_hi, i)
        inside &= py >= np.take(y_lo, i)
        inside &= py <= np.take(y_hi, i)
        return inside

    def _moving_pairs(self, i: NDArray, j: NDArray, reach: float) -> NDArray:
        """The pairs of :meth:`contact_times` of two moving stones (``j >= 0``) whose whole
        bounding boxes, then whole capsules, come within ``reach`` [m]."""
        both = np.flatnonzero(j >= 0)
        if not both.size:
            return both
        a, b = np.take(i, both), np.take(j, both)
        box = self.box
        ba, bb = np.take(box, a, axis=1), np.take(box, b, axis=1)
        inside = (ba[0] <= bb[1] + reach) & (bb[0] <= ba[1] + reach)
        inside &= (ba[2] <= bb[3] + reach) & (bb[2] <= ba[3] + reach)
        both, a, b = (np.compress(inside, r) for r in (both, a, b))
        x0, y0, x1, y1 = self.launch.x, self.launch.y, self.end_x, self.end_y
        gap = _segment_distance(x0[a], y0[a], x1[a], y1[a], x0[b], y0[b], x1[b], y1[b])
        return np.compress(gap - self.whole[a] - self.whole[b] <= reach, both)

    def _contacts_at_rest(self, i: NDArray, point: NDArray, distance: float) -> NDArray:
        """:meth:`contact_times` of the moving stones ``i`` (S,) with stones at rest at
        ``point`` (S, 2) [m]."""
        pc = self.pieces(i)
        px, py = np.ascontiguousarray(point[:, 0]), np.ascontiguousarray(point[:, 1])
        x, y, radius = (np.take(a, i, axis=0) for a in (pc.x, pc.y, pc.radius))
        square = _point_segment_square(
            px[:, None], py[:, None], x[:, :-1], y[:, :-1], x[:, 1:], y[:, 1:]
        )
        candidate = square <= (distance + CONTACT_TOL_M + _SLACK_M + radius) ** 2

        def gap_of(q, x, y, vx, vy):
            rx, ry = x - np.take(px, q), y - np.take(py, q)
            length = np.hypot(rx, ry)
            now = _Plane(
                length - distance, (rx * vx + ry * vy) / length, -rx / length, -ry / length
            )

            def ahead(keep: NDArray | None) -> list[_Plane]:
                parts = [rx, ry, vx, vy, length]
                if keep is not None:
                    parts = [np.compress(keep, a) for a in parts]
                return [_ahead(parts[0], parts[1], parts[2], parts[3], parts[4], distance)]

            return now, ahead

        def straight_of(q, x, y, ux, uy):
            rx, ry = x - np.take(px, q), y - np.take(py, q)
            return _straight_meeting(rx, ry, ux, uy, distance)

        return _single_search(self, i, pc, candidate, (gap_of, straight_of), "contact search")

    def _contacts_moving(self, i: NDArray, j: NDArray, distance: float) -> NDArray:
        """:meth:`contact_times` of pairs of moving stones ``i``, ``j`` (S,), whose whole
        capsules come within reach: searched in time, up to the first rest of the two (most
        are pairs that have just struck each other, which the first step sends apart)."""
        glide, launch = self.glide, self.launch
        horizon = np.minimum(np.take(launch.rest, i), np.take(launch.rest, j))

        def gap_at(rows: NDArray, t: NDArray) -> tuple[NDArray, NDArray, Bounds]:
            # Both stones of every pair in one array (i first): one call of each glide step.
            count = rows.size
            both = np.concatenate([np.take(i, rows), np.take(j, rows)])
            sign = np.take(launch.sign, both)
            if not t.any():  # the first step starts from the launch states themselves
                first = (launch.x, launch.y, launch.speed, launch.c0, launch.s0)
                x, y, s, c, o = (np.take(a, both) for a in first)
                vx, vy = s * c, s * o
            else:
                at = launch.take(both)
                s = glide._end_speed(at, np.concatenate([t, t]))
                x, y, vx, vy = glide._at_speed(at, s)
            xi, yi, vxi, vyi, si, sign_i = (a[:count] for a in (x, y, vx, vy, s, sign))
            xj, yj, vxj, vyj, sj, sign_j = (a[count:] for a in (x, y, vx, vy, s, sign))
            rx, ry, dx, dy = xj - xi, yj - yi, vxj - vxi, vyj - vyi
            length = np.hypot(rx, ry)
            slope = (rx * dx + ry * dy) / length
            bound = glide._acceleration_bound(s)
            ever = bound[:count] + bound[count:]
            # The directed bounds of both stones along the line between them (unit e from i
            # to j): the gap's second derivative is e . a_j - e . a_i.
            ex, ey = rx / length, ry / length
            safe_i, safe_j = np.maximum(si, 1e-300), np.maximum(sj, 1e-300)
            # Stone i closes the gap moving along e, stone j moving along -e.
            side_i = sign_i * (ex * vyi - ey * vxi) / safe_i
            side_j = -sign_j * (ex * vyj - ey * vxj) / safe_j
            estimate = _closing_time(length - distance, slope)
            directed, caps = glide._approach_bound(
                np.concatenate([safe_i, safe_j]),
                np.concatenate([(ex * vxi + ey * vyi) / safe_i, -(ex * vxj + ey * vyj) / safe_j]),
                np.concatenate([side_i, side_j]),
                sign,
                np.concatenate([estimate, estimate]),
            )
            cap = np.minimum(caps[:count], caps[count:])
            joint = directed[:count] + directed[count:]
            return length - distance, slope, [(ever, np.full(length.shape, np.inf)), (joint, cap)]

        return _advance_roots(gap_at, horizon, "contact search")


class _Plane(NamedTuple):
    """A gap [m] that closes along a fixed unit direction (dx, dy) (the distance to a line, or
    the separating line of two stones), with its rate [m/s]."""

    gap: NDArray
    slope: NDArray
    dx: NDArray
    dy: NDArray


def _ahead(
    rx: NDArray, ry: NDArray, vx: NDArray, vy: NDArray, length: NDArray, distance: float
) -> _Plane:
    """A second gap for a stone at (rx, ry) [m] from a stone at rest (``length`` = |r|),
    moving at (vx, vy) [m/s]: the separating line through the direction in which the straight
    continuation of its path would meet the other at ``distance`` [m] (or pass it closest).
    For any fixed unit ``e``, ``|r| - distance >= e . r - distance``, so this too is a lower
    bound of the gap, and the one that best anticipates the contact."""
    speed = np.maximum(np.hypot(vx, vy), 1e-300)
    ux, uy = vx / speed, vy / speed
    b = rx * ux + ry * uy
    c = (length - distance) * (length + distance)
    square = b * b - c
    meets = (b < 0.0) & (square >= 0.0)
    root = np.sqrt(np.maximum(square, 0.0))
    s = np.where(meets, c / np.where(meets, root - b, 1.0), np.maximum(-b, 0.0))
    ex, ey = rx + ux * s, ry + uy * s
    norm = np.hypot(ex, ey)
    ok = norm > 0.0
    ex = np.where(ok, ex / np.where(ok, norm, 1.0), rx / length)
    ey = np.where(ok, ey / np.where(ok, norm, 1.0), ry / length)
    return _Plane(ex * rx + ey * ry - distance, ex * vx + ey * vy, -ex, -ey)


def _straight_meeting(
    rx: NDArray, ry: NDArray, ux: NDArray, uy: NDArray, distance: float
) -> NDArray:
    """Path length [m] (>= 0) along the straight line from (rx, ry) [m] (relative to a point)
    in the unit direction (ux, uy) at which the distance to the point first falls to
    ``distance`` [m] while closing; inf if it never does: the first root of
    ``s^2 + 2 (r . u) s + |r|^2 - distance^2``, written without cancellation."""
    b = rx * ux + ry * uy
    c = rx * rx + ry * ry - distance * distance
    square = b * b - c
    # A stone already touching meets the other only by closing, which the search has seen.
    apart = c > 2.0 * distance * CONTACT_TOL_M
    meets = (b < 0.0) & (square >= 0.0) & apart
    below = np.sqrt(np.maximum(square, 0.0)) - b
    s = np.maximum(c, 0.0) / np.where(meets, below, 1.0)
    return np.where(meets, s, np.inf)


def _point_segment_square(px, py, ax, ay, bx, by) -> NDArray:
    """Squared distance [m^2] from the points (px, py) to the segments from (ax, ay) to
    (bx, by) (broadcast arrays; a segment may be a single point)."""
    dx, dy = bx - ax, by - ay
    qx, qy = px - ax, py - ay
    length2 = dx * dx + dy * dy
    s = (qx * dx + qy * dy) / np.where(length2 > 0.0, length2, 1.0)
    s = np.minimum(np.maximum(s, 0.0), 1.0)
    ex, ey = qx - s * dx, qy - s * dy
    return ex * ex + ey * ey


def _point_segment_distance(px, py, ax, ay, bx, by) -> NDArray:
    """Distance [m] from the points (px, py) to the segments from (ax, ay) to (bx, by)."""
    return np.sqrt(_point_segment_square(px, py, ax, ay, bx, by))


def _segment_distance(ax, ay, bx, by, cx, cy, dx, dy) -> NDArray:
    """A lower bound [m] of the distance between the segments AB and CD (broadcast arrays):
    the distance itself, or 0 where the segments cross or lie on one line (the orientation
    test cannot tell those apart, and 0 is always a lower bound)."""
    gap = np.minimum(
        np.minimum(
            _point_segment_distance(ax, ay, cx, cy, dx, dy),
            _point_segment_distance(bx, by, cx, cy, dx, dy),
        ),
        np.minimum(
            _point_segment_distance(cx, cy, ax, ay, bx, by),
            _point_segment_distance(dx, dy, ax, ay, bx, by),
        ),
    )
    ux, uy, wx, wy = bx - ax, by - ay, dx - cx, dy - cy
    o1 = ux * (cy - ay) - uy * (cx - ax)
    o2 = ux * (dy - ay) - uy * (dx - ax)
    o3 = wx * (ay - cy) - wy * (ax - cx)
    o4 = wx * (by - cy) - wy * (bx - cx)
    cross = (o1 * o2 <= 0.0) & (o3 * o4 <= 0.0)
    return np.where(cross, 0.0, gap)


def _next_candidate(candidate: NDArray) -> NDArray:
    """(S, M + 1): for each piece k the first candidate piece k' >= k, M if none (and at
    k = M, past the last piece)."""
    count, m = candidate.shape
    index = np.where(candidate, np.arange(m)[None, :], m)
    out = np.full((count, m + 1), m)
    out[:, :m] = np.minimum.accumulate(index[:, ::-1], axis=1)[:, ::-1]
    return out


def _straight_search(
    glide: FreeGlide,
    launch: _Launch,
    act: NDArray,
    where: NDArray,
    u: NDArray,
    state: tuple[NDArray, NDArray, NDArray, NDArray],
    straight_of: Callable[..., NDArray],
    found: NDArray,
) -> None:
    """The searches ``act[where]`` of :func:`_single_search` whose stones go straight from
    their speeds ``u[where]`` [m/s] to rest: the path length to the contact along the line
    (``straight_of``), the speed at which that much path is left to rest, and its time, in
    place in ``found``; nothing if the stone stops first."""
    x, y, ux, uy = (a[where] for a in state)
    path = straight_of(act[where], x, y, ux, uy)
    left = glide._distance_to_rest(u[where]) - path
    hit = np.isfinite(path) & (left >= 0.0)
    if hit.any():
        speed = glide._speed_at_distance(left[hit])
        rows = where[hit]
        found[act[rows]] = launch.rest[rows] - glide._time_to_rest(speed)


_MorePlanes = Callable[[NDArray | None], list[_Plane]]
"""Further lower bounds of a search's gap, for a mask of its searches (None: all of them)."""


def _no_more_planes(keep: NDArray | None) -> list[_Plane]:
    """No further lower bounds of a gap (a line's distance is its own bound)."""
    return []


def _plane_steps(
    glide: FreeGlide,
    launch: _Launch,
    u: NDArray,
    heading: tuple[NDArray, NDArray],
    ever: NDArray,
    planes: list[_Plane],
) -> NDArray:
    """The longest steps [s] that the gaps ``planes`` of :func:`_single_search` prove free
    of contact, for stones of ``launch`` now at speeds ``u`` [m/s] with the unit headings
    ``heading`` (ux, uy), under the bound ``ever`` [m/s^2] of their accelerations."""
    ux, uy = heading
    always = np.full(u.shape, np.inf)
    step = np.zeros(u.shape)
    terms = glide._approach_terms(u, launch.sign)
    for k, plane in enumerate(planes):
        # Over a short turn the friction works against an approach: the directed bound.
        side = launch.sign * (plane.dx * uy - plane.dy * ux)
        estimate = _closing_time(plane.gap, plane.slope)
        directed, cap = glide._approach_bound(
            u, plane.dx * ux + plane.dy * uy, side, launch.sign, estimate, terms
        )
        more = _step(plane.gap, plane.slope, [(ever, always), (directed, cap)])
        # A further bound proves only the stretch to its own first root (nothing if it is
        # already closed).
        step = np.maximum(step, more if k == 0 else np.where(plane.gap > CONTACT_TOL_M, more, 0))
    return step


def _single_search(
    sweep: Sweep,
    rows: NDArray,
    pieces: _Pieces,
    candidate: NDArray,
    target: tuple[Callable[..., tuple[_Plane, _MorePlanes]], Callable[..., NDArray]],
    what: str,
) -> NDArray:
    """Conservative advancement on the speed of one moving stone (module docstring): the
    first time [s] after the sweep at which ``gap_of`` reports a touching, closing gap for
    the stones ``rows`` (S,), searching only the ``candidate`` pieces (S, M) of their
    ``pieces`` (the sweep's, indexed by its rows); inf if none.

    ``target`` is (``gap_of``, ``straight_of``). ``gap_of(q, x, y, vx, vy)`` returns, for the
    searches ``q`` at their stone's position (x, y) [m] and velocity (vx, vy) [m/s], the gap
    (:class:`_Plane`: a line, or the separating line of a stone at rest; module docstring),
    and a function of a mask of those searches (None: all) that gives more lower bounds of
    the gap there, each of which also proves the stretch before its first root free of
    contact (asked only for the searches that go on). ``straight_of(q, x, y, ux, uy)``
    returns the path length [m] to the first contact along the straight line in the unit
    direction (ux, uy), inf if none:
    a stone whose spin has stopped (or never had one) goes straight to rest, so its search
    ends there in closed form (the path length to the speed at which it happens, the inverse
    of the closed-form ``S``).
    """
    gap_of, straight_of = target
    glide = sweep.glide
    m = _PIECES
    found = np.full(rows.size, np.inf)
    following = _next_candidate(candidate)
    act = np.flatnonzero(following[:, 0] < m)
    if not act.size:
        return found
    # Gathers of single rows and cells (np.take, np.compress: the fast paths).
    cells = np.take(rows, act) * (m + 1) + np.take(following[:, 0], act)
    grid = np.take(pieces.speeds, np.take(rows, act), axis=0)
    u = np.take(pieces.speeds, cells)
    launch = sweep.launch.take(np.take(rows, act))
    # The bound at the start speed holds for the rest of each glide.
    ever = glide._acceleration_bound(u)
    # The first states are the pieces' own.
    state = tuple(np.take(a, cells) for a in (pieces.x, pieces.y, pieces.vx, pieces.vy))
    for _ in range(MAX_ADVANCEMENT_STEPS):
        if not act.size:
            return found
        x, y, vx, vy = state if state else glide._at_speed(launch, u)
        state = ()
        first, more = gap_of(act, x, y, vx, vy)
        gap, slope = first.gap, first.slope
        closing = (gap <= CONTACT_TOL_M) & (slope < -CLOSING_TOL_M_S)
        if closing.any():
            found[act[closing]] = launch.rest[closing] - glide._time_to_rest(u[closing])
        ux, uy = vx / u, vy / u
        # Below u* the rest of the glide is a straight line: its contact in closed form.
        straight = ~closing & (u <= launch.stop)
        if straight.any():
            where = np.flatnonzero(straight)
            _straight_search(glide, launch, act, where, u, (x, y, ux, uy), straight_of, found)
            closing = closing | straight
        if 4 * np.count_nonzero(closing) > closing.size:
            # Most searches are done (stones without spin go straight at once): the steps only
            # for the others.
            left = ~closing
            act, u, ever, ux, uy = (np.compress(left, a) for a in (act, u, ever, ux, uy))
            grid, launch = np.compress(left, grid, axis=0), launch.take(left)
            planes = [_Plane(*(np.compress(left, a) for a in first)), *more(left)]
            closing = np.zeros(act.size, dtype=bool)
        else:
            planes = [first, *more(None)]
        step = _plane_steps(glide, launch, u, (ux, uy), ever, planes)
        # The true speed after the step is at most u - f(u) h (f grows as the stone slows), so
        # this speed is reached no later than the safe time.
        u_next = u - glide._deceleration(u) * step
        piece = np.count_nonzero(grid[:, 1:] >= u_next[:, None], axis=1)
        jump = np.take(following, act * (m + 1) + piece)
        keep = ~closing & (jump < m)
        # A piece with no candidate is skipped to the start of the next one that has.
        skip = np.take(grid, np.arange(act.size) * (m + 1) + np.minimum(jump, m))
        u_next = np.where(jump == piece, u_next, skip)
        act, u, ever = (np.compress(keep, a) for a in (act, u_next, ever))
        grid = np.compress(keep, grid, axis=0)
        launch = launch.take(keep)
    raise ResourceLimitExceeded(
        what,
        MAX_ADVANCEMENT_STEPS + 1,
        MAX_ADVANCEMENT_STEPS,
        "steps",
        f"{act.size} search(es) unresolved",
    )


@dataclass(frozen=True)
class CurlDynamics:
    """Stone motion on an ice that curls, for the event-driven simulator (see module docstring).

    Attributes:
        glide: The exact free glide of the ice (:class:`CurvedGlide`).
    """

    glide: CurvedGlide
    curved: bool = True

    def rest_time(self, velocity: NDArray, spin: NDArray) -> NDArray:
        """Time [s] until each stone of ``velocity (..., 2)`` [m/s], ``spin (...)`` is at rest."""
        return self.glide.rest_time(np.asarray(velocity, dtype=float), np.asarray(spin, float))

    def advance(
        self, position: NDArray, velocity: NDArray, spin: NDArray, duration: ArrayLike
    ) -> tuple[NDArray, NDArray, NDArray]:
        """Position [m], velocity [m/s] and spin [rad/s] after ``duration`` [s] >= 0."""
        return self.glide.state_at(position, velocity, spin, np.asarray(duration, dtype=float))

    def sweep(self, position: NDArray, velocity: NDArray, spin: NDArray) -> Sweep | None:
        """The :class:`Sweep` of stones at positions (B, 2) [m], velocities (B, 2) [m/s] and
        spins (B,) [rad/s], already valid (not checked again); None unless the glide is a
        :class:`sim.ice.glide.FreeGlide` (another glide has only the generic searches)."""
        if not isinstance(self.glide, FreeGlide):
            return None
        return Sweep(self.glide, position, velocity, spin)

    def crossing_time(
        self, position: NDArray, velocity: NDArray, spin: NDArray, normal: ArrayLike, offset: float
    ) -> NDArray:
        """First time [s] the centre reaches ``normal . x = offset`` [m] before rest, else inf.

        Shapes: ``position``/``velocity`` (..., 2), ``spin`` (...), ``normal`` (2,) or
        (..., 2), a unit vector; the result has the batch shape (...). A stone already on or
        beyond the line gives 0.
        """
        shape = np.shape(position)[:-1]
        if isinstance(self.glide, FreeGlide):
            p0, v0, w0, shape = self.glide._checked(position, velocity, spin)
            n = np.broadcast_to(np.asarray(normal, dtype=float), shape + (2,)).reshape(-1, 2)
            sweep, rows = Sweep(self.glide, p0, v0, w0), np.arange(len(p0))
            return sweep.line_times(rows, n, np.full(len(p0), float(offset))).reshape(shape)
        p0 = np.asarray(position, dtype=float).reshape(-1, 2)
        v0 = np.asarray(velocity, dtype=float).reshape(-1, 2)
        w0 = np.broadcast_to(np.asarray(spin, dtype=float), shape).reshape(-1)
        n = np.broadcast_to(np.asarray(normal, dtype=float), shape + (2,)).reshape(-1, 2)
        glide = self.glide

        def gap_at(rows: NDArray, t: NDArray) -> tuple[NDArray, NDArray, Bounds]:
            p, v, _ = glide.state_at(p0[rows], v0[rows], w0[rows], t)
            nn = n[rows]
            gap = offset - (nn[:, 0] * p[:, 0] + nn[:, 1] * p[:, 1])
            slope = -(nn[:, 0] * v[:, 0] + nn[:, 1] * v[:, 1])
            bound = glide.acceleration_bound(_norm(v))
            return gap, slope, [(bound, np.full(gap.shape, np.inf))]

        beyond = offset - (n[:, 0] * p0[:, 0] + n[:, 1] * p0[:, 1]) <= 0.0
        horizon = np.where(beyond, 0.0, self.rest_time(v0, w0))
        times = _advance_roots(gap_at, horizon, "line crossing search")
        return np.where(beyond, 0.0, times).reshape(shape)

    def contact_time(
        self,
        p_i: NDArray,
        v_i: NDArray,
        w_i: NDArray,
        p_j: NDArray,
        v_j: NDArray,
        w_j: NDArray,
        distance: float,
    ) -> NDArray:
        """First time [s] the centres are ``distance`` [m] apart and approaching, or ``inf``.

        As in :mod:`sim.dynamics`, the search ends at the next change of state: when the first
        of the two stones that move comes to rest (the simulator asks again then). Shapes
        (P, 2) for positions and velocities, (P,) for spins. Pairs touching and separating at
        the start are not a contact.
        """
        if isinstance(self.glide, FreeGlide):
            return self._swept_contact_time(p_i, v_i, w_i, p_j, v_j, w_j, distance)
        pi, vi, wi = (np.asarray(a, dtype=float) for a in (p_i, v_i, w_i))
        pj, vj, wj = (np.asarray(a, dtype=float) for a in (p_j, v_j, w_j))
        glide = self.glide

        def gap_at(rows: NDArray, t: NDArray) -> tuple[NDArray, NDArray, Bounds]:
            qi, ui, _ = glide.state_at(pi[rows], vi[rows], wi[rows], t)
            qj, uj, _ = glide.state_at(pj[rows], vj[rows], wj[rows], t)
            r, dr = qj - qi, uj - ui
            length = _norm(r)
            slope = (r[:, 0] * dr[:, 0] + r[:, 1] * dr[:, 1]) / length
            bound = glide.acceleration_bound(_norm(ui)) + glide.acceleration_bound(_norm(uj))
            return length - distance, slope, [(bound, np.full(length.shape, np.inf))]

        rest_i, rest_j = self.rest_time(vi, wi), self.rest_time(vj, wj)
        horizon = np.where(
            rest_i > 0.0, np.where(rest_j > 0.0, np.minimum(rest_i, rest_j), rest_i), rest_j
        )
        return _advance_roots(gap_at, horizon, "contact search")

    def _swept_contact_time(
        self,
        p_i: NDArray,
        v_i: NDArray,
        w_i: NDArray,
        p_j: NDArray,
        v_j: NDArray,
        w_j: NDArray,
        distance: float,
    ) -> NDArray:
        """:meth:`contact_time` through one :class:`Sweep` of both stones of every pair (the
        engine's own path, so the answers are the same)."""
        glide = self.glide
        assert isinstance(glide, FreeGlide)
        pi, vi, wi, _ = glide._checked(p_i, v_i, w_i)
        pj, vj, wj, _ = glide._checked(p_j, v_j, w_j)
        count = len(pi)
        sweep = Sweep(glide, np.vstack([pi, pj]), np.vstack([vi, vj]), np.concatenate([wi, wj]))
        moves = sweep.launch.speed > 0.0
        moves_i, moves_j = moves[:count], moves[count:]
        rows = np.arange(count)
        # The moving stone first; a stone at rest is a point.
        first = np.where(moves_i, rows, rows + count)
        second = np.where(moves_i & moves_j, rows + count, -1)
        point = np.where(moves_i[:, None], pj, pi)
        out = np.full(count, np.inf)
        some = np.flatnonzero(moves_i | moves_j)
        out[some] = sweep.contact_times(first[some], second[some], point[some], distance)
        return out


_CURL_DYNAMICS: dict[CurlingIce, CurlDynamics] = {}


def dynamics_for(ice: IceModel, stone: Stone) -> StraightLineDynamics | CurlDynamics:
    """The motion model of ``stone`` on ``ice``: the paper's straight glide at
    ``stone.deceleration_m_s2`` on :class:`PaperIce`, else the curled glide of the ice (its
    friction replaces the stone's; built once per ice)."""
    if isinstance(ice, PaperIce):
        return StraightLineDynamics.for_stone(stone)
    if not isinstance(ice, CurlingIce):
        raise InvalidParameter("ice", type(ice).__name__, "a sim.ice ice model or its name")
    if ice not in _CURL_DYNAMICS:
        _CURL_DYNAMICS[ice] = CurlDynamics(FreeGlide(ice))
    return _CURL_DYNAMICS[ice]
