"""Drake executes a robot trajectory: the push on the ice, the release, the braking.

The robot scene (discrete, :mod:`sim.drake.scene`) holds the robot, the thrown stone (index 0)
and the resting stones. Every plant step ``dt`` (at most ``ContactParams.time_step_s``, chosen
so that the release falls on a step) the executor reads the state and sets the actuation, a
zero-order hold:

* Base: :class:`sim.drake.control.BaseController` (traction-aware wheel torques).
* Arm: Drake's implicit joint PD (``PdControllerGains``, SAP) on the trajectory's joint angles
  and rates, plus gravity compensation as feed-forward, clamped to the URDF's effort limits.
* Grip: a bushing (``LinearBushingRollPitchYaw``) between the hand's handle frame
  (``robots.model.HANDLE_FRAME``) and the stone's handle point, stiff horizontally and in yaw,
  free vertically and in roll and pitch. The stone's weight stays on the ice, as the planner
  assumes, and no statically indeterminate vertical load path couples the arm's height error
  to the stone's friction, as a weld constraint would (a weld against stiff ice turns 0.1 mm of
  hand height into tens of newtons of normal force). At the release its stiffness and damping
  constants are set to zero in the context: from the next step the stone is free.

Measured: the stone's state at the release (the last held state; the grip applies no force
after it, so the velocity is continuous), the base and arm tracking errors, and the wheels'
horizontal contact forces (peak total against F_m_h, peak per wheel against mu N).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from robots.errors import InvalidParameter, ResourceLimitExceeded
from robots.params import PAPER_ROBOT, RobotSpec
from robots.trajectory import Trajectory
from sim.drake._eigen import vec
from sim.drake.control import DEFAULT_CONTROL, BaseController, ControlParams, base_reference
from sim.drake.robot import GRIP_HAND_FRAME, RobotScene, build_robot_scene
from sim.drake.scene import DEFAULT_CONTACT, ContactParams
from sim.params import GRAVITY, PAPER_SHEET, PAPER_STONE, Sheet, Stone

__all__ = [
    "ReleaseMeasurement",
    "TrackingErrors",
    "ExecutionResult",
    "execute",
    "MAX_DURATION_S",
    "MAX_STEPS",
]

MAX_DURATION_S = 120.0
"""Longest trajectory [s] (``t[-1] - t[0]``) :func:`execute` runs. A real throw lasts 5-10 s;
at the default 2 ms step 120 s is 60,000 steps, about a minute and a half of wall time."""
MAX_STEPS = 200_000
"""Most plant steps :func:`execute` may plan for (push, glide to the trajectory's end, braking
and the ``max_brake_s`` reserve). Computing the references peaks at ~650 bytes per step (170
kept), so this bounds them to ~130 MB; it allows a 6 s plan at a 55 us step, or the longest plan
at 0.6 ms."""

_GRASP_XY_TOL_M = 0.01
"""Largest horizontal distance [m] between the hand's handle frame and ``stone_xy[0]`` at t[0]."""
_GRASP_Z_TOL_M = 0.02
"""Largest error [m] of the handle frame's height against ``RobotSpec.handle_height_m`` at t[0]."""
_REST_SPEED_M_S = 0.01
"""The base counts as stopped below this speed [m/s] (and this yaw rate [rad/s])."""


class ReleaseMeasurement(NamedTuple):
    """The stone's state in Drake at the release, sheet frame.

    Attributes:
        time_s: Release time [s].
        x_m, y_m: Stone centre [m].
        speed_m_s: Speed [m/s].
        heading_rad: Direction of the velocity [rad].
        yaw_rate_rad_s: The stone's spin [rad/s].
    """

    time_s: float
    x_m: float
    y_m: float
    speed_m_s: float
    heading_rad: float
    yaw_rate_rad_s: float

    @property
    def velocity(self) -> np.ndarray:
        """Velocity (vx, vy) in [m/s]."""
        return self.speed_m_s * np.array([math.cos(self.heading_rad), math.sin(self.heading_rad)])


