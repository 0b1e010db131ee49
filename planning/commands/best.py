"""``curlbot best``: best-shot search for a layout."""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from typing import Any

from planning.best import BestShot, SearchOptions, best_shot
from planning.commands._args import add_stones, check_stones, real
from planning.commands._progress import progress
from planning.plan import PLAN_ICES

NAME = "best"
HELP = "find the throw that scores most against a layout (TEAM own or opp)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``curlbot best``'s options to ``p``: the layout (``--stone``), the execution noise
    (``--speed-noise``, ``--heading-noise``, ``--samples``), ``--seed``, ``--any-throw``, the
    spins searched (``--spins``) and ``--ice``."""
    add_stones(p, "a resting stone")
    p.add_argument(
        "--speed-noise",
        type=real,
        default=0.0,
        metavar="SIGMA",
        help="std. dev. of release-speed noise [m/s] (maximise the expected score)",
    )
    p.add_argument(
        "--heading-noise",
        type=real,
        default=0.0,
        metavar="SIGMA",
        help="std. dev. of release-heading noise [rad]",
    )
    p.add_argument("--samples", type=int, default=32, help="noise draws per candidate")
    p.add_argument("--seed", type=int, default=0, help="seed of the search and the noise")
    p.add_argument(
        "--any-throw",
        action="store_true",
        help="search every throw, not only those the robot can make (its limits, footprint "
        "and braking, with the planner's margins: what `curlbot plan` accepts)",
    )
    p.add_argument(
        "--spins",
        type=_spins,
        default=(0.0,),
        metavar="W1,W2,...",
        help="release spins [rad/s] to search, ccw > 0, e.g. --spins -0.6,0,0.6 (default 0; "
        "the robot gives |W| <= 0.8369: the wrist's 0.8378 less the planner's margin)",
    )
    p.add_argument(
        "--ice",
        choices=PLAN_ICES,
        default="paper",
        help="the ice the stones glide on (default %(default)s; paper_curl curls)",
    )


def _spins(text: str) -> tuple[float, ...]:
    """``--spins``: comma-separated finite numbers (no empty entry)."""
    parts = text.split(",")
    if not all(part.strip() for part in parts):
        raise argparse.ArgumentTypeError(f"expected comma-separated spins, got {text!r}")
    return tuple(real(part) for part in parts)


@dataclass(frozen=True)
class BestResult:
    """The best-shot search's answer.

    Attributes:
        best: The best throw, its score and expected score, the runners-up and the count of
            throws simulated.
    """

    best: BestShot
    exit_status: int = 0

    def as_json(self) -> dict[str, Any]:
        """``throw``, ``score``, ``expected_score``, up to five ``alternatives`` and
        ``evaluated``."""
        b = self.best
        return {
            "throw": b.throw.as_dict(),
            "score": b.score,
            "expected_score": b.expected_score,
            "alternatives": [
                {"throw": c.throw.as_dict(), "score": c.score, "expected_score": c.expected_score}
                for c in b.alternatives[:5]
            ],
            "evaluated": b.evaluated,
        }

    def as_text(self) -> str:
        """One line: the best throw, its score and expected score, the throws simulated."""
        b, t = self.best, self.best.throw
        return (
            f"best throw: y0 = {t.y0:.4f} m, U0 = {t.speed:.4f} m/s, "
            f"phi0 = {t.heading:.5f} rad, omega0 = {t.spin:.3f} rad/s -> score {b.score:+d} "
            f"(expected {b.expected_score:+.2f}; {b.evaluated} throws simulated)"
        )


def run(args: argparse.Namespace) -> BestResult:
    """Search the throw that scores most against the ``--stone`` layout (:func:`best_shot`).

    Returns:
        ``throw`` (the best throw), its ``score`` and ``expected_score`` (under the noise), up to
        five ``alternatives`` with theirs, and ``evaluated`` (throws simulated).

    Raises:
        UsageError: A ``--stone`` is off the sheet or overlaps another.
        InvalidParameter: A noise level or ``--samples`` is out of range.
    """
    options = SearchOptions(
        speed_noise_m_s=args.speed_noise,
        heading_noise_rad=args.heading_noise,
        samples=args.samples,
        seed=args.seed,
        spins=args.spins,
    )
    check_stones(args.stone)
    noise = " under execution noise" if options.noisy else ""
    progress("best", f"searching the best throw against {len(args.stone)} stone(s){noise}")
    robot = None if args.any_throw else "planner"  # the throws plan accepts
    best = best_shot(args.stone, options=options, robot=robot, ice=args.ice)
    progress("best", f"{best.evaluated} throws simulated")
    return BestResult(best)
