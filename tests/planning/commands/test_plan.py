"""Tests of ``curlbot plan`` (docs/design.md, section 8): the JSON fields, the files ``--out``
writes, the limits and release of the plan it prints, and the one-line error of an infeasible
throw."""

from __future__ import annotations

import base64
import contextlib
import io
import json
import math
import re

import numpy as np
import pytest

from planning.cli import main
from planning.plan_file import load_plan_file
from sim.model import glide_end
from sim.params import PAPER_STONE

RATIO_TOL = 1e-6
"""Largest accepted excess of a dense-checked ratio over 1 (the planner's own tolerance)."""
STATE_KEYS = {"x", "y", "heading", "speed"}


def _run(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    out = tmp_path_factory.mktemp("plan") / "draw"
    code, stdout, stderr = _run("plan", "--target", "9.4", "0", "--out", str(out), "--json")
    return code, stdout, stderr, out


@pytest.fixture(scope="module")
def result(planned):
    return json.loads(planned[1])


def test_json_is_one_object_with_the_contract_fields(planned, result):
    """Exit 0; stdout is exactly one JSON line holding throw, start_state, throw_state (each with
    x, y, heading, speed), solver (success, iterations, solve_time_s), release_time_s,
    max_traction_ratio, max_wheel_speed_m_s, plan_file, the check and the approach."""
    code, stdout, stderr, _ = planned
    assert code == 0, stderr
    assert stdout.count("\n") == 1 and stdout.endswith("\n")
    assert set(result) >= {
        "throw",
        "start_state",
        "throw_state",
        "solver",
        "release_time_s",
        "max_traction_ratio",
        "max_wheel_speed_m_s",
        "plan_file",
        "check",
        "approach",
        "html",
        "plot",
    }
    for key in ("throw", "start_state", "throw_state", "release"):
        assert set(result[key]) >= STATE_KEYS, key
    assert set(result["solver"]) >= {"success", "iterations", "solve_time_s"}
    assert result["solver"]["success"] is True
    assert set(result["check"]) >= {
        "traction_ratio",
        "wheel_speed_ratio",
        "joint_position_ratio",
        "joint_velocity_ratio",
        "joint_torque_ratio",
        "release_position_error_m",
        "release_speed_error_m_s",
        "release_heading_error_rad",
    }
    assert "[plan]" in stderr  # progress goes to stderr, not stdout


def test_plan_is_within_limits_and_releases_as_requested(result):
    """The dense check keeps traction (and every other ratio) <= 1 + 1e-6; the release speed
    matches the aimed U0 to 1e-4 m/s and the heading to 1e-4 rad; the wheels stay under 2.7 m/s;
    and the analytic glide from the planned release stops on the target to 1 mm."""
    c = result["check"]
    assert result["max_traction_ratio"] <= 1.0 + RATIO_TOL
    assert c["max_ratio"] <= 1.0 + RATIO_TOL
    assert abs(result["release"]["speed"] - result["throw"]["speed"]) <= 1e-4
    assert c["release_speed_error_m_s"] <= 1e-4
    assert c["release_heading_error_rad"] <= 1e-4
    assert result["max_wheel_speed_m_s"] <= 2.7 * (1.0 + RATIO_TOL)
    r = result["release"]
    x, y = glide_end(r["x"], r["y"], r["speed"], r["heading"])
    assert math.hypot(x - 9.4, y - 0.0) <= 1e-3
    assert result["start_state"]["speed"] == 0.0
    assert result["throw_state"]["speed"] == pytest.approx(result["throw"]["speed"], abs=1e-12)


def test_plan_file_loads_back(result):
    """The plan file named in the JSON loads with load_plan_file; its release time and release
    state are the printed ones and its meta records the throw."""
    plan = load_plan_file(result["plan_file"])
    traj = plan.trajectory
    assert traj.release_time_s == pytest.approx(result["release_time_s"], abs=1e-12)
    assert traj.release.speed_m_s == pytest.approx(result["release"]["speed"], abs=1e-12)
    assert plan.meta["throw"] == {
        k: result["throw"][k] for k in ("x0", "y0", "speed", "heading", "spin")
    }
    assert traj.t[-1] == pytest.approx(result["segments"][-1]["end_s"], abs=1e-9)


def test_approach_is_reported_within_limits(result):
    """The approach before the push is reported with a positive duration ending at t = 0 and
    every ratio (position, velocity, acceleration, torque, traction) <= 1 + 1e-6."""
    a = result["approach"]
    assert a["duration_s"] > 0.0 and a["start_s"] == pytest.approx(-a["duration_s"])
    assert max(a["ratios"].values()) <= 1.0 + RATIO_TOL
    assert a["max_traction_ratio"] <= 1.0 + RATIO_TOL


def test_out_writes_the_plot(planned, result):
    """``--out`` writes DIR/plan.png, a PNG of at least 800 x 800 pixels."""
    out = planned[3]
    assert result["plot"] == str(out / "plan.png")
    data = (out / "plan.png").read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    assert width >= 800 and height >= 800


def _commands(html: str) -> list[dict]:
    import umsgpack

    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([^"]+)"\)', html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def test_out_writes_an_animation_whose_stone_glides_to_the_target(planned, result):
    """``--out`` writes DIR/plan.html, standalone (no http/https script sources), with one
    meshcat animation at 30 fps over approach, push, braking and retraction and the glide: the
    stone's track starts on the start line (x = 0.6 m) and ends at rest on the target (9.4, 0)
    to 1e-6 m, and it moves with the hand until the release."""
    out = planned[3]
    assert result["html"] == str(out / "plan.html")
    html = (out / "plan.html").read_text(encoding="utf-8")
    assert not re.search(r"<script[^>]+src=\"https?:", html)
    (anim,) = [c for c in _commands(html) if c["type"] == "set_animation"]
    tracks = {a["path"]: a["clip"] for a in anim["animations"]}
    stone = tracks["/meshcat/curlbot/visuals/held_stone"]
    assert stone["fps"] == 30.0
    (position,) = [t for t in stone["tracks"] if t["name"] == ".position"]
    xy = np.array([k["value"][:2] for k in position["keys"]])
    assert np.allclose(xy[0], [0.6, 0.0], atol=1e-6)
    assert np.allclose(xy[-1], [9.4, 0.0], atol=1e-6)
    duration = -result["approach"]["start_s"] + result["release_time_s"]
    duration += result["throw"]["speed"] / PAPER_STONE.deceleration_m_s2  # glide to rest
    assert len(position["keys"]) == result["html_frames"] == math.ceil(30 * duration - 1e-9) + 1
    assert np.all(np.diff(xy[:, 0]) >= -1e-9)  # the stone never moves backwards


def test_infeasible_throw_prints_one_error_line_naming_the_bound():
    """U0 = 3.0 m/s exceeds the wheel-speed limit: exit status 2, nothing on stdout, exactly one
    ``error:`` line on stderr naming wheel_speed with both numbers, and no traceback."""
    code, stdout, stderr = _run("plan", "--y0", "0", "--speed", "3.0", "--heading", "0", "--json")
    assert code == 2 and stdout == ""
    errors = [line for line in stderr.splitlines() if line.startswith("error:")]
    assert errors == [
        "error: infeasible throw: wheel_speed needs 3, limit is 2.7 "
        "(U0 against the wheel-speed limit)"
    ]
    assert "Traceback" not in stderr


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--target", "9.4", "0", "--speed", "1"], "give exactly one of --target"),
        (["--speed", "1", "--heading", "0"], "needs all of --y0 Y --speed U --heading PHI"),
        (["--y0", "0"], "give exactly one of --target"),
        (["--target", "9.4", "0", "--plot", "/no/such/dir/p.png"], "its directory does not exist"),
    ],
)
def test_bad_arguments_give_one_error_line(argv, message):
    """Contradictory or incomplete throws and unwritable outputs exit 2 with one error line."""
    code, stdout, stderr = _run("plan", *argv)
    assert code == 2 and stdout == ""
    errors = [line for line in stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and message in errors[0]


def test_given_throw_text_output_and_single_plot(tmp_path):
    """A throw given as y0, speed, heading is planned as given (release at the throw line),
    ``--plot`` alone writes only the plot, and the text output names the release errors."""
    png = tmp_path / "p.png"
    code, stdout, _ = _run(
        "plan", "--y0", "0.05", "--speed", "1.2", "--heading", "0.02", "--plot", str(png), "--json"
    )
    assert code == 0
    r = json.loads(stdout)
    assert r["throw"] == {
        **{"x": 3.3, "y": 0.05, "heading": 0.02, "speed": 1.2},
        **{"x0": 3.3, "y0": 0.05, "spin": 0.0},
    }
    assert r["plot"] == str(png) and png.stat().st_size > 0
    assert r["plan_file"] is None and r["html"] is None
    assert list(tmp_path.iterdir()) == [png]
    code, text, _ = _run("plan", "--y0", "0.05", "--speed", "1.2", "--heading", "0.02")
    assert code == 0 and "release errors:" in text and "approach:" in text


@pytest.fixture(scope="module")
def spun(tmp_path_factory):
    """The issue's command: a draw to (9.4, 0) with the wrist giving 0.6 rad/s."""
    out = tmp_path_factory.mktemp("plan") / "spin"
    code, stdout, stderr = _run(
        "plan", "--target", "9.4", "0", "--spin", "0.6", "--out", str(out), "--json"
    )
    assert code == 0, stderr
    return json.loads(stdout), out


def _yaw(quaternion) -> float:
    x, y, z, w = quaternion
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def test_a_plan_with_spin_releases_the_stone_turning(spun):
    """``--spin 0.6``: the throw and the plan's release carry omega0 = 0.6 rad/s (the dense
    check's spin error under 1e-9 rad/s), every limit holds, and the plan file stores the spin
    and the approach (format version 2)."""
    result, out = spun
    assert result["throw"]["spin"] == 0.6
    assert result["solver"]["solver"] == "fatrop"  # the planner's own choice with spin
    assert result["release"]["spin"] == pytest.approx(0.6, abs=1e-12)
    assert result["check"]["release_spin_error_rad_s"] < 1e-9
    assert result["check"]["max_ratio"] <= 1.0 + RATIO_TOL
    assert result["ice"] == "paper"
    plan = load_plan_file(out / "plan.npz")
    assert plan.format_version == 2 and plan.spin_rad_s == 0.6 and plan.ice == "paper"
    assert plan.approach is not None
    assert plan.check().release_spin_error_rad_s < 1e-9


def test_the_animation_shows_the_stone_turning(spun):
    """The held stone's orientation track turns with the wrist before the release and by
    omega0 t (the paper's ice keeps the spin while the stone slides) over the glide."""
    result, out = spun
    html = (out / "plan.html").read_text(encoding="utf-8")
    (anim,) = [c for c in _commands(html) if c["type"] == "set_animation"]
    tracks = {a["path"]: a["clip"] for a in anim["animations"]}
    stone = tracks["/meshcat/curlbot/visuals/held_stone"]
    (turning,) = [t for t in stone["tracks"] if t["name"] == ".quaternion"]
    yaw = np.unwrap([_yaw(k["value"]) for k in turning["keys"]])
    times = np.array([k["time"] for k in turning["keys"]]) / stone["fps"]
    times += result["approach"]["start_s"]
    release = result["release_time_s"]
    glide = result["throw"]["speed"] / PAPER_STONE.deceleration_m_s2
    after = times >= release + 1.0 / 30.0
    turned = yaw[after] - np.interp(release, times, yaw)
    # the frames are 1/30 s apart: the release falls between two, a 0.02 rad phase at most
    assert np.allclose(turned, 0.6 * (times[after] - release), atol=0.6 / 30.0)
    assert yaw[-1] - yaw[0] > 0.6 * glide  # it turned during the push too


def test_a_curled_draw_rests_on_its_target(tmp_path):
    """``--ice paper_curl``: the draw is aimed on the curled glide (Newton), so the planned
    release stops on the target (1e-6 m), and the plan file names the ice."""
    code, stdout, stderr = _run(
        "plan", "--target", "9.0", "0.3", "--spin", "-0.5", "--ice", "paper_curl",
        "--out", str(tmp_path / "curl"), "--no-html", "--json",
    )  # fmt: skip
    assert code == 0, stderr
    result = json.loads(stdout)
    assert np.allclose(result["stone_rest_xy"], [9.0, 0.3], atol=1e-6)
    assert result["throw"]["heading"] != pytest.approx(math.atan2(0.3, 9.0 - 3.3), abs=1e-3)
    assert load_plan_file(tmp_path / "curl" / "plan.npz").ice == "paper_curl"


def test_an_unknown_spin_solver_is_refused():
    """``spin_solver`` names one of the push's solvers (checked before the planner is built)."""
    from planning.plan import ThrowPlanner, plan_throw
    from robots.errors import InvalidParameter
    from sim.throw import Throw

    for solver in ("snopt", ["ipopt"]):
        with pytest.raises(InvalidParameter, match="spin_solver"):
            plan_throw(Throw(3.3, 0.0, 1.0, 0.0, 0.3), spin_solver=solver)
    with pytest.raises(InvalidParameter, match="spin_solver"):
        ThrowPlanner(spin_solver="snopt")


@pytest.mark.parametrize("solver", ["ipopt", "fatrop"])
def test_the_solver_asked_for_solves_the_push_with_spin(tmp_path, solver):
    """``--solver`` names the solver of a throw with spin too (the planner's own choice, fatrop,
    only when none is asked for), and either plans the draw within every limit."""
    code, stdout, stderr = _run(
        "plan", "--target", "9.4", "0", "--spin", "-0.6", "--solver", solver, "--json"
    )
    assert code == 0, stderr
    result = json.loads(stdout)
    assert result["solver"]["solver"] == solver and result["solver"]["success"]
    assert result["check"]["max_ratio"] <= 1.0 + RATIO_TOL
    assert result["release"]["spin"] == pytest.approx(-0.6, abs=1e-9)


def test_a_spin_beyond_the_wrist_is_one_error_line():
    """``--rotation ccw`` (pi/2 rad/s) is beyond the wrist's 0.8378 rad/s: exit 2, one error
    line naming the spin bound with both numbers."""
    code, stdout, stderr = _run("plan", "--target", "9.4", "0", "--rotation", "ccw")
    assert code == 2 and stdout == ""
    errors = [line for line in stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1
    assert errors[0].startswith("error: infeasible throw: spin needs 1.5708, limit is 0.83692")
