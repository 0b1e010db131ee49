"""A planned throw as one matplotlib figure: the paths on the sheet and the limits over time.

:func:`plot_plan` takes the :class:`~planning.plan.ThrowPlan` it shows (and optionally the arm's
approach) and evaluates what it draws itself. Top: the sheet with the base path, the held stone's
path up to the release, its glide to rest after it (on the plan's ice with its spin, among the
resting stones: those it strikes are drawn with their paths, resting hollow where they stop; on
the paper's ice without spin a straight line of constant deceleration F_s_h / m), the base
footprint at the start and at the release, and the resting stones. Below,
over time [s]: base and stone speed; traction use (each wheel's force over its own grip
mu N_i, the scrub of a yawing base counted); wheel speeds against
v_mobile_max; arm joint velocities against their limits. The segments (approach, push, brake,
retract) are shaded and the release is a vertical line in every panel.

Matplotlib is imported inside the functions (Agg back-end), so ``import planning`` stays fast.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from robots.errors import InvalidParameter
from robots.params import BASE_OUTLINE_M
from robots.trajectory import Trajectory
from sim.model import glide_end
from sim.params import Stone
from sim.plot import TEAM_COLOURS, draw_sheet

if TYPE_CHECKING:
    from planning._segments import LimitSeries
    from planning.plan import ThrowPlan
    from planning.retime import RetimedSegment

__all__ = ["plot_plan", "DEFAULT_FOOTPRINT_M"]

DEFAULT_FOOTPRINT_M = BASE_OUTLINE_M[:2]
"""Base outline (length, width) in [m] (:data:`robots.params.BASE_OUTLINE_M`)."""

_SEGMENT_COLOURS = {
    "approach": "#e8e0f4",
    "push": "#dcecf9",
    "brake": "#fbe3d0",
    "retract": "#e2f2dc",
}
_BASE, _STONE, _RELEASE = "#1f4e99", "#c0392b", "#d62728"


def _footprint(ax, pose, size_m, colour: str, label: str) -> None:
    from matplotlib.patches import Polygon

    x, y, psi = pose
    half = 0.5 * np.asarray(size_m, dtype=float)
    corners = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * half
    rot = np.array([[np.cos(psi), -np.sin(psi)], [np.sin(psi), np.cos(psi)]])
    pts = corners @ rot.T + (x, y)
    ax.add_patch(Polygon(pts, closed=True, fc=colour, ec=_BASE, alpha=0.35, lw=1.0, label=label))
    nose = np.array([x, y]) + rot @ (half[0], 0.0)
    ax.plot([x, nose[0]], [y, nose[1]], color=_BASE, lw=1.0)


def _shade(ax, segments) -> None:
    for name, t0, t1 in segments:
        ax.axvspan(t0, t1, color=_SEGMENT_COLOURS.get(name, "#eeeeee"), lw=0, zorder=0)


def plot_plan(
    plan: ThrowPlan,
    path: str | os.PathLike,
    *,
    approach: RetimedSegment | None = None,
    series: LimitSeries | None = None,
    stones: Sequence[tuple[float, float, str]] = (),
    footprint_m: tuple[float, float] = DEFAULT_FOOTPRINT_M,
    title: str = "",
) -> str:
    """Write the figure of ``plan`` as a PNG and return its path.

    Args:
        plan: The planned throw (its trajectory, segments and limit series are drawn).
        path: Output file (``.png``, ``.pdf`` or ``.svg``).
        approach: The arm's approach before the push, drawn as a segment before t = 0.
        series: ``plan.series(approach=approach)`` if the caller has it already (default: it is
            evaluated here).
        stones: Resting stones (x [m], y [m], team ``own`` or ``opp``) drawn on the sheet.
        footprint_m: Base outline (length, width) in [m].
        title: Figure title (default: the release state).

    Raises:
        InvalidParameter: if a stone's team is unknown.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    for x, y, team in stones:
        if team not in ("own", "opp"):
            raise InvalidParameter("stones", (x, y, team), "team in ('own', 'opp')")
    if series is None:
        series = plan.series(approach=approach)
    segments = list(plan.segments)
    if approach is not None:
        segments.insert(0, ("approach", -approach.duration_s, 0.0))
    trajectory, stone = plan.trajectory, plan.stone
    fig = plt.figure(figsize=(12, 13.5), dpi=110)
    grid = fig.add_gridspec(5, 1, height_ratios=[1.7, 1, 1, 1, 1.2], hspace=0.32)
    _sheet_panel(fig.add_subplot(grid[0]), plan, stones, footprint_m, title)
    axes = [fig.add_subplot(grid[i]) for i in range(1, 5)]
    t_start = min(float(series.t[0]), float(trajectory.t[0]))
    t_end = max(float(series.t[-1]), float(trajectory.t[-1]))
    for a in axes[1:]:
        a.sharex(axes[0])
    for a in axes:
        _shade(a, segments)
        a.axvline(trajectory.release_time_s, color=_RELEASE, lw=1.0, ls="--")
        a.grid(alpha=0.3)
        a.set_xlim(t_start, t_end)
    speed, traction, wheels, joints = axes
    _speed_panel(speed, trajectory, series, stone, t_end, segments)
    _traction_panel(traction, series)
    _wheel_panel(wheels, series, t_start)
    _joint_panel(joints, series, t_start, segments)
    for a in axes[:-1]:
        plt.setp(a.get_xticklabels(), visible=False)
    out = os.fspath(path)
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out


