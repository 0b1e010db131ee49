"""``curlbot robot``: describe the robot (masses, wheels, grasp) and write its meshcat scene."""

from __future__ import annotations

import argparse
import dataclasses
import pathlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from planning.commands._args import add_force, add_stones, check_stones
from planning.outputs import Outputs

NAME = "robot"
HELP = "describe the robot model (masses, wheels, grasp) and optionally write its meshcat scene"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``curlbot robot``'s options to ``p``: ``--html``, the scene's ``--stone`` and
    ``--force``."""
    p.add_argument(
        "--html",
        metavar="FILE.html",
        help="write the robot on the sheet as a standalone meshcat HTML file",
    )
    add_stones(p, "a resting stone in the HTML scene")
    add_force(p)


def run(args: argparse.Namespace) -> RobotResult:
    """Describe the paper's robot at the grasp and, with ``--html``, write its meshcat scene.

    Returns:
        Masses [kg] (total, base, arm, stone, total with the stone), the wheel names and their
        centres and contact points in the base frame [m], the arm mount, handle and stone centre
        in the base frame [m], the grasp's arm angles [rad] and position residual [m], ``nq``,
        ``nv`` and, with ``--html``, ``html`` (its path).

    Raises:
        UsageError: A ``--stone`` is off the sheet or overlaps another.
        OutputError: The ``--html`` file cannot be written (or exists, without ``--force``).
    """
    check_stones(args.stone)
    with Outputs(force=args.force) as outputs:
        html = None if args.html is None else outputs.claim(args.html, "scene", (".html",))
        result = _describe(args, outputs, html)
        outputs.commit()
    return result


Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class RobotResult:
    """The paper's robot at the grasp: masses [kg], frames in the base frame [m], the grasp.

    Attributes:
        total_mass_kg, base_mass_kg, arm_mass_kg, stone_mass_kg, total_mass_with_stone_kg:
            Masses [kg].
        wheel_names: The four wheels, in the order of the positions below.
        wheel_positions_in_base, wheel_contact_points_in_base: Wheel centres and contact points.
        arm_mount_in_base, handle_position_in_base, stone_center_in_base: Frames at the grasp.
        grasp_arm_angles_rad: The grasp's arm joint angles [rad].
        grasp_position_residual_m: The grasp IK's position residual [m].
        nq, nv: Sizes of the Pinocchio model's configuration and velocity.
        html: The meshcat scene written, if any.
    """

    total_mass_kg: float
    base_mass_kg: float
    arm_mass_kg: float
    stone_mass_kg: float
    total_mass_with_stone_kg: float
    wheel_names: tuple[str, ...]
    wheel_positions_in_base: tuple[Vec3, ...]
    wheel_contact_points_in_base: tuple[Vec3, ...]
    arm_mount_in_base: Vec3
    handle_position_in_base: Vec3
    stone_center_in_base: Vec3
    grasp_arm_angles_rad: tuple[float, ...]
    grasp_position_residual_m: float
    nq: int
    nv: int
    html: pathlib.Path | None = None
    exit_status: int = 0

    def as_json(self) -> dict[str, Any]:
        """Every attribute (tuples as lists; ``html`` only when written)."""
        out = {
            k: v for k, v in dataclasses.asdict(self).items() if k not in ("html", "exit_status")
        }
        if self.html is not None:
            out["html"] = str(self.html)
        return out

    def as_text(self) -> str:
        """The masses, the model's sizes, the wheel centres, the mount, handle and stone
        positions [m] and the grasp's arm angles [rad], one item a line."""
        lines = [
            f"mass: {self.total_mass_kg:.3f} kg (base {self.base_mass_kg:.3f} kg, "
            f"arm {self.arm_mass_kg:.3f} kg); "
            f"with the stone {self.total_mass_with_stone_kg:.3f} kg",
            f"model: nq = {self.nq}, nv = {self.nv}",
            "wheel centres in the base frame [m]:",
        ]
        for name, xyz in zip(self.wheel_names, self.wheel_positions_in_base, strict=True):
            lines.append(f"  {name:12s} {_xyz(xyz)}")
        lines.append(f"arm mount      {_xyz(self.arm_mount_in_base)} m")
        lines.append(f"handle (grasp) {_xyz(self.handle_position_in_base)} m")
        lines.append(f"stone centre   {_xyz(self.stone_center_in_base)} m")
        lines.append(
            "grasp arm angles [rad]: " + ", ".join(f"{a:.4f}" for a in self.grasp_arm_angles_rad)
        )
        if self.html is not None:
            lines.append(f"html: {self.html}")
        return "\n".join(lines)


def _describe(args: argparse.Namespace, outputs: Outputs, html: pathlib.Path | None) -> RobotResult:
    import pinocchio as pin

    from robots.ik import grasp_configuration
    from robots.model import (
        ARM_MOUNT_FRAME,
        HANDLE_FRAME,
        STONE_FRAME,
        WHEEL_FRAMES,
        build_arm_model,
        build_robot_model,
    )
    from robots.params import WHEEL_NAMES, StonePayload
    from sim.params import PAPER_STONE

    robot = build_robot_model(geometry=False)
    payload = StonePayload(PAPER_STONE.mass_kg, PAPER_STONE.radius_m)
    held = build_robot_model(payload=payload, geometry=False)
    arm_mass = build_arm_model(geometry=False).total_mass_kg
    grasp = grasp_configuration(robot)
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, grasp.q)

    def position(frame: str) -> Vec3:
        x, y, z = (float(v) for v in data.oMf[robot.frame_id(frame)].translation)
        return (x, y, z)

    contacts = robot.spec.wheel_contact_points_in_base
    if html is not None:
        from sim.view_meshcat import export_robot_scene_html

        stones = [(s.x, s.y) for s in args.stone]
        export_robot_scene_html(outputs.stage(html), stones, arm_angles_rad=grasp.arm_angles_rad)
    return RobotResult(
        total_mass_kg=robot.total_mass_kg,
        base_mass_kg=robot.total_mass_kg - arm_mass,
        arm_mass_kg=arm_mass,
        stone_mass_kg=PAPER_STONE.mass_kg,
        total_mass_with_stone_kg=held.total_mass_kg,
        wheel_names=tuple(WHEEL_NAMES),
        wheel_positions_in_base=tuple(position(f) for f in WHEEL_FRAMES),
        wheel_contact_points_in_base=tuple(
            (float(p[0]), float(p[1]), float(p[2])) for p in contacts
        ),
        arm_mount_in_base=position(ARM_MOUNT_FRAME),
        handle_position_in_base=position(HANDLE_FRAME),
        stone_center_in_base=position(STONE_FRAME),
        grasp_arm_angles_rad=tuple(float(a) for a in grasp.arm_angles_rad),
        grasp_position_residual_m=float(grasp.position_residual_m),
        nq=int(model.nq),
        nv=int(model.nv),
        html=html,
    )


def _xyz(values: Sequence[float]) -> str:
    return "(" + ", ".join(f"{v:+.4f}" for v in values) + ")"
