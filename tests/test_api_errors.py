"""Every public function of the stone simulator refuses bad input with a typed, named error.

The table below is one bad call per row with the error type it must raise and a fragment of its
message (the parameter, the value or the bound). After it, every public function is called with
each argument replaced by values of the wrong kind (None, strings, complex numbers, NaN, huge
numbers, wrong shapes): whatever happens, no exception that is not a CurlbotError may escape.
"""

from __future__ import annotations

import math
import tracemalloc

import numpy as np
import pytest

from planning.best import SearchOptions, best_shot
from robots.errors import (
    CurlbotError,
    EventLimitExceeded,
    InvalidParameter,
    OverlappingStones,
    ResourceLimitExceeded,
)
from sim.batch import check_stones, run_lanes, simulate_batch
from sim.cluster_impact import resolve_cluster, touching_cluster
from sim.dynamics import StraightLineDynamics
from sim.inverse import aim_draw, aim_hit, check_in_play
from sim.multistone import simulate, simulate_throw
from sim.params import PAPER_SHEET, PAPER_STONE, Sheet, Stone
from sim.scoring import check_teams, counting_stones, score, signed_scores
from sim.throw import Throw

R = PAPER_STONE.radius_m
ROW = np.array([[3.8 + 2 * R * k, 0.0] for k in range(31)])
ROW_V = np.zeros_like(ROW)
ROW_V[0] = [1.9, 0.0]
THROW = Throw(3.3, 0.0, 1.0, 0.0)
ONE = simulate_throw(THROW, [[9.0, 0.0]], teams=["own", "opp"])

