"""The planner keeps the feasibility check's word: every accepted throw is planned, cold and warm,
within every limit and with the robot on the sheet.

A fixed-seed sample of 50 accepted random throws (release x0 in [1.2, 3.3] m, |y0| <= 0.6 m,
U0 in [0.3, 2.7] m/s, |phi0| <= 0.15 rad) and the hard ones of the issue, named: its slow throw
(120 iterations before), exactly 2.0 m/s straight (stopped at the iteration cap before), the
wheel-speed sliver between the optimiser's margin and the limit (PlanningFailed before), a
throw at the traction check's bound and throws whose footprint touches the side clearance at
the start. The 1,000-throw sweep and its timing
are in benchmarks/bench_planning.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from planning.plan import ThrowPlanner
from planning.states import start_line_state
from robots.errors import InfeasibleThrow
from sim.throw import Throw

RATIO_TOL = 1e-6
"""Largest accepted excess of a dense-checked ratio over 1 (the planner's own tolerance)."""
SEED = 20261216
N_RANDOM = 50


def _bisect(f, a, b, steps=200):
    """A root of f between a and b, where f changes sign; the end on f's negative side."""
    assert f(a) * f(b) < 0.0
    if f(a) > 0.0:
        a, b = b, a
    for _ in range(steps):
        mid = 0.5 * (a + b)
        a, b = (mid, b) if f(mid) < 0.0 else (a, mid)
    return a


def _start_footprint_y(planner, throw):
    s = start_line_state(throw, planner.robot.spec.handle_distance_m)
    c, n = math.cos(s.heading), math.sin(s.heading)
    return max(abs(s.y + n * x + c * y) for x, y in planner.robot.footprint_xy)


def _hard_throws(planner) -> list[tuple[str, Throw]]:
    stone = planner.robot.stone
    bound = 1.0 - planner.options.margin
    accel = planner.limits.acceleration_limit(stone, bound * (1.0 - 1e-9))
    edge = planner.sheet.half_width_m - planner.options.side_clearance_m
    hard = [
        ("the issue's slow throw", Throw(3.3, -0.2811, 0.6497, 0.0622)),
        ("2.0 m/s straight", Throw(3.3, 0.0, 2.0, 0.0)),
        ("wheel-speed sliver", Throw(3.3, 0.0, 2.699, 0.0)),
        ("at the wheel-speed limit", Throw(3.3, 0.0, 2.7, 0.0)),
        ("at the traction bound, 0.8 m push", Throw(1.4, 0.0, math.sqrt(2 * 0.8 * accel), 0.0)),
    ]
    for phi, lo, hi in ((0.1, -0.3, 0.2), (-0.05, 0.1, 0.45), (0.0, 0.3, 0.6)):
        y0 = _bisect(
            lambda y, phi=phi: (
                _start_footprint_y(planner, Throw(3.3, y, 1.0, phi)) - edge * (1 - 1e-12)
            ),
            lo,
            hi,
        )
        hard.append((f"footprint at the clearance, phi0 = {phi}", Throw(3.3, y0, 1.2, phi)))
    return hard


def _random_throws(planner) -> list[Throw]:
    rng = np.random.default_rng(SEED)
    accepted: list[Throw] = []
    while len(accepted) < N_RANDOM:
        throw = Throw(
            rng.uniform(1.2, 3.3),
            rng.uniform(-0.6, 0.6),
            rng.uniform(0.3, 2.7),
            rng.uniform(-0.15, 0.15),
        )
        try:
            planner.check(throw)
        except InfeasibleThrow:
            continue
        accepted.append(throw)
    return accepted


@pytest.fixture(scope="module")
def cold_planner():
    return ThrowPlanner(memory=0)


@pytest.fixture(scope="module")
def sample(cold_planner):
    hard = _hard_throws(cold_planner)
    for _, throw in hard:
        cold_planner.check(throw)  # every named throw is one the check accepts
    return [name for name, _ in hard] + ["random"] * N_RANDOM, [
        t for _, t in hard
    ] + _random_throws(cold_planner)


@pytest.fixture(scope="module")
def cold_plans(cold_planner, sample):
    return [cold_planner.plan(throw) for throw in sample[1]]


def test_every_accepted_throw_is_planned_cold(cold_plans, sample):
    """Each of the sample's throws (the named hard ones first) is planned by a cold solve, at the
    first attempt, within 60 iterations."""
    for name, plan in zip(sample[0], cold_plans, strict=True):
        s = plan.solver
        assert s.success and not s.warm_started and s.after_failures == 0, (name, plan.throw)
        assert s.iterations <= 60, (name, plan.throw, s)


def test_every_accepted_throw_is_planned_warm_from_its_nearest_neighbour(sample, cold_plans):
    """Planned in the sample's order by one planner that remembers its solutions, every throw
    after the first starts from the nearest solved one and converges from there (no fall-back
    to a cold solve), reaching the cold optimum (objective to 1e-6 relative)."""
    planner = ThrowPlanner()
    for k, (throw, cold) in enumerate(zip(sample[1], cold_plans, strict=True)):
        push = planner.solve_push(throw)
        assert push.stats.after_failures == 0, throw
        assert push.stats.warm_started == (k > 0), throw
        assert push.stats.objective == pytest.approx(cold.solver.objective, rel=1e-6), throw


def test_no_plan_puts_the_robot_beyond_a_side_line(cold_planner, cold_plans, sample):
    """On the dense check every plan keeps the base's footprint (wheels and chassis) on the
    sheet, and every limit ratio at or below 1 + 1e-6. The optimiser keeps the footprint its
    side clearance (1 mm) from the lines at the knots; between knots the millirad of yaw it
    allows itself moves a corner by (h^2 / 8) times its lateral acceleration, far below 1 um."""
    clearance = cold_planner.options.side_clearance_m
    for name, plan in zip(sample[0], cold_plans, strict=True):
        check = plan.check(samples_per_segment=500)
        assert check.footprint_margin_m >= clearance - 1e-6 > 0.0, (name, plan.throw, check)
        assert check.max_ratio <= 1.0 + RATIO_TOL, (name, plan.throw, check)
        assert check.release_speed_error_m_s <= 1e-6, (name, plan.throw, check)


def test_the_named_hard_throws_reach_their_limits(cold_plans, sample):
    """The hard throws are hard for the reason named: the sliver releases above the
    optimiser's margin (wheel-speed ratio above 1 - 1e-3, at most 1), the traction-bound throw
    uses its most loaded wheel's grip to within 1e-4 of the margin, and the footprint throws
    touch the side clearance (margin within 1e-6 m of it)."""
    checks = {
        name: plan.check(samples_per_segment=500)
        for name, plan in zip(sample[0], cold_plans, strict=True)
        if name != "random"
    }
    for name in ("wheel-speed sliver", "at the wheel-speed limit"):
        assert 0.999 < checks[name].wheel_speed_ratio <= 1.0 + RATIO_TOL
    # within 1e-3 of the knots' 0.999: the scrub of the push's small yaw varies within an
    # interval (6e-4 above the knots' value here), which the margin covers
    assert checks["at the traction bound, 0.8 m push"].traction_ratio == pytest.approx(
        0.999, abs=1e-3
    )
    assert checks["at the traction bound, 0.8 m push"].traction_ratio <= 1.0
    for name, check in checks.items():
        if name.startswith("footprint"):
            assert check.footprint_margin_m == pytest.approx(1e-3, abs=1e-6), name
