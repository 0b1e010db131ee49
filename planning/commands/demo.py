"""``curlbot demo``: the main job, end to end, on an embedded default layout.

The layout is :data:`planning.layouts.GUARDED_LAYOUT` (the opponent's stone on the button behind
two guards) on the ``paper_curl`` ice, with the spins -0.6, 0 and +0.6 rad/s searched: the best
shot curls around the guards, the wrist giving it its spin.

1. best-shot search for the thrower's team against the layout (exact batch simulator);
2. the whole-body plan of that throw (``curlbot plan``): plan file, meshcat animation, plot;
3. its execution in Drake among the stones (``curlbot validate``), with Drake's replay;
4. a sheet plot of the analytic outcome and a JSON report of everything.

Files written into ``--out``: ``report.json``, ``plan.npz``, ``plan.html``, ``plan.png``,
``drake.html``, ``sheet.png``. Progress goes to stderr.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from planning.best import BestShot
from planning.commands._args import CliStone, add_force
from planning.commands._json import json_safe
from planning.commands._progress import progress
from planning.commands.plan import PlanResult
from planning.layouts import GUARDED_LAYOUT
from planning.outputs import Outputs
from sim.multistone import SimulationResult

DEMO_LAYOUT = GUARDED_LAYOUT
"""The demo's layout."""
DEMO_ICE = "paper_curl"
"""The ice the demo's stones glide on."""
DEMO_SPINS = (-0.6, 0.0, 0.6)
"""The release spins [rad/s] the demo's search starts from (within the wrist's 0.8378)."""

NAME = "demo"
HELP = "search, plan and validate the best shot on an embedded layout; write a report"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``curlbot demo``'s options to ``p``: ``--out`` (the output folder) and ``--force``."""
    p.add_argument("--out", default="out", help="output folder (default: out)")
    add_force(p)


def _progress(step: int, message: str) -> None:
    progress(f"demo {step}/4", message)


def run(args: argparse.Namespace) -> DemoResult:
    """Search, plan and validate the best shot on :data:`DEMO_LAYOUT`; write into ``--out``.

    Returns:
        The report also written to ``report.json``: the layout, the best throw and its score,
        the analytic outcome, the plan's and the validation's key figures, the score in Drake,
        the files written and ``wall_time_s`` [s].

    Raises:
        OutputError: A file in ``--out`` cannot be written (or exists, without ``--force``).
        PlanningFailed: The push optimisation found no plan.
        MissingDependency: Drake is not installed.
    """
    with Outputs(force=args.force) as outputs:
        out = outputs.folder(args.out)
        files = {
            "report": outputs.claim(out / "report.json", "report", (".json",)),
            "sheet_plot": outputs.claim(out / "sheet.png", "sheet plot", (".png",)),
            "drake_html": outputs.claim(out / "drake.html", "Drake replay", (".html",)),
        }
        from planning.commands import plan as plan_command

        plan_paths = plan_command.claim_outputs(outputs, str(out), None, None)
        result = _demo(outputs, files, plan_paths)
        report = json.dumps(json_safe(result.as_json()), indent=2) + "\n"
        outputs.stage(files["report"]).write_text(report)
        outputs.commit()
    return result


def _demo(outputs: Outputs, files: dict[str, pathlib.Path], plan_paths) -> DemoResult:
    from planning.best import SearchOptions, best_shot
    from planning.commands import plan as plan_command
    from planning.commands import validate as validate_command
    from sim.multistone import simulate_throw
    from sim.plot import plot_shot
    from sim.scoring import score

    wall = time.perf_counter()
    from sim.ice import get_ice

    layout_xy = np.array([(x, y) for x, y, _ in DEMO_LAYOUT])
    teams = ["own"] + [team for _, _, team in DEMO_LAYOUT]

    _progress(
        1,
        f"best-shot search against {len(DEMO_LAYOUT)} stones on the {DEMO_ICE} ice, spins "
        f"{', '.join(f'{w:+g}' for w in DEMO_SPINS)} rad/s (batch simulator)",
    )
    best = best_shot(  # among the throws the planner accepts
        DEMO_LAYOUT, options=SearchOptions(spins=DEMO_SPINS), robot="planner", ice=DEMO_ICE
    )
    throw = best.throw
    _progress(1, f"best throw scores {best.score:+d} ({best.evaluated} throws simulated)")

    _progress(2, "planning the whole-body throw")
    stones = [CliStone(x, y, team) for x, y, team in DEMO_LAYOUT]
    planned = plan_command.plan_and_write(throw, outputs, plan_paths, stones=stones, ice=DEMO_ICE)

    _progress(3, "executing the plan in Drake among the stones")
    validated = validate_command.validate_and_write(
        outputs.stage(plan_paths.plan_file),
        [tuple(p) for p in layout_xy],
        outputs,
        files["drake_html"],
    )
    drake_score = score(
        np.asarray(validated["final_drake"]), np.asarray(validated["in_play_drake"]), teams
    ).signed

    _progress(4, "drawing the sheet and writing the report")
    result = simulate_throw(throw, layout_xy, ice=get_ice(DEMO_ICE))
    samples = result.sample(np.linspace(0.0, float(result.rest_time_s), 400))
    plot_shot(
        str(outputs.stage(files["sheet_plot"])),
        result.final_xy,
        result.in_play,
        teams=teams,
        paths=[samples[:, i] for i in range(samples.shape[1])],
        starts_xy=np.vstack([[throw.x0, throw.y0], layout_xy]),
        title=(
            f"curlbot demo: best shot y0 = {throw.y0:.3f} m, U0 = {throw.speed:.3f} m/s, "
            f"phi0 = {throw.heading:.4f} rad, omega0 = {throw.spin:.3f} rad/s on the "
            f"{DEMO_ICE} ice; score {best.score:+d}"
        ),
    )
    return DemoResult(
        best=best,
        analytic=result,
        planned=planned,
        validation=validated,
        drake_score=drake_score,
        report_path=files["report"],
        sheet_plot=files["sheet_plot"],
        wall_time_s=time.perf_counter() - wall,
    )


