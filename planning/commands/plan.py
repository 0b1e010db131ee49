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
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from planning.commands._args import (
    PLOT_SUFFIXES,
    CliStone,
    add_force,
    add_stones,
    check_stones,
    real,
)
from planning.commands._progress import progress
from planning.outputs import Outputs
from planning.plan import PLAN_ICES
from robots.errors import UsageError
from sim.throw import Throw

if TYPE_CHECKING:
    from planning.plan import PlanCheck, ThrowPlan
    from planning.retime import RetimedSegment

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
    spin = p.add_mutually_exclusive_group()
    spin.add_argument(
        "--spin",
        type=real,
        default=None,
        help="release spin omega0 [rad/s], ccw > 0, given by the wrist (|omega0| <= 0.8369: "
        "its 0.8378 less the planner's margin)",
    )
    spin.add_argument(
        "--rotation",
        choices=("ccw", "cw"),
        help="spin of +-pi/2 rad/s (Digital Curling's; beyond this robot's wrist)",
    )
    p.add_argument(
        "--ice",
        choices=PLAN_ICES,
        default="paper",
        help="the ice the released stone glides on (default %(default)s; paper_curl curls)",
    )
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
        help="NLP solver of the push optimisation, with spin too (default: the planner's, "
        "ipopt without spin and fatrop for a straight push with spin, ipopt taking a throw "
        "fatrop fails)",
    )
    add_stones(p, "a resting stone drawn in the plot and the animation")
    add_force(p)


def _progress(message: str) -> None:
    progress("plan", message)


def _throw(args: argparse.Namespace):
    from planning.commands.shot import spin_of
    from sim.inverse import aim_draw
    from sim.throw import Throw

    given = args.speed is not None or args.heading is not None
    if (args.target is None) == (not given):
        raise UsageError("give exactly one of --target X Y or --y0 Y --speed U --heading PHI")
    spin = spin_of(args)
    if args.target is not None:
        how = "eq 20" if args.ice == "paper" else f"Newton on the curled glide, {args.ice} ice"
        _progress(f"aiming a draw to ({args.target[0]:g}, {args.target[1]:g}) m ({how})")
        y0 = 0.0 if args.y0 is None else args.y0
        return aim_draw(args.target[0], args.target[1], y0, spin=spin, ice=args.ice)
    if args.y0 is None or args.speed is None or args.heading is None:
        raise UsageError("a given throw needs all of --y0 Y --speed U --heading PHI")
    from sim.params import PAPER_SHEET

    return Throw(PAPER_SHEET.throw_line_m, args.y0, args.speed, args.heading, spin)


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


def run(args: argparse.Namespace) -> PlanResult:
    """Aim or take the throw of ``args``, plan it and write the claimed outputs.

    Returns:
        The plan's summary (see :func:`plan_and_write`).

    Raises:
        UsageError: The throw is given both or neither way, or incompletely.
        OutputError: An output file cannot be written (or exists, without ``--force``).
        PlanningFailed: The push optimisation found no plan.
    """
    check_stones(args.stone)
    throw = _throw(args)
    with Outputs(force=args.force) as outputs:
        paths = claim_outputs(outputs, args.out, args.html, args.plot, not args.no_html)
        result = plan_and_write(
            throw,
            outputs,
            paths,
            solver=args.solver,
            target=args.target,
            stones=args.stone,
            ice=args.ice,
        )
        outputs.commit()
    return result


