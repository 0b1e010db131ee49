"""Drake's verdict on a throw: every contact resolved where it happens, the limits the planner
assumed checked in execution, and a pass or a fail with named reasons (``curlbot validate``).

Each case is a reproduction from the issue "Results you can trust": before the verdict each of
these runs exited 0 without a word.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from _drake import DRAKE_MISSING

pytest.importorskip("pydrake", reason=DRAKE_MISSING)

from planning.cli import main  # noqa: E402
from planning.commands.validate import EXIT_FAIL  # noqa: E402
from planning.plan import plan_throw  # noqa: E402
from robots.trajectory import ReleaseState, Trajectory  # noqa: E402
from sim.drake.validate import validate  # noqa: E402
from sim.inverse import aim_draw  # noqa: E402
from sim.params import PAPER_STONE  # noqa: E402
from sim.throw import Throw  # noqa: E402

TAKEOUT = Throw(3.3, 0.0, 2.65, 0.0)
"""A takeout at 2.65 m/s, near the robot's top speed (2.7 m/s)."""
TAKEOUT_LAYOUT = [(9.4, 0.05), (9.0, 0.5), (9.8, -0.3)]
"""Three stones; the takeout strikes the first ~2.3 s after the release, before the base stops."""


def compressed(trajectory: Trajectory, factor: float) -> Trajectory:
    """The same path ``factor`` times faster: times / factor, rates x factor."""
    r = trajectory.release
    return Trajectory(
        trajectory.t / factor,
        trajectory.base_pose,
        trajectory.arm_q,
        trajectory.stone_xy,
        trajectory.release_time_s / factor,
        ReleaseState(r.x_m, r.y_m, r.speed_m_s * factor, r.heading_rad),
        trajectory.base_velocity * factor,
        trajectory.arm_dq * factor,
    )


@pytest.fixture(scope="module")
def draw_file(tmp_path_factory):
    """A plan file of the planner's draw to (9.4, 0.1) from the centre line."""
    plan = plan_throw(aim_draw(9.4, 0.1, 0.0))
    return plan.save(tmp_path_factory.mktemp("plans") / "draw.npz")


@pytest.fixture(scope="module")
def takeout():
    """The takeout's plan and its validation among the three stones."""
    trajectory = plan_throw(TAKEOUT).trajectory
    return trajectory, validate(trajectory, TAKEOUT_LAYOUT)


def _reasons(result: dict) -> set[str]:
    return {r["name"] for r in result["reasons"]}


def test_clean_draw_passes(draw_file, capsys):
    """The planner's draw on an empty sheet passes: exit 0, verdict "pass", no reasons, and
    every check listed with its value within its bound."""
    code = main(["validate", draw_file, "--json", "--quiet"])
    result = json.loads(capsys.readouterr().out)
    assert code == 0
    assert result["verdict"] == "pass" and result["reasons"] == []
    names = {c["name"] for c in result["checks"]}
    assert names >= {
        "release_speed",
        "release_spin",
        "wheel_slip",
        "wheel_speed_limit",
        "robot_stone_contact",
    }
    assert all(c["value"] <= c["bound"] for c in result["checks"] if c["name"] != "in_play")


def test_stone_just_beyond_the_release_fails_with_robot_stone_contact(draw_file, capsys):
    """A stone left at (3.55, 0), 5 cm beyond the released stone: the thrown stone stops on it
    (e = 1, head-on) and the braking chassis rams the thrown stone. The verdict fails, exit 3,
    naming the chassis, the stone, the impulse; text output says so too."""
    code = main(["validate", draw_file, "--stone", "3.55,0", "--json", "--quiet"])
    result = json.loads(capsys.readouterr().out)
    assert code == EXIT_FAIL == 3
    assert result["verdict"] == "fail"
    contacts = [r for r in result["reasons"] if r["name"] == "robot_stone_contact"]
    assert contacts and contacts[0]["body"] == "scout_base_link" and contacts[0]["stone"] == 0
    assert contacts[0]["value"] > 0.0 and contacts[0]["bound"] == 0.0
    assert contacts[0]["after_release"] is True
    assert result["min_robot_stone_clearance_m"] <= 0.0
    code = main(["validate", draw_file, "--stone", "3.55,0", "--quiet"])
    text = capsys.readouterr().out
    assert code == EXIT_FAIL and text.startswith("verdict: fail\n")
    assert "robot_stone_contact (body scout_base_link, stone 0" in text


