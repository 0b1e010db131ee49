"""Whole-body trajectory optimisation of the push, from rest at the start line to the release.

Frame and scaling. The push runs from the start-line state (eq 31) to the throw-line state
(eq 30), both on one line of heading phi0, a distance d apart. The NLP is written in that line's
frame (s along phi0 from the base's start, l to its left, theta = psi - phi0) and without units:
lengths over d, speeds over U0, times over d / U0. Every throw then looks alike to the solver
(the base goes from (0, 0, 0) at rest to (1, 0, 0) at unit speed), whatever its speed, length
or heading; only the side lines (through phi0 and the start's y) and the wheel, traction and
torque limits (through U0^2 / d) tell throws apart. Solutions are mapped back to the sheet frame
exactly (a rotation and a scaling). Where each scaled quantity sits in the state and control
vectors is named once, in :data:`STATE` and :data:`CONTROL`.

Model. N intervals of equal length h = T / N, T free. Base: pose (s, l, theta) with rates and
accelerations constant over each interval (exact double integrator, so the motion between knots
is quadratic and :class:`robots.trajectory.Trajectory`'s Hermite sampling reproduces it). The
base rolls without lateral slip: the lateral velocity -s' sin theta + l' cos theta vanishes at
every knot. Arm (``arm="free"``): six plain joint angles as double integrators, kept on the ice
and in the gripper (stone centre at height 0 and handle frame level at every knot);
``arm="fixed"`` (default) holds the arm at the grasp configuration, the reduced model: the
release needs the hand at rest relative to the base with the handle at l_b-h (eq 30), the arm's
joint speeds add little, and the optimum of the free model keeps it there.

Dynamics. Whole-body inverse dynamics of the composite model, the held stone's inertia as
payload, the ice acting on the stone centre with its weight m g (up) and the sliding friction
F_s_h against the push direction phi0 (from the start: conservative). With the arm fixed the
robot is one rigid body, and the support wrench the ice applies through the wheels (Fx, Fy, Fz,
Mx, My, Mz at the base origin, base axes) and the arm torques are exactly affine in the
accelerations and the friction direction and quadratic in the base velocity: their
coefficients come from Pinocchio's RNEA once, at build time. With the free arm the CasADi twin
gives the planar force and the torques, and the vertical part (Fz, Mx, My) is taken at the grasp
configuration (the arm stays close to it). The wheels' forces and loads follow
:mod:`planning.wheels` (least-norm split; rigid chassis on four equal springs). Constraints, at
the start of every interval and at the release (the accelerations are piecewise constant, and
on a straight push nothing else changes the loads within an interval):

    |f_i|^2 <= ((1 - margin) mu N_i)^2 for each wheel,   |tau_arm| <= (1 - margin) tau_max,

(the squared form is smooth where a wheel's force passes through zero, as it does when a slow
push eases off before the release; N_i stays positive for any acceleration these allow, since
a wheel's load changes far less per m/s^2 than its force), and at every knot between the two
ends

    |v -+ psi' w/2| <= (1 - margin) v_max    (wheel rolling speeds, v the forward speed),
    |y_j| <= w_sheet / 2 - side_clearance    (every corner j of the base's footprint),
    s' >= 0                                  (the base never backs up along the line),

arm joints within their position and velocity limits. The end states are fixed;
:meth:`planning.plan.ThrowPlanner.check` (:func:`planning.feasibility.check_throw` with the same
traction margin and side clearance) checks them (wheel speed U0, footprint inside the side
lines) and that the constant-acceleration straight push meets every constraint above, so every
throw it accepts has a feasible point here. The margin covers what the yaw rate (a millirad
heading change balances the loads) adds between the checked instants.

Objective: w_T T + sum_k h (|p''_k|^2 + w_psi psi''_k^2 [+ w_q |q''_k|^2 + w_g |q_k - q_g|^2]):
time plus effort; a pure minimum-time objective makes the base sprint at the traction limit. The
solver sees it divided by w_T d / U0.

Start. A cold solve starts from the optimum of the straight push alone. Without limits, with
a(t) = alpha + beta t (least effort for given T, d and U0), J(T) = w_T T + (U0^3 / d) 4 (tau^2 -
3 tau + 3) / tau^3 with tau = T U0 / d, minimal at (tau - 3)^2 / tau^4 = w_T d^2 / (4 U0^4)
(:func:`straight_push_duration`). On the N intervals the least-effort accelerations are that
line clipped to the straight push's traction limits (:func:`straight_push_profile`); a binding
limit moves tau towards 2 (constant acceleration), found by a golden-section search. This start
is the optimum but for the millirad of yaw, so Ipopt begins with a small barrier (mu = 1e-5)
and no least-squares multiplier estimate: 4 iterations typically. A warm solve starts from a
previous solution's primal and dual values; in the scaled variables a solution depends only on
w_T d^2 / U0^4 and on U0^2 / (2 d a_max) (and on the side lines where those bind), so a throw
close in these two numbers is a close start, whatever its speed or length.

Solvers: Ipopt (default; exact Hessian, MUMPS) or fatrop (stage-wise structure, the same small
barrier on a straight push; Ipopt takes a throw it fails on), chosen by name.
The NLP is built once; :meth:`PushOptimizer.solve` re-solves it for a new throw.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import NamedTuple

import casadi as ca
import numpy as np
import pinocchio as pin

from planning._checks import require_throw
from planning.feasibility import RobotLimits, robot_limits
from planning.states import LineState, push_length_m, start_line_state, throw_line_state
from planning.wheels import scrubbing_wheel_forces, wheel_forces, wheel_loads
from planning.wrist import WRIST_JOINT, WristModel, ice_torque_n_m
from robots.angles import q_from_angles
from robots.casadi_twin import CasadiTwin
from robots.errors import InvalidParameter, PlanningFailed
from robots.ik import grasp_configuration
from robots.model import ARM_JOINTS, HANDLE_FRAME, STONE_FRAME, RobotModel, build_robot_model
from robots.params import PAPER_ROBOT, RobotSpec, StonePayload
from sim.params import GRAVITY, PAPER_SHEET, PAPER_STONE, Sheet, Stone
from sim.throw import Throw

__all__ = [
    "OptimizerOptions",
    "SolverStats",
    "PushSolution",
    "PushOptimizer",
    "PlanningRobot",
    "SOLVERS",
]

SOLVERS = ("ipopt", "fatrop")

MIN_PUSH_SPEED_M_S = 0.05
"""The slowest release a push is planned for [m/s] (the NLP is scaled by U0)."""


def check_push_speed(throw: Throw) -> None:
    """Refuse a release slower than :data:`MIN_PUSH_SPEED_M_S` (InvalidParameter)."""
    if throw.speed < MIN_PUSH_SPEED_M_S:
        raise InvalidParameter(
            "throw.speed", throw.speed, f">= {MIN_PUSH_SPEED_M_S:g} m/s to plan a push"
        )


"""Names accepted by ``OptimizerOptions.solver``."""
ARMS = ("fixed", "wrist", "free")
"""Names accepted by ``OptimizerOptions.arm``."""
PUSHES = ("auto", "straight", "curved")
"""Names accepted by ``OptimizerOptions.push``."""
WHEEL_MODELS = ("scrub", "split")
"""Names accepted by ``OptimizerOptions.wheels``."""
CURVED_MAX_ITER = 500
"""Ipopt's iteration limit for a curved push (its start is further from the optimum)."""
_START_THETA_MAX = 0.6
"""Bound [rad] on the base's heading against phi0 in a curved push."""

_PLANAR = [0, 1, 5]
"""Rows of the planar joint's generalised force (Fx, Fy, Mz) in the rigid-body outputs."""
_ROUND_OFF = 1e-9
"""Coefficients [N, N m per unit] below this are Pinocchio's round-off of exact zeros."""


