"""Drake validation benchmark: wall time per validated draw, and the validation study.

``main()`` (run by ``benchmarks/run.py``) plans five draws with the planner (not timed) and
validates each in Drake (timed: building both scenes, the push, the release, the braking and
the glide to rest), and prints the wall time per draw, its split between the robot scene and the
glide scene, and the real-time factor (simulated time / wall time).

``python benchmarks/bench_drake.py study`` runs the study of ``docs/drake_validation.md``: 10
draws and 10 hits among one to three stones in the house, each planned and validated, and prints
one Markdown table row per shot and a summary.
"""

from __future__ import annotations

import math
import statistics
import sys
import time

import numpy as np

from planning.plan import plan_throw
from robots.errors import CurlbotError
from sim.drake.validate import ValidationReport, validate
from sim.inverse import aim_draw
from sim.multistone import simulate_throw
from sim.params import PAPER_SHEET, PAPER_STONE
from sim.throw import Throw

DRAW_TARGETS = [
    (9.4, 0.0, 0.0),
    (9.2, 0.2, 0.1),
    (9.6, -0.3, -0.1),
    (8.9, 0.1, 0.2),
    (9.8, 0.0, 0.0),
]
"""(x, y) targets and release y0 [m] of the benchmark's draws."""


def _validated(trajectory, stones) -> tuple[ValidationReport, float]:
    start = time.perf_counter()
    report = validate(trajectory, stones)
    return report, time.perf_counter() - start


def main() -> None:
    """Print wall time per validated draw, its split, and the real-time factor."""
    plan_throw(aim_draw(9.4, 0.0, 0.0))  # builds the planner once
    validate(plan_throw(aim_draw(9.4, 0.0, 0.0)).trajectory)  # warms Drake's and Python's caches
    rows = []
    for x, y, y0 in DRAW_TARGETS:
        report, wall = _validated(plan_throw(aim_draw(x, y, y0)).trajectory, [])
        rows.append((report, wall))
        run, rest = report.execution, report.glide
        print(
            f"draw to ({x:.1f}, {y:+.1f}) from y0 {y0:+.1f}: {wall:5.2f} s wall "
            f"(robot scene {run.wall_time_s:.2f} s for {run.handoff_time_s:.2f} s, "
            f"{run.steps} steps of {1e3 * run.time_step_s:.3f} ms; glide {rest.wall_time_s:.2f} s "
            f"for {rest.rest_time_s - run.handoff_time_s:.2f} s, {rest.steps} steps), "
            f"{report.sim_time_s:.2f} s simulated, real-time factor {report.sim_time_s / wall:.1f}"
        )
    walls = [w for _, w in rows]
    factors = [r.sim_time_s / w for r, w in rows]
    print(
        f"per validated draw: median {statistics.median(walls):.2f} s wall, "
        f"max {max(walls):.2f} s; real-time factor median {statistics.median(factors):.1f}"
    )


def _house_layout(rng: np.random.Generator, count: int) -> list[tuple[float, float]]:
    """``count`` resting stones in the house, at least 5 cm apart (edge to edge)."""
    stones: list[tuple[float, float]] = []
    while len(stones) < count:
        r = PAPER_SHEET.house_radius_m * math.sqrt(rng.uniform(0.0, 1.0))
        a = rng.uniform(-math.pi, math.pi)
        p = (PAPER_SHEET.house_center_m + r * math.cos(a), r * math.sin(a))
        if all(math.dist(p, q) > 2 * PAPER_STONE.radius_m + 0.05 for q in stones):
            stones.append(p)
    return stones


def study_shots(seed: int = 7):
    """10 draws (no impact in the model) and 10 hits (at least one impact), each among one to
    three stones in the house, with the planner's plan: (kind, throw, layout, trajectory)."""
    rng = np.random.default_rng(seed)
    shots = []
    kinds = {"draw": 0, "hit": 0}
    while min(kinds.values()) < 10:
        layout = _house_layout(rng, int(rng.integers(1, 4)))
        y0 = float(rng.uniform(-0.3, 0.3))
        if kinds["draw"] < 10 and len(shots) % 2 == 0:
            kind = "draw"
            target = _house_layout(rng, 1)[0]
            try:
                throw = aim_draw(*target, y0)
            except CurlbotError:
                continue
        else:
            kind = "hit"
            struck = layout[int(rng.integers(len(layout)))]
            offset = float(rng.uniform(-0.15, 0.15))
            heading = math.atan2(struck[1] + offset - y0, struck[0] - PAPER_SHEET.throw_line_m)
            speed = float(rng.uniform(0.9, 1.3))
            throw = Throw(PAPER_SHEET.throw_line_m, y0, speed, heading)
        model = simulate_throw(throw, layout)
        if (kind == "draw") != (model.collisions == 0) or kinds[kind] >= 10:
            continue
        try:
            trajectory = plan_throw(throw).trajectory
        except CurlbotError:
            continue
        kinds[kind] += 1
        shots.append((kind, throw, layout, trajectory))
    return shots


def study() -> None:
    """Print the study table (Markdown) and its summary."""
    print(
        "| # | shot | stones | U0 [m/s] | speed err [%] | heading err [rad] | "
        "Drake-model (Drake release) [mm] | Drake-model (planned release) [mm] | "
        "impacts D/M | max overlap [mm] | in play agree | wall [s] |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    rows = []
    for k, (kind, throw, layout, trajectory) in enumerate(study_shots(), start=1):
        report, wall = _validated(trajectory, layout)
        agree = bool(np.array_equal(report.in_play_drake, report.in_play_analytic))
        rows.append((kind, report, agree, wall))
        print(
            f"| {k} | {kind} | {len(layout)} | {throw.speed:.3f} | "
            f"{100 * report.speed_rel_error:+.4f} | {report.heading_error_rad:+.1e} | "
            f"{1e3 * report.max_final_error_m:.2f} | {1e3 * report.max_planned_gap_m:.2f} | "
            f"{report.collisions_drake}/{report.collisions_analytic} | "
            f"{1e3 * report.max_penetration_m:.2f} | {'yes' if agree else 'NO'} | {wall:.2f} |",
            flush=True,
        )
    for kind in ("draw", "hit"):
        reports = [r for k, r, _, _ in rows if k == kind]
        agree = [a for k, _, a, _ in rows if k == kind]
        walls = [w for k, _, _, w in rows if k == kind]
        speed = max(abs(r.speed_rel_error) for r in reports)
        heading = max(abs(r.heading_error_rad) for r in reports)
        gap = max(r.max_final_error_m for r in reports)
        planned = max(r.max_planned_gap_m for r in reports)
        overlap = max(r.max_penetration_m for r in reports)
        resting = min(r.final_min_gap_m for r in reports)
        print(
            f"{kind}s: |speed err| max {100 * speed:.4f} %, |heading err| max {heading:.1e} rad, "
            f"Drake-model max {1e3 * gap:.2f} mm from Drake's release, {1e3 * planned:.2f} mm "
            f"from the planned one; max overlap {1e3 * overlap:.2f} mm, smallest resting gap "
            f"{1e3 * resting:.2f} mm, in-play disagreements {agree.count(False)}, wall median "
            f"{statistics.median(walls):.2f} s"
        )


if __name__ == "__main__":
    if sys.argv[1:] == ["study"]:
        study()
    else:
        main()
