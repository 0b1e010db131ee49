"""The conditions a throw must meet before the trajectory optimiser is asked to plan it.

Each condition is checked on the straight push at constant acceleration from the start-line
state (eq 31) to the throw-line state (eq 30), followed by the straight braking of
:mod:`planning.plan`. A throw that fails one is rejected at once with
:class:`~robots.errors.InfeasibleThrow` naming the bound and the numbers:

* ``"spin"``: the wrist (joint 6, whose axis passes vertically through the stone centre in the
  grasp) gives the stone its spin (:mod:`planning.wrist`), so |omega0| must not exceed the
  wrist's speed limit ``spin_limit_rad_s`` (less the relative margin); a robot without one
  (``spin_limit_rad_s = 0``) throws without spin only;
* ``"throw_point_on_sheet"``: the stone at the release lies wholly on the sheet,
  |y0| <= w/2 - R and x0 <= back line - R;
* ``"heading"``, ``"release_beyond_start_line"``, ``"start_point_on_sheet"``: the geometry of
  the push (see :mod:`planning.states`);
* ``"start_point_on_sheet"``, ``"throw_point_on_sheet"``: the robot's footprint (wheels and
  chassis, :func:`base_footprint`) at the start-line and at the throw-line state stays within
  the side lines, |y| <= w/2 - c for every corner, c the side clearance. The push and the
  braking are straight and the footprint only translates along them, so if it is inside at
  both ends of each it is inside all along;
* ``"wheel_speed"``: at the release the base drives straight at U0 (eq 30), so every wheel rolls
  at U0, which must not exceed the wheel-speed limit;
* ``"traction"``: the robot (mass M, arm in its grasp configuration) and the held stone
  (mass m) start at rest and reach U0 after a push of length d along phi0. The smallest peak
  acceleration that does this on a straight push is the constant one, a = U0^2 / (2 d) (any
  other profile with the same end speed and distance has a higher peak). With the load model of
  :mod:`planning.wheels` (static loads from the centre of mass, longitudinal load transfer from
  a, rigid chassis on four equal springs) every wheel's share of (M + m) a + F_s_h must stay
  within the friction its load allows; the ratio grows with a, so the constant acceleration is
  the least demanding profile. A throw with spin adds the yaw moment of the wrist turning the
  stone up to omega0 at a constant rate over the push, I_w |omega0| U0 / (2 d) (I_w the hand's
  and the stone's inertia about the wrist axis), and the ice's largest torque on a turning
  stone, F_s_h b (:mod:`planning.wrist`), with whichever sign loads the worst wheel more: the
  constant-acceleration push with the wrist at a constant acceleration then meets every wheel's
  limit. Without a load model (``RobotLimits`` with no centre of mass)
  the loads are taken as equal and the condition is the total one,
  (M + m) U0^2 / (2 d) + F_s_h <= F_m_h;
* ``"stop_point_on_sheet"``: after the release the base brakes straight along phi0 at
  ``brake_deceleration_m_s2`` until it stops, U0^2 / (2 b) further on; there, too, the footprint
  stays within the side lines and short of the sheet's far end (x <= length).

The planner (:meth:`planning.plan.ThrowPlanner.check`) reduces the traction limit by the
relative margin the optimiser keeps (:class:`planning.optimize.OptimizerOptions`) and the side
lines by its side clearance. The wheel-speed limit it checks exactly: the release speed is fixed
by the throw, and the optimiser keeps its margin at the knots before the release, where the
constant-acceleration push runs at most at U0 (N - 1) / N. So what this check accepts, the
constant-acceleration straight push satisfies with the optimiser's own limits, and the optimiser
has a feasible point for it. The check is a necessary condition for straight pushes; the
optimiser could only do better on a push that turns, which its optimum does not (up to the
millirad its load balance asks for).

Behind the bottom line. At the start the base stands l_b-h behind the stone, itself on the
start line: the footprint reaches back to x = l_start - l_b-h cos(phi0) - (rear overhang). On the
paper's sheet (start line 0.6 m, l_b-h = 0.4 m, the rear wheels' edge 0.3125 m behind the base
centre) that is x = -0.11 m for a straight push: the robot's rear stands about 11 cm behind the
bottom line (x = 0). curlbot accepts that and checks nothing behind the bottom line; on ice that
ends there the start line would have to lie at least l_b-h + 0.3125 m = 0.71 m beyond it.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from planning._checks import require_throw
from planning.states import push_length_m, start_line_state, stone_start_xy, throw_line_state
from planning.wheels import friction_coefficient, translation_wrench, wheel_traction_ratios
from planning.wrist import RUNNING_BAND_FRACTION, WRIST_JOINT
from robots._validate import finite, non_negative, positive, refuse_first
from robots.errors import InfeasibleThrow, InvalidParameter, ModelLoadError
from robots.params import PAPER_ROBOT, WHEEL_NAMES, RobotSpec
from sim.params import PAPER_SHEET, PAPER_STONE, Sheet, Stone, require_sheet, require_stone
from sim.throw import MAX_HEADING_RAD, MAX_SPIN_RAD_S, Throw

__all__ = [
    "RobotLimits",
    "PushRequirements",
    "push_requirements",
    "check_throw",
    "feasible_mask",
    "paper_robot_limits",
    "robot_limits",
    "base_footprint",
    "brake_deceleration",
    "wrist_speed_limit",
    "BRAKE_TRACTION_FRACTION",
]

BRAKE_TRACTION_FRACTION = 0.9
"""Share of the traction limit the braking after the release uses: its constant deceleration
makes the most loaded wheel's traction ratio (:mod:`planning.wheels`) equal to this."""