class StateLayout(NamedTuple):
    """Where each quantity sits in the optimiser's state x (one knot), in the scaled line frame.

    The push runs in the frame of its line (module docstring, "Frame and scaling"): s along
    phi0 from the base's start, l to its left, theta = psi - phi0; lengths are over the push
    length d, speeds over U0 and times over d / U0, so every entry is dimensionless but theta
    and the arm angles (in [rad]).

    Attributes:
        along, lateral, theta: s / d, l / d and theta [rad].
        position: (s, l) / d.
        pose: (s / d, l / d, theta).
        along_rate, lateral_rate, theta_rate: s' / U0, l' / U0 and theta' d / U0.
        velocity: (s', l') / U0.
        rate: (s' / U0, l' / U0, theta' d / U0).
        base: ``pose`` and ``rate``, the six base entries.
        arm_q: The six arm angles [rad] (free arm only).
        arm_dq: The six arm rates times d / U0 (free arm only).
        wrist_q: The wrist's turn beta from the grasp [rad] (``arm="wrist"`` only).
        wrist_dq: Its rate beta' times d / U0 (``arm="wrist"`` only).
        arm: The arm entries: twelve with the free arm, two with the wrist, none fixed.
        duration: The push's duration T U0 / d, the last entry (every knot carries it).
    """

    along: int = 0
    lateral: int = 1
    theta: int = 2
    position: slice = slice(0, 2)
    pose: slice = slice(0, 3)
    along_rate: int = 3
    lateral_rate: int = 4
    theta_rate: int = 5
    velocity: slice = slice(3, 5)
    rate: slice = slice(3, 6)
    base: slice = slice(0, 6)
    arm_q: slice = slice(6, 12)
    arm_dq: slice = slice(12, 18)
    wrist_q: int = 6
    wrist_dq: int = 7
    arm: slice = slice(6, -1)
    duration: int = -1

    def size(self, arm: str) -> int:
        """Entries of x: 19 with the free arm, 9 with the wrist turning, 7 with the arm fixed
        (``duration`` last)."""
        return {"free": self.arm_dq.stop, "wrist": self.wrist_dq + 1}.get(arm, self.arm_q.start) + 1


class ControlLayout(NamedTuple):
    """Where each quantity sits in the optimiser's control u (one interval), scaled as x
    (:class:`StateLayout`): linear accelerations over U0^2 / d, angular ones times (d / U0)^2.

    Attributes:
        along, lateral, theta: s'' d / U0^2, l'' d / U0^2 and theta'' (d / U0)^2.
        acceleration: (s'', l'') d / U0^2.
        base: The three base accelerations (``along``, ``lateral``, ``theta``).
        arm_ddq: The six arm accelerations times (d / U0)^2 (free arm only).
        wrist_ddq: The wrist's acceleration beta'' times (d / U0)^2 (``arm="wrist"`` only).
    """

    along: int = 0
    lateral: int = 1
    theta: int = 2
    acceleration: slice = slice(0, 2)
    base: slice = slice(0, 3)
    arm_ddq: slice = slice(3, 9)
    wrist_ddq: int = 3

    def size(self, arm: str) -> int:
        """Entries of u: 9 with the free arm, 4 with the wrist turning, 3 with the arm fixed."""
        return {"free": self.arm_ddq.stop, "wrist": self.wrist_ddq + 1}.get(arm, self.base.stop)


STATE = StateLayout()
"""The columns of the optimiser's state x (:class:`StateLayout`)."""
CONTROL = ControlLayout()
"""The columns of the optimiser's control u (:class:`ControlLayout`)."""


@dataclass(frozen=True)
class OptimizerOptions:
    """Settings of the push optimisation.

    Attributes:
        n_knots: Number of intervals N.
        solver: ``"ipopt"`` or ``"fatrop"``.
        arm: ``"fixed"`` (grasp configuration), ``"wrist"`` (the grasp, joint 6 turning the
            stone to give it its spin, :mod:`planning.wrist`) or ``"free"`` (six joints
            optimised, throws without spin only; a study mode, not fast: on the project's
            machine it builds in about 8 s and solves a draw in about 0.3 s at N = 50, 7 s and
            0.2 s with fatrop at N = 30). A planner with ``"fixed"`` plans throws with spin with
            ``"wrist"``.
        time_weight: w_T in [1/s] of the objective (effort in [m^2/s^3]).
        yaw_weight: w_psi, weight of the yaw acceleration in [m^2/rad^2].
        arm_weight: w_q, weight of arm joint accelerations (free arm).
        grasp_weight: w_g, pull towards the grasp configuration (free arm) in [1/(rad^2 s)].
        margin: Relative margin kept from the traction, torque and wheel-speed limits; covers
            the variation of the velocity terms between knots. The feasibility check keeps the
            same from the traction limit. At most 1 / ``n_knots``: the constant-acceleration
            push to any U0 <= v_max then meets the wheel-speed bound at every knot before the
            release (at most U0 (N - 1) / N there).
        side_clearance_m: Distance [m] the base's footprint keeps from the side lines at the
            knots (the feasibility check keeps the same at the ends of the push and braking).
        yaw_rate_max_rad_s: Bound on the base yaw rate in [rad/s] (a box bound; the push runs
            straight along phi0, so it is inactive in practice).
        wrist_acceleration_max_rad_s2: Bound on the wrist's acceleration beta'' in [rad/s^2]
            (``arm="wrist"``; the URDF gives no acceleration limit: the same assumption as the
            arm's retimed motions, ``planning.plan.ARM_ACCELERATION_LIMIT_RAD_S2``).
        push: ``"straight"`` (the start state of eq 31, the push along phi0: the paper's),
            ``"curved"`` (the start pose free with the stone on the start line and the robot on
            the sheet, the push curving onto the line of phi0, the wheels' scrub counted:
            :mod:`planning.wheels`) or ``"auto"`` (the NLP of ``"straight"``; a planner curves
            the push of a throw whose straight start is off the sheet,
            :meth:`planning.plan.ThrowPlanner.curves`).
        wheels: ``"scrub"`` (each wheel's force: its scrub when the base yaws plus the
            least-norm split of the rest, :mod:`planning.wheels`; what the dense check counts)
            or ``"split"`` (the least-norm split alone, the model before scrubbing was counted:
            its plans may yaw a little for load balance, and the scrub of that yaw can take a
            plan at the traction bound a few per cent beyond it in the dense check).
        tol: Solver tolerance.
        max_iter: Iteration limit.
    """

    n_knots: int = 50
    solver: str = "ipopt"
    arm: str = "fixed"
    time_weight: float = 0.05
    yaw_weight: float = 0.1
    arm_weight: float = 0.01
    grasp_weight: float = 1.0
    margin: float = 1e-3
    side_clearance_m: float = 1e-3
    yaw_rate_max_rad_s: float = 1.0
    wrist_acceleration_max_rad_s2: float = 2.0
    push: str = "auto"
    wheels: str = "scrub"
    tol: float = 1e-9
    max_iter: int = 200

    def __post_init__(self) -> None:
        if self.solver not in SOLVERS:
            raise InvalidParameter("solver", self.solver, f"one of {SOLVERS}")
        if self.arm not in ARMS:
            raise InvalidParameter("arm", self.arm, f"one of {ARMS}")
        if self.push not in PUSHES:
            raise InvalidParameter("push", self.push, f"one of {PUSHES}")
        if self.wheels not in WHEEL_MODELS:
            raise InvalidParameter("wheels", self.wheels, f"one of {WHEEL_MODELS}")
        if not 0.0 < self.wrist_acceleration_max_rad_s2 <= 1e3:
            raise InvalidParameter(
                "wrist_acceleration_max_rad_s2", self.wrist_acceleration_max_rad_s2,
                "in (0, 1000] rad/s^2",
            )  # fmt: skip
        if not 4 <= int(self.n_knots) <= 1000:
            raise InvalidParameter("n_knots", self.n_knots, "in [4, 1000]")
        if not 0.0 <= self.margin <= 1.0 / int(self.n_knots):
            raise InvalidParameter(
                "margin", self.margin, f"in [0, 1 / n_knots = {1.0 / int(self.n_knots):g}]"
            )
        if not 0.0 <= self.side_clearance_m < 0.5:
            raise InvalidParameter("side_clearance_m", self.side_clearance_m, "in [0, 0.5) m")


