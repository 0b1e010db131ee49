"""The interactive studio of the paper's section IV: four sliders (y0, U0, phi0 and the spin
omega0) in a browser.

The page is Drake's meshcat, served on localhost only. Moving a slider re-simulates the throw
exactly (:func:`sim.simulate_throw`, with the throw's spin, on the studio's ice: ``"paper"``,
where a stone keeps its spin and its path stays straight, or ``"paper_curl"``, where it curls;
:data:`STUDIO_ICES`) and redraws the stones' paths (polylines through the simulation's exact
samples, so a curled glide shows as a curve), their rest positions, the end's score and the
robot's push (the base from its start-line state, eq 31, to its throw-line state, eq 30, drawn
as the footprint of the base at both ends and the path of its centre). The spin slider spans
the wrist's speed limit less the planner's margin (:func:`spin_slider_limit`). Two buttons run
the best-shot search on the studio's ice (and set the sliders to its throw, spin included) and
the Drake validation of the current throw (planned with its spin, glided on the studio's ice).

Meshcat itself listens on 127.0.0.1 at an ephemeral port and checks nothing, so the page is
served through a checking front (:class:`planning._origin_guard.OriginGuard`) at
``http://127.0.0.1:<port>/<token>/``, which forwards only requests whose ``Host`` and ``Origin``
are its own and whose path carries its secret token: other web pages (cross-site WebSockets, DNS
rebinding) cannot drive the studio. Every value read back from the page is checked too: a slider
out of its range is clamped to it, a NaN is refused (the slider returns to its last value), and
the status line says either; a :class:`CurlbotError` of a button is shown there as well.

The studio is a plain object driven by :meth:`Studio.poll`; ``curlbot studio`` polls it in a
loop, and tests drive it through :meth:`Studio.set_throw` / the meshcat slider API and read
:meth:`Studio.state` back.
"""

from __future__ import annotations

import functools
import math
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np

from planning._origin_guard import OriginGuard
from planning.best import DEFAULT_SEARCH, SearchOptions, best_shot
from planning.layouts import DEFAULT_LAYOUT
from planning.plan import PLAN_ICES
from planning.states import start_line_state, throw_line_state
from robots.errors import CurlbotError, InvalidParameter
from robots.params import BASE_OUTLINE_M, PAPER_ROBOT
from sim.drake.meshcat_draw import draw_box, draw_path, draw_sheet, draw_stone, start_meshcat
from sim.ice import get_ice
from sim.multistone import SimulationResult, simulate_throw
from sim.params import PAPER_SHEET, PAPER_STONE, Sheet, Stone
from sim.scoring import score
from sim.throw import Throw

__all__ = [
    "StudioState",
    "Studio",
    "SLIDERS",
    "STUDIO_ICES",
    "DEFAULT_LAYOUT",
    "spin_slider_limit",
    "validate_in_drake",
]

SLIDERS = ("y0 [m]", "U0 [m/s]", "phi0 [rad]", "omega0 [rad/s]")
"""Slider names: the paper's three (release y, release speed, release heading), then the
release spin."""

SLIDER_STEPS = (1e-4, 1e-4, 1e-5, 1e-2)
"""Steps of the four sliders [m, m/s, rad, rad/s]."""

SPEED_RANGE_M_S = (0.0, 2.7)
"""Range of the U0 slider [m/s] (the robot's top speed)."""

HEADING_RANGE_RAD = (-0.25, 0.25)
"""Range of the phi0 slider [rad]."""

STUDIO_ICES = PLAN_ICES
"""The ices the studio offers: those of the paper's sheet that ``curlbot plan`` plans on."""

PATH_SAMPLES = 200
"""Samples of the drawn paths, evenly spaced in time from the release to the last rest (the
impacts' times are added, so a path bends exactly where a stone is struck)."""

STATUS_MAX_CHARS = 160
"""The status line (a button's label) is cut to this many characters; the full text is
:attr:`StudioState.message`."""

BEST_BUTTON = "Best shot"
VALIDATE_BUTTON = "Validate in Drake"


OPEN_CONTROLS = b"<script>viewer.gui.open();</script>"
"""Added to meshcat's page by the studio's front: meshcat starts with its control panel (the
sliders and buttons) collapsed behind "Open Controls"; the studio shows it open."""