_SCALARS = ("mass_kg", "handle_distance_m", "max_wheel_speed_m_s", "traction_limit_n")


def _points(name: str, value, rows: int | None) -> tuple[tuple[float, float], ...]:
    array = np.asarray(value, dtype=float)
    if array.ndim != 2 or array.shape[1] != 2 or (rows is not None and array.shape[0] != rows):
        shape = f"({rows}, 2)" if rows is not None else "(K, 2) with K >= 3"
        raise InvalidParameter(name, value, f"an array of shape {shape}")
    if rows is None and array.shape[0] < 3:
        raise InvalidParameter(name, value, "an array of shape (K, 2) with K >= 3")
    if not np.all(np.isfinite(array)):
        raise InvalidParameter(name, value, "finite coordinates")
    return tuple((float(x), float(y)) for x, y in array)


@dataclass(frozen=True)
class RobotLimits:
    """The robot quantities the feasibility conditions need.

    The first four are required. The others describe the robot's load model and footprint;
    left at None, the traction condition uses equal wheel loads (the total force against
    F_m_h) and the footprint and stop conditions are skipped.

    Attributes:
        mass_kg: Total mass of the robot (base, wheels, arm; without the stone) in [kg].
        handle_distance_m: Horizontal distance l_b-h from base centre to stone centre in [m].
        max_wheel_speed_m_s: Largest wheel (platform) speed v_mobile_max in [m/s].
        traction_limit_n: Largest total horizontal force the four wheels can transmit at their
            static loads, F_m_h, in [N].
        center_of_mass_m: The robot's centre of mass (without the stone, arm at the grasp) in
            the base frame [m], (x, y, z).
        wheel_contacts_m: The four wheel contact points (x, y) in the base frame [m], in
            :data:`robots.params.WHEEL_NAMES` order.
        stone_com_height_m: Height of the held stone's centre of mass above the ice [m].
        footprint_m: Corners (x, y) in the base frame [m] of the convex hull of the wheels and
            the chassis seen from above (:func:`base_footprint`).
        brake_deceleration_m_s2: Deceleration of the braking after the release [m/s^2]
            (:func:`brake_deceleration`).
        spin_limit_rad_s: The largest |omega0| [rad/s] the robot can give the stone (its
            wrist's speed limit); 0: it throws without spin.
        wrist_inertia_kg_m2: I_w, the moment of inertia [kg m^2] of what the wrist turns (the
            hand and the held stone) about its axis.
        ice_torque_max_n_m: The ice's largest friction torque [N m] on the turning stone.
    """

    mass_kg: float
    handle_distance_m: float
    max_wheel_speed_m_s: float
    traction_limit_n: float
    center_of_mass_m: tuple[float, float, float] | None = None
    wheel_contacts_m: tuple[tuple[float, float], ...] | None = None
    stone_com_height_m: float = 0.0
    footprint_m: tuple[tuple[float, float], ...] | None = None
    brake_deceleration_m_s2: float | None = None
    spin_limit_rad_s: float = 0.0
    wrist_inertia_kg_m2: float = 0.0
    ice_torque_max_n_m: float = 0.0

    def __post_init__(self) -> None:
        for name in ("spin_limit_rad_s", "wrist_inertia_kg_m2", "ice_torque_max_n_m"):
            object.__setattr__(self, name, non_negative(name, finite(name, getattr(self, name))))
        for name in _SCALARS:
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        if (self.center_of_mass_m is None) != (self.wheel_contacts_m is None):
            raise InvalidParameter(
                "center_of_mass_m",
                self.center_of_mass_m,
                "given together with wheel_contacts_m (the load model needs both)",
            )
        if self.center_of_mass_m is not None:
            com = np.asarray(self.center_of_mass_m, dtype=float).ravel()
            if com.shape != (3,) or not np.all(np.isfinite(com)):
                raise InvalidParameter("center_of_mass_m", self.center_of_mass_m, "3 finite values")
            object.__setattr__(self, "center_of_mass_m", tuple(float(v) for v in com))
            object.__setattr__(
                self, "wheel_contacts_m", _points("wheel_contacts_m", self.wheel_contacts_m, 4)
            )
        object.__setattr__(
            self,
            "stone_com_height_m",
            non_negative(
                "stone_com_height_m", finite("stone_com_height_m", self.stone_com_height_m)
            ),
        )
        if self.footprint_m is not None:
            object.__setattr__(self, "footprint_m", _points("footprint_m", self.footprint_m, None))
        if self.brake_deceleration_m_s2 is not None:
            object.__setattr__(
                self,
                "brake_deceleration_m_s2",
                positive("brake_deceleration_m_s2", self.brake_deceleration_m_s2),
            )

    @property
    def friction_coefficient(self) -> float:
        """The wheels' mu = F_m_h / (M g) (:func:`planning.wheels.friction_coefficient`)."""
        return friction_coefficient(self.traction_limit_n, self.mass_kg)

    def wheel_ratios(self, accel, stone: Stone | None, yaw_moment=0.0) -> np.ndarray:
        """Each wheel's traction ratio on a straight push (``stone`` held) or braking (None).

        Args:
            accel: Base acceleration along its heading [m/s^2] (negative: braking); any shape.
            stone: The held stone (its mass, friction and centre height enter), or None.
            yaw_moment: A yaw moment [N m] (>= 0, broadcast with ``accel``) the wheels carry
                besides, with the sign that loads each wheel more (the wrist turning the stone).

        Returns:
            Ratios |f_i| / (mu N_i), shape (4, *accel.shape); without a load model (equal
            loads) every row is the total force over F_m_h.
        """
        a = np.asarray(accel, dtype=float)
        m = stone.mass_kg if stone is not None else 0.0
        fs = stone.friction_force_n if stone is not None else 0.0
        if self.center_of_mass_m is None:
            total = np.abs((self.mass_kg + m) * a + fs) / self.traction_limit_n
            return np.broadcast_to(total, (4, *a.shape)).copy()
        wrench = translation_wrench(
            self.mass_kg,
            self.center_of_mass_m,
            (a, np.zeros_like(a)),
            stone_mass_kg=m,
            stone_xy_m=(self.handle_distance_m, 0.0),
            stone_com_height_m=self.stone_com_height_m,
            friction_n=fs,
        )
        contacts = np.asarray(self.wheel_contacts_m)
        ratios = np.array(wheel_traction_ratios(contacts, wrench, self.friction_coefficient))
        if np.any(np.asarray(yaw_moment) != 0.0):
            mz = np.asarray(yaw_moment, dtype=float)
            for sign in (1.0, -1.0):
                turned = (*wrench[:5], wrench[5] + sign * mz)
                more = wheel_traction_ratios(contacts, turned, self.friction_coefficient)
                ratios = np.maximum(ratios, np.array(more))
        return ratios

    def spin_yaw_moment(self, spin, speed, push_length) -> np.ndarray:
        """The yaw moment [N m] a throw with spin adds to the constant-acceleration push (module
        docstring, ``"traction"``): I_w |omega0| U0 / (2 d) + F_s_h b where |omega0| > 0."""
        spin = np.abs(np.asarray(spin, dtype=float))
        wrist = self.wrist_inertia_kg_m2 * spin * np.asarray(speed, float) / (2.0 * push_length)
        return np.where(spin > 0.0, wrist + self.ice_torque_max_n_m, 0.0)

    def acceleration_limit(self, stone: Stone | None, ratio: float, sign: float = 1.0) -> float:
        """The largest acceleration [m/s^2] along (``sign`` = 1) or against (-1) the heading,
        straight, at which the most loaded wheel's traction ratio is ``ratio``.

        The ratio grows with |a| on either side (the force grows faster than any wheel's load),
        so bisection finds it; it returns a magnitude (>= 0).

        Args:
            stone: The held stone, or None (released: the braking).
            ratio: Target traction ratio in (0, 1].
            sign: +1 to accelerate, -1 to brake.

        Raises:
            InvalidParameter: if ``ratio`` is outside (0, 1] or no acceleration below 1000 m/s^2
                reaches it.
        """
        ratio = float(ratio)
        if not 0.0 < ratio <= 1.0:
            raise InvalidParameter("ratio", ratio, "in (0, 1]")
        direction = 1.0 if sign >= 0.0 else -1.0

        def excess(a: float) -> float:
            return float(np.max(self.wheel_ratios(direction * a, stone))) - ratio

        if excess(0.0) > 0.0:
            return 0.0
        low, high = 0.0, ratio * self.traction_limit_n / self.mass_kg
        while excess(high) < 0.0:
            low, high = high, 2.0 * high
            if high > 1e3:
                raise InvalidParameter(
                    "ratio", ratio, "reached by an acceleration below 1000 m/s^2"
                )
        for _ in range(200):
            mid = 0.5 * (low + high)
            if mid in (low, high):
                break
            low, high = (mid, high) if excess(mid) <= 0.0 else (low, mid)
        return low


