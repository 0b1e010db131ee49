"""Conversion of command results to JSON types."""

from __future__ import annotations

import math
from typing import Any

from robots.errors import CurlbotError


def json_safe(value: Any) -> Any:
    """``value`` with numpy scalars and arrays, tuples and paths as JSON types.

    Raises:
        CurlbotError: if a float is NaN or infinite (a result must never carry one).
    """
    if hasattr(value, "tolist"):
        value = value.tolist()
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        raise CurlbotError(f"internal error: non-finite value {value!r} in the result")
    if hasattr(value, "__fspath__"):
        return str(value)
    return value
