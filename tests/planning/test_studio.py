"""The studio (section IV): sliders drive the simulation; buttons run the search."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from planning.studio import (
    BEST_BUTTON,
    SLIDERS,
    STUDIO_ICES,
    VALIDATE_BUTTON,
    Studio,
    spin_slider_limit,
)
from robots.errors import InvalidParameter
from sim import score, simulate_throw
from sim.ice import get_ice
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
    for name, value in zip(SLIDERS, (0.1, 1.2, -0.01, 0.0), strict=True):
        studio.meshcat.SetSliderValue(name, value)
    state = studio.poll()
    assert (state.throw.y0, state.throw.speed, state.throw.heading) == pytest.approx(
        (0.1, 1.2, -0.01)
    )
    assert state.throw.spin == 0.0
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


def test_sliders_are_the_papers_three_and_the_spin(studio):
    """The page has four sliders; the spin's spans the wrist's speed limit less the planner's
    margin, about +-0.837 rad/s, in steps of 0.01 rad/s, and starts at 0."""
    from planning.feasibility import robot_limits
    from planning.plan import DEFAULT_OPTIONS

    assert SLIDERS == ("y0 [m]", "U0 [m/s]", "phi0 [rad]", "omega0 [rad/s]")
    assert set(SLIDERS) <= set(studio.meshcat.GetSliderNames())
    limit = (1.0 - DEFAULT_OPTIONS.margin) * robot_limits().spin_limit_rad_s
    assert studio.ranges[3] == (-limit, limit) == (-spin_slider_limit(), spin_slider_limit())
    assert 0.83 < limit < 0.8378
    with Studio(LAYOUT, guard=False) as fresh:
        assert fresh.state().throw.spin == 0.0
        assert fresh.meshcat.GetSliderValue(SLIDERS[3]) == 0.0


def test_spin_slider_drives_the_simulation(studio):
    """set_throw's spin (positional or by name) and the spin slider set through meshcat give
    the throw's spin; on the paper's ice it is carried and the path stays straight."""
    assert studio.set_throw(0.0, 0.96, 0.0, 0.3).throw.spin == 0.3
    state = studio.set_throw(0.0, 0.96, 0.0, spin=-0.3)
    assert state.throw.spin == -0.3 and state.ice == "paper"
    straight = studio.set_throw(0.0, 0.96, 0.0)
    assert straight.throw.spin == 0.0
    for name, value in zip(SLIDERS, (0.1, 1.2, -0.01, 0.6), strict=True):
        studio.meshcat.SetSliderValue(name, value)
    state = studio.poll()
    assert state.throw.spin == pytest.approx(0.6)
    expected = simulate_throw(Throw(3.3, 0.1, 1.2, -0.01), [(9.4, 0.0)])
    assert np.array_equal(state.final_xy, expected.final_xy)  # the spin changes nothing here


def test_spin_beyond_its_range_is_clamped_and_the_status_says_so(studio):
    """omega0 = 5 rad/s (or -5) is simulated at the slider's bound; the slider set through
    meshcat (which rounds to its step, 0.84) is clamped to the bound too."""
    limit = spin_slider_limit()
    state = studio.set_throw(0.0, 1.0, 0.0, 5.0)
    assert state.throw.spin == limit
    assert f"omega0 [rad/s] = 5 clamped to {limit:.6g}" in state.message
    assert studio.set_throw(0.0, 1.0, 0.0, -5.0).throw.spin == -limit
    studio.meshcat.SetSliderValue(SLIDERS[3], 5.0)
    assert studio.poll().throw.spin == limit


def test_nan_spin_is_refused(studio):
    """A NaN spin raises in set_throw, naming the slider; from the page it is refused in the
    status and the slider keeps its last value."""
    with pytest.raises(InvalidParameter, match=r"omega0 \[rad/s\] = nan"):
        studio.set_throw(0.0, 1.0, 0.0, math.nan)
    before = studio.set_throw(0.0, 1.0, 0.0, 0.2).throw
    studio.meshcat.SetSliderValue(SLIDERS[3], math.nan)
    state = studio.poll()
    assert state.throw == before
    assert "omega0 [rad/s] = nan is invalid" in state.message and "kept 0.2" in state.message
    assert studio.meshcat.GetSliderValue(SLIDERS[3]) == pytest.approx(0.2)


def test_unknown_ice_is_refused():
    """The studio's ices are those ``curlbot plan`` offers; another name is refused."""
    assert STUDIO_ICES == ("paper", "paper_curl")
    with pytest.raises(InvalidParameter, match=r"ice = 'fcv1'.*paper, paper_curl"):
        Studio(LAYOUT, ice="fcv1")


