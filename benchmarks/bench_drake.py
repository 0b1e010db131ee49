"""Drake validation benchmark: wall time per validated draw, and the validation study.

``main()`` (run by ``benchmarks/run.py``) plans five draws with the planner (not timed) and
validates each in Drake (timed: building both scenes, the push, the release, the braking and
the glide to rest), and prints the wall time per draw, its split between the robot scene and the
glide scene, and the real-time factor (simulated time / wall time).

``python benchmarks/bench_drake.py study [PART ...]`` runs the study of
``docs/drake_validation.md`` and prints Markdown tables and summaries. Parts: ``classic`` (10
draws and 10 hits among one to three stones in the house), ``hard`` (double takeouts, raises, a
cluster of 4, thin hits, fast takeouts through 8 stones, shots at the robot's top speed, stones
near the release), ``random`` (50 random layouts of 6 stones with random throws, seeded: the gap
distribution and the verdicts) and ``stiffness`` (the same shots at stone-stone stiffness 1e7,
1e8 and 1e10 N/m; the random part is 1e9: the convergence of the gaps). Plans are made once per
shot.
"""

from __future__ import annotations

import math
import statistics
import sys
import time

import numpy as np

from planning.plan import plan_throw
from robots.errors import CurlbotError
from sim.drake.scene import DEFAULT_CONTACT, ContactParams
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
    shots: list[tuple[str, Throw, list[tuple[float, float]], object]] = []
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


def classic() -> None:
    """Print the classic study's table (Markdown) and its summary."""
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
        agreed = [a for k, _, a, _ in rows if k == kind]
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
            f"{1e3 * resting:.2f} mm, in-play disagreements {agreed.count(False)}, wall median "
            f"{statistics.median(walls):.2f} s"
        )


def _aimed(target, offset: float, speed: float, y0: float = 0.0) -> Throw:
    """A throw from the throw line at ``y0`` towards ``target`` + ``offset`` across."""
    heading = math.atan2(target[1] + offset - y0, target[0] - PAPER_SHEET.throw_line_m)
    return Throw(PAPER_SHEET.throw_line_m, y0, speed, heading)


RANDOM_SHOTS = 50
"""How many planned random shots the random and stiffness parts validate."""
STIFFNESS_N_M = (1e7, 1e8, 1e10)
"""The stiffness part's stone-stone stiffnesses [N/m] (the default, 1e9, is the random part)."""


def hard_shots():
    """The hard cases: (name, throw, layout)."""
    r = PAPER_STONE.radius_m
    eight = [(8.2, 0.3), (8.6, -0.25), (9.0, 0.05), (9.3, 0.45), (9.5, -0.4), (9.7, 0.1),
             (9.9, -0.05), (8.9, -0.55)]  # fmt: skip
    cluster = [(9.4, 0.0), (9.4 + 2 * r, 0.0), (9.4 + r, r * math.sqrt(3)),
               (9.4 + r, -r * math.sqrt(3))]  # fmt: skip
    return [
        ("double takeout", _aimed((9.2, 0.1), -0.06, 2.2), [(9.2, 0.1), (9.6, -0.2)]),
        ("double takeout, wide", _aimed((9.0, -0.3), 0.08, 2.4), [(9.0, -0.3), (9.5, 0.3)]),
        ("raise", _aimed((8.0, 0.0), 0.0, 1.25), [(8.0, 0.0), (9.6, 0.4)]),
        ("raise, angled", _aimed((8.2, 0.1), 0.05, 1.3), [(8.2, 0.1), (9.2, -0.3)]),
        ("cluster of 4", _aimed(cluster[0], 0.03, 1.6), cluster),
        ("cluster of 4, takeout", _aimed(cluster[0], -0.02, 2.5), cluster),
        ("thin hit", _aimed((9.0, 0.0), 0.19, 1.4), [(9.0, 0.0)]),
        ("thin hit, fast", _aimed((8.8, 0.2), -0.185, 2.3), [(8.8, 0.2), (9.5, -0.2)]),
        ("takeout through 8", _aimed((9.0, 0.05), 0.0, 2.5), eight),
        ("takeout through 8, off", _aimed((9.3, 0.45), -0.05, 2.6), eight),
        ("top speed, empty", Throw(3.3, 0.0, 2.68, 0.0), []),
        ("top speed, takeout", _aimed((9.4, 0.05), 0.0, 2.65), [(9.4, 0.05), (9.0, 0.5)]),
        ("stone near the release, aside", _aimed((9.4, 0.0), 0.0, 0.95), [(3.7, 0.32)]),
        ("stone just beyond the release", _aimed((9.4, 0.0), 0.0, 0.95), [(3.55, 0.0)]),
        ("stone in a wheel's path", aim_draw(9.4, 0.1, 0.0), [(3.5, 0.215)]),
    ]


def random_shots(count: int = 200, seed: int = 11):
    """``count`` random layouts of 6 stones in the house and in front of it (>= 5 mm apart
    edge to edge), each with a random throw at 1.0-2.6 m/s from y0 in [-0.3, 0.3] aimed at one
    of the stones with an offset of up to +-0.2 m: (name, throw, layout). The study takes the
    first :data:`RANDOM_SHOTS` the planner plans."""
    rng = np.random.default_rng(seed)
    r = PAPER_STONE.radius_m
    shots: list[tuple[str, Throw, list[tuple[float, float]]]] = []
    while len(shots) < count:
        stones: list[tuple[float, float]] = []
        while len(stones) < 6:
            p = (float(rng.uniform(7.5, 10.0 - 1.5 * r)), float(rng.uniform(-0.7, 0.7)))
            if all(math.dist(p, q) > 2 * r + 0.005 for q in stones):
                stones.append(p)
        target = stones[int(rng.integers(6))]
        throw = _aimed(
            target,
            float(rng.uniform(-0.2, 0.2)),
            float(rng.uniform(1.0, 2.6)),
            float(rng.uniform(-0.3, 0.3)),
        )
        shots.append((f"random {len(shots) + 1}", throw, stones))
    return shots