@dataclass(frozen=True)
class PushRequirements:
    """What a throw needs from the robot at least, beside the limits.

    Attributes:
        push_length_m: Distance d from the start line to the release along phi0 in [m].
        acceleration_m_s2: Smallest peak acceleration U0^2 / (2 d) in [m/s^2].
        traction_force_n: Total wheel force (M + m) a + F_s_h at that acceleration in [N].
        wheel_speed_m_s: Wheel speed at the release (U0) in [m/s].
        traction_limit_n: F_m_h in [N].
        max_wheel_speed_m_s: v_mobile_max in [m/s].
        wheel_traction_ratios: Each wheel's traction ratio at that acceleration
            (:mod:`planning.wheels`), in :data:`robots.params.WHEEL_NAMES` order; all equal to
            ``traction_force_n / traction_limit_n`` without a load model.
    """

    push_length_m: float
    acceleration_m_s2: float
    traction_force_n: float
    wheel_speed_m_s: float
    traction_limit_n: float
    max_wheel_speed_m_s: float
    wheel_traction_ratios: tuple[float, ...] = ()

    @property
    def traction_ratio(self) -> float:
        """The most loaded wheel's traction ratio (feasible only if <= 1)."""
        if self.wheel_traction_ratios:
            return max(self.wheel_traction_ratios)
        return self.traction_force_n / self.traction_limit_n

    @property
    def wheel_speed_ratio(self) -> float:
        """``wheel_speed_m_s / max_wheel_speed_m_s`` (feasible only if <= 1)."""
        return self.wheel_speed_m_s / self.max_wheel_speed_m_s


