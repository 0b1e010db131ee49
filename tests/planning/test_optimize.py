"""Tests of planning.optimize and planning.plan: whole-body push plans and their dense check."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planning.optimize import OptimizerOptions
from planning.plan import ThrowPlanner
from planning.plan_file import load_plan_file
from robots.errors import InfeasibleThrow, InvalidParameter
from sim.throw import Throw

RATIO_TOL = 1e-6
FEASIBLE = [
    Throw(3.3, 0.0, 1.0, 0.0),
    Throw(3.3, 0.05, 1.2, 0.02),
    Throw(3.3, -0.3, 0.6, 0.05),
    Throw(3.3, 0.25, 1.6, -0.05),
    Throw(3.3, 0.0, 2.4, 0.0),
]


@pytest.fixture(scope="module")
def planner():
    return ThrowPlanner()


@pytest.fixture(scope="module")
def plans(planner):
    return [planner.plan(throw) for throw in FEASIBLE]


def test_feasible_plans_respect_every_limit_on_dense_check(plans):
    """For five feasible throws the dense Pinocchio check shows every limit ratio
    <= 1 + 1e-6 (traction, wheel speed, joint position, velocity, torque)."""
    for plan in plans:
        check = plan.check()
        assert check.max_ratio <= 1.0 + RATIO_TOL, (plan.throw, check)


def test_release_state_matches_the_request(plans):
    """The planned release puts the stone within 1 mm, 1e-4 m/s and 1e-4 rad of the request,
    with the held stone on the ice (|z| < 1e-6 m) and the hand never moving into it after."""
    for plan in plans:
        c = plan.check()
        assert c.release_position_error_m <= 1e-3
        assert c.release_speed_error_m_s <= 1e-4
        assert c.release_heading_error_rad <= 1e-4
        assert c.max_stone_height_m <= 1e-6
        assert c.min_stone_gap_m >= -1e-9


def test_plan_starts_at_eq31_at_rest_and_time_series_is_consistent(plans):
    """The trajectory starts at the start-line state at rest; the release is a sample; the
    segments follow each other without gaps and end at rest."""
    for plan in plans:
        traj = plan.trajectory
        s = plan.start_state
        np.testing.assert_allclose(traj.base_pose[0], [s.x, s.y, s.heading], atol=1e-9)
        np.testing.assert_allclose(traj.base_velocity[0], 0.0, atol=1e-12)
        assert traj.t[traj.release_index] == pytest.approx(plan.release_time_s, abs=1e-12)
        ends = [seg[2] for seg in plan.segments[:-1]]
        starts = [seg[1] for seg in plan.segments[1:]]
        assert ends == pytest.approx(starts, abs=1e-12)
        np.testing.assert_allclose(traj.base_velocity[-1], 0.0, atol=1e-9)
        np.testing.assert_allclose(traj.arm_dq[-1], 0.0, atol=1e-9)


def test_warm_resolve_reaches_the_cold_solution(planner, plans):
    """Warm-started from another throw's plan, the optimiser reaches the cold optimum
    (objective to 1e-6 relative, release time to 1e-6 s)."""
    cold = plans[3]
    warm = planner.plan(FEASIBLE[3], warm_start=plans[0])
    assert warm.solver.warm_started
    assert warm.solver.objective == pytest.approx(cold.solver.objective, rel=1e-6)
    assert warm.release_time_s == pytest.approx(cold.release_time_s, abs=1e-6)


@pytest.mark.parametrize(
    "throw, bound",
    [
        (Throw(3.3, 0.0, 2.8, 0.0), "wheel_speed"),
        (Throw(3.3, 0.75, 1.0, 0.0), "throw_point_on_sheet"),
    ],
)
def test_infeasible_throws_raise_with_the_bound(planner, throw, bound):
    """Throws beyond the wheel-speed limit or off the sheet raise InfeasibleThrow(bound)."""
    with pytest.raises(InfeasibleThrow) as e:
        planner.plan(throw)
    assert e.value.bound == bound


def test_a_straight_start_off_the_sheet_is_refused_by_the_papers_push():
    """With ``push="straight"`` (eq 31 only) a throw whose straight start is off the sheet is
    refused as start_point_on_sheet; the default planner curves its push instead (see
    tests/planning/test_curved_push.py)."""
    straight = ThrowPlanner(options=OptimizerOptions(push="straight"), memory=0)
    with pytest.raises(InfeasibleThrow) as e:
        straight.plan(Throw(3.3, 0.0, 1.0, 0.5))
    assert e.value.bound == "start_point_on_sheet"


def test_traction_limit_raises_traction(planner):
    """With a 1 m push (release at x0 = 1.6) U0 = 2.0 m/s needs a total (M + m) 2 + 0.3 N, more
    than even the equal-load limit of 50 N: refused as 'traction' with that total."""
    with pytest.raises(InfeasibleThrow) as e:
        planner.plan(Throw(1.6, 0.0, 2.0, 0.0))
    assert e.value.bound == "traction"
    assert e.value.value == pytest.approx((planner.robot.mass_kg + 4.0) * 2.0 + 0.3, rel=1e-9)
    assert e.value.limit < 50.0


def _straight_speed(planner, d, ratio):
    """U0 of a straight push of length d whose constant acceleration loads the most loaded
    wheel to ``ratio`` of its grip."""
    from scipy.optimize import brentq

    stone = planner.robot.stone
    a = brentq(lambda a: planner.limits.wheel_ratios(a, stone).max() - ratio, 0.0, 10.0)
    return math.sqrt(2 * d * a)


def test_near_traction_limit_plan_stays_within(planner):
    """A throw whose constant-acceleration push needs 95 % of the grip of its most loaded wheel
    is planned within the limit (dense ratio <= 1 + 1e-6)."""
    d = 1.2
    plan = planner.plan(Throw(0.6 + d, 0.0, _straight_speed(planner, d, 0.95), 0.0))
    check = plan.check()
    assert 0.9 < check.traction_ratio <= 1.0 + RATIO_TOL
    assert check.total_traction_ratio <= check.traction_ratio


def test_equal_share_limit_is_refused_where_the_rear_wheels_slip(planner):
    """95 % of F_m_h as the total force, which the equal-load model allowed, asks the rear
    wheels (lighter: the centre of mass is ahead of the base centre) for more than their
    grip: refused as 'traction', the limit being the total their load allows (< 50 N)."""
    d = 1.2
    m = planner.robot.mass_kg + 4.0
    speed = math.sqrt(2 * d * (0.95 * 50.0 - 0.3) / m)
    with pytest.raises(InfeasibleThrow) as e:
        planner.plan(Throw(0.6 + d, 0.0, speed, 0.0))
    assert e.value.bound == "traction" and "rear" in str(e.value)
    assert e.value.value == pytest.approx(0.95 * 50.0, rel=1e-9)
    assert 40.0 < e.value.limit < 0.95 * 50.0


def test_saved_plan_loads_back(plans, tmp_path):
    """A plan saved to a file loads back with identical arrays and its parameters in meta."""
    plan = plans[1]
    loaded = load_plan_file(plan.save(tmp_path / "plan"))
    assert np.array_equal(loaded.trajectory.t, plan.trajectory.t)
    assert np.array_equal(loaded.trajectory.arm_q, plan.trajectory.arm_q)
    assert loaded.meta["throw"] == plan.throw.as_dict()
    assert loaded.meta["solver"]["success"] is True


def test_options_are_validated():
    """Unknown solver names and arm modes are refused with the accepted values."""
    with pytest.raises(InvalidParameter, match="one of"):
        OptimizerOptions(solver="snopt")
    with pytest.raises(InvalidParameter, match=r"one of \('fixed', 'wrist', 'free'\)"):
        OptimizerOptions(arm="floppy")


def test_the_models_before_spin_scrub_and_curves_plan_as_they_did():
    """With the arm fixed, no spin, the straight push and the wheels' least-norm split
    (``push="straight"``, ``wheels="split"``) the planner is the one that wrote the version 1
    fixture (tests/data, before the wrist, the scrub and curved pushes existed): its plan of the
    same throw equals the file's samples (1e-9: round-off between machines)."""
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "data" / "plan_v1.npz"
    saved = load_plan_file(path)
    throw = Throw(**{k: saved.meta["throw"][k] for k in ("x0", "y0", "speed", "heading")})
    options = OptimizerOptions(push="straight", wheels="split")
    plan = ThrowPlanner(options=options, memory=0).plan(throw)
    for key in ("t", "base_pose", "arm_q", "stone_xy", "base_velocity", "arm_dq"):
        np.testing.assert_allclose(
            getattr(plan.trajectory, key), getattr(saved.trajectory, key), rtol=0.0, atol=1e-9
        )
