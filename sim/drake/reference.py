"""A reference push for the Drake scene that needs no optimiser: constant acceleration, straight.

The base starts at rest at the start-line state (eq 31), drives straight along phi0 with the
constant acceleration a = U0^2 / (2 d) that reaches U0 at the throw-line state (eq 30) after the
push length d = (x0 - l_start) / cos(phi0), releases, and brakes at a constant deceleration to
rest. The arm holds the grasp configuration of :func:`robots.ik.grasp_configuration` throughout.
Each segment is quadratic in time, so the trajectory's cubic Hermite interpolation reproduces
it exactly. It exercises the contact simulation independently of the planner (which is above
``sim`` in the layers).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from robots._validate import positive
from robots.errors import InfeasibleThrow
from robots.params import PAPER_ROBOT, RobotSpec
from robots.trajectory import ReleaseState, Trajectory
from sim.params import PAPER_SHEET, Sheet
from sim.throw import Throw

__all__ = ["straight_push_trajectory", "grasp_arm_angles"]


@lru_cache(maxsize=8)
def _grasp(spec: RobotSpec) -> tuple[float, ...]:
    from robots.ik import grasp_configuration
    from robots.model import build_robot_model

    return tuple(grasp_configuration(build_robot_model(spec, geometry=False)).arm_angles_rad)


def grasp_arm_angles(spec: RobotSpec = PAPER_ROBOT) -> np.ndarray:
    """The arm angles [rad] (joints 1..6) that hold the handle l_b-h ahead of the base."""
    return np.array(_grasp(spec))


def straight_push_trajectory(
    throw: Throw,
    *,
    spec: RobotSpec = PAPER_ROBOT,
    sheet: Sheet = PAPER_SHEET,
    brake_m_s2: float = 1.0,
    samples: int = 40,
) -> Trajectory:
    """The constant-acceleration push that releases the stone in the state ``throw``.

    Args:
        throw: Release state; the stone must move towards +x from the start line.
        spec: Platform parameters (l_b-h, the grasp).
        sheet: Sheet (start line).
        brake_m_s2: Deceleration [m/s^2] of the base after the release.
        samples: Samples of the push (the braking gets half as many).

    Raises:
        InfeasibleThrow: ``"heading"`` if cos(phi0) <= 0, ``"release_beyond_start_line"`` if
            x0 is not beyond the start line, ``"speed"`` if U0 = 0.
    """
    positive("brake_m_s2", brake_m_s2)
    u = np.array([math.cos(throw.heading), math.sin(throw.heading)])
    if u[0] <= 0.0:
        raise InfeasibleThrow("heading", abs(throw.heading), 0.5 * math.pi, "push towards +x")
    if throw.x0 <= sheet.start_line_m:
        raise InfeasibleThrow("release_beyond_start_line", throw.x0, sheet.start_line_m)
    if throw.speed <= 0.0:
        raise InfeasibleThrow("speed", throw.speed, 0.0, "a push needs a release speed > 0")
    d = (throw.x0 - sheet.start_line_m) / u[0]
    speed = throw.speed
    accel, push_s = speed * speed / (2.0 * d), 2.0 * d / speed
    tp = np.linspace(0.0, push_s, int(samples) + 1)
    tb = np.linspace(0.0, speed / brake_m_s2, int(samples) // 2 + 1)[1:]
    t = np.concatenate([tp, push_s + tb])
    travel = np.concatenate([0.5 * accel * tp**2, d + speed * tb - 0.5 * brake_m_s2 * tb**2])
    rate = np.concatenate([accel * tp, speed - brake_m_s2 * tb])
    stone_xy = np.array([throw.x0, throw.y0]) + (travel[:, None] - d) * u
    base = np.column_stack([stone_xy - spec.handle_distance_m * u, np.full(t.size, throw.heading)])
    base_rate = np.column_stack([rate[:, None] * u, np.zeros(t.size)])
    arm = np.tile(grasp_arm_angles(spec), (t.size, 1))
    release = ReleaseState(throw.x0, throw.y0, speed, throw.heading)
    return Trajectory(
        t, base, arm, stone_xy[: tp.size], push_s, release, base_rate, np.zeros_like(arm)
    )
