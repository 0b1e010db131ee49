"""Necessary conditions a throw must meet before the trajectory optimiser is asked to plan it.

Each condition is a bound the whole-body plan cannot beat, so a throw that fails one is rejected
at once with :class:`~robots.errors.InfeasibleThrow` naming the bound and the numbers:

* ``"throw_point_on_sheet"``: the stone at the release lies wholly on the sheet,
  |y0| <= w/2 - R and x0 <= back line - R;
* ``"heading"``, ``"release_beyond_start_line"``, ``"start_point_on_sheet"``: the geometry of
  the push (see :mod:`planning.states`);
* ``"wheel_speed"``: at the release the base drives straight at U0 (eq 30), so every wheel rolls
  at U0, which must not exceed the wheel-speed limit;
* ``"traction"``: the robot (mass M, arm in its grasp configuration at both ends) and the held
  stone (mass m) start at rest and reach U0 after a push of length d along phi0. The smallest
  peak acceleration that does this is the constant one, a = U0^2 / (2 d) (any other profile
  with the same end speed and distance has a higher peak). The ice must then supply
  (M + m) a to the robot and stone, plus the stone's sliding friction F_s_h, through the
  wheels: (M + m) U0^2 / (2 d) + F_s_h <= F_m_h.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning._checks import require_throw
from planning.states import push_length_m, stone_start_xy
from robots._validate import non_negative, positive
from robots.errors import InfeasibleThrow
from sim.params import PAPER_SHEET, PAPER_STONE, Sheet, Stone
from sim.throw import Throw

__all__ = [
    "RobotLimits",
    "PushRequirements",
    "push_requirements",
    "check_throw",
    "feasible_mask",
    "paper_robot_limits",
]


@dataclass(frozen=True)
class RobotLimits:
    """The robot quantities the necessary conditions need.

    Attributes:
        mass_kg: Total mass of the robot (base, wheels, arm; without the stone) in [kg].
        handle_offset_m: Horizontal distance l_b-h from base centre to stone centre in [m].
        wheel_speed_max_m_s: Largest wheel (platform) speed v_mobile_max in [m/s].
        traction_limit_n: Largest total horizontal force the four wheels can transmit, F_m_h,
            in [N].
    """

    mass_kg: float
    handle_offset_m: float
    wheel_speed_max_m_s: float
    traction_limit_n: float

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            object.__setattr__(self, name, positive(name, getattr(self, name)))


@dataclass(frozen=True)
class PushRequirements:
    """What a throw needs from the robot at least, beside the limits.

    Attributes:
        push_length_m: Distance d from the start line to the release along phi0 in [m].
        acceleration_m_s2: Smallest peak acceleration U0^2 / (2 d) in [m/s^2].
        traction_force_n: Smallest peak wheel force (M + m) a + F_s_h in [N].
        wheel_speed_m_s: Wheel speed at the release (U0) in [m/s].
        traction_limit_n: F_m_h in [N].
        wheel_speed_max_m_s: v_mobile_max in [m/s].
    """

    push_length_m: float
    acceleration_m_s2: float
    traction_force_n: float
    wheel_speed_m_s: float
    traction_limit_n: float
    wheel_speed_max_m_s: float

    @property
    def traction_ratio(self) -> float:
        """``traction_force_n / traction_limit_n`` (feasible only if <= 1)."""
        return self.traction_force_n / self.traction_limit_n

    @property
    def wheel_speed_ratio(self) -> float:
        """``wheel_speed_m_s / wheel_speed_max_m_s`` (feasible only if <= 1)."""
        return self.wheel_speed_m_s / self.wheel_speed_max_m_s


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
    return PushRequirements(
        d, accel, force, throw.speed, robot.traction_limit_n, robot.wheel_speed_max_m_s
    )


def check_throw(
    throw: Throw,
    robot: RobotLimits,
    sheet: Sheet = PAPER_SHEET,
    stone: Stone = PAPER_STONE,
    margin: float = 0.0,
) -> PushRequirements:
    """Check every necessary condition; return the requirements if all hold.

    Args:
        throw: The requested release state.
        robot: The robot's mass and limits.
        sheet: Sheet geometry.
        stone: Stone mass, radius and friction.
        margin: Relative margin (>= 0) kept from the wheel-speed and traction limits: a ratio
            above ``1 - margin`` is rejected.

    Raises:
        InfeasibleThrow: for the first violated bound, in the order of the module docstring.
    """
    throw = require_throw(throw)
    margin = non_negative("margin", margin)
    y_max = sheet.half_width_m - stone.radius_m
    x_max = sheet.back_line_m - stone.radius_m
    if abs(throw.y0) > y_max:
        raise InfeasibleThrow("throw_point_on_sheet", abs(throw.y0), y_max, "|y0| of the release")
    if throw.x0 > x_max:
        raise InfeasibleThrow("throw_point_on_sheet", throw.x0, x_max, "x0 of the release")
    stone_start_xy(throw, sheet, stone.radius_m)
    req = push_requirements(throw, robot, sheet, stone)
    scale = 1.0 - margin
    if req.wheel_speed_m_s > scale * req.wheel_speed_max_m_s:
        raise InfeasibleThrow(
            "wheel_speed",
            req.wheel_speed_m_s,
            scale * req.wheel_speed_max_m_s,
            "U0 against the wheel-speed limit",
        )
    if req.traction_force_n > scale * req.traction_limit_n:
        raise InfeasibleThrow(
            "traction",
            req.traction_force_n,
            scale * req.traction_limit_n,
            f"(M + m) U0^2 / (2 d) + F_s_h with d = {req.push_length_m:.4g} m",
        )
    return req


def feasible_mask(
    x0,
    y0,
    speed,
    heading,
    robot: RobotLimits,
    sheet: Sheet = PAPER_SHEET,
    stone: Stone = PAPER_STONE,
) -> np.ndarray:
    """:func:`check_throw`'s conditions for many throws at once: True where all hold.

    Args:
        x0: Release x in [m] (arrays, broadcast together with the rest).
        y0: Release y in [m].
        speed: Release speeds U0 in [m/s].
        heading: Release headings phi0 in [rad].
        robot: As for :func:`check_throw` (no margin).
        sheet: As for :func:`check_throw`.
        stone: As for :func:`check_throw`.
    """
    x0, y0, speed, heading = np.broadcast_arrays(
        *(np.asarray(a, dtype=float) for a in (x0, y0, speed, heading))
    )
    y_max = sheet.half_width_m - stone.radius_m
    cos_phi = np.cos(heading)
    ok = (np.abs(y0) <= y_max) & (x0 <= sheet.back_line_m - stone.radius_m)
    ok &= (cos_phi > 0.0) & (x0 > sheet.start_line_m)
    d = np.where(ok, (x0 - sheet.start_line_m) / np.where(ok, cos_phi, 1.0), 1.0)
    ok &= np.abs(y0 - d * np.sin(heading)) <= y_max
    ok &= speed <= robot.wheel_speed_max_m_s
    force = (robot.mass_kg + stone.mass_kg) * speed**2 / (2.0 * d) + stone.friction_force_n
    return ok & (force <= robot.traction_limit_n)


def paper_robot_limits() -> RobotLimits:
    """The paper robot's limits (Table I) with the mass of curlbot's Pinocchio model."""
    from robots.model import build_robot_model
    from robots.params import PAPER_ROBOT

    mass = build_robot_model(PAPER_ROBOT, geometry=False).total_mass_kg
    return RobotLimits(
        mass,
        PAPER_ROBOT.handle_distance_m,
        PAPER_ROBOT.max_wheel_speed_m_s,
        PAPER_ROBOT.traction_limit_n,
    )
