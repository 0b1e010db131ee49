"""Drake executes the spinning release: the wrist turns the stone through the grip, Drake's
release spin is the plan's, and the stone rests where the model started from Drake's release
puts it (issue "the arm gives the stone its spin": 2 % or 0.01 rad/s; 2 cm draws, 5 cm hits)."""

from __future__ import annotations

import json

import pytest
from _drake import DRAKE_MISSING

pytest.importorskip("pydrake", reason=DRAKE_MISSING)

from planning.cli import main  # noqa: E402


def _plan_and_validate(tmp_path, capsys, *plan_args: str, stones: tuple[str, ...] = ()):
    out = tmp_path / "plan"
    stone_args = [a for s in stones for a in ("--stone", s)]
    assert main(["plan", *plan_args, *stone_args, "--out", str(out), "--no-html", "--json"]) == 0
    planned = json.loads(capsys.readouterr().out)
    code = main(["validate", str(out / "plan.npz"), *stone_args, "--json", "--quiet"])
    return planned, code, json.loads(capsys.readouterr().out)


@pytest.mark.parametrize(
    "plan_args",
    [
        ("--target", "9.4", "0", "--spin", "0.6"),
        ("--target", "9.4", "0", "--spin", "-0.6"),
        ("--target", "9.0", "0.3", "--spin", "0.6", "--ice", "paper_curl"),
    ],
)
def test_a_spinning_draw_releases_its_spin_and_rests_where_the_model_says(
    tmp_path, capsys, plan_args
):
    """The plan passes its dense check; Drake passes the verdict (no robot-stone contact after
    the release: the open fingers lie beside the turning handle), its release spin is within
    2 % of the plan's, and the stone rests within 2 cm of the model started from Drake's
    release, on the plan's ice."""
    planned, code, result = _plan_and_validate(tmp_path, capsys, *plan_args)
    assert planned["check"]["max_ratio"] <= 1.0 + 1e-6
    assert code == 0 and result["verdict"] == "pass", result["reasons"]
    spin = planned["throw"]["spin"]
    assert result["release"]["planned"]["spin"] == pytest.approx(spin, abs=1e-12)
    assert abs(result["release"]["spin_error_rad_s"]) <= 0.02 * abs(spin)
    assert result["max_final_error_m"] <= 0.02
    assert result["ice"] == planned["ice"]


def test_a_spinning_hit_rests_within_5_cm_of_the_model(tmp_path, capsys):
    """A fast throw with spin onto a stone in the house: both stones rest within 5 cm of the
    model started from Drake's release."""
    planned, code, result = _plan_and_validate(
        tmp_path,
        capsys,
        *("--y0", "0.0", "--speed", "1.9", "--heading", "0.0", "--spin", "0.6"),
        stones=("8.2,0.05",),
    )
    assert code == 0 and result["verdict"] == "pass", result["reasons"]
    assert result["collisions"]["drake"] >= 1
    assert abs(result["release"]["spin_error_rad_s"]) <= 0.02 * 0.6
    assert result["max_final_error_m"] <= 0.05


def test_a_release_spin_other_than_the_plans_fails_the_verdict():
    """The verdict checks the spin: the wrist turns the stone at +0.6 rad/s, and judged against
    a plan of -0.6 rad/s (a file whose recorded spin is not its wrist's) the run fails on
    ``release_spin``, its value Drake's error (about 1.2 rad/s) against 2 % of 0.6."""
    from planning.plan import plan_throw
    from sim.drake.validate import validate
    from sim.inverse import aim_draw

    plan = plan_throw(aim_draw(9.4, 0.0, 0.0, spin=0.6))
    report = validate(plan.trajectory, spin=-0.6)
    assert report.verdict.name == "fail"
    (spin,) = [c for c in report.verdict.reasons if c.name == "release_spin"]
    assert spin.details["drake_rad_s"] == pytest.approx(0.6, rel=0.02)
    assert spin.value == pytest.approx(1.2, rel=0.02) and spin.bound == pytest.approx(0.012)
    assert {c.name for c in report.verdict.reasons} == {"release_spin"}
