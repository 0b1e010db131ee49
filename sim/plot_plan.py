"""A planned throw as one matplotlib figure: the paths on the sheet and the limits over time.

The figure takes what a robot executes (a :class:`robots.trajectory.Trajectory`) and plain
arrays of the limit quantities, so it does not depend on the planner. Top: the sheet with the
base path, the held stone's path up to the release, its glide to rest after it (straight line,
constant deceleration F_s_h / m) and the base footprint at the start and at the release. Below,
over time [s]: base and stone speed; traction use (ratio to F_m_h); wheel speeds against
v_mobile_max; arm joint velocities against their limits. The segments (approach, push, brake,
retract) are shaded and the release is a vertical line in every panel.

Matplotlib is imported inside the function (Agg back-end), so ``import sim`` stays fast.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

from robots.errors import InvalidParameter
from robots.trajectory import Trajectory
from sim.model import glide_end
from sim.params import PAPER_SHEET, PAPER_STONE, Sheet, Stone
from sim.plot import draw_sheet

__all__ = ["plot_plan", "DEFAULT_FOOTPRINT_M"]

DEFAULT_FOOTPRINT_M = (0.625, 0.58)
"""Base outline (length, width) in [m]: wheelbase + wheel diameter, track + wheel width of the
SCOUT-mini-class base (robots/assets/scout_mini/README.md)."""

_SEGMENT_COLOURS = {
    "approach": "#e8e0f4",
    "push": "#dcecf9",
    "brake": "#fbe3d0",
    "retract": "#e2f2dc",
}
_BASE, _STONE, _RELEASE = "#1f4e99", "#c0392b", "#d62728"


def _as(name: str, value, shape: tuple) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.ndim != len(shape) or any(
        s is not None and s != n for s, n in zip(shape, a.shape, strict=True)
    ):
        raise InvalidParameter(name, f"array of shape {a.shape}", f"shape {shape}")
    return a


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
    path: str | os.PathLike,
    trajectory: Trajectory,
    segments: Sequence[tuple[str, float, float]],
    *,
    t_s,
    traction_ratio,
    wheel_speed_m_s,
    wheel_speed_limit_m_s: float,
    arm_dq_rad_s,
    arm_velocity_limit_rad_s,
    stone_speed_m_s=None,
    sheet: Sheet = PAPER_SHEET,
    stone: Stone = PAPER_STONE,
    footprint_m: tuple[float, float] = DEFAULT_FOOTPRINT_M,
    title: str = "",
) -> str:
    """Write the figure of a planned throw as a PNG and return its path.

    Args:
        path: Output file (``.png``).
        trajectory: The planned time series with its release.
        segments: (name, start [s], end [s]) of each segment, in time order.
        t_s: Sample times [s] of the limit quantities, shape (K,), non-decreasing (may start
            before 0 with an approach).
        traction_ratio: Sum of the wheel-force norms over the traction limit, shape (K,).
        wheel_speed_m_s: Left and right wheel rolling speeds [m/s], shape (K, 2).
        wheel_speed_limit_m_s: v_mobile_max in [m/s].
        arm_dq_rad_s: Arm joint velocities [rad/s], shape (K, 6).
        arm_velocity_limit_rad_s: Their limits [rad/s], shape (6,).
        stone_speed_m_s: The held stone's speed [m/s] at ``t_s``, NaN where it is not held;
            default: finite differences of ``trajectory.stone_xy``.
        sheet: Sheet geometry.
        stone: Stone radius and deceleration (for the glide).
        footprint_m: Base outline (length, width) in [m].
        title: Figure title.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.artist import Artist
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Patch

    t = _as("t_s", t_s, (None,))
    k = t.shape[0]
    traction = _as("traction_ratio", traction_ratio, (k,))
    wheels = _as("wheel_speed_m_s", wheel_speed_m_s, (k, 2))
    dq = _as("arm_dq_rad_s", arm_dq_rad_s, (k, None))
    dq_limit = _as("arm_velocity_limit_rad_s", arm_velocity_limit_rad_s, (dq.shape[1],))
    rel = trajectory.release
    t_rel = trajectory.release_time_s
    glide_time = rel.speed_m_s / stone.deceleration_m_s2
    rest = glide_end(rel.x_m, rel.y_m, rel.speed_m_s, rel.heading_rad, stone)
    rest_xy = (float(rest[0]), float(rest[1]))

    fig = plt.figure(figsize=(12, 13.5), dpi=110)
    grid = fig.add_gridspec(5, 1, height_ratios=[1.7, 1, 1, 1, 1.2], hspace=0.32)

    # --- the sheet ---------------------------------------------------------------------------
    ax = fig.add_subplot(grid[0])
    draw_sheet(ax, sheet)
    m = trajectory.release_index
    base_xy = trajectory.base_pose[:, :2]
    ax.plot(
        base_xy[:, 0],
        base_xy[:, 1],
        color=_BASE,
        lw=5.0,
        alpha=0.45,
        solid_capstyle="butt",
        label="base centre",
    )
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
    ax.plot(
        [rel.x_m, rest_xy[0]],
        [rel.y_m, rest_xy[1]],
        color=_STONE,
        lw=1.2,
        ls="--",
        label="stone, gliding",
    )
    ax.add_patch(Circle(held[0], stone.radius_m, fc="none", ec=_STONE, lw=1.0, ls=":"))
    ax.add_patch(Circle((rel.x_m, rel.y_m), stone.radius_m, fc="none", ec=_STONE, lw=1.2))
    ax.add_patch(Circle(rest_xy, stone.radius_m, fc=_STONE, ec="k", lw=0.8, zorder=5))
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
    ax.set_title(title or "planned throw", fontsize=10)

    # --- time panels -------------------------------------------------------------------------
    t_end = max(float(t[-1]), float(trajectory.t[-1]))
    t_start = min(float(t[0]), float(trajectory.t[0]))
    axes = [fig.add_subplot(grid[i]) for i in range(1, 5)]
    for a in axes[1:]:
        a.sharex(axes[0])
    for a in axes:
        _shade(a, segments)
        a.axvline(t_rel, color=_RELEASE, lw=1.0, ls="--")
        a.grid(alpha=0.3)
        a.set_xlim(t_start, t_end)
    sp, tr, wh, jv = axes

    base_v = trajectory.base_velocity
    if base_v is None:
        base_v = np.gradient(trajectory.base_pose, trajectory.t, axis=0)
    sp.plot(trajectory.t, np.hypot(base_v[:, 0], base_v[:, 1]), color=_BASE, label="base")
    if stone_speed_m_s is None:
        ts = trajectory.t[: m + 1]
        mid = 0.5 * (ts[1:] + ts[:-1])
        v = np.linalg.norm(np.diff(held, axis=0), axis=1) / np.diff(ts)
        sp.plot(mid, v, color=_STONE, label="stone (held)")
    else:
        sp.plot(
            t, _as("stone_speed_m_s", stone_speed_m_s, (k,)), color=_STONE, label="stone (held)"
        )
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

    tr.plot(t, traction, color="#5b3f8c")
    tr.axhline(1.0, color="k", lw=1.0, ls=":")
    tr.set_ylim(0.0, 1.15)
    tr.set_ylabel("traction / F_m_h")
    i_max = int(np.argmax(traction))
    tr.annotate(
        f"max {traction[i_max]:.3f}",
        (t[i_max], traction[i_max]),
        xytext=(4, 4),
        textcoords="offset points",
        fontsize=8,
    )

    wh.plot(t, wheels[:, 0], color="#2a9d8f", label="left wheels")
    wh.plot(t, wheels[:, 1], color="#e76f51", ls="--", label="right wheels")
    for sign in (1.0, -1.0):
        wh.axhline(sign * wheel_speed_limit_m_s, color="k", lw=1.0, ls=":")
    wh.set_ylim(-1.1 * wheel_speed_limit_m_s, 1.1 * wheel_speed_limit_m_s)
    wh.set_ylabel("wheel speed [m/s]")
    wh.legend(loc="lower left", fontsize=7, ncol=2)
    wh.annotate(
        f"limit {wheel_speed_limit_m_s:g} m/s",
        (t_start, wheel_speed_limit_m_s),
        xytext=(4, -12),
        textcoords="offset points",
        fontsize=7,
    )

    colours = matplotlib.color_sequences["tab10"]
    for j in range(dq.shape[1]):
        jv.plot(t, dq[:, j], color=colours[j], lw=1.1, label=f"joint {j + 1}")
    for lim in np.unique(np.round(dq_limit, 9)):
        for sign in (1.0, -1.0):
            jv.axhline(sign * lim, color="k", lw=0.8, ls=":")
        jv.annotate(
            f"limit {lim:.3f} rad/s",
            (t_start, lim),
            xytext=(4, 2),
            textcoords="offset points",
            fontsize=7,
        )
    jv.set_ylim(-1.25 * dq_limit.max(), 1.25 * dq_limit.max())
    jv.set_ylabel("arm joint velocity [rad/s]")
    jv.set_xlabel("time [s] (0: start of the push)")
    handles: list[Artist] = [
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
    for a in axes[:-1]:
        plt.setp(a.get_xticklabels(), visible=False)

    out = os.fspath(path)
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out
