"""Planning benchmark: every accepted throw planned, cold and warm, on the sheet; solve times.

One run measures, side by side (the machine is shared and noisy; compare within a run):

* build time of the push optimiser (Ipopt, the chosen configuration);
* 1,000 random throws (fixed seed: release x0 in [1.2, 3.3] m, |y0| <= 0.6 m, U0 in
  [0.3, 2.7] m/s, |phi0| <= 0.15 rad), each through the planner's feasibility check; the
  refused ones counted by bound;
* every accepted throw planned cold (``ThrowPlanner(memory=0)``): success rate, the failures
  named, median and p90 solve time and iterations; each plan densely checked (200 samples per
  segment): the largest limit ratio and the smallest distance from the base's footprint to a
  side line;
* the same throws planned in sequence warm, each from the nearest throw solved before it: the
  warm solves' success rate (a failure would fall back to a cold solve) and times;
* the earlier benchmark's grid (6 speeds x 5 release y x 4 headings from the throw line), the
  throws the check accepts solved in order, each warm from the one before;
* the named hard throws of the issue (its slow throw, 120 iterations and 0.5 s before; 2.0 m/s
  straight, which stopped at the iteration cap; the wheel-speed sliver, a throw at the traction
  check's bound);
* the same cold solves with Ipopt's default options and with fatrop, for comparison.
"""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np
from _planning_common import checked, line, plan_all
from _planning_common import random_throws as common_random_throws

from planning.optimize import OptimizerOptions, PushOptimizer
from planning.plan import ThrowPlanner
from robots.errors import InfeasibleThrow, PlanningFailed
from sim.throw import Throw

SEED = 2026
N_THROWS = 1000


def random_throws(n: int = N_THROWS, seed: int = SEED) -> list[Throw]:
    return common_random_throws(n, seed, 0.15)


def grid_throws() -> list[Throw]:
    speeds, ys, headings = (
        np.linspace(0.5, 2.5, 6),
        np.linspace(-0.4, 0.4, 5),
        np.linspace(-0.08, 0.08, 4),
    )
    return [Throw(3.3, y, u, h) for u in speeds for y in ys for h in headings]


def hard_throws(planner: ThrowPlanner) -> list[tuple[str, Throw]]:
    bound = 1.0 - planner.options.margin
    accel = planner.limits.acceleration_limit(planner.robot.stone, bound * (1.0 - 1e-9))
    return [
        ("the issue's slow throw", Throw(3.3, -0.2811, 0.6497, 0.0622)),
        ("2.0 m/s straight", Throw(3.3, 0.0, 2.0, 0.0)),
        ("wheel-speed sliver 2.699 m/s", Throw(3.3, 0.0, 2.699, 0.0)),
        ("at the wheel-speed limit", Throw(3.3, 0.0, 2.7, 0.0)),
        ("at the traction bound", Throw(1.4, 0.0, math.sqrt(2 * 0.8 * accel), 0.0)),
    ]


def _cold_only(optimizer: PushOptimizer, throws):
    times, iters, failures, rescued = [], [], [], 0
    for throw in throws:
        try:
            sol = optimizer.solve(throw)
        except PlanningFailed:
            failures.append(throw)
            continue
        times.append(sol.stats.solve_time_s)
        iters.append(sol.stats.iterations)
        rescued += sol.stats.after_failures > 0
    return times, iters, failures, rescued


def main() -> None:
    t0 = time.perf_counter()
    planner = ThrowPlanner(memory=0)
    print(
        f"planner built in {time.perf_counter() - t0:.2f} s (push optimiser "
        f"{planner.optimizer.build_time_s:.2f} s, N = {planner.options.n_knots}); "
        f"robot mass {planner.robot.mass_kg:.3f} kg"
    )
    accepted, refused = checked(planner, random_throws())
    n = len(accepted)
    print(
        f"{N_THROWS} random throws (seed {SEED}): {n} accepted; refused by bound: {dict(refused)}"
    )

    times, iters, failures, checks, _ = plan_all(planner, accepted)
    worst_ratio = max(c.max_ratio for c in checks)
    footprint = min(c.footprint_margin_m for c in checks)
    print("cold solves (the chosen Ipopt settings, from the straight-push optimum):")
    line("cold", times, iters, n - len(failures), n)
    for throw, reason in failures:
        print(f"    failed: {throw}: {reason}")
    print(
        f"  dense check of the {n - len(failures)} plans: largest limit ratio {worst_ratio:.6f}, "
        f"smallest footprint distance to a side line {1e3 * footprint:.3f} mm"
    )

    warm = ThrowPlanner.__new__(ThrowPlanner)
    warm.__dict__.update(planner.__dict__)
    warm.memory, warm._solved = N_THROWS, []
    w_times, w_iters, w_fail, w_n = [], [], [], 0
    for throw in accepted:
        nearest = warm.nearest_solved(throw)
        if nearest is None:
            warm.solve_push(throw)
            continue
        w_n += 1
        try:
            push = warm.optimizer.solve(throw, warm_start=nearest)
        except PlanningFailed:
            w_fail.append(throw)
            warm.solve_push(throw, warm_start=None)
            continue
        warm._remember(throw, push)
        w_times.append(push.stats.solve_time_s)
        w_iters.append(push.stats.iterations)
    print("warm solves, each from the nearest throw solved before it:")
    line("warm (nearest neighbour)", w_times, w_iters, w_n - len(w_fail), w_n)
    for throw in w_fail:
        print(f"    warm start failed (fell back to cold): {throw}")

    grid = []
    for throw in grid_throws():
        try:
            planner.check(throw)
        except InfeasibleThrow:
            continue
        grid.append(throw)
    g_times, g_iters, g_ok, previous = [], [], 0, None
    for throw in grid:
        try:
            push = planner.optimizer.solve(throw, warm_start=previous)
        except PlanningFailed:
            previous = None
            continue
        g_ok += 1
        if previous is not None:
            g_times.append(push.stats.solve_time_s)
            g_iters.append(push.stats.iterations)
        previous = push
    print(
        f"the earlier grid: {len(grid)} of {len(grid_throws())} accepted, "
        "each warm from the one before:"
    )
    line("warm (previous grid point)", g_times, g_iters, g_ok, len(grid))

    print("named hard throws (cold):")
    for name, throw in hard_throws(planner):
        plan = planner.plan(throw)
        check = plan.check(samples_per_segment=200)
        print(
            f"  {name:<34s} {plan.solver.iterations:3d} iterations "
            f"{1e3 * plan.solver.solve_time_s:6.1f} ms   traction {check.traction_ratio:.6f}"
            f"   wheel speed {check.wheel_speed_ratio:.6f}"
        )

    print("the same cold solves, other solvers:")
    opt = planner.optimizer
    defaults = PushOptimizer.__new__(PushOptimizer)
    defaults.__dict__.update(opt.__dict__)
    defaults._solver_cold = ca.nlpsol(
        "default",
        "ipopt",
        opt._nlp,
        {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes"},
    )
    d_times, d_iters, d_fail, _ = _cold_only(defaults, accepted)
    line("Ipopt default options", d_times, d_iters, n - len(d_fail), n)
    t0 = time.perf_counter()
    fatrop = PushOptimizer(planner.robot, planner.sheet, OptimizerOptions(solver="fatrop"))
    build = time.perf_counter() - t0
    f_times, f_iters, f_fail, rescued = _cold_only(fatrop, accepted)
    line(f"fatrop (build {build:.2f} s)", f_times, f_iters, n - len(f_fail), n)
    print(f"  of them solved by Ipopt after fatrop failed: {rescued}")


if __name__ == "__main__":
    main()
