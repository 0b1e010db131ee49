"""Stone layouts the project's commands start from."""

from __future__ import annotations

__all__ = ["DEFAULT_LAYOUT"]

DEFAULT_LAYOUT: tuple[tuple[float, float, str], ...] = (
    (9.15, 0.35, "opp"),
    (9.75, -0.25, "opp"),
    (8.6, 0.45, "own"),
)
"""Stones (x [m], y [m], team) in and around the house of the paper's sheet: the demo's layout
and the studio's first one."""