BAD_CALLS = [
    # simulate_batch
    (lambda: simulate_batch([0.0, 0.1], [1.0, 1.0, 1.0], 0.0), InvalidParameter, "broadcast"),
    (lambda: simulate_batch("0.1", 1.0, 0.0), InvalidParameter, "string"),
    (lambda: simulate_batch([0.1j], 1.0, 0.0), InvalidParameter, "complex"),
    (lambda: simulate_batch(0.0, [True], 0.0), InvalidParameter, "dtype bool"),
    (lambda: simulate_batch(0.0, 1.0, 0.0, np.zeros((0, 3))), InvalidParameter, "shape (M, 2)"),
    (lambda: simulate_batch(0.0, 1.0, 0.0, [[9.0 + 1j, 0.0]]), InvalidParameter, "complex"),
    (lambda: simulate_batch(0.0, 1e155, 0.0), InvalidParameter, "[0, 10] m/s"),
    (lambda: simulate_batch(0.0, 1.0, 0.0, x0=-0.2), InvalidParameter, "bottom line"),
    (lambda: simulate_batch(0.0, 1.0, 0.0, [[-0.2, 0.0]]), InvalidParameter, "bottom line"),
    (lambda: simulate_batch(0.0, 1.0, 0.0, sheet="paper"), InvalidParameter, "Sheet"),
    (lambda: simulate_batch(0.0, 1.0, 0.0, stone=None), InvalidParameter, "Stone"),
    (lambda: simulate_batch(0.0, 1.0, 0.0, dynamics=object()), InvalidParameter, "dynamics"),
    (lambda: simulate_batch(0.0, 1.0, 0.0, max_events=1.5), InvalidParameter, "max_events"),
    (lambda: simulate_batch(0.0, 1.0, 0.0, max_events=True), InvalidParameter, "max_events"),
    (lambda: simulate_batch(0.0, 1.0, 0.0, memory_limit_mb=0), InvalidParameter, "memory_limit"),
    (
        lambda: simulate_batch(np.broadcast_to(0.0, (10**10,)), 1.0, 0.0, [[9.0, 0.0]]),
        ResourceLimitExceeded,
        "memory_limit_mb",
    ),
    (
        lambda: simulate_batch(0.0, 1.0, 0.0, [[5.0, 0.0]] * 600),
        InvalidParameter,
        "no more fit in play",
    ),
    # simulate, simulate_throw, SimulationResult
    (lambda: simulate([[5.0, 0.0]], [[11.0, 0.0]]), InvalidParameter, "speed <= 10 m/s"),
    (lambda: simulate([[5.0, 0.0]], [[1e155, 0.0]]), InvalidParameter, "speed <= 10 m/s"),
    (lambda: simulate([[-0.15, 0.0]], [[0.0, 0.0]]), InvalidParameter, "bottom line"),
    (lambda: simulate([[5.0 + 1j, 0.0]], [[0.0, 0.0]]), InvalidParameter, "complex"),
    (lambda: simulate([[5.0, 0.0]], [[0.0, 0.0]], teams="own"), InvalidParameter, "teams"),
    (lambda: simulate([[5.0, 0.0]], [[0.0, 0.0]], teams=[1]), InvalidParameter, "'own' or"),
    (lambda: simulate([[5.0, 0.0]], [[0.0, 0.0]], PAPER_STONE), InvalidParameter, "Sheet"),
    (lambda: simulate_throw((3.3, 0.0, 1.0, 0.0)), InvalidParameter, "sim.Throw"),
    (lambda: simulate_throw(THROW, [[-1.0, 0.0]]), InvalidParameter, "bottom line"),
    (lambda: ONE.position_at("1"), InvalidParameter, "time_s"),
    (lambda: ONE.sample([1j]), InvalidParameter, "times"),
    (lambda: ONE.velocity_at(1.0, limit=3), InvalidParameter, "limit"),
    (lambda: ONE.score("red"), InvalidParameter, "relative_to"),
    # Throw, Sheet, Stone
    (lambda: Throw(3.3, 0.0, 1e155, 0.0), InvalidParameter, "[0, 10] m/s"),
    (lambda: Throw(3.3, 0.0, 10.5, 0.0), InvalidParameter, "speed = 10.5"),
    (lambda: Throw(1e155, 0.0, 1.0, 0.0), InvalidParameter, "x0"),
    (lambda: Throw(3.3, 0.0, 1.0, 1e155), InvalidParameter, "heading"),
    (lambda: Throw(3.3, 0.0, "1", 0.0), InvalidParameter, "speed"),
    (lambda: Throw(3.3, True, 1.0, 0.0), InvalidParameter, "y0"),
    (lambda: Stone("0.1", 4.0, 0.3), InvalidParameter, "radius_m"),
    (lambda: PAPER_STONE.glide_distance_m(1e155), InvalidParameter, "speed_m_s"),
    (lambda: Sheet(1e6, 1.6, 0.6, 3.3, 9.4, 0.6), InvalidParameter, "length_m"),
    # cluster impacts
    (lambda: resolve_cluster(ROW, ROW_V, R, 1.0, max_events=5), EventLimitExceeded, "5 events"),
    (lambda: resolve_cluster(ROW, ROW_V, R, 2.0), InvalidParameter, "restitution"),
    (lambda: resolve_cluster(ROW, ROW_V, 0.0, 1.0), InvalidParameter, "radius"),
    (lambda: resolve_cluster(ROW, ROW_V, R, 1.0, tol=-1.0), InvalidParameter, "tol"),
    (lambda: resolve_cluster([1.0, 2.0, 3.0], ROW_V, R, 1.0), InvalidParameter, "shape (N, 2)"),
    (lambda: resolve_cluster(ROW, ROW_V[:3], R, 1.0), InvalidParameter, "velocity"),
    (lambda: resolve_cluster(ROW * [1.0, 0.0] * 0.5, ROW_V, R, 1.0), OverlappingStones, "overlap"),
    (lambda: resolve_cluster(ROW, ROW_V * np.nan, R, 1.0), InvalidParameter, "finite"),
    (lambda: resolve_cluster(ROW, ROW_V, R, 1.0, max_events=0), InvalidParameter, "max_events"),
    # aiming
    (lambda: aim_hit([9.0], (9.3, 0.3), 1.0), InvalidParameter, "pair"),
    (lambda: aim_hit((9.0, 0.0, 0.1), (9.3, 0.3), 1.0), InvalidParameter, "not 3 numbers"),
    (lambda: aim_hit((9.0, 0.0), (9.3, 0.3), 1e6), InvalidParameter, "struck_travel"),
    (lambda: aim_hit((9.0, 0.0), (9.3, 0.3), 1.0, solution=1), InvalidParameter, "solution"),
    (
        lambda: aim_hit((9.0, 0.0), (9.3, 0.3), 1.0, others_xy=[[1.0, 2.0, 3.0]]),
        InvalidParameter,
        "shape (M, 2)",
    ),
    (lambda: aim_draw(-0.5, 0.0), InvalidParameter, "target x = -0.5"),
    (lambda: aim_draw(9.4, 0.0, sheet=None), InvalidParameter, "Sheet"),
    (lambda: aim_draw(9.4 + 1j, 0.0), InvalidParameter, "target x"),
    (
        lambda: check_in_play("stone", -0.2, 0.0, PAPER_SHEET, PAPER_STONE),
        InvalidParameter,
        "bottom line",
    ),
    # scoring
    (lambda: score([[9.4, 0.0]], ["no"], ["own"]), InvalidParameter, "in_play"),
    (lambda: score([[9.4, 0.0]], [0.5], ["own"]), InvalidParameter, "in_play"),
    (lambda: score([[9.4 + 1j, 0.0]], [True], ["own"]), InvalidParameter, "final_xy"),
    (lambda: score([[9.4, 0.0]], [True], ["own"], relative_to=1), InvalidParameter, "relative"),
    (lambda: score([9.4, 0.0], [True], ["own"]), InvalidParameter, "shape (M, 2)"),
    (lambda: check_teams(5, 1), InvalidParameter, "teams"),
    (lambda: counting_stones([[9.4, 0.0]], [True, True]), InvalidParameter, "in_play"),
    (lambda: signed_scores([[[9.4, 0.0]]], [[1]], ["x"]), InvalidParameter, "teams[0]"),
    # search
    (lambda: SearchOptions(grid=(3, 3)), InvalidParameter, "three counts"),
    (lambda: SearchOptions(grid=(3, 3, 0)), InvalidParameter, "grid[2]"),
    (lambda: SearchOptions(grid=(3.5, 3, 3)), InvalidParameter, "grid[0]"),
    (lambda: SearchOptions(samples=1_000_000), InvalidParameter, "[1, 100000]"),
    (lambda: SearchOptions(samples=True), InvalidParameter, "samples"),
    (lambda: SearchOptions(seed=-1), InvalidParameter, "seed = -1"),
    (lambda: SearchOptions(seed=1.5), InvalidParameter, "seed = 1.5"),
    (lambda: SearchOptions(speed_range_m_s=(0.4, 20.0)), InvalidParameter, "<= 10 m/s"),
    (lambda: SearchOptions(speed_range_m_s=(1.0,)), InvalidParameter, "pair"),
    (lambda: SearchOptions(speed_noise_m_s=5.0), InvalidParameter, "speed_noise_m_s"),
    (lambda: SearchOptions(heading_noise_rad=-1.0), InvalidParameter, "heading_noise_rad"),
    (lambda: SearchOptions(refine_rounds=1000), InvalidParameter, "refine_rounds"),
    (lambda: SearchOptions(max_throws=0), InvalidParameter, "max_throws"),
    (lambda: SearchOptions(memory_limit_mb=-1.0), InvalidParameter, "memory_limit_mb"),
    (lambda: best_shot([(9.4, 0.0)]), InvalidParameter, "layout[0]"),
    (lambda: best_shot([(9.4 + 1j, 0.0, "opp")]), InvalidParameter, "layout[0] x"),
    (lambda: best_shot("9.4,0,opp"), InvalidParameter, "layout"),
    (lambda: best_shot([], options="fast"), InvalidParameter, "options"),
    (lambda: best_shot([], robot=3), InvalidParameter, "robot"),
    (lambda: best_shot([], sheet=PAPER_STONE), InvalidParameter, "Sheet"),
    (lambda: best_shot([], options=SearchOptions(y0_limit_m=0.75)), InvalidParameter, "y0_limit"),
    (
        lambda: best_shot([], options=SearchOptions(samples=100_000, speed_noise_m_s=0.01)),
        ResourceLimitExceeded,
        "max_throws",
    ),
    (
        lambda: best_shot(
            [(9.4, 0.0, "opp"), (9.0, 0.3, "own"), (8.8, -0.3, "opp")],
            options=SearchOptions(memory_limit_mb=0.001),
        ),
        ResourceLimitExceeded,
        "memory_limit_mb",
    ),
    # engine and checks
    (
        lambda: run_lanes(
            ROW[None, :2],
            ROW_V[None, :2],
            PAPER_SHEET,
            PAPER_STONE,
            StraightLineDynamics(0.075),
            0,
        ),
        InvalidParameter,
        "max_events",
    ),
    (
        lambda: check_stones(
            np.array([[5.0, 0.0]]), np.array([[np.inf, 0.0]]), PAPER_SHEET, PAPER_STONE
        ),
        InvalidParameter,
        "velocities[0]",
    ),  # fmt: skip
]


