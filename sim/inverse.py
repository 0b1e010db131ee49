"""The paper's inverse stone model (section II.C): aim a draw (eq 20) or a hit (eq 21-29).

Both return a :class:`~sim.throw.Throw` released on the throw line (or at a given x0). Targets
are validated against the sheet: a goal where the stone would be out of play raises
:class:`~robots.errors.InvalidParameter`; a geometry with no solution, or whose paths are blocked
by other stones, raises :class:`~robots.errors.UnreachableTarget` with a ``reason``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal, NamedTuple

import numpy as np

from robots._validate import positive
from robots.errors import InvalidParameter, UnreachableTarget
from sim.batch import as_points, position_bounds
from sim.params import (
    MAX_SPEED_M_S,
    PAPER_SHEET,
    PAPER_STONE,
    Sheet,
    Stone,
    real,
    require_sheet,
    require_stone,
)
from sim.throw import Throw

__all__ = ["HitSolution", "aim_draw", "aim_hit", "check_in_play"]

Solution = Literal["auto", "paper", "other"]


class HitSolution(NamedTuple):
    """A throw that makes a hit, with the geometry of the impact.

    Attributes:
        throw: The release state.
        contact: (x_1, y_1), the thrown stone's centre at impact [m].
        thrown_speed_after: V_1, the thrown stone's speed after impact [m/s] (eq 26).
        struck_speed_after: V_2, the struck stone's speed after impact [m/s] (eq 26).
        branch: Which geometric solution was taken: ``"paper"`` (the struck stone is hit on its
            left, as eq 28 assumes) or ``"other"`` (hit on its right, the mirror image).
        alternative: The other geometric solution's throw, if it is feasible, else None.
    """

    throw: Throw
    contact: tuple[float, float]
    thrown_speed_after: float
    struck_speed_after: float
    branch: str
    alternative: Throw | None


def check_in_play(name: str, x: float, y: float, sheet: Sheet, stone: Stone) -> None:
    """Raise :class:`InvalidParameter` unless a stone centred at (x, y) [m] is in play.

    In play is the simulator's rule (:func:`sim.batch.position_bounds`): clear of both side
    lines (|y| + r < w/2), not wholly beyond the back line (x - r <= back line) and not wholly
    behind the bottom line (x + r >= 0).
    """
    require_sheet(sheet)
    require_stone(stone)
    x = real(f"{name} x", x)
    y = real(f"{name} y", y)
    x_min, x_max, y_max = position_bounds(sheet, stone)
    if not abs(y) < y_max:
        raise InvalidParameter(
            f"{name} y", y, f"|y| < {y_max:g} m (on the sheet, clear of the side lines)"
        )
    if not x_min <= x <= x_max:
        raise InvalidParameter(
            f"{name} x",
            x,
            f"in [{x_min:g}, {x_max:g}] m (in play: neither wholly behind the bottom line nor "
            "wholly beyond the back line)",
        )


def _pair(name: str, value: object) -> tuple[float, float]:
    """``value`` as an (x, y) pair of finite reals, or InvalidParameter."""
    if isinstance(value, str | bytes) or not isinstance(value, Sequence | np.ndarray):
        raise InvalidParameter(name, value, "a pair (x, y) [m]")
    if len(value) != 2:
        raise InvalidParameter(name, value, f"a pair (x, y) [m], not {len(value)} numbers")
    return real(f"{name} x", value[0]), real(f"{name} y", value[1])


def aim_draw(
    x_goal: float,
    y_goal: float,
    y0: float = 0.0,
    *,
    x0: float | None = None,
    sheet: Sheet = PAPER_SHEET,
    stone: Stone = PAPER_STONE,
) -> Throw:
    """Throw that comes to rest at (x_goal, y_goal) without collision (eq 20).

    phi_0 = atan2(y_goal - y_0, x_goal - x_0) (eq 20 uses arctan, which holds for x_goal > x_0)
    and U_0 = sqrt(2 a L) with L the distance from release to goal.

    Args:
        x_goal: Rest x of the stone in [m]; must be in play.
        y_goal: Rest y of the stone in [m]; must be in play.
        y0: Release y in [m].
        x0: Release x in [m]; defaults to the throw line.
        sheet: Sheet parameters.
        stone: Stone parameters.
    """
    require_sheet(sheet)
    require_stone(stone)
    x0 = sheet.throw_line_m if x0 is None else real("x0", x0)
    check_in_play("target", x_goal, y_goal, sheet, stone)
    check_in_play("release", x0, y0, sheet, stone)
    dx, dy = x_goal - x0, y_goal - y0
    if dx <= 0.0:
        raise InvalidParameter(
            "target x", x_goal, f"> release x = {x0:g} m (the stone is thrown towards the house)"
        )
    distance = math.hypot(dx, dy)
    return Throw(x0, y0, math.sqrt(2.0 * stone.deceleration_m_s2 * distance), math.atan2(dy, dx))


def _segment_clearance(p, q, centres: np.ndarray) -> np.ndarray:
    """Distance [m] from each of ``centres`` (K, 2) to the segment p-q."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    d = q - p
    denom = float(d @ d)
    t = np.zeros(len(centres)) if denom == 0.0 else np.clip((centres - p) @ d / denom, 0.0, 1.0)
    return np.linalg.norm(centres - (p + t[:, None] * d), axis=1)


