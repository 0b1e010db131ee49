"""Planning throws with spin: the push with the wrist turning, cold and warm, beside the fixed arm.

One run measures, side by side (the machine is shared and noisy; compare within a run):

* build time of the push optimiser with the wrist turning (``arm="wrist"``, as the planner
  makes it: ``planning.plan.SPIN_NLP_SOLVER`` on ``SPIN_NLP_KNOTS`` intervals) beside the fixed
  arm's (Ipopt, N = 50, cold and warm solvers);
* 1,000 random throws (fixed seed: release x0 in [1.2, 3.3] m, |y0| <= 0.6 m, U0 in
  [0.3, 2.7] m/s, |phi0| <= 0.15 rad, omega0 in [-0.8, 0.8] rad/s), each through the planner's
  feasibility check; the refused ones counted by bound (every refusal names one);
* every accepted throw planned cold (``ThrowPlanner(memory=0)``): success rate, the failures
  named, median and p90 solve time and iterations; each plan densely checked (200 samples per
  segment): the largest limit ratio, the largest release spin error;
* the same throws without spin through the fixed arm's NLP, cold, in the same run;
* the same throws planned in sequence warm, each from the nearest throw solved before it;
* a grid of 6 speeds x 5 release y x 4 headings x 5 spins in [-0.8, 0.8] from the throw line,
  the accepted throws solved in order, each warm from the one before; then the same with the
  wrist's NLP on the fixed arm's settings (Ipopt, N = 50, warm starts with multipliers).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
from _planning_common import checked, line, plan_all
from _planning_common import random_throws as common_random_throws

from planning.optimize import PushOptimizer
from planning.plan import ThrowPlanner
from robots.errors import PlanningFailed
from sim.throw import Throw

SEED = 2027
N_THROWS = 1000
SPIN_MAX = 0.8


def random_throws(n: int = N_THROWS, seed: int = SEED) -> list[Throw]:
    return common_random_throws(n, seed, 0.15, spin=SPIN_MAX)


def grid_throws() -> list[Throw]:
    speeds, ys = np.linspace(0.5, 2.5, 6), np.linspace(-0.4, 0.4, 5)
    headings, spins = np.linspace(-0.08, 0.08, 4), np.linspace(-SPIN_MAX, SPIN_MAX, 5)
    return [Throw(3.3, y, u, h, w) for u in speeds for y in ys for h in headings for w in spins]


def _builds(planner: ThrowPlanner) -> PushOptimizer:
    """Build the wrist's NLP and the fixed arm's again, alternately, best of 3 each."""
    wrist_opts = planner.optimizer_for(Throw(3.3, 0.0, 1.0, 0.0, SPIN_MAX)).options
    times: dict[str, list[float]] = {"wrist": [], "fixed": []}
    warm: dict[str, list[float]] = {"wrist": [], "fixed": []}
    wrist = None
    for _ in range(3):
        for arm, opts in (("wrist", wrist_opts), ("fixed", planner.options)):
            opt = PushOptimizer(planner.robot, planner.sheet, opts)
            times[arm].append(opt.build_time_s)
            if opts.solver == "ipopt":  # its warm-start solver, built on the first warm start
                opt._solver_warm()
            warm[arm].append(float(opt.warm_build_time_s or 0.0))
            wrist = opt if arm == "wrist" else wrist
    best_w, best_f = min(times["wrist"]), min(times["fixed"])
    print(
        f"build (best of 3, alternated): wrist turning {best_w:.2f} s, arm fixed {best_f:.2f} s "
        f"(ratio {best_w / best_f:.2f}); the warm-start solver on the first warm start "
        f"(Ipopt's; fatrop takes none): {min(warm['wrist']):.2f} s and "
        f"{min(warm['fixed']):.2f} s"
    )
    print(
        f"  wrist turning: {wrist_opts.solver}, N = {wrist_opts.n_knots}; arm fixed: "
        f"{planner.options.solver}, N = {planner.options.n_knots}"
    )
    assert wrist is not None
    return wrist


def _accepted(planner: ThrowPlanner, throws) -> list[Throw]:
    accepted, refused = checked(planner, throws)
    print(
        f"{len(throws)} random throws with spin (seed {SEED}): {len(accepted)} accepted; "
        f"refused by bound: {dict(refused)} (every refusal classified: "
        f"{sum(refused.values()) + len(accepted) == len(throws)})"
    )
    return accepted


def _cold(planner: ThrowPlanner, accepted) -> None:
    times, iters, failures, checks, rescued = plan_all(planner, accepted)
    worst = max(c.max_ratio for c in checks)
    spin_err = max(c.release_spin_error_rad_s for c in checks)
    n = len(accepted)
    print("cold solves with the wrist turning (from the straight push, the wrist's ramp):")
    line("cold, wrist turning", times, iters, n - len(failures), n)
    print(f"  solved only after a failed solve (fatrop's, taken by Ipopt): {rescued}")
    for throw, reason in failures:
        print(f"    failed: {throw}: {reason}")
    print(
        f"  dense check of the {n - len(failures)} plans: largest limit ratio {worst:.6f}, "
        f"largest release spin error {spin_err:.2e} rad/s"
    )
    fixed_times, fixed_iters, fixed_ok = [], [], 0
    for throw in accepted:
        try:
            push = planner.optimizer.solve(dataclasses.replace(throw, spin=0.0))
        except PlanningFailed:
            continue
        fixed_ok += 1
        fixed_times.append(push.stats.solve_time_s)
        fixed_iters.append(push.stats.iterations)
    line("cold, the same without spin, fixed", fixed_times, fixed_iters, fixed_ok, n)
    print(f"  median ratio wrist / fixed: {np.median(times) / np.median(fixed_times):.2f}")


def _warm(planner: ThrowPlanner, accepted) -> None:
    warm = ThrowPlanner.__new__(ThrowPlanner)
    warm.__dict__.update(planner.__dict__)
    warm.memory, warm._solved = N_THROWS, []
    times, iters, fail, n = [], [], [], 0
    fixed_times, fixed_iters, fixed_fail, n_fixed = [], [], [], 0
    for throw in accepted:
        for spun in (throw, dataclasses.replace(throw, spin=0.0)):
            nearest = warm.nearest_solved(spun)
            if nearest is None:
                warm.solve_push(spun)
                continue
            keep = (times, iters, fail) if spun.spin else (fixed_times, fixed_iters, fixed_fail)
            n, n_fixed = (n + 1, n_fixed) if spun.spin else (n, n_fixed + 1)
            try:
                push = warm.optimizer_for(spun).solve(spun, warm_start=nearest)
            except PlanningFailed:
                keep[2].append(spun)
                warm.solve_push(spun, warm_start=None)
                continue
            warm._remember(spun, push)
            keep[0].append(push.stats.solve_time_s)
            keep[1].append(push.stats.iterations)
    print("warm solves, each from the nearest throw solved before it (alternated):")
    line("warm, wrist turning", times, iters, n - len(fail), n)
    line(
        "warm, the same without spin, fixed",
        fixed_times,
        fixed_iters,
        n_fixed - len(fixed_fail),
        n_fixed,
    )
    print(f"  median ratio wrist / fixed: {np.median(times) / np.median(fixed_times):.2f}")
    for throw in fail + fixed_fail:
        print(f"    warm start failed (fell back to cold): {throw}")


def _grid(planner: ThrowPlanner, wrist: PushOptimizer) -> None:
    ipopt = PushOptimizer(
        planner.robot, planner.sheet, dataclasses.replace(planner.options, arm="wrist")
    )
    throws = grid_throws()
    grid, refused = checked(planner, throws)
    print(
        f"grid of {len(throws)} throws (spins {-SPIN_MAX:g} to {SPIN_MAX:g} rad/s): "
        f"{len(grid)} accepted, refused {dict(refused)}; each warm from the one before:"
    )
    medians = []
    for name, opt in (("the planner's", wrist), ("Ipopt, N = 50", ipopt)):
        times, iters, ok, rescued = _in_order(opt, grid)
        line(f"warm (previous point), {name}", times, iters, ok, len(grid))
        print(f"  solved by Ipopt after fatrop failed: {rescued}")
        medians.append(np.median(times))
    print(f"  median ratio planner's / Ipopt N = 50: {medians[0] / medians[1]:.2f}")


def _in_order(opt: PushOptimizer, grid: list[Throw]):
    """Solve ``grid`` in order, each from the one before: the warm solves' times and
    iterations, the successes, and how many fatrop left to Ipopt."""
    times, iters, ok, rescued, previous = [], [], 0, 0, None
    for throw in grid:
        try:
            push = opt.solve(throw, warm_start=previous)
        except PlanningFailed:
            previous = None
            continue
        ok += 1
        rescued += push.stats.after_failures > 0
        if previous is not None:
            times.append(push.stats.solve_time_s)
            iters.append(push.stats.iterations)
        previous = push
    return times, iters, ok, rescued


def main() -> None:
    t0 = time.perf_counter()
    planner = ThrowPlanner(memory=0)
    print(f"planner built in {time.perf_counter() - t0:.2f} s")
    wrist = _builds(planner)
    planner._optimizers["wrist", False] = wrist
    accepted = _accepted(planner, random_throws())
    _cold(planner, accepted)
    _warm(planner, accepted)
    _grid(planner, wrist)
    limit = planner.limits.spin_limit_rad_s
    print(
        f"total {time.perf_counter() - t0:.0f} s; the wrist's speed limit "
        f"{limit:.4f} rad/s ({math.degrees(limit):.0f} deg/s)"
    )


if __name__ == "__main__":
    main()
