"""Curved pushes against the paper's straight one: how many more throws the robot can make.

On 1,000 random throws (fixed seed: release x0 in [1.2, 3.3] m, |y0| <= 0.6 m, U0 in
[0.3, 2.7] m/s, |phi0| <= 0.2 rad), one run counts:

* the throws the paper's straight push (eq 31, ``push="straight"``) plans: accepted by the
  feasibility check and solved;
* the throws the planner (``push="auto"``) plans besides, by curving the push of those whose
  straight start is off the sheet; the rest refused by their bound, or not solved;
* every plan densely checked (200 samples per segment): the largest limit ratio (each wheel
  against its own cone, the scrub counted) and the smallest footprint distance to a side line;
* the solve times of the straight and the curved pushes, side by side.
"""

from __future__ import annotations

import collections
import math
import time

import numpy as np
from _planning_common import random_throws as common_random_throws

from planning.optimize import OptimizerOptions
from planning.plan import ThrowPlanner
from robots.errors import InfeasibleThrow, PlanningFailed
from sim.throw import Throw

SEED = 2028
N_THROWS = 1000


def random_throws(n: int = N_THROWS, seed: int = SEED) -> list[Throw]:
    return common_random_throws(n, seed, 0.2)


def main() -> None:
    t0 = time.perf_counter()
    planner = ThrowPlanner(memory=0)
    straight = ThrowPlanner(options=OptimizerOptions(push="straight"), memory=0)
    outcome: collections.Counter[str] = collections.Counter()
    times: dict[str, list[float]] = {"straight": [], "curved": []}
    worst = {"straight": 0.0, "curved": 0.0}
    footprint = {"straight": math.inf, "curved": math.inf}
    for throw in random_throws():
        try:
            straight.check(throw)
            kind = "straight"
        except InfeasibleThrow as e:
            if e.bound != "start_point_on_sheet":
                outcome[f"refused: {e.bound}"] += 1
                continue
            kind = "curved"
        try:
            plan = (straight if kind == "straight" else planner).plan(throw)
        except InfeasibleThrow as e:
            outcome[f"curved push refused: {e.bound}"] += 1
            continue
        except PlanningFailed:
            outcome[f"{kind} push not solved"] += 1
            continue
        outcome[f"{kind} push planned"] += 1
        times[kind].append(plan.solver.solve_time_s)
        check = plan.check(samples_per_segment=200)
        worst[kind] = max(worst[kind], check.max_ratio)
        footprint[kind] = min(footprint[kind], check.footprint_margin_m)
    n_straight = outcome["straight push planned"]
    n_curved = outcome["curved push planned"]
    print(f"{N_THROWS} random throws (seed {SEED}), phi0 in +-0.2 rad:")
    for key, count in sorted(outcome.items()):
        print(f"  {key:<44s} {count:5d}")
    print(
        f"planned with the straight push: {n_straight}; with curved pushes as well: "
        f"{n_straight + n_curved} ({100.0 * n_curved / max(n_straight, 1):.1f} % more)"
    )
    for kind in ("straight", "curved"):
        if times[kind]:
            t = 1e3 * np.asarray(times[kind])
            print(
                f"  {kind:<8s} solves: median {np.median(t):6.1f} ms, p90 "
                f"{np.percentile(t, 90):6.1f} ms; dense check: largest limit ratio "
                f"{worst[kind]:.6f}, smallest footprint margin {1e3 * footprint[kind]:.3f} mm"
            )
    print(f"total {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