def push_requirements(
    throw: Throw, robot: RobotLimits, sheet: Sheet = PAPER_SHEET, stone: Stone = PAPER_STONE
) -> PushRequirements:
    """The least the throw needs from the robot (no check against the limits, see module doc).

    Raises:
        InfeasibleThrow: only for a push geometry that does not exist (``"heading"``,
            ``"release_beyond_start_line"``).
    """
    throw = require_throw(throw)
    d = push_length_m(throw, sheet)
    accel = throw.speed**2 / (2.0 * d)
    force = (robot.mass_kg + stone.mass_kg) * accel + stone.friction_force_n
    yaw = robot.spin_yaw_moment(throw.spin, throw.speed, d)
    ratios = tuple(float(r) for r in robot.wheel_ratios(accel, stone, yaw))
    return PushRequirements(
        d, accel, force, throw.speed, robot.traction_limit_n, robot.max_wheel_speed_m_s, ratios
    )


def _back_line(sheet: Sheet) -> float:
    """x of the sheet's back line [m] (its length where none is given)."""
    return sheet.length_m if sheet.back_line_m is None else sheet.back_line_m


def _footprint_y(footprint: np.ndarray, x, y, heading) -> tuple[np.ndarray, np.ndarray]:
    """Sheet x and y [m] of the footprint corners of bases at (x, y, heading): shape (..., K)."""
    c, s = np.cos(heading)[..., None], np.sin(heading)[..., None]
    px, py = footprint[:, 0], footprint[:, 1]
    return x[..., None] + c * px - s * py, y[..., None] + s * px + c * py


def _footprint_bound(footprint, state, sheet: Sheet, clearance: float, bound: str, where: str):
    xs, ys = _footprint_y(
        footprint, np.asarray(state.x), np.asarray(state.y), np.asarray(state.heading)
    )
    worst = float(np.max(np.abs(ys)))
    limit = sheet.half_width_m - clearance
    if worst > limit:
        raise InfeasibleThrow(bound, worst, limit, f"|y| of the robot's footprint {where}")
    return float(np.max(xs))


