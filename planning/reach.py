"""How far the robot can draw: the longest straight draw that passes every necessary condition.

A draw to (l_throw + d, y) is aimed with eq 20 and checked with
:func:`planning.feasibility.check_throw`; scanning d upwards, the reach is the last distance that
passes before the first that fails, and the bound that failed says what ends the reach (the
wheel-speed limit, the traction limit over the push, or the sheet's geometry).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from planning.feasibility import RobotLimits, check_throw
from robots.errors import InfeasibleThrow, InvalidParameter
from sim.inverse import aim_draw
from sim.params import PAPER_SHEET, PAPER_STONE, Sheet, Stone

__all__ = ["DrawReach", "draw_reach"]


class DrawReach(NamedTuple):
    """The result of :func:`draw_reach`.

    Attributes:
        distance_m: Longest scanned draw past the throw line [m] that passes every condition
            (0.0 if the first one fails).
        bound: The condition that failed at the next scanned distance (an
            :class:`~robots.errors.InfeasibleThrow` bound name), or None if every distance
            passed.
    """

    distance_m: float
    bound: str | None


def draw_reach(
    limits: RobotLimits,
    distances_m: Sequence[float],
    sheet: Sheet = PAPER_SHEET,
    stone: Stone = PAPER_STONE,
    y_m: float = 0.0,
) -> DrawReach:
    """Scan straight draws to (l_throw + d, ``y_m``) for d in ``distances_m``, released at
    y0 = ``y_m``, and return the reach (see the module docstring).

    Args:
        limits: The robot's mass, handle offset, wheel-speed and traction limits.
        distances_m: Increasing, positive distances past the throw line [m].
        sheet: The sheet the draws are aimed on.
        stone: The stone thrown (its deceleration sets the release speed).
        y_m: Lateral position of the release and the target [m].

    Raises:
        InvalidParameter: if the distances are empty, not finite, not positive or not increasing.
    """
    d = np.asarray(distances_m, dtype=float)
    if d.ndim != 1 or d.size == 0 or not np.all(np.isfinite(d)):
        raise InvalidParameter("distances_m", distances_m, "a non-empty 1-D array of finite values")
    if d[0] <= 0.0 or np.any(np.diff(d) <= 0.0):
        raise InvalidParameter("distances_m", distances_m, "positive and strictly increasing")
    if not math.isfinite(y_m):
        raise InvalidParameter("y_m", y_m, "a finite number")
    reach = 0.0
    for distance in d:
        throw = aim_draw(sheet.throw_line_m + distance, y_m, y0=y_m, sheet=sheet, stone=stone)
        try:
            check_throw(throw, limits, sheet, stone)
        except InfeasibleThrow as e:
            return DrawReach(reach, e.bound)
        reach = float(distance)
    return DrawReach(reach, None)