def aim_hit(
    struck_xy: Sequence[float],
    thrown_goal_xy: Sequence[float],
    struck_travel: float,
    *,
    x0: float | None = None,
    others_xy: Sequence[Sequence[float]] = (),
    solution: Solution = "auto",
    sheet: Sheet = PAPER_SHEET,
    stone: Stone = PAPER_STONE,
) -> HitSolution:
    """Throw that strikes the stone at ``struck_xy`` so that the thrown stone comes to rest at
    ``thrown_goal_xy`` and the struck stone travels ``struck_travel`` (eq 21-29).

    Geometry (e = 1, equal masses): after the impact the struck stone moves along the line of
    centres n (from the contact point p_1 to p_2) and the thrown stone perpendicular to it
    (eq 17), so the goal g of the thrown stone satisfies (g - p_1) . n = 0 with |p_2 - p_1| = 2r
    (eq 21). With c = g - p_2 this is c . n = -2r, so n = -(2r/|c|) c_hat +- sqrt(1 - 4r^2/|c|^2)
    c_perp: two solutions, mirror images about the line p_2-g, in which the struck stone is hit on
    its left or on its right. The paper squares eq 21 into a quadratic in K = y_2 - y_1 (eq 22-25)
    and takes one root with x_1 < x_2 (eq 23-24); eq 28's sign then assumes a hit on the left,
    the branch called ``"paper"`` here. Eq 26 gives V_1 = sqrt(2a |g - p_1|) and V_2 = sqrt(2a D);
    the velocity before impact is V_1 t + V_2 n (t the unit vector towards g), whose direction is
    phi_0 (eq 28-29 write it as phi_2 - arctan(V_1/V_2)), and the release point is where the line
    through p_1 along -u meets x = x_0, so y_0 follows from the geometry. U_0 is eq 27.

    Which solution: a solution is feasible if the thrown stone comes from the release line
    (u_x > 0, release behind the contact), the release point is on the sheet, and no stone of
    ``others_xy`` touches the approach path or either stone's path after the impact. With
    ``solution="auto"`` the feasible one with the lower release speed U_0 is taken (the shorter
    approach, the less the robot must supply; both share V_1 and V_2), ties going to the paper's
    root; ``"paper"`` and ``"other"`` force a branch.

    Args:
        struck_xy: (x_2, y_2), the resting stone to strike [m].
        thrown_goal_xy: (x_1_goal, y_1_goal), where the thrown stone should stop [m].
        struck_travel: D, how far the struck stone should travel after the impact [m], > 0.
        x0: Release x [m]; defaults to the throw line.
        others_xy: (K, 2) other resting stones whose paths must stay clear [m].
        solution: ``"auto"``, ``"paper"`` or ``"other"``.
        sheet: Sheet parameters.
        stone: Stone parameters; the model needs ``stone.restitution == 1``.

    Raises:
        InvalidParameter: a position off the sheet, D <= 0, restitution != 1, or a bad option.
        UnreachableTarget: no contact geometry, no branch reaches from the release line, or
            every branch is blocked.
    """
    if not isinstance(solution, str) or solution not in ("auto", "paper", "other"):
        raise InvalidParameter("solution", solution, "one of 'auto', 'paper', 'other'")
    x0_m, p2, g, travel, others = _hit_inputs(
        struck_xy, thrown_goal_xy, struck_travel, x0, others_xy, sheet, stone
    )
    candidates, paper_index = _hit_candidates(p2, g, travel, stone)
    v2 = math.sqrt(2.0 * stone.deceleration_m_s2 * travel)
    feasible, reasons = [], []
    for index, (p1, n, v1, u, v0) in enumerate(candidates):
        branch = "paper" if index == paper_index else "other"
        throw_or_reason = _hit_throw(p1, n, u, v0, p2, g, travel, x0_m, others, sheet, stone)
        if isinstance(throw_or_reason, str):
            reasons.append(f"{branch}: {throw_or_reason}")
            continue
        order = 0 if branch == "paper" else 1
        feasible.append((throw_or_reason.speed, order, branch, throw_or_reason, p1, v1))
    if solution != "auto":
        feasible = [f for f in feasible if f[2] == solution]
    if not feasible:
        blocked_only = reasons and all("blocked" in reason for reason in reasons)
        raise UnreachableTarget(
            "blocked" if blocked_only else "no_feasible_branch",
            "no throw makes this hit: " + "; ".join(reasons or [f"branch {solution!r} infeasible"]),
        )
    feasible.sort(key=lambda f: (f[0], f[1]))
    _, _, branch, throw, p1, v1 = feasible[0]
    alternative = feasible[1][3] if len(feasible) > 1 else None
    return HitSolution(throw, (float(p1[0]), float(p1[1])), v1, v2, branch, alternative)


