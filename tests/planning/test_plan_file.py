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


def test_other_version_raises(tmp_path):
    """A file declaring format version 2 is refused, naming both versions."""
    meta = json.dumps({"format": "curlbot-plan", "format_version": 2})
    with pytest.raises(PlanFileError, match="version 2; this curlbot reads version 1"):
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