class TrackingErrors(NamedTuple):
    """Largest tracking errors of the robot, up to the release and after it.

    Attributes:
        base_position_m: Largest distance [m] of the base from the planned pose, to the release.
        base_heading_rad: Largest heading error [rad], to the release.
        arm_joint_rad: Largest arm joint angle error [rad], to the release.
        base_speed_m_s: Largest forward speed error [m/s], to the release.
        base_position_after_m: Largest base distance [m] from the reference after the release.
    """

    base_position_m: float
    base_heading_rad: float
    arm_joint_rad: float
    base_speed_m_s: float
    base_position_after_m: float


@dataclass(frozen=True, eq=False)
class ExecutionResult:
    """What the robot scene produced.

    Attributes:
        release: The stone's state at the release.
        tracking: The robot's tracking errors.
        peak_traction_n: Largest total horizontal wheel-ice force [N].
        peak_traction_ratio: ``peak_traction_n / F_m_h``.
        peak_wheel_friction_ratio: Largest |f_t| / (mu f_n) of one wheel (1: sliding).
        handoff_time_s: Time [s] at the end of the robot scene (the base stopped).
        stone_poses: (K, 7) each stone's [qw, qx, qy, qz, x, y, z] at ``handoff_time_s``.
        stone_velocities: (K, 6) each stone's [wx, wy, wz, vx, vy, vz] in the world.
        time_step_s: The plant's step [s].
        steps: Number of steps.
        wall_time_s: Wall-clock time of the robot scene, building included [s].
        robot_mass_kg: Mass the wheels carry [kg].
        wheel_friction: Wheel-ice friction coefficient.
        log_t: (S,) logged times [s].
        log_q: (S, nq) the robot scene's positions at them (for replays).
    """

    release: ReleaseMeasurement
    tracking: TrackingErrors
    peak_traction_n: float
    peak_traction_ratio: float
    peak_wheel_friction_ratio: float
    handoff_time_s: float
    stone_poses: np.ndarray
    stone_velocities: np.ndarray
    time_step_s: float
    steps: int
    wall_time_s: float
    robot_mass_kg: float
    wheel_friction: float
    log_t: np.ndarray = field(repr=False)
    log_q: np.ndarray = field(repr=False)


def _yaw(R: np.ndarray) -> float:
    return math.atan2(R[1, 0], R[0, 0])


def _place(scene: RobotScene, ctx, trajectory: Trajectory, layout, spec, contact) -> None:
    """Set the initial state: base and arm from the trajectory, the stone in the hand."""
    from pydrake.math import RigidTransform, RollPitchYaw
    from pydrake.multibody.math import SpatialVelocity

    plant, robot = scene.plant, scene.robot
    start = trajectory.sample(trajectory.t[0])
    x, y, psi = start.base_pose[0]
    sink = robot.mass_kg * GRAVITY / (4.0 * contact.ice_stiffness_n_m)
    X_base = RigidTransform(RollPitchYaw(0.0, 0.0, psi), vec([x, y, -sink]))
    plant.SetFreeBodyPose(ctx, robot.base_body, X_base)
    vx, vy, rate = start.base_velocity[0]
    plant.SetFreeBodySpatialVelocity(
        ctx, robot.base_body, SpatialVelocity(vec([0, 0, rate]), vec([vx, vy, 0]))
    )
    for joint, angle, speed in zip(robot.arm_joints, start.arm_q[0], start.arm_dq[0], strict=True):
        joint.set_angle(ctx, angle)
        joint.set_angular_rate(ctx, speed)
    X_hand = plant.GetFrameByName(GRIP_HAND_FRAME).CalcPoseInWorld(ctx)
    handle = X_hand.translation()
    gap = float(np.hypot(*(handle[:2] - trajectory.stone_xy[0])))
    if gap > _GRASP_XY_TOL_M:
        raise InvalidParameter(
            "trajectory",
            f"handle {gap:.4g} m from stone_xy[0] at t[0]",
            f"<= {_GRASP_XY_TOL_M:g} m (the arm must hold the stone)",
        )
    if abs(handle[2] - spec.handle_height_m) > _GRASP_Z_TOL_M:
        raise InvalidParameter(
            "trajectory",
            f"handle at height {handle[2]:.4g} m at t[0]",
            f"{spec.handle_height_m:g} +- {_GRASP_Z_TOL_M:g} m (the arm must hold the stone)",
        )
    poses = [(handle[0], handle[1], _yaw(X_hand.rotation().matrix()))]
    poses += [(px, py, 0.0) for px, py in layout]
    for body, (px, py, yaw) in zip(scene.stones, poses, strict=True):
        X = RigidTransform(RollPitchYaw(0.0, 0.0, yaw), vec([px, py, body.rest_height_m]))
        plant.SetFreeBodyPose(ctx, body.body, X)
    V_hand = plant.GetFrameByName(GRIP_HAND_FRAME).CalcSpatialVelocityInWorld(ctx)
    v_hand = V_hand.translational()
    held = SpatialVelocity(
        vec([0.0, 0.0, V_hand.rotational()[2]]), vec([v_hand[0], v_hand[1], 0.0])
    )
    plant.SetFreeBodySpatialVelocity(ctx, scene.stones[0].body, held)