@pytest.mark.parametrize(("call", "error", "fragment"), BAD_CALLS)
def test_bad_call_raises_a_typed_error_naming_the_problem(call, error, fragment):
    """Each bad call raises its CurlbotError subclass, whose message names the parameter, the
    value or the bound."""
    with pytest.raises(error) as info:
        call()
    assert isinstance(info.value, CurlbotError)
    assert fragment in str(info.value)


def test_memory_limit_is_checked_before_allocating():
    """10^10 throws (a broadcast view, no memory of its own) against one stone would need
    ~0.6 TB of outputs: the ResourceLimitExceeded names the limit and how many throws fit, and
    is raised having allocated less than 1 MB."""
    tracemalloc.start()
    with pytest.raises(ResourceLimitExceeded) as info:
        simulate_batch(np.broadcast_to(0.0, (10**10,)), 1.0, 0.0, [[9.0, 0.0]])
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 1e6
    error = info.value
    assert error.resource == "batch memory" and error.unit == "MB"
    assert error.limit == 1024.0 and error.value > 5e5
    assert "at most" in error.hint


def test_search_size_is_checked_before_simulating():
    """10^6 noise draws per candidate (the issue's 157 GiB request) is refused by the option's
    bound; 10^5 draws over the default grid (2.4e9 throws) by the search-size bound, in both
    cases having allocated less than 1 MB."""
    tracemalloc.start()
    with pytest.raises(InvalidParameter, match="samples"):
        SearchOptions(samples=1_000_000, speed_noise_m_s=0.01)
    with pytest.raises(ResourceLimitExceeded) as info:
        best_shot([], options=SearchOptions(samples=100_000, speed_noise_m_s=0.01))
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 1e6
    assert info.value.value == SearchOptions(samples=100_000, speed_noise_m_s=0.01).throws()