def _sheet_panel(ax, plan: ThrowPlan, stones, footprint_m, title: str) -> None:
    """The sheet: base path and footprints, the held stone's path, its glide and rest."""
    from matplotlib.patches import Circle

    trajectory, stone, sheet = plan.trajectory, plan.stone, plan.sheet
    rel = trajectory.release
    glide_time, glide_xy, struck = _glide(plan, stones)
    rest_xy = (float(glide_xy[-1, 0]), float(glide_xy[-1, 1]))
    draw_sheet(ax, sheet)
    for x, y, team in stones:
        ax.add_patch(Circle((x, y), stone.radius_m, fc=TEAM_COLOURS[team], ec="k", lw=0.6))
    for (_, _, team), path in zip(stones, struck, strict=True):
        if path is not None:  # a struck stone: its path and where it rests (hollow)
            ax.plot(*path.T, color=TEAM_COLOURS[team], lw=1.0, ls=":")
            ax.add_patch(Circle(path[-1], stone.radius_m, fc="none", ec=TEAM_COLOURS[team], lw=1.2))
    m = trajectory.release_index
    base_xy = trajectory.base_pose[:, :2]
    ax.plot(*base_xy.T, color=_BASE, lw=5.0, alpha=0.45, solid_capstyle="butt", label="base centre")
    stop = base_xy[-1]
    ax.plot(*stop, marker="|", ms=14, mew=2.0, color=_BASE)
    ax.annotate(
        f"base stops\nx = {stop[0]:.2f} m",
        stop,
        xytext=(0, 14),
        textcoords="offset points",
        ha="center",
        fontsize=8,
        color=_BASE,
    )
    _footprint(ax, trajectory.base_pose[0], footprint_m, "#9db7e0", "base at the start")
    _footprint(ax, trajectory.base_pose[m], footprint_m, "#f3b7b0", "base at the release")
    held = trajectory.stone_xy
    ax.plot(held[:, 0], held[:, 1], color=_STONE, lw=1.4, label="stone, pushed")
    ax.plot(*glide_xy.T, color=_STONE, lw=1.2, ls="--", label="stone, gliding")
    ax.add_patch(Circle(held[0], stone.radius_m, fc="none", ec=_STONE, lw=1.0, ls=":"))
    ax.add_patch(Circle((rel.x_m, rel.y_m), stone.radius_m, fc="none", ec=_STONE, lw=1.2))
    ax.add_patch(Circle(rest_xy, stone.radius_m, fc=_STONE, ec="k", lw=0.8, zorder=5))
    t_rel = trajectory.release_time_s
    ax.annotate(
        f"release\nt = {t_rel:.2f} s",
        (rel.x_m, rel.y_m),
        xytext=(0, -30),
        textcoords="offset points",
        ha="center",
        fontsize=8,
        color=_RELEASE,
    )
    ax.annotate(
        f"rest ({rest_xy[0]:.2f}, {rest_xy[1]:.2f}) m\nt = {t_rel + glide_time:.1f} s",
        rest_xy,
        xytext=(-70, -8),
        textcoords="offset points",
        ha="right",
        va="top",
        fontsize=8,
        arrowprops=dict(arrowstyle="-", color="#555", lw=0.6),
        bbox=dict(fc="white", ec="none", alpha=0.85, pad=1.5),
    )
    ax.legend(loc="upper center", bbox_to_anchor=(0.62, 0.95), fontsize=7, ncol=3, framealpha=0.9)
    ax.set_title(title or _default_title(plan), fontsize=10)


