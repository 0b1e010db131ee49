"""Best-shot search: the throw (y0, U0, phi0, omega0) that scores most against a layout.

The search runs the exact batch simulator (:func:`sim.simulate_batch`) over a coarse grid of
throws and then refines the best candidates by a shrinking random search, all in a few numpy
calls. Each throw is parameterised by its release y0, the y it aims at on the tee line, its
speed and its spin, which covers draws, guards, hits and (on a curling ice) come-arounds alike.
The spins searched are ``SearchOptions.spins`` (default 0 only); the robot gives at most its
wrist's speed (a searched spin beyond it is refused before the search, and
:func:`planning.feasibility.feasible_mask` checks every throw).

The end's score is an integer, so the search ranks candidates by

    objective = E[score] + margin_weight * E[margin],

where the margin is how much closer to the button the thrower's closest counting stone is than
the opponent's (clipped to +-R_score; a side with no counting stone sits at R_score + R_curling).
It breaks ties between throws of equal score in favour of the one that leaves the thrower's
stone more clearly shot stone, and gives the refinement a slope to follow.

With execution noise (Gaussian on U0 and phi0, seeded), every candidate is evaluated under the
same ``samples`` noise draws (common random numbers), so candidates are compared on equal terms,
and the expected score is maximised.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from planning.feasibility import RobotLimits, feasible_mask, paper_robot_limits, robot_limits
from robots._validate import non_negative
from robots.errors import InfeasibleThrow, InvalidParameter, ResourceLimitExceeded
from sim.batch import BATCH_MEMORY_LIMIT_MB, batch_memory_mb, simulate_batch, throws_within
from sim.ice.params import IceModel, get_ice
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
from sim.scoring import check_teams, counting_stones, signed_scores
from sim.throw import MAX_SPIN_RAD_S, Throw

__all__ = ["SearchOptions", "DEFAULT_SEARCH", "Candidate", "BestShot", "best_shot"]


MAX_SAMPLES = 100_000
"""Largest ``samples``: the Monte Carlo error of a mean score is ~1 / sqrt(samples) points,
0.003 at this count, far below any difference worth searching for."""

MAX_GRID_SIDE = 1_000
"""Largest number of points along one axis of the coarse grid."""

MAX_REFINE = 10_000
"""Largest ``refine_keep`` and ``refine_children``; ``refine_rounds`` is at most 100 (the step
halves each round, so 100 rounds reach 1e-30 of the grid spacing)."""

DEFAULT_MAX_THROWS = 50_000_000
"""Default bound on the throws one search simulates (noise draws included): ~60 times the
default noisy search (0.8 million), minutes of work on one core."""


def _count(name: str, value: object, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise InvalidParameter(name, value, f"an integer in [{low}, {high}]")
    if not low <= value <= high:
        raise InvalidParameter(name, value, f"an integer in [{low}, {high}]")
    return int(value)


@dataclass(frozen=True)
class SearchOptions:
    """Settings of the best-shot search.

    Attributes:
        speed_range_m_s: (min, max) release speeds U0 searched, in [m/s], 0 < min < max <=
            MAX_SPEED_M_S. The default spans a stone that stops short of the house to a takeout
            through the back line on the paper's sheet; it is far inside the robot's 2.7 m/s.
        y0_limit_m: Largest |y0| of the release in [m]; default: the sheet's half width less
            1.5 stone radii.
        grid: (n_y0, n_aim, n_speed) points of the coarse grid, each in [1, MAX_GRID_SIDE].
        refine_rounds: Rounds of the shrinking random search, in [0, 100].
        refine_keep: Candidates kept between rounds, in [1, MAX_REFINE].
        refine_children: New throws tried around each kept candidate per round, in
            [1, MAX_REFINE].
        speed_noise_m_s: Standard deviation of U0 execution noise in [m/s], in [0, 1]
            (0: none).
        heading_noise_rad: Standard deviation of phi0 execution noise in [rad], in [0, pi]
            (0: none).
        samples: Noise draws per candidate when there is noise, in [1, MAX_SAMPLES].
        seed: Seed of every random draw of the search, an integer in [0, 2^63 - 1].
        margin_weight: Weight of the margin term of the objective [1/m], >= 0.
        max_throws: Bound on the throws the search simulates (noise draws included); a search
            that needs more raises ResourceLimitExceeded before it starts.
        memory_limit_mb: Bound on the memory of one batch of throws [MB]; the candidates are
            simulated in batches that keep to it (see sim.batch.simulate_batch).
        spins: The release spins omega0 of the coarse grid [rad/s] (1 to 64, each within
            MAX_SPIN_RAD_S); with more than one, the refinement searches the spin between the
            smallest and the largest too.

    Raises:
        InvalidParameter: A setting out of its range or of the wrong type.
    """

    speed_range_m_s: tuple[float, float] = (0.4, 1.8)
    y0_limit_m: float | None = None
    grid: tuple[int, int, int] = (9, 41, 57)
    refine_rounds: int = 6
    refine_keep: int = 12
    refine_children: int = 48
    speed_noise_m_s: float = 0.0
    heading_noise_rad: float = 0.0
    samples: int = 32
    seed: int = 0
    margin_weight: float = 1e-2
    max_throws: int = DEFAULT_MAX_THROWS
    memory_limit_mb: float = BATCH_MEMORY_LIMIT_MB
    spins: tuple[float, ...] = (0.0,)

    def __post_init__(self) -> None:
        spins = self.spins
        if isinstance(spins, str) or not isinstance(spins, Sequence) or not 1 <= len(spins) <= 64:
            raise InvalidParameter("spins", _brief(spins), "1 to 64 spins [rad/s]")
        values = tuple(real(f"spins[{q}]", w) for q, w in enumerate(spins))
        for q, w in enumerate(values):
            if abs(w) > MAX_SPIN_RAD_S:
                raise InvalidParameter(f"spins[{q}]", w, f"|spin| <= {MAX_SPIN_RAD_S:g} rad/s")
        object.__setattr__(self, "spins", tuple(sorted(set(values))))
        pair = self.speed_range_m_s
        if isinstance(pair, str) or not isinstance(pair, Sequence) or len(pair) != 2:
            raise InvalidParameter("speed_range_m_s", pair, "a pair (min, max) of speeds [m/s]")
        low, high = (real(f"speed_range_m_s[{q}]", pair[q]) for q in (0, 1))
        if not 0.0 < low < high <= MAX_SPEED_M_S:
            raise InvalidParameter(
                "speed_range_m_s", pair, f"0 < min < max <= {MAX_SPEED_M_S:g} m/s"
            )
        object.__setattr__(self, "speed_range_m_s", (low, high))
        if self.y0_limit_m is not None:
            object.__setattr__(
                self, "y0_limit_m", non_negative("y0_limit_m", real("y0_limit_m", self.y0_limit_m))
            )
        grid = self.grid
        if isinstance(grid, str) or not isinstance(grid, Sequence) or len(grid) != 3:
            raise InvalidParameter("grid", grid, "three counts (n_y0, n_aim, n_speed)")
        object.__setattr__(
            self, "grid", tuple(_count(f"grid[{q}]", grid[q], 1, MAX_GRID_SIDE) for q in range(3))
        )
        _count("refine_rounds", self.refine_rounds, 0, 100)
        _count("refine_keep", self.refine_keep, 1, MAX_REFINE)
        _count("refine_children", self.refine_children, 1, MAX_REFINE)
        _count("samples", self.samples, 1, MAX_SAMPLES)
        _count("seed", self.seed, 0, 2**63 - 1)
        _count("max_throws", self.max_throws, 1, 2**63 - 1)
        for name, top in (("speed_noise_m_s", 1.0), ("heading_noise_rad", math.pi)):
            value = non_negative(name, real(name, getattr(self, name)))
            if value > top:
                raise InvalidParameter(name, value, f"in [0, {top:g}]")
            object.__setattr__(self, name, value)
        object.__setattr__(
            self,
            "margin_weight",
            non_negative("margin_weight", real("margin_weight", self.margin_weight)),
        )
        limit = real("memory_limit_mb", self.memory_limit_mb)
        if limit <= 0.0:
            raise InvalidParameter("memory_limit_mb", self.memory_limit_mb, "> 0 [MB]")

    @property
    def noisy(self) -> bool:
        """True when execution noise is on."""
        return self.speed_noise_m_s > 0.0 or self.heading_noise_rad > 0.0

    def throws(self) -> int:
        """How many throws the search simulates (noise draws included)."""
        samples = self.samples if self.noisy else 1
        n_y, n_aim, n_u = self.grid
        candidates = (
            n_y * n_aim * n_u * len(self.spins)
            + self.refine_rounds * self.refine_keep * self.refine_children
        )
        return candidates * samples + self.refine_keep


DEFAULT_SEARCH = SearchOptions()
"""The search settings used unless told otherwise."""


class Candidate(NamedTuple):
    """A throw considered by the search.

    Attributes:
        throw: The release state.
        score: The end's score if it stopped after this throw as planned (no noise); > 0 when
            the thrower's team scores, < 0 when the opponent does.
        expected_score: Mean score under the execution noise (equals ``score`` without noise).
        objective: The ranking value, see the module docstring.
    """

    throw: Throw
    score: int
    expected_score: float
    objective: float


class BestShot(NamedTuple):
    """Result of :func:`best_shot`: the best candidate, and the alternatives considered.

    Attributes:
        throw, score, expected_score: Those of the best candidate.
        alternatives: Other good candidates, best first (distinct throws).
        evaluated: How many throws (noise draws included) were simulated.
    """

    throw: Throw
    score: int
    expected_score: float
    alternatives: tuple[Candidate, ...]
    evaluated: int


class _Problem(NamedTuple):
    layout: np.ndarray
    teams: tuple[str, ...]
    sheet: Sheet
    stone: Stone
    options: SearchOptions
    noise: np.ndarray  # (S, 2) speed and heading offsets; one zero row without noise
    robot: RobotLimits | None
    per_call: int  # throws one batch may take within the memory bound
    ice: IceModel | None = None
    clearance: tuple[float, float] = (0.0, 0.0)  # feasible_mask's margin and side clearance


def _layout(layout: object) -> tuple[np.ndarray, tuple[str, ...]]:
    """The layout's centres (M, 2) and teams (thrower first), or InvalidParameter."""
    if isinstance(layout, str | bytes) or not isinstance(layout, Sequence | np.ndarray):
        raise InvalidParameter("layout", _brief(layout), "a sequence of (x, y, team)")
    rows = []
    for q, row in enumerate(layout):
        if (
            isinstance(row, str | bytes)
            or not isinstance(row, Sequence | np.ndarray)
            or len(row) != 3
        ):
            raise InvalidParameter(f"layout[{q}]", _brief(row), "a triple (x [m], y [m], team)")
        rows.append((real(f"layout[{q}] x", row[0]), real(f"layout[{q}] y", row[1]), row[2]))
    teams = ("own",) + check_teams([s[2] for s in rows], len(rows), "layout teams")
    xy = np.array([[x, y] for x, y, _ in rows], dtype=float).reshape(-1, 2)
    return xy, teams


