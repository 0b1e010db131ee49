"""Plan-file format versions: version 1 files still load, version 2 (spin, ice, approach) is
written and round-trips (docs/design.md, section 8).

``tests/data/plan_v1.npz`` was written by the version 1 writer (tests/data/README.md).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from planning._file_check import planned_wheel_loads
from planning.plan_file import (
    DEFAULT_ICE,
    FORMAT_VERSION,
    PlanApproach,
    load_plan_file,
    save_plan_file,
)
from robots.errors import PlanFileError
from sim.throw import Throw

V1_FILE = Path(__file__).resolve().parents[1] / "data" / "plan_v1.npz"
V1_THROW = Throw(3.3, 0.05, 1.2, 0.01)
"""The throw the version 1 file was planned for."""
_SAMPLES = 300
_RATIOS = (
    "traction_ratio",
    "wheel_speed_ratio",
    "joint_position_ratio",
    "joint_velocity_ratio",
    "joint_torque_ratio",
    "total_traction_ratio",
)
_ARRAYS = ("t", "base_pose", "arm_q", "stone_xy", "base_velocity", "arm_dq")


def _assert_checks_equal(got, expected) -> None:
    """Ratios relative, errors and margins absolute, both to 1e-9 (as in test_plan_file.py)."""
    for name in expected._fields:
        if name in _RATIOS:
            assert getattr(got, name) == pytest.approx(getattr(expected, name), rel=1e-9), name
        else:
            assert getattr(got, name) == pytest.approx(getattr(expected, name), abs=1e-9), name


@pytest.fixture(scope="module")
def replanned():
    """The version 1 file's throw planned again, cold (as the file's writer planned it)."""
    from planning.plan import ThrowPlanner

    plan = ThrowPlanner(memory=0).plan(V1_THROW)
    return plan, plan.check(samples_per_segment=_SAMPLES)


@pytest.fixture(scope="module")
def approach():
    """The arm's approach to the grasp that ``curlbot plan`` retimes."""
    from planning.approach import approach_segment

    return approach_segment()


def test_version_1_file_loads_with_no_spin_on_the_papers_ice():
    """The version 1 fixture loads: spin 0, ice "paper", no approach, its meta untouched."""
    plan = load_plan_file(V1_FILE)
    assert plan.format_version == 1 == plan.meta["format_version"]
    assert plan.spin_rad_s == 0.0 and plan.ice == DEFAULT_ICE == "paper"
    assert plan.approach is None
    assert plan.meta["throw"] == {**V1_THROW.as_dict()}


def test_version_1_file_is_the_replanned_throw_and_checks_equal(replanned):
    """The version 1 fixture holds the throw planned today (arrays within 1e-9; on the machine
    that wrote it they are bit for bit equal) and checks equal to the re-planned plan's own."""
    plan, own = replanned
    loaded = load_plan_file(V1_FILE)
    for key in _ARRAYS:
        a, b = getattr(plan.trajectory, key), getattr(loaded.trajectory, key)
        assert a.shape == b.shape, key
        np.testing.assert_allclose(b, a, rtol=0.0, atol=1e-9, err_msg=key)
    assert loaded.trajectory.release_time_s == pytest.approx(plan.release_time_s, abs=1e-9)
    _assert_checks_equal(loaded.check(samples_per_segment=_SAMPLES), own)


def test_version_1_file_saved_again_is_version_2(tmp_path):
    """A loaded version 1 plan saved again is a version 2 file with the same arrays, spin 0 and
    the paper's ice."""
    old = load_plan_file(V1_FILE)
    new = load_plan_file(old.save(tmp_path / "again"))
    assert new.format_version == FORMAT_VERSION == 2
    assert new.spin_rad_s == 0.0 and new.ice == "paper" and new.approach is None
    for key in _ARRAYS:
        assert np.array_equal(getattr(old.trajectory, key), getattr(new.trajectory, key)), key
    assert {k: v for k, v in new.meta.items() if k != "format_version"} == {
        k: v for k, v in old.meta.items() if k != "format_version"
    }


def test_planned_file_is_version_2(replanned, tmp_path):
    """ThrowPlan.save writes version 2: spin and ice from the plan (its throw's spin, the paper's
    ice), and no approach (the plan does not hold one)."""
    plan, _ = replanned
    loaded = load_plan_file(plan.save(tmp_path / "plan"))
    assert loaded.format_version == 2
    assert loaded.spin_rad_s == plan.throw.spin == 0.0 and loaded.ice == "paper"
    assert loaded.approach is None