def _glide(plan: ThrowPlan, stones) -> tuple[float, np.ndarray, list[np.ndarray | None]]:
    """The released stone's glide to rest on the plan's ice with its spin, among the resting
    ``stones``: its duration [s], the thrown stone's path (K, 2) [m] (its last point its rest)
    and, per resting stone, its path if it was struck (else None)."""
    if not stones:
        track = plan.glide_track()  # None: the paper's ice without spin, a straight glide
        if track is not None:
            return float(track.t_s[-1]), np.asarray(track.xy), []
        rel, stone = plan.trajectory.release, plan.stone
        rest = glide_end(rel.x_m, rel.y_m, rel.speed_m_s, rel.heading_rad, stone)
        return rel.speed_m_s / stone.deceleration_m_s2, np.array([[rel.x_m, rel.y_m], rest]), []
    layout = np.array([(x, y) for x, y, _ in stones], dtype=float)
    result = plan.glide(layout)
    times = np.linspace(0.0, float(result.rest_time_s), 600)
    paths = result.sample(times)
    moved = np.hypot(*(paths[-1, 1:] - layout).T) > 0.0
    struck = [paths[:, k + 1] if moved[k] else None for k in range(len(layout))]
    return float(result.rest_time_s), paths[:, 0], struck


def _default_title(plan: ThrowPlan) -> str:
    r = plan.trajectory.release
    return (
        f"curlbot plan: release at ({r.x_m:.3f}, {r.y_m:.3f}) m, U0 = {r.speed_m_s:.4f} m/s, "
        f"phi0 = {r.heading_rad:.4f} rad, omega0 = {plan.throw.spin:+.2f} rad/s at "
        f"t = {plan.trajectory.release_time_s:.2f} s ({plan.ice} ice)"
    )