def check_throw(
    throw: Throw,
    robot: RobotLimits,
    sheet: Sheet = PAPER_SHEET,
    stone: Stone = PAPER_STONE,
    margin: float = 0.0,
    side_clearance_m: float = 0.0,
    wheel_speed_margin: float | None = None,
    straight_start: bool = True,
) -> PushRequirements:
    """Check every condition; return the requirements if all hold.

    Args:
        throw: The requested release state.
        robot: The robot's mass, limits and (optionally) load model and footprint.
        sheet: Sheet geometry.
        stone: Stone mass, radius and friction.
        margin: Relative margin (>= 0) kept from the traction limit and, unless
            ``wheel_speed_margin`` is given, the wheel-speed limit: a ratio above
            ``1 - margin`` is rejected.
        side_clearance_m: Distance (>= 0) [m] the footprint keeps from the side lines.
        wheel_speed_margin: Relative margin (>= 0) kept from the wheel-speed limit; None for
            ``margin``.
        straight_start: False for a curved push (:mod:`planning.optimize`, ``push="curved"``):
            its start pose is the optimiser's, so the start's conditions (the stone and the
            footprint on the sheet at eq 31's start) are not checked here; the straight push's
            traction condition still is (a curved push of the same throw is rarely shorter).

    Raises:
        InfeasibleThrow: for the first violated bound, in the order of the module docstring.
    """
    throw = require_throw(throw)
    margin = non_negative("margin", margin)
    if abs(throw.spin) > (1.0 - margin) * robot.spin_limit_rad_s:
        why = "against the wrist's speed limit (joint 6 turns the stone)"
        limit = (1.0 - margin) * robot.spin_limit_rad_s
        raise InfeasibleThrow("spin", abs(throw.spin), limit, f"|omega0| {why}")
    speed_scale = 1.0 - (
        margin
        if wheel_speed_margin is None
        else non_negative("wheel_speed_margin", wheel_speed_margin)
    )
    clearance = non_negative("side_clearance_m", side_clearance_m)
    y_max = sheet.half_width_m - stone.radius_m
    x_max = _back_line(sheet) - stone.radius_m
    if abs(throw.y0) > y_max:
        raise InfeasibleThrow("throw_point_on_sheet", abs(throw.y0), y_max, "|y0| of the release")
    if throw.x0 > x_max:
        raise InfeasibleThrow("throw_point_on_sheet", throw.x0, x_max, "x0 of the release")
    l_bh = robot.handle_distance_m
    footprint = np.asarray(robot.footprint_m) if robot.footprint_m is not None else None
    if straight_start:
        _check_straight_start(throw, l_bh, footprint, sheet, stone.radius_m, clearance)
    if footprint is not None:
        end = throw_line_state(throw, l_bh)
        _footprint_bound(footprint, end, sheet, clearance, "throw_point_on_sheet", "at the release")
    req = push_requirements(throw, robot, sheet, stone)
    scale = 1.0 - margin
    if req.wheel_speed_m_s > speed_scale * req.max_wheel_speed_m_s:
        raise InfeasibleThrow(
            "wheel_speed",
            req.wheel_speed_m_s,
            speed_scale * req.max_wheel_speed_m_s,
            "U0 against the wheel-speed limit",
        )
    if req.traction_ratio > scale:
        detail = f"(M + m) U0^2 / (2 d) + F_s_h with d = {req.push_length_m:.4g} m"
        if not req.wheel_traction_ratios or robot.center_of_mass_m is None:
            raise InfeasibleThrow(
                "traction", req.traction_force_n, scale * req.traction_limit_n, detail
            )
        k = int(np.argmax(req.wheel_traction_ratios))
        share = req.traction_force_n / req.wheel_traction_ratios[k]  # the total at ratio 1
        raise InfeasibleThrow(
            "traction",
            req.traction_force_n,
            scale * share,
            f"{detail}; the {WHEEL_NAMES[k]} wheel's load allows it only this total "
            f"(its traction ratio {req.wheel_traction_ratios[k]:.4g})",
        )
    if footprint is not None and robot.brake_deceleration_m_s2 is not None:
        end = throw_line_state(throw, l_bh)
        run = throw.speed**2 / (2.0 * robot.brake_deceleration_m_s2)
        stop = type(end)(
            end.x + run * math.cos(throw.heading),
            end.y + run * math.sin(throw.heading),
            end.heading,
            0.0,
        )
        x_far = _footprint_bound(
            footprint, stop, sheet, clearance, "stop_point_on_sheet", "where the braking ends"
        )
        if x_far > sheet.length_m:
            raise InfeasibleThrow(
                "stop_point_on_sheet",
                x_far,
                sheet.length_m,
                "x of the robot's footprint where the braking ends, against the sheet's end",
            )
    return req


def _check_straight_start(throw, l_bh, footprint, sheet, radius, clearance) -> None:
    """The start's conditions of a straight push: the stone and the footprint on the sheet."""
    stone_start_xy(throw, sheet, radius)
    if footprint is not None:
        start = start_line_state(throw, l_bh, sheet, radius)
        _footprint_bound(footprint, start, sheet, clearance, "start_point_on_sheet", "at the start")


