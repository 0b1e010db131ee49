"""Argument checks shared by planning's public functions."""

from __future__ import annotations

from typing import Any

from robots.errors import InvalidParameter
from sim.throw import Throw


def require_throw(value: Any, name: str = "throw") -> Throw:
    """``value`` if it is a :class:`sim.throw.Throw`; otherwise ``InvalidParameter`` naming it."""
    if not isinstance(value, Throw):
        raise InvalidParameter(name, type(value).__name__, "a sim.Throw(x0, y0, speed, heading)")
    return value