class StudioState(NamedTuple):
    """What the studio shows for the current throw.

    Attributes:
        throw: The throw the sliders describe.
        final_xy: (M + 1, 2) rest positions, thrown stone first [m].
        in_play: (M + 1,) flags.
        collisions: Number of stone-stone impacts.
        score: The end's score if it stopped after this throw (> 0: the thrower scores).
        base_start, base_release: (x, y, heading) of the robot base at the start line and at the
            release [m, rad], or None when the push is infeasible.
        message: Status line (errors of the robot's push, results of the buttons).
        drake_final_xy: Rest positions (M + 1, 2) [m] from the last Drake validation, if it was
            of this throw; else None.
        path_times_s: (T,) times [s] of the drawn paths' points, from the release.
        paths_xy: (T, M + 1, 2) the drawn paths' points [m]: the simulation's exact samples
            at ``path_times_s``, thrown stone first.
        ice: Name of the ice the throw was simulated on.
    """

    throw: Throw
    final_xy: np.ndarray
    in_play: np.ndarray
    collisions: int
    score: int
    base_start: tuple[float, float, float] | None
    base_release: tuple[float, float, float] | None
    message: str
    drake_final_xy: np.ndarray | None = None
    path_times_s: np.ndarray | None = None
    paths_xy: np.ndarray | None = None
    ice: str = "paper"


@functools.lru_cache(maxsize=1)
def spin_slider_limit() -> float:
    """The omega0 slider's bound [rad/s]: the wrist's speed limit
    (:func:`planning.feasibility.robot_limits`) less the planner's relative margin
    (``planning.plan.DEFAULT_OPTIONS.margin``), the largest |omega0| the planner accepts."""
    from planning.feasibility import robot_limits
    from planning.plan import DEFAULT_OPTIONS

    return (1.0 - DEFAULT_OPTIONS.margin) * robot_limits().spin_limit_rad_s


def _studio_ice(ice: str) -> str:
    """``ice`` if the studio offers it (:data:`STUDIO_ICES`)."""
    if not isinstance(ice, str) or ice not in STUDIO_ICES:
        raise InvalidParameter("ice", ice, "one of " + ", ".join(STUDIO_ICES))
    return ice


def validate_in_drake(
    throw: Throw, layout: Sequence[tuple[float, float, str]], *, ice: str = "paper"
):
    """Plan ``throw`` (its spin given by the wrist) and execute it in Drake among ``layout``'s
    stones, the free stones gliding on the ice named ``ice``.

    Returns:
        (summary, rest positions (M + 1, 2) [m] in Drake, thrown stone first).
    """
    from planning.plan import plan_throw
    from sim.drake.validate import validate

    plan = plan_throw(throw, ice=ice)
    report = validate(
        plan.trajectory, [(x, y) for x, y, _ in layout], ice=ice, spin=float(throw.spin)
    )
    summary = (
        f"Drake: rest within {1000 * report.max_final_error_m:.1f} mm of the model, "
        f"speed error {100 * report.speed_rel_error:+.3f} %, "
        f"spin {report.release_drake.yaw_rate_rad_s:+.3f} rad/s (planned {throw.spin:+.3f})"
    )
    return summary, report.final_drake