def _margin(name: str, value) -> float:
    """A relative margin: a number in [0, 1)."""
    margin = non_negative(name, value)
    if margin >= 1.0:
        raise InvalidParameter(name, value, "in [0, 1) (a fraction of the limit kept free)")
    return margin


def _mask_inputs(*values) -> list[np.ndarray]:
    """:func:`feasible_mask`'s x0, y0, speed, heading and spin as float arrays broadcast
    together; ``InvalidParameter`` naming the first that is not real and finite (speeds >= 0,
    spins within ``MAX_SPIN_RAD_S``, headings within ``MAX_HEADING_RAD``) or shapes that do not
    broadcast. A bad value is refused, not counted as an infeasible throw."""
    from sim.batch import real_array

    names = ("x0", "y0", "speed", "heading", "spin")
    given = [real_array(n, v) for n, v in zip(names, values, strict=True)]
    try:
        arrays = np.broadcast_arrays(*given)
    except ValueError as error:
        shapes = ", ".join(f"{n} {a.shape}" for n, a in zip(names, given, strict=True))
        raise InvalidParameter(
            ", ".join(names), f"shapes {shapes}", "shapes that broadcast"
        ) from error
    limits = {
        "speed": (0.0, math.inf, "a finite number >= 0 [m/s]"),
        "spin": (-MAX_SPIN_RAD_S, MAX_SPIN_RAD_S, f"finite, |spin| <= {MAX_SPIN_RAD_S:g} rad/s"),
        "heading": (-MAX_HEADING_RAD, MAX_HEADING_RAD, f"finite, |heading| <= {MAX_HEADING_RAD:g}"),
    }
    for name, a in zip(names, arrays, strict=True):
        low, high, bound = limits.get(name, (-math.inf, math.inf, "a finite number"))
        refuse_first(name, a, ~np.isfinite(a) | (a < low) | (a > high), bound)
    return list(arrays)


def feasible_mask(
    x0,
    y0,
    speed,
    heading,
    robot: RobotLimits,
    sheet: Sheet = PAPER_SHEET,
    stone: Stone = PAPER_STONE,
    margin: float = 0.0,
    side_clearance_m: float = 0.0,
    wheel_speed_margin: float | None = None,
    spin=0.0,
) -> np.ndarray:
    """:func:`check_throw`'s conditions for many throws at once: True where all hold.

    Args:
        x0: Release x in [m] (arrays, broadcast together with the rest).
        y0: Release y in [m].
        speed: Release speeds U0 in [m/s].
        heading: Release headings phi0 in [rad].
        robot: As for :func:`check_throw`.
        sheet: As for :func:`check_throw`.
        stone: As for :func:`check_throw`.
        margin: As for :func:`check_throw`.
        side_clearance_m: As for :func:`check_throw`.
        wheel_speed_margin: As for :func:`check_throw`.
        spin: Release spins omega0 in [rad/s] (broadcast with the rest).
    """
    x0, y0, speed, heading, spin = _mask_inputs(x0, y0, speed, heading, spin)
    if not isinstance(robot, RobotLimits):
        raise InvalidParameter("robot", type(robot).__name__, "a RobotLimits")
    sheet, stone = require_sheet(sheet), require_stone(stone)
    scale = 1.0 - _margin("margin", margin)
    speed_scale = 1.0 - (
        1.0 - scale
        if wheel_speed_margin is None
        else _margin("wheel_speed_margin", wheel_speed_margin)
    )
    clearance = non_negative("side_clearance_m", side_clearance_m)
    y_max = sheet.half_width_m - stone.radius_m
    cos_phi, sin_phi = np.cos(heading), np.sin(heading)
    ok = (np.abs(y0) <= y_max) & (x0 <= _back_line(sheet) - stone.radius_m)
    ok &= (cos_phi > 0.0) & (x0 > sheet.start_line_m)
    d = np.where(ok, (x0 - sheet.start_line_m) / np.where(ok, cos_phi, 1.0), 1.0)
    y_start = y0 - d * sin_phi
    ok &= np.abs(y_start) <= y_max
    l_bh = robot.handle_distance_m
    limit_y = sheet.half_width_m - clearance
    if robot.footprint_m is not None:
        footprint = np.asarray(robot.footprint_m)
        x_end, y_end = x0 - l_bh * cos_phi, y0 - l_bh * sin_phi
        x_start = sheet.start_line_m - l_bh * cos_phi
        for bx, by in ((x_start, y_start - l_bh * sin_phi), (x_end, y_end)):
            _, ys = _footprint_y(footprint, bx, by, heading)
            ok &= np.max(np.abs(ys), axis=-1) <= limit_y
    ok &= speed <= speed_scale * robot.max_wheel_speed_m_s
    accel = speed**2 / (2.0 * d)
    ok &= np.abs(spin) <= scale * robot.spin_limit_rad_s
    yaw = robot.spin_yaw_moment(spin, speed, d)
    ok &= np.max(robot.wheel_ratios(accel, stone, yaw), axis=0) <= scale
    if robot.footprint_m is not None and robot.brake_deceleration_m_s2 is not None:
        run = speed**2 / (2.0 * robot.brake_deceleration_m_s2)
        xs, ys = _footprint_y(footprint, x_end + run * cos_phi, y_end + run * sin_phi, heading)
        ok &= np.max(np.abs(ys), axis=-1) <= limit_y
        ok &= np.max(xs, axis=-1) <= sheet.length_m
    return ok


