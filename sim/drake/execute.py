"""Drake executes a robot trajectory: the push on the ice, the release, the braking.

Two scenes run side by side, one plant step ``dt`` at a time (``dt`` at most
``ContactParams.time_step_s``, chosen so that the release falls on a step):

* the robot scene (discrete, :mod:`sim.drake.robot`): the robot, the held stone and the resting
  stones, every robot body with its collision shape;
* the stones' scene (continuous, :class:`sim.drake.glide.StoneScene`), which owns every stone
  that is not in the hand: their ice friction and every stone-stone impact, before the hand-off
  as after it, are resolved there, with the stone-stone contact of the glide.

Each step in which a free stone is within 2 m of the base (checked every 50 ms; the robot
reaches ~1.2 m) the stones' states are copied from the stones' scene into the robot scene, the
robot scene steps, and the impulse that each robot body gave each stone in that step (the contact
forces times ``dt``) is applied to that stone in the stones' scene, which then advances to the
same time. Until the release the held stone is the robot scene's alone (parked off the sheet in
the stones' scene, its contact with other stones resolved in the robot scene and passed on like
a robot body's); at the release its planar state is handed over. So a stone the robot touches
is pushed in both, and the contact is recorded (body, stone, impulse, peak force). The hand-off
ends the robot scene (by default once the base has stopped; ``handoff_s`` sets it) and the
stones' scene runs on alone; the stones it holds at the hand-off are not moved by it, so the
hand-off does not change an outcome unless the robot would have touched a stone later.

Every step the executor reads the robot scene's state and sets the actuation, a zero-order hold:

* Base: :class:`sim.drake.control.BaseController` (traction-aware wheel torques), each motor
  limited to the wheel-speed limit ``RobotSpec.max_wheel_speed_m_s`` (no torque that would
  drive its wheel faster), as the planner's wheel-speed constraint assumes.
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
after it, so the velocity is continuous), the base and arm tracking errors, the wheels'
horizontal contact forces (peak total against F_m_h, peak per wheel against mu N), each wheel's
normal and horizontal contact force at every step (:class:`WheelForceLog`, from Drake's contact
results), the time any wheel slides on the ice in each phase (push, braking, stopped), the time
a wheel motor is held at its speed limit and the peak wheel speed, the arm's joint rates against
their limits, every robot-stone contact and the robot's smallest clearance to a stone after the
release.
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
from sim.drake.glide import StoneScene
from sim.drake.robot import GRIP_HAND_FRAME, RobotScene, build_robot_scene
from sim.drake.scene import DEFAULT_CONTACT, ContactParams, release_stone_geometry
from sim.ice.params import IceModel, PaperIce
from sim.params import GRAVITY, PAPER_SHEET, PAPER_STONE, Sheet, Stone

__all__ = [
    "ReleaseMeasurement",
    "TrackingErrors",
    "RobotStoneContact",
    "LimitUse",
    "WheelForceLog",
    "ExecutionResult",
    "execute",
    "PHASES",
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
_PAPER_ICE = PaperIce()
PHASES = ("push", "braking", "stopped")
"""The phases of a throw: to the release, the base's reference still moving, at rest."""

_GRASP_XY_TOL_M = 0.01
"""Largest horizontal distance [m] between the hand's handle frame and ``stone_xy[0]`` at t[0]."""
_GRASP_Z_TOL_M = 0.02
"""Largest error [m] of the handle frame's height against ``RobotSpec.handle_height_m`` at t[0]."""
_REST_SPEED_M_S = 0.01
"""The base counts as stopped below this speed [m/s] (and this yaw rate [rad/s])."""
_SLIP_FACTOR = 10.0
"""A wheel slides when its contact point slips faster than this many stiction tolerances: below
the tolerance friction is a steep viscous law (a rolling wheel creeps at a fraction of it), at
ten times it the friction is within a few per cent of mu N."""
_SYNC_RANGE_M = 2.0
"""Stones within this distance [m] of the base centre are exchanged with the robot scene every
step; while none is, the stones' scene is advanced only every ``_CHECK_STEPS`` steps (it is
autonomous then, and catching up is exact). The robot reaches ~1.2 m from its centre (arm and
stone radius), and in 25 steps of 2 ms a stone and the robot close in by at most
2 x 2.7 m/s x 0.05 s = 0.27 m."""
_CHECK_STEPS = 25
"""Steps between two proximity checks of the stones (see ``_SYNC_RANGE_M``)."""
_CLEARANCE_STEPS = 5
"""Steps between two clearance measurements after the release (10 ms: at most 2.7 cm of relative
motion between two; a contact is recorded at every step regardless)."""
_CLEARANCE_RANGE_M = 0.1
"""Robot-stone distances are tracked up to this range [m] (farther counts as clear)."""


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


