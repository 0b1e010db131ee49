"""Each wheel's contact forces in Drake during a planned throw, and its normal load against the
planner's (rigid chassis on four equal springs, :mod:`planning.wheels`).

The acceptance target: during the push every wheel's normal load in Drake is within 10 % of the
mean wheel load of the planned one. Measured on the version 1 fixture's throw (1.2 m/s; the
draw to (9.4, 0.1) and a 2.65 m/s takeout give the same figures within 0.1 %): the largest gap
is 9.2 % of the 68.27 N mean load, at the first step (t = 2 ms: the base is placed with equal
sinks at all four wheels, the planned static loads are 83 N at the front and 53 N at the rear),
below 1 % after 10 ms and 0.3-1.6 % after 0.2 s; the root mean square is 0.4 %.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from _drake import DRAKE_MISSING

pytest.importorskip("pydrake", reason=DRAKE_MISSING)

from planning._file_check import planned_wheel_loads  # noqa: E402
from planning.cli import main  # noqa: E402
from planning.plan_file import load_plan_file, save_plan_file  # noqa: E402
from robots.errors import InvalidParameter  # noqa: E402
from robots.params import WHEEL_NAMES  # noqa: E402
from sim.drake.validate import DEFAULT_BOUNDS, validate, wheel_load_gap  # noqa: E402
from sim.params import GRAVITY  # noqa: E402

V1_FILE = Path(__file__).resolve().parents[2] / "data" / "plan_v1.npz"


@pytest.fixture(scope="module")
def report():
    """The version 1 fixture's plan validated in Drake with the planned wheel loads."""
    plan = load_plan_file(V1_FILE)
    return validate(plan.trajectory, planned_wheel_loads=planned_wheel_loads(plan))


def test_executor_logs_every_wheels_forces_at_every_step(report):
    """Every step has each wheel's normal force (positive) and horizontal force (within its
    friction cone, mu N), in the three phases; at rest the loads carry the robot's weight (on
    average within 0.1 %, every step within 1 %: the arm retracts meanwhile)."""
    log, run = report.execution.wheel_forces, report.execution
    k = log.t.size
    assert k == run.steps and log.normal_n.shape == (k, 4) and log.horizontal_n.shape == (k, 4, 2)
    assert np.all(np.diff(log.t) > 0.0)
    assert all(log.in_phase(p).any() for p in ("push", "braking", "stopped"))
    assert np.all(log.normal_n > 0.0)
    friction = np.linalg.norm(log.horizontal_n, axis=2)
    assert np.all(friction <= run.wheel_friction * log.normal_n * (1.0 + 1e-9))
    weight = run.robot_mass_kg * GRAVITY
    rest = log.normal_n[log.in_phase("stopped")].sum(axis=1)  # the arm retracts meanwhile
    assert float(np.mean(rest)) == pytest.approx(weight, rel=1e-3)
    assert rest == pytest.approx(np.full(rest.shape, weight), rel=1e-2)


def test_push_accelerates_the_base_with_the_wheels_forces(report):
    """In the push the wheels' horizontal forces drive the robot along the throw's heading:
    their sum along it is positive on average (the stone's friction and the acceleration)."""
    log = report.execution.wheel_forces
    push = log.in_phase("push")
    heading = report.release_planned.heading_rad
    e = np.array([np.cos(heading), np.sin(heading)])
    along = log.horizontal_n[push].sum(axis=1) @ e
    assert float(np.mean(along)) > 0.0


def test_wheel_loads_are_within_the_target_of_the_plan(report):
    """The verdict's ``wheel_load`` check is the largest gap between Drake's and the planned
    normal loads over the push's steps and the wheels, over the mean planned wheel load (a
    quarter of the robot's weight); it is within the 10 % target."""
    gap = report.wheel_loads
    assert gap is not None
    log = report.execution.wheel_forces
    assert np.array_equal(gap.t, log.t[log.in_phase("push")])
    weight = report.execution.robot_mass_kg * GRAVITY
    assert gap.mean_load_n == pytest.approx(weight / 4.0, rel=1e-3)
    expected = float(np.max(np.abs(gap.executed_n - gap.planned_n))) / gap.mean_load_n
    assert gap.max_gap_rel == pytest.approx(expected, rel=1e-12)
    assert gap.worst_wheel in WHEEL_NAMES
    checks = [c for c in report.verdict.checks if c.name == "wheel_load"]
    assert len(checks) == 1 and checks[0].value == gap.max_gap_rel
    assert checks[0].bound == DEFAULT_BOUNDS.wheel_load_rel == 0.1
    assert gap.max_gap_rel <= 0.10, gap.as_dict()
    assert gap.rms_gap_rel <= gap.max_gap_rel
    # the base starts settled on the planned loads (each wheel sunk by its load over the
    # contact stiffness): the gap left is the push's transients, 0.6 % measured; an equal
    # sink at the start made it 9.2 % at the first step
    assert gap.max_gap_rel <= 0.02, gap.as_dict()
    assert report.as_dict()["wheel_loads"] == gap.as_dict()


def test_bad_planned_loads_are_refused(report):
    """Planned loads of the wrong shape, or not finite, are an InvalidParameter naming them."""
    log = report.execution.wheel_forces
    with pytest.raises(InvalidParameter, match="planned_wheel_loads"):
        wheel_load_gap(log, lambda t: np.zeros((t.size, 3)))
    with pytest.raises(InvalidParameter, match="planned_wheel_loads"):
        wheel_load_gap(log, lambda t: np.full((t.size, 4), np.nan))


def test_cli_reports_the_gap_for_a_version_2_file(tmp_path, capsys):
    """``curlbot validate`` on the fixture saved again as version 2: the ``wheel_load`` check,
    the gap's summary and the file's version, spin and ice in the JSON."""
    path = load_plan_file(V1_FILE).save(tmp_path / "v2")
    code = main(["validate", path, "--json", "--quiet"])
    result = json.loads(capsys.readouterr().out)
    assert code == 0 and result["verdict"] == "pass"
    assert "wheel_load" in {c["name"] for c in result["checks"]}
    assert result["wheel_loads"]["max_gap_rel"] <= 0.10
    assert result["plan"] == {"format_version": 2, "spin": 0.0, "ice": "paper"}


def test_cli_without_planning_meta_says_the_loads_were_not_compared(tmp_path, monkeypatch):
    """A plan file without the planner's meta is validated without the comparison, and the
    report says why (Drake is replaced here by a stub: only the wiring is under test)."""
    import sim.drake.validate

    seen = {}

    def fake_validate(trajectory, stones, **kwargs):
        seen.update(kwargs)

        class Report:
            sim_time_s = wall_time_s = 0.0

            def as_dict(self):
                return {"verdict": "pass", "reasons": [], "checks": []}

        return Report()

    monkeypatch.setattr(sim.drake.validate, "validate", fake_validate)
    plan = load_plan_file(V1_FILE)
    path = save_plan_file(tmp_path / "bare", plan.trajectory, {})
    from planning.commands.validate import validate_and_write
    from planning.outputs import Outputs

    with Outputs() as outputs:
        out = validate_and_write(path, [], outputs)
    assert seen["planned_wheel_loads"] is None
    assert "no 'throw' object" in out["wheel_loads_not_compared"]
    assert out["plan"]["format_version"] == 2
