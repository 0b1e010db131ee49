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
