"""Tests of planning.feasibility: the necessary conditions checked before planning."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planning.feasibility import RobotLimits, check_throw, push_requirements
from robots.errors import InfeasibleThrow, InvalidParameter
from sim.throw import Throw

ROBOT = RobotLimits(
    mass_kg=26.0, handle_distance_m=0.4, max_wheel_speed_m_s=2.7, traction_limit_n=50.0
)


def test_requirements_hand_worked():
    """U0 = 1.5 m/s straight: d = 2.7 m, a = 2.25/5.4 = 0.41667 m/s^2,
    force = (26 + 4) * 0.41667 + 0.3 = 12.8 N."""
    req = check_throw(Throw(3.3, 0.0, 1.5, 0.0), ROBOT)
    assert req.push_length_m == pytest.approx(2.7, abs=1e-12)
    assert req.acceleration_m_s2 == pytest.approx(1.5**2 / 5.4, rel=1e-12)
    assert req.traction_force_n == pytest.approx(12.8, rel=1e-12)
    assert req.traction_ratio == pytest.approx(12.8 / 50.0, rel=1e-12)


def test_speed_beyond_wheel_limit_names_wheel_speed():
    """U0 = 2.8 m/s > 2.7 m/s raises InfeasibleThrow('wheel_speed', 2.8, 2.7)."""
    with pytest.raises(InfeasibleThrow) as e:
        check_throw(Throw(3.3, 0.0, 2.8, 0.0), ROBOT)
    assert (e.value.bound, e.value.value, e.value.limit) == ("wheel_speed", 2.8, 2.7)
    assert "wheel_speed needs 2.8, limit is 2.7" in str(e.value)


def test_traction_limit_boundary():
    """With M = 60 kg the traction bound is U0 = sqrt(2 d (F - F_s)/(M + m)) = 2.0478 m/s:
    just below passes, just above raises 'traction' with value > 50 N."""
    heavy = RobotLimits(60.0, 0.4, 2.7, 50.0)
    u_max = math.sqrt(2 * 2.7 * (50.0 - 0.3) / 64.0)
    assert u_max == pytest.approx(2.0478, abs=1e-4)
    check_throw(Throw(3.3, 0.0, u_max * (1 - 1e-9), 0.0), heavy)
    with pytest.raises(InfeasibleThrow) as e:
        check_throw(Throw(3.3, 0.0, u_max * (1 + 1e-6), 0.0), heavy)
    assert e.value.bound == "traction"
    assert e.value.value > e.value.limit == 50.0


def test_angled_push_is_longer():
    """At phi0 = 0.1 rad the push is 2.7/cos(0.1) long, so less acceleration is needed."""
    straight = push_requirements(Throw(3.3, 0.0, 1.0, 0.0), ROBOT)
    angled = push_requirements(Throw(3.3, 0.2, 1.0, 0.1), ROBOT)
    assert angled.push_length_m == pytest.approx(2.7 / math.cos(0.1), rel=1e-12)
    assert angled.acceleration_m_s2 < straight.acceleration_m_s2


@pytest.mark.parametrize(
    "throw, bound",
    [
        (Throw(3.3, 0.75, 1.0, 0.0), "throw_point_on_sheet"),
        (Throw(9.95, 0.0, 1.0, 0.0), "throw_point_on_sheet"),
        (Throw(3.3, 0.0, 1.0, 0.4), "start_point_on_sheet"),
        (Throw(3.3, 0.0, 1.0, math.pi), "heading"),
        (Throw(0.5, 0.0, 1.0, 0.0), "release_beyond_start_line"),
    ],
)
def test_geometry_violations_name_their_bound(throw, bound):
    """Each geometric violation raises InfeasibleThrow with the matching bound name."""
    with pytest.raises(InfeasibleThrow) as e:
        check_throw(throw, ROBOT)
    assert e.value.bound == bound


def test_margin_rejects_near_limit():
    """A 1 % margin rejects U0 = 2.69 m/s (ratio 0.9963 > 0.99) that passes without it."""
    check_throw(Throw(3.3, 0.0, 2.69, 0.0), RobotLimits(10.0, 0.4, 2.7, 50.0))
    with pytest.raises(InfeasibleThrow, match="wheel_speed"):
        check_throw(Throw(3.3, 0.0, 2.69, 0.0), RobotLimits(10.0, 0.4, 2.7, 50.0), margin=0.01)


def test_limits_must_be_positive():
    """RobotLimits rejects a non-positive mass with the field name in the message."""
    with pytest.raises(InvalidParameter, match="mass_kg"):
        RobotLimits(0.0, 0.4, 2.7, 50.0)


def test_feasible_mask_agrees_with_check_throw():
    """The vectorised mask accepts exactly the throws check_throw accepts (random throws over
    and beyond the feasible range)."""
    from planning.feasibility import feasible_mask

    rng = np.random.default_rng(7)
    n = 3000
    x0 = rng.uniform(0.3, 4.0, n)
    y0 = rng.uniform(-0.8, 0.8, n)
    speed = rng.uniform(0.0, 3.2, n)
    heading = rng.uniform(-0.6, 0.6, n)
    heading[:50] = rng.uniform(1.5, 3.0, 50)
    mask = feasible_mask(x0, y0, speed, heading, ROBOT)
    for k in range(n):
        try:
            check_throw(Throw(x0[k], y0[k], speed[k], heading[k]), ROBOT)
            accepted = True
        except InfeasibleThrow:
            accepted = False
        assert mask[k] == accepted, (x0[k], y0[k], speed[k], heading[k])
    assert 0.1 < mask.mean() < 0.9  # both outcomes are exercised


# -- the load model, the footprint and the planner's margins ------------------------------------


@pytest.fixture(scope="module")
def paper():
    from planning.feasibility import robot_limits

    return robot_limits()


def test_footprint_is_the_hull_of_the_wheels_and_the_chassis(paper):
    """Seen from above the base spans the wheels' outer edges: x = +-(0.225 + 0.0875) m (axle
    plus wheel radius), y = +-(0.215 + 0.075) m (half track plus half wheel width); the
    0.56 m x 0.27 m chassis lies inside."""
    from planning.feasibility import base_footprint

    corners = base_footprint()
    assert sorted(map(tuple, np.round(corners, 12))) == sorted(
        (sx * 0.3125, sy * 0.29) for sx in (-1, 1) for sy in (-1, 1)
    )
    np.testing.assert_allclose(np.asarray(paper.footprint_m), corners)


@pytest.mark.parametrize(
    "throw, bound",
    [
        (Throw(3.3, 0.4, 1.6, -0.1), "start_point_on_sheet"),
        (Throw(3.3, 0.55, 1.0, 0.1), "throw_point_on_sheet"),
        (Throw(3.3, 0.45, 2.0, 0.1), "stop_point_on_sheet"),
    ],
)
def test_a_robot_beyond_a_side_line_is_refused_where_it_leaves(paper, throw, bound):
    """The stone stays on the sheet in all three, but the base's footprint would not: at the
    start line, at the release, or where the braking ends (U0^2 / (2 b) further along phi0).
    The refusal names the point and the footprint's |y| there, which exceeds w/2 = 0.8 m."""
    import math

    from planning.states import start_line_state, throw_line_state

    with pytest.raises(InfeasibleThrow) as e:
        check_throw(throw, paper)
    assert e.value.bound == bound
    if bound == "start_point_on_sheet":
        y = start_line_state(throw, 0.4).y
    else:
        run = throw.speed**2 / (2 * paper.brake_deceleration_m_s2)
        y = throw_line_state(throw, 0.4).y + (bound == "stop_point_on_sheet") * run * math.sin(
            throw.heading
        )
    c, s = math.cos(throw.heading), math.sin(throw.heading)
    worst = max(abs(y + s * px + c * py) for px, py in paper.footprint_m)
    assert e.value.value == pytest.approx(worst, abs=1e-12) and e.value.value > e.value.limit
    assert e.value.limit == 0.8


