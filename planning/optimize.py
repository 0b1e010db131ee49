"""Whole-body trajectory optimisation of the push, from rest at the start line to the release.

Model. N intervals of equal length h = T / N, T free. Base: plain pose p = (x, y, psi) in the
sheet frame with rates p' and accelerations p'' constant over each interval (exact double
integrator, so the motion between knots is quadratic and :class:`robots.trajectory.Trajectory`'s
Hermite sampling reproduces it). The base rolls without lateral slip: the lateral velocity
-x' sin psi + y' cos psi vanishes at every knot. Arm (``arm="free"``): six plain joint angles as
double integrators, kept on the ice and in the gripper (stone centre at height 0 and handle frame
level at every knot); ``arm="fixed"`` (default) holds the arm at the grasp configuration, the
reduced model: the release needs the hand at rest relative to the base with the handle at
l_b-h (eq 30), the arm's joint speeds add little, and the optimum of the free model keeps it
there (the bench compares both).

Dynamics. Whole-body inverse dynamics of the composite model on the CasADi twin, the held
stone's inertia as payload, the ice acting on the stone centre with its weight m g (up) and the
sliding friction F_s_h against the push direction phi0 (from the start: conservative). The
planar base joint's generalised force (Fx, Fy in base axes, Mz) is what the four wheels must
transmit; it is split by the least-norm split: f_i = (Fx, Fy)/4 + Mz/(4 r^2) (-y_i, x_i), with
(x_i, y_i) the contact points and r their common distance from the centre. Constraints, at both
ends of every interval (the accelerations are piecewise constant):

    sum_i |f_i| <= (1 - margin) F_m_h,         |tau_arm| <= (1 - margin) tau_max,

and at every knot |v -+ psi' w/2| <= (1 - margin) v_max (wheel rolling speeds, v the forward
speed), arm joints within their position and velocity limits.

Objective: w_T T + sum_k h (|p''_k|^2 + w_psi psi''_k^2 [+ w_q |q''_k|^2 + w_g |q_k - q_g|^2]):
time plus effort; a pure minimum-time objective makes the base sprint at the traction limit.

Solvers: Ipopt (default; exact Hessian, MUMPS) or fatrop (stage-wise structure), chosen by name.
The NLP is built once; :meth:`PushOptimizer.solve` re-solves it for a new throw, warm-started
from a previous solution's primal and dual values.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from planning._checks import require_throw
from planning.states import LineState, push_length_m, start_line_state, throw_line_state
from planning.wheels import wheel_force_sum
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
"""Names accepted by ``OptimizerOptions.solver``."""

_SQRT_EPS = 1e-6
"""Smoothing [N^2] under the wheel-force norms: sqrt(|f|^2 + eps) >= |f|, conservative."""


@dataclass(frozen=True)
class OptimizerOptions:
    """Settings of the push optimisation.

    Attributes:
        n_knots: Number of intervals N.
        solver: ``"ipopt"`` or ``"fatrop"``.
        arm: ``"fixed"`` (grasp configuration) or ``"free"`` (six joints optimised).
        time_weight: w_T in [1/s] of the objective (effort in [m^2/s^3]).
        yaw_weight: w_psi, weight of the yaw acceleration in [m^2/rad^2].
        arm_weight: w_q, weight of arm joint accelerations (free arm).
        grasp_weight: w_g, pull towards the grasp configuration (free arm) in [1/(rad^2 s)].
        yaw_rate_max_rad_s: Bound on the base yaw rate in [rad/s] (a box bound; the push runs
            straight along phi0, so it is inactive in practice).
        margin: Relative margin kept from the traction, torque and wheel-speed limits; covers
            the variation of the velocity terms between knots.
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
    yaw_rate_max_rad_s: float = 1.0
    tol: float = 1e-9
    max_iter: int = 200

    def __post_init__(self) -> None:
        if self.solver not in SOLVERS:
            raise InvalidParameter("solver", self.solver, f"one of {SOLVERS}")
        if self.arm not in ("fixed", "free"):
            raise InvalidParameter("arm", self.arm, "'fixed' or 'free'")
        if not 4 <= int(self.n_knots) <= 1000:
            raise InvalidParameter("n_knots", self.n_knots, "in [4, 1000]")
        if not 0.0 <= self.margin < 0.5:
            raise InvalidParameter("margin", self.margin, "in [0, 0.5)")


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
    """

    solver: str
    success: bool
    return_status: str
    iterations: int
    solve_time_s: float
    objective: float
    warm_started: bool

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
        start_state, throw_state: The base states at the two lines (eq 31, eq 30).
        stats: Solver statistics.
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


def _wheel_force_sum(robot: PlanningRobot, tau_base, lib=ca):
    """sum_i |f_i| of the least-norm split (:mod:`planning.wheels`) of (Fx, Fy, Mz)."""
    return wheel_force_sum(
        robot.contacts_xy, tau_base[0], tau_base[1], tau_base[2], sqrt=lib.sqrt, eps=_SQRT_EPS
    )


def _local_rates(pose, rate, acc, lib=ca):
    """Base-axis velocity and Pinocchio acceleration of the planar joint from plain rates."""
    c, s = lib.cos(pose[2]), lib.sin(pose[2])
    vx, vy = c * rate[0] + s * rate[1], -s * rate[0] + c * rate[1]
    ax = c * acc[0] + s * acc[1] + rate[2] * vy
    ay = -s * acc[0] + c * acc[1] - rate[2] * vx
    return (vx, vy, rate[2]), (ax, ay, acc[2])


class PushOptimizer:
    """The push NLP, built once for a robot, sheet and stone; solved per throw.

    Args:
        robot: The planning robot (models, twin, grasp).
        sheet: Sheet geometry (start line).
        options: Formulation and solver settings.
    """

    def __init__(
        self,
        robot: PlanningRobot,
        sheet: Sheet = PAPER_SHEET,
        options: OptimizerOptions = OptimizerOptions(),
    ) -> None:
        t0 = time.perf_counter()
        self.robot, self.sheet, self.options = robot, sheet, options
        self._free = options.arm == "free"
        self._build()
        self.build_time_s = time.perf_counter() - t0

    # -- formulation -------------------------------------------------------------------------
    def _dynamics_function(self) -> ca.Function:
        """(v_local, a_local, arm q, dq, ddq, friction dir in base axes) -> tau (9,)."""
        r, stone = self.robot, self.robot.stone
        v, a = ca.SX.sym("v", 3), ca.SX.sym("a", 3)
        fdir = ca.SX.sym("fdir", 2)
        q: ca.SX | np.ndarray
        dq: ca.SX | np.ndarray
        ddq: ca.SX | np.ndarray
        if self._free:
            q, dq, ddq = ca.SX.sym("q", 6), ca.SX.sym("dq", 6), ca.SX.sym("ddq", 6)
            arm_in = [q, dq, ddq]
        else:
            q, dq, ddq = r.grasp.arm_angles_rad, np.zeros(6), np.zeros(6)
            arm_in = []
        q13 = r.q_pinocchio([0.0, 0.0, 0.0], [q[i] for i in range(6)], ca)
        v9 = ca.vertcat(v, dq)
        a9 = ca.vertcat(a, ddq)
        wrench = ca.vertcat(-stone.friction_force_n * fdir, stone.mass_kg * GRAVITY, 0, 0, 0)
        tau = r.twin.rnea_with_wrenches(q13, v9, a9, wrench)
        if self._free:
            return ca.Function("push_dynamics", [v, a, *arm_in, fdir], [tau])
        # Fixed arm: tau = tau0 + A a + F fdir + (v^T H_i v / 2)_i exactly (rigid body: affine in
        # the accelerations and the wrench, quadratic in the velocities); use the coefficients.
        zero3, zero2 = np.zeros(3), np.zeros(2)
        full = ca.Function("rigid", [v, a, fdir], [tau])
        tau0 = np.array(full(zero3, zero3, zero2)).ravel()
        jac_a = np.array(ca.Function("ja", [v, a, fdir], [ca.jacobian(tau, a)])(0, 0, 0))
        jac_f = np.array(ca.Function("jf", [v, a, fdir], [ca.jacobian(tau, fdir)])(0, 0, 0))
        hess = [
            np.array(ca.Function("h", [v, a, fdir], [ca.hessian(tau[i], v)[0]])(0, 0, 0))
            for i in range(tau.shape[0])
        ]
        quad = ca.vertcat(*[0.5 * ca.mtimes([v.T, ca.DM(h), v]) for h in hess])
        reduced = tau0 + ca.mtimes(ca.DM(jac_a), a) + ca.mtimes(ca.DM(jac_f), fdir - zero2) + quad
        self._torque_rows = self._torque_bound_rows(tau0, jac_a, jac_f, np.array(hess))
        return ca.Function("push_dynamics", [v, a, fdir], [reduced])

    def _torque_bound_rows(self, tau0, jac_a, jac_f, hess) -> np.ndarray:
        """Arm joints whose torque limit the traction and wheel-speed limits do not already imply.

        With the arm fixed, eliminating the accelerations through the base rows (tau_b = tau0_b
        + A_b a + F_b f + q_b(v), G = A_a A_b^-1) gives
        tau_a = tau0_a - G tau0_b + G tau_b + (F_a - G F_b) f + (q_a - G q_b)(v), where
        |Fx|, |Fy| <= F_m_h, |Mz| <= r F_m_h (least-norm split), |f| <= 1, the lateral velocity
        is 0, |v| <= v_max and |psi'| <= ``yaw_rate_max_rad_s``. A joint whose bound stays below its
        (margin-reduced) limit cannot violate it; only the others get constraints.
        """
        r, o = self.robot, self.options
        g = jac_a[3:] @ np.linalg.inv(jac_a[:3])
        f_lim = r.spec.traction_limit_n
        radius = float(np.sqrt(np.mean(np.sum(r.contacts_xy**2, axis=1))))
        tau_b_max = np.array([f_lim, f_lim, radius * f_lim])
        v_max = np.array([r.spec.max_wheel_speed_m_s, 0.0, o.yaw_rate_max_rad_s])
        h_red = hess[3:] - np.einsum("ij,jkl->ikl", g, hess[:3])
        bound = (
            np.abs(tau0[3:] - g @ tau0[:3])
            + np.abs(g) @ tau_b_max
            + np.sum(np.abs(jac_f[3:] - g @ jac_f[:3]), axis=1)
            + 0.5 * np.einsum("ikl,k,l->i", np.abs(h_red), v_max, v_max)
        )
        self.torque_bound_nm = bound
        return np.flatnonzero(bound > (1.0 - o.margin) * r.arm_torque_limit)

    def _build(self) -> None:
        o, r = self.options, self.robot
        n, free = int(o.n_knots), self._free
        nxa = 12 if free else 0
        nx, nu = 6 + nxa + 1, 3 + (6 if free else 0)
        self._torque_rows = np.arange(6)
        dyn = self._dynamics_function()
        p = ca.SX.sym("p", 5)  # phi0, x0, y0, vx0, vy0 (stone at release)
        grasp = r.grasp.arm_angles_rad
        w_half = 0.5 * r.spec.track_width_m
        vmax = (1.0 - o.margin) * r.spec.max_wheel_speed_m_s
        fmax = (1.0 - o.margin) * r.spec.traction_limit_n
        taumax = (1.0 - o.margin) * r.arm_torque_limit
        stone_pos = r.twin.frame_placement(STONE_FRAME)
        handle_pos = r.twin.frame_placement(HANDLE_FRAME)
        stone_vel = r.twin.frame_velocity(STONE_FRAME)
        xs = [ca.SX.sym(f"x{k}", nx) for k in range(n + 1)]
        us, g, lbg, ubg = [], [], [], []
        objective: ca.SX | int = 0

        def add(expr, lo, hi):
            g.append(expr)
            lbg.extend(np.broadcast_to(lo, expr.shape[0]).tolist())
            ubg.extend(np.broadcast_to(hi, expr.shape[0]).tolist())

        def loads(pose, rate, acc, armx, armu):
            v_loc, a_loc = _local_rates(pose, rate, acc)
            dpsi = p[0] - pose[2]
            fdir = ca.vertcat(ca.cos(dpsi), ca.sin(dpsi))
            args = [ca.vertcat(*v_loc), ca.vertcat(*a_loc)]
            if free:
                args += [armx[:6], armx[6:], armu]
            tau = dyn(*args, fdir)
            add(_wheel_force_sum(r, tau[:3]), -np.inf, fmax)
            rows = self._torque_rows
            if rows.size:
                add(tau[3 + rows], -taumax[rows], taumax[rows])

        for k in range(n + 1):
            xk = xs[k]
            pose, rate, armx, big_t = xk[:3], xk[3:6], xk[6 : 6 + nxa], xk[nx - 1]
            h = big_t / n
            if k < n:  # the gap first: fatrop's structure detection expects it at stage start
                uk = ca.SX.sym(f"u{k}", nu)
                us.append(uk)
                acc, armu = uk[:3], uk[3:]
                pose1, rate1 = pose + h * rate + 0.5 * h * h * acc, rate + h * acc
                armx1 = armx
                if free:
                    q1 = armx[:6] + h * armx[6:] + 0.5 * h * h * armu
                    armx1 = ca.vertcat(q1, armx[6:] + h * armu)
                add(xs[k + 1] - ca.vertcat(pose1, rate1, armx1, big_t), 0.0, 0.0)
            c, s = ca.cos(pose[2]), ca.sin(pose[2])
            forward = c * rate[0] + s * rate[1]
            if 0 < k < n:
                add(-s * rate[0] + c * rate[1], 0.0, 0.0)
            if k > 0:
                add(ca.vertcat(forward + w_half * rate[2], forward - w_half * rate[2]), -vmax, vmax)
            if free and k > 0:
                q13 = r.q_pinocchio([0.0, 0.0, 0.0], [armx[i] for i in range(6)], ca)
                rot = handle_pos(q13)[1]
                add(ca.vertcat(stone_pos(q13)[0][2], rot[0, 2], rot[1, 2]), 0.0, 0.0)
            if k == n:
                if free:
                    q13 = r.q_pinocchio(pose, [armx[i] for i in range(6)], ca)
                    v_loc, _ = _local_rates(pose, rate, ca.SX.zeros(3))
                    vel = stone_vel(q13, ca.vertcat(*v_loc, armx[6:]))[0]
                    add(ca.vertcat(stone_pos(q13)[0][:2] - p[1:3], vel[:2] - p[3:5]), 0.0, 0.0)
                break
            loads(pose, rate, acc, armx, armu)
            loads(pose1, rate1, acc, armx1, armu)
            objective += h * (acc[0] ** 2 + acc[1] ** 2 + o.yaw_weight * acc[2] ** 2)
            if free:
                objective += h * (
                    o.arm_weight * ca.sumsqr(armu) + o.grasp_weight * ca.sumsqr(armx[:6] - grasp)
                )
        objective += o.time_weight * xs[-1][nx - 1]
        w = []
        for k in range(n + 1):
            w.append(xs[k])
            if k < n:
                w.append(us[k])
        self._w = ca.vertcat(*w)
        self._nx, self._nu, self._n = nx, nu, n
        self._lbg, self._ubg = np.array(lbg), np.array(ubg)
        nlp = {"x": self._w, "p": p, "f": objective, "g": ca.vertcat(*g)}
        self._nlp = nlp
        self._solver_cold = self._nlpsol(nlp, warm=False)
        self._solver_warm = self._nlpsol(nlp, warm=True) if o.solver == "ipopt" else None

    def _nlpsol(self, nlp: dict, warm: bool) -> ca.Function:
        o = self.options
        opts: dict[str, bool | int | float | str | list[bool]]
        if o.solver == "fatrop":
            opts = {
                "structure_detection": "auto",
                "print_time": False,
                "expand": True,
                "equality": [bool(e) for e in self._lbg == self._ubg],
                "fatrop.print_level": 0,
                "fatrop.tol": o.tol,
                "fatrop.max_iter": o.max_iter,
            }
            return ca.nlpsol("push_fatrop", "fatrop", nlp, opts)
        opts = {
            "print_time": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.tol": o.tol,
            "ipopt.max_iter": o.max_iter,
            "ipopt.linear_solver": "mumps",
        }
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

    def _bounds(self, start: LineState, end: LineState, throw: Throw):
        r, n, nx = self.robot, self._n, self._nx
        lo = np.full((n + 1, nx), -np.inf)
        hi = np.full((n + 1, nx), np.inf)
        if self._free:
            lo[:, 6:12], hi[:, 6:12] = r.arm_lower, r.arm_upper
            lo[:, 12:18], hi[:, 12:18] = -r.arm_velocity_limit, r.arm_velocity_limit
        lo[:, 5], hi[:, 5] = -self.options.yaw_rate_max_rad_s, self.options.yaw_rate_max_rad_s
        lo[:, -1], hi[:, -1] = 0.1, 120.0
        first = [start.x, start.y, start.heading, 0.0, 0.0, 0.0]
        last = [
            end.x,
            end.y,
            end.heading,
            *(throw.speed * np.array(throw.velocity) / max(throw.speed, 1e-300)),
            0.0,
        ]
        if self._free:
            first += list(r.grasp.arm_angles_rad) + [0.0] * 6
        lo[0, : len(first)] = hi[0, : len(first)] = first
        lo[-1, :6] = hi[-1, :6] = last
        ulo = np.full((n, self._nu), -np.inf)
        return self._pack(lo, ulo), self._pack(hi, -ulo)

    def _initial_guess(self, start: LineState, throw: Throw, d: float) -> np.ndarray:
        """Straight-line push (arm at the grasp), the cold start: constant acceleration to U0
        over time t1, then cruising at U0, with T = d / U0 + min(d / U0, 2.4 s^2/m U0) (close to
        the optimum over 0.5-2.5 m/s) and t1 = 2 (T - d / U0)."""
        n, nx, u0 = self._n, self._nx, throw.speed
        big_t = min(d / u0 + min(d / u0, 2.4 * u0), 100.0)
        t1 = min(max(2.0 * (big_t - d / u0), 1e-3), big_t)
        a = u0 / t1
        t = np.linspace(0.0, big_t, n + 1)
        ramp = t < t1
        dist = np.where(ramp, 0.5 * a * t * t, 0.5 * u0 * t1 + u0 * (t - t1))
        speed = np.where(ramp, a * t, u0)
        e = np.array([np.cos(throw.heading), np.sin(throw.heading)])
        x = np.zeros((n + 1, nx))
        x[:, :2] = np.array([start.x, start.y]) + np.outer(dist, e)
        x[:, 2] = throw.heading
        x[:, 3:5] = np.outer(speed, e)
        if self._free:
            x[:, 6:12] = self.robot.grasp.arm_angles_rad
        x[:, -1] = big_t
        u = np.zeros((n, self._nu))
        u[:, :2] = np.outer(np.where(t[:-1] < t1, a, 0.0), e)
        return self._pack(x, u)

    def solve(self, throw: Throw, warm_start: PushSolution | None = None) -> PushSolution:
        """Optimise the push for ``throw``.

        Args:
            throw: The release state; assumed to pass :func:`planning.feasibility.check_throw`.
            warm_start: A previous solution to start from (its primal and dual values).

        Raises:
            InvalidParameter: for a release speed below 0.05 m/s.
            InfeasibleThrow: if the start point is off the sheet (see :mod:`planning.states`).
            PlanningFailed: if the solver does not converge (its statistics attached).
        """
        throw = require_throw(throw)
        if throw.speed < 0.05:
            raise InvalidParameter("throw.speed", throw.speed, ">= 0.05 m/s to plan a push")
        l_bh = self.robot.spec.handle_distance_m
        start = start_line_state(throw, l_bh, self.sheet, self.robot.stone.radius_m)
        end = throw_line_state(throw, l_bh)
        d = push_length_m(throw, self.sheet)
        lbx, ubx = self._bounds(start, end, throw)
        p = np.array([throw.heading, throw.x0, throw.y0, *throw.velocity])
        args = dict(p=p, lbx=lbx, ubx=ubx, lbg=self._lbg, ubg=self._ubg)
        # fatrop's interior point has no warm-start option here: it always starts from the
        # straight-line guess, which is already close (7-8 iterations).
        if (
            warm_start is not None
            and warm_start._primal is not None
            and self.options.solver == "ipopt"
            and self._solver_warm is not None
        ):
            solver = self._solver_warm
            args.update(
                x0=np.clip(warm_start._primal, lbx, ubx),
                lam_g0=warm_start._dual_g,
                lam_x0=warm_start._dual_x,
            )
        else:
            solver = self._solver_cold
            args.update(x0=self._initial_guess(start, throw, d))
        t0 = time.perf_counter()
        result = solver(**args)
        elapsed = time.perf_counter() - t0
        st = solver.stats()
        stats = SolverStats(
            self.options.solver,
            bool(st.get("success", False)),
            str(st.get("return_status", "")),
            int(st.get("iter_count", -1)),
            elapsed,
            float(result["f"]),
            solver is self._solver_warm,
        )
        if not stats.success:
            raise PlanningFailed(
                f"the push optimisation did not converge for {throw}: {stats.return_status} "
                f"after {stats.iterations} iterations",
                {**st, "solve_time_s": elapsed},
            )
        w = np.array(result["x"]).ravel()
        x, u = self._stage(w)
        big_t = float(x[0, -1])
        grasp = self.robot.grasp.arm_angles_rad
        if self._free:
            arm_q, arm_dq, arm_ddq = x[:, 6:12], x[:, 12:18], u[:, 3:9]
        else:
            arm_q = np.tile(grasp, (self._n + 1, 1))
            arm_dq, arm_ddq = np.zeros_like(arm_q), np.zeros((self._n, 6))
        return PushSolution(
            t=np.linspace(0.0, big_t, self._n + 1),
            base_pose=x[:, :3],
            base_rate=x[:, 3:6],
            base_acc=u[:, :3],
            arm_q=arm_q,
            arm_dq=arm_dq,
            arm_ddq=arm_ddq,
            start_state=start,
            throw_state=end,
            stats=stats,
            _primal=w,
            _dual_g=np.array(result["lam_g"]).ravel(),
            _dual_x=np.array(result["lam_x"]).ravel(),
        )