class RobotStoneContact(NamedTuple):
    """A robot body's contact with one stone over the run.

    Attributes:
        body: The robot body's name (e.g. ``scout_base_link``, ``wheel_front_left``,
            ``j2s6s200_link_6``).
        stone: The stone's index (0: the thrown stone, then the layout's).
        phase: The phase of the first touch (one of :data:`PHASES`).
        first_time_s: Time of the first touch [s].
        after_release: True if the contact went on or began after the release.
        impulse_n_s: The total impulse the body gave the stone [N s] (sum of |f| dt).
        peak_force_n: The largest force [N].
    """

    body: str
    stone: int
    phase: str
    first_time_s: float
    after_release: bool
    impulse_n_s: float
    peak_force_n: float


class LimitUse(NamedTuple):
    """How the run used the robot's limits (the planner's limits, see :mod:`planning.optimize`).

    Attributes:
        wheel_slip_s: Per phase (:data:`PHASES`), the time [s] at least one wheel slid on the
            ice (its friction at mu N).
        wheel_speed_limit_s: Time [s] at least one wheel motor was held at the wheel-speed limit.
        peak_wheel_speed_m_s: Largest rolling speed |omega r| of a wheel [m/s].
        wheel_speed_limit_m_s: The limit ``RobotSpec.max_wheel_speed_m_s`` [m/s].
        peak_joint_rate_ratio: Largest |q'| / limit of an arm joint.
        peak_joint: The arm joint (1-6) where it was reached.
        joint_rate_limit_s: Time [s] at least one arm joint was beyond its rate limit.
    """

    wheel_slip_s: dict
    wheel_speed_limit_s: float
    peak_wheel_speed_m_s: float
    wheel_speed_limit_m_s: float
    peak_joint_rate_ratio: float
    peak_joint: int
    joint_rate_limit_s: float


class WheelForceLog(NamedTuple):
    """Each wheel's contact force from the ice at every step of the robot scene (Drake's contact
    results), wheels in ``robots.params.WHEEL_NAMES`` order (the planner's, ``RobotSpec.
    wheel_contact_points_in_base``).

    Attributes:
        t: (K,) the end time [s] of each step.
        phase: (K,) index into :data:`PHASES` of each step.
        normal_n: (K, 4) each wheel's normal contact force [N] (its load on the ice).
        horizontal_n: (K, 4, 2) the ice's force on each wheel in the sheet's plane, (x, y) in
            the sheet frame [N] (the ice is level: the friction force).
    """

    t: np.ndarray
    phase: np.ndarray
    normal_n: np.ndarray
    horizontal_n: np.ndarray

    def in_phase(self, phase: str) -> np.ndarray:
        """(K,) flags of the steps in ``phase`` (one of :data:`PHASES`)."""
        return self.phase == PHASES.index(phase)