class Studio:
    """The four-slider studio on a Drake meshcat served on localhost.

    Args:
        layout: Resting stones (x [m], y [m], team ``own``/``opp``).
        meshcat: An existing ``pydrake.geometry.Meshcat``; by default one is started on
            127.0.0.1 at an ephemeral port.
        validate: Called with the current throw and the layout when the validation button is
            pressed; returns (one-line summary, rest positions (M + 1, 2) [m] or None). Default:
            :func:`validate_in_drake` on the studio's ice (plan the throw, spin included,
            execute it in Drake).
        sheet, stone: Sheet and stone parameters.
        ice: The ice the stones glide on, one of :data:`STUDIO_ICES` (``"paper"``: straight
            paths, the spin carried; ``"paper_curl"``: a spinning stone curls).
        guard: Serve the page through an :class:`~planning._origin_guard.OriginGuard` (default);
            False: :attr:`url` is meshcat's own, unchecked address.

    Attributes:
        meshcat: The meshcat the page shows.
        ranges: ((low, high) of each slider, in the order of :data:`SLIDERS`).
        ice: The ice's name.

    Raises:
        InvalidParameter: ``ice`` is not one of :data:`STUDIO_ICES`.

    Call :meth:`close` (or use the studio as a context manager) to stop the front.
    """

    def __init__(
        self,
        layout: Sequence[tuple[float, float, str]] = DEFAULT_LAYOUT,
        *,
        meshcat=None,
        validate: Callable[[Throw, Sequence[tuple[float, float, str]]], tuple] | None = None,
        search_options: SearchOptions = DEFAULT_SEARCH,
        sheet: Sheet = PAPER_SHEET,
        stone: Stone = PAPER_STONE,
        guard: bool = True,
        ice: str = "paper",
    ) -> None:
        self.ice = _studio_ice(ice)
        # The front starts first so that meshcat reports (and logs) the front's address.
        self._guard = OriginGuard(None, page_script=OPEN_CONTROLS) if guard else None
        try:
            if meshcat is None:
                url = None if self._guard is None else self._guard.url
                meshcat = start_meshcat("127.0.0.1", 0, url)
            if self._guard is not None:
                self._guard.upstream_port = meshcat.port()
            self._setup(layout, meshcat, validate, search_options, sheet, stone)
        except BaseException:
            self.close()
            raise

    def _setup(self, layout, meshcat, validate, search_options, sheet, stone) -> None:
        self.meshcat = meshcat
        self.layout = tuple((float(x), float(y), str(t)) for x, y, t in layout)
        self.sheet, self.stone = sheet, stone
        self._ice_model = get_ice(self.ice)
        self._validate = validate or functools.partial(validate_in_drake, ice=self.ice)
        self._drake: tuple[Throw, np.ndarray] | None = None
        self._search_options = search_options
        self._xy = np.array([(x, y) for x, y, _ in self.layout]).reshape(-1, 2)
        self._teams = ["own"] + [t for _, _, t in self.layout]
        self._clicks = {BEST_BUTTON: 0, VALIDATE_BUTTON: 0}
        self._message = ""
        self._pending: list[str] = []
        self._last: tuple[float, ...] | None = None
        self._exact: tuple[tuple[float, ...], tuple[float, ...]] | None = None
        self._status_button: str | None = None
        self._state: StudioState | None = None
        draw_sheet(meshcat, sheet)
        y_max = sheet.half_width_m - 1.5 * stone.radius_m
        spin_max = spin_slider_limit()
        self.ranges = (
            (-y_max, y_max),
            SPEED_RANGE_M_S,
            HEADING_RANGE_RAD,
            (-spin_max, spin_max),
        )
        start = Throw(sheet.throw_line_m, 0.0, 0.96, 0.0, 0.0)
        self._good: tuple[float, ...] = (start.y0, start.speed, start.heading, start.spin)
        for name, (low, high), step, value in zip(
            SLIDERS, self.ranges, SLIDER_STEPS, self._good, strict=True
        ):
            meshcat.AddSlider(name, low, high, step, value)
        meshcat.AddButton(BEST_BUTTON)
        meshcat.AddButton(VALIDATE_BUTTON)
        meshcat.SetCameraPose(
            [0.45 * sheet.length_m, -0.55 * sheet.length_m, 0.5 * sheet.length_m],
            [0.6 * sheet.length_m, 0.0, 0.0],
        )
        self.poll()

    @property
    def url(self) -> str:
        """Address of the studio page: the checking front's, with its token (localhost)."""
        if self._guard is not None:
            return self._guard.url
        return self.meshcat.web_url()

    def close(self) -> None:
        """Stop the checking front (meshcat itself stops when it is garbage-collected)."""
        if self._guard is not None:
            self._guard.close()

    def __enter__(self) -> Studio:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def set_throw(self, y0: float, speed: float, heading: float, spin: float = 0.0) -> StudioState:
        """Move the four sliders to (y0 [m], U0 [m/s], phi0 [rad], omega0 [rad/s]) and update
        the scene.

        Sliders round to their step (1e-4 m, 1e-4 m/s, 1e-5 rad, 0.01 rad/s); the exact values
        are kept for the simulation until a slider is moved again. A value out of its slider's
        range is clamped to it, and the status says so.

        Raises:
            InvalidParameter: A value is NaN or not a number.
        """
        self._move_sliders((y0, speed, heading, spin))
        return self.poll()

    def _move_sliders(self, values: Sequence[float]) -> tuple[float, ...]:
        """Check ``values`` (one per slider; NaN or not a number: ``InvalidParameter``), clamp
        each to its slider's range (noted for the status), move the sliders there and keep the
        exact values for the simulation; returns them."""
        exact = []
        for name, value, (low, high) in zip(SLIDERS, values, self.ranges, strict=True):
            try:
                x = float(value)
            except (TypeError, ValueError) as e:
                raise InvalidParameter(name, value, "a number") from e
            if math.isnan(x):
                raise InvalidParameter(name, value, "a number")
            exact.append(self._clamp(name, x, low, high, tolerance=0.0))
        for name, value in zip(SLIDERS, exact, strict=True):
            self.meshcat.SetSliderValue(name, value)
        self._exact = (self._slider_values(), tuple(exact))
        return tuple(exact)

    def _slider_values(self) -> tuple[float, ...]:
        return tuple(self.meshcat.GetSliderValue(name) for name in SLIDERS)

    def _clamp(self, name: str, value: float, low: float, high: float, tolerance: float) -> float:
        """``value`` clamped to [low, high]; a note for the status if it was off by more than
        ``tolerance`` (meshcat's rounding to the step may leave a slider just outside)."""
        clamped = min(max(value, low), high)
        if abs(value - clamped) > tolerance:
            self._pending.append(f"{name} = {value:.6g} clamped to {clamped:.6g}")
        return clamped

    def _checked_slider_values(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(raw values read back, checked values): every value the page sent, clamped to its
        slider's range; a NaN is refused and the slider returns to its last good value."""
        raw = self._slider_values()
        checked, reset = [], False
        for name, value, good, (low, high), step in zip(
            SLIDERS, raw, self._good, self.ranges, SLIDER_STEPS, strict=True
        ):
            if math.isnan(value):
                error = InvalidParameter(name, value, f"a number in [{low:.6g}, {high:.6g}]")
                self._pending.append(f"{error}; kept {good:.6g}")
                self.meshcat.SetSliderValue(name, good)
                checked.append(good)
                reset = True
                continue
            x = self._clamp(name, value, low, high, tolerance=step)
            if abs(x - value) > step:
                self.meshcat.SetSliderValue(name, x)
                reset = True
            checked.append(x)
        if reset:
            raw = self._slider_values()
        return raw, tuple(checked)

    def state(self) -> StudioState:
        """The state shown for the current slider values."""
        assert self._state is not None
        return self._state

    def poll(self) -> StudioState:
        """Read the sliders and buttons; re-simulate and redraw if anything changed.

        Values from the page are checked first (see :meth:`_checked_slider_values`); a
        :class:`CurlbotError` of a button or of the simulation is shown in the status line.
        """
        raw, values = self._checked_slider_values()
        if self._exact is not None and raw == self._exact[0]:
            values = self._exact[1]
        for button in (BEST_BUTTON, VALIDATE_BUTTON):
            clicks = self.meshcat.GetButtonClicks(button)
            if clicks > self._clicks[button]:
                self._clicks[button] = clicks
                pressed = self._press(button, values)
                if pressed != values:  # the best shot: the page's sliders move to its throw
                    values = self._move_sliders(pressed)
        self._good = values
        if values != self._last or self._pending:
            self._last = values
            try:
                self._state = self._update(Throw(self.sheet.throw_line_m, *values))
            except CurlbotError as e:
                if self._state is None:
                    raise
                self._message = " | ".join([*self._pending, f"simulation: {e}"])
                self._pending.clear()
                self._state = self._state._replace(message=self._message)
            self._show_status(self._state)
        return self.state()

    def _show_status(self, state: StudioState) -> None:
        """Meshcat has no text widget: the status is shown as the label of an inert button."""
        label = (
            f"score {state.score:+d} | {state.collisions} collision(s) | "
            f"omega0 {state.throw.spin:+.2f} rad/s on the {state.ice} ice"
            + (" (no curl)" if state.ice == "paper" else "")
        )
        if state.message:
            label += f" | {state.message}"
        label = label[:STATUS_MAX_CHARS]
        if label == self._status_button:
            return
        if self._status_button is not None:
            self.meshcat.DeleteButton(self._status_button)
        self.meshcat.AddButton(label)
        self._status_button = label

    def press(self, button: str) -> StudioState:
        """Act as if ``button`` (``"Best shot"`` or ``"Validate in Drake"``) was pressed."""
        if button not in self._clicks:
            raise CurlbotError(f"no button {button!r}: expected one of {sorted(self._clicks)}")
        values = self._press(button, self._current())
        self._last = None
        self.set_throw(*values)
        return self.state()

    def _current(self) -> tuple[float, ...]:
        t = self.state().throw
        return (t.y0, t.speed, t.heading, t.spin)

    def run(self, period_s: float = 0.05, duration_s: float | None = None) -> None:
        """Poll every ``period_s`` [s] until interrupted (or for ``duration_s`` [s]).

        An unexpected exception of a poll is a bug: its traceback goes to stderr and its one-line
        summary to the page's status, and the studio keeps serving.
        """
        end = math.inf if duration_s is None else time.monotonic() + duration_s
        while time.monotonic() < end:
            try:
                self.poll()
            except Exception as e:  # keep serving; the bug is reported, not swallowed
                traceback.print_exc(file=sys.stderr)
                sys.stderr.flush()
                self._pending.clear()
                self._message = f"internal error {type(e).__name__}: {e} (traceback on stderr)"
                if self._state is not None:
                    self._state = self._state._replace(message=self._message)
                    self._show_status(self._state)
            time.sleep(period_s)

    def _press(self, button: str, values: tuple[float, ...]) -> tuple[float, ...]:
        throw = Throw(self.sheet.throw_line_m, *values)
        try:
            if button == BEST_BUTTON:
                best = best_shot(  # among the throws the planner accepts
                    self.layout,
                    options=self._search_options,
                    robot="planner",
                    sheet=self.sheet,
                    stone=self.stone,
                    ice=self._ice_model,
                )
                self._pending.append(
                    f"best shot scores {best.score:+d} ({best.evaluated} throws tried)"
                )
                t = best.throw
                return (t.y0, t.speed, t.heading, t.spin)
            message, final = self._validate(throw, self.layout)
            self._pending.append(str(message))
            if final is not None:
                self._drake = (throw, np.asarray(final, dtype=float))
        except CurlbotError as e:
            self._pending.append(f"{button}: {e}")
        return values

    def _draw_paths(self, result: SimulationResult) -> tuple[np.ndarray, np.ndarray]:
        """Draw every stone's rest and its path through the simulation's exact samples (evenly
        spaced in time, and at every impact); returns (times (T,) [s], points (T, M + 1, 2))."""
        rest = float(result.rest_time_s)
        times = np.linspace(0.0, rest, PATH_SAMPLES)
        events = np.asarray(result.event_times_s, dtype=float)
        times = np.unique(np.concatenate([times, events[(events > 0.0) & (events < rest)]]))
        samples = result.sample(times)
        for i, team in enumerate(self._teams):
            draw_stone(self.meshcat, f"/stones/{i}", result.final_xy[i], team, self.stone)
            draw_path(
                self.meshcat,
                f"/paths/{i}",
                samples[:, i],
                (0.7, 0.1, 0.1, 1) if i == 0 else (0.6, 0.5, 0.0, 1),
            )
        return times, samples

    def _update(self, throw: Throw) -> StudioState:
        result = simulate_throw(throw, self._xy, self.sheet, self.stone, ice=self._ice_model)
        end = score(result.final_xy, result.in_play, self._teams, self.sheet, self.stone)
        times, samples = self._draw_paths(result)
        base_start = base_release = None
        # A button's result (or a note on the sliders) is shown until the throw changes.
        self._message = " | ".join(self._pending)
        self._pending.clear()
        message = self._message
        try:
            s = start_line_state(
                throw, PAPER_ROBOT.handle_distance_m, self.sheet, self.stone.radius_m
            )
            r = throw_line_state(throw, PAPER_ROBOT.handle_distance_m)
            base_start, base_release = (s.x, s.y, s.heading), (r.x, r.y, r.heading)
            length, width, height = BASE_OUTLINE_M
            for name, (x, y, yaw) in (("start", base_start), ("release", base_release)):
                draw_box(
                    self.meshcat,
                    f"/robot/base_{name}",
                    (x, y, height / 2),
                    BASE_OUTLINE_M,
                    (0.25, 0.25, 0.3, 0.35 if name == "start" else 0.8),
                    yaw,
                )
            draw_path(
                self.meshcat,
                "/robot/push",
                np.array([base_start[:2], base_release[:2]]),
                (0.2, 0.2, 0.9, 1),
                z=0.006,
                width=3.0,
            )
            self.meshcat.SetProperty("/robot", "visible", True)
        except CurlbotError as e:
            self.meshcat.SetProperty("/robot", "visible", False)
            message = f"robot: {e}"
        drake = None
        if self._drake is not None and self._drake[0] == throw:
            drake = self._drake[1]
            for i, xy in enumerate(drake):  # Drake's rest points as green posts
                draw_box(
                    self.meshcat,
                    f"/drake/{i}",
                    (xy[0], xy[1], 0.2),
                    (0.03, 0.03, 0.4),
                    (0.1, 0.6, 0.1, 0.9),
                )
        if self.meshcat.HasPath("/drake"):
            self.meshcat.SetProperty("/drake", "visible", drake is not None)
        return StudioState(
            throw,
            result.final_xy,
            result.in_play,
            len(result.events),
            end.signed,
            base_start,
            base_release,
            message,
            drake,
            times,
            samples,
            self.ice,
        )
