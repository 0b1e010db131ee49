"""``curlbot validate``: run a plan file in the Drake contact simulation and compare."""

from __future__ import annotations

import argparse
import pathlib

from planning.commands._args import add_force, add_stones, check_stones
from planning.commands._progress import progress
from planning.outputs import Outputs

NAME = "validate"
HELP = "run a plan file in Drake (push, release, glide, collisions) and compare with the model"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``curlbot validate``'s options to ``p``: ``PLAN_FILE``, the layout (``--stone``),
    ``--html`` and ``--force``."""
    p.add_argument("plan_file", metavar="PLAN_FILE", help="a plan file (.npz) from curlbot plan")
    add_stones(p, "a resting stone")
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
    """Run ``PLAN_FILE`` in Drake among the ``--stone`` layout (:func:`validate_and_write`).

    Returns:
        The validation report (:meth:`ValidationReport.as_dict`) and, with ``--html``, ``html``
        (the replay's path).

    Raises:
        UsageError: A ``--stone`` is off the sheet or overlaps another.
        OutputError: The ``--html`` file cannot be written (or exists, without ``--force``).
        PlanFileError: The plan file is unreadable or invalid.
        MissingDependency: Drake is not installed.
    """
    check_stones(args.stone)
    with Outputs(force=args.force) as outputs:
        html = None if args.html is None else outputs.claim(args.html, "replay", (".html",))
        stones = [(s.x, s.y) for s in args.stone]
        result = validate_and_write(args.plan_file, stones, outputs, html)
        outputs.commit()
    return result


def validate_and_write(
    plan_file, stones, outputs: Outputs, html: pathlib.Path | None = None
) -> dict:
    """Run the plan file in Drake among ``stones``; stage the claimed replay ``html``."""
    from planning.plan_file import load_plan_file
    from sim.drake.validate import validate

    plan = load_plan_file(plan_file)
    parameters = _parameters(plan.meta)
    progress(
        "validate",
        f"executing the {plan.trajectory.duration_s:.1f} s plan in Drake among "
        f"{len(stones)} stone(s), then the glide to rest",
    )
    report = validate(plan.trajectory, stones, meshes=html is not None, **parameters)
    progress("validate", f"simulated {report.sim_time_s:.1f} s in {report.wall_time_s:.1f} s")
    out = report.as_dict()
    if html is not None:
        from sim.drake.replay import write_replay_html

        progress("validate", f"writing Drake's replay {html}")
        write_replay_html(report, outputs.stage(html), **parameters)
        out["html"] = str(html)
    return out


def _xy(points) -> str:
    return ", ".join(f"({x:.4f}, {y:.4f})" for x, y in points)


def format_text(result: dict) -> str:
    """The release errors, the rest positions in Drake and in the model, the largest gap [m]
    between them and the peak traction, from :func:`run`'s ``result``."""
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
        f"traction in Drake (simulated total wheel friction / F_m_h, peak): "
        f"{result['peak_traction_ratio']:.3f}; "
        f"{result['sim_time_s']:.2f} s simulated in {result['wall_time_s']:.2f} s",
    ]
    if "html" in result:
        lines.append(f"html: {result['html']}")
    return "\n".join(lines)