@dataclass(frozen=True, eq=False)
class ExecutionResult:
    """What the robot scene produced.

    Attributes:
        release: The stone's state at the release.
        tracking: The robot's tracking errors.
        peak_traction_n: Largest total horizontal wheel-ice force [N].
        peak_traction_ratio: ``peak_traction_n / F_m_h``.
        peak_wheel_friction_ratio: Largest |f_t| / (mu f_n) of one wheel (1: sliding).
        limits: How the run used the wheel-slip, wheel-speed and joint-rate limits.
        contacts: Every robot body's contact with a stone (empty: none touched).
        min_clearance_m: Smallest distance of a robot body to a stone after the release [m]
            (<= 0: touching; inf: none within 0.1 m).
        handoff_time_s: Time [s] at the end of the robot scene (the base stopped).
        stone_poses: (K, 7) each stone's [qw, qx, qy, qz, x, y, z] at ``handoff_time_s``.
        stone_velocities: (K, 6) each stone's [wx, wy, wz, vx, vy, vz] in the world.
        time_step_s: The plant's step [s].
        steps: Number of steps.
        wall_time_s: Wall-clock time of the robot scene, building included [s].
        robot_mass_kg: Mass the wheels carry [kg].
        wheel_friction: Wheel-ice friction coefficient.
        stones: The stones' scene, at ``handoff_time_s`` (run it to rest with
            :meth:`StoneScene.run_to_rest`).
        log_t: (S,) logged times [s].
        log_q: (S, nq) the robot scene's positions at them (for replays).
        wheel_forces: Each wheel's normal and horizontal contact force at every step.
    """

    release: ReleaseMeasurement
    tracking: TrackingErrors
    peak_traction_n: float
    peak_traction_ratio: float
    peak_wheel_friction_ratio: float
    limits: LimitUse
    contacts: tuple[RobotStoneContact, ...]
    min_clearance_m: float
    handoff_time_s: float
    stone_poses: np.ndarray
    stone_velocities: np.ndarray
    time_step_s: float
    steps: int
    wall_time_s: float
    robot_mass_kg: float
    wheel_friction: float
    stones: StoneScene = field(repr=False)
    log_t: np.ndarray = field(repr=False)
    log_q: np.ndarray = field(repr=False)
    wheel_forces: WheelForceLog = field(repr=False)


def _yaw(R: np.ndarray) -> float:
    return math.atan2(R[1, 0], R[0, 0])


def _settled(spec: RobotSpec, loads_n, contact: ContactParams, weight_n: float):
    """The base's height z [m], roll and pitch [rad] at which each wheel sinks into the ice by
    its load over the contact stiffness: ``loads_n`` (4,) [N] in WHEEL_NAMES order, or None
    for the weight shared equally. Wheel i at (x_i, y_i) sinks by -(z + y_i roll - x_i pitch),
    to first order; loads affine in the contact positions (the planner's rigid chassis on four
    equal springs) are met exactly, others in the least-squares sense."""
    k = contact.ice_stiffness_n_m
    if loads_n is None:
        return -weight_n / (4.0 * k), 0.0, 0.0
    xy = spec.wheel_contact_points_in_base[:, :2]
    rows = np.column_stack([np.ones(4), xy[:, 1], -xy[:, 0]])
    z, roll, pitch = np.linalg.lstsq(rows, -np.asarray(loads_n, dtype=float) / k, rcond=None)[0]
    return float(z), float(roll), float(pitch)


def _place(
    scene: RobotScene, ctx, trajectory: Trajectory, layout, spec, contact, loads_n=None
) -> None:
    """Set the initial state: base and arm from the trajectory, the stone in the hand; the
    base settled on its wheels under ``loads_n`` (:func:`_settled`)."""
    from pydrake.math import RigidTransform, RollPitchYaw
    from pydrake.multibody.math import SpatialVelocity

    plant, robot = scene.plant, scene.robot
    start = trajectory.sample(trajectory.t[0])
    x, y, psi = start.base_pose[0]
    z, roll, pitch = _settled(spec, loads_n, contact, robot.mass_kg * GRAVITY)
    X_base = RigidTransform(RollPitchYaw(roll, pitch, psi), vec([x, y, z]))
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


def _stone_states(scene: RobotScene, ctx) -> tuple[np.ndarray, np.ndarray]:
    """Each stone's pose (K, 7) and velocity (K, 6) in the robot scene."""
    instances = [s.body.model_instance() for s in scene.stones]
    q = [scene.plant.GetPositions(ctx, i) for i in instances]
    v = [scene.plant.GetVelocities(ctx, i) for i in instances]
    return np.array(q), np.array(v)


def _stones_scene(scene: RobotScene, ctx, t0: float, world: tuple) -> StoneScene:
    """The stones' scene of the robot scene's stones at ``t0``, the held stone parked; ``world``
    is (sheet, stone, contact, ice)."""
    sheet, stone, contact, ice = world
    stones = StoneScene(
        *_stone_states(scene, ctx), t_start_s=t0, sheet=sheet, stone=stone, contact=contact, ice=ice
    )
    stones.park(0)
    return stones