@dataclass(frozen=True)
class SolverStats:
    """What the solver reported.

    Attributes:
        solver: Solver name.
        success: Whether it converged.
        return_status: Its status string.
        iterations: Iterations taken.
        solve_time_s: Wall time of the solve call in [s].
        objective: Final objective value.
        warm_started: Whether a previous solution seeded it.
        after_failures: How many solves failed before this one: from other starts (the
            planner falls back from a failed warm start to a cold one) or, from the same start,
            with fatrop (Ipopt then solves it; ``solver`` names the one that did).
    """

    solver: str
    success: bool
    return_status: str
    iterations: int
    solve_time_s: float
    objective: float
    warm_started: bool
    after_failures: int = 0

    def as_dict(self) -> dict:
        """The CLI's ``solver`` object: ``success``, ``iterations``, ``solve_time_s`` and more."""
        return dict(self.__dict__)


@dataclass(frozen=True, eq=False)
class PushSolution:
    """The optimised push: N + 1 knots, accelerations constant over each of the N intervals.

    Attributes:
        t: Knot times in [s], (N + 1,), from 0 to the release.
        base_pose, base_rate: Base (x, y, psi) [m, m, rad] and their rates, (N + 1, 3).
        base_acc: Base accelerations per interval, (N, 3).
        arm_q, arm_dq: Arm angles [rad] and rates [rad/s], (N + 1, 6).
        arm_ddq: Arm accelerations per interval [rad/s^2], (N, 6).
        start_state, throw_state: The base states at the two lines (eq 31 or the curved
            push's start, eq 30).
        stats: Solver statistics.
        throw: The throw it was solved for.
        nlp: The name of the NLP that solved it (:attr:`PushOptimizer.name`).
    """

    t: np.ndarray
    base_pose: np.ndarray
    base_rate: np.ndarray
    base_acc: np.ndarray
    arm_q: np.ndarray
    arm_dq: np.ndarray
    arm_ddq: np.ndarray
    start_state: LineState
    throw_state: LineState
    stats: SolverStats
    throw: Throw | None = None
    nlp: str = ""
    _primal: np.ndarray | None = field(repr=False, default=None)
    _dual_g: np.ndarray | None = field(repr=False, default=None)
    _dual_x: np.ndarray | None = field(repr=False, default=None)


class PlanningRobot:
    """The robot as the planner sees it: models with and without the stone, twin, grasp.

    Args:
        spec: Platform parameters.
        stone: The stone (mass, radius; its friction enters the push).
    """

    def __init__(self, spec: RobotSpec = PAPER_ROBOT, stone: Stone = PAPER_STONE) -> None:
        self.spec, self.stone = spec, stone
        payload = StonePayload(stone.mass_kg, stone.radius_m)
        self.held: RobotModel = build_robot_model(spec, payload=payload, geometry=False)
        self.empty: RobotModel = build_robot_model(spec, payload=None, geometry=False)
        self.grasp = grasp_configuration(self.empty)
        self.twin = CasadiTwin(self.held.model, wrench_frames=(STONE_FRAME,))
        model = self.empty.model
        joints = [model.joints[model.getJointId(n)] for n in ARM_JOINTS]
        self.arm_idx_v = np.array([j.idx_v for j in joints])
        self.arm_continuous = np.array([j.nq == 2 for j in joints])
        iq = np.array([j.idx_q for j in joints])
        self.arm_lower = np.where(self.arm_continuous, -np.inf, model.lowerPositionLimit[iq])
        self.arm_upper = np.where(self.arm_continuous, np.inf, model.upperPositionLimit[iq])
        self.arm_velocity_limit = np.array(model.velocityLimit[self.arm_idx_v])
        self.arm_torque_limit = np.array(model.effortLimit[self.arm_idx_v])
        self.contacts_xy = spec.wheel_contact_points_in_base[:, :2]
        self.limits: RobotLimits = robot_limits(spec, stone)
        """Mass, limits, load model, footprint and braking of this robot and stone."""
        self.footprint_xy = np.asarray(self.limits.footprint_m)
        """Corners (K, 2) [m] of the base's footprint in the base frame."""
        self.friction_coefficient = self.limits.friction_coefficient
        """The wheels' mu = F_m_h / (M g)."""

    @property
    def mass_kg(self) -> float:
        """Mass of the robot without the stone in [kg]."""
        return self.empty.total_mass_kg

    def q_pinocchio(self, base_pose, arm_angles, lib=np):
        """Pinocchio configuration (13) of a base pose (x, y, psi) and six arm angles."""
        parts = [base_pose[0], base_pose[1], lib.cos(base_pose[2]), lib.sin(base_pose[2])]
        for k in range(6):
            a = arm_angles[k]
            parts += [lib.cos(a), lib.sin(a)] if self.arm_continuous[k] else [a]
        return ca.vertcat(*parts) if lib is ca else np.array(parts, dtype=float)

    def rigid_outputs(self, v_local, a_local, fdir) -> np.ndarray:
        """Support wrench (6) and arm torques (6) of the held robot, arm at the grasp.

        Args:
            v_local: Base velocity (vx, vy, psi') in base axes.
            a_local: Pinocchio's base acceleration (the planar joint's, base axes).
            fdir: Direction (2) of the stone's motion in base axes (its friction opposes it);
                zero for no friction.
        """
        model = self.held.model
        data = model.createData()
        q = q_from_angles(model, np.r_[0.0, 0.0, 0.0, self.grasp.arm_angles_rad])
        v, a = np.zeros(model.nv), np.zeros(model.nv)
        v[:3], a[:3] = v_local, a_local
        frame = model.getFrameId(STONE_FRAME)
        pin.framesForwardKinematics(model, data, q)
        point = data.oMf[frame].translation.copy()
        stone = self.stone
        f = np.r_[-stone.friction_force_n * np.asarray(fdir, dtype=float), stone.mass_kg * GRAVITY]
        joint = model.frames[frame].parentJoint
        fext = pin.StdVec_Force()
        for _ in range(model.njoints):
            fext.append(pin.Force.Zero())
        fext[joint] = data.oMi[joint].actInv(pin.Force(f, np.cross(point, f)))
        tau = pin.rnea(model, data, q, v, a, fext)
        support = data.f[1]
        return np.r_[support.linear, support.angular, tau[3:]]


def _local_rates(pose, rate, acc, lib=ca):
    """Base-axis velocity and Pinocchio acceleration of the planar joint from plain rates."""
    c, s = lib.cos(pose[2]), lib.sin(pose[2])
    vx, vy = c * rate[0] + s * rate[1], -s * rate[0] + c * rate[1]
    ax = c * acc[0] + s * acc[1] + rate[2] * vy
    ay = -s * acc[0] + c * acc[1] - rate[2] * vx
    return (vx, vy, rate[2]), (ax, ay, acc[2])


def straight_push_duration(d: float, u0: float, time_weight: float) -> float:
    """The dimensionless duration tau = T U0 / d of the least-cost straight push (no limits).

    Minimises w_T T + min over a(t) of the effort integral of a^2 (see the module docstring):
    tau = (sqrt(1 + 12 k) - 1) / (2 k) with k = sqrt(w_T) d / (2 U0^2), between 0 and 3.

    Args:
        d: Push length [m].
        u0: Release speed [m/s].
        time_weight: w_T [1/s].
    """
    k = math.sqrt(time_weight) * d / (2.0 * u0 * u0)
    return (math.sqrt(1.0 + 12.0 * k) - 1.0) / (2.0 * k) if k > 1e-12 else 3.0


