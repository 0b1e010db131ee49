"""The studio (section IV): sliders drive the simulation; buttons run the search."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planning.studio import BEST_BUTTON, SLIDERS, VALIDATE_BUTTON, Studio
from robots.errors import InvalidParameter
from sim import score, simulate_throw
from sim.throw import Throw

LAYOUT = ((9.4, 0.0, "opp"),)


@pytest.fixture(scope="module")
def studio():
    with Studio(LAYOUT) as s:
        yield s


def test_studio_listens_on_localhost_only(studio):
    """The page is served from localhost (the loopback address of its checking front)."""
    assert studio.url.startswith("http://127.0.0.1:")


def test_sliders_drive_the_simulation(studio):
    """Setting the sliders through meshcat and polling shows the exact outcome of that throw."""
    for name, value in zip(SLIDERS, (0.1, 1.2, -0.01), strict=True):
        studio.meshcat.SetSliderValue(name, value)
    state = studio.poll()
    assert (state.throw.y0, state.throw.speed, state.throw.heading) == pytest.approx(
        (0.1, 1.2, -0.01)
    )
    expected = simulate_throw(Throw(3.3, 0.1, 1.2, -0.01), [(9.4, 0.0)])
    assert np.allclose(state.final_xy, expected.final_xy, atol=1e-12)
    assert state.score == score(expected.final_xy, expected.in_play, ["own", "opp"]).signed


def test_robot_push_follows_eq30_eq31(studio):
    """The drawn base sits l_b-h behind the stone at the release, on the push line."""
    state = studio.set_throw(0.0, 1.0, 0.02)
    x, y, heading = state.base_release
    assert (x, y) == pytest.approx((3.3 - 0.4 * np.cos(0.02), -0.4 * np.sin(0.02)), abs=1e-12)
    assert heading == pytest.approx(0.02)


def test_infeasible_push_is_reported_not_raised(studio):
    """A heading whose push would start off the sheet hides the robot and says why."""
    state = studio.set_throw(0.6, 1.0, -0.25)
    assert state.base_start is None and "start_point_on_sheet" in state.message


def test_best_shot_button_moves_sliders_to_a_scoring_throw(studio):
    """Pressing the best-shot button sets the sliders to the found throw, which scores 1 here."""
    studio.set_throw(0.0, 0.5, 0.0)
    state = studio.press(BEST_BUTTON)
    assert state.score == 1
    assert studio.meshcat.GetSliderValue(SLIDERS[1]) == pytest.approx(state.throw.speed, abs=1e-4)


def test_validate_button_runs_drake_on_the_current_throw(studio):
    """The validation button plans the current throw and runs it in Drake: the state then holds
    Drake's rest positions, within 2 cm of the exact model for this plain draw (the issue's
    bound for draws), until the throw changes."""
    from sim import aim_draw

    draw = aim_draw(9.0, 0.3, y0=0.1)
    studio.set_throw(draw.y0, draw.speed, draw.heading)
    state = studio.press(VALIDATE_BUTTON)
    assert state.message.startswith("Drake:")
    assert state.drake_final_xy is not None
    assert np.linalg.norm(state.drake_final_xy - state.final_xy, axis=1).max() < 0.02
    assert studio.set_throw(0.0, 1.0, 0.0).drake_final_xy is None


def test_nan_slider_is_an_error_in_the_status_not_an_exception():
    """A slider set to NaN through meshcat is refused in the status on the next poll (the throw
    and the slider keep their last value), and the validation button then gets that throw."""
    validated = []

    def validate(throw, layout):
        validated.append(throw)
        return "ok", None

    with Studio(LAYOUT, validate=validate) as s:
        before = s.set_throw(0.1, 1.2, 0.0).throw
        s.meshcat.SetSliderValue(SLIDERS[1], math.nan)
        state = s.poll()
        assert state.throw == before
        assert "U0 [m/s] = nan is invalid" in state.message
        assert s.meshcat.GetSliderValue(SLIDERS[1]) == pytest.approx(1.2)
        state = s.press(VALIDATE_BUTTON)
    assert validated == [before]
    assert state.message == "ok"


def test_out_of_range_throw_is_clamped_and_the_status_says_so(studio):
    """``set_throw`` with U0 = 1e200 simulates U0 = 2.7 m/s, the top of its slider."""
    state = studio.set_throw(0.0, 1e200, -1.0)
    assert (state.throw.speed, state.throw.heading) == (2.7, -0.25)
    assert "U0 [m/s] = 1e+200 clamped to 2.7" in state.message
    assert "phi0 [rad] = -1 clamped to -0.25" in state.message


def test_nan_throw_is_refused(studio):
    """``set_throw`` (the Python API) raises for a NaN, naming the slider."""
    with pytest.raises(InvalidParameter, match=r"U0 \[m/s\] = nan"):
        studio.set_throw(0.0, math.nan, 0.0)