def _speed_panel(
    sp, trajectory: Trajectory, series: LimitSeries, stone: Stone, t_end: float, segments
) -> None:
    """Base speed, the held stone's speed and its glide after the release."""
    rel, t_rel = trajectory.release, trajectory.release_time_s
    glide_time = rel.speed_m_s / stone.deceleration_m_s2
    base_v = trajectory.base_velocity
    if base_v is None:
        base_v = np.gradient(trajectory.base_pose, trajectory.t, axis=0)
    sp.plot(trajectory.t, np.hypot(base_v[:, 0], base_v[:, 1]), color=_BASE, label="base")
    held_speed = np.where(series.held, series.stone_speed_m_s, np.nan)
    sp.plot(series.t, held_speed, color=_STONE, label="stone (held)")
    tg = np.linspace(t_rel, min(t_end, t_rel + glide_time), 50)
    sp.plot(
        tg,
        rel.speed_m_s - stone.deceleration_m_s2 * (tg - t_rel),
        color=_STONE,
        ls="--",
        label=f"stone (gliding, rest at t = {t_rel + glide_time:.1f} s)",
    )
    sp.set_ylabel("speed [m/s]")
    sp.legend(loc="upper left", fontsize=7)
    sp.annotate(
        f"U0 = {rel.speed_m_s:.3f} m/s",
        (t_rel, rel.speed_m_s),
        xytext=(-6, -2),
        textcoords="offset points",
        ha="right",
        va="top",
        fontsize=8,
        color=_RELEASE,
    )
    for name, t0, t1 in segments:
        sp.annotate(
            name,
            (0.5 * (t0 + t1), 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(0, 3),
            textcoords="offset points",
            ha="center",
            fontsize=8,
        )


def _traction_panel(tr, series: LimitSeries) -> None:
    """Each wheel's force over its own grip, |f_i| / (mu N_i) (its own friction cone: 1), the
    most loaded one's largest value marked."""
    from robots.params import WHEEL_NAMES

    t, traction = series.t, series.traction_ratio
    colours = ("#5b3f8c", "#9c6ade", "#2f7d5b", "#7fbf9f")
    for k, name in enumerate(WHEEL_NAMES):
        label = name.replace("_", " ")
        tr.plot(t, series.wheel_traction_ratio[:, k], color=colours[k % 4], lw=1.0, label=label)
    tr.axhline(1.0, color="k", lw=1.0, ls=":")
    tr.set_ylim(0.0, 1.15)
    tr.set_ylabel("wheel force / mu N_i\n(each wheel's cone)")
    tr.legend(loc="lower right", fontsize=7, ncol=2)
    i_max = int(np.argmax(traction))
    tr.annotate(
        f"max {traction[i_max]:.3f}",
        (t[i_max], traction[i_max]),
        xytext=(4, 4),
        textcoords="offset points",
        fontsize=8,
    )


def _wheel_panel(wh, series: LimitSeries, t_start: float) -> None:
    """Left and right wheel rolling speeds against the wheel-speed limit."""
    t, wheels, limit = series.t, series.wheel_speed_m_s, float(series.wheel_speed_limit_m_s)
    wh.plot(t, wheels[:, 0], color="#2a9d8f", label="left wheels")
    wh.plot(t, wheels[:, 1], color="#e76f51", ls="--", label="right wheels")
    for sign in (1.0, -1.0):
        wh.axhline(sign * limit, color="k", lw=1.0, ls=":")
    wh.set_ylim(-1.1 * limit, 1.1 * limit)
    wh.set_ylabel("wheel speed [m/s]")
    wh.legend(loc="lower left", fontsize=7, ncol=2)
    wh.annotate(
        f"limit {limit:g} m/s", (t_start, limit), xytext=(4, -12), textcoords="offset points",
        fontsize=7,
    )  # fmt: skip


def _joint_panel(jv, series: LimitSeries, t_start: float, segments) -> None:
    """Arm joint velocities against their limits, and the legend of the time panels."""
    import matplotlib
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    t, dq = series.t, series.arm_dq_rad_s
    dq_limit = np.asarray(series.arm_velocity_limit_rad_s, dtype=float)
    colours = matplotlib.color_sequences["tab10"]
    for j in range(dq.shape[1]):
        jv.plot(t, dq[:, j], color=colours[j], lw=1.1, label=f"joint {j + 1}")
    for lim in np.unique(np.round(dq_limit, 9)):
        for sign in (1.0, -1.0):
            jv.axhline(sign * lim, color="k", lw=0.8, ls=":")
        jv.annotate(
            f"limit {lim:.3f} rad/s", (t_start, lim), xytext=(4, 2), textcoords="offset points",
            fontsize=7,
        )  # fmt: skip
    jv.set_ylim(-1.25 * dq_limit.max(), 1.25 * dq_limit.max())
    jv.set_ylabel("arm joint velocity [rad/s]")
    jv.set_xlabel("time [s] (0: start of the push)")
    handles: list[Any] = [
        Line2D([], [], color=colours[j], label=f"joint {j + 1}") for j in range(dq.shape[1])
    ]
    handles += [Patch(fc=_SEGMENT_COLOURS.get(n, "#eeeeee"), label=n) for n, _, _ in segments]
    handles.append(Line2D([], [], color=_RELEASE, ls="--", label="release"))
    jv.legend(
        handles=handles,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.28),
        ncol=6,
        fontsize=7,
        frameon=False,
    )