def _clipped_profile(tau: float, n: int, a_hi: float, a_lo: float) -> np.ndarray | None:
    """The N scaled accelerations of least sum a_k^2 within [a_lo, a_hi] that reach unit speed
    and unit distance in scaled time ``tau``, or None (none do, or the speed goes negative).

    Stationarity makes them a clipped linear function of the knot, a_k = clip(l_1 + l_2 c_k);
    (l_1, l_2) solve the two end conditions by semismooth Newton steps.
    """
    h = tau / n
    c = (n - np.arange(n) - 0.5) * h  # d(end position) / d a_k = h c_k
    free = np.ones(n, dtype=bool)
    lam = np.zeros(2)
    for _ in range(30):
        # Newton step on the free knots: h sum a = 1 and h sum c a = 1 with a = l_1 + l_2 c
        # there and clipped elsewhere
        m, s1, s2 = np.count_nonzero(free), float(np.sum(c[free])), float(np.sum(c[free] ** 2))
        fixed = np.clip(lam[0] + lam[1] * c, a_lo, a_hi)
        fixed[free] = 0.0
        r1, r2 = 1.0 / h - float(np.sum(fixed)), 1.0 / h - float(c @ fixed)
        det = m * s2 - s1 * s1
        if m < 2 or det <= 0.0:
            return None
        lam = np.array([(s2 * r1 - s1 * r2) / det, (m * r2 - s1 * r1) / det])
        raw = lam[0] + lam[1] * c
        now = (raw > a_lo) & (raw < a_hi)
        if np.array_equal(now, free):
            acc = np.clip(raw, a_lo, a_hi)
            return acc if float(np.min(np.cumsum(acc))) >= -1e-12 else None
        free = now
    return None


def straight_push_profile(
    n: int, weight: float, a_hi: float, a_lo: float, tau_free: float
) -> tuple[float, np.ndarray]:
    """The straight push of least cost on N intervals, in scaled units (d = U0 = 1).

    Minimises tau + (tau / N) sum_k a_k^2 / weight over the scaled duration tau and the
    accelerations a_k in [a_lo, a_hi] that reach unit speed and distance without backing up.
    Without limits the optimum is near ``tau_free``; a binding limit moves it towards the
    constant acceleration (tau = 2), so a golden-section search runs between the two.

    Args:
        n: Number of intervals N.
        weight: w_T d^2 / U0^4 (the time weight against the scaled effort).
        a_hi: Largest scaled acceleration (the straight push's traction limit over U0^2 / d).
        a_lo: Most negative scaled acceleration (idem, braking).
        tau_free: The optimum without limits (:func:`straight_push_duration`).

    Returns:
        (tau, accelerations (N,)); the constant acceleration (tau = 2) if nothing better fits.
    """

    def cost(tau: float) -> float:
        acc = _clipped_profile(tau, n, a_hi, a_lo)
        return math.inf if acc is None else tau + tau / n * float(acc @ acc) / weight

    free = _clipped_profile(tau_free, n, math.inf, -math.inf)
    tau = tau_free
    if free is None or float(np.min(free)) < a_lo or float(np.max(free)) > a_hi:
        lo, hi = sorted((tau_free, 2.0))
        golden = 0.5 * (math.sqrt(5.0) - 1.0)
        a, b = hi - golden * (hi - lo), lo + golden * (hi - lo)
        fa, fb = cost(a), cost(b)
        for _ in range(12):
            if fa <= fb:
                hi, b, fb = b, a, fa
                a = hi - golden * (hi - lo)
                fa = cost(a)
            else:
                lo, a, fa = a, b, fb
                b = lo + golden * (hi - lo)
                fb = cost(b)
        tau = min((fa, a), (fb, b), (cost(2.0), 2.0))[1]
    acc = _clipped_profile(tau, n, a_hi, a_lo)
    if acc is None:
        return 2.0, np.full(n, 1.0)
    return tau, acc


class _Transcription:
    """The NLP while :meth:`PushOptimizer._build` writes it.

    Attributes:
        p: The parameters (d, U0, phi0, y_start): push length [m], release speed [m/s], heading
            [rad] and the base's start y [m] in the sheet frame.
        d, u0, phi, y_start: Its four entries.
        t_unit, a_unit: The units of time d / U0 [s] and acceleration U0^2 / d [m/s^2].
        dyn_free: The free arm's inverse dynamics (:meth:`PushOptimizer._dynamics_free`), or
            None with the arm fixed.
        g, lbg, ubg: The constraint rows and their bounds, in the order added.
    """

    def __init__(self, dyn_free: ca.Function | None) -> None:
        self.p = ca.SX.sym("p", 4)
        self.d, self.u0, self.phi, self.y_start = self.p[0], self.p[1], self.p[2], self.p[3]
        self.t_unit = self.d / self.u0
        self.a_unit = self.u0 * self.u0 / self.d
        self.dyn_free = dyn_free
        self.g: list[ca.SX] = []
        self.lbg: list[float] = []
        self.ubg: list[float] = []

    def add(self, expr: ca.SX, lo, hi) -> None:
        """Append the rows ``lo <= expr <= hi`` (bounds broadcast to the rows of ``expr``)."""
        self.g.append(expr)
        self.lbg.extend(np.broadcast_to(lo, expr.shape[0]).tolist())
        self.ubg.extend(np.broadcast_to(hi, expr.shape[0]).tolist())