def test_stone_in_a_wheels_braking_path_fails_naming_the_wheel():
    """A stone at (3.5, 0.215), where the front-left wheel ends its braking: the wheel pushes
    it, and the verdict names the wheel and that stone."""
    report = validate(plan_throw(aim_draw(9.4, 0.1, 0.0)).trajectory, [(3.5, 0.215)])
    contacts = [r for r in report.verdict.reasons if r.name == "robot_stone_contact"]
    assert {(c.details["body"], c.details["stone"]) for c in contacts} >= {("wheel_front_left", 1)}


def test_plan_compressed_in_time_fails_on_slip_and_wheel_speed():
    """A 2.2 m/s plan run 1.3 times faster asks for 1.69 times the planned wheel forces and a
    2.86 m/s release, beyond the 2.7 m/s wheel-speed limit: the wheels slide in the push, a
    motor is held at its speed limit, the arm exceeds its joint rates; the release is slow."""
    report = validate(compressed(plan_throw(Throw(3.3, 0.0, 2.2, 0.0)).trajectory, 1.3))
    names = {c.name for c in report.verdict.reasons}
    assert {"wheel_slip", "wheel_speed_limit", "joint_rate_limit"} <= names
    slip = [c for c in report.verdict.reasons if c.name == "wheel_slip"]
    assert "push" in {c.details["phase"] for c in slip}
    assert report.speed_rel_error < -0.01
    assert report.verdict.name == "fail"


def test_takeout_struck_before_the_handoff_agrees_with_the_model(takeout):
    """The takeout strikes while the robot scene still runs (measured: impact at 4.85 s, the
    base stopped at 6.18 s): Drake resolves the impact with the glide's contact and every stone
    rests within 5 cm of the model from Drake's release (measured 0.33 mm), with the same
    in-play flags (before: e ~ 0.2 in the 2 ms robot scene, 1.06 m apart)."""
    _, report = takeout
    first = _first_impact_time(report)
    assert first < report.execution.handoff_time_s
    assert report.max_final_error_m < 0.05
    assert np.array_equal(report.in_play_drake, report.in_play_analytic)
    assert report.collisions_drake == report.collisions_analytic


def _first_impact_time(report) -> float:
    xy, t = report.glide.xy, report.glide.t
    d = np.nan_to_num(np.hypot(*(xy[:, 0, None, :] - xy[:, 1:, :]).transpose(2, 0, 1)), nan=np.inf)
    touching = np.flatnonzero(np.nanmin(d, axis=1) < 2.0 * PAPER_STONE.radius_m)
    return float(t[touching[0]])


@pytest.mark.parametrize("handoff", ["release + 0.25 s", "default - 1 s", "default + 1 s"])
def test_the_handoff_does_not_change_the_outcome(takeout, handoff):
    """Ending the robot scene 0.25 s after the release (long before the impact), 1 s before
    its default (the base stopped) or 1 s after it moves no rest position by more than 0.1 mm
    (measured 0.8 um, 5e-15 m, 0): the stones' scene holds the stones throughout, so the
    hand-off only stops the robot; what differs is where the stones' integrator (accuracy 1e-6)
    takes its steps."""
    trajectory, report = takeout
    default = report.execution.handoff_time_s
    at = {
        "release + 0.25 s": trajectory.release_time_s + 0.25,
        "default - 1 s": default - 1.0,
        "default + 1 s": default + 1.0,
    }[handoff]
    moved = validate(trajectory, TAKEOUT_LAYOUT, handoff_s=at)
    assert moved.execution.handoff_time_s == pytest.approx(at, abs=0.003)
    assert np.max(np.hypot(*(moved.final_drake - report.final_drake).T)) < 1e-4
    assert np.array_equal(moved.in_play_drake, report.in_play_drake)


def test_stone_past_the_back_line_before_the_handoff_rests_where_it_crossed(takeout):
    """The struck stone leaves over the back line while the robot still brakes: its final
    position is where it crossed (x = back line + r to 1 mm: the crossing is interpolated
    linearly between the stones' scene's steps, a few mm apart at ~2 m/s on a straight
    path), as in the model, not where it was at the hand-off."""
    _, report = takeout
    sheet = report.sheet
    x = report.glide.xy[:, 1, 0]
    beyond = np.flatnonzero(np.nan_to_num(x, nan=0.0) - PAPER_STONE.radius_m > sheet.back_line_m)
    assert report.glide.t[beyond[0]] < report.execution.handoff_time_s
    assert not report.in_play_drake[1] and not report.in_play_analytic[1]
    assert report.final_drake[1, 0] == pytest.approx(
        sheet.back_line_m + PAPER_STONE.radius_m, abs=1e-3
    )
    assert np.hypot(*(report.final_drake[1] - report.final_analytic[1])) < 1e-3
