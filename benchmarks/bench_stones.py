"""Throughput of the stone simulator: batch against a per-throw loop, single-threaded.

Prints outcomes per second of :func:`sim.batch.simulate_batch` for free glides (empty sheet) and
for one-collision throws (one resting stone, every throw hits it), the rate of a Python loop
calling :func:`sim.multistone.simulate_throw` on the same throws, and the ratio, all measured
side by side in one run (the machine is shared: compare ratios, not absolute rates). A crowded
house (15 resting stones) is timed as well, and touching layouts (cluster impacts, see
:func:`touching`): the best-shot search against a touching row of three, one throw into a
touching row of 30 and into a touching hex pack of 49, and the pack with e = 0.5, where the
event cap must trip early.
"""

from __future__ import annotations

import os

for _variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_variable] = "1"

import time  # noqa: E402

import numpy as np  # noqa: E402

from planning.best import best_shot  # noqa: E402
from robots.errors import EventLimitExceeded  # noqa: E402
from sim.batch import simulate_batch  # noqa: E402
from sim.multistone import simulate_throw  # noqa: E402
from sim.params import PAPER_SHEET, PAPER_STONE, Stone  # noqa: E402
from sim.throw import Throw  # noqa: E402

TARGET_STONE = np.array([[8.0, 0.0]])
"""The resting stone of the one-collision case [m]."""


def _best_time(function, repeats: int) -> float:
    """Shortest wall time in [s] of ``repeats`` calls of ``function``."""
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best


def _loop_rate(y0, speed, heading, layout, count: int) -> float:
    """Throws per second of a Python loop calling simulate_throw on the first ``count`` throws."""

    def loop():
        for y, u, h in zip(y0[:count], speed[:count], heading[:count], strict=True):
            simulate_throw(Throw(PAPER_SHEET.throw_line_m, y, u, h), layout)

    return count / _best_time(loop, 3)


def _case(name: str, y0, speed, heading, layout, loop_count: int, expect=None) -> None:
    n = len(y0)
    check = simulate_batch(y0, speed, heading, layout)
    if expect is not None:
        assert np.all(check.collisions == expect), np.bincount(check.collisions)
    batch = n / _best_time(lambda: simulate_batch(y0, speed, heading, layout), 3)
    loop = _loop_rate(y0, speed, heading, layout, loop_count)
    print(name)
    print(f"  {f'batch, {n:,} throws':34s} {batch:12,.0f} outcomes/s")
    print(f"  {f'per-throw loop, {loop_count:,} throws':34s} {loop:12,.0f} outcomes/s")
    print(f"  {'batch / loop':34s} {batch / loop:12,.0f} x")


def _hex_pack() -> np.ndarray:
    """49 touching stones: seven rows of seven on a triangular lattice of spacing 2r."""
    d = 2 * PAPER_STONE.radius_m
    return np.array(
        [
            [8.6 + i * d * np.sqrt(3) / 2, (j - 3 + 0.5 * (i % 2) - 0.25) * d]
            for i in range(7)
            for j in range(7)
        ]
    )


def _timed(name: str, function) -> None:
    start = time.perf_counter()
    try:
        outcome = function()
    except EventLimitExceeded as error:
        outcome = f"EventLimitExceeded (limit {error.limit})"
    print(f"  {name:52s} {time.perf_counter() - start:8.2f} s  {outcome}")


def touching() -> None:
    """Wall time of the touching-layout cases (one run each: each is seconds, not millis)."""
    print("touching layouts (cluster impacts)")
    d = 2 * PAPER_STONE.radius_m
    three = [(9.2, 0.0, "opp"), (9.4, 0.0, "opp"), (9.6, 0.0, "own")]
    gapped = [(9.2, 0.0, "opp"), (9.401, 0.0, "opp"), (9.602, 0.0, "own")]
    _timed("best shot, touching row of three", lambda: best_shot(three).evaluated)
    _timed("best shot, the same row with 1 mm gaps", lambda: best_shot(gapped).evaluated)
    row = np.array([[9.8 - k * d, 0.0] for k in range(30)])
    throw = Throw(PAPER_SHEET.throw_line_m, 0.0, 2.0, 0.0)
    _timed("one throw into a touching row of 30", lambda: simulate_throw(throw, row).collisions)
    pack = _hex_pack()
    into_pack = Throw(PAPER_SHEET.throw_line_m, 0.05, 2.0, 0.0)
    _timed(
        "one throw into a touching hex pack of 49",
        lambda: simulate_throw(into_pack, pack).collisions,
    )
    soft = Stone(PAPER_STONE.radius_m, PAPER_STONE.mass_kg, PAPER_STONE.friction_force_n, 0.5)
    for cap in (5_000, 10):
        _timed(
            f"the pack with e = 0.5, max_events = {cap}",
            lambda cap=cap: simulate_throw(into_pack, pack, stone=soft, max_events=cap).collisions,
        )


def main() -> None:
    rng = np.random.default_rng(2024)
    print(f"numpy {np.__version__}, threads: OMP/OPENBLAS/MKL = 1")

    n = 1_000_000
    y0 = rng.uniform(-0.6, 0.6, n)
    speed = rng.uniform(0.0, 1.5, n)
    heading = rng.uniform(-0.1, 0.1, n)
    _case("free glide, empty sheet", y0, speed, heading, np.zeros((0, 2)), 2_000, expect=0)

    n = 200_000
    r = PAPER_STONE.radius_m
    y0 = rng.uniform(-1.8 * r, 1.8 * r, n)
    speed = rng.uniform(0.9, 1.3, n)
    heading = np.zeros(n)
    _case("one collision, one resting stone at (8.0, 0.0)", y0, speed, heading, TARGET_STONE,
          1_000, expect=1)  # fmt: skip

    layout = []
    while len(layout) < 15:
        p = np.array([rng.uniform(7.5, 9.9), rng.uniform(-0.6, 0.6)])
        if all(np.hypot(*(p - q)) >= 2 * r for q in layout):
            layout.append(p)
    n = 20_000
    y0 = rng.uniform(-0.3, 0.3, n)
    speed = rng.uniform(1.0, 1.6, n)
    heading = rng.uniform(-0.05, 0.05, n)
    _case("crowded house, 15 resting stones", y0, speed, heading, np.array(layout), 200)
    touching()


if __name__ == "__main__":
    main()
