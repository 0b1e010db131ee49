"""The robot on the sheet in meshcat: live viewer and standalone HTML export.

Coordinates are in the sheet frame S (metres): origin where the centre line meets the bottom
line, +x towards the house, +z up; the ice surface is z = 0. meshcat, Pinocchio and the robot
model are imported inside the functions, so ``import sim`` stays fast.
"""

from __future__ import annotations

import contextlib
import io
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from robots._validate import finite
from robots.errors import InvalidParameter
from sim.markings import ICE_COLOUR, LINE_COLOUR, sheet_markings
from sim.params import PAPER_SHEET, PAPER_STONE, Sheet, Stone

__all__ = [
    "RobotScene",
    "open_robot_scene",
    "export_robot_scene_html",
    "default_base_pose",
    "ICE_APRON_M",
]

ICE_APRON_M = 0.6
"""Ice drawn behind the bottom line (x < 0) in [m]: the paper's start pose (eq 31) puts the base
centre at x = 0.2 m, so its rear wheels reach x = -0.11 m, behind the bottom line."""

_ICE = int(ICE_COLOUR[1:], 16)
_LINE = int(LINE_COLOUR[1:], 16)
_STONE_HEIGHT_M = 0.08
_LINE_WIDTH_M = 0.012


def default_base_pose(sheet: Sheet = PAPER_SHEET) -> tuple[float, float, float]:
    """Base pose (x [m], y [m], heading [rad]) holding the stone on the start line, facing +x."""
    from robots.params import PAPER_ROBOT

    return (sheet.start_line_m - PAPER_ROBOT.handle_distance_m, 0.0, 0.0)


def _rotation_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _translation(x: float, y: float, z: float) -> np.ndarray:
    t = np.eye(4)
    t[:3, 3] = (x, y, z)
    return t


def _disc(node: Any, radius: float, height: float, color: int, center: Sequence[float]) -> None:
    """A vertical cylinder (meshcat's cylinders lie along y) with its base at center[2]."""
    import meshcat.geometry as mg

    node.set_object(mg.Cylinder(height, radius), mg.MeshLambertMaterial(color=color))
    x, y, z = center
    node.set_transform(_translation(x, y, z + 0.5 * height) @ _rotation_x(0.5 * np.pi))


def _draw_sheet(vis: Any, sheet: Sheet) -> None:
    import meshcat.geometry as mg

    marks = sheet_markings(sheet)
    ice = vis["sheet/ice"]
    length = sheet.length_m + ICE_APRON_M
    ice.set_object(mg.Box([length, sheet.width_m, 0.02]), mg.MeshLambertMaterial(color=_ICE))
    ice.set_transform(_translation(0.5 * (sheet.length_m - ICE_APRON_M), 0.0, -0.01))
    for k, line in enumerate(marks.cross_lines):
        node = vis[f"sheet/lines/cross_{k}"]
        node.set_object(
            mg.Box([_LINE_WIDTH_M, sheet.width_m, 0.002]), mg.MeshLambertMaterial(color=_LINE)
        )
        node.set_transform(_translation(line.x_m, 0.0, 0.0012))
    for k, y in enumerate(marks.long_lines_y_m):
        node = vis[f"sheet/lines/long_{k}"]
        node.set_object(
            mg.Box([sheet.length_m, _LINE_WIDTH_M, 0.002]), mg.MeshLambertMaterial(color=_LINE)
        )
        node.set_transform(_translation(0.5 * sheet.length_m, y, 0.0012))
    cx, cy = marks.house_center_xy_m
    for k, ring in enumerate(marks.rings):
        colour = int(ring.colour[1:], 16)
        _disc(
            vis[f"sheet/house/ring_{k}"], ring.radius_m, 0.001, colour, (cx, cy, 0.0002 * (k + 1))
        )


def _draw_stones(vis: Any, stones_xy: np.ndarray, stone: Stone) -> None:
    for k, (x, y) in enumerate(stones_xy):
        _disc(vis[f"stones/{k}/body"], stone.radius_m, _STONE_HEIGHT_M, 0x7A7D85, (x, y, 0.0))
        _disc(
            vis[f"stones/{k}/cap"], 0.45 * stone.radius_m, 0.02, 0xD8B01C, (x, y, _STONE_HEIGHT_M)
        )


def _check_stones(stones_xy: Any) -> np.ndarray:
    array = (
        np.asarray(stones_xy, dtype=float).reshape(-1, 2) if len(stones_xy) else np.zeros((0, 2))
    )
    if not np.all(np.isfinite(array)):
        raise InvalidParameter("stones_xy", stones_xy, "finite (x, y) pairs in [m]")
    return array


