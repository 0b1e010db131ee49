"""A planned throw as a meshcat animation: the robot pushes the stone and releases it, the stone
glides on; written as one standalone HTML file that replays offline.

The scene is :func:`sim.view_meshcat.open_robot_scene` (sheet, robot with the held stone as its
payload). Each animation frame (``fps`` per second of plan time) places every visual geometry of
the robot from the trajectory (cubic Hermite sampling, :meth:`Trajectory.sample`). The stone's
geometry is part of the robot model, so its placement is set per phase:

* before the push (an optional arm-only approach at negative times): at rest where the push
  picks it up, the placement it has at t = 0;
* during the push: where the hand holds it (the model's own placement);
* after the release: moved along the glide of the analytic model (straight line from the
  release state, constant deceleration F_s_h / m, until rest), keeping its release orientation;
  or, given a :class:`GlideTrack` (a curled glide, a turning stone), along that track, turned
  about its vertical axis by the track's angle.

Coordinates are in the sheet frame S [m]. The whole content (meshcat's ``/meshcat`` node) is
shifted by ``-focus_x_m`` along x because meshcat's camera orbits the world origin: the camera
then looks at the point (focus_x_m, 0, 0) of the sheet.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

from robots.errors import InvalidParameter
from robots.trajectory import Trajectory
from sim.params import PAPER_SHEET, PAPER_STONE, Sheet, Stone

__all__ = ["PlanAnimation", "GlideTrack", "export_plan_html", "stone_glide_xy"]

DEFAULT_CAMERA_M = (-1.3, -2.0, 1.25)
"""Camera position relative to the focus point [m]: behind the start line, to the right."""


class PlanAnimation(NamedTuple):
    """A written animation.

    Attributes:
        path: The HTML file.
        frames: Number of animation frames.
        duration_s: Animated time span in [s].
        fps: Frames per second of plan time.
    """

    path: Path
    frames: int
    duration_s: float
    fps: float


class GlideTrack(NamedTuple):
    """The released stone's glide, sampled: where it is and how far it has turned.

    Attributes:
        t_s: Times [s] after the release, (K,), increasing from 0; the last is its rest.
        xy: Its centre (x, y) [m] at those times, (K, 2).
        turn_rad: The angle [rad] it has turned since the release (counter-clockwise), (K,).
    """

    t_s: np.ndarray
    xy: np.ndarray
    turn_rad: np.ndarray

    def at(self, times) -> tuple[np.ndarray, np.ndarray]:
        """Centres (K, 2) and turns (K,) at ``times`` [s] after the release (linear
        interpolation; before 0 the release, after the end the rest)."""
        t = np.asarray(times, dtype=float)
        xy = np.column_stack([np.interp(t, self.t_s, self.xy[:, j]) for j in range(2)])
        return xy, np.interp(t, self.t_s, self.turn_rad)


def _check_track(track: GlideTrack | None) -> GlideTrack | None:
    if track is None:
        return None
    t, xy, turn = (np.asarray(a, dtype=float) for a in track)
    if t.ndim != 1 or t.size < 2 or xy.shape != (t.size, 2) or turn.shape != t.shape:
        raise InvalidParameter("glide", "a GlideTrack", "t_s (K,), xy (K, 2), turn_rad (K,)")
    if not (np.all(np.isfinite(xy)) and np.all(np.isfinite(turn)) and t[0] == 0.0):
        raise InvalidParameter("glide.t_s", t[0], "0 first, with finite positions and turns")
    if np.any(np.diff(t) <= 0.0):
        raise InvalidParameter("glide.t_s", "not increasing", "strictly increasing times")
    return GlideTrack(t, xy, turn)


def stone_glide_xy(trajectory: Trajectory, times, stone: Stone = PAPER_STONE) -> np.ndarray:
    """The free stone's centre (x, y) [m] at ``times`` [s] after the release, shape (K, 2).

    p(t) = p0 + (U0 s - a s^2 / 2) e for s = min(t - t_release, U0 / a), with the planned
    release state (p0, U0 along e) and a = F_s_h / m; times before the release give p0.
    """
    rel = trajectory.release
    a = stone.deceleration_m_s2
    s = np.clip(np.asarray(times, dtype=float) - trajectory.release_time_s, 0.0, rel.speed_m_s / a)
    d = rel.speed_m_s * s - 0.5 * a * s * s
    e = np.array([np.cos(rel.heading_rad), np.sin(rel.heading_rad)])
    return np.array([rel.x_m, rel.y_m]) + np.outer(d, e)


def _arm_and_base(trajectory: Trajectory, times, approach_t, approach_q):
    """Base poses (K, 3) and arm angles (K, 6) at ``times``; negative times from the approach."""
    times = np.asarray(times, dtype=float)
    pose = np.empty((times.size, 3))
    arm = np.empty((times.size, trajectory.n_arm_joints))
    after = times >= trajectory.t[0]
    if np.any(after):
        s = trajectory.sample(np.minimum(times[after], trajectory.t[-1]))
        pose[after], arm[after] = s.base_pose, s.arm_q
    if np.any(~after):
        pose[~after] = trajectory.base_pose[0]
        arm[~after] = np.column_stack(
            [np.interp(times[~after], approach_t, approach_q[:, j]) for j in range(arm.shape[1])]
        )
    return pose, arm


def _check_approach(approach_t_s, approach_arm_q, trajectory: Trajectory):
    if approach_t_s is None and approach_arm_q is None:
        return None, None
    if approach_t_s is None or approach_arm_q is None:
        raise InvalidParameter(
            "approach", "only one of approach_t_s/approach_arm_q", "both or neither"
        )
    t = np.asarray(approach_t_s, dtype=float)
    q = np.asarray(approach_arm_q, dtype=float)
    if t.ndim != 1 or t.size < 2 or q.shape != (t.size, trajectory.n_arm_joints):
        raise InvalidParameter(
            "approach_arm_q",
            f"array of shape {q.shape}",
            f"shape (len(approach_t_s), {trajectory.n_arm_joints}) with >= 2 samples",
        )
    if np.any(np.diff(t) <= 0) or abs(t[-1] - trajectory.t[0]) > 1e-9:
        raise InvalidParameter(
            "approach_t_s",
            f"[{t[0]:.6g}, {t[-1]:.6g}] s",
            f"strictly increasing times ending at the trajectory's start {trajectory.t[0]:.6g} s",
        )
    return t, q


def export_plan_html(
    path: str | os.PathLike,
    trajectory: Trajectory,
    *,
    approach_t_s=None,
    approach_arm_q=None,
    stones_xy: Sequence[Sequence[float]] = (),
    fps: float = 30.0,
    glide_to_rest: bool = True,
    focus_x_m: float | None = None,
    camera_position_m: Sequence[float] = DEFAULT_CAMERA_M,
    sheet: Sheet = PAPER_SHEET,
    stone: Stone = PAPER_STONE,
    glide: GlideTrack | None = None,
) -> PlanAnimation:
    """Write the animation of a planned throw as a standalone HTML file.

    Args:
        path: Output file (``.html``); its directory must exist.
        trajectory: The planned time series with its release.
        approach_t_s: Optional times [s] of an arm-only motion before the trajectory, ending at
            its first time, shape (K,); the base waits at its first pose.
        approach_arm_q: Arm angles [rad] of that motion, shape (K, 6).
        stones_xy: Other stones (x, y) [m] lying on the sheet.
        fps: Animation frames per second of plan time (the replay runs in real time).
        glide_to_rest: Continue after the plan until the released stone comes to rest.
        focus_x_m: Sheet x [m] the camera looks at; default midway between the start of the
            push and the release.
        camera_position_m: Camera position relative to the focus point, in S axes [m].
        sheet: Sheet geometry.
        stone: Stone size and deceleration.
        glide: The released stone's track (a curled glide, a turning stone); None for the
            paper's straight glide without turning.

    Returns:
        The file written and the number of frames.
    """
    from sim.view_meshcat import open_robot_scene

    out = Path(path)
    if not out.parent.is_dir():
        raise InvalidParameter("path", str(path), "a file in an existing directory")
    if not (np.isfinite(fps) and 1.0 <= fps <= 120.0):
        raise InvalidParameter("fps", fps, "in [1, 120] frames per second")
    approach_t, approach_q = _check_approach(approach_t_s, approach_arm_q, trajectory)
    glide = _check_track(glide)
    times = _frame_times(trajectory, approach_t, fps, stone if glide_to_rest else None, glide)
    if focus_x_m is None:
        focus_x_m = 0.5 * (trajectory.stone_xy[0, 0] + trajectory.release.x_m)
    with open_robot_scene(
        stones_xy,
        announce=False,
        base_pose=trajectory.base_pose[0],
        arm_angles_rad=trajectory.arm_q[0] if approach_q is None else approach_q[0],
        sheet=sheet,
        stone=stone,
        camera_position_m=camera_position_m,
    ) as scene:
        anim = _animate(scene, trajectory, times, approach_t, approach_q, stone, fps, glide)
        scene.viewer.set_transform(_shift(-float(focus_x_m)))
        scene.viewer.set_animation(anim, play=True, repetitions=1)
        out.write_text(scene.static_html(), encoding="utf-8")
    return PlanAnimation(out, len(times), float(times[-1] - times[0]), float(fps))


def _frame_times(
    trajectory: Trajectory,
    approach_t,
    fps: float,
    glide_stone: Stone | None,
    glide: GlideTrack | None = None,
) -> np.ndarray:
    """Plan times of the frames: frame k at t_start + k / fps, the last clamped to the end
    (the released stone's rest when ``glide_stone`` is given: the track's end, if any)."""
    t_start = trajectory.t[0] if approach_t is None else approach_t[0]
    t_end = trajectory.t[-1]
    if glide_stone is not None:
        rel = trajectory.release
        rest = rel.speed_m_s / glide_stone.deceleration_m_s2 if glide is None else glide.t_s[-1]
        t_end = max(t_end, trajectory.release_time_s + float(rest))
    n_frames = int(np.ceil((t_end - t_start) * fps - 1e-9)) + 1
    return t_start + np.minimum(np.arange(n_frames) / fps, t_end - t_start)


def _animate(
    scene,
    trajectory: Trajectory,
    times,
    approach_t,
    approach_q,
    stone: Stone,
    fps,
    glide: GlideTrack | None = None,
):
    """The meshcat animation of every visual geometry at ``times``: the robot from the
    trajectory, the stone at its start before the push, held until the release, then gliding."""
    import meshcat.animation as ma
    import pinocchio as pin

    from robots.angles import q_from_angles
    from robots.model import PAYLOAD_FRAME, STONE_FRAME

    viewer, rv = scene.viewer, scene.robot_viewer
    model, data = scene.robot.model, scene.robot.model.createData()
    gmodel, gdata = rv.visual_model, rv.visual_model.createData()
    stone_frame = model.getFrameId(STONE_FRAME)
    stone_geoms = [
        i for i, g in enumerate(gmodel.geometryObjects) if g.name.startswith(PAYLOAD_FRAME)
    ]
    names = [rv.getViewerNodeName(g, pin.GeometryType.VISUAL) for g in gmodel.geometryObjects]

    def place(pose, arm):
        pin.forwardKinematics(model, data, q_from_angles(model, np.r_[pose, arm]))
        pin.updateFramePlacements(model, data)
        pin.updateGeometryPlacements(model, data, gmodel, gdata)
        return data.oMf[stone_frame].copy(), [gdata.oMg[i].copy() for i in range(len(names))]

    # The stone's geometry relative to its centre frame, and where it rests before the push.
    pose0, arm0 = _arm_and_base(trajectory, [trajectory.t[0]], None, None)
    _, start_geoms = place(pose0[0], arm0[0])
    m = trajectory.release_index
    release_centre, release_geoms = place(trajectory.base_pose[m], trajectory.arm_q[m])
    in_centre = {i: release_centre.actInv(release_geoms[i]) for i in stone_geoms}
    if glide is None:
        track, turn = stone_glide_xy(trajectory, times, stone), np.zeros(len(times))
    else:
        track, turn = glide.at(np.asarray(times) - trajectory.release_time_s)
    poses, arms = _arm_and_base(trajectory, times, approach_t, approach_q)
    anim = ma.Animation(default_framerate=fps)
    for k, (t, pose, arm) in enumerate(zip(times, poses, arms, strict=True)):
        _, geoms = place(pose, arm)
        if t < trajectory.t[0]:
            for i in stone_geoms:
                geoms[i] = start_geoms[i]
        elif t > trajectory.release_time_s:
            c, s = np.cos(turn[k]), np.sin(turn[k])
            yaw = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            centre = pin.SE3(
                yaw @ release_centre.rotation, np.r_[track[k], release_centre.translation[2]]
            )
            for i in stone_geoms:
                geoms[i] = centre * in_centre[i]
        with anim.at_frame(viewer, k) as frame:
            for name, placement in zip(names, geoms, strict=True):
                frame[name].set_transform(placement.homogeneous)
    return anim


def _shift(dx: float) -> np.ndarray:
    t = np.eye(4)
    t[0, 3] = dx
    return t
