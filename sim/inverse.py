"""Aim a throw: a draw (eq 20) or a hit (eq 21-29), on the paper's ice or on an ice that curls.

Both return a :class:`~sim.throw.Throw` released on the throw line (or at a given x0). Targets
are validated against the sheet: a goal where the stone would be out of play raises
:class:`~robots.errors.InvalidParameter`; a geometry with no solution, or whose paths are blocked
by other stones, raises :class:`~robots.errors.UnreachableTarget` with a ``reason``.

On the paper's ice (the default) the paths are straight and the answers are the paper's closed
forms (section II.C). With ``ice=`` an ice that curls (:mod:`sim.ice`: ``"fcv1"``, ``"wcf"``,
``"paper_curl"``) and a release ``spin``, the same requests are solved by Newton's method on the
forward model, the exact curled glide (:class:`sim.ice.glide.FreeGlide`) and, for a hit, the
first contact (:meth:`sim.ice.dynamics.CurlDynamics.contact_time`) and the exact impact with
stone-stone friction (:func:`sim.ice.impact.pair_impact`):

* draw: the rest position of a glide from the release point is the release point plus the
  launch direction's rotation of a displacement that depends on the speed only, so the
  Jacobian in (U0, phi0) is a central difference in U0 and, in phi0, exactly the rotation of
  the displacement by 90 degrees. Start: the straight draw with the ice's own friction (the
  speed that glides the chord, ``S(U0) = |target - release|``), along the chord.
* hit: unknowns (y0, U0, phi0); residual: the thrown stone's rest minus its goal (2) and the
  struck stone's travel minus the asked one (1), from the contact, the impact and both glides
  to rest. Jacobian: central differences (3 x 2 forward evaluations in one batch). Start: for
  each branch of the straight geometry (eq 21), the contact state it asks for (the thrown
  stone at p_1 moving at V_1 t + V_2 n, the speeds from the ice's friction) and the release
  that reaches it exactly along the curled approach (a bisection in U0 on the glide's segment
  from U0 down to the contact speed). What is left for Newton is the thrown stone's own curl
  after the impact and the turn that stone friction gives the impact.

The solves stop at a residual of 1e-10 m (or when a step no longer reduces it) and are refused
above 1e-6 m. Every answer on a curling ice is then run in the event-driven simulator
(:func:`sim.multistone.simulate_throw`, the same ice, spin and stones): a draw must stay in
play and rest within 1 mm of its target; a hit's first impact must be the thrown stone on the
struck one, with no other impact, the thrown stone must rest within 1 mm of its goal and the
struck stone's travel (its free glide from the simulated impact, which also measures a takeout
that leaves play) must be within 1 mm of the request. A throw that fails is never returned.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import NDArray

from robots._validate import positive
from robots.errors import InvalidParameter, UnreachableTarget
from sim.batch import as_points, as_spin_dynamics, check_stones, position_bounds
from sim.dynamics import SpinDynamics
from sim.ice.dynamics import dynamics_for
from sim.ice.glide import FreeGlide
from sim.ice.impact import pair_impact
from sim.ice.params import CurlingIce, IceModel, PaperIce, get_ice
from sim.multistone import SimulationResult, simulate_throw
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
from sim.throw import MAX_SPIN_RAD_S, Throw

__all__ = ["HitSolution", "aim_draw", "aim_hit", "check_in_play"]

Solution = Literal["auto", "paper", "other"]

SOLVE_TOL_M = 1e-10
"""Residual [m] at which the Newton solves on a curling ice stop (rounding of positions near
40 m is about 7e-15 m, so this is reached in one or two steps past the 1e-6 m asked)."""

ACCEPT_TOL_M = 1e-6
"""Largest residual [m] of a Newton solve that is accepted; a larger one is refused."""

VERIFY_TOL_M = 1e-3
"""Largest miss [m] of a throw in the forward simulation; a larger one is refused."""

_NEWTON_ITERATIONS = 40
"""Newton steps at most; the solves take 3-8 from their starts."""

_BACKTRACKS = 30
"""Halvings of a Newton step that does not reduce the residual (or misses the stone)."""

_SPEED_STEP = 1e-6
"""Relative step of the central differences in U0. The glide is C1 in the speed (closed forms
and cubic Hermite tables with exact slopes), so the difference is the derivative up to
O(step^2) within a table interval and O(step) across a node; rounding adds about
7e-15 m / (1e-6 U0), a relative 1e-8 of it. An error of 1e-6 in the Jacobian only slows
Newton's quadratic convergence to a linear rate of 1e-6 per step."""

_Y0_STEP_M = 1e-6
"""Step [m] of the central differences in y0 (the release moves the whole path rigidly)."""

