"""Matplotlib drawings of the sheet, the house, stone paths and rest positions.

Matplotlib is imported inside the functions (with the non-interactive Agg back-end when no
figure is passed in), so ``import sim`` stays fast.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from sim.markings import ICE_COLOUR, sheet_markings
from sim.params import PAPER_SHEET, PAPER_STONE, Sheet, Stone

__all__ = ["draw_sheet", "draw_stones", "plot_shot"]

TEAM_COLOURS = {"own": "#d62728", "opp": "#e6b800", None: "#7f7f7f"}
"""Face colour of a stone by team (thrower's team red, opponent yellow, unknown grey)."""


def draw_sheet(ax, sheet: Sheet = PAPER_SHEET) -> None:
    """Draw the ice, side lines, centre line, start/throw/tee/back lines and the house rings
    (:func:`sim.markings.sheet_markings`)."""
    from matplotlib.patches import Circle, Rectangle

    marks = sheet_markings(sheet)
    hw = sheet.half_width_m
    ax.add_patch(
        Rectangle((0.0, -hw), sheet.length_m, sheet.width_m, fc=ICE_COLOUR, ec="k", lw=1.2)
    )
    for ring in marks.rings:
        ax.add_patch(
            Circle(marks.house_center_xy_m, ring.radius_m, fc=ring.colour, ec="#555", lw=0.6)
        )
    for line in marks.cross_lines[1:]:  # the bottom line is the ice's edge
        ax.plot([line.x_m] * 2, [-hw, hw], color="#333" if line.name != "tee" else "#777", lw=0.8)
        ax.annotate(
            line.name, (line.x_m, hw), xytext=(0, 3), textcoords="offset points", ha="center",
            fontsize=7,
        )  # fmt: skip
    ax.plot([0.0, sheet.length_m], [0.0, 0.0], color="#777", lw=0.5, ls="--")
    ax.set_xlim(-0.2, sheet.length_m + 0.2)
    ax.set_ylim(-hw - 0.25, hw + 0.3)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m] (towards the house)")
    ax.set_ylabel("y [m]")


def draw_stones(
    ax,
    final_xy: np.ndarray,
    in_play: Sequence[bool] | np.ndarray,
    teams: Sequence[str | None] | None = None,
    paths: Sequence[np.ndarray] = (),
    starts_xy: np.ndarray | None = None,
    stone: Stone = PAPER_STONE,
) -> None:
    """Draw each stone's path, its start (hollow) and its rest position (filled; out of play
    stones hatched), labelled with its index (0 is the thrown stone)."""
    from matplotlib.patches import Circle

    final_xy = np.asarray(final_xy, dtype=float).reshape(-1, 2)
    teams = list(teams) if teams is not None else [None] * len(final_xy)
    for i, path in enumerate(paths):
        path = np.asarray(path, dtype=float)
        colour = TEAM_COLOURS.get(teams[i], TEAM_COLOURS[None])
        ax.plot(path[:, 0], path[:, 1], color=colour, lw=1.0, alpha=0.9)
    if starts_xy is not None:
        for i, (x, y) in enumerate(np.asarray(starts_xy, dtype=float).reshape(-1, 2)):
            colour = TEAM_COLOURS.get(teams[i], TEAM_COLOURS[None])
            ax.add_patch(Circle((x, y), stone.radius_m, fc="none", ec=colour, lw=0.8, ls=":"))
    for i, (x, y) in enumerate(final_xy):
        colour = TEAM_COLOURS.get(teams[i], TEAM_COLOURS[None])
        hatch = None if in_play[i] else "////"
        ax.add_patch(
            Circle((x, y), stone.radius_m, fc=colour, ec="k", lw=0.8, hatch=hatch, zorder=5)
        )
        ax.annotate(str(i), (x, y), ha="center", va="center", fontsize=7, zorder=6)
    from matplotlib.patches import Patch

    handles = [
        Patch(fc=TEAM_COLOURS[t], ec="k", label=label)
        for t, label in (("own", "thrower's team"), ("opp", "opponent"))
        if t in teams
    ]
    handles.append(Patch(fc="white", ec="k", hatch="////", label="out of play"))
    handles.append(Patch(fc="none", ec="k", ls=":", label="start"))
    ax.legend(handles=handles, loc="lower left", fontsize=7, ncol=len(handles), framealpha=0.8)


def plot_shot(
    path: str,
    final_xy: np.ndarray,
    in_play: Sequence[bool] | np.ndarray,
    *,
    teams: Sequence[str | None] | None = None,
    paths: Sequence[np.ndarray] = (),
    starts_xy: np.ndarray | None = None,
    title: str = "",
    sheet: Sheet = PAPER_SHEET,
    stone: Stone = PAPER_STONE,
) -> str:
    """Write a PNG of the sheet with the stones' paths and rest positions; return the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    aspect = sheet.width_m / sheet.length_m
    fig, ax = plt.subplots(figsize=(12, max(12 * aspect + 1.2, 2.6)), dpi=120)
    draw_sheet(ax, sheet)
    draw_stones(ax, final_xy, in_play, teams, paths, starts_xy, stone)
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