def test_the_traction_check_is_what_the_most_loaded_wheel_allows(paper):
    """With the load model the traction condition binds at a constant acceleration whose rear
    wheels use all their grip: below it the check passes, above it refuses 'traction' naming a
    rear wheel and the total that wheel's load allows, less than F_m_h."""
    import math

    from sim.params import PAPER_STONE

    a_max = paper.acceleration_limit(PAPER_STONE, 1.0)
    u_max = math.sqrt(2 * 1.5 * a_max)  # a 1.5 m push
    req = check_throw(Throw(2.1, 0.0, u_max * (1 - 1e-9), 0.0), paper)
    assert req.traction_ratio == pytest.approx(1.0, abs=1e-8)
    with pytest.raises(InfeasibleThrow) as e:
        check_throw(Throw(2.1, 0.0, u_max * (1 + 1e-6), 0.0), paper)
    assert e.value.bound == "traction" and "rear" in str(e.value)
    assert e.value.limit < 50.0


def test_the_wheel_speed_can_be_checked_exactly_beside_a_traction_margin(paper):
    """The planner's check: traction margin 1e-3, the wheel-speed limit exact (the release
    speed is fixed; the optimiser keeps its margin before it). U0 = 2.7 m/s passes, 2.7001 m/s
    is refused with the limit 2.7; with one margin for both (the default) the sliver
    (2.6973, 2.7] is refused."""
    check_throw(Throw(3.3, 0.0, 2.7, 0.0), paper, margin=1e-3, wheel_speed_margin=0.0)
    with pytest.raises(InfeasibleThrow) as e:
        check_throw(Throw(3.3, 0.0, 2.7001, 0.0), paper, margin=1e-3, wheel_speed_margin=0.0)
    assert (e.value.bound, e.value.limit) == ("wheel_speed", 2.7)
    with pytest.raises(InfeasibleThrow, match="wheel_speed"):
        check_throw(Throw(3.3, 0.0, 2.699, 0.0), paper, margin=1e-3)


