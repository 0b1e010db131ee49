"""Inverse kinematics of the arm for a handle pose relative to the base: QP differential IK.

Each iteration linearises the pose error of the handle frame and solves, with proxsuite's dense
ProxQP, for the arm's joint step dq (tangent space, [rad]):

    minimise    1/2 |e + A dq|^2 + 1/2 λ |dq|^2
    subject to  q_lo - θ <= dq <= q_hi - θ   (bounded joints)
                -max_step <= dq <= max_step

with ``e = log6(T^-1 M(q))`` the error of the frame placement M(q) against the target T (in the
frame's local axes, [m] and [rad]), ``A = Jlog6(T^-1 M) J(q)`` (J the frame's local Jacobian
restricted to the arm joints) and the Levenberg-Marquardt damping ``λ = μ |e|^2 + λ_min``, so
steps are Gauss-Newton steps near the solution (quadratic convergence). The base stays at the
origin: targets are in the base frame B.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import pinocchio as pin
import proxsuite

from robots.angles import angles_from_q
from robots.errors import IKFailed, InvalidParameter
from robots.model import ARM_JOINTS, HANDLE_FRAME, RobotModel

__all__ = [
    "IKResult",
    "solve_handle_ik",
    "grasp_target_in_base",
    "grasp_configuration",
    "GRASP_SEED",
]

GRASP_SEED = np.array([-0.5 * np.pi, 4.3, 0.9, 0.0, 2.9, 0.0])
"""Arm angles [rad] (joints 1..6) the grasp IK starts from: elbow up, hand pointing down."""


class IKResult(NamedTuple):
    """A converged inverse-kinematics solution.

    Attributes:
        q: Pinocchio configuration (nq) of the model, base (if any) at the origin.
        arm_angles_rad: The six arm joint angles [rad], joints 1..6.
        position_residual_m: Distance [m] between the frame and the target.
        rotation_residual_rad: Angle [rad] of the rotation between the frame and the target.
        iterations: Iterations used (all attempts).
    """

    q: np.ndarray
    arm_angles_rad: np.ndarray
    position_residual_m: float
    rotation_residual_rad: float
    iterations: int


def grasp_target_in_base(robot: RobotModel) -> pin.SE3:
    """The handle pose of the grasp in the base frame B: l_b-h ahead at handle height, level.

    Position ``(handle_distance_m, 0, handle_height_m)`` [m]; orientation identity (the handle
    frame's +z up, its bar along +x: the hand points down and the fingers close sideways).
    """
    return pin.SE3(np.eye(3), robot.spec.handle_position_in_base)


def _arm_indices(model: pin.Model) -> tuple[np.ndarray, np.ndarray, list[bool]]:
    """Tangent indices, configuration indices and boundedness of the arm joints."""
    iv, iq, bounded = [], [], []
    for name in ARM_JOINTS:
        joint = model.joints[model.getJointId(name)]
        iv.append(joint.idx_v)
        iq.append(joint.idx_q)
        bounded.append(joint.nq == 1)
    return np.array(iv), np.array(iq), bounded


def _q_with_arm(robot: RobotModel, arm_angles: np.ndarray) -> np.ndarray:
    model = robot.model
    q = pin.neutral(model)
    for name, angle in zip(ARM_JOINTS, arm_angles, strict=True):
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 2:
            q[joint.idx_q : joint.idx_q + 2] = (np.cos(angle), np.sin(angle))
        else:
            q[joint.idx_q] = angle
    return q


def _residuals(placement: pin.SE3, target: pin.SE3) -> tuple[float, float]:
    position = float(np.linalg.norm(placement.translation - target.translation))
    rotation = float(np.linalg.norm(pin.log3(target.rotation.T @ placement.rotation)))
    return position, rotation


def _attempt(robot, target, q, frame_id, tol_m, tol_rad, max_iterations, max_step):
    """Iterate differential IK from ``q``; return (q, position, rotation, iterations)."""
    model, data = robot.model, robot.model.createData()
    iv, iq, bounded = _arm_indices(model)
    lower, upper = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
    n = len(iv)
    qp = proxsuite.proxqp.dense.QP(n, 0, n)
    qp.settings.eps_abs = 1e-12
    qp.settings.verbose = False
    first = True
    for it in range(1, max_iterations + 1):
        pin.framesForwardKinematics(model, data, q)
        placement = data.oMf[frame_id]
        position, rotation = _residuals(placement, target)
        if position <= tol_m and rotation <= tol_rad:
            return q, position, rotation, it - 1
        error_placement = target.actInv(placement)
        error = pin.log6(error_placement).vector
        jac = pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL)[:, iv]
        a = pin.Jlog6(error_placement) @ jac
        damping = 1e-3 * float(error @ error) + 1e-12
        hessian = a.T @ a + damping * np.eye(n)
        gradient = a.T @ error
        lo = np.full(n, -max_step)
        hi = np.full(n, max_step)
        for k in range(n):
            if bounded[k]:
                lo[k] = max(lo[k], lower[k] - q[iq[k]])
                hi[k] = min(hi[k], upper[k] - q[iq[k]])
        if first:
            qp.init(hessian, gradient, None, None, np.eye(n), lo, hi)
            first = False
        else:
            qp.update(H=hessian, g=gradient, l=lo, u=hi)
        qp.solve()
        step = np.zeros(model.nv)
        step[iv] = qp.results.x
        if not np.all(np.isfinite(step)) or np.linalg.norm(step) < 1e-14:
            break
        q = pin.integrate(model, q, step)
        for k in range(n):  # absorb round-off at an active limit
            if bounded[k]:
                q[iq[k]] = min(max(q[iq[k]], lower[k]), upper[k])
    pin.framesForwardKinematics(model, data, q)
    position, rotation = _residuals(data.oMf[frame_id], target)
    return q, position, rotation, it


def solve_handle_ik(
    robot: RobotModel,
    handle_in_base: pin.SE3,
    *,
    seeds: Sequence[np.ndarray] = (),
    frame: str = HANDLE_FRAME,
    tol_m: float = 1e-10,
    tol_rad: float = 1e-10,
    max_iterations: int = 100,
    max_step_rad: float = 0.3,
    random_restarts: int = 8,
) -> IKResult:
    """Arm configuration that puts ``frame`` at ``handle_in_base``, within the joint limits.

    Args:
        robot: The composite robot or the arm alone (its root is then placed at the spec's
            arm mount, so targets are still in the base frame B).
        handle_in_base: Target placement of ``frame`` in the base frame B ([m]).
        seeds: Arm angles [rad] (6 each) to start from, tried in order before GRASP_SEED and
            ``random_restarts`` random configurations (fixed random seed: deterministic).
        frame: The frame to place (default: the stone handle).
        tol_m: Position tolerance in [m].
        tol_rad: Rotation tolerance in [rad].
        max_iterations: Iterations per attempt.
        max_step_rad: Largest joint step per iteration in [rad].
        random_restarts: Number of random starting configurations after the given seeds.

    Returns:
        The first converged solution.

    Raises:
        IKFailed: No attempt converged (the pose is out of reach or blocked by the limits); it
            carries the residual of the best attempt.
    """
    if not isinstance(handle_in_base, pin.SE3):
        raise InvalidParameter("handle_in_base", handle_in_base, "a pinocchio.SE3")
    for name, value in (("tol_m", tol_m), ("tol_rad", tol_rad), ("max_step_rad", max_step_rad)):
        if not (np.isfinite(value) and value > 0):
            raise InvalidParameter(name, value, "> 0")
    target = handle_in_base
    if not robot.has_base:
        spec = robot.spec
        mount = pin.SE3(
            pin.utils.rotate("z", spec.arm_mount_yaw_rad), np.array(spec.arm_mount_xyz_m)
        )
        target = mount.actInv(handle_in_base)
    frame_id = robot.frame_id(frame)
    model = robot.model
    _, iq, bounded = _arm_indices(model)
    lower = np.where(bounded, model.lowerPositionLimit[iq], -np.pi)
    upper = np.where(bounded, model.upperPositionLimit[iq], np.pi)
    rng = np.random.default_rng(0)
    starts = [np.asarray(s, dtype=float) for s in seeds] + [GRASP_SEED]
    starts += [rng.uniform(lower, upper) for _ in range(random_restarts)]
    best, total = None, 0
    for start in starts:
        if start.shape != (6,):
            raise InvalidParameter("seeds", start, "arrays of 6 arm angles [rad]")
        q0 = _q_with_arm(robot, np.clip(start, lower, upper))
        q, position, rotation, iterations = _attempt(
            robot, target, q0, frame_id, tol_m, tol_rad, max_iterations, max_step_rad
        )
        total += iterations
        if best is None or position + rotation < best[1] + best[2]:
            best = (q, position, rotation)
        if position <= tol_m and rotation <= tol_rad:
            arm_v = np.array([model.joints[model.getJointId(n)].idx_v for n in ARM_JOINTS])
            arm = angles_from_q(model, q)[arm_v]
            return IKResult(q, arm, position, rotation, total)
    assert best is not None  # starts holds GRASP_SEED at least
    raise IKFailed(
        frame, best[1], best[2], total, "the target is out of reach or blocked by joint limits"
    )


def grasp_configuration(robot: RobotModel) -> IKResult:
    """The arm holding the handle at :func:`grasp_target_in_base` (base at the origin)."""
    return solve_handle_ik(robot, grasp_target_in_base(robot))