def _brief(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _margin(final_xy, in_play, teams, sheet: Sheet, stone: Stone) -> np.ndarray:
    counts = counting_stones(final_xy, in_play, sheet, stone)
    far = sheet.house_radius_m + stone.radius_m
    distance = np.hypot(final_xy[..., 0] - sheet.house_center_m, final_xy[..., 1])
    own = np.asarray(teams) == "own"
    d_own = np.min(np.where(counts & own, distance, far), axis=-1)
    d_opp = np.min(np.where(counts & ~own, distance, far), axis=-1)
    return np.clip(d_opp - d_own, -sheet.house_radius_m, sheet.house_radius_m)


def _throws(params: np.ndarray, problem: _Problem) -> tuple[np.ndarray, ...]:
    """(y0, speed, heading, spin) arrays from (y0, aim_y, speed, spin) rows."""
    sheet = problem.sheet
    y0, aim_y, speed, spin = params.T
    heading = np.arctan2(aim_y - y0, sheet.house_center_m - sheet.throw_line_m)
    return y0, speed, heading, spin


def _search_bytes(k: int) -> int:
    """Bytes per simulated throw the search itself holds besides the batch: the throws' y0,
    speed and heading, score and margin (40), and the distance and flag arrays of scoring
    (24 per stone)."""
    return 40 + 24 * k


def _evaluate(params: np.ndarray, problem: _Problem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nominal score, expected score and objective of each (y0, aim_y, speed) row.

    The rows are simulated in batches of as many candidates (with all their noise draws) as
    fit the memory bound; each row's outcome does not depend on the batch it is in.
    """
    rows = max(1, problem.per_call // len(problem.noise))
    parts = [_evaluate_part(params[s : s + rows], problem) for s in range(0, len(params), rows)]
    return tuple(np.concatenate(p) for p in zip(*parts, strict=True))  # type: ignore[return-value]


def _evaluate_part(
    params: np.ndarray, problem: _Problem
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    y0, speed, heading, spin = _throws(params, problem)
    noise = problem.noise
    s = len(noise)
    u = np.clip(speed[:, None] + noise[None, :, 0], 0.0, MAX_SPEED_M_S).ravel()
    h = (heading[:, None] + noise[None, :, 1]).ravel()
    out = simulate_batch(
        np.repeat(y0, s),
        u,
        h,
        problem.layout,
        problem.sheet,
        problem.stone,
        spin=np.repeat(spin, s),
        ice=problem.ice,
        memory_limit_mb=problem.options.memory_limit_mb,
    )
    scores = signed_scores(out.final_xy, out.in_play, problem.teams, problem.sheet, problem.stone)
    margin = _margin(out.final_xy, out.in_play, problem.teams, problem.sheet, problem.stone)
    scores, margin = scores.reshape(-1, s), margin.reshape(-1, s)
    expected = scores.mean(axis=1)
    objective = expected + problem.options.margin_weight * margin.mean(axis=1)
    if problem.robot is not None:
        x0 = problem.sheet.throw_line_m
        kept, side = problem.clearance
        ok = feasible_mask(
            x0, y0, speed, heading, problem.robot, problem.sheet, problem.stone,
            margin=kept, side_clearance_m=side, wheel_speed_margin=0.0, spin=spin,
        )  # fmt: skip
        objective = np.where(ok, objective, -np.inf)
    return scores[:, 0], expected, objective


def _nominal_scores(params: np.ndarray, problem: _Problem) -> np.ndarray:
    y0, speed, heading, spin = _throws(params, problem)
    out = simulate_batch(
        y0,
        speed,
        heading,
        problem.layout,
        problem.sheet,
        problem.stone,
        spin=spin,
        ice=problem.ice,
        memory_limit_mb=problem.options.memory_limit_mb,
    )
    return signed_scores(out.final_xy, out.in_play, problem.teams, problem.sheet, problem.stone)


@lru_cache(maxsize=1)
def _paper_robot() -> RobotLimits:
    return paper_robot_limits()


@lru_cache(maxsize=1)
def _planner_robot() -> RobotLimits:
    return robot_limits()


def best_shot(
    layout: Sequence[tuple[float, float, str]],
    *,
    options: SearchOptions = DEFAULT_SEARCH,
    robot: RobotLimits | None | str = "paper",
    sheet: Sheet = PAPER_SHEET,
    stone: Stone = PAPER_STONE,
    ice: IceModel | str | None = None,
) -> BestShot:
    """Find the throw that maximises the (expected) score for the team about to throw.

    Args:
        layout: Resting stones as (x [m], y [m], team), team ``"own"`` (the thrower's team) or
            ``"opp"``; may be empty.
        options: Search settings, including the execution noise.
        robot: Only throws that pass the robot's necessary conditions
            (:func:`planning.feasibility.feasible_mask`: wheel speed, traction over the push, start
            and release on the sheet) are considered; ``"paper"`` (default) for the paper's robot
            (equal wheel loads, no footprint), ``"planner"`` for the robot's own limits
            (:func:`planning.feasibility.robot_limits`: load model, footprint, braking, spin)
            with the planner's margins (``OptimizerOptions.margin`` and ``side_clearance_m``):
            the throws :func:`planning.plan_throw` accepts; a RobotLimits without margins; None
            to search every throw regardless of the robot.
        sheet: Sheet parameters.
        stone: Stone parameters.
        ice: The ice the stones glide on (an ice model or its name, :func:`sim.ice.get_ice`);
            None for the paper's.

    Returns:
        BestShot with the best throw, its nominal score (the end's score if it stopped after
        this throw), its expected score under the noise, and the alternatives considered.

    Raises:
        InvalidParameter: a malformed layout or team label, or a bad argument (stone positions
            are checked by the simulator: off the sheet or overlapping stones raise its errors).
        ResourceLimitExceeded: the search would simulate more than ``options.max_throws``
            throws, or one candidate's noise draws do not fit ``options.memory_limit_mb``
            (raised before anything is simulated).
        InfeasibleThrow: a searched spin is beyond the robot's wrist (bound ``"spin"``), or
            no throw of the search range passes the robot's conditions.
    """
    problem, rng = _search_problem(layout, options, robot, sheet, stone, ice)
    pool, expected, objective, evaluated = _search(problem, rng)
    order = np.argsort(-objective, kind="stable")[: max(options.refine_keep, 1)]
    order = order[np.isfinite(objective[order])]
    if not order.size:
        raise InfeasibleThrow(
            "robot_feasible_throws", 0, 1, "no throw of the search range passes the robot's limits"
        )
    best = pool[order]
    nominal = _nominal_scores(best, problem)
    y0, speed, heading, spin = _throws(best, problem)
    candidates = []
    seen = set()
    for k in range(len(best)):
        throw = Throw(
            sheet.throw_line_m, float(y0[k]), float(speed[k]), float(heading[k]), float(spin[k])
        )
        key = (
            round(throw.y0, 4), round(throw.speed, 4), round(throw.heading, 5),
            round(throw.spin, 4),
        )  # fmt: skip
        if key in seen:
            continue
        seen.add(key)
        candidates.append(
            Candidate(throw, int(nominal[k]), float(expected[order[k]]), float(objective[order[k]]))
        )
    top = candidates[0]
    return BestShot(top.throw, top.score, top.expected_score, tuple(candidates[1:]), evaluated)


def _search_problem(layout, options, robot, sheet: Sheet, stone: Stone, ice=None):
    """best_shot's arguments checked and bounded: the problem to evaluate and the search's
    random generator (seeded; the noise draws are its first numbers)."""
    if not isinstance(options, SearchOptions):
        raise InvalidParameter("options", type(options).__name__, "a SearchOptions")
    require_sheet(sheet)
    require_stone(stone)
    clearance = (0.0, 0.0)
    if isinstance(robot, str):
        if robot not in ("paper", "planner"):
            raise InvalidParameter("robot", robot, "'paper', 'planner', a RobotLimits or None")
        if robot == "planner":
            from planning.optimize import OptimizerOptions

            defaults = OptimizerOptions()
            clearance = (defaults.margin, defaults.side_clearance_m)
        robot = _paper_robot() if robot == "paper" else _planner_robot()
    elif robot is not None and not isinstance(robot, RobotLimits):
        raise InvalidParameter(
            "robot", type(robot).__name__, "'paper', 'planner', a RobotLimits or None"
        )
    if robot is not None:
        _check_spins(options.spins, (1.0 - clearance[0]) * robot.spin_limit_rad_s)
    xy, teams = _layout(layout)
    total = options.throws()
    if total > options.max_throws:
        raise ResourceLimitExceeded(
            "search size",
            total,
            options.max_throws,
            "throws",
            "lower SearchOptions.samples, grid or refine_* (--samples on the command line), "
            "or raise SearchOptions.max_throws",
        )
    samples = options.samples if options.noisy else 1
    k = len(xy) + 1
    per_call = throws_within(options.memory_limit_mb, k, _search_bytes(k))
    if per_call < samples:
        raise ResourceLimitExceeded(
            "search memory",
            batch_memory_mb(samples, k, options.memory_limit_mb) + samples * _search_bytes(k) / 1e6,
            options.memory_limit_mb,
            "MB",
            f"the {samples} noise draws of one candidate must fit one batch; lower "
            "SearchOptions.samples or raise SearchOptions.memory_limit_mb",
        )
    if options.y0_limit_m is not None and options.y0_limit_m >= sheet.half_width_m - stone.radius_m:
        raise InvalidParameter(
            "y0_limit_m",
            options.y0_limit_m,
            f"< {sheet.half_width_m - stone.radius_m:g} m (the release must be in play)",
        )
    rng = np.random.default_rng(options.seed)
    if options.noisy:
        noise = rng.standard_normal((options.samples, 2))
        noise *= [options.speed_noise_m_s, options.heading_noise_rad]
    else:
        noise = np.zeros((1, 2))
    model = None if ice is None else get_ice(ice) if isinstance(ice, str) else ice
    problem = _Problem(xy, teams, sheet, stone, options, noise, robot, per_call, model, clearance)
    return problem, rng


def _check_spins(spins: tuple[float, ...], limit: float) -> None:
    """Refuse a searched spin the robot cannot give (|omega0| beyond ``limit`` [rad/s]), rather
    than search it and leave every throw with it out unseen.

    Raises:
        InfeasibleThrow: bound ``"spin"``, naming the largest such spin and the limit.
    """
    worst = max(spins, key=abs)
    if abs(worst) > limit:
        raise InfeasibleThrow(
            "spin",
            abs(worst),
            limit,
            f"the searched spin {worst:g} rad/s is beyond the wrist's speed limit, joint 6 "
            "turning the stone; search spins within it, or every throw regardless of the "
            "robot: robot=None, curlbot best --any-throw",
        )


def _search(problem: _Problem, rng: np.random.Generator):
    """The grid, then ``refine_rounds`` rounds of children around the best parents with halving
    steps; returns the pool of (y0, aim, U0, omega0) rows, their expected scores and objectives,
    and the count of throws simulated."""
    options, sheet, stone = problem.options, problem.sheet, problem.stone
    y_lim = options.y0_limit_m
    if y_lim is None:
        y_lim = sheet.half_width_m - 1.5 * stone.radius_m
    aim_lim = sheet.half_width_m
    low, high = options.speed_range_m_s
    n_y, n_aim, n_u = options.grid
    spins = np.array(options.spins)
    pool = np.stack(
        np.meshgrid(
            np.linspace(-y_lim, y_lim, n_y),
            np.linspace(-aim_lim, aim_lim, n_aim),
            np.linspace(low, high, n_u),
            spins,
            indexing="ij",
        ),
        axis=-1,
    ).reshape(-1, 4)
    bounds_lo = np.array([-y_lim, -aim_lim, low, spins[0]])
    bounds_hi = np.array([y_lim, aim_lim, high, spins[-1]])
    sides = np.array([*options.grid, len(spins)])
    step = (bounds_hi - bounds_lo) / np.maximum(sides - 1, 1)
    _, expected, objective = _evaluate(pool, problem)
    evaluated = len(pool) * len(problem.noise)
    for _ in range(options.refine_rounds):
        keep = np.argsort(-objective, kind="stable")[: options.refine_keep]
        parents = pool[keep]
        shape = (len(parents), options.refine_children)
        offsets = np.zeros((*shape, 4))
        offsets[..., :3] = rng.standard_normal((*shape, 3))
        if len(spins) > 1:  # drawn after the rest: one spin searches as before it was added
            offsets[..., 3] = rng.standard_normal(shape)
        children = parents[:, None, :] + step * offsets
        children = np.clip(children.reshape(-1, 4), bounds_lo, bounds_hi)
        _, e_child, o_child = _evaluate(children, problem)
        evaluated += len(children) * len(problem.noise)
        pool = np.vstack([parents, children])
        expected = np.concatenate([expected[keep], e_child])
        objective = np.concatenate([objective[keep], o_child])
        step = step * 0.5
    return pool, expected, objective, evaluated