class _Coupled:
    """The robot scene and the stones' scene stepped together, and the measurements of each step
    (see the module docstring)."""

    def __init__(self, scene: RobotScene, root, stones: StoneScene, spec: RobotSpec, contact):
        plant, robot = scene.plant, scene.robot
        self.scene, self.ctx_root, self.stones, self.plant = scene, root, stones, plant
        self.ctx = plant.GetMyMutableContextFromRoot(root)
        self.tracking = _Tracker()
        self.instances = [s.body.model_instance() for s in scene.stones]
        self.stone_of = {s.body.index(): i for i, s in enumerate(scene.stones)}
        robot_bodies = plant.GetBodyIndices(robot.base_instance) + plant.GetBodyIndices(
            robot.arm_instance
        )
        self.body_name = {b: plant.get_body(b).name() for b in robot_bodies}
        self.held_body = scene.stones[0].body.index()
        self.world = plant.world_body().index()
        self.wheels = {j.child_body().index() for j in robot.wheel_joints}
        self.wheel_v = np.array([j.velocity_start() for j in robot.wheel_joints])
        self.arm_v = np.array([j.velocity_start() for j in robot.arm_joints])
        self.rate_limits = np.array(robot.arm_velocity_limits_rad_s)
        self.wheel_radius, self.mu = robot.wheel_radius_m, robot.wheel_friction
        self.speed_limit = spec.max_wheel_speed_m_s
        self.slip_speed = _SLIP_FACTOR * contact.stiction_tolerance_m_s
        self.robot_geometries = set(robot.geometries)
        self.stone_geometry = {g: i for i, s in enumerate(scene.stones) for g in s.shape_geometries}
        self.contacts_port = plant.get_contact_results_output_port()
        self.slip_s = dict.fromkeys(PHASES, 0.0)
        self.speed_limit_s = self.rate_limit_s = 0.0
        self.peak_wheel_speed = self.peak_rate = self.peak_force = self.peak_ratio = 0.0
        self.peak_joint = 1
        self.wheel_order = {j.child_body().index(): n for n, j in enumerate(robot.wheel_joints)}
        self.loads: np.ndarray | None = None
        self.measure_loads = True
        self.touches: dict[tuple[str, int], list] = {}
        self.clearance = math.inf
        self.wheel_log: list[tuple[float, int, np.ndarray, np.ndarray]] = []

    def stone_states(self) -> tuple[np.ndarray, np.ndarray]:
        """Each stone's pose (K, 7) and velocity (K, 6) in the robot scene."""
        return _stone_states(self.scene, self.ctx)

    def wheel_torques(self, torques: np.ndarray, v: np.ndarray, dt: float) -> np.ndarray:
        """The motors' torques: none that drives a wheel at the speed limit faster."""
        omega = v[self.wheel_v]
        speed = np.abs(omega) * self.wheel_radius
        self.peak_wheel_speed = max(self.peak_wheel_speed, float(speed.max()))
        held = (speed >= self.speed_limit) & (torques * omega > 0.0)
        if held.any():
            self.speed_limit_s += dt
        return np.where(held, 0.0, torques)

    def joint_rates(self, v: np.ndarray, dt: float) -> None:
        """Record the arm's joint rates against their limits."""
        ratio = np.abs(v[self.arm_v]) / self.rate_limits
        worst = int(np.argmax(ratio))
        if ratio[worst] > self.peak_rate:
            self.peak_rate, self.peak_joint = float(ratio[worst]), worst + 1
        if ratio[worst] > 1.0:
            self.rate_limit_s += dt

    def exchange_before(self, k: int, n_push: int) -> None:
        """Before the step from step ``k``: copy every free stone from the stones' scene into the
        robot scene; at the release (``k == n_push``) hand the held stone over: its planar state
        goes into the stones' scene (which keeps its own height, tilt and vertical motion: the
        two scenes' ice contacts are in equilibrium at depths a few um apart) and its contact
        with the other stones becomes the stones' scene's."""
        if k == n_push:
            q0, v0 = self.stone_states()
            yaw = 2.0 * math.atan2(q0[0, 3], q0[0, 0])
            pose = np.array([math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw), 0.0, 0.0, 0.0])
            pose[4:6], pose[6] = q0[0, 4:6], self.stones.rest_height_m
            twist = np.array([0.0, 0.0, v0[0, 2], v0[0, 3], v0[0, 4], 0.0])
            self.stones.unpark(0, pose, twist)
            sg = self.scene.scene_graph
            release_stone_geometry(
                sg,
                sg.GetMyMutableContextFromRoot(self.ctx_root),
                self.scene.stones,
                self.scene.stones[0],
            )
        q, v = self.stones.states()
        for i in range(0 if k >= n_push else 1, len(self.instances)):
            self.plant.SetPositions(self.ctx, self.instances[i], q[i])
            self.plant.SetVelocities(self.ctx, self.instances[i], v[i])

    def stones_near(self, pose) -> bool:
        """True if a free stone is within ``_SYNC_RANGE_M`` of the base."""
        q, _ = self.stones.states()
        free = ~self.stones.parked
        near = np.hypot(q[free, 4] - pose[0], q[free, 5] - pose[1]) < _SYNC_RANGE_M
        return bool(near.any())

    def after_step(self, t: float, dt: float, phase: str, held: bool) -> None:
        """Measure the step that ended at ``t`` and pass its robot-stone impulses on."""
        results = self.contacts_port.Eval(self.ctx)
        total, slid, loads, horizontal = 0.0, False, np.zeros(4), np.zeros((4, 2))
        for n in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(n)
            a, b = info.bodyA_index(), info.bodyB_index()
            if a == self.world and b in self.stone_of:  # a foot on the ice
                continue
            f = np.asarray(info.contact_force())
            if a in self.wheels or b in self.wheels:
                if a in self.stone_of or b in self.stone_of:
                    self._touch(a, b, f, info, t, dt, phase, held)
                    continue
                nhat = info.point_pair().nhat_BA_W
                fn = float(f @ nhat)
                wheel = self.wheel_order[a if a in self.wheels else b]
                loads[wheel] += abs(fn)
                horizontal[wheel] += f[:2] if b in self.wheels else -f[:2]  # f acts on B
                ft = float(np.linalg.norm(f - fn * nhat))
                total += ft
                if fn != 0.0:
                    self.peak_ratio = max(self.peak_ratio, ft / (self.mu * abs(fn)))
                slid |= info.slip_speed() > self.slip_speed
            elif (a in self.stone_of) != (b in self.stone_of):
                if a in self.body_name or b in self.body_name:
                    self._touch(a, b, f, info, t, dt, phase, held)
            elif held and self.held_body in (a, b):  # the held stone strikes a stone
                self._touch(a, b, f, info, t, dt, phase, held)
        self.peak_force = max(self.peak_force, total)
        self.wheel_log.append((t, PHASES.index(phase), loads, horizontal))
        if self.measure_loads:
            self.loads = loads
        if slid:
            self.slip_s[phase] += dt

    def _touch(self, a, b, f, info, t, dt, phase, held) -> None:
        """Record body a's force -f and body b's +f on a stone and pass the stone's impulse on
        (the held stone counts as a robot body until the release)."""
        if held and a == self.held_body:
            robot, stone_body, force = a, b, f
        elif held and b == self.held_body:
            robot, stone_body, force = b, a, -f
        elif b in self.stone_of:
            robot, stone_body, force = a, b, f
        else:
            robot, stone_body, force = b, a, -f
        stone = self.stone_of[stone_body]
        body = "held_stone" if robot == self.held_body else self.body_name[robot]
        record = self.touches.setdefault((body, stone), [phase, float(t - dt), not held, 0.0, 0.0])
        record[2] = record[2] or not held
        magnitude = float(np.linalg.norm(force))
        record[3] += magnitude * dt
        record[4] = max(record[4], magnitude)
        if not (held and stone == 0):
            self.stones.apply_impulse(stone, force * dt, info.contact_point())

    def clearance_after_release(self) -> None:
        """Track the smallest robot-stone distance (within 0.1 m) after the release."""
        sg_ctx = self.scene.scene_graph.GetMyContextFromRoot(self.ctx_root)
        query = self.scene.scene_graph.get_query_output_port().Eval(sg_ctx)
        for pair in query.ComputeSignedDistancePairwiseClosestPoints(_CLEARANCE_RANGE_M):
            a, b = pair.id_A, pair.id_B
            if (a in self.robot_geometries and b in self.stone_geometry) or (
                b in self.robot_geometries and a in self.stone_geometry
            ):
                self.clearance = min(self.clearance, float(pair.distance))

    def contacts(self) -> tuple[RobotStoneContact, ...]:
        """The robot-stone contacts recorded, by first touch."""
        found = [
            RobotStoneContact(body, stone, *record)
            for (body, stone), record in self.touches.items()
        ]
        return tuple(sorted(found, key=lambda c: (c.first_time_s, c.stone, c.body)))

    def wheel_forces(self) -> WheelForceLog:
        """The wheels' contact forces recorded at every step."""
        log = self.wheel_log
        return WheelForceLog(
            np.array([t for t, _, _, _ in log]),
            np.array([p for _, p, _, _ in log], dtype=int),
            np.array([n for _, _, n, _ in log]).reshape(-1, 4),
            np.array([h for _, _, _, h in log]).reshape(-1, 4, 2),
        )

    def limits(self) -> LimitUse:
        """The limit use recorded."""
        return LimitUse(
            dict(self.slip_s),
            self.speed_limit_s,
            self.peak_wheel_speed,
            self.speed_limit,
            self.peak_rate,
            self.peak_joint,
            self.rate_limit_s,
        )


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


