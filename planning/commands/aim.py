"""``curlbot aim``: the throw for a draw (eq 20) or a hit (eq 21-29), on a chosen sheet and ice.

On the paper's ice the answers are the paper's closed forms; on an ice that curls (``--ice``,
with a release spin from ``--spin`` or ``--rotation``) they are solved on the forward model and
checked in the simulator (:mod:`sim.inverse`). ``--sheet`` and ``--rotation`` take the choices
of ``curlbot shot`` (its ``SHEETS`` and ``ROTATION_RAD_S``), and ``--ice`` defaults, as there,
to the sheet's own ice.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from typing import Any

from planning.commands._args import add_stones, check_stones, real
from planning.commands.shot import SHEETS, add_conditions, sheet_of, spin_of
from robots.errors import UsageError
from sim.inverse import HitSolution, aim_draw, aim_hit
from sim.throw import Throw

NAME = "aim"
HELP = "throw (x0, y0, speed, heading) for a draw to a target or a hit on a stone"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``curlbot aim``'s options to ``p``: ``--target`` (a draw) or ``--hit`` with
    ``--thrown-goal`` and ``--struck-travel`` (a hit), ``--y0``, ``--stone``, ``--branch``, the
    spin (``--spin`` or ``--rotation``), ``--sheet`` and ``--ice``."""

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
    add_conditions(p)


@dataclass(frozen=True)
class AimResult:
    """The throw ``aim`` found; for a hit also the branch taken and the contact point.

    Attributes:
        throw: The release state (with its spin).
        hit: The hit solution (None for a draw).
        sheet: The ``--sheet`` name.
        ice: The ice model's name.
    """

    throw: Throw
    hit: HitSolution | None = None
    sheet: str = "paper"
    ice: str = "paper"
    exit_status: int = 0

    def as_json(self) -> dict[str, Any]:
        """``x0``, ``y0`` [m], ``speed`` [m/s], ``heading`` [rad], ``spin`` [rad/s], ``sheet``
        and ``ice``; a hit adds ``branch`` and ``contact`` [m] (the thrown stone's centre)."""
        out: dict[str, Any] = dict(self.throw.as_dict())
        out.update(sheet=self.sheet, ice=self.ice)
        if self.hit is not None:
            out.update(branch=self.hit.branch, contact=list(self.hit.contact))
        return out

    def as_text(self) -> str:
        """One line: the release point, speed and heading (with a spin or an ice other than the
        paper's, those too; a hit adds its branch and contact)."""
        t = self.throw
        text = (
            f"release at ({t.x0:.4f}, {t.y0:.4f}) m, "
            f"speed {t.speed:.4f} m/s, heading {t.heading:.6f} rad"
        )
        if t.spin != 0.0 or self.ice != "paper":
            text += f", spin {t.spin:.4f} rad/s on {self.ice} ice"
        if self.hit is not None:
            x, y = self.hit.contact
            text += f" ({self.hit.branch} branch, contact at {x:.4f}, {y:.4f} m)"
        return text


def run(args: argparse.Namespace) -> AimResult:
    """Aim the throw of ``args``: a draw to ``--target`` or a hit on ``--hit``, with the spin of
    ``--spin``/``--rotation`` on ``--ice`` and ``--sheet``.

    Returns:
        The throw (``x0``, ``y0`` [m], ``speed`` [m/s], ``heading`` [rad], ``spin`` [rad/s]);
        for a hit also ``branch`` (the geometric solution taken) and ``contact`` (the thrown
        stone's centre at the impact [m]).

    Raises:
        UsageError: Neither or both of ``--target`` and ``--hit``, a hit without its goals, or a
            ``--stone`` off the sheet or overlapping another.
        InvalidParameter: The target, the release, a stone or the spin is out of range.
        UnreachableTarget: No throw makes the draw or the hit (with the stones, spin and ice
            given).
    """
    if (args.target is None) == (args.hit is None):
        raise UsageError("give exactly one of --target X Y or --hit X2 Y2")
    name = sheet_of(args)
    sheet, stone, default_ice = SHEETS[name]
    ice = default_ice if args.ice is None else args.ice
    check_stones(args.stone, sheet, stone)
    options: dict[str, Any] = dict(sheet=sheet, stone=stone, spin=spin_of(args), ice=ice)
    if args.target is not None:
        throw = aim_draw(args.target[0], args.target[1], args.y0, **options)
        return AimResult(throw, None, name, ice)
    if args.thrown_goal is None or args.struck_travel is None:
        raise UsageError("--hit needs --thrown-goal X1 Y1 and --struck-travel D")
    others = [(s.x, s.y) for s in args.stone]
    hit = aim_hit(
        args.hit,
        args.thrown_goal,
        args.struck_travel,
        others_xy=others,
        solution=args.branch,
        **options,
    )
    return AimResult(hit.throw, hit, name, ice)
