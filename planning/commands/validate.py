"""``curlbot validate``: run a plan file in the Drake contact simulation and compare."""

from __future__ import annotations

import argparse
import pathlib

from planning.commands._args import add_force, stone_xy
from planning.outputs import Outputs

NAME = "validate"
HELP = "run a plan file in Drake (push, release, glide, collisions) and compare with the model"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("plan_file", metavar="PLAN_FILE", help="a plan file (.npz) from curlbot plan")
    p.add_argument(
        "--stone",
        action="append",
        type=stone_xy,
        default=[],
        metavar="X,Y",
        help="a resting stone at (X, Y) [m]; repeatable",
    )
    p.add_argument(
        "--html", metavar="FILE.html", help="write Drake's meshcat replay of the throw to FILE"
    )
    add_force(p)


def _parameters(meta: dict) -> dict:
    """The robot, sheet and stone a plan was planned with (the paper's where the file has none)."""
    from robots.errors import PlanFileError
    from robots.params import RobotSpec
    from sim.params import Sheet, Stone

    out = {}
    for key, name, kind in (
        ("robot", "spec", RobotSpec),
        ("sheet", "sheet", Sheet),
        ("stone", "stone", Stone),
    ):
        if key in meta:
            try:
                out[name] = kind(**meta[key])
            except TypeError as e:
                raise PlanFileError(f"the plan's {key!r} parameters are not readable: {e}") from e
    return out


def run(args: argparse.Namespace) -> dict:
    with Outputs(force=args.force) as outputs:
        html = None if args.html is None else outputs.claim(args.html, "replay", (".html",))
        result = validate_and_write(args.plan_file, args.stone, outputs, html)
        outputs.commit()
    return result


def validate_and_write(
    plan_file, stones, outputs: Outputs, html: pathlib.Path | None = None
) -> dict:
    """Run the plan file in Drake among ``stones``; stage the claimed replay ``html``."""
    from planning.plan_file import load_plan_file
    from sim.drake_validate import validate

    plan = load_plan_file(plan_file)
    parameters = _parameters(plan.meta)
    report = validate(plan.trajectory, stones, meshes=html is not None, **parameters)
    out = report.as_dict()
    if html is not None:
        from sim.drake_replay import write_replay_html

        write_replay_html(report, outputs.stage(html), **parameters)
        out["html"] = str(html)
    return out


def _xy(points) -> str:
    return ", ".join(f"({x:.4f}, {y:.4f})" for x, y in points)


def format_text(result: dict) -> str:
    release = result["release"]
    lines = [
        f"release: speed error {100.0 * release['speed_rel_error']:+.4f} %, "
        f"heading error {release['heading_error_rad']:+.2e} rad, "
        f"position error {release['position_error_m']:.2e} m",
        f"rest (Drake):                 {_xy(result['final_drake'])}",
        f"rest (model, Drake release):  {_xy(result['final_analytic'])}",
        f"rest (model, planned release): {_xy(result['final_planned'])}",
        f"largest gap Drake - model: {result['max_final_error_m']:.4f} m "
        f"(to the planned release: {result['max_planned_gap_m']:.4f} m)",
        f"peak traction {100.0 * result['peak_traction_ratio']:.1f} % of F_m_h; "
        f"{result['sim_time_s']:.2f} s simulated in {result['wall_time_s']:.2f} s",
    ]
    if "html" in result:
        lines.append(f"html: {result['html']}")
    return "\n".join(lines)
