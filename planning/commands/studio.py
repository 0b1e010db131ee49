"""``curlbot studio``: the sliders y0, U0, phi0 of the paper's section IV and the spin omega0,
on the paper's ice or the curling one (``--ice``)."""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from typing import Any

from planning.commands._args import add_stones, check_stones, real
from planning.plan import PLAN_ICES
from sim.throw import Throw

NAME = "studio"
HELP = (
    "interactive studio in the browser: sliders y0, U0, phi0 and the spin omega0, on the paper's "
    "or the curling ice (localhost only, behind a check)"
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``curlbot studio``'s options to ``p``: the layout (``--stone``), ``--ice`` and
    ``--duration``."""
    add_stones(p, "a resting stone (default: an embedded layout)")
    p.add_argument(
        "--ice",
        choices=PLAN_ICES,
        default="paper",
        help="the ice the stones glide on (default %(default)s: straight paths, the spin "
        "carried; paper_curl: a spinning stone curls)",
    )
    p.add_argument(
        "--duration",
        type=real,
        default=None,
        help="stop after this many seconds (default: until Ctrl-C)",
    )


@dataclass(frozen=True)
class StudioResult:
    """Where the studio was served and the sliders' last throw when it stopped.

    Attributes:
        url: The studio's address (it holds the page's secret token).
        throw: The last throw the sliders described (its spin included).
        score: That throw's end score (> 0: the thrower's team scores).
        ice: The ice the studio simulated on.
    """

    url: str
    throw: Throw
    score: int
    exit_status: int = 0
    ice: str = "paper"

    def as_json(self) -> dict[str, Any]:
        """``url``, ``throw``, ``score`` and ``ice``."""
        return {
            "url": self.url,
            "throw": self.throw.as_dict(),
            "score": self.score,
            "ice": self.ice,
        }

    def as_text(self) -> str:
        """The last throw and its score."""
        t = self.throw
        return (
            f"last throw: y0 = {t.y0:.4f} m, U0 = {t.speed:.4f} m/s, phi0 = {t.heading:.5f} rad, "
            f"omega0 = {t.spin:+.2f} rad/s on the {self.ice} ice -> score {self.score:+d}"
        )


def run(args: argparse.Namespace) -> StudioResult:
    """Serve the studio on localhost until Ctrl-C (or ``--duration`` [s]); print its address.

    Returns:
        ``url`` (the studio's address), ``throw`` and ``score``: the sliders' last throw and its
        score when the studio stopped.

    Raises:
        UsageError: A ``--stone`` is off the sheet or overlaps another.
        MissingDependency: Drake is not installed (the studio draws on Drake's meshcat).
    """
    from planning.studio import DEFAULT_LAYOUT, Studio

    check_stones(args.stone)
    with Studio(args.stone or DEFAULT_LAYOUT, ice=args.ice) as studio:
        sys.stderr.write(
            f"curlbot studio at {studio.url} (Ctrl-C to stop; the address holds a secret: "
            "share it only with those who may drive the studio)\n"
        )
        sys.stderr.flush()
        try:
            studio.run(duration_s=args.duration)
        except KeyboardInterrupt:
            pass
        state = studio.state()
        return StudioResult(studio.url, state.throw, int(state.score), ice=studio.ice)
