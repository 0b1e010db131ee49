"""Stone layouts the project's commands start from."""

from __future__ import annotations

__all__ = ["DEFAULT_LAYOUT", "GUARDED_LAYOUT"]

DEFAULT_LAYOUT: tuple[tuple[float, float, str], ...] = (
    (9.15, 0.35, "opp"),
    (9.75, -0.25, "opp"),
    (8.6, 0.45, "own"),
)
"""Stones (x [m], y [m], team) in and around the house of the paper's sheet: the demo's layout
and the studio's first one."""

GUARDED_LAYOUT: tuple[tuple[float, float, str], ...] = (
    (9.4, 0.0, "opp"),
    (7.6, 0.0, "opp"),
    (7.6, 0.25, "opp"),
)
"""The opponent's stone on the button behind two of its guards, 1.8 m in front of it (x [m],
y [m], team; the paper's sheet): every straight path the robot can release to the button meets
a guard, so on the paper's ice no throw of the robot's scores; on the ``paper_curl`` ice a stone
released with spin from the right curls around the guards onto the button (the demo's layout)."""