def _controller(scene: RobotScene, ctx, spec: RobotSpec, stone: Stone, control) -> BaseController:
    plant, robot = scene.plant, scene.robot
    wheel = robot.wheel_joints[0].child_body()
    wheel_inertia = float(wheel.default_rotational_inertia().get_moments()[1])
    r = robot.wheel_radius_m
    instances = plant.GetBodyIndices(robot.base_instance) + plant.GetBodyIndices(robot.arm_instance)
    frame = robot.base_body.body_frame()
    M = plant.CalcSpatialInertia(ctx, frame, instances)
    yaw_inertia = float(M.CalcRotationalInertia().CopyToFullMatrix3()[2, 2])
    wheel_xy = spec.wheel_contact_points_in_base[:, :2]
    return BaseController(
        control,
        mass_kg=robot.mass_kg + stone.mass_kg + 4.0 * wheel_inertia / r**2,
        yaw_inertia_kg_m2=yaw_inertia,
        com_in_base_m=M.get_com(),
        wheel_xy_m=wheel_xy,
        wheel_radius_m=r,
        wheel_inertia_kg_m2=wheel_inertia,
        friction_limit_n=spec.traction_limit_n,
    )


def _wheel_traction(results, wheel_bodies, mu: float) -> tuple[float, float]:
    """Total horizontal wheel force [N] and the largest |f_t| / (mu f_n) of one wheel."""
    total = ratio = 0.0
    for i in range(results.num_point_pair_contacts()):
        info = results.point_pair_contact_info(i)
        if info.bodyA_index() in wheel_bodies or info.bodyB_index() in wheel_bodies:
            f, nhat = info.contact_force(), info.point_pair().nhat_BA_W
            fn = float(f @ nhat)
            ft = float(np.linalg.norm(f - fn * nhat))
            total += ft
            if fn != 0.0:
                ratio = max(ratio, ft / (mu * abs(fn)))
    return total, ratio


def _check_steps(steps: float) -> None:
    """Raise ResourceLimitExceeded if ``steps`` (a float estimate, maybe inf) exceeds MAX_STEPS."""
    if not steps <= MAX_STEPS:
        raise ResourceLimitExceeded(
            "simulation steps",
            steps,
            MAX_STEPS,
            "steps",
            "shorten the trajectory or raise ContactParams.time_step_s",
        )