_HEADING_STEP_RAD = 1e-7
"""Step [rad] of the central differences in phi0: it moves the contact of a 6-30 m approach
by 0.6-3 um, well above the 1e-12 m to which the contact time is found."""

_BISECTIONS = 60
"""Bisections of the release speed of a hit's start (10 m/s / 2**60 is below rounding)."""


def _ice_model(ice: IceModel | str | None) -> IceModel:
    """``ice`` as an ice model: None is the paper's, a name is looked up (:func:`get_ice`)."""
    if ice is None:
        return PaperIce()
    if isinstance(ice, PaperIce | CurlingIce):
        return ice
    if isinstance(ice, str):
        return get_ice(ice)
    raise InvalidParameter("ice", type(ice).__name__, "a sim.ice ice model, its name or None")


def _spin(spin: float) -> float:
    """``spin`` [rad/s] checked: finite, |spin| <= MAX_SPIN_RAD_S."""
    w = real("spin", spin)
    if abs(w) > MAX_SPIN_RAD_S:
        raise InvalidParameter("spin", spin, f"|spin| <= {MAX_SPIN_RAD_S:g} rad/s")
    return w


def _speed_for_distance(ice: IceModel, stone: Stone, distance: float) -> float:
    """The launch speed [m/s] whose straight glide to rest is ``distance`` [m] on ``ice``.

    On the paper's ice ``sqrt(2 a d)``; on a :class:`CurlingIce` the root of ``S(U) = d``,
    with ``S`` the closed-form distance to rest (:meth:`FreeGlide.distance_to_rest`): ``S`` is
    increasing and convex (``S' = U / f(U)``, the friction ``f`` falls with the speed), and
    ``S(U) >= U^2 / (2 f(0))``, so Newton's method from ``sqrt(2 f(0) d)`` approaches the root
    from above without overshooting.

    Raises:
        UnreachableTarget: ``reason="too_far"``: the distance needs more than MAX_SPEED_M_S.
    """
    if isinstance(ice, PaperIce):
        longest = stone.glide_distance_m(MAX_SPEED_M_S)
        if distance > longest:
            raise UnreachableTarget(
                "too_far", f"a glide of {distance:.6g} m needs more than {MAX_SPEED_M_S:g} m/s"
            )
        return math.sqrt(2.0 * stone.deceleration_m_s2 * distance)
    glide = FreeGlide(ice)
    longest = float(glide.distance_to_rest(np.array([MAX_SPEED_M_S, 0.0])))
    if distance > longest:
        raise UnreachableTarget(
            "too_far",
            f"a glide of {distance:.6g} m needs more than {MAX_SPEED_M_S:g} m/s on {ice.name} "
            f"ice (which glides {longest:.6g} m from it)",
        )
    speed = min(math.sqrt(2.0 * float(ice.deceleration(0.0)) * distance), MAX_SPEED_M_S)
    for _ in range(_NEWTON_ITERATIONS):
        excess = float(glide.distance_to_rest(np.array([speed, 0.0]))) - distance
        step = excess * float(ice.deceleration(speed)) / speed if speed > 0.0 else 0.0
        speed -= step
        if not abs(step) > 1e-15 * speed:
            break
    return speed


def _newton(
    residual: Callable[[NDArray], NDArray],
    jacobian: Callable[[NDArray], NDArray],
    start: NDArray,
) -> tuple[NDArray, float]:
    """Damped Newton's method from ``start`` (N,): ``residual(z)`` (N,) [m] (NaN where it is not
    defined, e.g. a throw that misses the stone), ``jacobian(z)`` (N, N). A step that does not
    reduce ``max |residual|`` is halved (up to _BACKTRACKS times). Returns the last iterate and
    its ``max |residual|`` [m]; stops at SOLVE_TOL_M or when no step helps."""
    z = np.asarray(start, dtype=float)
    r = residual(z)
    err = float(np.max(np.abs(r))) if np.all(np.isfinite(r)) else math.inf
    for _ in range(_NEWTON_ITERATIONS):
        if err <= SOLVE_TOL_M:
            break
        jac = jacobian(z)
        if not np.all(np.isfinite(jac)):
            break
        try:
            step = np.linalg.solve(jac, -r)
        except np.linalg.LinAlgError:
            break
        scale, improved = 1.0, False
        for _ in range(_BACKTRACKS):
            trial = z + scale * step
            r_trial = residual(trial)
            if np.all(np.isfinite(r_trial)) and float(np.max(np.abs(r_trial))) < err:
                z, r, err, improved = trial, r_trial, float(np.max(np.abs(r_trial))), True
                break
            scale *= 0.5
        if not improved:
            break
    return z, err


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


