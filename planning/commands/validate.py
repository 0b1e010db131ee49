"""``curlbot validate``: run a plan file in the Drake contact simulation, compare and judge.

The result carries Drake's verdict (:class:`sim.drake.validate.Verdict`): ``"pass"`` or
``"fail"`` with the failed checks as reasons, each with its value and bound. For a plan file
with the planner's meta and velocities, the verdict includes ``wheel_load``: each wheel's normal
load in Drake during the push against the planner's (:func:`planning._file_check.
planned_wheel_loads`), as a fraction of the mean wheel load; for other files the report says
why the loads were not compared (``wheel_loads_not_compared``). The free stones glide on the plan
file's ice, in Drake and in the model, and the model from the planned release starts with the
file's spin; the report names the file's format version, spin and ice. Exit status:
0 for a pass, :data:`EXIT_FAIL` (3) for a failed verdict, 2 for bad input (the CLI's rule for
curlbot's errors).
"""

from __future__ import annotations

import argparse
import pathlib
from dataclasses import dataclass
from typing import Any

from planning.commands._args import add_force, add_stones, check_stones
from planning.commands._progress import progress
from planning.outputs import Outputs

EXIT_FAIL = 3
"""Exit status of ``curlbot validate`` when Drake's verdict is a fail (2 is bad input)."""

NAME = "validate"
HELP = (
    "run a plan file in Drake (push, release, glide, collisions), compare with the model and "
    "judge it (exit 3 on a failed verdict)"
)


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


@dataclass(frozen=True)
class ValidateResult:
    """``curlbot validate``'s result: the report's JSON object and the exit status.

    Attributes:
        report: :meth:`sim.drake.validate.ValidationReport.as_dict`, with ``html`` if a replay
            was written.
    """

    report: dict[str, Any]

    @property
    def passed(self) -> bool:
        """True if Drake's verdict is a pass."""
        return self.report["verdict"] == "pass"

    @property
    def exit_status(self) -> int:
        """0 for a pass, :data:`EXIT_FAIL` for a fail."""
        return 0 if self.passed else EXIT_FAIL

    def as_json(self) -> dict[str, Any]:
        """The report as one JSON object (``verdict`` and ``reasons`` first)."""
        return self.report

    def as_text(self) -> str:
        """The verdict, its reasons, the release errors and the rest positions."""
        return format_text(self.report)


def run(args: argparse.Namespace) -> ValidateResult:
    """Run ``PLAN_FILE`` in Drake among the ``--stone`` layout (:func:`validate_and_write`).

    Returns:
        The validation report with its verdict; its exit status is :data:`EXIT_FAIL` for a
        failed verdict.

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
    return ValidateResult(result)


def validate_and_write(
    plan_file, stones, outputs: Outputs, html: pathlib.Path | None = None
) -> dict:
    """Run the plan file in Drake among ``stones``; stage the claimed replay ``html``.

    Returns:
        :meth:`sim.drake.validate.ValidationReport.as_dict` (``verdict``, ``reasons``,
        ``checks``, the release errors and the rest positions) and, with ``html``, its path.
    """
    from planning._file_check import planned_wheel_loads
    from planning.plan_file import load_plan_file
    from robots.errors import PlanFileError
    from sim.drake.validate import validate

    plan = load_plan_file(plan_file)
    parameters = _parameters(plan.meta)
    try:
        loads, not_compared = planned_wheel_loads(plan), None
    except PlanFileError as e:
        loads, not_compared = None, str(e)
    progress(
        "validate",
        f"executing the {plan.trajectory.duration_s:.1f} s plan in Drake among "
        f"{len(stones)} stone(s), then the glide to rest on the {plan.ice!r} ice",
    )
    report = validate(
        plan.trajectory,
        stones,
        meshes=html is not None,
        planned_wheel_loads=loads,
        ice=plan.ice,
        spin=plan.spin_rad_s,
        **parameters,
    )
    progress("validate", f"simulated {report.sim_time_s:.1f} s in {report.wall_time_s:.1f} s")
    out = report.as_dict()
    out["plan"] = {"format_version": plan.format_version, "spin": plan.spin_rad_s, "ice": plan.ice}
    if not_compared is not None:
        out["wheel_loads_not_compared"] = not_compared
    if html is not None:
        progress("validate", f"writing Drake's replay {html}")
        report.write_replay_html(outputs.stage(html))
        out["html"] = str(html)
    return out


def _xy(points) -> str:
    return ", ".join(f"({x:.4f}, {y:.4f})" for x, y in points)


def _reason(check: dict) -> str:
    if check["name"] == "in_play":
        return (
            f"  in_play (stone {check['stone']}): in play in Drake {check['drake']}, "
            f"in the model {check['model']}"
        )
    skip = {"name", "value", "bound", "unit", "passed"}
    extra = ", ".join(f"{k} {v}" for k, v in check.items() if k not in skip)
    where = f" ({extra})" if extra else ""
    return f"  {check['name']}{where}: {check['value']:.4g} {check['unit']} > {check['bound']:.4g}"


def format_text(result: dict) -> str:
    """The verdict and its reasons, the release errors, the rest positions in Drake and in the
    model, the largest gap [m] between them and the peak traction, from a report's dict."""
    release = result["release"]
    verdict = result["verdict"]
    lines = [f"verdict: {verdict}"]
    if verdict != "pass":
        lines += [_reason(c) for c in result["reasons"]]
    lines += [
        f"release: speed error {100.0 * release['speed_rel_error']:+.4f} %, "
        f"heading error {release['heading_error_rad']:+.2e} rad, "
        f"position error {release['position_error_m']:.2e} m, "
        f"spin {release['drake']['spin']:+.3g} rad/s (planned {release['planned']['spin']:+.3g})",
        f"ice: {result['ice']}",
        f"rest (Drake):                 {_xy(result['final_drake'])}",
        f"rest (model, Drake release):  {_xy(result['final_analytic'])}",
        f"rest (model, planned release): {_xy(result['final_planned'])}",
        f"largest gap Drake - model: {result['max_final_error_m']:.4f} m "
        f"(to the planned release: {result['max_planned_gap_m']:.4f} m)",
        f"traction in Drake (simulated total wheel friction / F_m_h, peak): "
        f"{result['peak_traction_ratio']:.3f}; "
        f"{result['sim_time_s']:.2f} s simulated in {result['wall_time_s']:.2f} s",
    ]
    loads = result.get("wheel_loads")
    if loads is not None:
        lines.append(
            f"wheel loads in Drake against the plan (push, {loads['steps']} steps): largest gap "
            f"{100.0 * loads['max_gap_rel']:.2f} % of the mean wheel load "
            f"{loads['mean_load_n']:.2f} N ({loads['worst_wheel']} at {loads['worst_time_s']:.3f}"
            f" s), rms {100.0 * loads['rms_gap_rel']:.2f} %"
        )
    elif "wheel_loads_not_compared" in result:
        lines.append(f"wheel loads not compared: {result['wheel_loads_not_compared']}")
    if "html" in result:
        lines.append(f"html: {result['html']}")
    return "\n".join(lines)
