"""Best-shot search on layouts with an obvious answer finds a throw that scores as much."""

from __future__ import annotations

import json

import numpy as np
import pytest

from planning.best import SearchOptions, best_shot
from planning.cli import main
from robots.errors import InfeasibleThrow, InvalidParameter
from sim import aim_draw, score, simulate_throw
from sim.model import first_contact
from sim.throw import Throw


def _score_of(throw, layout):
    xy = np.array([(x, y) for x, y, _ in layout]).reshape(-1, 2)
    result = simulate_throw(throw, xy)
    return score(result.final_xy, result.in_play, ["own"] + [t for *_, t in layout]).signed


def test_open_house_scores_like_a_draw_to_the_button():
    """With an empty sheet, the obvious answer (a draw to the button) scores 1; so does the best."""
    obvious = _score_of(aim_draw(9.4, 0.0), [])
    best = best_shot([])
    assert obvious == 1
    assert best.score == obvious
    assert _score_of(best.throw, []) == best.score  # independent re-simulation


def test_single_opponent_on_the_button_is_taken_out():
    """One opponent stone on the button: a straight hit that removes it and stays in the house
    scores 1 (the obvious answer); the search scores as much."""
    layout = [(9.4, 0.0, "opp")]
    # Head-on from the centre line: the thrown stone stops at contact, 0.2 m short of the button.
    speed = np.sqrt(1.0**2 + 2 * 0.075 * (9.2 - 3.3))
    obvious_throw = Throw(3.3, 0.0, float(speed), 0.0)
    assert bool(first_contact(3.3, 0.0, speed, 0.0, 9.4, 0.0).hit)
    obvious = _score_of(obvious_throw, layout)
    assert obvious == 1
    best = best_shot(layout)
    assert best.score == obvious
    assert _score_of(best.throw, layout) == best.score


def test_guarded_opponent_and_own_stone_behind():
    """Opponent shot stone with an own stone behind it: the search does at least as well as the
    plain draw to the top of the house."""
    layout = [(9.45, 0.05, "opp"), (9.75, -0.1, "own")]
    draw = _score_of(aim_draw(9.3, -0.1), layout)
    best = best_shot(layout)
    assert best.score >= draw
    assert _score_of(best.throw, layout) == best.score


def test_noisy_search_reports_expected_score_within_bounds():
    """Under noise the expected score is a mean of integer scores within [-M, M + 1]."""
    layout = [(9.4, 0.0, "opp")]
    opts = SearchOptions(speed_noise_m_s=0.02, heading_noise_rad=0.003, samples=16, seed=3)
    a = best_shot(layout, options=opts)
    b = best_shot(layout, options=opts)
    assert a.throw == b.throw  # seeded: repeatable
    assert -1.0 <= a.expected_score <= 2.0
    assert a.expected_score * 16 == pytest.approx(round(a.expected_score * 16))


def test_bad_layout_team_is_refused():
    """A team label other than own/opp raises InvalidParameter."""
    with pytest.raises(InvalidParameter):
        best_shot([(9.4, 0.0, "red")])


