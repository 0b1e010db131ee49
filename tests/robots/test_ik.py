"""Tests of robots.ik: the grasp configuration and IK for handle poses relative to the base."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from robots.errors import IKFailed, InvalidParameter
from robots.ik import grasp_configuration, grasp_target_in_base, solve_handle_ik
from robots.limits import joint_limits
from robots.model import ARM_JOINTS, HANDLE_FRAME, STONE_FRAME, build_arm_model, build_robot_model
from robots.params import PAPER_ROBOT

ROBOT = build_robot_model(geometry=False)
ARM = build_arm_model(geometry=False)


def _placement(robot, q, frame):
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return data.oMf[robot.frame_id(frame)], data


def _within_limits(robot, arm_angles):
    limits = joint_limits(robot)
    lower, upper = limits.position_lower[-6:], limits.position_upper[-6:]
    return bool(np.all(arm_angles >= lower) and np.all(arm_angles <= upper))


def test_grasp_holds_the_handle_l_bh_ahead_at_handle_height():
    """The grasp puts the handle at (l_b-h, 0, h) in B, level, within 1e-6 m (reached: 1e-10),
    with every arm joint inside its URDF limits."""
    result = grasp_configuration(ROBOT)
    handle, _ = _placement(ROBOT, result.q, HANDLE_FRAME)
    target = np.array([PAPER_ROBOT.handle_distance_m, 0.0, PAPER_ROBOT.handle_height_m])
    assert np.linalg.norm(handle.translation - target) < 1e-6
    assert np.linalg.norm(pin.log3(handle.rotation)) < 1e-6
    assert result.position_residual_m < 1e-10
    assert _within_limits(ROBOT, result.arm_angles_rad)
    np.testing.assert_array_equal(result.q[:4], [0.0, 0.0, 1.0, 0.0])  # base at the origin


def test_grasp_puts_the_stone_centre_l_bh_ahead_on_the_ice():
    """In the grasp the stone centre frame is at (l_b-h, 0, 0): Table I's distance, on the ice."""
    stone, _ = _placement(ROBOT, grasp_configuration(ROBOT).q, STONE_FRAME)
    np.testing.assert_allclose(stone.translation, [0.4, 0.0, 0.0], atol=1e-9)


def test_grasp_keeps_every_arm_body_above_the_deck_or_ahead_of_the_chassis():
    """No arm body origin is inside the chassis box or below the ice in the grasp."""
    _, data = _placement(ROBOT, grasp_configuration(ROBOT).q, HANDLE_FRAME)
    for frame in ROBOT.model.frames:
        if not frame.name.startswith("j2s6s200_link"):
            continue
        x, y, z = data.oMf[ROBOT.frame_id(frame.name)].translation
        assert z > 0.0, frame.name
        inside_chassis = abs(x) < 0.28 and abs(y) < 0.135 and z < 0.245 - 1e-9
        assert not inside_chassis, (frame.name, x, y, z)


def test_arm_alone_reaches_the_same_handle_pose_relative_to_the_base():
    """IK on the arm alone (root at the arm mount) gives the composite's arm angles."""
    alone = grasp_configuration(ARM)
    composite = grasp_configuration(ROBOT)
    np.testing.assert_allclose(alone.arm_angles_rad, composite.arm_angles_rad, atol=1e-8)
    handle, _ = _placement(ARM, alone.q, HANDLE_FRAME)
    mount = pin.SE3(np.eye(3), np.array(PAPER_ROBOT.arm_mount_xyz_m))
    np.testing.assert_allclose((mount * handle).translation, [0.4, 0.0, 0.12], atol=1e-9)


@pytest.mark.parametrize(
    ("xyz", "yaw"),
    [
        ((0.45, 0.0, 0.12), 0.0),
        ((0.4, 0.15, 0.15), 0.3),
        ((0.35, -0.1, 0.10), -0.4),
        ((0.5, 0.05, 0.2), 1.0),
        ((0.3, 0.2, 0.3), 0.0),
    ],
)
def test_reachable_handle_poses_are_reached_within_limits(xyz, yaw):
    """Reachable targets near the grasp are reached to 1e-6 m and 1e-6 rad, inside the limits."""
    target = pin.SE3(pin.utils.rotate("z", yaw), np.array(xyz))
    result = solve_handle_ik(ROBOT, target)
    handle, _ = _placement(ROBOT, result.q, HANDLE_FRAME)
    assert np.linalg.norm(handle.translation - target.translation) < 1e-6
    assert np.linalg.norm(pin.log3(target.rotation.T @ handle.rotation)) < 1e-6
    assert _within_limits(ROBOT, result.arm_angles_rad)


def test_result_arm_angles_match_its_configuration():
    """IKResult.arm_angles_rad are the plain angles of IKResult.q's arm joints."""
    result = grasp_configuration(ROBOT)
    model = ROBOT.model
    for name, angle in zip(ARM_JOINTS, result.arm_angles_rad, strict=True):
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 2:
            np.testing.assert_allclose(
                result.q[joint.idx_q : joint.idx_q + 2], [np.cos(angle), np.sin(angle)], atol=1e-15
            )
        else:
            assert result.q[joint.idx_q] == angle


@pytest.mark.parametrize("xyz", [(1.5, 0.0, 0.1), (0.0, 0.0, -0.5), (0.1, 0.0, 1.6)])
def test_pose_out_of_reach_raises_ik_failed_with_the_residual(xyz):
    """A handle target beyond the arm's reach raises IKFailed carrying a positive residual."""
    target = pin.SE3(np.eye(3), np.array(xyz))
    with pytest.raises(IKFailed) as info:
        solve_handle_ik(ROBOT, target, random_restarts=2)
    error = info.value
    assert error.frame == HANDLE_FRAME
    assert error.position_residual_m > 0.05
    assert f"stays {error.position_residual_m:.6g} m" in str(error)
    assert "out of reach" in str(error)


def test_grasp_for_another_spec_follows_l_bh_and_height():
    """A spec with another l_b-h and handle height moves the grasp target accordingly."""
    spec = dataclasses.replace(PAPER_ROBOT, handle_distance_m=0.45, handle_height_m=0.15)
    robot = build_robot_model(spec, geometry=False)
    np.testing.assert_array_equal(grasp_target_in_base(robot).translation, [0.45, 0.0, 0.15])
    handle, _ = _placement(robot, grasp_configuration(robot).q, HANDLE_FRAME)
    np.testing.assert_allclose(handle.translation, [0.45, 0.0, 0.15], atol=1e-9)


def test_bad_inputs_are_refused():
    """A target that is not an SE3, a bad tolerance or a malformed seed raises InvalidParameter."""
    with pytest.raises(InvalidParameter, match="expected a pinocchio.SE3"):
        solve_handle_ik(ROBOT, np.array([0.4, 0.0, 0.12]))  # type: ignore[arg-type]
    with pytest.raises(InvalidParameter, match="tol_m"):
        solve_handle_ik(ROBOT, grasp_target_in_base(ROBOT), tol_m=0.0)
    with pytest.raises(InvalidParameter, match="6 arm angles"):
        solve_handle_ik(ROBOT, grasp_target_in_base(ROBOT), seeds=[np.zeros(5)])
