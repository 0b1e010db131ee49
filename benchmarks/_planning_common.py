"""What the planning benchmarks share: their random throws and their one-line summaries."""

from __future__ import annotations

import collections
from typing import NamedTuple

import numpy as np

from robots.errors import InfeasibleThrow
from sim.throw import Throw


def checked(planner, throws) -> tuple[list[Throw], collections.Counter[str]]:
    """The ``throws`` the planner's necessary conditions accept (``planner.check``), in order,
    and the count of the others by the bound that refused them."""
    refused: collections.Counter[str] = collections.Counter()
    accepted = []
    for throw in throws:
        try:
            planner.check(throw)
        except InfeasibleThrow as e:
            refused[e.bound] += 1
            continue
        accepted.append(throw)
    return accepted, refused


def random_throws(n: int, seed: int, heading: float, spin: float = 0.0) -> list[Throw]:
    """``n`` throws (seeded): x0 in [1.2, 3.3] m, |y0| <= 0.6 m, U0 in [0.3, 2.7] m/s,
    |phi0| <= ``heading`` [rad], and |omega0| <= ``spin`` [rad/s] if ``spin`` > 0."""
    rng = np.random.default_rng(seed)
    x0, y0 = rng.uniform(1.2, 3.3, n), rng.uniform(-0.6, 0.6, n)
    speed, phi = rng.uniform(0.3, 2.7, n), rng.uniform(-heading, heading, n)
    if spin > 0.0:
        omega = rng.uniform(-spin, spin, n)
        return [Throw(*row) for row in zip(x0, y0, speed, phi, omega, strict=True)]
    return [Throw(*row) for row in zip(x0, y0, speed, phi, strict=True)]


def line(name: str, times, iters, ok: int, n: int) -> None:
    """Print one line: the solve times' median, p90 and max, the iterations and the successes."""
    times, iters = np.asarray(times), np.asarray(iters)
    print(
        f"  {name:<34s} median {1e3 * np.median(times):6.1f} ms"
        f"   p90 {1e3 * np.percentile(times, 90):6.1f} ms   max {1e3 * np.max(times):6.1f} ms"
        f"   iterations {np.median(iters):3.0f} (p90 {np.percentile(iters, 90):3.0f}, "
        f"max {np.max(iters):3.0f})   success {ok}/{n} ({100.0 * ok / n:.1f} %)"
    )


class Planned(NamedTuple):
    """What planning a list of throws gave: solve times [s], iterations, the failures with
    their messages, each plan's dense check (200 samples per segment) and how many plans were
    solved only after another solve had failed (``SolverStats.after_failures``)."""

    times: list
    iterations: list
    failures: list
    checks: list
    rescued: int = 0


def plan_all(planner, throws) -> Planned:
    """Plan each of ``throws`` with ``planner`` and check each plan densely."""
    from robots.errors import PlanningFailed

    out = Planned([], [], [], [])
    rescued = 0
    for throw in throws:
        try:
            plan = planner.plan(throw)
        except PlanningFailed as e:
            out.failures.append((throw, str(e)))
            continue
        out.times.append(plan.solver.solve_time_s)
        out.iterations.append(plan.solver.iterations)
        out.checks.append(plan.check(samples_per_segment=200))
        rescued += plan.solver.after_failures > 0
    return out._replace(rescued=rescued)
