"""``curlbot demo``: the whole pipeline on the embedded layout, with every file it promises."""

from __future__ import annotations

import json

import numpy as np

from planning.commands.demo import DEMO_ICE, DEMO_LAYOUT
from sim import score, simulate_throw
from sim.throw import Throw


def test_demo_writes_every_file(demo_run):
    """The demo exits 0 and writes the report, plan file, both animations and both plots."""
    code, report, out, _ = demo_run
    assert code == 0
    names = {"report.json", "plan.npz", "plan.html", "plan.png", "drake.html", "sheet.png"}
    assert names <= {p.name for p in out.iterdir()}
    assert json.loads((out / "report.json").read_text()) == report
    for png in ("plan.png", "sheet.png"):
        assert (out / png).read_bytes()[:4] == b"\x89PNG"


def test_demo_best_shot_scores_what_it_claims(demo_run):
    """Re-simulating the reported best throw independently (with its spin, on the demo's ice)
    gives the reported score; it scores by curling around the guards: +1 with its spin, and the
    same throw without spin (a straight-ish path on that ice) does not score."""
    _, report, _, _ = demo_run
    t = report["best"]["throw"]
    layout = np.array([(x, y) for x, y, _ in DEMO_LAYOUT])
    thrown = Throw(t["x0"], t["y0"], t["speed"], t["heading"], t["spin"])
    result = simulate_throw(thrown, layout, ice=DEMO_ICE)
    teams = ["own"] + [team for *_, team in DEMO_LAYOUT]
    assert score(result.final_xy, result.in_play, teams).signed == report["best"]["score"] == 1
    assert t["spin"] != 0.0 and report["ice"] == DEMO_ICE
    straight = Throw(t["x0"], t["y0"], t["speed"], t["heading"])
    still = simulate_throw(straight, layout, ice=DEMO_ICE)
    assert score(still.final_xy, still.in_play, teams).signed <= 0


def test_demo_plan_and_release_are_consistent(demo_run):
    """The plan stays within its limits and Drake releases the stone close to the plan
    (1 % in speed and 0.005 rad in heading: the issue's validation targets for a push)."""
    _, report, _, _ = demo_run
    assert report["plan"]["check"]["max_ratio"] <= 1.0 + 1e-6
    release = report["validation"]["release"]
    assert abs(release["speed_rel_error"]) <= 0.01
    assert abs(release["heading_error_rad"]) <= 0.005


def test_demo_shows_progress(demo_run):
    """Progress of the four steps is printed on stderr."""
    *_, err = demo_run
    for step in range(1, 5):
        assert f"[demo {step}/4]" in err