def test_braking_loads_the_most_loaded_wheel_to_the_fraction(paper):
    """The braking deceleration makes the largest wheel ratio 0.9 (BRAKE_TRACTION_FRACTION);
    braking moves load forward, so the rear wheels are the ones at 0.9."""
    from planning.feasibility import BRAKE_TRACTION_FRACTION, brake_deceleration

    b = brake_deceleration(paper)
    ratios = paper.wheel_ratios(-b, None)
    assert ratios.max() == pytest.approx(BRAKE_TRACTION_FRACTION, abs=1e-12)
    assert int(np.argmax(ratios)) in (2, 3)
    assert b == paper.brake_deceleration_m_s2


def test_feasible_mask_agrees_with_the_planners_check(paper):
    """With the load model, the footprint, the braking, a traction margin, an exact wheel-speed
    limit and a side clearance, the vectorised mask accepts exactly what check_throw accepts."""
    from planning.feasibility import feasible_mask

    rng = np.random.default_rng(8)
    n = 3000
    x0 = rng.uniform(0.3, 4.0, n)
    y0 = rng.uniform(-0.8, 0.8, n)
    speed = rng.uniform(0.0, 3.0, n)
    heading = rng.uniform(-0.3, 0.3, n)
    kw = dict(margin=1e-3, side_clearance_m=1e-3, wheel_speed_margin=0.0)
    mask = feasible_mask(x0, y0, speed, heading, paper, **kw)
    bounds = set()
    for k in range(n):
        try:
            check_throw(Throw(x0[k], y0[k], speed[k], heading[k]), paper, **kw)
            accepted = True
        except InfeasibleThrow as e:
            accepted = False
            bounds.add(e.bound)
        assert mask[k] == accepted, (x0[k], y0[k], speed[k], heading[k])
    assert 0.05 < mask.mean() < 0.9
    assert {
        "start_point_on_sheet",
        "throw_point_on_sheet",
        "stop_point_on_sheet",
        "traction",
    } <= bounds


@pytest.mark.parametrize("spin", [0.5, -1e-9])
def test_a_throw_with_spin_is_refused_with_its_own_bound(spin):
    """The push holds the arm still, so any spin, however small, is beyond the robot: bound
    ``"spin"`` with the value |omega0| and the limit 0; the same throw without spin passes."""
    check_throw(Throw(3.3, 0.0, 1.0, 0.0), ROBOT)
    with pytest.raises(InfeasibleThrow) as e:
        check_throw(Throw(3.3, 0.0, 1.0, 0.0, spin), ROBOT)
    assert (e.value.bound, e.value.value, e.value.limit) == ("spin", abs(spin), 0.0)


@pytest.mark.parametrize(
    "change, message",
    [
        (dict(speed=-0.9), r"speed\[0\] = -0.9 .* >= 0"),
        (dict(speed=[1.0, float("nan")]), r"speed\[1\] = nan"),
        (dict(spin=[0.1, float("inf")]), r"spin\[1\] = inf"),
        (dict(heading=1e300), r"\|heading\| <= 1e\+06"),
        (dict(spin="0.5"), "not a string"),
        (dict(spin=[0.1, 0.2, 0.3]), "shapes that broadcast"),
        (dict(margin=2.0), r"margin = 2.0 .* in \[0, 1\)"),
        (dict(wheel_speed_margin=5.0), r"wheel_speed_margin = 5.0"),
        (dict(robot=None), "a RobotLimits"),
        (dict(sheet=None), "sheet"),
    ],
)
def test_feasible_mask_refuses_bad_input_naming_it(change, message):
    """A value no throw can have (negative speed, NaN, a string, arrays that do not broadcast, a
    margin of the whole limit, no robot) is refused with its name and bound, not counted as an
    infeasible (or a feasible) throw."""
    from planning.feasibility import feasible_mask

    args = dict(x0=3.3, y0=[0.0, 0.1], speed=1.0, heading=0.0, robot=ROBOT)
    args.update(change)
    with pytest.raises(InvalidParameter, match=message):
        feasible_mask(**args)