class RobotScene:
    """A meshcat scene with the sheet, stones and the robot (with its held stone).

    Create it with :func:`open_robot_scene`; close it (or use it as a context manager) to stop
    the meshcat server it started.

    Attributes:
        viewer: The ``meshcat.Visualizer``.
        robot_viewer: Pinocchio's ``MeshcatVisualizer`` for the robot.
        robot: The :class:`robots.model.RobotModel` shown.
    """

    def __init__(self, viewer: Any, robot_viewer: Any, robot: Any) -> None:
        self.viewer, self.robot_viewer, self.robot = viewer, robot_viewer, robot

    def show(
        self, base_pose: Sequence[float], arm_angles_rad: Sequence[float] | np.ndarray
    ) -> None:
        """Place the robot: base (x [m], y [m], heading [rad]) in S and six arm angles [rad]."""
        from robots.angles import q_from_angles

        pose = [finite(f"base_pose[{i}]", v) for i, v in enumerate(base_pose)]
        if len(pose) != 3 or len(arm_angles_rad) != 6:
            raise InvalidParameter(
                "base_pose/arm_angles_rad",
                (base_pose, arm_angles_rad),
                "3 base coordinates and 6 arm angles",
            )
        self.robot_viewer.display(q_from_angles(self.robot.model, np.r_[pose, arm_angles_rad]))

    def static_html(self) -> str:
        """The scene as one standalone HTML document (three.js embedded, works offline)."""
        return self.viewer.static_html()

    def close(self) -> None:
        """Stop the meshcat server started for this scene."""
        proc = getattr(self.viewer.window, "server_proc", None)
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait()
        self.viewer.window.zmq_socket.close(linger=0)

    def __enter__(self) -> RobotScene:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_robot_scene(
    stones_xy: Sequence[Sequence[float]] = (),
    *,
    base_pose: Sequence[float] | None = None,
    arm_angles_rad: Sequence[float] | None = None,
    sheet: Sheet = PAPER_SHEET,
    stone: Stone = PAPER_STONE,
    camera_position_m: Sequence[float] = (-1.2, -1.2, 1.0),
    announce: bool = True,
) -> RobotScene:
    """Start meshcat and draw the sheet, the stones at ``stones_xy`` and the robot.

    Args:
        stones_xy: Centres (x, y) in [m] of stones lying on the sheet.
        base_pose: Base (x [m], y [m], heading [rad]) in S; default :func:`default_base_pose`.
        arm_angles_rad: Arm joints 1..6 [rad]; default the grasp configuration.
        sheet: The sheet to draw.
        stone: Stone size and mass (the robot holds one, its payload).
        camera_position_m: Camera position in S [m]; the camera looks at the origin of S.
        announce: Print meshcat's URL on stderr (a live scene); exports that close the server
            before returning pass False, so nobody is sent to a URL where nothing listens.
    """
    import meshcat
    from pinocchio.visualize import MeshcatVisualizer

    from robots.ik import grasp_configuration
    from robots.model import build_robot_model
    from robots.params import StonePayload

    stones = _check_stones(stones_xy)
    robot = build_robot_model(payload=StonePayload(stone.mass_kg, stone.radius_m, _STONE_HEIGHT_M))
    arm: Sequence[float] | np.ndarray
    arm = grasp_configuration(robot).arm_angles_rad if arm_angles_rad is None else arm_angles_rad
    with contextlib.redirect_stdout(sys.stderr if announce else io.StringIO()):
        viewer = meshcat.Visualizer()  # prints its URL
    scene = None
    try:
        viewer["/Grid"].set_property("visible", False)
        viewer["/Axes"].set_property("visible", False)
        _draw_sheet(viewer, sheet)
        _draw_stones(viewer, stones, stone)
        robot_viewer = MeshcatVisualizer(robot.model, robot.collision_model, robot.visual_model)
        robot_viewer.initViewer(viewer=viewer)
        robot_viewer.loadViewerModel(rootNodeName="curlbot")
        scene = RobotScene(viewer, robot_viewer, robot)
        pose = default_base_pose(sheet) if base_pose is None else base_pose
        scene.show(pose, arm)
        # meshcat's camera orbits the world origin (the near end of the centre line, next to the
        # robot at its default pose); its position is given in three.js axes (y up).
        x, y, z = (finite("camera_position_m", c) for c in camera_position_m)
        viewer["/Cameras/default/rotated/<object>"].set_property("position", [x, z, -y])
    except BaseException:
        if scene is None:
            RobotScene(viewer, None, robot).close()
        else:
            scene.close()
        raise
    return scene


def export_robot_scene_html(
    path: str | Path,
    stones_xy: Sequence[Sequence[float]] = (),
    **scene_options: Any,
) -> Path:
    """Write the robot-on-the-sheet scene as a standalone HTML file and return its path.

    Args:
        path: Output file (``.html``); its directory must exist.
        stones_xy: Centres (x, y) in [m] of stones lying on the sheet.
        scene_options: Keyword arguments of :func:`open_robot_scene`.
    """
    out = Path(path)
    if not out.parent.is_dir():
        raise InvalidParameter("path", str(path), "a file in an existing directory")
    with open_robot_scene(stones_xy, announce=False, **scene_options) as scene:
        out.write_text(scene.static_html(), encoding="utf-8")
    return out
