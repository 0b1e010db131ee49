"""Exact, event-driven motion of any number of stones on the sheet (docs/design.md, sections 3-4).

There is no time step. Between events every moving stone follows its free glide (see
:mod:`sim.dynamics`); the next event is the earliest of: a contact of two stones that approach,
a stone reaching a side line or passing the back line, a stone coming to rest. The simulator
advances every stone to that instant, applies it, and asks again. At one instant a collision
is resolved first, then out-of-play, then rest. An isolated pair takes the closed-form impulse
below; if a third stone is within a gap of either stone of the pair that may close while the
contact is loaded (the stones' travel during a few contacts' durations,
:func:`sim.cluster_impact.cluster_reach_m`, ~0.1-0.6 mm; through any chain), the whole cluster is
resolved at once with linear compliant contact of the Drake scenes' stiffness, each gap closing
in time (:mod:`sim.cluster_impact`; touching stones give its rigid limit), so the outcome does
not depend on the order of the stones and is continuous in the gaps; it agrees with Drake's
compliant contact to ~0.1 mm where resolving pair by pair was off by decimetres, and a touching
row is not Newton's cradle (the spring chain disperses the pulse). Each loaded pair of a cluster
impact is one :class:`CollisionEvent`.

Collisions: equal masses, impulse along the line of centres, no tangential friction,
restitution e. With n the unit normal from stone i to stone j and w = (v_i - v_j) . n > 0 the
relative normal speed, the velocities change by

    dv_i = -(1 + e) / 2 w n,   dv_j = +(1 + e) / 2 w n,

which conserves momentum and, for e = 1, kinetic energy; for e < 1 it removes
m (1 - e^2) w^2 / 4.

Restitution e < 1 can produce an endless sequence of ever smaller impacts in finite time (a
thrower that keeps pushing the stone it struck: sustained contact, which the impact model does
not describe); the event cap then raises :class:`robots.errors.EventLimitExceeded`. The cap
counts the work inside cluster impacts too (each change of the contact set), so it trips after
a bounded amount of computation even for a large touching pack.

Out of play: a stone touching a side line (|y| + r >= w/2), wholly beyond the back line
(x - r > back line) or wholly behind the bottom line (x + r < 0, the sheet's end at x = 0) is
removed at that instant, stays where it left and takes no further part. The single, batch and
closed-form paths apply the same rule, and a layout or release is accepted where a stone is in
play by it (:func:`sim.batch.check_stones`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robots.errors import InvalidParameter
from sim.batch import (
    LaneStep,
    as_points,
    as_spin_dynamics,
    check_max_events,
    check_stones,
    real_array,
    require_dynamics,
    run_lanes,
)
from sim.dynamics import SpinDynamics, StoneDynamics
from sim.ice.params import IceModel
from sim.params import PAPER_SHEET, PAPER_STONE, Sheet, Stone, real, require_sheet, require_stone
from sim.scoring import Score, check_teams, score
from sim.throw import MAX_SPIN_RAD_S, Throw

__all__ = ["CollisionEvent", "OutEvent", "SimulationResult", "simulate", "simulate_throw"]


class CollisionEvent(NamedTuple):
    """One stone-stone impact.

    Attributes:
        time_s: Time of the impact in [s] after the start.
        i, j: Indices of the two stones, i < j.
        contact_xy: Contact point (x, y) in [m], sheet frame: p_i + r n.
        normal: Unit normal (nx, ny) from stone i to stone j at contact.
        normal_speed_m_s: Relative normal speed w = (v_i - v_j) . n before impact [m/s]; > 0 for
            a binary impact, possibly 0 for a pair inside a touching cluster.
        impulse_n_s: Magnitude of the impulse on each stone in [N s]: m (1 + e) w / 2 for a
            binary impact, the pair's share of a cluster impact otherwise.
    """

    time_s: float
    i: int
    j: int
    contact_xy: tuple[float, float]
    normal: tuple[float, float]
    normal_speed_m_s: float
    impulse_n_s: float


class OutEvent(NamedTuple):
    """A stone leaving play.

    Attributes:
        time_s: Time it left play in [s].
        index: Index of the stone.
        position_xy: Its centre (x, y) in [m] when it left (where it stays).
        line: ``"side"`` (touched a side line), ``"back"`` (passed wholly beyond the back line),
            ``"bottom"`` (passed wholly behind the bottom line) or ``"hog"`` (came to rest not
            wholly beyond the far hog line of a sheet that has one; at the end of the shot).
    """

    time_s: float
    index: int  # type: ignore[assignment]  # the stone's index (shadows tuple.index)
    position_xy: tuple[float, float]
    line: str


@dataclass(frozen=True)
class SimulationResult:
    """Outcome and exact trajectories of one multi-stone simulation.

    Attributes:
        final_xy: Final centres (M, 2) in [m], sheet frame; a stone out of play stays where it
            left play.
        in_play: (M,) flags, False for stones out of play.
        events: Stone-stone impacts in time order.
        out_events: Stones leaving play, in time order.
        rest_time_s: Time in [s] when the last stone came to rest or left play.
        teams: One label ``"own"``/``"opp"`` per stone, or ``None`` if not given.
        sheet, stone: The parameters it ran with.
        dynamics: The stone motion model between events.
        event_times_s: (E + 1,) times in [s] of the stored states: 0, then after every step.
        ice: The ice model's name (``"paper"`` unless an ice was given).
    """

    final_xy: NDArray
    in_play: NDArray
    events: tuple[CollisionEvent, ...]
    out_events: tuple[OutEvent, ...]
    rest_time_s: float
    teams: tuple[str, ...] | None
    sheet: Sheet
    stone: Stone
    dynamics: StoneDynamics | SpinDynamics = field(repr=False)
    event_times_s: NDArray = field(repr=False)
    _positions: NDArray = field(repr=False)
    _velocities: NDArray = field(repr=False)
    _spins: NDArray | None = field(default=None, repr=False)
    ice: str = "paper"

    @property
    def collisions(self) -> int:
        """Number of stone-stone impacts."""
        return len(self.events)

    def _state(self, times: ArrayLike, limit: str) -> tuple[NDArray, NDArray, NDArray]:
        t = real_array("times", times)
        if not np.all(np.isfinite(t)) or np.any(t < 0.0):
            raise InvalidParameter("times", times, "finite times >= 0 [s]")
        if not isinstance(limit, str) or limit not in ("after", "before"):
            raise InvalidParameter("limit", limit, "'after' or 'before'")
        side: Literal["left", "right"] = "right" if limit == "after" else "left"
        # After the last event every stone is at rest (or out): the state no longer changes, so
        # later times are taken at that event (a huge time would only overflow the glide).
        t = np.minimum(t, self.event_times_s[-1])
        k = np.maximum(np.searchsorted(self.event_times_s, t, side=side) - 1, 0)
        duration = (t - self.event_times_s[k])[..., None]
        spins = np.zeros(self._positions.shape[:-1]) if self._spins is None else self._spins
        return as_spin_dynamics(self.dynamics).advance(
            self._positions[k], self._velocities[k], spins[k], duration
        )

    def sample(self, times: ArrayLike) -> NDArray:
        """Centres (T, M, 2) in [m] at ``times`` (T,) [s] >= 0, exact (no interpolation)."""
        return self._state(np.atleast_1d(real_array("times", times)), "after")[0]

    def sample_velocity(self, times: ArrayLike, limit: str = "after") -> NDArray:
        """Velocities (T, M, 2) in [m/s] at ``times`` (T,) [s] >= 0.

        At the instant of an impact the velocity jumps; ``limit`` chooses the one just
        ``"after"`` every impact at that instant (default) or just ``"before"`` them.
        """
        return self._state(np.atleast_1d(real_array("times", times)), limit)[1]

    def sample_spin(self, times: ArrayLike, limit: str = "after") -> NDArray:
        """Spins (T, M) in [rad/s] at ``times`` (T,) [s] >= 0 (``limit`` as in
        :meth:`sample_velocity`)."""
        return self._state(np.atleast_1d(real_array("times", times)), limit)[2]

    def position_at(self, time_s: float) -> NDArray:
        """Centres (M, 2) in [m] at ``time_s`` [s] >= 0."""
        return self._state(real("time_s", time_s), "after")[0]

    def velocity_at(self, time_s: float, limit: str = "after") -> NDArray:
        """Velocities (M, 2) in [m/s] at ``time_s`` [s] >= 0 (``limit`` as in sample_velocity)."""
        return self._state(real("time_s", time_s), limit)[1]

    def score(self, relative_to: str = "own") -> Score:
        """Score of the end with these final positions (needs ``teams``)."""
        if self.teams is None:
            raise InvalidParameter("teams", None, "one label 'own'/'opp' per stone to score")
        return score(self.final_xy, self.in_play, self.teams, self.sheet, self.stone, relative_to)


def _frozen(array: NDArray) -> NDArray:
    array = np.ascontiguousarray(array)
    array.flags.writeable = False
    return array


def simulate(
    positions: ArrayLike,
    velocities: ArrayLike,
    sheet: Sheet = PAPER_SHEET,
    stone: Stone = PAPER_STONE,
    teams: Sequence[str] | None = None,
    *,
    dynamics: StoneDynamics | SpinDynamics | None = None,
    max_events: int = 5_000,
    spins: ArrayLike | None = None,
    ice: IceModel | str | None = None,
    contact_grid_s: float | None = None,
) -> SimulationResult:
    """Simulate M stones from the given state until every stone is at rest or out of play.

    Args:
        positions: Initial centres (M, 2) in [m], sheet frame; stones may touch (distance 2r).
        velocities: Initial velocities (M, 2) in [m/s].
        sheet: Sheet parameters (the paper's by default).
        stone: Stone parameters (the paper's by default).
        teams: Optional label ``"own"``/``"opp"`` per stone, for :meth:`SimulationResult.score`.
        dynamics: Stone motion model; default the glide of ``ice``.
        max_events: Cap on events: event steps plus the units of work of cluster impacts (each
            change of a cluster's contact set, :mod:`sim.cluster_impact`);
            :class:`robots.errors.EventLimitExceeded` beyond it, so the work is bounded.
        spins: Initial spins (M,) in [rad/s], counter-clockwise positive; default 0.
        ice: An ice model or its registered name (:mod:`sim.ice`); default the paper's ice, on
            which a stone glides straight at ``stone.deceleration_m_s2``. Not with ``dynamics``.
        contact_grid_s: The step [s] of a stepped simulator whose contact normals to follow
            (:func:`sim.batch.simulate_batch`); None (default) for the exact normal.

    Raises:
        InvalidParameter: Bad shapes, NaN/inf, or a stone out of play at the start (its index
            and value named); an unknown ice; both ``ice`` and ``dynamics``.
        OverlappingStones: Two stones closer than 2r - 1e-9 m at the start.
    """
    require_sheet(sheet)
    require_stone(stone)
    max_events = check_max_events(max_events)
    dynamics, ice_name = _dynamics(dynamics, ice, stone)
    p = as_points("positions", positions)
    v = as_points("velocities", velocities)
    if v.shape != p.shape:
        raise InvalidParameter("velocities", f"shape {v.shape}", f"shape {p.shape} (as positions)")
    w = check_spins(spins, len(p))
    check_stones(p, v, sheet, stone)
    labels = None if teams is None else check_teams(teams, len(p))
    steps: list[LaneStep] = []
    outcome = run_lanes(
        p[None], v[None], sheet, stone, dynamics, max_events, record=steps, spin=w[None],
        contact_grid_s=contact_grid_s,
    )  # fmt: skip
    events, outs = _events(steps, stone)
    gone = {e.index for e in outs}
    for k in np.flatnonzero(~outcome.in_play[0]):
        if int(k) not in gone:  # at rest short of the far hog line
            xy = outcome.final_xy[0, k]
            outs.append(OutEvent(float(outcome.rest_time_s[0]), int(k), (xy[0], xy[1]), "hog"))
    return SimulationResult(
        final_xy=_frozen(outcome.final_xy[0]),
        in_play=_frozen(outcome.in_play[0]),
        events=tuple(events),
        out_events=tuple(outs),
        rest_time_s=float(outcome.rest_time_s[0]),
        teams=labels,
        sheet=sheet,
        stone=stone,
        dynamics=dynamics,
        event_times_s=_frozen(np.array([0.0] + [s.time_s for s in steps])),
        _positions=_frozen(np.stack([p] + [s.position for s in steps])),
        _velocities=_frozen(np.stack([v] + [s.velocity for s in steps])),
        _spins=_frozen(
            np.stack([w] + [np.zeros_like(w) if s.spin is None else s.spin for s in steps])
        ),
        ice=ice_name,
    )


def _dynamics(
    dynamics: StoneDynamics | SpinDynamics | None, ice: IceModel | str | None, stone: Stone
) -> tuple[StoneDynamics | SpinDynamics, str]:
    """The motion model to run and the ice's name: ``dynamics`` as given (``"custom"``), or the
    glide of ``ice`` (default the paper's)."""
    if dynamics is not None:
        if ice is not None:
            raise InvalidParameter("ice", ice, "None when dynamics is given (one motion model)")
        return require_dynamics(dynamics, stone), "custom"
    from sim.ice import dynamics_for, get_ice

    model = get_ice("paper" if ice is None else ice) if not hasattr(ice, "name") else ice
    return dynamics_for(model, stone), model.name  # type: ignore[arg-type, union-attr]


def check_spins(spins: ArrayLike | None, count: int) -> NDArray:
    """``spins`` as (count,) finite floats [rad/s] (zeros for None), |spin| <= MAX_SPIN_RAD_S."""
    if spins is None:
        return np.zeros(count)
    w = real_array("spins", spins)
    if w.shape != (count,):
        raise InvalidParameter("spins", f"shape {w.shape}", f"shape ({count},), one per stone")
    bad = ~(np.isfinite(w) & (np.abs(w) <= MAX_SPIN_RAD_S))
    if bad.any():
        k = int(np.argmax(bad))
        raise InvalidParameter(f"spins[{k}]", w[k], f"finite, |spin| <= {MAX_SPIN_RAD_S:g} rad/s")
    return w


def _events(steps: list[LaneStep], stone: Stone) -> tuple[list[CollisionEvent], list[OutEvent]]:
    """The impacts and departures from play recorded in ``steps``."""
    events, outs = [], []
    for step in steps:
        for impact in step.impacts:
            contact = step.position[impact.i] + stone.radius_m * impact.normal
            events.append(
                CollisionEvent(
                    step.time_s,
                    impact.i,
                    impact.j,
                    (float(contact[0]), float(contact[1])),
                    (float(impact.normal[0]), float(impact.normal[1])),
                    impact.normal_speed_m_s,
                    stone.mass_kg * impact.impulse_per_mass_m_s,
                )
            )
        for s, line in zip(step.gone, step.lines, strict=True):
            xy = step.position[s]
            outs.append(OutEvent(step.time_s, s, (float(xy[0]), float(xy[1])), line))
    return events, outs


def simulate_throw(
    throw: Throw,
    layout_xy: ArrayLike = (),
    sheet: Sheet = PAPER_SHEET,
    stone: Stone = PAPER_STONE,
    teams: Sequence[str] | None = None,
    *,
    dynamics: StoneDynamics | SpinDynamics | None = None,
    max_events: int = 5_000,
    ice: IceModel | str | None = None,
) -> SimulationResult:
    """Simulate ``throw`` (with its spin) among resting stones at ``layout_xy`` (M, 2) [m].

    The thrown stone is index 0, the layout stones follow in order; ``teams``, if given, has
    M + 1 labels in that order. See :func:`simulate` for the rest.
    """
    if not isinstance(throw, Throw):
        raise InvalidParameter("throw", type(throw).__name__, "a sim.Throw(x0, y0, speed, heading)")
    layout = as_points("layout_xy", layout_xy)
    positions = np.vstack([[throw.x0, throw.y0], layout])
    velocities = np.zeros_like(positions)
    velocities[0] = throw.velocity
    spins = np.zeros(len(positions))
    spins[0] = throw.spin
    return simulate(
        positions,
        velocities,
        sheet,
        stone,
        teams,
        dynamics=dynamics,
        max_events=max_events,
        spins=spins,
        ice=ice,
    )
