"""The robot in Drake: the base and the arm parsed from the robot's URDFs, and the robot scene.

:func:`add_robot` parses the descriptions of :mod:`sim.drake.assets` (the same files the
Pinocchio model of :mod:`robots.model` reads), welds the arm's root to the base at
``RobotSpec.arm_mount_*``, gives each wheel a contact sphere and a motor, each arm joint a motor
with the URDF's effort limit, the chassis its URDF box and every arm link the convex hull of its
URDF collision mesh (point contact takes a mesh's convex hull), all with the robot-stone contact
material: the robot touches stones wherever its shape meets theirs. The robot's own geometries
are filtered from each other (the arm's hulls overlap at the joints; the robot is a chain of
joints, not of contacts). :func:`build_robot_scene` adds the ice, the stones and the grip (see
:mod:`sim.drake.execute`) and finalizes a discrete plant.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any, NamedTuple

from robots._validate import positive
from robots.params import PAPER_ROBOT, WHEEL_NAMES, RobotSpec
from sim.drake._eigen import vec
from sim.drake.control import DEFAULT_CONTROL, ControlParams
from sim.drake.scene import (
    DEFAULT_CONTACT,
    ContactParams,
    add_ice,
    add_stone,
    contact_material,
    filter_stone_geometry,
    pair_friction,
)
from sim.params import GRAVITY, PAPER_SHEET, PAPER_STONE, Sheet, Stone

__all__ = [
    "RobotBodies",
    "RobotScene",
    "add_robot",
    "filter_robot_geometry",
    "build_robot_scene",
    "GRIP_HAND_FRAME",
]

GRIP_HAND_FRAME = "grip_hand"
"""Name of the hand's handle frame in the robot scene (``robots.model.HANDLE_FRAME``)."""


class RobotBodies(NamedTuple):
    """The robot in a plant.

    Attributes:
        base_instance, arm_instance: Model instances of the base and of the arm.
        base_body: The chassis body (frame B of :mod:`robots.params`).
        hand_body: The body of the arm's end-effector frame.
        hand_frame: Drake frame of the end effector (``robots.model.EE_FRAME``).
        wheel_joints: The four wheel joints in ``WHEEL_NAMES`` order.
        arm_joints: The six arm joints, base to hand.
        wheel_radius_m: Wheel radius in [m].
        mass_kg: Mass the wheels carry (base and arm) in [kg].
        wheel_friction: Wheel-ice friction coefficient, F_m_h / (mass g).
        geometries: GeometryIds of all the robot's collision geometries.
        arm_geometries: GeometryIds of the arm's (and hand's) collision hulls.
        arm_velocity_limits_rad_s: The six arm joints' velocity limits [rad/s] (the URDF's,
            which the planner's model reads too).
    """

    base_instance: Any
    arm_instance: Any
    base_body: Any
    hand_body: Any
    hand_frame: Any
    wheel_joints: tuple
    arm_joints: tuple
    wheel_radius_m: float
    mass_kg: float
    wheel_friction: float
    geometries: tuple
    arm_geometries: tuple
    arm_velocity_limits_rad_s: tuple


def _hull_file(path: str) -> str:
    """A cached ``.obj`` of the convex hull of the mesh at ``path`` (beside it): registering it
    computes the hull of ~1e3 points instead of ~1e4 (tens of ms per link, each scene)."""
    from pydrake.geometry import Convex

    source = Path(path)
    target = source.with_name(f"{source.stem}.hull.obj")
    if target.is_file():
        return str(target)
    hull = Convex(source).GetConvexHull()
    lines = []
    for i in range(hull.num_vertices()):
        x, y, z = (float(c) for c in hull.vertex(i))
        lines.append(f"v {x!r} {y!r} {z!r}")
    for f in range(hull.num_elements()):
        face = hull.element(f)
        lines.append("f " + " ".join(str(face.vertex(j) + 1) for j in range(face.num_vertices())))
    fd, tmp = tempfile.mkstemp(dir=target.parent, suffix=".obj")
    with os.fdopen(fd, "w", encoding="utf-8") as out:
        out.write("\n".join(lines) + "\n")
    os.replace(tmp, target)
    return str(target)


def _add_shapes(plant, files, base, arm, params: ContactParams) -> tuple[list, list]:
    """Register the chassis boxes and the arm links' hulls; return (chassis ids, arm ids)."""
    from pydrake.geometry import Box, Convex
    from pydrake.math import RigidTransform

    material = contact_material(
        params.robot_stiffness_n_m, params.robot_dissipation_s_m, params.robot_friction
    )
    chassis = []
    for link, size, origin in files.chassis_boxes:
        body = plant.GetBodyByName(link, base)
        chassis.append(
            plant.RegisterCollisionGeometry(
                body, RigidTransform(vec(origin)), Box(*size), f"{link}_box", material
            )
        )
    hulls = []
    for link, paths in files.arm_collision_meshes.items():
        body = plant.GetBodyByName(link, arm)
        for k, path in enumerate(paths):
            hulls.append(
                plant.RegisterCollisionGeometry(
                    body,
                    RigidTransform(),
                    Convex(Path(_hull_file(path))),
                    f"{link}_hull_{k}",
                    material,
                )
            )
    return chassis, hulls