def _release(held, ctx, t: float) -> ReleaseMeasurement:
    X, V = held.EvalPoseInWorld(ctx), held.EvalSpatialVelocityInWorld(ctx)
    p, w = X.translation(), V.translational()
    return ReleaseMeasurement(
        float(t),
        float(p[0]),
        float(p[1]),
        math.hypot(w[0], w[1]),
        math.atan2(w[1], w[0]),
        float(V.rotational()[2]),
    )


def _open_grip(scene: RobotScene, ctx) -> None:
    for constants in ("ForceStiffness", "ForceDamping", "TorqueStiffness", "TorqueDamping"):
        getattr(scene.grip, f"Set{constants}Constants")(ctx, np.zeros(3))


class _Schedule(NamedTuple):
    """The step counts of a run: release step, earliest and latest end, the reference."""

    n_push: int
    dt: float
    n_min: int
    n_max: int
    n_handoff: int | None
    tau: np.ndarray


def _schedule(trajectory, contact, control, brake, handoff_s) -> _Schedule:
    t0, t_rel = float(trajectory.t[0]), trajectory.release_time_s
    n_push = max(1, math.ceil((t_rel - t0) / contact.time_step_s - 1e-9))
    dt = (t_rel - t0) / n_push
    v_end = float(np.hypot(*trajectory.sample(trajectory.t[-1]).base_velocity[0, :2]))
    t_stop = max(trajectory.t[-1] - t0 + v_end / brake, t_rel - t0 + control.post_release_s)
    _check_steps(n_push + (t_stop - (t_rel - t0) + control.max_brake_s) / dt)
    n_min = n_push + max(1, math.ceil((t_stop - (t_rel - t0)) / dt))
    n_max = n_min + math.ceil(control.max_brake_s / dt)
    n_handoff = None
    if handoff_s is not None:
        if not handoff_s > t_rel:
            raise InvalidParameter("handoff_s", handoff_s, f"> release_time_s = {t_rel:g} s")
        n_handoff = n_push + max(1, math.ceil((handoff_s - t_rel) / dt - 1e-9))
        _check_steps(n_handoff)
        n_max = max(n_max, n_handoff)
    return _Schedule(n_push, dt, n_min, n_max, n_handoff, np.arange(n_max + 1) * dt)