def _check_rest(name: str, x: float, y: float, sheet: Sheet, stone: Stone) -> None:
    """:func:`check_in_play` for where a thrown stone is to rest, and on a sheet with a far hog
    line (:attr:`Sheet.hog_line_m`) wholly beyond it, else it is out of play at the end."""
    check_in_play(name, x, y, sheet, stone)
    hog = sheet.hog_line_m
    if hog is not None and not x - stone.radius_m > hog:
        raise InvalidParameter(
            f"{name} x",
            x,
            f"> {hog + stone.radius_m:g} m (a stone that comes to rest not wholly beyond the far "
            "hog line is out of play)",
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
    spin: float = 0.0,
    ice: IceModel | str | None = None,
) -> Throw:
    """Throw that comes to rest at (x_goal, y_goal) without collision (eq 20, or its curled
    form on a curling ice).

    On the paper's ice, phi_0 = atan2(y_goal - y_0, x_goal - x_0) (eq 20 uses arctan, which
    holds for x_goal > x_0) and U_0 = sqrt(2 a L) with L the distance from release to goal; the
    spin is carried and changes nothing. On a curling ice, (U_0, phi_0) solve "the curled glide
    with this spin rests at the goal" by Newton's method (module docstring), and the throw is
    checked in the simulator: it must stay in play and rest within VERIFY_TOL_M of the goal.

    Args:
        x_goal: Rest x of the stone in [m]; must be in play.
        y_goal: Rest y of the stone in [m]; must be in play.
        y0: Release y in [m].
        x0: Release x in [m]; defaults to the throw line.
        sheet: Sheet parameters.
        stone: Stone parameters (on a curling ice the ice's friction replaces the stone's).
        spin: Release spin omega_0 [rad/s], counter-clockwise positive (curls left),
            |spin| <= MAX_SPIN_RAD_S; the returned throw carries it.
        ice: An ice model, its registered name (``"paper"``, ``"fcv1"``, ``"wcf"``,
            ``"paper_curl"``) or None (the paper's ice).

    Raises:
        InvalidParameter: a target or release off the sheet, a target not beyond the release,
            a bad spin or an unknown ice.
        UnreachableTarget: on a curling ice, ``reason="leaves_play"`` when the only path with
            this spin from this release to the target crosses a side line (or the back line),
            ``"too_far"`` beyond the glide at MAX_SPEED_M_S, ``"no_convergence"`` if the solve
            or its check in the simulator fails.
    """
    require_sheet(sheet)
    require_stone(stone)
    x0 = sheet.throw_line_m if x0 is None else real("x0", x0)
    _check_rest("target", x_goal, y_goal, sheet, stone)
    check_in_play("release", x0, y0, sheet, stone)
    w = _spin(spin)
    model = _ice_model(ice)
    dx, dy = x_goal - x0, y_goal - y0
    if dx <= 0.0:
        raise InvalidParameter(
            "target x", x_goal, f"> release x = {x0:g} m (the stone is thrown towards the house)"
        )
    if isinstance(model, CurlingIce):
        return _curled_draw(np.array([x0, y0]), np.array([x_goal, y_goal]), w, model, sheet, stone)
    distance = math.hypot(dx, dy)
    speed = math.sqrt(2.0 * stone.deceleration_m_s2 * distance)
    return Throw(x0, y0, speed, math.atan2(dy, dx), w)


def _curled_draw(
    release: NDArray, goal: NDArray, spin: float, ice: CurlingIce, sheet: Sheet, stone: Stone
) -> Throw:
    """The draw from ``release`` (2,) [m] to ``goal`` (2,) [m] with ``spin`` on ``ice``
    (module docstring), checked in the simulator (:func:`_check_draw`)."""
    glide = FreeGlide(ice)
    chord = goal - release
    start = np.array(
        [_speed_for_distance(ice, stone, float(np.hypot(*chord))), math.atan2(chord[1], chord[0])]
    )

    def rest(z: NDArray) -> NDArray:
        """Rest positions (P, 2) [m] of launches z (P, 2) = (U0 [m/s], phi0 [rad])."""
        speeds = np.clip(z[:, 0], 0.0, MAX_SPEED_M_S)
        velocity = speeds[:, None] * np.stack([np.cos(z[:, 1]), np.sin(z[:, 1])], axis=1)
        ends = glide.rest_position(release, velocity, spin)
        return np.where((z[:, :1] > 0.0) & (z[:, :1] <= MAX_SPEED_M_S), ends, np.nan)

    def jacobian(z: NDArray) -> NDArray:
        h = _SPEED_STEP * max(float(z[0]), 1.0)
        ends = rest(np.array([[z[0] + h, z[1]], [z[0] - h, z[1]], z]))
        d_speed = (ends[0] - ends[1]) / (2.0 * h)
        # A turn of the launch by d phi turns the whole glide about the release point.
        offset = ends[2] - release
        return np.column_stack([d_speed, [-offset[1], offset[0]]])

    z, err = _newton(lambda z: rest(z[None])[0] - goal, jacobian, start)
    if not err <= ACCEPT_TOL_M:
        raise UnreachableTarget(
            "no_convergence",
            f"no draw to ({goal[0]:g}, {goal[1]:g}) m with spin {spin:g} rad/s on {ice.name} "
            f"ice: Newton's method stopped {err:.3g} m from the target",
        )
    throw = Throw(float(release[0]), float(release[1]), float(z[0]), float(z[1]), spin)
    _check_draw(throw, goal, ice, sheet, stone)
    return throw


