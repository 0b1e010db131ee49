"""Curved pushes: the start pose chosen by the optimiser, the skid-steer's scrub in the wheels."""

from __future__ import annotations

import numpy as np
import pytest

from planning.optimize import OptimizerOptions
from planning.plan import ThrowPlanner
from planning.wheels import SCRUB_SLIP_M_S, scrubbing_wheel_forces, wheel_forces
from robots.errors import InfeasibleThrow, PlanningFailed
from robots.params import PAPER_ROBOT
from sim.params import PAPER_SHEET
from sim.throw import Throw

CONTACTS = PAPER_ROBOT.wheel_contact_points_in_base[:, :2]
OFF_SHEET_START = Throw(1.3782790215474827, -0.3677669022413827, 0.8132807776611533, 0.1434567)
"""Its straight start (eq 31) puts the stone 0.14 m beyond the side line's limit."""


@pytest.fixture(scope="module")
def planner() -> ThrowPlanner:
    return ThrowPlanner(memory=0)


def test_scrub_forces_oppose_the_slide_and_the_wheels_still_carry_the_base():
    """Yawing, each wheel's sideways force has the scrub's part against its slide, and the four
    forces still sum to the base's force and moment (1e-12); without yaw the split is the
    least-norm one unchanged."""
    loads = [60.0, 62.0, 70.0, 75.0]
    fx, fy, mz, yaw, mu = 12.0, -3.0, 1.5, 0.3, 0.17
    wx, wy = scrubbing_wheel_forces(CONTACTS, fx, fy, mz, loads, yaw, mu)
    assert sum(wx) == pytest.approx(fx, abs=1e-12) and sum(wy) == pytest.approx(fy, abs=1e-12)
    moment = sum(x * b - y * a for (x, y), a, b in zip(CONTACTS, wx, wy, strict=True))
    assert moment == pytest.approx(mz, abs=1e-12)
    plain = wheel_forces(CONTACTS, fx, fy, mz)
    for (x, _), b, b0, n in zip(CONTACTS, wy, plain[1], loads, strict=True):
        slip = yaw * x
        scrub = -mu * n * slip / np.hypot(slip, SCRUB_SLIP_M_S)
        assert np.sign(b - b0) == np.sign(scrub)  # the scrub pushes against the slide
    still = scrubbing_wheel_forces(CONTACTS, fx, fy, mz, loads, 0.0, mu)
    assert np.allclose(still, plain, atol=1e-15)


def test_a_throw_whose_straight_start_is_off_the_sheet_is_pushed_along_a_curve(planner):
    """The paper's push refuses it (start_point_on_sheet); the planner curves it: the stone
    starts on the start line (1e-9 m) and on the sheet, the base at rest, the footprint inside
    the side lines all along, every limit (scrub counted) within its bound, the release exact."""
    straight = ThrowPlanner(options=OptimizerOptions(push="straight"), memory=0)
    with pytest.raises(InfeasibleThrow) as e:
        straight.plan(OFF_SHEET_START)
    assert e.value.bound == "start_point_on_sheet"
    assert planner.curves(OFF_SHEET_START)
    plan = planner.plan(OFF_SHEET_START)
    assert plan.push.nlp == "fixed/curved"
    stone = plan.trajectory.stone_xy[0]
    assert stone[0] == pytest.approx(PAPER_SHEET.start_line_m, abs=1e-9)
    assert abs(stone[1]) <= PAPER_SHEET.half_width_m - planner.robot.stone.radius_m + 1e-9
    assert np.allclose(plan.push.base_rate[0], 0.0, atol=1e-12)
    check = plan.check()
    assert check.max_ratio <= 1.0 + 1e-6
    assert check.footprint_margin_m >= 0.0
    assert check.release_position_error_m < 1e-9 and check.release_heading_error_rad < 1e-9
    assert abs(plan.push.base_pose[0, 2] - OFF_SHEET_START.heading) > 0.05  # it really turns


def test_a_curved_push_costs_no_more_than_the_straight_one(planner):
    """The curved NLP's feasible set contains the straight push (its start is a start on the
    sheet), so on a throw both can make its optimum costs at most the straight one's (1e-6
    relative: the solvers' tolerance)."""
    throw = Throw(3.3, 0.1, 1.4, 0.04)
    straight = planner.optimizer_for(throw, curved=False).solve(throw)
    curved = planner.optimizer_for(throw, curved=True).solve(throw)
    assert curved.stats.objective <= straight.stats.objective * (1.0 + 1e-6)


def test_curved_pushes_plan_more_throws_than_straight_ones(planner):
    """On 150 random throws (seed 8; y0 in +-0.6 m, U0 0.3-2.7 m/s, phi0 in +-0.2 rad) the
    planner with curved pushes plans at least 10 % more throws than the paper's straight push
    accepts, each within every limit and on the sheet (the benchmark runs 1,000)."""
    rng = np.random.default_rng(8)
    n = 150
    x0, y0 = rng.uniform(1.2, 3.3, n), rng.uniform(-0.6, 0.6, n)
    speed, heading = rng.uniform(0.3, 2.7, n), rng.uniform(-0.2, 0.2, n)
    straight, curved = 0, 0
    for row in zip(x0, y0, speed, heading, strict=True):
        throw = Throw(*row)
        try:
            planner.check(throw)
            straight += 1
            continue
        except InfeasibleThrow as e:
            if e.bound != "start_point_on_sheet":
                continue
        try:
            plan = planner.plan(throw)
        except (InfeasibleThrow, PlanningFailed):
            continue
        check = plan.check(samples_per_segment=200)
        assert check.max_ratio <= 1.0 + 1e-6 and check.footprint_margin_m >= 0.0
        curved += 1
    assert straight > 30
    assert curved >= 0.1 * straight, (straight, curved)
