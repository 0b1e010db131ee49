"""``curlbot plan``: aim at a target (or take the throw as given) and plan the whole-body throw.

Steps: the throw (eq 20 for ``--target``), the necessary conditions and the push optimisation
(:func:`planning.plan.plan_throw`), the dense check (:meth:`ThrowPlan.check`) and the arm-only
approach from home to the grasp (:func:`planning.approach.approach_segment`). With ``--out DIR``
it writes ``DIR/plan.npz`` (the plan file), ``DIR/plan.html`` (meshcat animation) and
``DIR/plan.png`` (sheet and limits over time); ``--html`` and ``--plot`` write single files.
Progress goes to stderr; ``--json`` prints one JSON object on stdout.
"""

from __future__ import annotations

import argparse
import pathlib
import time
from typing import NamedTuple

import numpy as np

from planning.commands._args import PLOT_SUFFIXES, add_force, real
from planning.commands._progress import progress
from planning.outputs import Outputs
from robots.errors import UsageError

NAME = "plan"
HELP = "aim at a target (or take the throw as given) and plan the whole-body throw"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``curlbot plan``'s options to ``p``: the throw (``--target`` or ``--y0``, ``--speed``,
    ``--heading``), the outputs (``--out``, ``--no-html``, ``--html``, ``--plot``), ``--solver``
    and ``--force``."""
    p.add_argument(
        "--target",
        nargs=2,
        type=real,
        metavar=("X", "Y"),
        help="draw to (X, Y) [m]; the throw is aimed with eq 20",
    )
    p.add_argument(
        "--y0",
        type=real,
        default=None,
        help="release y on the throw line [m] (default 0 with --target)",
    )
    p.add_argument("--speed", type=real, help="release speed U0 [m/s] (with --y0, --heading)")
    p.add_argument("--heading", type=real, help="release heading phi0 [rad] (with --y0, --speed)")
    p.add_argument(
        "--out",
        metavar="DIR",
        help="write DIR/plan.npz, DIR/plan.html and DIR/plan.png (DIR is created)",
    )
    p.add_argument(
        "--no-html",
        action="store_true",
        help="with --out, skip DIR/plan.html (a ~20 MB page that takes seconds to write)",
    )
    p.add_argument("--html", metavar="FILE.html", help="write the meshcat animation")
    p.add_argument("--plot", metavar="FILE.png", help="write the plot of the plan")
    p.add_argument(
        "--solver",
        choices=("ipopt", "fatrop"),
        default="ipopt",
        help="NLP solver of the push optimisation (default ipopt)",
    )
    add_force(p)


def _progress(message: str) -> None:
    progress("plan", message)


def _throw(args: argparse.Namespace):
    from sim.inverse import aim_draw
    from sim.throw import Throw

    given = args.speed is not None or args.heading is not None
    if (args.target is None) == (not given):
        raise UsageError("give exactly one of --target X Y or --y0 Y --speed U --heading PHI")
    if args.target is not None:
        _progress(f"aiming a draw to ({args.target[0]:g}, {args.target[1]:g}) m (eq 20)")
        return aim_draw(args.target[0], args.target[1], 0.0 if args.y0 is None else args.y0)
    if args.y0 is None or args.speed is None or args.heading is None:
        raise UsageError("a given throw needs all of --y0 Y --speed U --heading PHI")
    from sim.params import PAPER_SHEET

    return Throw(PAPER_SHEET.throw_line_m, args.y0, args.speed, args.heading)


class PlanOutputs(NamedTuple):
    """Final paths of the files ``plan`` writes (None: not written)."""

    plan_file: pathlib.Path | None
    html: pathlib.Path | None
    plot: pathlib.Path | None


def claim_outputs(
    outputs: Outputs,
    out: str | None,
    html: str | None,
    plot: str | None,
    out_html: bool = True,
) -> PlanOutputs:
    """Claim the plan file, animation and plot of ``--out DIR`` / ``--html`` / ``--plot``
    (``out_html`` False: no animation in DIR)."""
    plan_file = None
    html_path: str | pathlib.Path | None = None
    plot_path: str | pathlib.Path | None = None
    if out:
        folder = outputs.folder(out)
        plan_file = outputs.claim(folder / "plan.npz", "plan file", (".npz",))
        html_path = folder / "plan.html" if out_html else None
        plot_path = folder / "plan.png"
    html_path = html or html_path
    plot_path = plot or plot_path
    return PlanOutputs(
        plan_file,
        None if html_path is None else outputs.claim(html_path, "animation", (".html",)),
        None if plot_path is None else outputs.claim(plot_path, "plot", PLOT_SUFFIXES),
    )


def _state(x: float, y: float, heading: float, speed: float) -> dict[str, float]:
    return {"x": x, "y": y, "heading": heading, "speed": speed}


def run(args: argparse.Namespace) -> dict:
    """Aim or take the throw of ``args``, plan it and write the claimed outputs.

    Returns:
        The plan's summary (see :func:`plan_and_write`).

    Raises:
        UsageError: The throw is given both or neither way, or incompletely.
        OutputError: An output file cannot be written (or exists, without ``--force``).
        PlanningFailed: The push optimisation found no plan.
    """
    throw = _throw(args)
    with Outputs(force=args.force) as outputs:
        paths = claim_outputs(outputs, args.out, args.html, args.plot, not args.no_html)
        result = plan_and_write(throw, outputs, paths, solver=args.solver, target=args.target)
        outputs.commit()
    return result


def plan_and_write(
    throw,
    outputs: Outputs,
    paths: PlanOutputs,
    solver: str = "ipopt",
    target: tuple[float, float] | None = None,
) -> dict:
    """Plan ``throw``, check it, and stage the claimed files in ``outputs`` (not committed)."""
    wall = time.perf_counter()
    from planning.approach import approach_segment
    from planning.optimize import OptimizerOptions
    from planning.plan import plan_throw
    from sim.model import glide_end

    _progress(f"planning the push with {solver} (the first plan builds the optimiser)")
    plan = plan_throw(throw, options=OptimizerOptions(solver=solver))
    _progress(
        f"solved in {plan.solver.iterations} iterations, {plan.solver.solve_time_s:.3f} s; "
        "checking densely with Pinocchio"
    )
    check = plan.check()
    _progress("retiming the arm's approach to the grasp (TOPPRA)")
    approach = approach_segment()
    series = plan.series(approach=approach)
    approach_traction = float(np.max(series.traction_ratio[series.segment == 0]))

    rel = plan.release
    rest = glide_end(rel.x_m, rel.y_m, rel.speed_m_s, rel.heading_rad)
    spec_v_max = series.wheel_speed_limit_m_s
    result = {
        "throw": {**_state(throw.x0, throw.y0, throw.heading, throw.speed), **throw.as_dict()},
        "target": None if target is None else list(target),
        "start_state": plan.start_state.as_dict(),
        "throw_state": plan.throw_state.as_dict(),
        "release": _state(rel.x_m, rel.y_m, rel.heading_rad, rel.speed_m_s),
        "stone_rest_xy": [float(rest[0]), float(rest[1])],
        "solver": plan.solver.as_dict(),
        "release_time_s": plan.release_time_s,
        "duration_s": plan.trajectory.duration_s,
        "segments": [{"name": n, "start_s": a, "end_s": b} for n, a, b in plan.segments],
        "max_traction_ratio": check.traction_ratio,
        "max_wheel_speed_m_s": check.wheel_speed_ratio * spec_v_max,
        "check": {**check._asdict(), "max_ratio": check.max_ratio},
        "approach": {
            "start_s": -approach.duration_s,
            "duration_s": approach.duration_s,
            "ratios": approach.ratios._asdict(),
            "max_traction_ratio": approach_traction,
            "home_arm_angles_rad": approach.q[0].tolist(),
        },
        "plan_file": None,
        "html": None,
        "plot": None,
    }
    if paths.plan_file is not None:
        _progress(f"writing the plan file {paths.plan_file}")
        plan.save(outputs.stage(paths.plan_file))
        result["plan_file"] = str(paths.plan_file)
    if paths.plot is not None:
        _progress(f"drawing {paths.plot}")
        _plot(outputs.stage(paths.plot), plan, approach, series, throw, target)
        result["plot"] = str(paths.plot)
    if paths.html is not None:
        _progress(f"writing the meshcat animation {paths.html} (about 20 MB)")
        from sim.view_plan import export_plan_html

        anim = export_plan_html(
            outputs.stage(paths.html),
            plan.trajectory,
            approach_t_s=approach.t - approach.duration_s,
            approach_arm_q=approach.q,
        )
        result["html"] = str(paths.html)
        result["html_frames"] = anim.frames
    result["wall_time_s"] = time.perf_counter() - wall
    return result


def _plot(path, plan, approach, series, throw, target) -> str:
    from sim.plot_plan import plot_plan

    segments = [("approach", -approach.duration_s, 0.0), *plan.segments]
    aim = "" if target is None else f"draw to ({target[0]:g}, {target[1]:g}) m; "
    title = (
        f"curlbot plan: {aim}release y0 = {throw.y0:.3f} m, U0 = {throw.speed:.4f} m/s, "
        f"phi0 = {throw.heading:.4f} rad at t = {plan.release_time_s:.2f} s"
    )
    return plot_plan(
        path,
        plan.trajectory,
        segments,
        t_s=series.t,
        traction_ratio=series.traction_ratio,
        wheel_speed_m_s=series.wheel_speed_m_s,
        wheel_speed_limit_m_s=series.wheel_speed_limit_m_s,
        arm_dq_rad_s=series.arm_dq_rad_s,
        arm_velocity_limit_rad_s=series.arm_velocity_limit_rad_s,
        stone_speed_m_s=np.where(series.held, series.stone_speed_m_s, np.nan),
        title=title,
    )


def format_text(result: dict) -> str:
    """The throw and where the stone stops, the solver, the segments' timing, the dense check's
    limit ratios and release errors, the approach and the files written, from :func:`run`'s
    ``result``."""
    t, s = result["throw"], result["solver"]
    c, a = result["check"], result["approach"]
    lines = [
        f"throw: release at ({t['x0']:.3f}, {t['y0']:.3f}) m, U0 = {t['speed']:.4f} m/s, "
        f"phi0 = {t['heading']:.5f} rad; the stone stops at ({result['stone_rest_xy'][0]:.3f}, "
        f"{result['stone_rest_xy'][1]:.3f}) m",
        f"solver: {s['solver']} {'converged' if s['success'] else 'FAILED'} in {s['iterations']} "
        f"iterations, {s['solve_time_s']:.3f} s",
        f"release at t = {result['release_time_s']:.3f} s; plan ends at "
        f"t = {result['segments'][-1]['end_s']:.3f} s ("
        + ", ".join(f"{g['name']} {g['end_s'] - g['start_s']:.2f} s" for g in result["segments"])
        + ")",
        f"limits (largest ratio on the dense check): traction (planned total wheel force / "
        f"F_m_h) {c['traction_ratio']:.4f}, wheel speed "
        f"{c['wheel_speed_ratio']:.4f} ({result['max_wheel_speed_m_s']:.3f} m/s), joint position "
        f"{c['joint_position_ratio']:.4f}, velocity {c['joint_velocity_ratio']:.4f}, torque "
        f"{c['joint_torque_ratio']:.4f}",
        f"release errors: position {c['release_position_error_m']:.2e} m, speed "
        f"{c['release_speed_error_m_s']:.2e} m/s, heading {c['release_heading_error_rad']:.2e} rad",
        f"approach: {a['duration_s']:.3f} s before the push; ratios velocity "
        f"{a['ratios']['velocity']:.4f}, acceleration {a['ratios']['acceleration']:.4f}, torque "
        f"{a['ratios']['torque']:.4f}, traction {a['max_traction_ratio']:.4f}",
    ]
    for key in ("plan_file", "html", "plot"):
        if result[key]:
            lines.append(f"{key.replace('_', ' ')}: {result[key]}")
    return "\n".join(lines)
