"""``curlbot robot``: describe the robot (masses, wheels, grasp) and write its meshcat scene."""

from __future__ import annotations

import argparse
import pathlib

import numpy as np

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


def run(args: argparse.Namespace) -> dict:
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


def _describe(args: argparse.Namespace, outputs: Outputs, html: pathlib.Path | None) -> dict:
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

    def position(frame: str) -> list[float]:
        return [float(x) for x in data.oMf[robot.frame_id(frame)].translation]

    out = {
        "total_mass_kg": robot.total_mass_kg,
        "base_mass_kg": robot.total_mass_kg - arm_mass,
        "arm_mass_kg": arm_mass,
        "stone_mass_kg": PAPER_STONE.mass_kg,
        "total_mass_with_stone_kg": held.total_mass_kg,
        "wheel_names": list(WHEEL_NAMES),
        "wheel_positions_in_base": [position(f) for f in WHEEL_FRAMES],
        "wheel_contact_points_in_base": robot.spec.wheel_contact_points_in_base.tolist(),
        "arm_mount_in_base": position(ARM_MOUNT_FRAME),
        "handle_position_in_base": position(HANDLE_FRAME),
        "stone_center_in_base": position(STONE_FRAME),
        "grasp_arm_angles_rad": np.asarray(grasp.arm_angles_rad).tolist(),
        "grasp_position_residual_m": grasp.position_residual_m,
        "nq": int(model.nq),
        "nv": int(model.nv),
    }
    if html is not None:
        from sim.view_meshcat import export_robot_scene_html

        angles = grasp.arm_angles_rad
        stones = [(s.x, s.y) for s in args.stone]
        export_robot_scene_html(outputs.stage(html), stones, arm_angles_rad=angles)
        out["html"] = str(html)
    return out


def _xyz(values: list[float]) -> str:
    return "(" + ", ".join(f"{v:+.4f}" for v in values) + ")"


def format_text(result: dict) -> str:
    """The masses, the model's sizes, the wheel centres, the mount, handle and stone positions
    [m] and the grasp's arm angles [rad], one item a line, from :func:`run`'s ``result``."""
    lines = [
        f"mass: {result['total_mass_kg']:.3f} kg (base {result['base_mass_kg']:.3f} kg, "
        f"arm {result['arm_mass_kg']:.3f} kg); "
        f"with the stone {result['total_mass_with_stone_kg']:.3f} kg",
        f"model: nq = {result['nq']}, nv = {result['nv']}",
        "wheel centres in the base frame [m]:",
    ]
    for name, xyz in zip(result["wheel_names"], result["wheel_positions_in_base"], strict=True):
        lines.append(f"  {name:12s} {_xyz(xyz)}")
    lines.append(f"arm mount      {_xyz(result['arm_mount_in_base'])} m")
    lines.append(f"handle (grasp) {_xyz(result['handle_position_in_base'])} m")
    lines.append(f"stone centre   {_xyz(result['stone_center_in_base'])} m")
    lines.append(
        "grasp arm angles [rad]: " + ", ".join(f"{a:.4f}" for a in result["grasp_arm_angles_rad"])
    )
    if "html" in result:
        lines.append(f"html: {result['html']}")
    return "\n".join(lines)
