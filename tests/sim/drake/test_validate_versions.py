"""``curlbot validate`` on plan files of both format versions: a version 1 file validates as
before (the paper's ice, no spin); a version 2 file's ice is the one the free stones glide on,
in Drake and in the model."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from _drake import DRAKE_MISSING

pytest.importorskip("pydrake", reason=DRAKE_MISSING)

from planning.cli import main  # noqa: E402
from planning.commands.validate import EXIT_FAIL  # noqa: E402
from planning.plan import plan_throw  # noqa: E402
from planning.plan_file import save_plan_file  # noqa: E402
from robots.errors import InvalidParameter  # noqa: E402
from robots.trajectory import ReleaseState, Trajectory  # noqa: E402
from sim.drake.validate import analytic_finals, validate  # noqa: E402
from sim.inverse import aim_draw  # noqa: E402

V1_FILE = Path(__file__).resolve().parents[2] / "data" / "plan_v1.npz"


def test_version_1_file_validates_on_the_papers_ice(capsys):
    """The version 1 fixture passes: exit 0, the paper's ice, no spin, version 1 named."""
    code = main(["validate", str(V1_FILE), "--json", "--quiet"])
    result = json.loads(capsys.readouterr().out)
    assert code == 0 and result["verdict"] == "pass"
    assert result["ice"] == "paper"
    assert result["plan"] == {"format_version": 1, "spin": 0.0, "ice": "paper"}
    assert result["release"]["planned"]["spin"] == 0.0


def test_version_2_files_ice_and_spin_are_the_ones_validated(tmp_path, capsys):
    """A draw to (9.4, 0.1) saved for the ``wcf`` ice with a spin of 1 rad/s: Drake's stone
    glides on that ice and rests where the model on it puts it from Drake's release (within the
    verdict's 5 cm), 1.1 m short of where the paper's ice would. The model from the planned
    release starts with the file's spin and curls; the push does not turn the stone (the
    trajectory holds the hand's yaw), so Drake's release spin is about 0: the verdict fails on
    ``release_spin`` alone (its error 1 rad/s against 2 % of the file's spin), and the curl the
    missing spin costs is reported."""
    plan = plan_throw(aim_draw(9.4, 0.1, 0.0))
    meta = plan.meta()
    meta = {**meta, "ice": "wcf", "throw": {**meta["throw"], "spin": 1.0}}
    path = save_plan_file(tmp_path / "curl", plan.trajectory, meta)
    code = main(["validate", path, "--json", "--quiet"])
    result = json.loads(capsys.readouterr().out)
    assert code == EXIT_FAIL and result["verdict"] == "fail"
    assert [r["name"] for r in result["reasons"]] == ["release_spin"]
    assert result["reasons"][0]["bound"] == pytest.approx(0.02)
    assert result["ice"] == "wcf" and result["plan"] == {
        "format_version": 2,
        "spin": 1.0,
        "ice": "wcf",
    }
    drake = np.array(result["final_drake"][0])
    assert result["in_play_drake"] == [True]
    rel = result["release"]["drake"]
    velocity = rel["speed"] * np.array([np.cos(rel["heading"]), np.sin(rel["heading"])])
    paper = analytic_finals((rel["x"], rel["y"]), velocity, np.zeros((0, 2))).final_xy[0]
    assert np.hypot(*(drake - paper)) > 1.0
    assert result["max_final_error_m"] < 0.05
    assert result["release"]["planned"]["spin"] == 1.0
    assert abs(rel["spin"]) < 0.05
    assert result["release"]["spin_error_rad_s"] == pytest.approx(rel["spin"] - 1.0)
    curl = np.array(result["final_planned"][0]) - np.array(result["final_analytic"][0])
    assert curl[1] > 0.1  # a positive spin curls to +y


def test_validate_refuses_an_unknown_ice_or_a_spin_out_of_range():
    """An unknown ice name or a spin beyond 10 rad/s is an InvalidParameter naming it, before
    Drake runs."""
    trajectory = Trajectory(
        t=np.array([0.0, 1.0]),
        base_pose=np.zeros((2, 3)),
        arm_q=np.zeros((2, 6)),
        stone_xy=np.zeros((2, 2)),
        release_time_s=1.0,
        release=ReleaseState(3.3, 0.0, 1.0, 0.0),
    )
    with pytest.raises(InvalidParameter, match="ice"):
        validate(trajectory, ice="glass")
    with pytest.raises(InvalidParameter, match=r"\|spin\| <= 10 rad/s"):
        validate(trajectory, spin=10.5)