@dataclass(frozen=True)
class PlanResult:
    """A planned throw with its dense check, the arm's approach and the files written.

    Attributes:
        throw: The release the plan reaches.
        target: The draw's target (x, y) [m], if the throw was aimed at one.
        plan: The whole-body plan.
        check: Its dense check (largest ratio to each limit, release errors).
        approach: The arm-only approach from home to the grasp (before t = 0).
        approach_traction_ratio: Largest traction ratio during the approach.
        wheel_speed_limit_m_s: The wheel-speed limit the check measured against [m/s].
        stone_rest_xy: Where the released stone stops on an empty sheet [m].
        files: The files written (final paths; None where not written).
        html_frames: Frames of the animation, if written.
        wall_time_s: Wall-clock time of the command's work [s].
    """

    throw: Throw
    target: tuple[float, float] | None
    plan: ThrowPlan
    check: PlanCheck
    approach: RetimedSegment
    approach_traction_ratio: float
    wheel_speed_limit_m_s: float
    stone_rest_xy: tuple[float, float]
    files: PlanOutputs
    html_frames: int | None
    wall_time_s: float
    exit_status: int = 0

    def as_json(self) -> dict[str, Any]:
        """The fields of the plan contract (docs/design.md, section 8) and the details."""
        throw, plan, check, approach = self.throw, self.plan, self.check, self.approach
        rel = plan.release
        spec_v_max = self.wheel_speed_limit_m_s
        out: dict[str, Any] = {
            "throw": {**_state(throw.x0, throw.y0, throw.heading, throw.speed), **throw.as_dict()},
            "target": None if self.target is None else list(self.target),
            "start_state": plan.start_state.as_dict(),
            "throw_state": plan.throw_state.as_dict(),
            "release": {
                **_state(rel.x_m, rel.y_m, rel.heading_rad, rel.speed_m_s),
                "spin": plan.release_spin_rad_s,
            },
            "ice": plan.ice,
            "stone_rest_xy": list(self.stone_rest_xy),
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
                "max_traction_ratio": self.approach_traction_ratio,
                "home_arm_angles_rad": approach.q[0].tolist(),
            },
            "plan_file": _path(self.files.plan_file),
            "html": _path(self.files.html),
            "plot": _path(self.files.plot),
            "wall_time_s": self.wall_time_s,
        }
        if self.html_frames is not None:
            out["html_frames"] = self.html_frames
        return out

    def as_text(self) -> str:
        """The throw and where the stone stops, the solver, the segments' timing, the dense
        check's limit ratios and release errors, the approach and the files written."""
        t, plan, c, a = self.throw, self.plan, self.check, self.approach
        s = plan.solver
        v_max = self.wheel_speed_limit_m_s
        lines = [
            f"throw: release at ({t.x0:.3f}, {t.y0:.3f}) m, U0 = {t.speed:.4f} m/s, "
            f"phi0 = {t.heading:.5f} rad, omega0 = {t.spin:.4f} rad/s; on the {plan.ice} ice the "
            f"stone stops at ({self.stone_rest_xy[0]:.3f}, {self.stone_rest_xy[1]:.3f}) m",
            f"solver: {s.solver} {'converged' if s.success else 'FAILED'} in {s.iterations} "
            f"iterations, {s.solve_time_s:.3f} s",
            f"release at t = {plan.release_time_s:.3f} s; plan ends at "
            f"t = {plan.segments[-1][2]:.3f} s ("
            + ", ".join(f"{name} {end - start:.2f} s" for name, start, end in plan.segments)
            + ")",
            f"limits (largest ratio on the dense check): traction (most loaded wheel, "
            f"|f_i| / mu N_i) {c.traction_ratio:.4f}, wheel speed {c.wheel_speed_ratio:.4f} "
            f"({c.wheel_speed_ratio * v_max:.3f} m/s), joint position "
            f"{c.joint_position_ratio:.4f}, velocity {c.joint_velocity_ratio:.4f}, torque "
            f"{c.joint_torque_ratio:.4f}",
            f"release errors: position {c.release_position_error_m:.2e} m, speed "
            f"{c.release_speed_error_m_s:.2e} m/s, heading {c.release_heading_error_rad:.2e} rad, "
            f"spin {c.release_spin_error_rad_s:.2e} rad/s",
            f"approach: {a.duration_s:.3f} s before the push; ratios velocity "
            f"{a.ratios.velocity:.4f}, acceleration {a.ratios.acceleration:.4f}, torque "
            f"{a.ratios.torque:.4f}, traction {self.approach_traction_ratio:.4f}",
        ]
        for label, path in (
            ("plan file", self.files.plan_file),
            ("html", self.files.html),
            ("plot", self.files.plot),
        ):
            if path is not None:
                lines.append(f"{label}: {path}")
        return "\n".join(lines)