def test_approach_round_trips_and_checks(replanned, approach, tmp_path):
    """A plan saved with its approach loads it back bit for bit (times ending at the push's
    start); the approach rebuilt from the file is the retimed one; the check verifies it and
    equals the plan's own; saving the loaded plan again gives the same members."""
    plan, own = replanned
    path = save_plan_file(tmp_path / "plan", plan.trajectory, plan.meta(), approach=approach)
    loaded = load_plan_file(path)
    a = loaded.approach
    assert a is not None
    assert a.t[-1] == plan.trajectory.t[0] == 0.0
    assert np.array_equal(a.t, approach.t - approach.duration_s)
    assert np.array_equal(a.arm_q, approach.q) and np.array_equal(a.arm_dq, approach.dq)
    assert a.duration_s == pytest.approx(approach.duration_s, abs=1e-12)
    rebuilt = loaded.approach_segment()
    assert rebuilt.duration_s == approach.duration_s
    assert np.array_equal(rebuilt.q, approach.q)
    _assert_checks_equal(loaded.check(samples_per_segment=_SAMPLES), own)
    again = load_plan_file(loaded.save(tmp_path / "again"))
    for key, got in zip(("t", "arm_q", "arm_dq"), again.approach, strict=True):
        assert np.array_equal(got, getattr(a, key)), key
    series = plan.series(samples_per_segment=20, approach=rebuilt)
    assert series.names[0] == "approach" and series.t[0] == pytest.approx(a.t[0])


def test_saved_approach_samples_are_what_the_segment_gave(replanned, approach, tmp_path):
    """An approach given as samples (PlanApproach) is stored as given."""
    plan, _ = replanned
    samples = PlanApproach.from_segment(approach, float(plan.trajectory.t[0]))
    path = save_plan_file(tmp_path / "plan", plan.trajectory, plan.meta(), approach=samples)
    loaded = load_plan_file(path).approach
    assert loaded is not None
    for got, want in zip(loaded, samples, strict=True):
        assert np.array_equal(got, want)


def _with_approach(plan, approach, tmp_path, edit) -> Path:
    samples = PlanApproach.from_segment(approach, float(plan.trajectory.t[0]))
    samples = edit(samples)
    return Path(save_plan_file(tmp_path / "edited", plan.trajectory, plan.meta(), approach=samples))


@pytest.mark.parametrize(
    "edit, message",
    [
        (
            lambda a: a._replace(arm_q=a.arm_q + np.r_[0.0, 0.0, 1e-3, 0.0, 0.0, 0.0]),
            "approach samples are not the robot's approach",
        ),
        (
            lambda a: a._replace(arm_dq=2.0 * a.arm_dq),
            "approach samples are not the robot's approach",
        ),
        (
            lambda a: a._replace(arm_q=np.vstack([np.full((1, 6), 50.0), a.arm_q[1:]])),
            "approach cannot be rebuilt from its first sample",
        ),
    ],
)
def test_check_refuses_an_approach_that_is_not_the_robots(
    replanned, approach, tmp_path, edit, message
):
    """An approach whose samples are not the robot's approach from their home (or whose home is
    out of the joint limits) is refused by the check and by approach_segment()."""
    plan, _ = replanned
    loaded = load_plan_file(_with_approach(plan, approach, tmp_path, edit))
    with pytest.raises(PlanFileError, match=message):
        loaded.check(samples_per_segment=_SAMPLES)
    with pytest.raises(PlanFileError, match=message):
        loaded.approach_segment()


def test_approach_segment_of_a_file_without_one_says_so():
    """A version 1 file has no approach to rebuild."""
    with pytest.raises(PlanFileError, match="holds no approach"):
        load_plan_file(V1_FILE).approach_segment()


# --- spin and ice -------------------------------------------------------------------------------


def _meta_with(plan, **throw) -> dict:
    meta = plan.meta()
    meta["throw"] = {**meta["throw"], **throw}
    return meta


@pytest.mark.parametrize("spin", [1.5, -0.537, 10.0, -10.0])
def test_spin_from_the_throw_round_trips(replanned, tmp_path, spin):
    """The spin comes from meta's throw unless given; it loads back exactly."""
    plan, _ = replanned
    path = save_plan_file(tmp_path / "plan", plan.trajectory, _meta_with(plan, spin=spin))
    loaded = load_plan_file(path)
    assert loaded.spin_rad_s == spin and loaded.meta["throw"]["spin"] == spin
    path = save_plan_file(tmp_path / "given", plan.trajectory, {"knots": 3}, spin=spin)
    assert load_plan_file(path).spin_rad_s == spin


