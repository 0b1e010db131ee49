"""``curlbot aim``: the throw for a draw (eq 20) or a hit (eq 21-29)."""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from typing import Any

from planning.commands._args import add_stones, check_stones, real
from robots.errors import UsageError
from sim.inverse import HitSolution, aim_draw, aim_hit
from sim.throw import Throw

NAME = "aim"
HELP = "throw (x0, y0, speed, heading) for a draw to a target or a hit on a stone"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``curlbot aim``'s options to ``p``: ``--target`` (a draw) or ``--hit`` with
    ``--thrown-goal`` and ``--struck-travel`` (a hit), ``--y0``, ``--stone`` and ``--branch``."""
    p.add_argument("--target", nargs=2, type=real, metavar=("X", "Y"), help="draw to (X, Y) [m]")
    p.add_argument("--y0", type=real, default=0.0, help="release y for a draw [m] (default 0)")
    p.add_argument("--hit", nargs=2, type=real, metavar=("X2", "Y2"), help="stone to strike [m]")
    p.add_argument(
        "--thrown-goal",
        nargs=2,
        type=real,
        metavar=("X1", "Y1"),
        help="where the thrown stone should stop after the hit [m]",
    )
    p.add_argument(
        "--struck-travel", type=real, metavar="D", help="how far the struck stone should travel [m]"
    )
    add_stones(p, "another stone whose path must stay clear (hits)")
    p.add_argument(
        "--branch",
        choices=("auto", "paper", "other"),
        default="auto",
        help="which geometric hit solution (default: the lower release speed)",
    )


@dataclass(frozen=True)
class AimResult:
    """The throw ``aim`` found; for a hit also the branch taken and the contact point.

    Attributes:
        throw: The release state.
        hit: The hit solution (None for a draw).
    """

    throw: Throw
    hit: HitSolution | None = None
    exit_status: int = 0

    def as_json(self) -> dict[str, Any]:
        """``x0``, ``y0`` [m], ``speed`` [m/s], ``heading`` [rad]; a hit adds ``branch`` and
        ``contact`` [m]."""
        out: dict[str, Any] = dict(self.throw.as_dict())
        if self.hit is not None:
            out.update(branch=self.hit.branch, contact=list(self.hit.contact))
        return out

    def as_text(self) -> str:
        """One line: the release point, speed and heading (and a hit's branch and contact)."""
        t = self.throw
        text = (
            f"release at ({t.x0:.4f}, {t.y0:.4f}) m, "
            f"speed {t.speed:.4f} m/s, heading {t.heading:.6f} rad"
        )
        if self.hit is not None:
            x, y = self.hit.contact
            text += f" ({self.hit.branch} branch, contact at {x:.4f}, {y:.4f} m)"
        return text


def run(args: argparse.Namespace) -> AimResult:
    """Aim the throw of ``args``: a draw to ``--target`` (eq 20) or a hit on ``--hit`` (eq 21-29).

    Returns:
        The throw (``x0``, ``y0`` [m], ``speed`` [m/s], ``heading`` [rad]); for a hit also
        ``branch`` (the geometric solution taken) and ``contact`` (the stones' contact point [m]).

    Raises:
        UsageError: Neither or both of ``--target`` and ``--hit``, a hit without its goals, or a
            ``--stone`` off the sheet or overlapping another.
        InvalidParameter: The target, the release or a stone is off the sheet.
        UnreachableTarget: No throw makes the hit with the stones given.
    """
    if (args.target is None) == (args.hit is None):
        raise UsageError("give exactly one of --target X Y or --hit X2 Y2")
    check_stones(args.stone)
    if args.target is not None:
        return AimResult(aim_draw(args.target[0], args.target[1], args.y0))
    if args.thrown_goal is None or args.struck_travel is None:
        raise UsageError("--hit needs --thrown-goal X1 Y1 and --struck-travel D")
    others = [(s.x, s.y) for s in args.stone]
    hit = aim_hit(
        args.hit, args.thrown_goal, args.struck_travel, others_xy=others, solution=args.branch
    )
    return AimResult(hit.throw, hit)