def add_robot(
    plant,
    spec: RobotSpec = PAPER_ROBOT,
    params: ContactParams = DEFAULT_CONTACT,
    *,
    wheel_torque_limit_n_m: float = 5.0,
    meshes: bool = True,
) -> RobotBodies:
    """Parse the base and the arm into ``plant``, weld the arm to the mount, add wheel contact.

    The arm's six joints get actuators with the URDF's effort limits (their PD gains are set by
    the executor); the four wheels get actuators limited to ``wheel_torque_limit_n_m`` [N m].
    The wheel-ice friction is F_m_h / (m g) with m the parsed mass of base and arm. The chassis
    and the arm get their collision shapes (module docstring); filter them from each other with
    :func:`filter_robot_geometry` once the plant is finalized.

    Raises:
        ModelLoadError: The arm's collision meshes cannot be converted (no ``assimp``).
    """
    from pydrake.geometry import Sphere
    from pydrake.math import RigidTransform, RollPitchYaw
    from pydrake.multibody.parsing import Parser

    from robots.model import ARM_JOINTS, BASE_FRAME, EE_FRAME
    from sim.drake.assets import robot_descriptions

    positive("wheel_torque_limit_n_m", wheel_torque_limit_n_m)
    files = robot_descriptions(spec, meshes=meshes)
    if not files.arm_collision_meshes:
        from robots.errors import ModelLoadError

        raise ModelLoadError(
            "the arm's collision meshes need the assimp command of cmeel-assimp (from pin)"
        )
    parser = Parser(plant)
    parser.SetAutoRenaming(True)
    (base,) = parser.AddModelsFromString(files.base_urdf, "urdf")
    (arm,) = parser.AddModelsFromString(files.arm_urdf, "urdf")
    base_body = plant.GetBodyByName(BASE_FRAME, base)
    mount = RigidTransform(
        RollPitchYaw(0.0, 0.0, spec.arm_mount_yaw_rad), vec(spec.arm_mount_xyz_m)
    )
    plant.WeldFrames(base_body.body_frame(), plant.GetFrameByName("base", arm), mount)
    bodies = [plant.get_body(i) for i in plant.GetBodyIndices(base) + plant.GetBodyIndices(arm)]
    mass = float(sum(b.default_mass() for b in bodies))
    wheel_mu = spec.traction_limit_n / (mass * GRAVITY)
    wheel = contact_material(
        params.ice_stiffness_n_m, params.ice_dissipation_s_m, pair_friction(wheel_mu)
    )
    chassis, hulls = _add_shapes(plant, files, base, arm, params)
    wheel_joints, wheel_geometries = [], []
    for name in WHEEL_NAMES:
        joint = plant.GetJointByName(f"wheel_{name}_joint", base)
        wheel_geometries.append(
            plant.RegisterCollisionGeometry(
                joint.child_body(),
                RigidTransform(),
                Sphere(files.wheel_radius_m),
                f"wheel_{name}_contact",
                wheel,
            )
        )
        plant.AddJointActuator(f"wheel_{name}_motor", joint, wheel_torque_limit_n_m)
        wheel_joints.append(joint)
    arm_joints = []
    for name in ARM_JOINTS:
        joint = plant.GetJointByName(name, arm)
        plant.AddJointActuator(f"{name}_motor", joint, files.arm_effort_limits_n_m[name])
        arm_joints.append(joint)
    hand_frame = plant.GetFrameByName(EE_FRAME, arm)
    return RobotBodies(
        base,
        arm,
        base_body,
        hand_frame.body(),
        hand_frame,
        tuple(wheel_joints),
        tuple(arm_joints),
        files.wheel_radius_m,
        mass,
        wheel_mu,
        tuple(chassis + hulls + wheel_geometries),
        tuple(hulls),
        tuple(files.arm_velocity_limits_rad_s[name] for name in ARM_JOINTS),
    )


def filter_robot_geometry(scene_graph, robot: RobotBodies, ice) -> None:
    """Exclude contact between any two of the robot's own collision geometries, and between the
    ice and the chassis and arm (only the wheels touch the ice; signed distances between the
    ice's half-space and a box or a hull are not defined in Drake)."""
    from pydrake.geometry import CollisionFilterDeclaration, GeometrySet

    wheels = set(robot.geometries[-len(robot.wheel_joints) :])
    body = [g for g in robot.geometries if g not in wheels]
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration()
        .ExcludeWithin(GeometrySet(list(robot.geometries)))
        .ExcludeBetween(GeometrySet(ice), GeometrySet(body))
    )


