"""How the base's planar generalised force is split over the four wheels.

The planar joint's generalised force (Fx, Fy in base axes, Mz about the vertical) is what the
wheels must transmit to the ice. curlbot splits it by the least-norm split over the contact points
(x_i, y_i), all at the same distance r from the base centre:

    f_i = (Fx, Fy) / 4 + Mz / (4 r^2) (-y_i, x_i),

which sums to (Fx, Fy) and to the moment Mz, and is the split with the smallest sum of squared
forces. The traction constraint bounds sum_i |f_i| by F_m_h.
"""

from __future__ import annotations

import numpy as np

__all__ = ["wheel_forces", "wheel_force_sum"]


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