def brake_deceleration(robot: RobotLimits, fraction: float = BRAKE_TRACTION_FRACTION) -> float:
    """The constant deceleration [m/s^2] of the braking after the release (stone gone, arm at
    the grasp) at which the most loaded wheel's traction ratio is ``fraction``.

    Braking moves load to the front wheels, so the rear ones bind; without a load model the
    loads are equal and the deceleration is ``fraction`` F_m_h / M.

    Args:
        robot: The robot's mass, traction limit and load model.
        fraction: Target traction ratio in (0, 1].
    """
    return robot.acceleration_limit(None, fraction, -1.0)


def _convex_hull(points: np.ndarray) -> np.ndarray:
    """Corners of the convex hull of 2-D ``points`` (P, 2), counter-clockwise (monotone chain)."""
    pts = sorted({(float(x), float(y)) for x, y in points})

    def half(seq: list[tuple[float, float]]) -> list[tuple[float, float]]:
        chain: list[tuple[float, float]] = []
        for p in seq:
            while len(chain) >= 2:
                (ax, ay), (bx, by) = chain[-2], chain[-1]
                if (bx - ax) * (p[1] - ay) - (by - ay) * (p[0] - ax) > 1e-15:
                    break
                chain.pop()
            chain.append(p)
        return chain[:-1]

    return np.array(half(pts) + half(pts[::-1]))


def _rotation_rpy(rpy: Sequence[float] | np.ndarray) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _shape_points(geometry: ET.Element) -> np.ndarray:
    """Points whose convex hull contains the collision shape, (P, 3) [m] in the shape's frame.

    A box gives its corners. A cylinder (axis along z) gives the 32-gons around its end
    circles, turned so that their edges touch the circle at every quarter turn: exact for a
    wheel whose axis lies along a base axis, at most 0.5 % of the radius too wide otherwise.
    """
    angles = (np.arange(32) + 0.5) * (2.0 * np.pi / 32)
    ring = np.column_stack([np.cos(angles), np.sin(angles)]) / math.cos(math.pi / 32)
    box, cylinder = geometry.find("box"), geometry.find("cylinder")
    if box is not None:
        half = 0.5 * np.array([float(v) for v in box.get("size", "").split()])
        signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)])
        return signs * half
    if cylinder is not None:
        r, h = float(cylinder.get("radius", "nan")), 0.5 * float(cylinder.get("length", "nan"))
        return np.vstack([np.column_stack([r * ring, np.full(32, z)]) for z in (-h, h)])
    raise ModelLoadError("the base's collision shapes must be boxes or cylinders")


def _origin(element: ET.Element) -> tuple[np.ndarray, np.ndarray]:
    """(xyz, rpy) of an element's ``<origin>`` (zeros where absent)."""
    origin = element.find("origin")
    if origin is None:
        return np.zeros(3), np.zeros(3)
    xyz, rpy = (origin.get(k, "0 0 0").split() for k in ("xyz", "rpy"))
    return np.array([float(v) for v in xyz]), np.array([float(v) for v in rpy])


def base_footprint(spec: RobotSpec = PAPER_ROBOT) -> np.ndarray:
    """The robot base seen from above: the convex hull of its wheels' and chassis' collision
    shapes (from the base URDF, with the wheels at ``spec``'s tracks as in curlbot's model),
    corners (K, 2) [m] in the base frame, counter-clockwise.

    Args:
        spec: Platform parameters (the wheel positions).

    Raises:
        ModelLoadError: if the base has no collision shapes, or one of another kind than a
            box or a cylinder.
    """
    from robots.assets import scout_mini_urdf_path

    path = scout_mini_urdf_path()
    root = ET.parse(path).getroot()
    contacts = {
        f"wheel_{n}": xy
        for n, xy in zip(WHEEL_NAMES, spec.wheel_contact_points_in_base, strict=True)
    }
    parent_joint = {}
    for joint in root.iter("joint"):
        child = joint.find("child")
        if child is not None:
            parent_joint[child.get("link", "")] = joint
    points = []
    for link in root.iter("link"):
        name = link.get("name", "")
        place, turn = np.zeros(3), np.eye(3)
        if name in parent_joint:  # the base URDF is one level deep: wheels on the chassis
            place, rpy = _origin(parent_joint[name])
            turn = _rotation_rpy(rpy)
        if name in contacts:  # the model moves the wheels to spec's tracks
            place[:2] = contacts[name][:2]
        for collision in link.iter("collision"):
            geometry = collision.find("geometry")
            if geometry is None:
                continue
            xyz, rpy = _origin(collision)
            local = _shape_points(geometry) @ _rotation_rpy(rpy).T + xyz
            points.append((local @ turn.T + place)[:, :2])
    if not points:
        raise ModelLoadError(f"{path} has no collision shapes for the footprint")
    return _convex_hull(np.vstack(points))


