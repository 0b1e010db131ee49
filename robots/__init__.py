"""The robot: platform parameters, descriptions, the Pinocchio model, its CasADi twin and IK.

``import robots`` is light: the public names below are loaded from their modules on first use
(Pinocchio, CasADi and proxsuite only then), so the layers above can import ``robots.errors``
without paying for the model stack.
"""

from __future__ import annotations

from robots._lazy import lazy_exports
from robots._version import __version__ as __version__

_EXPORTS = {
    "robots.params": ("RobotSpec", "StonePayload", "PAPER_ROBOT", "WHEEL_NAMES"),
    "robots.assets": ("scout_mini_urdf_path", "kinova_urdf_path", "kinova_package_dir"),
    "robots.model": (
        "RobotModel",
        "build_robot_model",
        "build_arm_model",
        "BASE_JOINT",
        "BASE_FRAME",
        "ARM_MOUNT_FRAME",
        "EE_FRAME",
        "HANDLE_FRAME",
        "STONE_FRAME",
        "PAYLOAD_FRAME",
        "ARM_JOINTS",
        "WHEEL_FRAMES",
        "WHEEL_CONTACT_FRAMES",
    ),
    "robots.limits": ("JointLimits", "joint_limits"),
    "robots.angles": (
        "angles_from_q",
        "q_from_angles",
        "angle_rates_from_v",
        "v_from_angle_rates",
        "angle_accelerations_from_a",
        "a_from_angle_accelerations",
    ),
    "robots.casadi_twin": ("CasadiTwin",),
    "robots.ik": ("IKResult", "solve_handle_ik", "grasp_target_in_base", "grasp_configuration"),
    "robots.trajectory": ("ReleaseState", "Trajectory", "TrajectorySample"),
}
__all__, __getattr__, __dir__ = lazy_exports("robots", _EXPORTS, globals())