def test_cli_best_json(capsys):
    """``curlbot best --json`` has the throw and its score."""
    assert main(["best", "--stone", "9.4,0.0,opp", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert set(result["throw"]) == {"x0", "y0", "speed", "heading", "spin"}
    assert result["score"] == 1


def test_best_shot_is_a_throw_the_robot_can_make():
    """Every throw the search returns passes the robot's necessary conditions (check_throw),
    here with a layout that rewards steep angles off the sheet edge."""
    from planning.feasibility import check_throw, paper_robot_limits

    layout = [(9.4, 0.55, "opp"), (9.0, -0.5, "opp")]
    best = best_shot(layout)
    limits = paper_robot_limits()
    for throw in [best.throw, *(c.throw for c in best.alternatives)]:
        check_throw(throw, limits)


def test_robot_limits_bound_the_search():
    """A robot whose wheels top out at 0.5 m/s cannot reach the house (0.5 m/s glides 1.7 m):
    every returned throw respects the limit and the open house then scores nothing, while the
    same search without the robot scores 1."""
    from planning.feasibility import RobotLimits

    slow = RobotLimits(27.8, 0.4, 0.5, 50.0)
    best = best_shot([], robot=slow)
    assert all(c.throw.speed <= 0.5 for c in (best, *best.alternatives))
    assert best.score == 0
    assert best_shot([], robot=None).score == 1


def test_search_in_memory_bounded_batches_finds_the_same_throws():
    """With a memory bound that fits only a few candidates per batch, the noisy search
    simulates the same throws in many batches and returns exactly the same result."""
    layout = [(9.4, 0.0, "opp"), (9.2, 0.3, "own")]
    base = dict(grid=(3, 7, 7), refine_rounds=2, speed_noise_m_s=0.02, samples=8)
    whole = best_shot(layout, options=SearchOptions(**base))
    parts = best_shot(layout, options=SearchOptions(**base, memory_limit_mb=0.2))
    assert parts == whole
    assert whole.evaluated == SearchOptions(**base).throws() - SearchOptions(**base).refine_keep


def test_search_options_bound_the_work():
    """Counts outside their bounds are refused by name; a search larger than max_throws is
    refused before it starts, with the size and the limit."""
    from robots.errors import ResourceLimitExceeded

    with pytest.raises(InvalidParameter, match="samples"):
        SearchOptions(samples=1_000_000, speed_noise_m_s=0.01)
    big = SearchOptions(samples=1_000, speed_noise_m_s=0.01, max_throws=1_000_000)
    with pytest.raises(ResourceLimitExceeded, match="search size") as info:
        best_shot([], options=big)
    assert info.value.value == big.throws() > info.value.limit == 1_000_000


def test_with_spin_on_a_curling_ice_the_best_shot_curls_around_the_guards():
    """Against the guarded layout, among the throws the robot can make (its own limits and the
    planner's margins): on the paper's ice no throw scores; on paper_curl, searching spins of
    -0.6, 0 and 0.6 rad/s, the best throw scores +1 with a spin (it curls around the guards),
    and the same throw released without spin does not score."""
    from planning.layouts import GUARDED_LAYOUT
    from sim import score, simulate_throw

    options = SearchOptions(grid=(9, 31, 41))
    assert best_shot(GUARDED_LAYOUT, options=options, robot="planner").score <= 0
    spun = SearchOptions(grid=(9, 31, 41), spins=(-0.6, 0.0, 0.6))
    best = best_shot(GUARDED_LAYOUT, options=spun, ice="paper_curl", robot="planner")
    assert best.score == 1 and best.throw.spin != 0.0
    layout = np.array([(x, y) for x, y, _ in GUARDED_LAYOUT])
    teams = ["own"] + [t for *_, t in GUARDED_LAYOUT]
    t = best.throw
    straight = simulate_throw(Throw(t.x0, t.y0, t.speed, t.heading), layout, ice="paper_curl")
    assert score(straight.final_xy, straight.in_play, teams).signed <= 0


@pytest.mark.parametrize(
    "spins, message",
    [((), "1 to 64 spins"), ((float("nan"),), "finite"), ((0.0, 11.0), "|spin| <= 10")],
)
def test_bad_spins_are_refused(spins, message):
    """The spins searched: 1 to 64 finite values within 10 rad/s."""
    with pytest.raises(InvalidParameter, match=message):
        SearchOptions(spins=spins)


@pytest.mark.parametrize("robot, limit", [("paper", 0.837758), ("planner", 0.836920)])
def test_a_spin_beyond_the_robots_is_refused_naming_it(robot, limit):
    """A searched spin the wrist cannot give is refused before the search (bound "spin", the
    largest such spin and the limit), not searched and silently left out; searching every
    throw (robot None) takes it."""
    with pytest.raises(InfeasibleThrow, match=r"spin needs 0\.9, limit is 0\.83") as e:
        best_shot([], options=SearchOptions(spins=(0.0, -0.9, 0.5)), robot=robot)
    assert e.value.bound == "spin" and e.value.limit == pytest.approx(limit, abs=1e-6)
    assert "-0.9 rad/s" in str(e.value)
    assert best_shot([], options=SearchOptions(spins=(0.0, -0.9)), robot=None).evaluated > 0


@pytest.mark.parametrize(
    "value, message",
    [
        ("0,5", "spin needs 5, limit is 0.83692"),
        ("0,", "expected comma-separated spins, got '0,'"),
        ("-inf", "expected a finite number but got '-inf'"),
    ],
)
def test_bad_spins_on_the_command_line_are_one_error_line(capsys, value, message):
    """``--spins`` takes negative values as values (``-inf`` is refused naming it, not read as
    an option); a spin the robot cannot give or an empty entry is one error line, exit 2."""
    code = None
    try:
        code = main(["best", "--spins", value, "--quiet"])
    except SystemExit as e:
        code = e.code
    captured = capsys.readouterr()
    assert code == 2 and captured.out == ""
    assert captured.err.startswith("error: ") and captured.err.count("\n") == 1
    assert message in captured.err


def test_a_negative_spin_is_a_value_on_the_command_line(capsys):
    """``--spins -0.6,0`` (no ``=``) searches the spins from -0.6 to 0 rad/s (the refinement
    between them)."""
    code = main(["best", "--stone", "9.4,0,opp", "--spins", "-0.6,0", "--json", "--quiet"])
    assert code == 0
    assert -0.6 <= json.loads(capsys.readouterr().out)["throw"]["spin"] <= 0.0


def test_best_command_searches_spins_on_an_ice(capsys):
    """``curlbot best --spins ... --ice paper_curl``: the throw it prints carries its spin and
    scores what it claims on that ice; ``--spins`` with a non-number is one error line."""
    stones = ["9.4,0,opp", "7.6,0,opp", "7.6,0.25,opp"]
    argv = ["best", *[a for s in stones for a in ("--stone", s)]]
    code = main([*argv, "--spins=-0.6,0,0.6", "--ice", "paper_curl", "--json", "--quiet"])
    result = json.loads(capsys.readouterr().out)
    assert code == 0 and -0.6 <= result["throw"]["spin"] <= 0.6
    t = result["throw"]
    layout = np.array([[9.4, 0.0], [7.6, 0.0], [7.6, 0.25]])
    thrown = Throw(t["x0"], t["y0"], t["speed"], t["heading"], t["spin"])
    out = simulate_throw(thrown, layout, ice="paper_curl")
    assert score(out.final_xy, out.in_play, ["own", "opp", "opp", "opp"]).signed == result["score"]
    with pytest.raises(SystemExit) as e:
        main([*argv, "--spins", "0,fast"])
    assert e.value.code == 2 and capsys.readouterr().err.count("error:") == 1


def test_the_best_command_offers_a_throw_the_planner_accepts(capsys):
    """``curlbot best`` searches among the throws the robot can make with the planner's own
    limits and margins (footprint and braking included): the planner's check accepts its throw."""
    from planning.plan import ThrowPlanner

    code = main(["best", "--stone", "9.3,0.45,opp", "--stone", "9.6,-0.2,own", "--json"])
    result = json.loads(capsys.readouterr().out)
    assert code == 0
    t = result["throw"]
    ThrowPlanner(memory=0).check(Throw(t["x0"], t["y0"], t["speed"], t["heading"], t["spin"]))
