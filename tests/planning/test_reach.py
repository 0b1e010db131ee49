"""planning.reach: the longest straight draw the robot can make, and what ends it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from planning.feasibility import RobotLimits, paper_robot_limits
from planning.reach import draw_reach
from robots.errors import InvalidParameter
from sim.params import PAPER_SHEET, PAPER_STONE

LONG_SHEET = dataclasses.replace(PAPER_SHEET, length_m=60.0, back_line_m=60.0)
STEP_M = 0.25


def test_with_ample_traction_the_wheel_speed_limit_ends_the_reach():
    """A draw of d needs U0 = sqrt(2 a d); U0 <= 2.7 m/s gives d <= 2.7^2 / (2 a) = 48.6 m. The
    scan (0.25 m steps) stops within one step below it, at the wheel-speed bound."""
    base = paper_robot_limits()
    limits = RobotLimits(base.mass_kg, base.handle_distance_m, base.max_wheel_speed_m_s, 1e4)
    reach = draw_reach(limits, np.arange(STEP_M, 56.0, STEP_M), LONG_SHEET)
    limit_m = base.max_wheel_speed_m_s**2 / (2.0 * PAPER_STONE.deceleration_m_s2)
    assert reach.bound == "wheel_speed"
    assert limit_m - STEP_M < reach.distance_m <= limit_m


def test_a_weak_grip_makes_traction_the_end():
    """With F_m_h = 10 N the traction condition (M + m) U0^2 / (2 d_push) + F_s_h <= F_m_h fails
    long before the wheel-speed limit, and the reach is shorter than with 50 N."""
    base = paper_robot_limits()
    weak = RobotLimits(base.mass_kg, base.handle_distance_m, base.max_wheel_speed_m_s, 10.0)
    distances = np.arange(STEP_M, 56.0, STEP_M)
    reach_weak = draw_reach(weak, distances, LONG_SHEET)
    reach_paper = draw_reach(base, distances, LONG_SHEET)
    assert reach_weak.bound == "traction"
    assert 0.0 < reach_weak.distance_m < reach_paper.distance_m


@pytest.mark.parametrize("distances", [[], [1.0, 1.0], [-1.0, 2.0], [1.0, float("nan")]])
def test_bad_distances_are_refused(distances):
    with pytest.raises(InvalidParameter, match="distances_m"):
        draw_reach(paper_robot_limits(), distances)