def _phase(k: int, plan: _Schedule, ref) -> str:
    """The phase of the step that ends at step ``k``."""
    if k <= plan.n_push:
        return "push"
    moving = np.any(np.abs(ref.velocity[k]) > 1e-9) or np.any(np.abs(ref.velocity[k - 1]) > 1e-9)
    return "braking" if moving else "stopped"


def _check(trajectory: Trajectory, control: ControlParams, contact: ContactParams) -> None:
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
    t0, t_rel = float(trajectory.t[0]), trajectory.release_time_s
    if t_rel <= t0:
        raise InvalidParameter("release_time_s", t_rel, f"> t[0] = {t0:g} s (a push before it)")
    if trajectory.n_arm_joints != 6:
        raise InvalidParameter("arm_q", f"{trajectory.n_arm_joints} joints", "6 arm joints")
    if trajectory.base_velocity is None:
        raise InvalidParameter("base_velocity", None, "a trajectory with velocities")


class _Tracker:
    """The largest tracking errors, to the release and after it."""

    def __init__(self) -> None:
        self.errors = np.zeros(5)

    def add(self, k: int, n_push: int, ref, pose, velocity, arm_q) -> None:
        position_error = math.hypot(ref.pose[k, 0] - pose[0], ref.pose[k, 1] - pose[1])
        if k > n_push:
            self.errors[4] = max(self.errors[4], position_error)
            return
        speed_error = math.hypot(*ref.velocity[k, :2]) - math.hypot(velocity[0], velocity[1])
        now = (
            position_error,
            abs(math.remainder(ref.pose[k, 2] - pose[2], 2.0 * math.pi)),
            float(np.max(np.abs(arm_q - ref.arm_q[k]))),
            abs(speed_error),
        )
        self.errors[:4] = np.maximum(self.errors[:4], now)

    def result(self) -> TrackingErrors:
        return TrackingErrors(*(float(e) for e in self.errors))