@pytest.mark.parametrize("ice", ["paper", "fcv1", "wcf", "paper_curl"])
def test_every_ice_round_trips(replanned, tmp_path, ice):
    """Each registered ice's name is stored and read back; meta's ice is the default."""
    plan, _ = replanned
    loaded = load_plan_file(save_plan_file(tmp_path / "p", plan.trajectory, {}, ice=ice))
    assert loaded.ice == ice
    loaded = load_plan_file(save_plan_file(tmp_path / "m", plan.trajectory, {"ice": ice}))
    assert loaded.ice == ice


@pytest.mark.parametrize(
    "kwargs, meta, message",
    [
        (dict(spin=float("nan")), {}, "spin must be finite"),
        (dict(spin=10.5), {}, r"spin 10.5 rad/s is outside \[-10, 10\] rad/s"),
        (dict(spin="1"), {}, "spin must be a real number"),
        (dict(spin=True), {}, "spin must be a real number"),
        (dict(), {"throw": {"spin": -11.0}}, r"spin -11 rad/s is outside \[-10, 10\]"),
        (dict(spin=1.0), {"throw": {"spin": 0.5}}, "not the spin 0.5 of its meta's throw"),
        (dict(ice="glass"), {}, "the ice 'glass' is none of the known ices"),
        (dict(ice=3), {}, "ice must be an ice's name"),
        (dict(ice="wcf"), {"ice": "fcv1"}, "its ice 'wcf' is not its meta's ice"),
        (dict(ice="x" * 65), {}, "'ice' has 65 characters; at most 64"),
    ],
)
def test_save_refuses_a_bad_spin_or_ice(replanned, tmp_path, kwargs, meta, message):
    """A spin out of range, not a number or contradicting meta, and an unknown ice, are refused
    before anything is written."""
    plan, _ = replanned
    with pytest.raises(PlanFileError, match=message):
        save_plan_file(tmp_path / "plan", plan.trajectory, meta, **kwargs)
    assert list(tmp_path.iterdir()) == []


def test_version_2_meta_on_a_version_1_file_is_refused(tmp_path):
    """A version 1 file relabelled as version 2 lacks the spin and the ice."""
    with np.load(V1_FILE, allow_pickle=False) as f:
        arrays = {k: f[k] for k in f.files}
    meta = json.loads(str(arrays["meta"]))
    arrays["meta"] = np.array(json.dumps({**meta, "format_version": 2}))
    np.savez(tmp_path / "relabelled.npz", **arrays)
    with pytest.raises(PlanFileError, match="lacks the key.s. spin, ice of format version 2"):
        load_plan_file(tmp_path / "relabelled.npz")


# --- the planned wheel loads --------------------------------------------------------------------


def test_planned_wheel_loads_are_the_dense_checks():
    """planned_wheel_loads gives, at the push's times, loads that carry the robot's weight and
    are the loads of the dense check: with them, the dense check's traction ratios times mu N_i
    sum to its total of the wheel-force norms."""
    from planning._file_check import plan_file_segments
    from planning._segments import sample_part
    from planning.optimize import PlanningRobot
    from robots.params import RobotSpec
    from sim.params import GRAVITY, Stone

    plan = load_plan_file(V1_FILE)
    loads = planned_wheel_loads(plan)
    robot = PlanningRobot(RobotSpec(**plan.meta["robot"]), Stone(**plan.meta["stone"]))
    push = plan_file_segments(plan, robot)[0]
    ts = np.linspace(push.t0, push.t1, 200)
    n = loads(ts)
    assert n.shape == (200, 4) and np.all(n > 0.0)
    np.testing.assert_allclose(n.sum(axis=1), robot.mass_kg * GRAVITY, rtol=1e-9)
    s = sample_part(robot, push, V1_THROW, ts)
    norms = (s.wheel_traction_ratio * robot.friction_coefficient * n).sum(axis=1)
    np.testing.assert_allclose(norms, s.traction_force_n, rtol=1e-9)
    np.testing.assert_array_equal(loads(np.array([-1.0, 1e3])), loads(np.array([push.t0, push.t1])))