def _plans(shots, want: int | None = None):
    """The first ``want`` (default: all) shots the planner can plan, with their trajectories,
    and the ones it refused before."""
    planned: list[tuple] = []
    refused: list[tuple[str, str]] = []
    for name, throw, layout in shots:
        if want is not None and len(planned) >= want:
            break
        try:
            planned.append((name, throw, layout, plan_throw(throw).trajectory))
        except CurlbotError as e:
            refused.append((name, str(e)))
    return planned, refused


def _row(k, name, throw, layout, report: ValidationReport, wall: float) -> str:
    gaps = report.rest_gaps_m
    agree = int(np.sum(report.in_play_drake == report.in_play_analytic))
    reasons = sorted({c.name for c in report.verdict.reasons})
    return (
        f"| {k} | {name} | {len(layout)} | {throw.speed:.2f} | {100 * report.speed_rel_error:+.3f}"
        f" | {1e3 * float(np.median(gaps)):.2f} | {1e3 * float(gaps.max()):.2f} | "
        f"{report.collisions_drake}/{report.collisions_analytic} | {agree}/{len(gaps)} | "
        f"{report.verdict.name} | {', '.join(reasons) or '-'} | {wall:.1f} |"
    )


_HEADER = (
    "| # | shot | stones | U0 [m/s] | speed err [%] | median gap [mm] | max gap [mm] | "
    "impacts D/M | in play agree | verdict | reasons | wall [s] |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|---|"
)


def _study(shots, contact: ContactParams = DEFAULT_CONTACT, rows: bool = True, want=None):
    """Validate the planned shots (the first ``want``); print a row each (optional); return
    the reports."""
    planned, refused = _plans(shots, want)
    if rows:
        print(_HEADER)
    reports = []
    for k, (name, throw, layout, trajectory) in enumerate(planned, start=1):
        start = time.perf_counter()
        report = validate(trajectory, layout, contact=contact)
        wall = time.perf_counter() - start
        reports.append(report)
        if rows:
            print(_row(k, name, throw, layout, report, wall), flush=True)
    for name, why in refused:
        print(f"not planned: {name}: {why}")
    return reports


def _summary(label: str, reports) -> None:
    gaps = np.concatenate([r.rest_gaps_m for r in reports])
    worst = np.array([r.rest_gaps_m.max() for r in reports])
    moved = np.concatenate([r.rest_gaps_m[_moved(r)] for r in reports])
    agree = np.concatenate([r.in_play_drake == r.in_play_analytic for r in reports])
    verdicts = [r.verdict for r in reports]
    failed: dict[str, int] = {}
    for v in verdicts:
        for name in {c.name for c in v.reasons}:
            failed[name] = failed.get(name, 0) + 1
    mm = 1e3
    slip = {
        phase: max(r.execution.limits.wheel_slip_s[phase] for r in reports)
        for phase in ("push", "braking", "stopped")
    }
    print(
        f"{label}: {len(reports)} throws, {gaps.size} stones; rest gap per stone median "
        f"{mm * np.median(gaps):.2f} mm, 90th {mm * np.percentile(gaps, 90):.2f} mm, 95th "
        f"{mm * np.percentile(gaps, 95):.2f} mm, max {mm * gaps.max():.2f} mm; over the "
        f"{moved.size} stones that move, median {mm * np.median(moved):.2f} mm, 95th "
        f"{mm * np.percentile(moved, 95):.2f} mm; largest gap per throw median "
        f"{mm * np.median(worst):.2f} mm, 95th {mm * np.percentile(worst, 95):.2f} mm; in-play "
        f"flags agree {int(agree.sum())}/{agree.size} ({100 * agree.mean():.1f} %); verdicts "
        f"{sum(v.passed for v in verdicts)} pass / {sum(not v.passed for v in verdicts)} fail "
        f"(reasons: {dict(sorted(failed.items()))}); longest wheel slide per phase [s] "
        f"{ {k: round(v, 3) for k, v in slip.items()} }",
        flush=True,
    )


def _moved(report: ValidationReport) -> np.ndarray:
    start = np.vstack([[report.release_drake.x_m, report.release_drake.y_m], report.layout_xy])
    return np.hypot(*(report.final_analytic - start).T) > 1e-3


def study(parts) -> None:
    """Run the named parts of the study (see the module docstring)."""
    for part in parts:
        print(f"## {part}", flush=True)
        if part == "classic":
            classic()
        elif part == "hard":
            _summary("hard", _study(hard_shots()))
        elif part == "random":
            k = DEFAULT_CONTACT.stone_stiffness_n_m
            _summary(f"random, k = {k:.0e} N/m", _study(random_shots(), want=RANDOM_SHOTS))
        elif part == "stiffness":
            for k in STIFFNESS_N_M:
                contact = ContactParams(stone_stiffness_n_m=k)
                reports = _study(random_shots(), contact, rows=False, want=RANDOM_SHOTS)
                _summary(f"k = {k:.0e} N/m", reports)
        else:
            raise SystemExit(f"unknown part {part!r}: classic, hard, random or stiffness")


if __name__ == "__main__":
    if sys.argv[1:2] == ["study"]:
        study(sys.argv[2:] or ["classic", "hard", "random", "stiffness"])
    else:
        main()
