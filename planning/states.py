"""Robot states at the throw line (eq 30) and at the start line (eq 31), paper section III.

The robot pushes the stone with the handle a constant horizontal distance ``l_b-h`` ahead of the
base centre along the base heading. At the release the stone is at (x0, y0) moving at U0 along
phi0, the base drives straight along phi0 (no yaw rate), so the base is at the same speed and
heading, ``l_b-h`` behind the stone (eq 30):

    x_b2 = x0 - l_bh cos(phi0),   y_b2 = y0 - l_bh sin(phi0),   phi_b2 = phi0,   V_b2 = U0.

Start line (eq 31, derived). The base moves along one straight line of heading phi0 from the
start state to the throw state, carrying the stone with it, so the stone also moves along that
line. It starts on the start line, x = l_start. Going back from (x0, y0) along the heading until
x = l_start takes a push length

    d = (x0 - l_start) / cos(phi0)

(positive only if cos(phi0) > 0: the stone must move towards +x) and puts the stone at

    x_s1 = l_start,   y_s1 = y0 - d sin(phi0) = y0 - (x0 - l_start) tan(phi0).

The base is again ``l_b-h`` behind the stone along phi0, at rest:

    x_b1 = l_start - l_bh cos(phi0),   y_b1 = y_s1 - l_bh sin(phi0),   phi_b1 = phi0,   V_b1 = 0.

With x0 = l_throw this is eq 31 as printed (x_b1 = x0 - (l_throw - l_start) - l_bh cos phi0,
y_b1 = y0 - (l_throw - l_start) tan phi0 - l_bh sin phi0); for another release x the printed
form would put the stone off the start line, so the general form above is used. The offset is
computed as d sin(phi0) with d from cos(phi0), never from tan, and headings whose start point
leaves the sheet raise :class:`~robots.errors.InfeasibleThrow`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from planning._checks import require_throw
from robots._validate import positive
from robots.errors import InfeasibleThrow
from sim.params import PAPER_SHEET, PAPER_STONE, Sheet
from sim.throw import Throw

__all__ = ["LineState", "throw_line_state", "start_line_state", "stone_start_xy", "push_length_m"]


@dataclass(frozen=True)
class LineState:
    """Planar state of the robot base (or the stone) in the sheet frame S.

    Attributes:
        x: Position x in [m].
        y: Position y in [m].
        heading: Heading in [rad], from +x, counter-clockwise.
        speed: Forward speed along the heading in [m/s].
    """

    x: float
    y: float
    heading: float
    speed: float

    def as_dict(self) -> dict[str, float]:
        """The state as a dict with keys ``x``, ``y``, ``heading``, ``speed`` (CLI format)."""
        return {"x": self.x, "y": self.y, "heading": self.heading, "speed": self.speed}


def throw_line_state(throw: Throw, handle_distance_m: float) -> LineState:
    """The base state at the release (eq 30).

    Args:
        throw: The stone's release state.
        handle_distance_m: Horizontal distance l_b-h from the base centre to the stone centre
            in [m].
    """
    throw = require_throw(throw)
    l_bh = positive("handle_distance_m", handle_distance_m)
    phi = throw.heading
    return LineState(
        throw.x0 - l_bh * math.cos(phi), throw.y0 - l_bh * math.sin(phi), phi, throw.speed
    )


def push_length_m(throw: Throw, sheet: Sheet = PAPER_SHEET) -> float:
    """Distance d in [m] the stone travels from the start line to the release, along phi0.

    Raises:
        InfeasibleThrow: ``"heading"`` if the stone would not move towards +x (|phi0| >= pi/2);
            ``"release_beyond_start_line"`` if x0 is not beyond the start line.
    """
    throw = require_throw(throw)
    cos_phi = math.cos(throw.heading)
    if cos_phi <= 0.0:
        raise InfeasibleThrow(
            "heading", abs(throw.heading), 0.5 * math.pi, "the push must move the stone towards +x"
        )
    dx = throw.x0 - sheet.start_line_m
    if dx <= 0.0:
        raise InfeasibleThrow(
            "release_beyond_start_line",
            throw.x0,
            sheet.start_line_m,
            "x0 must exceed the start line",
        )
    return dx / cos_phi


def stone_start_xy(
    throw: Throw, sheet: Sheet = PAPER_SHEET, stone_radius_m: float = PAPER_STONE.radius_m
) -> tuple[float, float]:
    """The stone centre (x, y) in [m] on the start line, where the push begins.

    Raises:
        InfeasibleThrow: as :func:`push_length_m`, and ``"start_point_on_sheet"`` if the stone
            (radius ``stone_radius_m``) would not lie wholly on the sheet there.
    """
    throw = require_throw(throw)
    d = push_length_m(throw, sheet)
    y = throw.y0 - d * math.sin(throw.heading)
    y_max = sheet.half_width_m - stone_radius_m
    if abs(y) > y_max:
        raise InfeasibleThrow(
            "start_point_on_sheet",
            abs(y),
            y_max,
            f"|y| of the stone on the start line, heading {throw.heading:.6g} rad",
        )
    return sheet.start_line_m, y


def start_line_state(
    throw: Throw,
    handle_distance_m: float,
    sheet: Sheet = PAPER_SHEET,
    stone_radius_m: float | None = PAPER_STONE.radius_m,
) -> LineState:
    """The base state, at rest, when the stone is on the start line (eq 31, derived above).

    Args:
        throw: The stone's release state.
        handle_distance_m: l_b-h in [m].
        sheet: The sheet (start line l_start, width).
        stone_radius_m: Stone radius in [m], for the on-sheet check; None for no check (the
            origin of a curved push's line frame, wherever it lies).

    Raises:
        InfeasibleThrow: see :func:`stone_start_xy` (with a radius).
    """
    throw = require_throw(throw)
    l_bh = positive("handle_distance_m", handle_distance_m)
    if stone_radius_m is None:
        xs = sheet.start_line_m
        ys = throw.y0 - push_length_m(throw, sheet) * math.sin(throw.heading)
    else:
        xs, ys = stone_start_xy(throw, sheet, stone_radius_m)
    phi = throw.heading
    return LineState(xs - l_bh * math.cos(phi), ys - l_bh * math.sin(phi), phi, 0.0)