def _check_draw(throw: Throw, goal: NDArray, ice: CurlingIce, sheet: Sheet, stone: Stone) -> None:
    """Raise :class:`UnreachableTarget` unless ``throw`` stays in play in the simulator and
    rests within VERIFY_TOL_M of ``goal`` (2,) [m]."""
    result = simulate_throw(throw, (), sheet, stone, ice=ice)
    if not result.in_play[0]:
        line = result.out_events[0].line if result.out_events else "side"
        raise UnreachableTarget(
            "leaves_play",
            f"with spin {throw.spin:g} rad/s on {ice.name} ice the only draw from y0 = "
            f"{throw.y0:g} m to ({goal[0]:g}, {goal[1]:g}) m leaves play at the {line} line "
            "(try the other spin or another release y0)",
        )
    miss = float(np.hypot(*(result.final_xy[0] - goal)))
    if not miss <= VERIFY_TOL_M:
        raise UnreachableTarget(
            "no_convergence",
            f"the draw to ({goal[0]:g}, {goal[1]:g}) m rests {miss:.3g} m from it in the simulator",
        )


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
    spin: float = 0.0,
    ice: IceModel | str | None = None,
) -> HitSolution:
    """Throw that strikes the stone at ``struck_xy`` so that the thrown stone comes to rest at
    ``thrown_goal_xy`` and the struck stone travels ``struck_travel`` (eq 21-29, or their
    curled form on a curling ice).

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

    On a curling ice, or with stone-stone friction (``stone.contact_friction > 0``, which turns
    the impact off the line of centres, :func:`sim.ice.impact.pair_impact`), the closed form no
    longer holds: each branch's straight geometry only starts a Newton solve of (y0, U0, phi0)
    on the forward model (module docstring), whose answer is checked in the simulator with the
    same ice, spin and stones. There ``struck_travel`` is the distance from the struck stone's
    place to where its glide ends (a takeout that leaves play is measured by its free glide),
    a branch is feasible if the solve converges, the release is on the sheet and the simulated
    throw meets the request to VERIFY_TOL_M with no other impact, and ``branch`` keeps the name
    of the straight branch it started from. ``contact`` is the thrown stone's centre at the
    impact and the speeds after it are the exact impact's.

    Args:
        struck_xy: (x_2, y_2), the resting stone to strike [m].
        thrown_goal_xy: (x_1_goal, y_1_goal), where the thrown stone should stop [m].
        struck_travel: D, how far the struck stone should travel after the impact [m], > 0.
        x0: Release x [m]; defaults to the throw line.
        others_xy: (K, 2) other resting stones whose paths must stay clear [m].
        solution: ``"auto"``, ``"paper"`` or ``"other"``.
        sheet: Sheet parameters.
        stone: Stone parameters; the model needs ``stone.restitution == 1``.
        spin: Release spin omega_0 [rad/s], counter-clockwise positive, |spin| <=
            MAX_SPIN_RAD_S; the returned throws carry it.
        ice: An ice model, its registered name or None (the paper's ice).

    Raises:
        InvalidParameter: a position off the sheet, D <= 0, restitution != 1, a bad option,
            spin or ice.
        OverlappingStones: two resting stones overlap (stone 0 is the struck one, stone
            k + 1 ``others_xy[k]``).
        UnreachableTarget: no contact geometry, no branch reaches from the release line (or,
            on a curling ice, converges and passes the simulator's check), or every branch is
            blocked.
    """
    if not isinstance(solution, str) or solution not in ("auto", "paper", "other"):
        raise InvalidParameter("solution", solution, "one of 'auto', 'paper', 'other'")
    x0_m, p2, g, travel, others = _hit_inputs(
        struck_xy, thrown_goal_xy, struck_travel, x0, others_xy, sheet, stone
    )
    w = _spin(spin)
    model = _ice_model(ice)
    if isinstance(model, CurlingIce) or stone.contact_friction > 0.0:
        request = _HitRequest(x0_m, p2, g, travel, others, w, model, sheet, stone)
        return _curled_hit(request, solution)
    candidates, paper_index = _hit_candidates(p2, g, travel, stone)
    v2 = math.sqrt(2.0 * stone.deceleration_m_s2 * travel)
    feasible: list[tuple[float, str, HitSolution]] = []
    reasons: list[str] = []
    for index, (p1, n, v1, u, v0) in enumerate(candidates):
        branch = "paper" if index == paper_index else "other"
        throw = _hit_throw(p1, n, u, v0, p2, g, travel, x0_m, others, sheet, stone, w)
        if isinstance(throw, str):
            reasons.append(f"{branch}: {throw}")
            continue
        contact = (float(p1[0]), float(p1[1]))
        feasible.append((throw.speed, branch, HitSolution(throw, contact, v1, v2, branch, None)))
    return _choose(feasible, reasons, solution)