def execute(
    trajectory: Trajectory,
    layout_xy=(),
    *,
    spec: RobotSpec = PAPER_ROBOT,
    sheet: Sheet = PAPER_SHEET,
    stone: Stone = PAPER_STONE,
    contact: ContactParams = DEFAULT_CONTACT,
    control: ControlParams = DEFAULT_CONTROL,
    meshes: bool = False,
    log_period_s: float = 1.0 / 30.0,
) -> ExecutionResult:
    """Run ``trajectory`` in the robot scene with resting stones at ``layout_xy``.

    Args:
        trajectory: Base poses, arm angles (and their rates) and the held stone, with the
            release at ``release_time_s`` > ``t[0]``. The arm at ``t[0]`` must hold the
            handle: handle frame within 1 cm of ``stone_xy[0]`` and 2 cm of the handle height.
        layout_xy: (M, 2) resting stones [m].
        spec: Robot parameters.
        sheet: Sheet geometry.
        stone: Stone parameters (the held one and the resting ones).
        contact: Contact parameters (``time_step_s`` is the largest step).
        control: Gains and limits.
        meshes: Load the arm's visual meshes (needed only for a viewer).
        log_period_s: Period [s] of the logged positions (for replays).

    Raises:
        InvalidParameter: The trajectory has no velocities, not six arm joints, a release at
            its first sample, or does not start with the stone in the hand.
        ResourceLimitExceeded: The trajectory lasts longer than :data:`MAX_DURATION_S`, or would
            take more than :data:`MAX_STEPS` steps; raised before anything is built.
    """
    duration = trajectory.duration_s
    if not duration <= MAX_DURATION_S:
        raise ResourceLimitExceeded(
            "trajectory duration",
            duration,
            MAX_DURATION_S,
            "s",
            "a throw lasts seconds; check the trajectory's times",
        )
    _check_steps((duration + control.max_brake_s) / contact.time_step_s)  # a lower bound
    from pydrake.systems.analysis import Simulator

    layout = np.asarray(layout_xy, dtype=float).reshape(-1, 2)
    t0, t_rel = float(trajectory.t[0]), trajectory.release_time_s
    if t_rel <= t0:
        raise InvalidParameter("release_time_s", t_rel, f"> t[0] = {t0:g} s (a push before it)")
    if trajectory.n_arm_joints != 6:
        raise InvalidParameter("arm_q", f"{trajectory.n_arm_joints} joints", "6 arm joints")
    if trajectory.base_velocity is None:
        raise InvalidParameter("base_velocity", None, "a trajectory with velocities")
    wall = time.perf_counter()
    n_push = max(1, math.ceil((t_rel - t0) / contact.time_step_s - 1e-9))
    dt = (t_rel - t0) / n_push
    scene = build_robot_scene(
        1 + len(layout),
        dt,
        spec=spec,
        sheet=sheet,
        stone=stone,
        contact=contact,
        control=control,
        meshes=meshes,
    )
    plant, robot = scene.plant, scene.robot
    simulator = Simulator(scene.diagram)
    ctx = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    _place(scene, ctx, trajectory, layout, spec, contact)
    base = _controller(scene, ctx, spec, stone, control)

    brake = control.brake_fraction * spec.traction_limit_n / base.mass
    v_end = float(np.hypot(*trajectory.sample(trajectory.t[-1]).base_velocity[0, :2]))
    t_stop = max(trajectory.t[-1] - t0 + v_end / brake, t_rel - t0 + control.post_release_s)
    _check_steps(n_push + (t_stop - (t_rel - t0) + control.max_brake_s) / dt)
    n_min = n_push + max(1, math.ceil((t_stop - (t_rel - t0)) / dt))
    n_max = n_min + math.ceil(control.max_brake_s / dt)
    tau = np.arange(n_max + 1) * dt
    ref = base_reference(trajectory, t0 + tau, brake)

    arm_v = np.array([j.velocity_start() for j in robot.arm_joints])
    arm_q = np.array([j.position_start() for j in robot.arm_joints])
    base_q, base_v = (
        robot.base_body.floating_positions_start(),
        robot.base_body.floating_velocities_start_in_v(),
    )
    ports = (
        plant.get_actuation_input_port(robot.base_instance),
        plant.get_actuation_input_port(robot.arm_instance),
        plant.get_desired_state_input_port(robot.arm_instance),
    )
    contacts = plant.get_contact_results_output_port()
    wheel_bodies = {j.child_body().index() for j in robot.wheel_joints}
    held = scene.stones[0].body

    errors = np.zeros(5)
    peak_force = peak_ratio = 0.0
    log_t, log_q, next_log = [], [], 0.0
    release = None
    simulator.Initialize()
    k = 0
    while True:
        q, v = plant.GetPositions(ctx), plant.GetVelocities(ctx)
        qw, qx, qy, qz = q[base_q : base_q + 4]
        psi = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        pose = (q[base_q + 4], q[base_q + 5], psi)
        velocity = (v[base_v + 3], v[base_v + 4], v[base_v + 2])
        ports[0].FixValue(
            ctx, base.torques(pose, velocity, ref.pose[k], ref.velocity[k], ref.acceleration[k])
        )
        ports[1].FixValue(ctx, -plant.CalcGravityGeneralizedForces(ctx)[arm_v])
        ports[2].FixValue(ctx, np.concatenate([ref.arm_q[k], ref.arm_dq[k]]))
        if tau[k] + 1e-9 >= next_log:
            log_t.append(t0 + tau[k])
            log_q.append(q.copy())
            next_log += log_period_s
        position_error = math.hypot(ref.pose[k, 0] - pose[0], ref.pose[k, 1] - pose[1])
        if k <= n_push:
            speed_error = math.hypot(*ref.velocity[k, :2]) - math.hypot(velocity[0], velocity[1])
            errors[:4] = np.maximum(
                errors[:4],
                (
                    position_error,
                    abs(math.remainder(ref.pose[k, 2] - psi, 2.0 * math.pi)),
                    float(np.max(np.abs(q[arm_q] - ref.arm_q[k]))),
                    abs(speed_error),
                ),
            )
        else:
            errors[4] = max(errors[4], position_error)
        if k > 0:
            total, ratio = _wheel_traction(contacts.Eval(ctx), wheel_bodies, robot.wheel_friction)
            peak_force, peak_ratio = max(peak_force, total), max(peak_ratio, ratio)
        if k == n_push:
            X, V = held.EvalPoseInWorld(ctx), held.EvalSpatialVelocityInWorld(ctx)
            p, w = X.translation(), V.translational()
            release = ReleaseMeasurement(
                float(t0 + tau[k]),
                float(p[0]),
                float(p[1]),
                math.hypot(w[0], w[1]),
                math.atan2(w[1], w[0]),
                float(V.rotational()[2]),
            )
            for constants in ("ForceStiffness", "ForceDamping", "TorqueStiffness", "TorqueDamping"):
                getattr(scene.grip, f"Set{constants}Constants")(ctx, np.zeros(3))
        stopped = math.hypot(velocity[0], velocity[1]) < _REST_SPEED_M_S
        if k >= n_min and ((stopped and abs(velocity[2]) < _REST_SPEED_M_S) or k >= n_max):
            break
        k += 1
        simulator.AdvanceTo(tau[k])
    assert release is not None  # n_min > n_push: the loop passed the release step

    poses, twists = [], []
    for body in scene.stones:
        i = body.body.model_instance()
        poses.append(plant.GetPositions(ctx, i))
        twists.append(plant.GetVelocities(ctx, i))
    return ExecutionResult(
        release=release,
        tracking=TrackingErrors(*(float(e) for e in errors)),
        peak_traction_n=peak_force,
        peak_traction_ratio=peak_force / spec.traction_limit_n,
        peak_wheel_friction_ratio=peak_ratio,
        handoff_time_s=float(t0 + tau[k]),
        stone_poses=np.array(poses),
        stone_velocities=np.array(twists),
        time_step_s=dt,
        steps=k,
        wall_time_s=time.perf_counter() - wall,
        robot_mass_kg=robot.mass_kg,
        wheel_friction=robot.wheel_friction,
        log_t=np.array(log_t),
        log_q=np.array(log_q),
    )