def robot_limits(spec: RobotSpec = PAPER_ROBOT, stone: Stone = PAPER_STONE) -> RobotLimits:
    """The limits, load model and footprint of the robot ``spec`` holding ``stone``.

    The mass and centre of mass come from curlbot's Pinocchio model with the arm in its grasp
    configuration; the stone's centre of mass is half its body height above the ice
    (:class:`robots.params.StonePayload`); the braking deceleration is
    :func:`brake_deceleration` at ``BRAKE_TRACTION_FRACTION``.

    Args:
        spec: Platform parameters.
        stone: The stone held during the push.
    """
    import dataclasses

    import pinocchio as pin

    from robots.ik import grasp_configuration
    from robots.model import build_robot_model
    from robots.params import StonePayload

    empty = build_robot_model(spec, geometry=False)
    grasp = grasp_configuration(empty)
    q = np.array(grasp.q, dtype=float).copy()
    q[:4] = [0.0, 0.0, 1.0, 0.0]  # the base at the origin, heading 0
    com = pin.centerOfMass(empty.model, empty.model.createData(), q)
    payload = StonePayload(stone.mass_kg, stone.radius_m)
    limits = RobotLimits(
        empty.total_mass_kg,
        spec.handle_distance_m,
        spec.max_wheel_speed_m_s,
        spec.traction_limit_n,
        center_of_mass_m=(float(com[0]), float(com[1]), float(com[2])),
        wheel_contacts_m=tuple(map(tuple, spec.wheel_contact_points_in_base[:, :2])),
        stone_com_height_m=0.5 * payload.height_m,
        footprint_m=tuple(map(tuple, base_footprint(spec))),
        spin_limit_rad_s=wrist_speed_limit(empty.model),
        wrist_inertia_kg_m2=_wrist_inertia(spec, stone, grasp.arm_angles_rad),
        ice_torque_max_n_m=stone.friction_force_n * RUNNING_BAND_FRACTION * stone.radius_m,
    )
    return dataclasses.replace(limits, brake_deceleration_m_s2=brake_deceleration(limits))


def wrist_speed_limit(model) -> float:
    """The URDF's speed limit [rad/s] of the wrist joint that turns the stone (joint 6)."""
    from robots.model import ARM_JOINTS

    joint = model.joints[model.getJointId(ARM_JOINTS[WRIST_JOINT])]
    return float(model.velocityLimit[joint.idx_v])


def _wrist_inertia(spec: RobotSpec, stone: Stone, grasp_angles) -> float:
    """I_w [kg m^2]: what the wrist turns (hand and stone) about its axis, in the grasp."""
    from planning.wrist import WristModel
    from robots.model import build_robot_model
    from robots.params import StonePayload

    payload = StonePayload(stone.mass_kg, stone.radius_m)
    held = build_robot_model(spec, payload=payload, geometry=False)
    return WristModel(held.model, grasp_angles, stone).wrist_inertia_kg_m2()


def paper_robot_limits() -> RobotLimits:
    """The paper robot's limits (Table I) with the mass of curlbot's Pinocchio model, and
    nothing more: equal wheel loads, no footprint, no braking. These are the coarse conditions
    the shot search (:mod:`planning.best`) and the reach (:mod:`planning.reach`) apply; the
    planner checks :func:`robot_limits` (the load model, the footprint and the braking too), so
    it may refuse a throw these accept, naming the bound."""
    from robots.model import build_robot_model

    robot = build_robot_model(PAPER_ROBOT, geometry=False)
    return RobotLimits(
        robot.total_mass_kg,
        PAPER_ROBOT.handle_distance_m,
        PAPER_ROBOT.max_wheel_speed_m_s,
        PAPER_ROBOT.traction_limit_n,
        spin_limit_rad_s=wrist_speed_limit(robot.model),
    )