def _choose(
    feasible: list[tuple[float, str, HitSolution]], reasons: list[str], solution: str
) -> HitSolution:
    """The hit of the requested branch, or with ``"auto"`` the one of lower release speed
    (ties to the paper's branch), with the other feasible throw as its alternative."""
    if solution != "auto":
        feasible = [f for f in feasible if f[1] == solution]
    if not feasible:
        blocked_only = reasons and all("blocked" in reason for reason in reasons)
        raise UnreachableTarget(
            "blocked" if blocked_only else "no_feasible_branch",
            "no throw makes this hit: " + "; ".join(reasons or [f"branch {solution!r} infeasible"]),
        )
    feasible.sort(key=lambda f: (f[0], 0 if f[1] == "paper" else 1))
    alternative = feasible[1][2].throw if len(feasible) > 1 else None
    return feasible[0][2]._replace(alternative=alternative)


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
    _check_rest("thrown goal", g[0], g[1], sheet, stone)
    others = as_points("others_xy", others_xy)
    for k, (ox, oy) in enumerate(others):
        check_in_play(f"other stone {k}", ox, oy, sheet, stone)
    # No two resting stones overlap: stone 0 the struck one, stone k + 1 others_xy[k].
    resting = np.vstack([p2[None, :], others])
    check_stones(resting, np.zeros_like(resting), sheet, stone)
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


def _hit_throw(p1, n, u, v0, p2, g, travel, x0, others, sheet: Sheet, stone: Stone, spin=0.0):
    """The throw of one contact geometry, or why it cannot be made (a str): it must come from
    the release line, be released on the sheet, and pass clear of the other stones. The throw
    carries ``spin`` [rad/s], which the paper's ice and frictionless impacts ignore."""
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
    return Throw(x0, y0, u0, math.atan2(u[1], u[0]), spin)


class _HitRequest(NamedTuple):
    """A hit to solve on the forward model: release x0 [m], struck stone p2 (2,) [m], the
    thrown stone's goal (2,) [m], the struck stone's travel D [m], other stones (K, 2) [m],
    the release spin [rad/s], the ice, the sheet and the stone."""

    x0: float
    struck: NDArray
    goal: NDArray
    travel: float
    others: NDArray
    spin: float
    ice: IceModel
    sheet: Sheet
    stone: Stone


def _curled_hit(request: _HitRequest, solution: str) -> HitSolution:
    """aim_hit on the forward model: a Newton solve from each straight branch (module
    docstring), each answer checked in the simulator."""
    stone = request.stone
    dynamics = as_spin_dynamics(dynamics_for(request.ice, stone))
    candidates, paper_index = _hit_candidates(request.struck, request.goal, request.travel, stone)
    feasible: list[tuple[float, str, HitSolution]] = []
    reasons: list[str] = []
    for index, (p1, n, _v1, u, _v0) in enumerate(candidates):
        branch = "paper" if index == paper_index else "other"
        if solution not in ("auto", branch):
            continue
        hit = _curled_branch(request, dynamics, p1, n, u)
        if isinstance(hit, str):
            reasons.append(f"{branch}: {hit}")
            continue
        if any(_same_throw(hit.throw, f[2].throw) for f in feasible):
            continue  # both starts led to the same throw
        feasible.append((hit.throw.speed, branch, hit._replace(branch=branch)))
    return _choose(feasible, reasons, solution)


def _same_throw(a: Throw, b: Throw) -> bool:
    """Whether two throws agree to 1e-9 (m, m/s, rad): one solution found from two starts."""
    return max(abs(a.y0 - b.y0), abs(a.speed - b.speed), abs(a.heading - b.heading)) < 1e-9


