"""Tests of robots.params: the platform parameters of Table I and the held-stone payload."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from robots.errors import InvalidParameter
from robots.params import PAPER_ROBOT, WHEEL_NAMES, RobotSpec, StonePayload


def _spec(**changes) -> RobotSpec:
    return dataclasses.replace(PAPER_ROBOT, **changes)


def test_paper_robot_has_the_values_of_table_1():
    """PAPER_ROBOT carries Table I's platform values and rolling resistance 0 by default."""
    assert PAPER_ROBOT.wheelbase_m == 0.45
    assert PAPER_ROBOT.track_width_m == 0.43
    assert PAPER_ROBOT.max_wheel_speed_m_s == 2.7
    assert PAPER_ROBOT.traction_limit_n == 50.0
    assert PAPER_ROBOT.handle_distance_m == 0.4
    assert PAPER_ROBOT.rolling_resistance_n == 0.0


def test_robot_spec_is_frozen():
    """A RobotSpec cannot be changed after construction."""
    with pytest.raises(dataclasses.FrozenInstanceError):
        PAPER_ROBOT.wheelbase_m = 1.0  # type: ignore[misc]


@pytest.mark.parametrize(
    ("field", "value", "bound"),
    [
        ("wheelbase_m", 0.0, "> 0"),
        ("track_width_m", -0.43, "> 0"),
        ("max_wheel_speed_m_s", float("nan"), "a finite real number"),
        ("traction_limit_n", float("inf"), "a finite real number"),
        ("handle_distance_m", "far", "a finite real number"),
        ("handle_height_m", 0.0, "> 0"),
        ("rolling_resistance_n", -1.0, ">= 0"),
        ("rolling_resistance_n", 50.0, "< traction_limit_n = 50"),
        ("arm_mount_yaw_rad", None, "a finite real number"),
    ],
)
def test_bad_scalar_raises_invalid_parameter(field, value, bound):
    """A value outside its range raises InvalidParameter naming the field and the bound."""
    with pytest.raises(InvalidParameter) as info:
        _spec(**{field: value})
    assert info.value.name == field
    assert info.value.bound == bound
    assert f"expected {bound}" in str(info.value)


@pytest.mark.parametrize(
    ("mount", "name", "bound"),
    [
        ((0.3, 0.0, 0.245), "arm_mount_xyz_m[0]", "|x| <= wheelbase_m / 2 = 0.225"),
        ((0.0, -0.3, 0.245), "arm_mount_xyz_m[1]", "|y| <= track_width_m / 2 = 0.215"),
        ((0.0, 0.0, -0.1), "arm_mount_xyz_m[2]", "> 0 (above the ice)"),
        ((0.0, 0.0), "arm_mount_xyz_m", "a sequence of 3 finite numbers"),
        ("up", "arm_mount_xyz_m", "a sequence of 3 finite numbers"),
        ((0.0, float("nan"), 0.2), "arm_mount_xyz_m[1]", "a finite real number"),
    ],
)
def test_bad_arm_mount_raises_invalid_parameter(mount, name, bound):
    """An arm mount off the platform, below the ice or not a 3-vector raises InvalidParameter."""
    with pytest.raises(InvalidParameter) as info:
        _spec(arm_mount_xyz_m=mount)
    assert info.value.name == name
    assert info.value.bound == bound


def test_values_are_stored_as_floats():
    """Integers and numpy scalars given to RobotSpec are stored as plain floats and tuples."""
    spec = _spec(traction_limit_n=np.int64(60), arm_mount_xyz_m=np.array([0, 0, 1]))
    assert type(spec.traction_limit_n) is float and spec.traction_limit_n == 60.0
    assert spec.arm_mount_xyz_m == (0.0, 0.0, 1.0)
    assert all(type(x) is float for x in spec.arm_mount_xyz_m)


def test_wheel_contact_points_sit_at_half_tracks_on_the_ice():
    """Contacts are (±l/2, ±w/2, 0) in WHEEL_NAMES order (front/rear = ±x, left/right = ±y)."""
    spec = _spec(wheelbase_m=0.6, track_width_m=0.5)
    points = spec.wheel_contact_points_in_base
    assert points.shape == (4, 3)
    for name, point in zip(WHEEL_NAMES, points, strict=True):
        sx = 1.0 if name.startswith("front") else -1.0
        sy = 1.0 if name.endswith("left") else -1.0
        np.testing.assert_array_equal(point, [sx * 0.3, sy * 0.25, 0.0])


def test_handle_and_stone_positions_follow_l_bh():
    """The handle is l_b-h ahead at handle height; the stone centre is below it on the ice."""
    spec = _spec(handle_distance_m=0.5, handle_height_m=0.1)
    np.testing.assert_array_equal(spec.handle_position_in_base, [0.5, 0.0, 0.1])
    np.testing.assert_array_equal(spec.stone_center_in_base, [0.5, 0.0, 0.0])


@pytest.mark.parametrize("field", ["mass_kg", "radius_m", "height_m"])
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan")])
def test_bad_payload_raises_invalid_parameter(field, value):
    """A stone payload with a non-positive or non-finite size or mass raises InvalidParameter."""
    args = {"mass_kg": 4.0, "radius_m": 0.1, "height_m": 0.08, field: value}
    with pytest.raises(InvalidParameter) as info:
        StonePayload(**args)
    assert info.value.name == field


def test_payload_inertia_is_the_solid_cylinders():
    """The payload inertia is diag(m(3r²+h²)/12, same, m r²/2), independent of the handle."""
    stone = StonePayload(mass_kg=4.0, radius_m=0.1, height_m=0.08)
    expected = np.diag([4.0 * (0.03 + 0.0064) / 12.0] * 2 + [0.5 * 4.0 * 0.01])
    np.testing.assert_allclose(stone.rotational_inertia_kg_m2, expected, rtol=1e-15)