def _hit_inputs(struck_xy, thrown_goal_xy, struck_travel, x0, others_xy, sheet, stone):
    """aim_hit's inputs checked: (x0 [m], p2, goal, travel D [m], other stones (K, 2))."""
    require_sheet(sheet)
    require_stone(stone)
    if stone.restitution != 1.0:
        raise InvalidParameter(
            "restitution", stone.restitution, "== 1 (eq 21-29 assume a perfectly elastic impact)"
        )
    x0_m = sheet.throw_line_m if x0 is None else real("x0", x0)
    p2 = np.array(_pair("struck", struck_xy))
    g = np.array(_pair("thrown goal", thrown_goal_xy))
    travel = positive("struck_travel", real("struck_travel", struck_travel))
    longest = stone.glide_distance_m(MAX_SPEED_M_S)
    if travel > longest:
        raise InvalidParameter(
            "struck_travel", struck_travel, f"<= {longest:.4g} m (the glide at MAX_SPEED_M_S)"
        )
    check_in_play("struck stone", p2[0], p2[1], sheet, stone)
    check_in_play("thrown goal", g[0], g[1], sheet, stone)
    others = as_points("others_xy", others_xy)
    for k, (ox, oy) in enumerate(others):
        check_in_play(f"other stone {k}", ox, oy, sheet, stone)
    return x0_m, p2, g, travel, others


def _hit_candidates(p2, g, travel: float, stone: Stone):
    """The two contact geometries (eq 21): for each, (p1, n, V_1, u, |v_in|), and the index of
    the paper's branch (eq 28: the line of centres left of the incoming path)."""
    r2 = 2.0 * stone.radius_m
    a = stone.deceleration_m_s2
    c = g - p2
    dist = float(np.linalg.norm(c))
    if dist < r2 * (1.0 - 1e-12):
        raise UnreachableTarget(
            "no_contact_geometry",
            f"thrown goal is {dist:.6g} m from the struck stone, closer than two radii "
            f"{r2:.6g} m: the thrown stone cannot stop there after the impact",
        )
    c_hat = c / dist
    c_perp = np.array([-c_hat[1], c_hat[0]])
    along = max(-r2 / dist, -1.0)
    across = math.sqrt(max(1.0 - along * along, 0.0))
    v2 = math.sqrt(2.0 * a * travel)
    candidates = []
    for sign in (+1.0, -1.0):
        n = along * c_hat + sign * across * c_perp
        p1 = p2 - r2 * n
        to_goal = g - p1
        d1 = float(np.linalg.norm(to_goal))
        v1 = math.sqrt(2.0 * a * d1)
        t = to_goal / d1 if d1 > 0.0 else np.zeros(2)
        v_in = v1 * t + v2 * n
        v0 = float(np.linalg.norm(v_in))
        candidates.append((p1, n, v1, v_in / v0, v0))
    crosses = [u[0] * n[1] - u[1] * n[0] for (_p1, n, _v1, u, _v0) in candidates]
    return candidates, 0 if crosses[0] >= crosses[1] else 1


def _hit_throw(p1, n, u, v0, p2, g, travel, x0, others, sheet: Sheet, stone: Stone):
    """The throw of one contact geometry, or why it cannot be made (a str): it must come from
    the release line, be released on the sheet, and pass clear of the other stones."""
    if u[0] <= 1e-12 or p1[0] <= x0:
        return f"the approach does not come from the release line x = {x0:g} m"
    s = (p1[0] - x0) / u[0]
    y0 = p1[1] - s * u[1]
    if not abs(y0) < sheet.half_width_m - stone.radius_m:
        return f"release y0 = {y0:.4g} m is off the sheet"
    release = np.array([x0, y0])
    paths = ((release, p1), (p1, g), (p2, p2 + travel * n))
    r2 = 2.0 * stone.radius_m
    if len(others) and any(np.any(_segment_clearance(p, q, others) < r2) for p, q in paths):
        return "a path is blocked by another stone"
    u0 = math.sqrt(v0 * v0 + 2.0 * stone.deceleration_m_s2 * s)
    return Throw(x0, y0, u0, math.atan2(u[1], u[0]))