def _curled_branch(
    request: _HitRequest, dynamics: SpinDynamics, p1: NDArray, n: NDArray, u: NDArray
) -> HitSolution | str:
    """The hit that starts from the straight contact geometry (p1, n) (2,) with the incoming
    direction u (2,), or why there is none (a str).

    Three stages: the straight contact state with the ice's friction; a Newton solve of the
    contact state alone (:func:`_solve_contact`), where the thrown stone's curl after the
    impact is well conditioned; the release that reaches it (:func:`_approach_start`), polished
    by the Newton solve of (y0, U0, phi0) on the whole forward model (:func:`_hit_outcomes`).
    """
    r = request
    if u[0] <= 1e-12 or p1[0] <= r.x0:
        return f"the approach does not come from the release line x = {r.x0:g} m"
    try:
        v_thrown = _speed_for_distance(r.ice, r.stone, float(np.hypot(*(r.goal - p1))))
        v_struck = _speed_for_distance(r.ice, r.stone, r.travel)
    except UnreachableTarget as e:
        return str(e)
    to_goal = r.goal - p1
    tangent = to_goal / max(float(np.hypot(*to_goal)), 1e-300)
    contact = _solve_contact(r, dynamics, p1, v_thrown * tangent + v_struck * n)
    if isinstance(contact, str):
        return contact
    start = _approach_start(r, *contact)
    if isinstance(start, str):
        return start

    def outcomes(z: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        return _hit_outcomes(r, dynamics, z)

    def jacobian(z: NDArray) -> NDArray:
        steps = np.array([_Y0_STEP_M, _SPEED_STEP * max(float(z[1]), 1.0), _HEADING_STEP_RAD])
        ends = outcomes(z + np.concatenate([np.diag(steps), -np.diag(steps)]))[0]
        return (ends[:3] - ends[3:]).T / (2.0 * steps)

    z, err = _newton(lambda z: outcomes(z[None])[0][0], jacobian, start[0])
    if not err <= ACCEPT_TOL_M:
        return f"Newton's method on the forward model stopped {err:.3g} m from the request"
    y0, speed, heading = (float(c) for c in z)
    if not abs(y0) < r.sheet.half_width_m - r.stone.radius_m:
        return f"release y0 = {y0:.4g} m is off the sheet"
    throw = Throw(r.x0, y0, speed, heading, r.spin)
    reason = _check_hit(r, dynamics, throw)
    if reason is not None:
        return reason
    _, at_contact, after_thrown, after_struck = outcomes(z[None])
    return HitSolution(
        throw,
        (float(at_contact[0, 0]), float(at_contact[0, 1])),
        float(np.hypot(*after_thrown[0])),
        float(np.hypot(*after_struck[0])),
        "",
        None,
    )


def _solve_contact(
    request: _HitRequest, dynamics: SpinDynamics, p1: NDArray, incoming: NDArray
) -> tuple[NDArray, NDArray] | str:
    """The contact state that meets the request: the thrown stone's centre (2,) [m] on the
    circle of radius 2R about the struck stone and its velocity (2,) [m/s] just before the
    impact, by Newton's method in (angle of the line of centres [rad], normal and tangential
    speed [m/s]) from the straight state (``p1``, ``incoming``), with the thrown stone's spin at
    the contact of the approach that reaches that start; or why there is none (a str)."""
    r = request
    start = _approach_start(r, p1, incoming)
    if isinstance(start, str):
        return start
    spin_at_contact = start[1]
    r2 = 2.0 * r.stone.radius_m

    def state(c: NDArray) -> tuple[NDArray, NDArray]:
        n = np.stack([np.cos(c[:, 0]), np.sin(c[:, 0])], axis=1)
        t = np.stack([-n[:, 1], n[:, 0]], axis=1)
        return r.struck - r2 * n, c[:, 1:2] * n + c[:, 2:3] * t

    def residual(c: NDArray) -> NDArray:
        p, v = state(c)
        speed = np.hypot(v[:, 0], v[:, 1])
        ok = (c[:, 1] > 0.0) & (speed <= MAX_SPEED_M_S)
        spins = np.full(len(c), spin_at_contact)
        out = np.full((len(c), 3), np.nan)
        if ok.any():
            out[ok] = _impact_outcomes(r, dynamics, p[ok], v[ok], spins[ok])[0]
        return out

    def jacobian(c: NDArray) -> NDArray:
        speed_step = _SPEED_STEP * max(float(np.hypot(c[1], c[2])), 1.0)
        steps = np.array([_HEADING_STEP_RAD, speed_step, speed_step])
        ends = residual(c + np.concatenate([np.diag(steps), -np.diag(steps)]))
        return (ends[:3] - ends[3:]).T / (2.0 * steps)

    n0 = (r.struck - p1) / r2
    t0 = np.array([-n0[1], n0[0]])
    c0 = np.array([math.atan2(n0[1], n0[0]), incoming @ n0, incoming @ t0])
    c, err = _newton(lambda c: residual(c[None])[0], jacobian, c0)
    if not err <= ACCEPT_TOL_M:
        return f"Newton's method on the impact stopped {err:.3g} m from the request"
    p, v = state(c[None])
    return p[0], v[0]


def _approach_state(
    request: _HitRequest, speeds: NDArray, arrival: float
) -> tuple[NDArray, NDArray, NDArray]:
    """For launches at ``speeds`` (P,) [m/s] >= ``arrival`` [m/s] along +x with the request's
    spin: the displacement (P, 2) [m] until the speed has fallen to ``arrival``, in the frame of
    the velocity then, the angle (P,) [rad] the velocity has turned by then and the spin (P,)
    [rad/s] then."""
    if isinstance(request.ice, PaperIce):
        a = request.stone.deceleration_m_s2
        along = (speeds * speeds - arrival * arrival) / (2.0 * a)
        flat = np.zeros_like(along)
        return np.stack([along, flat], axis=1), flat, np.full(speeds.shape, request.spin)
    glide = FreeGlide(request.ice)
    launch = np.stack([speeds, np.zeros_like(speeds)], axis=1)
    t = glide.time_at_speed(launch, np.full(speeds.shape, arrival))
    moved, velocity, spin = glide.state_at(np.zeros(2), launch, request.spin, t)
    turn = np.arctan2(velocity[:, 1], velocity[:, 0])
    c, s = np.cos(turn), np.sin(turn)
    local = np.stack([c * moved[:, 0] + s * moved[:, 1], c * moved[:, 1] - s * moved[:, 0]], 1)
    return local, turn, spin


def _approach_start(
    request: _HitRequest, p1: NDArray, incoming: NDArray
) -> tuple[NDArray, float] | str:
    """The throw (y0 [m], U0 [m/s], phi0 [rad]) from x = x0 whose glide passes through ``p1``
    (2,) [m] with the velocity ``incoming`` (2,) [m/s] (the spin's curl on the approach
    included), and its spin there [rad/s]; or why there is none (a str).

    With the approach written in the frame of the arrival velocity (:func:`_approach_state`),
    the release is ``p1 - R(psi) e(U0)`` and the release heading ``psi - turn(U0)``, psi the
    arrival heading: only ``x0`` is left to meet, a bisection in U0 in [|incoming|, 10 m/s].
    """
    arrival = float(np.hypot(*incoming))
    psi = math.atan2(incoming[1], incoming[0])
    c, s = math.cos(psi), math.sin(psi)
    need = float(p1[0]) - request.x0
    if need <= 0.0 or incoming[0] <= 0.0:
        return f"the approach does not come from the release line x = {request.x0:g} m"

    def reach(speed: float) -> tuple[float, float, float, float]:
        local, turn, spin = _approach_state(request, np.array([speed]), arrival)
        dx = c * local[0, 0] - s * local[0, 1]
        dy = s * local[0, 0] + c * local[0, 1]
        return float(dx), float(dy), float(turn[0]), float(spin[0])

    if arrival > MAX_SPEED_M_S or reach(MAX_SPEED_M_S)[0] < need:
        return f"the hit needs a release faster than {MAX_SPEED_M_S:g} m/s"
    low, high = arrival, MAX_SPEED_M_S
    for _ in range(_BISECTIONS):
        mid = 0.5 * (low + high)
        if reach(mid)[0] < need:
            low = mid
        else:
            high = mid
    speed = 0.5 * (low + high)
    _, dy, turn, spin = reach(speed)
    return np.array([float(p1[1]) - dy, speed, psi - turn]), spin


def _impact_outcomes(
    request: _HitRequest, dynamics: SpinDynamics, p1: NDArray, v1: NDArray, w1: NDArray
) -> tuple[NDArray, NDArray, NDArray]:
    """The impact (:func:`pair_impact`) of the thrown stone at ``p1`` (P, 2) [m], touching the
    struck stone, moving at ``v1`` (P, 2) [m/s] with spin ``w1`` (P,) [rad/s], and both glides
    to rest: the residual (P, 3) [m] (the thrown stone's rest minus its goal, the struck
    stone's travel minus D) and the two velocities (P, 2) [m/s] after the impact."""
    r, stone = request, request.stone
    p2 = np.broadcast_to(r.struck, p1.shape).copy()
    still, no_spin = np.zeros_like(p1), np.zeros(len(p1))
    normal = p2 - p1
    normal /= np.hypot(normal[:, 0], normal[:, 1])[:, None]
    va, wa, vb, wb, _, _ = pair_impact(
        v1, w1, still, no_spin, normal, stone.radius_m, stone.restitution, stone.contact_friction
    )
    end_a, _, _ = dynamics.advance(p1, va, wa, dynamics.rest_time(va, wa))
    end_b, _, _ = dynamics.advance(p2, vb, wb, dynamics.rest_time(vb, wb))
    travel = np.hypot(end_b[:, 0] - r.struck[0], end_b[:, 1] - r.struck[1]) - r.travel
    return np.column_stack([end_a - r.goal, travel]), va, vb


def _hit_outcomes(
    request: _HitRequest, dynamics: SpinDynamics, z: NDArray
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """The forward model of the throws ``z`` (P, 3) = (y0 [m], U0 [m/s], phi0 [rad]) from
    x = x0 with the request's spin: the first contact with the struck stone
    (``dynamics.contact_time``, as the simulator finds it), then :func:`_impact_outcomes`.

    Returns:
        The residual (P, 3) [m], the thrown stone's centre at the contact (P, 2) [m] and the
        velocities after the impact of the thrown and the struck stone (P, 2) [m/s]; NaN rows
        for a throw that misses the struck stone or whose speed is not in (0, MAX_SPEED_M_S].
    """
    r = request
    out = [np.full((len(z), k), np.nan) for k in (3, 2, 2, 2)]
    ok = np.all(np.isfinite(z), axis=1) & (z[:, 1] > 0.0) & (z[:, 1] <= MAX_SPEED_M_S)
    if not ok.any():
        return out[0], out[1], out[2], out[3]
    zz = z[ok]
    count = len(zz)
    p0 = np.stack([np.full(count, r.x0), zz[:, 0]], axis=1)
    v0 = zz[:, 1:2] * np.stack([np.cos(zz[:, 2]), np.sin(zz[:, 2])], axis=1)
    w0 = np.full(count, r.spin)
    p2 = np.broadcast_to(r.struck, p0.shape).copy()
    still, no_spin = np.zeros((count, 2)), np.zeros(count)
    t = dynamics.contact_time(p0, v0, w0, p2, still, no_spin, 2.0 * r.stone.radius_m)
    hit = np.isfinite(t)
    if not hit.any():
        return out[0], out[1], out[2], out[3]
    p1, v1, w1 = dynamics.advance(p0[hit], v0[hit], w0[hit], t[hit])
    residual, va, vb = _impact_outcomes(r, dynamics, p1, v1, w1)
    rows = np.flatnonzero(ok)[hit]
    for array, value in zip(out, (residual, p1, va, vb), strict=True):
        array[rows] = value
    return out[0], out[1], out[2], out[3]


def _check_hit(request: _HitRequest, dynamics: SpinDynamics, throw: Throw) -> str | None:
    """Why ``throw`` fails the request in the simulator (module docstring), or None."""
    r = request
    layout = np.vstack([r.struck[None], r.others.reshape(-1, 2)])
    result: SimulationResult = simulate_throw(throw, layout, r.sheet, r.stone, ice=r.ice)
    events = result.events
    early_out = [o for o in result.out_events if o.index == 0]
    if not events or (events[0].i, events[0].j) != (0, 1):
        if events:
            return "a path is blocked by another stone"
        if early_out:
            return f"the thrown stone crosses the {early_out[0].line} line before the hit"
        return "the thrown stone misses the struck stone in the simulator"
    if any(e.j >= 2 for e in events):
        return "a path is blocked by another stone"
    if len(events) > 1:
        return "the stones meet again after the impact"
    if not result.in_play[0]:
        return f"the thrown stone crosses the {early_out[0].line} line after the hit"
    t_hit = events[0].time_s
    v_after = result.velocity_at(t_hit, "after")[1:2]
    w_after = result.sample_spin([t_hit])[0, 1:2]
    end, _, _ = dynamics.advance(
        r.struck[None], v_after, w_after, dynamics.rest_time(v_after, w_after)
    )
    travel_error = abs(float(np.hypot(*(end[0] - r.struck))) - r.travel)
    miss = float(np.hypot(*(result.final_xy[0] - r.goal)))
    if not (miss <= VERIFY_TOL_M and travel_error <= VERIFY_TOL_M):
        return (
            f"in the simulator the thrown stone rests {miss:.3g} m from its goal and the struck "
            f"stone's travel is off by {travel_error:.3g} m"
        )
    return None
