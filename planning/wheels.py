"""The four wheels: how the base's force is split over them, what each carries, and its grip.

Split (horizontal). The planar joint's generalised force (Fx, Fy in base axes, Mz about the
vertical) is what the wheels must transmit to the ice. curlbot splits it by the least-norm split
over the contact points (x_i, y_i), all at the same distance r from the base centre:

    f_i = (Fx, Fy) / 4 + Mz / (4 r^2) (-y_i, x_i),

which sums to (Fx, Fy) and to the moment Mz, and is the split with the smallest sum of squared
forces.

Loads (vertical). The wheels also carry the rest of the support wrench at the base origin (on
the ice under the platform centre): the vertical force Fz and the moments Mx, My. Fz is the
robot's weight M g (the held stone's weight rests on the ice, not on the wheels); Mx and My hold
the static loads set by the composite centre of mass and the load transfer of the inertial
forces, which act above the ice (accelerating shifts load to the rear wheels, braking to the
front ones). Four contacts for three equations make the base statically indeterminate. curlbot
assumes a rigid chassis on four equal vertical springs (equal tyres on level ice): the
deflections, hence the loads, are then affine in the contact position, N_i = n_0 + n_x x_i +
n_y y_i, which is the least-norm solution of the three equations. For the rectangle of contacts
(+-l/2, +-w/2):

    N_i = Fz / 4 + Mx y_i / (4 (w/2)^2) - My x_i / (4 (l/2)^2).

Grip. Each wheel transmits at most mu N_i, with mu = F_m_h / (M g): the traction limit F_m_h is
read as what the four wheels transmit together at the static loads (Drake's wheels get the same
coefficient). A wheel's traction ratio is |f_i| / (mu N_i). Until a per-wheel friction model (a
split that follows the loads) exists, the split above is kept and the limit it may use is the
one its most loaded wheel allows: a plan's traction ratio is the largest of the four ratios.
With every ratio <= 1, sum_i |f_i| <= mu sum_i N_i = F_m_h follows, so the total stays within
the traction limit too.

Scrubbing. A skid-steer base has no steered wheels: when it yaws at psi' with its centre
moving along its heading, wheel i (at x_i ahead of the centre) slides sideways at
u_i = v_lat + psi' x_i, and the ice's friction on that slide acts against it. curlbot models it
as regularised Coulomb friction,

    s_i = -mu N_i u_i / sqrt(u_i^2 + v_s^2),    v_s = ``SCRUB_SLIP_M_S``,

(an assumption: rubber on ice builds its sideways friction over a slip speed of this order;
at u_i = v_s the wheel already uses 71 % of its grip sideways). The scrub forces are imposed by
the motion; the wheels' other forces are the least-norm split of what remains of the base's
force, (Fx, Fy - sum s_i, Mz - sum x_i s_i), so each wheel carries its split plus (0, s_i) and
the yawing base pays both for the turn and against the scrub (:func:`scrubbing_wheel_forces`).
With psi' = 0 and no sideways slide nothing changes.

:func:`translation_wrench` is the support wrench in closed form when the base translates without
turning (the arm held still): what the feasibility check and the braking use.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from sim.params import GRAVITY

__all__ = [
    "SCRUB_SLIP_M_S",
    "scrubbing_wheel_forces",
    "wheel_forces",
    "wheel_force_sum",
    "wheel_loads",
    "wheel_traction_ratios",
    "friction_coefficient",
    "translation_wrench",
]


SCRUB_SLIP_M_S = 0.05
"""v_s [m/s] of the scrub friction (module docstring, "Scrubbing")."""


def scrubbing_wheel_forces(
    contacts_xy: np.ndarray,
    fx,
    fy,
    mz,
    loads: Sequence[Any],
    yaw_rate,
    mu: float,
    lateral_speed=0.0,
    sqrt: Callable = np.sqrt,
) -> tuple[list, list]:
    """The wheels' forces (x parts, y parts, base axes) with the scrub of a yawing base: each
    wheel's scrub friction plus the least-norm split of the rest (module docstring).

    Args:
        contacts_xy: (4, 2) wheel contact points in the base frame [m].
        fx: The base's force along its x axis [N] (numpy arrays or CasADi expressions).
        fy: Its force along its y axis [N].
        mz: Its yaw moment [N m].
        loads: The four wheel loads N_i [N] (:func:`wheel_loads`).
        yaw_rate: The base's yaw rate psi' [rad/s].
        mu: The wheels' friction coefficient.
        lateral_speed: The base centre's sideways speed [m/s] (0 when it rolls without it).
        sqrt: The square root to use (``casadi.sqrt`` for expressions).
    """
    slip = [lateral_speed + yaw_rate * float(x) for x, _ in contacts_xy]
    scrub = [
        -mu * n * u / sqrt(u * u + SCRUB_SLIP_M_S**2) for u, n in zip(slip, loads, strict=True)
    ]
    rest_y = fy - sum(scrub)
    rest_mz = mz - sum(float(x) * si for (x, _), si in zip(contacts_xy, scrub, strict=True))
    wx, wy = wheel_forces(contacts_xy, fx, rest_y, rest_mz)
    return wx, [w + si for w, si in zip(wy, scrub, strict=True)]


def wheel_forces(contacts_xy: np.ndarray, fx, fy, mz) -> tuple[list, list]:
    """The least-norm split: lists of the four wheels' (x, y) force components [N].

    Args:
        contacts_xy: (4, 2) wheel contact points in the base frame [m].
        fx: Base x-axis force [N]; a numpy array (any shape) or a CasADi expression.
        fy: Base y-axis force [N], same kind.
        mz: Moment about the vertical [N m], same kind.
    """
    xy = np.asarray(contacts_xy, dtype=float)
    r2 = float(np.mean(np.sum(xy * xy, axis=1)))
    wx = [fx / 4.0 - mz * yi / (4.0 * r2) for _, yi in xy]
    wy = [fy / 4.0 + mz * xi / (4.0 * r2) for xi, _ in xy]
    return wx, wy


def wheel_force_sum(contacts_xy: np.ndarray, fx, fy, mz, sqrt=np.sqrt, eps: float = 0.0):
    """sum_i |f_i| [N] of the least-norm split.

    Args:
        contacts_xy: As for :func:`wheel_forces`.
        fx: As for :func:`wheel_forces`.
        fy: As for :func:`wheel_forces`.
        mz: As for :func:`wheel_forces`.
        sqrt: The square root to use (``casadi.sqrt`` for expressions).
        eps: Added under each norm [N^2], sqrt(|f|^2 + eps) >= |f|: a smooth, conservative norm.
    """
    wx, wy = wheel_forces(contacts_xy, fx, fy, mz)
    total = 0.0
    for a, b in zip(wx, wy, strict=True):
        total = total + sqrt(a * a + b * b + eps)
    return total


def _load_matrix(contacts_xy: np.ndarray) -> np.ndarray:
    """(4, 3) L with N = L (Fz, Mx, My): the least-norm loads (rigid chassis, equal springs)."""
    xy = np.asarray(contacts_xy, dtype=float)
    equations = np.vstack([np.ones(len(xy)), xy[:, 1], -xy[:, 0]])  # (Fz, Mx, My) = E N
    return equations.T @ np.linalg.inv(equations @ equations.T)


def wheel_loads(contacts_xy: np.ndarray, fz, mx, my) -> list:
    """The four wheels' normal loads N_i [N] (see the module docstring).

    Args:
        contacts_xy: (4, 2) wheel contact points in the base frame [m].
        fz: Vertical support force [N]; a numpy array (any shape) or a CasADi expression.
        mx: Support moment about the base x axis at the base origin [N m], same kind.
        my: Support moment about the base y axis at the base origin [N m], same kind.
    """
    lm = _load_matrix(contacts_xy)
    return [lm[i, 0] * fz + lm[i, 1] * mx + lm[i, 2] * my for i in range(lm.shape[0])]


def friction_coefficient(traction_limit_n: float, mass_kg: float) -> float:
    """mu = F_m_h / (M g): the wheels' friction coefficient that gives F_m_h at the static loads.

    Args:
        traction_limit_n: F_m_h [N].
        mass_kg: M, the mass the wheels carry (the robot without the stone) [kg].
    """
    return float(traction_limit_n) / (float(mass_kg) * GRAVITY)


def wheel_traction_ratios(
    contacts_xy: np.ndarray,
    wrench: Sequence[Any],
    mu: float,
    eps: float = 0.0,
    sqrt: Callable = np.sqrt,
    yaw_rate=None,
    lateral_speed=0.0,
) -> list:
    """|f_i| / (mu N_i) for the four wheels: the share of its grip each wheel's split force uses.

    Args:
        contacts_xy: (4, 2) wheel contact points in the base frame [m].
        wrench: The support wrench (Fx, Fy, Fz, Mx, My, Mz) at the base origin in base axes
            [N, N m]; numpy arrays (any common shape) or CasADi expressions.
        mu: The wheels' friction coefficient (:func:`friction_coefficient`).
        eps: Added under each force norm [N^2], as for :func:`wheel_force_sum`.
        sqrt: The square root to use (``casadi.sqrt`` for expressions).
        yaw_rate: The base's yaw rate [rad/s] to count the wheels' scrub (module docstring);
            None for the split alone.
        lateral_speed: The base centre's sideways speed [m/s], with ``yaw_rate``.
    """
    fx, fy, fz, mx, my, mz = wrench
    loads = wheel_loads(contacts_xy, fz, mx, my)
    if yaw_rate is None:
        wx, wy = wheel_forces(contacts_xy, fx, fy, mz)
    else:
        wx, wy = scrubbing_wheel_forces(
            contacts_xy, fx, fy, mz, loads, yaw_rate, mu, lateral_speed, sqrt
        )
    return [sqrt(a * a + b * b + eps) / (mu * n) for a, b, n in zip(wx, wy, loads, strict=True)]


def translation_wrench(
    mass_kg: float,
    com_m: Sequence[float],
    accel_xy: Sequence[Any],
    *,
    stone_mass_kg: float = 0.0,
    stone_xy_m: Sequence[float] = (0.0, 0.0),
    stone_com_height_m: float = 0.0,
    friction_n: float = 0.0,
    friction_dir: Sequence[float] = (1.0, 0.0),
) -> tuple:
    """The support wrench (Fx, Fy, Fz, Mx, My, Mz) at the base origin, in base axes, when the
    robot translates without turning at the base acceleration ``accel_xy``, the arm held still.

    The robot (mass M, centre of mass c) and, if held, the stone (mass m, centre of mass at
    (s_x, s_y, h_s), its weight carried by the ice, sliding friction F_s against
    ``friction_dir`` at its contact point (s_x, s_y, 0)) move as one rigid body with
    acceleration a = (a_x, a_y, 0). Newton and Euler about the base origin give

        (Fx, Fy) = (M + m) a + F_s d,   Fz = M g,
        Mx = M g c_y - (M c_z + m h_s) a_y,   My = -M g c_x + (M c_z + m h_s) a_x,
        Mz = M (c_x a_y - c_y a_x) + m (s_x a_y - s_y a_x) + F_s (s_x d_y - s_y d_x).

    Args:
        mass_kg: M [kg], the robot without the stone.
        com_m: c, its centre of mass in the base frame [m] (3,).
        accel_xy: (a_x, a_y) in base axes [m/s^2]; numpy arrays broadcast.
        stone_mass_kg: m [kg]; 0 with the stone released.
        stone_xy_m: (s_x, s_y), the stone centre in the base frame [m].
        stone_com_height_m: h_s, its centre of mass above the ice [m].
        friction_n: F_s [N].
        friction_dir: Unit direction d of the stone's motion in base axes (the friction
            opposes it).
    """
    big_m, m = float(mass_kg), float(stone_mass_kg)
    cx, cy, cz = (float(v) for v in com_m)
    sx, sy = (float(v) for v in stone_xy_m)
    dx, dy = (float(v) for v in friction_dir)
    ax, ay = (np.asarray(v, dtype=float) for v in accel_xy)
    lever = big_m * cz + m * float(stone_com_height_m)
    fs = float(friction_n)
    return (
        (big_m + m) * ax + fs * dx,
        (big_m + m) * ay + fs * dy,
        np.full(np.broadcast(ax, ay).shape, big_m * GRAVITY),
        big_m * GRAVITY * cy - lever * ay,
        -big_m * GRAVITY * cx + lever * ax,
        big_m * (cx * ay - cy * ax) + m * (sx * ay - sy * ax) + fs * (sx * dy - sy * dx),
    )