def _base_state(q, v, base_q: int, base_v: int):
    qw, qx, qy, qz = q[base_q : base_q + 4]
    psi = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    pose = (q[base_q + 4], q[base_q + 5], psi)
    velocity = (v[base_v + 3], v[base_v + 4], v[base_v + 2])
    return pose, velocity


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
    handoff_s: float | None = None,
    ice: IceModel = _PAPER_ICE,
    initial_wheel_loads_n=None,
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
        handoff_s: Time [s] (the trajectory's clock, after the release) at which the robot
            scene ends; default: once the base has stopped.
        ice: The ice of the stones' scene (:class:`sim.drake.glide.StoneScene`), where every
            stone not in the hand glides; the held stone slides with the stone's friction on
            the ice until the release, as the planner assumes.
        initial_wheel_loads_n: The wheels' normal loads (4,) [N] at ``t[0]`` (the planner's):
            the base starts tilted so that each wheel's contact carries its load; None for the
            robot's weight shared equally.

    Raises:
        InvalidParameter: The trajectory has no velocities, not six arm joints, a release at
            its first sample, or does not start with the stone in the hand; a hand-off before
            the release.
        ResourceLimitExceeded: The trajectory lasts longer than :data:`MAX_DURATION_S`, or would
            take more than :data:`MAX_STEPS` steps; raised before anything is built.
    """
    _check(trajectory, control, contact)
    from pydrake.systems.analysis import Simulator

    layout = np.asarray(layout_xy, dtype=float).reshape(-1, 2)
    t0 = float(trajectory.t[0])
    wall = time.perf_counter()
    n_push = max(1, math.ceil((trajectory.release_time_s - t0) / contact.time_step_s - 1e-9))
    scene = build_robot_scene(
        1 + len(layout),
        (trajectory.release_time_s - t0) / n_push,
        spec=spec,
        sheet=sheet,
        stone=stone,
        contact=contact,
        control=control,
        meshes=meshes,
    )
    plant, robot = scene.plant, scene.robot
    simulator = Simulator(scene.diagram)
    root = simulator.get_mutable_context()
    ctx = plant.GetMyMutableContextFromRoot(root)
    _place(scene, ctx, trajectory, layout, spec, contact, initial_wheel_loads_n)
    base = _controller(scene, ctx, spec, stone, control)
    brake = control.brake_fraction * spec.traction_limit_n / (base.mass - stone.mass_kg)
    plan = _schedule(trajectory, contact, control, brake, handoff_s)
    ref = base_reference(trajectory, t0 + plan.tau, brake)
    stones = _stones_scene(scene, ctx, t0, (sheet, stone, contact, ice))
    coupled = _Coupled(scene, root, stones, spec, contact)
    release, k, log_t, log_q = _run(
        simulator, scene, ctx, coupled, base, plan, ref, t0, log_period_s
    )
    poses, twists = coupled.stones.states()
    return ExecutionResult(
        release=release,
        tracking=coupled.tracking.result(),
        peak_traction_n=coupled.peak_force,
        peak_traction_ratio=coupled.peak_force / spec.traction_limit_n,
        peak_wheel_friction_ratio=coupled.peak_ratio,
        limits=coupled.limits(),
        contacts=coupled.contacts(),
        min_clearance_m=coupled.clearance,
        handoff_time_s=float(t0 + plan.tau[k]),
        stone_poses=poses,
        stone_velocities=twists,
        time_step_s=plan.dt,
        steps=k,
        wall_time_s=time.perf_counter() - wall,
        robot_mass_kg=robot.mass_kg,
        wheel_friction=robot.wheel_friction,
        stones=coupled.stones,
        log_t=np.array(log_t),
        log_q=np.array(log_q),
        wheel_forces=coupled.wheel_forces(),
    )


def _run(simulator, scene, ctx, coupled: _Coupled, base, plan: _Schedule, ref, t0, log_period_s):
    """The step loop: actuate, log, track, release, stop; exchange, step both scenes."""
    plant, robot = scene.plant, scene.robot
    arm_v = np.array([j.velocity_start() for j in robot.arm_joints])
    arm_q = np.array([j.position_start() for j in robot.arm_joints])
    base_q = robot.base_body.floating_positions_start()
    base_v = robot.base_body.floating_velocities_start_in_v()
    ports = (
        plant.get_actuation_input_port(robot.base_instance),
        plant.get_actuation_input_port(robot.arm_instance),
        plant.get_desired_state_input_port(robot.arm_instance),
    )
    log_t, log_q, next_log = [], [], 0.0
    release = None
    simulator.Initialize()
    k, near = 0, False
    while True:
        q, v = plant.GetPositions(ctx), plant.GetVelocities(ctx)
        pose, velocity = _base_state(q, v, base_q, base_v)
        torques = base.torques(
            pose, velocity, ref.pose[k], ref.velocity[k], ref.acceleration[k], coupled.loads
        )
        ports[0].FixValue(ctx, coupled.wheel_torques(torques, v, plan.dt))
        ports[1].FixValue(ctx, -plant.CalcGravityGeneralizedForces(ctx)[arm_v])
        ports[2].FixValue(ctx, np.concatenate([ref.arm_q[k], ref.arm_dq[k]]))
        coupled.joint_rates(v, plan.dt if k else 0.0)
        if plan.tau[k] + 1e-9 >= next_log:
            log_t.append(t0 + plan.tau[k])
            log_q.append(q.copy())
            next_log += log_period_s
        coupled.tracking.add(k, plan.n_push, ref, pose, velocity, q[arm_q])
        if k == plan.n_push:
            release = _release(scene.stones[0].body, ctx, t0 + plan.tau[k])
            _open_grip(scene, ctx)
            base.release(float(scene.stones[0].body.default_mass()))
        if k == plan.n_push or k % _CHECK_STEPS == 0:
            coupled.stones.advance_to(t0 + plan.tau[k])
            near = coupled.stones_near(pose)
        if k > plan.n_push and near and k % _CLEARANCE_STEPS == 0:
            coupled.clearance_after_release()
        stopped = math.hypot(velocity[0], velocity[1]) < _REST_SPEED_M_S
        if plan.n_handoff is not None:
            if k >= plan.n_handoff:
                break
        elif k >= plan.n_min and (
            (stopped and abs(velocity[2]) < _REST_SPEED_M_S) or k >= plan.n_max
        ):
            break
        synced = near or k == plan.n_push
        if synced:
            coupled.stones.advance_to(t0 + plan.tau[k])
            coupled.exchange_before(k, plan.n_push)
        simulator.AdvanceTo(plan.tau[k + 1])
        coupled.after_step(t0 + plan.tau[k + 1], plan.dt, _phase(k + 1, plan, ref), k < plan.n_push)
        if synced:
            coupled.stones.advance_to(t0 + plan.tau[k + 1])
        k += 1
    coupled.stones.advance_to(t0 + plan.tau[k])
    assert release is not None  # n_min > n_push and n_handoff > n_push: the release was passed
    return release, k, log_t, log_q