def _path(path: pathlib.Path | None) -> str | None:
    return None if path is None else str(path)


def plan_and_write(
    throw: Throw,
    outputs: Outputs,
    paths: PlanOutputs,
    solver: str | None = None,
    target: tuple[float, float] | None = None,
    stones: Sequence[CliStone] = (),
    ice: str = "paper",
) -> PlanResult:
    """Plan ``throw``, check it, and stage the claimed files in ``outputs`` (not committed);
    ``stones`` are drawn in the plot and the animation; the released stone glides on ``ice``;
    ``solver`` (None: the planner's choice) solves the push, with or without spin."""
    wall = time.perf_counter()
    from planning.approach import approach_segment
    from planning.optimize import OptimizerOptions
    from planning.plan import SPIN_NLP_SOLVER, plan_throw

    options = OptimizerOptions() if solver is None else OptimizerOptions(solver=solver)
    spin_solver = SPIN_NLP_SOLVER if solver is None else solver
    _progress("planning the push (the first plan builds the optimiser)")
    plan = plan_throw(throw, options=options, ice=ice, spin_solver=spin_solver)
    _progress(
        f"{plan.solver.solver} solved it in {plan.solver.iterations} iterations, "
        f"{plan.solver.solve_time_s:.3f} s; checking densely with Pinocchio"
    )
    check = plan.check()
    _progress("retiming the arm's approach to the grasp (TOPPRA)")
    approach = approach_segment()
    series = plan.series(approach=approach)
    approach_traction = float(np.max(series.traction_ratio[series.segment == 0]))
    rest = _rest(plan)
    if paths.plan_file is not None:
        _progress(f"writing the plan file {paths.plan_file}")
        plan.save(outputs.stage(paths.plan_file), approach=approach)
    if paths.plot is not None:
        _progress(f"drawing {paths.plot}")
        _plot(outputs.stage(paths.plot), plan, approach, series, throw, target, stones)
    frames = None
    if paths.html is not None:
        _progress(f"writing the meshcat animation {paths.html} (about 20 MB)")
        xy = [(s.x, s.y) for s in stones]
        frames = plan.to_html(outputs.stage(paths.html), approach=approach, stones_xy=xy).frames
    return PlanResult(
        throw=throw,
        target=target,
        plan=plan,
        check=check,
        approach=approach,
        approach_traction_ratio=approach_traction,
        wheel_speed_limit_m_s=float(series.wheel_speed_limit_m_s),
        stone_rest_xy=(float(rest[0]), float(rest[1])),
        files=paths,
        html_frames=frames,
        wall_time_s=time.perf_counter() - wall,
    )


def _rest(plan: ThrowPlan) -> np.ndarray:
    """Where the released stone stops on an empty sheet [m]: the end of its glide on the plan's
    ice with its spin (:meth:`ThrowPlan.glide_track`), or the paper's glide (eq 4, 6)."""
    from sim.model import glide_end

    track = plan.glide_track()
    if track is not None:
        return np.asarray(track.xy[-1])
    rel = plan.release
    return np.asarray(glide_end(rel.x_m, rel.y_m, rel.speed_m_s, rel.heading_rad))


def _plot(path, plan, approach, series, throw, target, stones) -> str:
    aim = "" if target is None else f"draw to ({target[0]:g}, {target[1]:g}) m; "
    title = (
        f"curlbot plan: {aim}release y0 = {throw.y0:.3f} m, U0 = {throw.speed:.4f} m/s, "
        f"phi0 = {throw.heading:.4f} rad, omega0 = {throw.spin:+.2f} rad/s at "
        f"t = {plan.release_time_s:.2f} s ({plan.ice} ice)"
    )
    stones_xyt = [tuple(s) for s in stones]
    return plan.plot(path, approach=approach, series=series, stones=stones_xyt, title=title)
