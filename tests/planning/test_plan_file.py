"""Tests of planning.plan_file: the .npz plan-file format (docs/design.md, section 8)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from planning.plan_file import FORMAT_VERSION, load_plan_file, save_plan_file
from robots.errors import PlanFileError
from robots.trajectory import ReleaseState, Trajectory


def _trajectory(velocities: bool = True) -> Trajectory:
    rng = np.random.default_rng(3)
    n = 12
    t = np.cumsum(rng.uniform(0.05, 0.2, n))
    return Trajectory(
        t=t,
        base_pose=rng.normal(size=(n, 3)) * 0.1,
        arm_q=rng.normal(size=(n, 6)),
        stone_xy=rng.normal(size=(7, 2)),
        release_time_s=t[6],
        release=ReleaseState(3.3, 0.05, 1.1, 0.02),
        base_velocity=rng.normal(size=(n, 3)) if velocities else None,
        arm_dq=rng.normal(size=(n, 6)) if velocities else None,
    )


META = {"throw": {"x0": 3.3, "y0": 0.05, "speed": 1.1, "heading": 0.02}, "knots": 50}


@pytest.mark.parametrize("velocities", [True, False])
def test_saved_plan_loads_back_identical(tmp_path, velocities):
    """Every array and the release state load back bit-identical, and meta equal plus version."""
    traj = _trajectory(velocities)
    path = save_plan_file(tmp_path / "plan", traj, META)
    assert path.endswith(".npz")
    loaded = load_plan_file(path)
    for name in ("t", "base_pose", "arm_q", "stone_xy", "base_velocity", "arm_dq"):
        a, b = getattr(traj, name), getattr(loaded.trajectory, name)
        assert (a is None and b is None) or np.array_equal(a, b)
    assert loaded.trajectory.release_time_s == traj.release_time_s
    assert loaded.trajectory.release == traj.release
    assert loaded.meta == {**META, "format": "curlbot-plan", "format_version": FORMAT_VERSION}


def test_corrupt_file_raises(tmp_path):
    """Truncated or non-zip bytes raise PlanFileError saying the file is not readable."""
    path = save_plan_file(tmp_path / "plan.npz", _trajectory(), META)
    data = open(path, "rb").read()
    bad = tmp_path / "bad.npz"
    bad.write_bytes(data[: len(data) // 2])
    with pytest.raises(PlanFileError, match="not a readable plan file"):
        load_plan_file(bad)
    bad.write_bytes(b"hello")
    with pytest.raises(PlanFileError, match="not a readable plan file"):
        load_plan_file(bad)
    with pytest.raises(PlanFileError, match="no plan file"):
        load_plan_file(tmp_path / "missing.npz")


def _rewrite(tmp_path, **changes):
    path = save_plan_file(tmp_path / "plan.npz", _trajectory(), META)
    with np.load(path, allow_pickle=False) as f:
        arrays = {k: f[k] for k in f.files}
    arrays.update(changes)
    arrays = {k: v for k, v in arrays.items() if v is not None}
    out = tmp_path / "edited.npz"
    np.savez(out, **arrays)
    return out


@pytest.mark.parametrize("version", [0, 3, 99])
def test_other_version_raises(tmp_path, version):
    """A file declaring a format version other than 1 and 2 is refused, naming the versions."""
    meta = json.dumps({"format": "curlbot-plan", "format_version": version})
    match = f"version {version}; this curlbot reads versions 1 and 2"
    with pytest.raises(PlanFileError, match=match):
        load_plan_file(_rewrite(tmp_path, meta=np.array(meta)))


@pytest.mark.parametrize(
    "changes, message",
    [
        (dict(arm_q=None), "lacks the key"),
        (dict(arm_q=np.zeros((12, 5))), r"\(N, 6\)"),
        (dict(base_pose=np.zeros((11, 3))), "invalid trajectory"),
        (dict(release_time=np.zeros(2)), "'release_time' must be float of shape"),
        (dict(meta=np.array("{not json")), "not valid JSON"),
        (dict(meta=np.array(json.dumps({"format_version": 1}))), "does not describe"),
        (dict(t=np.array(["a"] * 12)), "invalid trajectory"),
    ],
)
def test_malformed_content_raises(tmp_path, changes, message):
    """Missing keys, wrong shapes and bad meta each raise PlanFileError with the reason."""
    with pytest.raises(PlanFileError, match=message):
        load_plan_file(_rewrite(tmp_path, **changes))


def test_object_arrays_are_not_unpickled(tmp_path):
    """A file holding a pickled object array is refused (allow_pickle=False)."""
    out = _rewrite(tmp_path, stone_xy=np.array([{"x": 1}], dtype=object))
    with pytest.raises(PlanFileError, match="not a readable plan file"):
        load_plan_file(out)


# --- checking a loaded plan ---------------------------------------------------------------------

_RATIOS = (
    "traction_ratio",
    "wheel_speed_ratio",
    "joint_position_ratio",
    "joint_velocity_ratio",
    "joint_torque_ratio",
    "total_traction_ratio",
)
_SAMPLES = 300


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    """A planned throw, its own dense check and the path of its saved plan file."""
    from planning.plan import plan_throw
    from sim.throw import Throw

    plan = plan_throw(Throw(3.3, 0.05, 1.2, 0.01))
    path = plan.save(tmp_path_factory.mktemp("planned") / "plan.npz")
    return plan, plan.check(samples_per_segment=_SAMPLES), path


def _edited(planned, tmp_path, edit):
    """The planned file with its arrays (a dict, meta as its JSON object) changed by ``edit``."""
    with np.load(planned[2], allow_pickle=False) as f:
        arrays = {k: f[k] for k in f.files}
    meta = json.loads(str(arrays["meta"]))
    edit(arrays, meta)
    arrays["meta"] = np.array(json.dumps(meta))
    out = tmp_path / "edited.npz"
    np.savez(out, **{k: v for k, v in arrays.items() if v is not None})
    return load_plan_file(out)


def test_loaded_plan_checks_as_the_plan_that_was_saved(planned):
    """A saved-then-loaded plan's check equals the plan's own, field by field.

    Tolerance: the file holds positions and velocities but no accelerations, so the check takes
    each interval's acceleration of the push and the braking from the velocities at its ends,
    (v_(k+1) - v_k) / h. That is their constant acceleration but for round-off (and the
    optimiser's residual in its continuity constraints), which moves the ratios by about 1e-14
    here; the retraction is rebuilt from the robot model and evaluates bit for bit. 1e-9 (ratios
    relative, the errors and margins in m, m/s and rad absolute: they are near 0) leaves room
    for another platform's round-off, and any change of the motion that matters moves them by
    orders of magnitude more.
    """
    plan, own, path = planned
    loaded = load_plan_file(path).check(samples_per_segment=_SAMPLES)
    for name in own._fields:
        expected, got = getattr(own, name), getattr(loaded, name)
        if name in _RATIOS:
            assert got == pytest.approx(expected, rel=1e-9, abs=0.0), name
        else:
            assert got == pytest.approx(expected, rel=0.0, abs=1e-9), name
    assert loaded.max_ratio <= 1.0


def test_loaded_plan_moved_off_the_sheet_fails_its_check(planned, tmp_path):
    """Every sample moved sideways past the side line's margin: the check reports the footprint
    off the sheet and the release that far from the throw's point; the ratios do not change."""
    _, own, _ = planned
    shift = own.footprint_margin_m + 0.05

    def edit(arrays, meta):
        arrays["base_pose"][:, 1] += shift
        arrays["stone_xy"][:, 1] += shift

    check = _edited(planned, tmp_path, edit).check(samples_per_segment=_SAMPLES)
    assert check.footprint_margin_m == pytest.approx(-0.05, abs=1e-9)
    assert check.release_position_error_m == pytest.approx(shift, abs=1e-9)
    for name in _RATIOS:
        assert getattr(check, name) == pytest.approx(getattr(own, name), rel=1e-9), name


def test_loaded_plan_with_an_arm_too_fast_fails_its_check(planned, tmp_path):
    """The first arm joint swung to and fro during the push at twice its speed limit (rates and
    positions edited together, so the samples stay a constant-acceleration motion that ends
    where the push did): the check reports a joint-speed ratio of 2, and more torque."""
    plan, own, _ = planned
    limit = plan._planner.robot.arm_velocity_limit[0]
    release = plan.trajectory.stone_xy.shape[0] - 1

    def edit(arrays, meta):
        t = arrays["t"][: release + 1]
        rate = 2.0 * limit * np.sin(2.0 * np.pi * (t - t[0]) / (t[-1] - t[0]))
        rate[-1] = 0.0
        angle = np.r_[0.0, np.cumsum(0.5 * np.diff(t) * (rate[:-1] + rate[1:]))]
        assert abs(angle[-1]) < 1e-12  # back where the push ends
        angle[-1] = 0.0
        arrays["arm_dq"][: release + 1, 0] += rate
        arrays["arm_q"][: release + 1, 0] += angle

    check = _edited(planned, tmp_path, edit).check(samples_per_segment=_SAMPLES)
    # the speed is linear between the samples, which the dense check falls between
    assert 1.95 < check.joint_velocity_ratio <= 2.0 + 1e-9
    assert check.max_ratio == check.joint_velocity_ratio
    assert check.joint_torque_ratio > own.joint_torque_ratio


def _no_velocities(arrays, meta):
    arrays["base_velocity"] = arrays["arm_dq"] = None


def _bump_push_position(arrays, meta):
    arrays["base_pose"][10, 1] += 1e-3


def _bump_retraction(arrays, meta):
    arrays["arm_q"][-5, 2] += 1e-3


def _no_robot(arrays, meta):
    del meta["robot"]


def _bad_stone(arrays, meta):
    meta["stone"]["mass_kg"] = -1.0


def _no_segments(arrays, meta):
    meta["segments"] = meta["segments"][:2]


def _segments_off_the_samples(arrays, meta):
    meta["segments"][0][2] += 1e-3
    meta["segments"][1][1] += 1e-3


@pytest.mark.parametrize(
    "edit, message",
    [
        (_no_velocities, "holds no velocities"),
        (_bump_push_position, "push samples are no motion with constant accelerations"),
        (_bump_retraction, "retraction samples are not the robot's retraction"),
        (_no_robot, "no 'robot' object"),
        (_bad_stone, "'stone' is not a valid Stone"),
        (_no_segments, "'segments' are not"),
        (_segments_off_the_samples, "not one of its sample times"),
    ],
)
def test_check_refuses_a_file_it_cannot_rebuild(planned, tmp_path, edit, message):
    """What the check needs but the file lacks, or samples that are not the motion rebuilt from
    them, raise PlanFileError saying which."""
    plan = _edited(planned, tmp_path, edit)
    with pytest.raises(PlanFileError, match=message):
        plan.check(samples_per_segment=_SAMPLES)


def test_check_of_a_file_without_planning_meta_raises(tmp_path):
    """A trajectory saved with other meta than a planner's cannot be checked: PlanFileError."""
    loaded = load_plan_file(save_plan_file(tmp_path / "plan.npz", _trajectory(), META))
    with pytest.raises(PlanFileError, match="no 'robot' object"):
        loaded.check()
