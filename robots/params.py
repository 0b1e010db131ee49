"""Platform parameters of the robot (Table I, platform part) as frozen, validated dataclasses.

All lengths in [m], speeds in [m/s], forces in [N], masses in [kg], angles in [rad]. The base
frame B has its origin on the ice under the platform centre, +x forward, +y to the left, +z up.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from robots._validate import finite, non_negative, positive
from robots.errors import InvalidParameter

__all__ = ["RobotSpec", "StonePayload", "PAPER_ROBOT", "WHEEL_NAMES", "BASE_OUTLINE_M"]

BASE_OUTLINE_M = (0.625, 0.58, 0.245)
"""Outer envelope (length, width, height) [m] of the modelled base: wheelbase + wheel diameter
(0.45 + 0.175), track + wheel width (0.43 + 0.15), deck height (robots/assets/scout_mini)."""

WHEEL_NAMES = ("front_left", "front_right", "rear_left", "rear_right")
"""The four wheels, in the order every per-wheel array of curlbot uses."""

_WHEEL_SIGNS = np.array([[1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0]])


def _vector3(name: str, value: Any) -> tuple[float, float, float]:
    """Return ``value`` as a tuple of three finite floats, or raise :class:`InvalidParameter`."""
    if isinstance(value, str | bytes) or not isinstance(value, Sequence | np.ndarray):
        raise InvalidParameter(name, value, "a sequence of 3 finite numbers")
    if len(value) != 3:
        raise InvalidParameter(name, value, "a sequence of 3 finite numbers", f"got {len(value)}")
    return tuple(finite(f"{name}[{i}]", x) for i, x in enumerate(value))  # type: ignore[return-value]


@dataclass(frozen=True)
class RobotSpec:
    """The mobile manipulator's platform parameters.

    Attributes:
        wheelbase_m: Longitudinal wheel track l_mobile (front to rear axle) in [m].
        track_width_m: Transverse wheel track w_mobile (left to right wheel centre) in [m].
        max_wheel_speed_m_s: Maximum platform (wheel) speed v_mobile_max in [m/s].
        traction_limit_n: F_m_h, read as the total horizontal force the four wheels can
            transmit to the ice, in [N] (docs/design.md, section 4).
        handle_distance_m: l_b-h, horizontal distance from the platform centre to the stone
            centre while the stone is held, in [m].
        handle_height_m: Height of the grasped handle point above the ice in [m] (assumption,
            see robots/README.md).
        rolling_resistance_n: Total rolling resistance force of the four wheels in [N],
            opposing the motion; default 0.
        arm_mount_xyz_m: Position of the arm's root link in the base frame B, in [m].
        arm_mount_yaw_rad: Rotation of the arm's root link about B's z axis in [rad].
    """

    wheelbase_m: float
    track_width_m: float
    max_wheel_speed_m_s: float
    traction_limit_n: float
    handle_distance_m: float
    handle_height_m: float = 0.12
    rolling_resistance_n: float = 0.0
    arm_mount_xyz_m: tuple[float, float, float] = (0.1, 0.0, 0.245)
    arm_mount_yaw_rad: float = 0.0

    def __post_init__(self) -> None:
        for name in (
            "wheelbase_m",
            "track_width_m",
            "max_wheel_speed_m_s",
            "traction_limit_n",
            "handle_distance_m",
            "handle_height_m",
        ):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        rolling = non_negative("rolling_resistance_n", self.rolling_resistance_n)
        if rolling >= self.traction_limit_n:
            raise InvalidParameter(
                "rolling_resistance_n",
                self.rolling_resistance_n,
                f"< traction_limit_n = {self.traction_limit_n:g}",
                "the wheels could not overcome it",
            )
        object.__setattr__(self, "rolling_resistance_n", rolling)
        mount = _vector3("arm_mount_xyz_m", self.arm_mount_xyz_m)
        if abs(mount[0]) > 0.5 * self.wheelbase_m:
            raise InvalidParameter(
                "arm_mount_xyz_m[0]",
                mount[0],
                f"|x| <= wheelbase_m / 2 = {0.5 * self.wheelbase_m:g}",
            )
        if abs(mount[1]) > 0.5 * self.track_width_m:
            raise InvalidParameter(
                "arm_mount_xyz_m[1]",
                mount[1],
                f"|y| <= track_width_m / 2 = {0.5 * self.track_width_m:g}",
            )
        if mount[2] <= 0.0:
            raise InvalidParameter("arm_mount_xyz_m[2]", mount[2], "> 0 (above the ice)")
        object.__setattr__(self, "arm_mount_xyz_m", mount)
        object.__setattr__(
            self, "arm_mount_yaw_rad", finite("arm_mount_yaw_rad", self.arm_mount_yaw_rad)
        )

    @property
    def wheel_contact_points_in_base(self) -> np.ndarray:
        """Wheel-ice contact points in the base frame B, (4, 3) in [m], rows in WHEEL_NAMES order.

        The contact of each wheel is the point on the ice (z = 0) under its centre:
        (+-wheelbase/2, +-track_width/2, 0).
        """
        xy = _WHEEL_SIGNS * (0.5 * self.wheelbase_m, 0.5 * self.track_width_m)
        return np.column_stack([xy, np.zeros(4)])

    @property
    def stone_center_in_base(self) -> np.ndarray:
        """Held stone's centre on the ice in the base frame B, (3,) in [m]: (l_b-h, 0, 0)."""
        return np.array([self.handle_distance_m, 0.0, 0.0])

    @property
    def handle_position_in_base(self) -> np.ndarray:
        """Grasped handle point in the base frame B, (3,) in [m]: (l_b-h, 0, handle height)."""
        return np.array([self.handle_distance_m, 0.0, self.handle_height_m])


@dataclass(frozen=True)
class StonePayload:
    """A held stone, modelled as a solid cylinder standing on the ice under the handle.

    Attributes:
        mass_kg: Stone mass in [kg].
        radius_m: Stone radius in [m].
        height_m: Height of the stone's body (the cylinder) in [m]; it must stay below the
            handle (checked when the model is built).
    """

    mass_kg: float
    radius_m: float
    height_m: float = 0.08

    def __post_init__(self) -> None:
        for name in ("mass_kg", "radius_m", "height_m"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))

    @property
    def rotational_inertia_kg_m2(self) -> np.ndarray:
        """Inertia about the centre of mass, (3, 3) in [kg m^2], cylinder axis along z."""
        m, r, h = self.mass_kg, self.radius_m, self.height_m
        transverse = m * (3.0 * r * r + h * h) / 12.0
        return np.diag([transverse, transverse, 0.5 * m * r * r])


PAPER_ROBOT = RobotSpec(
    wheelbase_m=0.45,
    track_width_m=0.43,
    max_wheel_speed_m_s=2.7,
    traction_limit_n=50.0,
    handle_distance_m=0.4,
)
"""The paper's platform (Table I), with curlbot's documented choices for the rest."""