def test_an_empty_batch_gives_empty_results():
    """No throws is a valid batch: arrays of length 0 with the layout's shape."""
    out = simulate_batch([], [], [], [[9.0, 0.0]])
    assert out.final_xy.shape == (0, 2, 2) and out.in_play.shape == (0, 2)
    assert out.collisions.shape == (0,) and out.rest_time_s.shape == (0,)


WRONG = [
    None,
    "x",
    b"x",
    1j,
    [1j, 2.0],
    math.nan,
    math.inf,
    -1.0,
    1e308,
    True,
    object(),
    {},
    [[1.0, 2.0, 3.0]],
    [[1.0, 2.0], [3.0]],
    np.zeros((2, 2, 2)),
]
"""Values of the wrong kind, substituted for one argument at a time."""

GOOD = {
    simulate_batch: ([0.0, 0.1], [1.0, 1.2], [0.0, 0.01], [[9.0, 0.0]]),
    simulate: ([[5.0, 0.0], [6.0, 0.05]], [[1.0, 0.0], [0.0, 0.0]]),
    simulate_throw: (THROW, [[9.0, 0.0]]),
    resolve_cluster: (ROW[:3], ROW_V[:3], R, 1.0),
    touching_cluster: (ROW[:3], np.ones(3, bool), (0, 1), R),
    aim_draw: (9.4, 0.0),
    aim_hit: ((9.0, 0.12), (9.3, -0.45), 0.5),
    check_in_play: ("p", 9.0, 0.0, PAPER_SHEET, PAPER_STONE),
    score: ([[9.4, 0.0]], [True], ["own"]),
    signed_scores: ([[[9.4, 0.0]]], [[True]], ["own"]),
    counting_stones: ([[9.4, 0.0]], [True]),
    check_teams: (["own"], 1),
    Throw: (3.3, 0.0, 1.0, 0.0),
    Stone: (0.1, 4.0, 0.3, 1.0),
    SearchOptions: ((0.4, 1.8), None, (3, 3, 3), 0, 2, 2, 0.0, 0.0, 4, 0),
    ONE.sample: ([0.5, 1.0],),
    ONE.position_at: (0.5,),
    ONE.velocity_at: (0.5, "before"),
}
"""A valid call of each public function, by position."""


@pytest.mark.parametrize("function", list(GOOD), ids=lambda f: f.__qualname__)
def test_no_third_party_exception_escapes(function):
    """Each argument of each public function replaced by each wrong value: the call either
    succeeds (a value that happens to be valid there, e.g. -1.0 as a y) or raises a
    CurlbotError; never a numpy, scipy or built-in exception."""
    good = GOOD[function]
    function(*good)  # the reference call is valid
    for position in range(len(good)):
        for wrong in WRONG:
            args = list(good)
            args[position] = wrong
            try:
                function(*args)
            except CurlbotError:
                pass
            except Exception as error:  # pragma: no cover - the failure message
                pytest.fail(f"{function}: argument {position} = {wrong!r} raised {error!r}")


def test_best_shot_refuses_wrong_values_with_typed_errors():
    """best_shot with each wrong value as the layout or as a layout row raises CurlbotError
    (the search itself is run once, on a tiny grid, to keep this fast)."""
    small = SearchOptions(grid=(2, 2, 2), refine_rounds=0, refine_keep=2)
    best_shot([(9.4, 0.0, "opp")], options=small)
    for wrong in WRONG:
        for layout in (wrong, [wrong], [(wrong, 0.0, "opp")], [(9.0, wrong, "own")]):
            try:
                best_shot(layout, options=small)
            except CurlbotError:
                pass
            except Exception as error:  # pragma: no cover - the failure message
                pytest.fail(f"layout {layout!r} raised {error!r}")
