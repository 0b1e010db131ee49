"""planning's public functions refuse what is not a throw with the project's own error, naming
the argument (they raised AttributeError from deep inside before)."""

from __future__ import annotations

import pytest

from planning.feasibility import check_throw, paper_robot_limits, push_requirements
from planning.plan import plan_throw
from planning.states import push_length_m, start_line_state, stone_start_xy, throw_line_state
from robots.errors import InvalidParameter

NOT_THROWS = [None, "3.3,0,1,0", (3.3, 0.0, 1.0, 0.0), 5, {"x0": 3.3}]


@pytest.mark.parametrize("value", NOT_THROWS, ids=lambda v: type(v).__name__)
@pytest.mark.parametrize(
    "call",
    [
        lambda t: throw_line_state(t, 0.4),
        lambda t: push_length_m(t),
        lambda t: stone_start_xy(t),
        lambda t: start_line_state(t, 0.4),
        lambda t: push_requirements(t, paper_robot_limits()),
        lambda t: check_throw(t, paper_robot_limits()),
        lambda t: plan_throw(t),
    ],
    ids=[
        "throw_line_state",
        "push_length_m",
        "stone_start_xy",
        "start_line_state",
        "push_requirements",
        "check_throw",
        "plan_throw",
    ],
)
def test_a_value_that_is_not_a_throw_is_refused_by_name(call, value):
    with pytest.raises(InvalidParameter, match=r"^throw = .* expected a sim\.Throw"):
        call(value)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(sheet=None), "sheet = 'NoneType'"),
        (dict(stone="paper"), "stone"),
        (dict(spec=[1]), "spec = 'list'"),
        (dict(options="fast"), "an OptimizerOptions"),
        (dict(warm_start=5), "warm_start = 'int'"),
    ],
)
def test_plan_throw_refuses_arguments_of_the_wrong_type(kwargs, message):
    """Each of plan_throw's other arguments is checked before a planner is built or cached
    (AttributeError from the optimiser before)."""
    from sim.throw import Throw

    with pytest.raises(InvalidParameter, match=message):
        plan_throw(Throw(3.3, 0.0, 1.0, 0.0), **kwargs)


def test_a_throw_at_rest_is_refused_before_the_planner_divides_by_its_speed():
    """A release at 0 m/s is a valid Throw but no push: InvalidParameter naming the floor
    (ZeroDivisionError before)."""
    from sim.throw import Throw

    with pytest.raises(InvalidParameter, match=r"throw.speed = 0.0 .* >= 0.05 m/s"):
        plan_throw(Throw(3.3, 0.0, 0.0, 0.0))