_PLAN_KEYS = (
    "start_state",
    "throw_state",
    "solver",
    "release_time_s",
    "max_traction_ratio",
    "max_wheel_speed_m_s",
    "check",
)
_VALIDATION_KEYS = (
    "release",
    "final_drake",
    "final_analytic",
    "final_planned",
    "max_final_error_m",
    "max_planned_gap_m",
    "peak_traction_ratio",
    "wall_time_s",
)


@dataclass(frozen=True)
class DemoResult:
    """The main job's outcome: the best shot, its plan, Drake's run of it and the files.

    Attributes:
        best: The best-shot search's answer.
        analytic: The exact simulation of the best throw among the layout.
        planned: The plan of that throw (with the plan file, animation and plot).
        validation: Drake's report of the plan's run among the stones (``validate --json``).
        drake_score: The end's score from Drake's rest positions.
        report_path, sheet_plot: The report and the sheet plot written.
        wall_time_s: Wall-clock time of the whole job [s].
    """

    best: BestShot
    analytic: SimulationResult
    planned: PlanResult
    validation: dict[str, Any]
    drake_score: int
    report_path: pathlib.Path
    sheet_plot: pathlib.Path
    wall_time_s: float
    exit_status: int = 0

    @property
    def files(self) -> dict[str, str | None]:
        """Every file written, by role (final paths)."""
        plan_files = self.planned.files
        return {
            "report": str(self.report_path),
            "plan_file": _path(plan_files.plan_file),
            "plan_html": _path(plan_files.html),
            "plan_plot": _path(plan_files.plot),
            "drake_html": self.validation.get("html"),
            "sheet_plot": str(self.sheet_plot),
        }

    def as_json(self) -> dict[str, Any]:
        """The report: layout, best throw and score, analytic outcome, the plan's and the
        validation's key figures, the score in Drake, the files and the wall time."""
        plan = self.planned.as_json()
        throw = self.best.throw
        return {
            "layout": [list(s) for s in DEMO_LAYOUT],
            "ice": DEMO_ICE,
            "best": {
                "throw": throw.as_dict(),
                "score": self.best.score,
                "evaluated": self.best.evaluated,
            },
            "analytic": {
                "final": self.analytic.final_xy.tolist(),
                "in_play": [bool(b) for b in self.analytic.in_play],
                "collisions": self.analytic.collisions,
            },
            "plan": {k: plan[k] for k in _PLAN_KEYS},
            "validation": {k: self.validation[k] for k in _VALIDATION_KEYS},
            "drake_score": self.drake_score,
            "files": self.files,
            "wall_time_s": self.wall_time_s,
        }

    def as_text(self) -> str:
        """The best shot and its scores (analytic and Drake), the plan's release time and peak
        traction, Drake's release errors and the files written."""
        t, v = self.best.throw, self.validation
        check = self.planned.check
        lines = [
            f"best shot: y0 = {t.y0:.4f} m, U0 = {t.speed:.4f} m/s, phi0 = {t.heading:.5f} "
            f"rad, omega0 = {t.spin:+.2f} rad/s -> score {self.best.score:+d} (analytic), "
            f"{self.drake_score:+d} (Drake)",
            f"plan: release at t = {self.planned.plan.release_time_s:.2f} s, peak traction "
            f"{check.traction_ratio:.3f} of the limit",
            f"Drake: release speed error {100 * v['release']['speed_rel_error']:+.3f} %, heading "
            f"error {v['release']['heading_error_rad']:+.1e} rad, spin error "
            f"{v['release']['spin_error_rad_s']:+.1e} rad/s; rest positions within "
            f"{v['max_final_error_m'] * 100:.1f} cm of the model from Drake's release",
            f"done in {self.wall_time_s:.1f} s; files:",
        ]
        lines += [f"  {k:10s} {p}" for k, p in self.files.items()]
        return "\n".join(lines)


def _path(path: pathlib.Path | None) -> str | None:
    return None if path is None else str(path)