@pytest.fixture(scope="module")
def curl_studio():
    with Studio(LAYOUT, ice="paper_curl", guard=False) as s:
        yield s


def test_opposite_spins_curl_to_opposite_sides(curl_studio):
    """On the curling ice omega0 = +0.6 rad/s curls the draw to +y, -0.6 to -y, mirror images
    of each other for y0 = 0, phi0 = 0 (the layout's stone is on the centre line); the rests
    are simulate_throw's on that ice."""
    ice = get_ice("paper_curl")
    rests = {}
    for spin in (0.6, -0.6):
        state = curl_studio.set_throw(0.0, 0.96, 0.0, spin)
        assert state.ice == "paper_curl" and state.throw.spin == spin
        expected = simulate_throw(Throw(3.3, 0.0, 0.96, 0.0, spin), [(9.4, 0.0)], ice=ice)
        assert np.array_equal(state.final_xy, expected.final_xy)
        rests[spin] = state.final_xy[0]
    straight = simulate_throw(Throw(3.3, 0.0, 0.96, 0.0), [(9.4, 0.0)], ice=ice)
    assert straight.final_xy[0, 1] == 0.0
    assert rests[0.6][1] > 0.05 and rests[-0.6][1] < -0.05
    assert rests[0.6][1] == pytest.approx(-rests[-0.6][1], abs=1e-9)
    assert rests[0.6][0] == pytest.approx(rests[-0.6][0], abs=1e-9)


def test_drawn_path_is_the_simulated_curve(curl_studio):
    """The drawn paths are the simulation's exact samples (the same arrays in the state and in
    meshcat's line), from the release to the rest, and the thrown stone's one curls."""
    state = curl_studio.set_throw(0.0, 0.96, 0.0, 0.6)
    times, paths = state.path_times_s, state.paths_xy
    expected = simulate_throw(
        Throw(3.3, 0.0, 0.96, 0.0, 0.6), [(9.4, 0.0)], ice=get_ice("paper_curl")
    )
    assert times[0] == 0.0 and times[-1] == expected.rest_time_s and np.all(np.diff(times) > 0)
    assert len(times) >= 200
    assert np.allclose(paths, expected.sample(times), rtol=0.0, atol=1e-12)
    assert np.array_equal(paths[-1], expected.final_xy)
    thrown = paths[:, 0]
    chord = thrown[-1] - thrown[0]
    normal = np.array([-chord[1], chord[0]]) / np.linalg.norm(chord)
    assert np.abs((thrown - thrown[0]) @ normal).max() > 0.02  # a curve, not a straight line
    packed = getattr(curl_studio.meshcat, "_GetPackedObject", None)
    if packed is None:
        pytest.skip("this Drake cannot read a drawn object back")
    vertices = np.column_stack([thrown, np.full(len(thrown), 0.004)]).astype("<f4")
    assert vertices.tobytes() in packed("/paths/0")