class PushOptimizer:
    """The push NLP, built once for a robot, sheet and stone; solved per throw. Ipopt's
    warm-start solver is built on the first warm start (``warm_build_time_s``).

    Args:
        robot: The planning robot (models, twin, grasp, load model, footprint).
        sheet: Sheet geometry (start line, side lines).
        options: Formulation and solver settings.
    """

    def __init__(
        self,
        robot: PlanningRobot,
        sheet: Sheet = PAPER_SHEET,
        options: OptimizerOptions = OptimizerOptions(),
    ) -> None:
        t0 = time.perf_counter()
        self.warm_build_time_s: float | None = None
        """Build time [s] of the warm-start solver, once the first warm start has built it."""
        self.robot, self.sheet, self.options = robot, sheet, options
        self._free = options.arm == "free"
        self._curved = options.push == "curved"
        self.name = f"{options.arm}/{'curved' if self._curved else 'straight'}"
        """Which NLP this is (the arm's mode and the push's), as solutions record it."""
        self._wrist = (
            WristModel(robot.held.model, robot.grasp.arm_angles_rad, robot.stone)
            if options.arm == "wrist"
            else None
        )
        self._coefficients()
        self._straight_limits()
        self._build()
        self.build_time_s = time.perf_counter() - t0

    # -- formulation -------------------------------------------------------------------------
    def _coefficients(self) -> None:
        """Affine-plus-quadratic coefficients of the held robot's outputs (arm at the grasp).

        out(v, a, f) = c0 + A a + F f + (v^T H_i v / 2)_i exactly (a rigid body), from RNEA.
        """
        r = self.robot
        zero3, zero2 = np.zeros(3), np.zeros(2)
        c0 = r.rigid_outputs(zero3, zero3, zero2)
        eye3, eye2 = np.eye(3), np.eye(2)
        jac_a = np.column_stack([r.rigid_outputs(zero3, e, zero2) - c0 for e in eye3])
        jac_f = np.column_stack([r.rigid_outputs(zero3, zero3, e) - c0 for e in eye2])
        diag = [2.0 * (r.rigid_outputs(e, zero3, zero2) - c0) for e in eye3]
        hess = np.zeros((c0.size, 3, 3))
        for i in range(3):
            hess[:, i, i] = diag[i]
            for j in range(i + 1, 3):
                both = r.rigid_outputs(eye3[i] + eye3[j], zero3, zero2) - c0
                hess[:, i, j] = hess[:, j, i] = both - 0.5 * (diag[i] + diag[j])
        self._c0, self._jac_a, self._jac_f, self._hess = c0, jac_a, jac_f, hess
        self._torque_rows = self._torque_bound_rows()

    def _rigid(self, v, a, fdir, rows):
        """The rigid-body outputs ``rows`` as a CasADi expression (round-off zeros dropped)."""

        def dm(array):
            array = np.where(np.abs(array) < _ROUND_OFF, 0.0, array)
            return ca.sparsify(ca.DM(array))

        quad = [0.5 * ca.mtimes([v.T, dm(self._hess[i]), v]) for i in rows]
        return (
            dm(self._c0[rows])
            + ca.mtimes(dm(self._jac_a[rows]), a)
            + ca.mtimes(dm(self._jac_f[rows]), fdir)
            + ca.vertcat(*quad)
        )

    def _torque_bound_rows(self) -> np.ndarray:
        """Arm joints whose torque limit the traction and wheel-speed limits do not already imply.

        With the arm fixed, eliminating the accelerations through the planar rows (tau_b = c0_b
        + A_b a + F_b f + q_b(v), G = A_a A_b^-1) gives
        tau_a = c0_a - G c0_b + G tau_b + (F_a - G F_b) f + (q_a - G q_b)(v), where
        |Fx|, |Fy| <= F_m_h, |Mz| <= r F_m_h (the wheels' traction ratios <= 1 bound the sum of
        their forces by F_m_h), |f| <= 1, the lateral velocity is 0, |v| <= v_max and
        |psi'| <= ``yaw_rate_max_rad_s``. A joint whose bound stays below its (margin-reduced)
        limit cannot violate it; only the others get constraints.
        """
        r, o = self.robot, self.options
        base, arm = _PLANAR, slice(6, 12)
        c0, jac_a, jac_f, hess = self._c0, self._jac_a, self._jac_f, self._hess
        g = jac_a[arm] @ np.linalg.inv(jac_a[base])
        f_lim = r.spec.traction_limit_n
        radius = float(np.sqrt(np.mean(np.sum(r.contacts_xy**2, axis=1))))
        tau_b_max = np.array([f_lim, f_lim, radius * f_lim])
        v_max = np.array([r.spec.max_wheel_speed_m_s, 0.0, o.yaw_rate_max_rad_s])
        h_red = hess[arm] - np.einsum("ij,jkl->ikl", g, hess[base])
        bound = (
            np.abs(c0[arm] - g @ c0[base])
            + np.abs(g) @ tau_b_max
            + np.sum(np.abs(jac_f[arm] - g @ jac_f[base]), axis=1)
            + 0.5 * np.einsum("ikl,k,l->i", np.abs(h_red), v_max, v_max)
        )
        self.torque_bound_nm = bound
        return np.flatnonzero(bound > (1.0 - o.margin) * r.arm_torque_limit)

    def _straight_limits(self) -> None:
        """Largest acceleration and deceleration [m/s^2] of a straight push (the cold start's)."""
        limits, stone = self.robot.limits, self.robot.stone
        scale = 1.0 - self.options.margin
        self.straight_accel_max_m_s2 = limits.acceleration_limit(stone, scale, 1.0)
        self.straight_accel_min_m_s2 = -limits.acceleration_limit(stone, scale, -1.0)

    def _dynamics_free(self):
        """Free arm: (v_local, a_local, q, dq, ddq, fdir) -> planar force and arm torques (9)."""
        r, stone = self.robot, self.robot.stone
        v, a = ca.SX.sym("v", 3), ca.SX.sym("a", 3)
        q, dq, ddq = ca.SX.sym("q", 6), ca.SX.sym("dq", 6), ca.SX.sym("ddq", 6)
        fdir = ca.SX.sym("fdir", 2)
        q13 = r.q_pinocchio([0.0, 0.0, 0.0], [q[i] for i in range(6)], ca)
        wrench = ca.vertcat(-stone.friction_force_n * fdir, stone.mass_kg * GRAVITY, 0, 0, 0)
        tau = r.twin.rnea_with_wrenches(q13, ca.vertcat(v, dq), ca.vertcat(a, ddq), wrench)
        return ca.Function("push_dynamics", [v, a, q, dq, ddq, fdir], [tau])

    def _build(self) -> None:
        """Transcribe the push (module docstring) into the NLP and make its solvers.

        Stage k holds the state x_k and, before the release, the control u_k; its rows come in
        the order fatrop's structure detection expects: the gap to x_(k+1) first, then the
        knot's own constraints, then the loads at the start of the interval (and, in the last
        stage, at the release).
        """
        o = self.options
        n, free = int(o.n_knots), self._free
        nx, nu = STATE.size(o.arm), CONTROL.size(o.arm)
        self._nx, self._nu, self._n = nx, nu, n
        nlp = _Transcription(self._dynamics_free() if free else None)
        xs = [ca.SX.sym(f"x{k}", nx) for k in range(n + 1)]
        us = []
        objective: ca.SX | int = 0
        for k in range(n + 1):
            xk = xs[k]
            h = xk[STATE.duration] / n
            if k < n:  # the gap first: fatrop's structure detection expects it at stage start
                uk = ca.SX.sym(f"u{k}", nu)
                us.append(uk)
                x1 = self._add_gap(nlp, xk, uk, h, xs[k + 1])
            if 0 < k < n:
                self._add_knot_limits(nlp, xk)
            if k == 0 and self._curved:
                self._add_start(nlp, xk)
            if free and k > 0:
                self._add_grip(nlp, xk)
            if k == n:
                if free:
                    self._add_release(nlp, xk)
                break
            self._add_loads(nlp, xk, uk)
            # the release, as a function of this stage (fatrop's structure); with the scrub
            # counted a turning base's loads change within an interval: its end is checked too
            if k == n - 1 or o.wheels == "scrub":
                self._add_loads(nlp, x1, uk)
            objective += h * self._effort(nlp, xk, uk) / o.time_weight
        objective += xs[-1][STATE.duration]
        w = []
        for k in range(n + 1):
            w.append(xs[k])
            if k < n:
                w.append(us[k])
        self._w = ca.vertcat(*w)
        self._lbg, self._ubg = np.array(nlp.lbg), np.array(nlp.ubg)
        problem = {"x": self._w, "p": nlp.p, "f": objective, "g": ca.vertcat(*nlp.g)}
        self._nlp = problem
        self._solver_cold = self._nlpsol(problem, warm=False)
        self._warm_solver: ca.Function | None = None
        self._fallback: ca.Function | None = None

    def _solver_warm(self) -> ca.Function:
        """Ipopt with warm-start options, built on first use (about as long as the build of the
        cold solver: most throws are solved cold or never warm)."""
        if self._warm_solver is None:
            t0 = time.perf_counter()
            self._warm_solver = self._nlpsol(self._nlp, warm=True)
            self.warm_build_time_s = time.perf_counter() - t0
        return self._warm_solver

    def _physical(self, nlp: _Transcription, xk, uk):
        """Line-frame pose [m, m, rad], rates and accelerations, arm q, dq, ddq (None when the
        arm is fixed) of the scaled state ``xk`` and control ``uk``."""
        d, u0, t_unit, a_unit = nlp.d, nlp.u0, nlp.t_unit, nlp.a_unit
        pose = ca.vertcat(d * xk[STATE.position], xk[STATE.theta])
        rate = ca.vertcat(u0 * xk[STATE.velocity], xk[STATE.theta_rate] / t_unit)
        acc = ca.vertcat(a_unit * uk[CONTROL.acceleration], uk[CONTROL.theta] / t_unit**2)
        arm = None
        if self._free:
            q, dq, ddq = xk[STATE.arm_q], xk[STATE.arm_dq], uk[CONTROL.arm_ddq]
            arm = (q, dq / t_unit, ddq / t_unit**2)
        elif self._wrist is not None:
            q, dq, ddq = xk[STATE.wrist_q], xk[STATE.wrist_dq], uk[CONTROL.wrist_ddq]
            arm = (q, dq / t_unit, ddq / t_unit**2)
        return pose, rate, acc, arm

    def _add_gap(self, nlp: _Transcription, xk, uk, h, x_next):
        """Add the dynamics, x_(k+1) = the exact double integrator of x_k under u_k over the
        interval h (base and free arm; T carried along); return that integrated state."""
        pose, rate, acc = xk[STATE.pose], xk[STATE.rate], uk[CONTROL.base]
        pose1 = pose + h * rate + 0.5 * h * h * acc
        rate1 = rate + h * acc
        arm1 = xk[STATE.arm]
        if self._free:
            q, dq, ddq = xk[STATE.arm_q], xk[STATE.arm_dq], uk[CONTROL.arm_ddq]
            arm1 = ca.vertcat(q + h * dq + 0.5 * h * h * ddq, dq + h * ddq)
        elif self._wrist is not None:
            q, dq, ddq = xk[STATE.wrist_q], xk[STATE.wrist_dq], uk[CONTROL.wrist_ddq]
            arm1 = ca.vertcat(q + h * dq + 0.5 * h * h * ddq, dq + h * ddq)
        x1 = ca.vertcat(pose1, rate1, arm1, xk[STATE.duration])
        nlp.add(x_next - x1, 0.0, 0.0)
        return x1

    def _add_knot_limits(self, nlp: _Transcription, xk) -> None:
        """Add, at a knot between the two ends: no lateral slip of the base, both wheel rolling
        speeds within (1 - margin) v_max, and every footprint corner inside the side lines
        (less the side clearance)."""
        o, r = self.options, self.robot
        d, u0, phi = nlp.d, nlp.u0, nlp.phi
        scale = 1.0 - o.margin
        w_half = 0.5 * r.spec.track_width_m
        y_lim = self.sheet.half_width_m - o.side_clearance_m
        theta = xk[STATE.theta]
        ds, dl = xk[STATE.along_rate], xk[STATE.lateral_rate]
        c, s = ca.cos(theta), ca.sin(theta)
        nlp.add(-s * ds + c * dl, 0.0, 0.0)
        forward = u0 * (c * ds + s * dl)
        turn = w_half * xk[STATE.theta_rate] / nlp.t_unit
        nlp.add(
            ca.vertcat(forward + turn, forward - turn) / r.spec.max_wheel_speed_m_s, -scale, scale
        )
        heading = phi + theta
        ch, sh = ca.cos(heading), ca.sin(heading)
        along, lateral = xk[STATE.along], xk[STATE.lateral]
        base_y = nlp.y_start + d * (ca.sin(phi) * along + ca.cos(phi) * lateral)
        ys = [base_y + sh * cx + ch * cy for cx, cy in r.footprint_xy]
        nlp.add(ca.vertcat(*ys), -y_lim, y_lim)

    def _add_start(self, nlp: _Transcription, xk) -> None:
        """Add, for a curved push at its start: the stone centre on the start line and wholly on
        the sheet, and every footprint corner inside the side lines (less the clearance)."""
        o, r = self.options, self.robot
        d, phi = nlp.d, nlp.phi
        l_bh = r.spec.handle_distance_m
        along, lateral, theta = xk[STATE.along], xk[STATE.lateral], xk[STATE.theta]
        c, s = ca.cos(phi), ca.sin(phi)
        heading = phi + theta
        # the line's origin is the straight start: stone on the start line, l_b-h ahead of it
        stone_x = d * (c * along - s * lateral) + l_bh * (ca.cos(heading) - c)
        base_y = nlp.y_start + d * (s * along + c * lateral)
        stone_y = base_y + l_bh * ca.sin(heading)
        y_stone = self.sheet.half_width_m - r.stone.radius_m
        bound = np.array([0.0, y_stone])
        nlp.add(ca.vertcat(stone_x / d, stone_y), -bound, bound)
        ch, sh = ca.cos(heading), ca.sin(heading)
        y_lim = self.sheet.half_width_m - o.side_clearance_m
        ys = [base_y + sh * cx + ch * cy for cx, cy in r.footprint_xy]
        nlp.add(ca.vertcat(*ys), -y_lim, y_lim)

    def _add_grip(self, nlp: _Transcription, xk) -> None:
        """Add, for the free arm after the start: the held stone's centre on the ice (height 0)
        and the handle frame level (its z axis vertical), so the gripper keeps the stone."""
        r = self.robot
        arm_q = xk[STATE.arm_q]
        q13 = r.q_pinocchio([0.0, 0.0, 0.0], [arm_q[i] for i in range(6)], ca)
        rot = r.twin.frame_placement(HANDLE_FRAME)(q13)[1]
        stone_z = r.twin.frame_placement(STONE_FRAME)(q13)[0][2]
        nlp.add(ca.vertcat(stone_z, rot[0, 2], rot[1, 2]), 0.0, 0.0)

    def _add_release(self, nlp: _Transcription, xk) -> None:
        """Add, for the free arm at the release: the stone centre at l_b-h ahead of the base's
        end and moving at U0 along the line (the end state of eq 30, scaled by d and U0)."""
        r = self.robot
        d, u0 = nlp.d, nlp.u0
        l_bh = r.spec.handle_distance_m
        pose, rate, _, arm = self._physical(nlp, xk, ca.SX.zeros(self._nu))
        assert arm is not None
        arm_q = xk[STATE.arm_q]
        q13 = r.q_pinocchio(pose, [arm_q[i] for i in range(6)], ca)
        v_loc, _ = _local_rates(pose, rate, ca.SX.zeros(3))
        vel = r.twin.frame_velocity(STONE_FRAME)(q13, ca.vertcat(*v_loc, arm[1]))[0]
        where = r.twin.frame_placement(STONE_FRAME)(q13)[0][:2] - ca.vertcat(d + l_bh, 0.0)
        nlp.add(ca.vertcat(where / d, (vel[:2] - ca.vertcat(u0, 0.0)) / u0), 0.0, 0.0)

    def _add_loads(self, nlp: _Transcription, xk, uk) -> None:
        """Add the traction limit of every wheel, |f_i|^2 <= ((1 - margin) mu N_i)^2 (scaled by
        (F_m_h / 4)^2), and the torque limits of the arm joints that need them
        (``_torque_rows``), from the whole-body inverse dynamics at state ``xk`` under ``uk``."""
        r = self.robot
        scale = 1.0 - self.options.margin
        grip = scale * r.friction_coefficient
        f_ref = 0.25 * r.spec.traction_limit_n
        taumax = scale * r.arm_torque_limit
        pose, rate, acc, arm = self._physical(nlp, xk, uk)
        v_loc, a_loc = _local_rates(pose, rate, acc)
        fdir = ca.vertcat(ca.cos(pose[2]), -ca.sin(pose[2]))
        v3, a3 = ca.vertcat(*v_loc), ca.vertcat(*a_loc)
        rows = self._torque_rows
        if self._wrist is not None:
            assert arm is not None
            rows = np.union1d(rows, [WRIST_JOINT])
            forward = ca.cos(pose[2]) * rate[0] + ca.sin(pose[2]) * rate[1]
            torque = ice_torque_n_m(forward, rate[2] + arm[1], r.stone, lib=ca)
            out = self._wrist.outputs(
                arm[0],
                ca.vertcat(v3, arm[1]),
                ca.vertcat(a3, arm[2]),
                ca.vertcat(fdir, torque),
                rows=list(range(6)) + list(6 + rows),
                lib=ca,
            )
            fx, fy, fz, mx, my, mz = ca.vertsplit(out[:6])
            arm_tau = out[6:]
        elif self._free:
            assert nlp.dyn_free is not None and arm is not None
            fz, mx, my = ca.vertsplit(self._rigid(v3, a3, fdir, [2, 3, 4]))
            tau = nlp.dyn_free(v3, a3, *arm, fdir)
            fx, fy, mz, arm_tau = tau[0], tau[1], tau[2], tau[3 + rows]
        else:
            out = self._rigid(v3, a3, fdir, list(range(6)) + list(6 + rows))
            fx, fy, fz, mx, my, mz = ca.vertsplit(out[:6])
            arm_tau = out[6:]
        normal = wheel_loads(r.contacts_xy, fz, mx, my)
        if self.options.wheels == "scrub":
            wx, wy = scrubbing_wheel_forces(
                r.contacts_xy, fx, fy, mz, normal, rate[2], r.friction_coefficient, sqrt=ca.sqrt
            )
        else:
            wx, wy = wheel_forces(r.contacts_xy, fx, fy, mz)
        use = [
            (fa * fa + fb * fb - (grip * nz) ** 2) / f_ref**2
            for fa, fb, nz in zip(wx, wy, normal, strict=True)
        ]
        nlp.add(ca.vertcat(*use), -np.inf, 0.0)
        if rows.size:
            nlp.add(arm_tau / taumax[rows], -1.0, 1.0)

    def _effort(self, nlp: _Transcription, xk, uk):
        """The effort rate of an interval (the objective's integrand without w_T T):
        |p''|^2 + w_psi psi''^2, plus w_q |q''|^2 + w_g |q - q_g|^2 for the free arm."""
        o = self.options
        _, _, acc, arm = self._physical(nlp, xk, uk)
        effort = acc[0] ** 2 + acc[1] ** 2 + o.yaw_weight * acc[2] ** 2
        if self._free:
            assert arm is not None
            effort += o.arm_weight * ca.sumsqr(arm[2]) + o.grasp_weight * ca.sumsqr(
                xk[STATE.arm_q] - self.robot.grasp.arm_angles_rad
            )
        elif self._wrist is not None:
            assert arm is not None
            effort += o.arm_weight * arm[2] ** 2
        return effort

    def _solver_fallback(self) -> ca.Function:
        """Ipopt's cold solver, for a throw fatrop fails on; built on first use."""
        if self._fallback is None:
            self._fallback = self._nlpsol(self._nlp, warm=False, solver="ipopt")
        return self._fallback

    def _nlpsol(self, nlp: dict, warm: bool, solver: str | None = None) -> ca.Function:
        o = self.options
        opts: dict[str, bool | int | float | str | list[bool]]
        if (solver or o.solver) == "fatrop":
            opts = {
                "structure_detection": "auto",
                "print_time": False,
                "expand": True,
                "equality": [bool(e) for e in self._lbg == self._ubg],
                "fatrop.print_level": 0,
                "fatrop.tol": o.tol,
                "fatrop.max_iter": o.max_iter,
            }
            if not self._curved:  # a close start, as for Ipopt: a small barrier, kept inside
                opts.update({"fatrop.mu_init": 1e-5, "fatrop.bound_push": 1e-9})
            return ca.nlpsol("push_fatrop", "fatrop", nlp, opts)
        opts = {
            "print_time": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.tol": o.tol,
            "ipopt.max_iter": o.max_iter,
            "ipopt.linear_solver": "mumps",
            # the cold start is the straight push's optimum: close, so a small barrier
            "ipopt.mu_init": 1e-5,
            "ipopt.constr_mult_init_max": 0.0,
        }
        if self._curved:  # the S-curve start is only roughly right: Ipopt's own start
            del opts["ipopt.mu_init"], opts["ipopt.constr_mult_init_max"]
            opts["ipopt.max_iter"] = max(o.max_iter, CURVED_MAX_ITER)
        if warm:
            opts.update(
                {
                    "ipopt.warm_start_init_point": "yes",
                    "ipopt.mu_init": 1e-6,
                    "ipopt.warm_start_bound_push": 1e-9,
                    "ipopt.warm_start_slack_bound_push": 1e-9,
                    "ipopt.warm_start_mult_bound_push": 1e-9,
                }
            )
        return ca.nlpsol("push_ipopt", "ipopt", nlp, opts)

    # -- per throw ---------------------------------------------------------------------------
    def _stage(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Split the stacked decision vector into states (N + 1, nx) and controls (N, nu)."""
        nx, nu, n = self._nx, self._nu, self._n
        head = w[: n * (nx + nu)].reshape(n, nx + nu)
        return np.vstack([head[:, :nx], w[n * (nx + nu) :][None, :]]), head[:, nx:]

    def _pack(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return np.concatenate([np.hstack([x[:-1], u]).ravel(), x[-1]])

    def _bounds(self, t_unit: float, spin: float = 0.0, turn: float = 0.0):
        r, n, nx, o = self.robot, self._n, self._nx, self.options
        lo = np.full((n + 1, nx), -np.inf)
        hi = np.full((n + 1, nx), np.inf)
        ulo = np.full((n, self._nu), -np.inf)
        if self._free:
            lo[:, STATE.arm_q], hi[:, STATE.arm_q] = r.arm_lower, r.arm_upper
            dq = r.arm_velocity_limit * t_unit
            lo[:, STATE.arm_dq], hi[:, STATE.arm_dq] = -dq, dq
        if self._wrist is not None:
            dq = (1.0 - o.margin) * r.arm_velocity_limit[WRIST_JOINT] * t_unit
            lo[:, STATE.wrist_dq], hi[:, STATE.wrist_dq] = -dq, dq
            lo[0, STATE.wrist_q] = hi[0, STATE.wrist_q] = 0.0
            lo[0, STATE.wrist_dq] = hi[0, STATE.wrist_dq] = 0.0
            lo[-1, STATE.wrist_dq] = hi[-1, STATE.wrist_dq] = spin * t_unit
            lo[-1, STATE.wrist_q] = hi[-1, STATE.wrist_q] = turn
            ulo[:, CONTROL.wrist_ddq] = -o.wrist_acceleration_max_rad_s2 * t_unit**2
        yaw = self.options.yaw_rate_max_rad_s * t_unit
        lo[:, STATE.theta_rate], hi[:, STATE.theta_rate] = -yaw, yaw
        lo[:, STATE.along_rate] = 0.0  # never backing up along the push line
        lo[:, STATE.duration], hi[:, STATE.duration] = 0.1 / t_unit, 120.0 / t_unit
        # from rest at the start (the arm in the grasp) to the release state at unit speed
        lo[0, STATE.base] = hi[0, STATE.base] = 0.0
        if self._curved:  # the start pose is free (the stone on the start line: _add_start)
            lo[0, STATE.pose], hi[0, STATE.pose] = -np.inf, np.inf
            lo[:, STATE.theta], hi[:, STATE.theta] = -_START_THETA_MAX, _START_THETA_MAX
        if self._free:
            lo[0, STATE.arm_q] = hi[0, STATE.arm_q] = r.grasp.arm_angles_rad
            lo[0, STATE.arm_dq] = hi[0, STATE.arm_dq] = 0.0
        lo[-1, STATE.base] = hi[-1, STATE.base] = [1.0, 0.0, 0.0, 1.0, 0.0, 0.0]
        return self._pack(lo, ulo), self._pack(hi, -ulo)

    def release_turn(self, throw: Throw) -> float:
        """The wrist's turn beta(T) [rad] at the release: the multiple of pi nearest to the turn
        of a constant wrist acceleration over the cold start's push, omega0 T / 2. At a multiple
        of pi the hand (two fingers, symmetric under a half turn) holds the handle as in the
        grasp, its open fingers beside the handle, so the released stone leaves between them."""
        if self._wrist is None or throw.spin == 0.0:
            return 0.0
        d, u0 = push_length_m(throw, self.sheet), throw.speed
        duration = straight_push_duration(d, u0, self.options.time_weight) * d / u0
        return math.pi * round(0.5 * throw.spin * duration / math.pi)

    def _initial_guess(
        self, d: float, u0: float, spin: float = 0.0, turn: float = 0.0
    ) -> np.ndarray:
        """The straight push of least cost (see the module docstring), in the scaled variables."""
        n, nx = self._n, self._nx
        a_unit = u0 * u0 / d
        tau, acc = straight_push_profile(
            n,
            self.options.time_weight * d * d / u0**4,
            self.straight_accel_max_m_s2 / a_unit,
            self.straight_accel_min_m_s2 / a_unit,
            straight_push_duration(d, u0, self.options.time_weight),
        )
        h = tau / n
        speed = np.concatenate([[0.0], h * np.cumsum(acc)])
        dist = np.concatenate([[0.0], np.cumsum(h * speed[:-1] + 0.5 * h * h * acc)])
        x = np.zeros((n + 1, nx))
        x[:, STATE.along], x[:, STATE.along_rate], x[:, STATE.duration] = dist, speed, tau
        if self._free:
            x[:, STATE.arm_q] = self.robot.grasp.arm_angles_rad
        u = np.zeros((n, self._nu))
        u[:, CONTROL.along] = acc
        if self._wrist is not None:  # the cubic beta(t) from rest to (turn, spin) at the release
            rate = spin * (d / u0)  # scaled: beta' d / U0
            a2 = (3.0 * turn - rate * tau) / tau**2
            a3 = (rate * tau - 2.0 * turn) / tau**3
            t = np.linspace(0.0, tau, n + 1)
            x[:, STATE.wrist_q] = a2 * t**2 + a3 * t**3
            x[:, STATE.wrist_dq] = 2.0 * a2 * t + 3.0 * a3 * t**2
            u[:, CONTROL.wrist_ddq] = np.diff(x[:, STATE.wrist_dq]) / (tau / n)
        return self._pack(x, u)

    def _curve_guess(self, guess: np.ndarray, throw: Throw, origin: LineState, d: float):
        """The straight guess moved to a start on the sheet: the base shifted along the sheet's
        y (the stone stays on the start line) until its footprint and the stone are inside,
        with 5 cm to spare, then an S-curve l(s) = l0 (1 - 3 sig^2 + 2 sig^3) onto the line,
        heading along the path (no sideways slip)."""
        r, o = self.robot, self.options
        x, u = self._stage(guess)
        c, sn = math.cos(throw.heading), math.sin(throw.heading)
        corners = origin.y + sn * r.footprint_xy[:, 0] + c * r.footprint_xy[:, 1]
        stone_y = origin.y + r.spec.handle_distance_m * sn
        y_lim = self.sheet.half_width_m - o.side_clearance_m - 0.05
        excess = max(
            float(np.max(np.abs(corners))) - y_lim,
            abs(stone_y) - (self.sheet.half_width_m - r.stone.radius_m - 0.05),
            0.0,
        )
        shift = -math.copysign(excess, stone_y)
        s0, l0 = shift * sn / d, shift * c / d
        h = x[0, STATE.duration] / self._n
        sig, rate = x[:, STATE.along].copy(), x[:, STATE.along_rate].copy()
        dl = l0 * (-6.0 * sig + 6.0 * sig**2) / (1.0 - s0)
        x[:, STATE.along] = s0 + (1.0 - s0) * sig
        x[:, STATE.lateral] = l0 * (1.0 - 3.0 * sig**2 + 2.0 * sig**3)
        x[:, STATE.along_rate] = (1.0 - s0) * rate
        x[:, STATE.lateral_rate] = dl * x[:, STATE.along_rate]
        x[:, STATE.theta] = np.arctan(dl)
        x[:, STATE.theta_rate] = np.gradient(x[:, STATE.theta], h)
        u[:, CONTROL.base] = np.diff(x[:, STATE.rate], axis=0) / h
        return self._pack(x, u)

    def solve(self, throw: Throw, warm_start: PushSolution | None = None) -> PushSolution:
        """Optimise the push for ``throw``.

        Args:
            throw: The release state; assumed to pass :func:`planning.feasibility.check_throw`.
            warm_start: A previous solution to start from (its primal and dual values).

        Raises:
            InvalidParameter: for a release speed below :data:`MIN_PUSH_SPEED_M_S`.
            InfeasibleThrow: if the start point is off the sheet (see :mod:`planning.states`).
            PlanningFailed: if the solver does not converge (its statistics attached).
        """
        throw = require_throw(throw)
        check_push_speed(throw)
        l_bh = self.robot.spec.handle_distance_m
        if self._curved:  # the line's origin, wherever it lies; the start pose is optimised
            start = start_line_state(throw, l_bh, self.sheet, None)
        else:
            start = start_line_state(throw, l_bh, self.sheet, self.robot.stone.radius_m)
        end = throw_line_state(throw, l_bh)
        d, u0 = push_length_m(throw, self.sheet), throw.speed
        t_unit = d / u0
        spin = throw.spin if self._wrist is not None else 0.0
        turn = self.release_turn(throw)
        lbx, ubx = self._bounds(t_unit, spin, turn)
        p = np.array([d, u0, throw.heading, start.y])
        args = dict(p=p, lbx=lbx, ubx=ubx, lbg=self._lbg, ubg=self._ubg)
        # fatrop takes no multipliers (nor a warm-start option): it always starts from the
        # straight-push guess, which is already close.
        if (
            warm_start is not None
            and warm_start.nlp == self.name
            and warm_start._primal is not None
            and warm_start._primal.shape == lbx.shape
            and self.options.solver == "ipopt"
        ):
            solver = self._solver_warm()
            args.update(
                x0=np.clip(warm_start._primal, lbx, ubx),
                lam_g0=warm_start._dual_g,
                lam_x0=warm_start._dual_x,
            )
        else:
            solver = self._solver_cold
            guess = self._initial_guess(d, u0, spin, turn)
            if self._curved:
                guess = self._curve_guess(guess, throw, start, d)
            args.update(x0=guess)
        result, stats, st = self._run(solver, self.options.solver, args, t_unit)
        if not stats.success and self.options.solver == "fatrop":
            # fatrop fails on a few throws Ipopt solves from the same start: Ipopt takes them
            result, again, st = self._run(self._solver_fallback(), "ipopt", args, t_unit)
            stats = dataclasses.replace(
                again, solve_time_s=stats.solve_time_s + again.solve_time_s, after_failures=1
            )
        if not stats.success:
            raise PlanningFailed(
                f"the push optimisation did not converge for {throw}: {stats.return_status} "
                f"after {stats.iterations} iterations",
                {**st, "solve_time_s": stats.solve_time_s},
            )
        w = np.array(result["x"]).ravel()
        return self._solution(w, result, throw, start, end, stats)

    def _run(self, solver: ca.Function, name: str, args: dict, t_unit: float):
        """Call ``solver`` (named ``name``) on ``args``: its result, :class:`SolverStats` and
        the solver's own statistics."""
        t0 = time.perf_counter()
        result = solver(**args)
        elapsed = time.perf_counter() - t0
        st = solver.stats()
        status = str(st.get("return_status", ""))
        if name == "fatrop":  # fatrop reports a number: 0 is a solution
            status = f"fatrop return code {status}" + (" (solved)" if status == "0" else "")
        stats = SolverStats(
            name,
            bool(st.get("success", False)),
            status,
            int(st.get("iter_count", -1)),
            elapsed,
            float(result["f"]) * self.options.time_weight * t_unit,
            solver is self._warm_solver,
        )
        return result, stats, st

    def _solution(self, w, result, throw: Throw, start, end, stats) -> PushSolution:
        """Map the scaled line-frame solution back to the sheet frame."""
        x, u = self._stage(w)
        d = push_length_m(throw, self.sheet)
        u0 = throw.speed
        t_unit, a_unit = d / u0, u0 * u0 / d
        c, s = math.cos(throw.heading), math.sin(throw.heading)
        rot = np.array([[c, -s], [s, c]])
        origin = np.array([start.x, start.y])
        pose = np.column_stack(
            [origin + d * x[:, STATE.position] @ rot.T, throw.heading + x[:, STATE.theta]]
        )
        rate = np.column_stack([u0 * x[:, STATE.velocity] @ rot.T, x[:, STATE.theta_rate] / t_unit])
        acc = np.column_stack(
            [a_unit * u[:, CONTROL.acceleration] @ rot.T, u[:, CONTROL.theta] / t_unit**2]
        )
        pose[-1] = [end.x, end.y, end.heading]  # the fixed end, without rounding
        if self._curved:
            start = LineState(float(pose[0, 0]), float(pose[0, 1]), float(pose[0, 2]), 0.0)
        grasp = self.robot.grasp.arm_angles_rad
        if self._free:
            arm_q = x[:, STATE.arm_q]
            arm_dq = x[:, STATE.arm_dq] / t_unit
            arm_ddq = u[:, CONTROL.arm_ddq] / t_unit**2
        else:
            arm_q = np.tile(grasp, (self._n + 1, 1))
            arm_dq, arm_ddq = np.zeros_like(arm_q), np.zeros((self._n, 6))
            if self._wrist is not None:
                arm_q[:, WRIST_JOINT] += x[:, STATE.wrist_q]
                arm_dq[:, WRIST_JOINT] = x[:, STATE.wrist_dq] / t_unit
                arm_dq[-1, WRIST_JOINT] = throw.spin  # the fixed end, without rounding
                arm_ddq[:, WRIST_JOINT] = u[:, CONTROL.wrist_ddq] / t_unit**2
        big_t = float(x[0, STATE.duration]) * t_unit
        return PushSolution(
            t=np.linspace(0.0, big_t, self._n + 1),
            base_pose=pose,
            base_rate=rate,
            base_acc=acc,
            arm_q=arm_q,
            arm_dq=arm_dq,
            arm_ddq=arm_ddq,
            start_state=start,
            throw_state=end,
            stats=stats,
            throw=throw,
            nlp=self.name,
            _primal=w,
            _dual_g=np.array(result["lam_g"]).ravel(),
            _dual_x=np.array(result["lam_x"]).ravel(),
        )
