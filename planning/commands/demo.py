"""``curlbot demo``: the main job, end to end, on an embedded default layout.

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

import numpy as np

from planning.commands._args import add_force
from planning.commands._progress import progress
from planning.outputs import Outputs

NAME = "demo"
HELP = "search, plan and validate the best shot on an embedded layout; write a report"

DEFAULT_LAYOUT = (
    (9.15, 0.35, "opp"),
    (9.75, -0.25, "opp"),
    (8.6, 0.45, "own"),
)
"""Stones (x [m], y [m], team) in and around the house of the paper's sheet."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``curlbot demo``'s options to ``p``: ``--out`` (the output folder) and ``--force``."""
    p.add_argument("--out", default="out", help="output folder (default: out)")
    add_force(p)


def _progress(step: int, message: str) -> None:
    progress(f"demo {step}/4", message)


def run(args: argparse.Namespace) -> dict:
    """Search, plan and validate the best shot on :data:`DEFAULT_LAYOUT`; write into ``--out``.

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
        report = _demo(outputs, files, plan_paths)
        outputs.commit()
    return report


def _demo(outputs: Outputs, files: dict[str, pathlib.Path], plan_paths) -> dict:
    from planning.best import best_shot
    from planning.commands import plan as plan_command
    from planning.commands import validate as validate_command
    from sim.multistone import simulate_throw
    from sim.plot import plot_shot
    from sim.scoring import score

    wall = time.perf_counter()
    layout_xy = np.array([(x, y) for x, y, _ in DEFAULT_LAYOUT])
    teams = ["own"] + [team for _, _, team in DEFAULT_LAYOUT]

    _progress(1, f"best-shot search against {len(DEFAULT_LAYOUT)} stones (batch simulator)")
    best = best_shot(DEFAULT_LAYOUT)
    throw = best.throw
    _progress(1, f"best throw scores {best.score:+d} ({best.evaluated} throws simulated)")

    _progress(2, "planning the whole-body throw")
    planned = plan_command.plan_and_write(throw, outputs, plan_paths)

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
    result = simulate_throw(throw, layout_xy)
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
            f"phi0 = {throw.heading:.4f} rad; score {best.score:+d}"
        ),
    )
    report = {
        "layout": [list(s) for s in DEFAULT_LAYOUT],
        "best": {"throw": throw.as_dict(), "score": best.score, "evaluated": best.evaluated},
        "analytic": {
            "final": result.final_xy.tolist(),
            "in_play": [bool(b) for b in result.in_play],
            "collisions": result.collisions,
        },
        "plan": {
            k: planned[k]
            for k in (
                "start_state",
                "throw_state",
                "solver",
                "release_time_s",
                "max_traction_ratio",
                "max_wheel_speed_m_s",
                "check",
            )
        },
        "validation": {
            k: validated[k]
            for k in (
                "release",
                "final_drake",
                "final_analytic",
                "final_planned",
                "max_final_error_m",
                "max_planned_gap_m",
                "peak_traction_ratio",
                "wall_time_s",
            )
        },
        "drake_score": drake_score,
        "files": {
            "report": str(files["report"]),
            "plan_file": planned["plan_file"],
            "plan_html": planned["html"],
            "plan_plot": planned["plot"],
            "drake_html": validated["html"],
            "sheet_plot": str(files["sheet_plot"]),
        },
        "wall_time_s": time.perf_counter() - wall,
    }
    outputs.stage(files["report"]).write_text(json.dumps(report, indent=2) + "\n")
    return report


def format_text(result: dict) -> str:
    """The best shot and its scores (analytic and Drake), the plan's release time and peak
    traction, Drake's release errors and the files written, from :func:`run`'s ``result``."""
    t = result["best"]["throw"]
    v = result["validation"]
    lines = [
        f"best shot: y0 = {t['y0']:.4f} m, U0 = {t['speed']:.4f} m/s, phi0 = {t['heading']:.5f} "
        f"rad -> score {result['best']['score']:+d} (analytic), {result['drake_score']:+d} (Drake)",
        f"plan: release at t = {result['plan']['release_time_s']:.2f} s, peak traction "
        f"{result['plan']['max_traction_ratio']:.3f} of the limit",
        f"Drake: release speed error {100 * v['release']['speed_rel_error']:+.3f} %, heading "
        f"error {v['release']['heading_error_rad']:+.1e} rad; rest positions within "
        f"{v['max_final_error_m'] * 100:.1f} cm of the model from Drake's release",
        f"done in {result['wall_time_s']:.1f} s; files:",
    ]
    lines += [f"  {k:10s} {p}" for k, p in result["files"].items()]
    return "\n".join(lines)
