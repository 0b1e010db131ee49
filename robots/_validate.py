"""Small validators shared by the parameter dataclasses of every layer."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from robots.errors import InvalidParameter


def refuse_first(name: str, array: np.ndarray, bad: np.ndarray, bound: str) -> None:
    """Raise :class:`InvalidParameter` naming the first entry of ``array`` where ``bad`` (a
    boolean array of its shape) holds, with its index (``name[i, j]``; ``name`` alone for a
    0-d array) and value, against ``bound``; nothing if none is bad."""
    if bad.any():
        at = np.unravel_index(int(np.argmax(bad)), array.shape)
        where = f"{name}[{', '.join(map(str, at))}]" if array.ndim else name
        raise InvalidParameter(where, float(array[at]), bound)


def finite(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise :class:`InvalidParameter` if it is not finite."""
    try:
        x = float(value)
    except (TypeError, ValueError) as e:
        raise InvalidParameter(name, value, "a finite real number") from e
    if not math.isfinite(x):
        raise InvalidParameter(name, value, "a finite real number")
    return x


def positive(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise unless it is finite and > 0."""
    x = finite(name, value)
    if x <= 0.0:
        raise InvalidParameter(name, value, "> 0")
    return x


def non_negative(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise unless it is finite and >= 0."""
    x = finite(name, value)
    if x < 0.0:
        raise InvalidParameter(name, value, ">= 0")
    return x


def in_range(name: str, value: Any, low: float, high: float) -> float:
    """Return ``value`` as a float, or raise unless ``low <= value <= high``."""
    x = finite(name, value)
    if not low <= x <= high:
        raise InvalidParameter(name, value, f"in [{low:g}, {high:g}]")
    return x
