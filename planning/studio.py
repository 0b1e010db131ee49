"""The interactive studio of the paper's section IV: three sliders (y0, U0, phi0) in a browser.

The page is Drake's meshcat, served on localhost only. Moving a slider re-simulates the throw
exactly (:func:`sim.simulate_throw`) and redraws the stones' paths, their rest positions, the
end's score and the robot's push (the base from its start-line state, eq 31, to its throw-line
state, eq 30, drawn as the footprint of the base at both ends and the path of its centre). Two
buttons run the best-shot search (and set the sliders to its throw) and the Drake validation of
the current throw.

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
from planning.states import start_line_state, throw_line_state
from robots.errors import CurlbotError, InvalidParameter
from robots.params import BASE_OUTLINE_M, PAPER_ROBOT
from sim.drake.meshcat_draw import draw_box, draw_path, draw_sheet, draw_stone, start_meshcat
from sim.multistone import simulate_throw
from sim.params import PAPER_SHEET, PAPER_STONE, Sheet, Stone
from sim.scoring import score
from sim.throw import Throw

__all__ = ["StudioState", "Studio", "SLIDERS", "DEFAULT_LAYOUT", "validate_in_drake"]

SLIDERS = ("y0 [m]", "U0 [m/s]", "phi0 [rad]")
"""Slider names, in the order of the paper: release y, release speed, release heading."""

SLIDER_STEPS = (1e-4, 1e-4, 1e-5)
"""Steps of the three sliders [m, m/s, rad]."""

SPEED_RANGE_M_S = (0.0, 2.7)
"""Range of the U0 slider [m/s] (the robot's top speed)."""

HEADING_RANGE_RAD = (-0.25, 0.25)
"""Range of the phi0 slider [rad]."""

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


def validate_in_drake(throw: Throw, layout: Sequence[tuple[float, float, str]]):
    """Plan ``throw`` and execute it in Drake among ``layout``'s stones.

    Returns:
        (summary, rest positions (M + 1, 2) [m] in Drake, thrown stone first).
    """
    from planning.plan import plan_throw
    from sim.drake.validate import validate

    plan = plan_throw(throw)
    report = validate(plan.trajectory, [(x, y) for x, y, _ in layout])
    summary = (
        f"Drake: rest within {1000 * report.max_final_error_m:.1f} mm of the model, "
        f"speed error {100 * report.speed_rel_error:+.3f} %"
    )
    return summary, report.final_drake


class Studio:
    """The three-slider studio on a Drake meshcat served on localhost.

    Args:
        layout: Resting stones (x [m], y [m], team ``own``/``opp``).
        meshcat: An existing ``pydrake.geometry.Meshcat``; by default one is started on
            127.0.0.1 at an ephemeral port.
        validate: Called with the current throw and the layout when the validation button is
            pressed; returns (one-line summary, rest positions (M + 1, 2) [m] or None). Default:
            :func:`validate_in_drake` (plan the throw, execute it in Drake).
        sheet, stone: Sheet and stone parameters.
        guard: Serve the page through an :class:`~planning._origin_guard.OriginGuard` (default);
            False: :attr:`url` is meshcat's own, unchecked address.

    Attributes:
        meshcat: The meshcat the page shows.
        ranges: ((low, high) of each slider, in the order of :data:`SLIDERS`).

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
    ) -> None:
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
        self._validate = validate or validate_in_drake
        self._drake: tuple[Throw, np.ndarray] | None = None
        self._search_options = search_options
        self._xy = np.array([(x, y) for x, y, _ in self.layout]).reshape(-1, 2)
        self._teams = ["own"] + [t for _, _, t in self.layout]
        self._clicks = {BEST_BUTTON: 0, VALIDATE_BUTTON: 0}
        self._message = ""
        self._pending: list[str] = []
        self._last: tuple[float, float, float] | None = None
        self._exact: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None
        self._status_button: str | None = None
        self._state: StudioState | None = None
        draw_sheet(meshcat, sheet)
        y_max = sheet.half_width_m - 1.5 * stone.radius_m
        self.ranges = ((-y_max, y_max), SPEED_RANGE_M_S, HEADING_RANGE_RAD)
        start = Throw(sheet.throw_line_m, 0.0, 0.96, 0.0)
        self._good = (start.y0, start.speed, start.heading)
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

    def set_throw(self, y0: float, speed: float, heading: float) -> StudioState:
        """Move the three sliders to (y0 [m], U0 [m/s], phi0 [rad]) and update the scene.

        Sliders round to their step (1e-4 m, 1e-4 m/s, 1e-5 rad); the exact values are kept
        for the simulation until a slider is moved again. A value out of its slider's range is
        clamped to it, and the status says so.

        Raises:
            InvalidParameter: A value is NaN or not a number.
        """
        exact = []
        for name, value, (low, high) in zip(
            SLIDERS, (y0, speed, heading), self.ranges, strict=True
        ):
            try:
                x = float(value)
            except (TypeError, ValueError) as e:
                raise InvalidParameter(name, value, "a number") from e
            if math.isnan(x):
                raise InvalidParameter(name, value, "a number")
            exact.append(self._clamp(name, x, low, high, tolerance=0.0))
        for name, value in zip(SLIDERS, exact, strict=True):
            self.meshcat.SetSliderValue(name, value)
        y0_exact, speed_exact, heading_exact = exact
        self._exact = (self._slider_values(), (y0_exact, speed_exact, heading_exact))
        return self.poll()

    def _slider_values(self) -> tuple[float, float, float]:
        return tuple(self.meshcat.GetSliderValue(name) for name in SLIDERS)

    def _clamp(self, name: str, value: float, low: float, high: float, tolerance: float) -> float:
        """``value`` clamped to [low, high]; a note for the status if it was off by more than
        ``tolerance`` (meshcat's rounding to the step may leave a slider just outside)."""
        clamped = min(max(value, low), high)
        if abs(value - clamped) > tolerance:
            self._pending.append(f"{name} = {value:.6g} clamped to {clamped:.6g}")
        return clamped

    def _checked_slider_values(self) -> tuple[tuple[float, ...], tuple[float, float, float]]:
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
        y0, speed, heading = checked
        return raw, (y0, speed, heading)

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
                values = self._press(button, values)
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
        label = f"score {state.score:+d} | {state.collisions} collision(s)"
        if state.message:
            label += f" | {state.message}"
        label = label[:120]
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

    def _current(self) -> tuple[float, float, float]:
        t = self.state().throw
        return (t.y0, t.speed, t.heading)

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

    def _press(self, button: str, values: tuple[float, float, float]) -> tuple[float, float, float]:
        throw = Throw(self.sheet.throw_line_m, *values)
        try:
            if button == BEST_BUTTON:
                best = best_shot(
                    self.layout, options=self._search_options, sheet=self.sheet, stone=self.stone
                )
                self._pending.append(
                    f"best shot scores {best.score:+d} ({best.evaluated} throws tried)"
                )
                return (best.throw.y0, best.throw.speed, best.throw.heading)
            message, final = self._validate(throw, self.layout)
            self._pending.append(str(message))
            if final is not None:
                self._drake = (throw, np.asarray(final, dtype=float))
        except CurlbotError as e:
            self._pending.append(f"{button}: {e}")
        return values

    def _update(self, throw: Throw) -> StudioState:
        result = simulate_throw(throw, self._xy, self.sheet, self.stone)
        end = score(result.final_xy, result.in_play, self._teams, self.sheet, self.stone)
        times = np.linspace(0.0, float(result.rest_time_s), 200)
        samples = result.sample(times)
        for i, team in enumerate(self._teams):
            draw_stone(self.meshcat, f"/stones/{i}", result.final_xy[i], team, self.stone)
            draw_path(
                self.meshcat,
                f"/paths/{i}",
                samples[:, i],
                (0.7, 0.1, 0.1, 1) if i == 0 else (0.6, 0.5, 0.0, 1),
            )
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
        )
