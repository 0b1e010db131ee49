"""Vectors for pydrake's Eigen arguments, typed to get past a defect of pydrake's type stubs.

pydrake's stubs annotate a fixed-size Eigen vector parameter (a position, a spatial velocity, a
bushing's stiffness) as ``numpy.ndarray[numpy.float64[3, 1]]``. With numpy 2's typing that reads
as an array whose *shape* type is ``float64``, which no list, tuple or numpy array is, while
pydrake itself takes any sequence of floats. :func:`vec` builds the float64 array pydrake would
convert the sequence to anyway and types it ``Any`` for those calls alone; every other argument
of the call is still checked against the stubs.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["vec"]


def vec(values: ArrayLike) -> Any:
    """``values`` as a float64 numpy array, for a pydrake parameter typed as an Eigen vector.

    Args:
        values: The vector's components (e.g. a position in [m]).

    Returns:
        ``np.asarray(values, dtype=float)``.
    """
    return np.asarray(values, dtype=float)