def test_status_shows_the_spin_and_the_ice(curl_studio, studio):
    """The status line (a button's label) names omega0 and the ice."""
    curl_studio.set_throw(0.0, 0.96, 0.0, 0.6)
    assert any(
        "omega0 +0.60 rad/s on the paper_curl ice" in b
        for b in curl_studio.meshcat.GetButtonNames()
    )
    studio.set_throw(0.0, 0.96, 0.0, -0.25)
    assert any(
        "omega0 -0.25 rad/s on the paper ice (no curl)" in b
        for b in studio.meshcat.GetButtonNames()
    )


class Page:
    """A studio's meshcat whose page clicks the test makes (:meth:`click`)."""

    def __init__(self, meshcat) -> None:
        self._meshcat = meshcat
        self._clicks: dict[str, int] = {}

    def __getattr__(self, name):
        return getattr(self._meshcat, name)

    def click(self, button: str) -> None:
        self._clicks[button] = self._clicks.get(button, 0) + 1

    def GetButtonClicks(self, button: str) -> int:  # noqa: N802 (meshcat's name)
        return self._meshcat.GetButtonClicks(button) + self._clicks.get(button, 0)


def test_best_shot_clicked_on_the_page_moves_the_sliders_spin_included(monkeypatch):
    """The best-shot button, clicked on the page, searches on the studio's ice and moves the
    four sliders to the found throw (its spin too); the next polls keep that throw."""
    import planning.studio as studio_module
    from sim.drake.meshcat_draw import start_meshcat

    calls = []

    def best_shot(layout, **kwargs):
        calls.append(kwargs)
        return SimpleNamespace(throw=Throw(3.3, 0.05, 1.0, 0.01, 0.3), score=1, evaluated=7)

    monkeypatch.setattr(studio_module, "best_shot", best_shot)
    page = Page(start_meshcat("127.0.0.1", 0, None))
    with Studio(LAYOUT, meshcat=page, ice="paper_curl", guard=False) as s:
        page.click(BEST_BUTTON)
        state = s.poll()
        assert calls[-1]["ice"] is get_ice("paper_curl")
        assert state.throw == Throw(3.3, 0.05, 1.0, 0.01, 0.3)
        assert "best shot scores +1 (7 throws tried)" in state.message
        for name, value in zip(SLIDERS, (0.05, 1.0, 0.01, 0.3), strict=True):
            assert page.GetSliderValue(name) == pytest.approx(value)
        assert s.poll().throw == state.throw and s.poll().throw == state.throw


def test_validation_plans_the_spin_on_the_studios_ice(curl_studio, monkeypatch):
    """The default validation plans the throw with its spin and runs Drake on the studio's ice,
    the planned spin passed on; the status gives Drake's release spin."""
    import planning.plan
    import sim.drake.validate

    calls = {}

    def plan_throw(throw, **kwargs):
        calls["plan"] = (throw, kwargs)
        return SimpleNamespace(trajectory="trajectory")

    def validate(trajectory, stones, **kwargs):
        calls["validate"] = (trajectory, stones, kwargs)
        release = SimpleNamespace(yaw_rate_rad_s=0.598)
        final = np.array([[9.4, 0.2], [9.4, 0.0]])
        return SimpleNamespace(
            max_final_error_m=0.004, speed_rel_error=0.001, release_drake=release, final_drake=final
        )

    monkeypatch.setattr(planning.plan, "plan_throw", plan_throw)
    monkeypatch.setattr(sim.drake.validate, "validate", validate)
    curl_studio.set_throw(0.0, 0.96, 0.0, 0.6)
    state = curl_studio.press(VALIDATE_BUTTON)
    throw, kwargs = calls["plan"]
    assert throw.spin == 0.6 and kwargs == {"ice": "paper_curl"}
    assert calls["validate"][1] == [(9.4, 0.0)]
    assert calls["validate"][2] == {"ice": "paper_curl", "spin": 0.6}
    assert "spin +0.598 rad/s (planned +0.600)" in state.message
    assert np.array_equal(state.drake_final_xy, [[9.4, 0.2], [9.4, 0.0]])