class RobotScene(NamedTuple):
    """The robot scene: diagram, plant, the robot's and the stones' bodies, the grip."""

    diagram: Any
    plant: Any
    scene_graph: Any
    robot: Any
    stones: list
    grip: Any


def _handle_in_hand():
    """Pose of the handle frame in the end-effector frame, from the Pinocchio model."""
    import pinocchio as pin
    from pydrake.math import RigidTransform, RotationMatrix

    from robots.model import EE_FRAME, HANDLE_FRAME, build_arm_model

    arm = build_arm_model(geometry=False)
    data = arm.model.createData()
    pin.framesForwardKinematics(arm.model, data, pin.neutral(arm.model))
    X = data.oMf[arm.frame_id(EE_FRAME)].actInv(data.oMf[arm.frame_id(HANDLE_FRAME)])
    return RigidTransform(RotationMatrix(X.rotation), X.translation)


def build_robot_scene(
    n_stones: int,
    time_step_s: float,
    *,
    spec: RobotSpec = PAPER_ROBOT,
    sheet: Sheet = PAPER_SHEET,
    stone: Stone = PAPER_STONE,
    contact: ContactParams = DEFAULT_CONTACT,
    control: ControlParams = DEFAULT_CONTROL,
    meshes: bool = False,
    builder=None,
) -> RobotScene:
    """The discrete robot scene: ice, robot, ``n_stones`` stones (stone 0 in the grip).

    Args:
        n_stones: Number of stones (>= 1).
        time_step_s: The plant's step [s].
        spec: Robot parameters (base, arm mount, handle height).
        sheet: Sheet geometry (the ice and, with ``meshes``, its markings).
        stone: Stone parameters.
        contact: Contact parameters of the ice, the wheels and the stones.
        control: Grip bushing, arm PD gains and wheel torque limit.
        meshes: Load the arm's visual meshes and the sheet's markings (for a viewer).
        builder: A DiagramBuilder to add to (e.g. with a viewer); a new one by default. The
            diagram is built only if the builder is new.
    """
    from pydrake.math import RigidTransform
    from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
    from pydrake.multibody.tree import (
        FixedOffsetFrame,
        LinearBushingRollPitchYaw,
        PdControllerGains,
    )
    from pydrake.systems.framework import DiagramBuilder

    own = builder is None
    builder = DiagramBuilder() if own else builder
    config = MultibodyPlantConfig(
        time_step=time_step_s,
        discrete_contact_approximation=contact.approximation,
        stiction_tolerance=contact.stiction_tolerance_m_s,
        contact_model="point",
    )
    plant, scene_graph = AddMultibodyPlant(config, builder)
    ice = add_ice(plant, sheet, contact, visuals=meshes)
    robot = add_robot(
        plant, spec, contact, wheel_torque_limit_n_m=control.wheel_torque_limit_n_m, meshes=meshes
    )
    stones = [
        add_stone(
            plant,
            f"stone_{k}",
            stone,
            contact,
            handle_rgba=(0.85, 0.1, 0.1, 1.0) if k == 0 else (0.95, 0.8, 0.1, 1.0),
        )
        for k in range(n_stones)
    ]
    hand = plant.AddFrame(FixedOffsetFrame(GRIP_HAND_FRAME, robot.hand_frame, _handle_in_hand()))
    held = plant.AddFrame(
        FixedOffsetFrame(
            "grip_stone",
            stones[0].body.body_frame(),
            RigidTransform(vec([0.0, 0.0, spec.handle_height_m])),
        )
    )
    k, c = control.grip_stiffness_n_m, control.grip_damping_n_s_m
    grip = plant.AddForceElement(
        LinearBushingRollPitchYaw(
            hand,
            held,
            vec([0.0, 0.0, control.grip_yaw_stiffness_n_m_rad]),
            vec([0.0, 0.0, control.grip_yaw_damping_n_m_s_rad]),
            vec([k, k, 0.0]),
            vec([c, c, 0.0]),
        )
    )
    gains = PdControllerGains(p=control.arm_kp_n_m_rad, d=control.arm_kd_n_m_s_rad)
    for joint in robot.arm_joints:
        plant.GetJointActuatorByName(
            f"{joint.name()}_motor", robot.arm_instance
        ).set_controller_gains(gains)
    plant.Finalize()
    filter_stone_geometry(scene_graph, ice, stones, held=stones[0])
    filter_robot_geometry(scene_graph, robot, ice)
    diagram = builder.Build() if own else None
    return RobotScene(diagram, plant, scene_graph, robot, stones, grip)
