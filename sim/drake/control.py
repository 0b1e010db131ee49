"""The executor's controllers: the base's reference and its traction-aware wheel torques.

Base control (skid steer, one zero-order-hold command per plant step):

* Longitudinal force F = M (a_d + kp e_long + kd (v_d - v)) and yaw moment
  N_z = I_z (alpha_d + kp_psi e_psi + kd_psi (omega_d - omega)), with e_long, v along the
  measured heading, and the heading reference turned towards the path by
  atan(lateral_gain e_lat): a skid-steer base cannot push sideways.
* Allocation in proportion to the wheels' normal loads, F_i = N_i (F + s_i 2 N_z / w) / sum N
  (s_i = +1 right, -1 left), so that every wheel uses the same share of its friction. The loads
  are estimated from the robot's centre of mass c in the base frame (height h) and the planned
  acceleration a: a rigid chassis on four equal contact springs at (+-l/2, +-w/2) carries
  N_i = M g / 4 (1 + x_i (c_x - a h / g) / (l/2)^2 + y_i c_y / (w/2)^2). Each |F_i| is clipped to
  ``traction_margin`` mu N_i (the controller knows its traction limit F_m_h = mu M g). M is the
  robot with the held stone until the release, the robot alone after it.
* Motor torque r F_i + I_w a_d / r (the wheel's own spin-up), clipped by the motor limit in the
  plant.

After the trajectory's last sample the reference brakes along the last heading at
``brake_fraction`` of the traction-limited deceleration F_m_h / M until it stops.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from robots._validate import in_range, non_negative, positive
from robots.trajectory import Trajectory
from sim.params import GRAVITY

__all__ = ["ControlParams", "BaseReference", "base_reference", "BaseController"]


@dataclass(frozen=True)
class ControlParams:
    """Gains and limits of the executor.

    Attributes:
        base_kp_1_s2, base_kd_1_s: Longitudinal position [1/s^2] and velocity [1/s] gains.
        yaw_kp_1_s2, yaw_kd_1_s: Heading gains [1/s^2], [1/s].
        lateral_gain_rad_m: Heading correction per metre of cross-track error [rad/m].
        traction_margin: Share of each wheel's estimated friction mu N_i the controller uses
            (1: all of it; the planner keeps its wheel forces 0.1 % below the traction limit).
        arm_kp_n_m_rad, arm_kd_n_m_s_rad: Joint PD gains [N m/rad], [N m s/rad].
        wheel_torque_limit_n_m: Motor torque limit of each wheel [N m].
        grip_stiffness_n_m, grip_damping_n_s_m: Horizontal stiffness [N/m] and damping
            [N s/m] of the grip.
        grip_yaw_stiffness_n_m_rad, grip_yaw_damping_n_m_s_rad: Its yaw stiffness [N m/rad]
            and damping [N m s/rad].
        brake_fraction: Braking deceleration after the trajectory, as a share of F_m_h / M.
        post_release_s: Simulated time after the release at least [s].
        max_brake_s: Longest time [s] the base may take to stop after the reference does.
    """

    base_kp_1_s2: float = 16.0
    base_kd_1_s: float = 8.0
    yaw_kp_1_s2: float = 16.0
    yaw_kd_1_s: float = 8.0
    lateral_gain_rad_m: float = 2.0
    traction_margin: float = 1.0
    arm_kp_n_m_rad: float = 2000.0
    arm_kd_n_m_s_rad: float = 80.0
    wheel_torque_limit_n_m: float = 5.0
    grip_stiffness_n_m: float = 2e4
    grip_damping_n_s_m: float = 300.0
    grip_yaw_stiffness_n_m_rad: float = 200.0
    grip_yaw_damping_n_m_s_rad: float = 4.0
    brake_fraction: float = 0.8
    post_release_s: float = 0.2
    max_brake_s: float = 5.0

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            object.__setattr__(self, name, non_negative(name, getattr(self, name)))
        in_range("brake_fraction", self.brake_fraction, 1e-3, 1.0)
        in_range("traction_margin", self.traction_margin, 1e-3, 1.0)
        positive("wheel_torque_limit_n_m", self.wheel_torque_limit_n_m)


DEFAULT_CONTROL = ControlParams()
"""The default gains and limits."""


class BaseReference(NamedTuple):
    """The reference at S step times (leading axis S).

    Attributes:
        pose: Base (x, y, heading) [m, m, rad]; velocity: its rates; acceleration: [m/s^2, rad/s^2].
        arm_q: Arm angles [rad]; arm_dq: arm rates [rad/s].
    """

    pose: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    arm_q: np.ndarray
    arm_dq: np.ndarray


def base_reference(trajectory: Trajectory, times, brake_m_s2: float) -> BaseReference:
    """The trajectory sampled at ``times`` [s], extended by a braking stop after its end.

    Accelerations are central differences of the sampled velocities over 1 ms (exact for the
    trajectory's cubic Hermite segments up to O(1 ms^2)). Beyond the last sample the base
    decelerates at ``brake_m_s2`` [m/s^2] along its last heading to rest, the arm holds.
    """
    t = np.asarray(times, dtype=float)
    t_first, t_end = trajectory.t[0], trajectory.t[-1]
    inside = np.clip(t, t_first, t_end)
    h = 5e-4
    s = trajectory.sample(inside)
    lo, hi = np.maximum(inside - h, t_first), np.minimum(inside + h, t_end)
    dv = trajectory.sample(hi).base_velocity - trajectory.sample(lo).base_velocity
    acc = dv / (hi - lo)[:, None]
    pose, vel, dq = s.base_pose.copy(), s.base_velocity.copy(), s.arm_dq.copy()
    after = t > t_end
    if np.any(after):
        end = trajectory.sample(t_end)
        psi = float(end.base_pose[0, 2])
        u = np.array([math.cos(psi), math.sin(psi)])
        v0 = float(end.base_velocity[0, :2] @ u)
        direction = 1.0 if v0 >= 0.0 else -1.0
        stop = abs(v0) / brake_m_s2
        d = np.minimum(t[after] - t_end, stop)
        speed = direction * np.maximum(abs(v0) - brake_m_s2 * d, 0.0)
        travel = v0 * d - direction * 0.5 * brake_m_s2 * d * d
        pose[after, :2] = end.base_pose[0, :2] + travel[:, None] * u
        pose[after, 2] = psi
        vel[after] = 0.0
        vel[after, :2] = speed[:, None] * u
        acc[after] = 0.0
        braking = np.flatnonzero(after)[(t[after] - t_end) < stop]
        acc[braking, :2] = -direction * brake_m_s2 * u
        dq[after] = 0.0
    return BaseReference(pose, vel, acc, s.arm_q, dq)


class BaseController:
    """Wheel torques [N m] of the skid-steer base from its state and the reference (above).

    Args:
        params: Gains and margins.
        mass_kg: Inertia the wheels drive [kg] (robot, held stone, wheels' spin).
        yaw_inertia_kg_m2: Yaw inertia of the robot [kg m^2].
        com_in_base_m: Centre of mass (x, y, z) of the robot in the base frame [m].
        wheel_xy_m: (4, 2) wheel contact points in the base frame [m], WHEEL_NAMES order.
        wheel_radius_m, wheel_inertia_kg_m2: Radius [m] and spin inertia [kg m^2] of a wheel.
        friction_limit_n: The traction limit F_m_h [N] (mu times the robot's weight).
    """

    def __init__(
        self,
        params: ControlParams,
        mass_kg: float,
        yaw_inertia_kg_m2: float,
        com_in_base_m,
        wheel_xy_m,
        wheel_radius_m: float,
        wheel_inertia_kg_m2: float,
        friction_limit_n: float,
    ) -> None:
        self.params = params
        self.mass, self.yaw_inertia = mass_kg, yaw_inertia_kg_m2
        self.com = np.asarray(com_in_base_m, dtype=float)
        self.wheel_xy = np.asarray(wheel_xy_m, dtype=float)
        self.half_l = float(np.max(np.abs(self.wheel_xy[:, 0])))
        self.half_w = float(np.max(np.abs(self.wheel_xy[:, 1])))
        self.side = np.where(self.wheel_xy[:, 1] < 0.0, 1.0, -1.0)
        self.radius, self.wheel_inertia = wheel_radius_m, wheel_inertia_kg_m2
        self.friction_limit = friction_limit_n

    def release(self, payload_kg: float) -> None:
        """The hand let go of a payload of ``payload_kg`` [kg]: the wheels drive that much less
        (as the planner's braking, which is sized for the robot alone)."""
        self.mass -= payload_kg

    def load_shares(self, acceleration_m_s2: float) -> np.ndarray:
        """Estimated share N_i / sum N of each wheel's normal load at a forward acceleration."""
        cx = self.com[0] - acceleration_m_s2 * self.com[2] / GRAVITY
        x, y = self.wheel_xy[:, 0], self.wheel_xy[:, 1]
        shares = 0.25 * (1.0 + x * cx / self.half_l**2 + y * self.com[1] / self.half_w**2)
        return np.maximum(shares, 0.0)

    def torques(
        self, pose, velocity, ref_pose, ref_velocity, ref_acceleration, loads_n=None
    ) -> np.ndarray:
        """Wheel torques [N m] (4,) for the measured base ``pose`` (x, y, heading) and
        ``velocity`` (vx, vy, yaw rate) in the sheet frame, against one reference sample;
        ``loads_n`` (4,), the wheels' measured normal loads [N], replace the estimate."""
        p = self.params
        psi = pose[2]
        c, s = math.cos(psi), math.sin(psi)
        ex, ey = ref_pose[0] - pose[0], ref_pose[1] - pose[1]
        e_long, e_lat = ex * c + ey * s, -ex * s + ey * c
        v_long = velocity[0] * c + velocity[1] * s
        v_ref = ref_velocity[0] * c + ref_velocity[1] * s
        a_ref = ref_acceleration[0] * c + ref_acceleration[1] * s
        sign = 1.0 if v_ref >= 0.0 else -1.0
        psi_ref = ref_pose[2] + sign * math.atan(p.lateral_gain_rad_m * e_lat)
        e_psi = math.remainder(psi_ref - psi, 2.0 * math.pi)
        force = self.mass * (a_ref + p.base_kp_1_s2 * e_long + p.base_kd_1_s * (v_ref - v_long))
        moment = self.yaw_inertia * (
            ref_acceleration[2]
            + p.yaw_kp_1_s2 * e_psi
            + p.yaw_kd_1_s * (ref_velocity[2] - velocity[2])
        )
        if loads_n is None or not np.sum(loads_n) > 0.0:
            shares = self.load_shares(a_ref)
        else:
            shares = np.maximum(np.asarray(loads_n, dtype=float), 0.0) / np.sum(loads_n)
        forces = shares * (force + self.side * moment / self.half_w)
        limit = p.traction_margin * self.friction_limit * shares
        forces = np.clip(forces, -limit, limit)
        return self.radius * forces + self.wheel_inertia * a_ref / self.radius
