"""Argument types shared by the CLI sub-commands: each raises a one-line argparse error."""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from robots.errors import InvalidParameter, UsageError


def real(text: str) -> float:
    """A finite float; NaN and inf are refused."""
    try:
        value = float(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(f"expected a number but got {text!r}") from e
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number but got {text!r}")
    return value


class CliStone(NamedTuple):
    """A resting stone given as ``--stone X,Y[,TEAM]``: centre [m] in the sheet frame, team."""

    x: float
    y: float
    team: str


TEAMS = ("own", "opp")
DEFAULT_TEAM = "opp"
"""The team of a ``--stone X,Y`` given without one: the opponent's."""


def stone(text: str) -> CliStone:
    """A stone ``X,Y`` or ``X,Y,TEAM`` (TEAM ``own`` or ``opp``, default ``opp``)."""
    parts = text.split(",")
    if len(parts) not in (2, 3) or (len(parts) == 3 and parts[2] not in TEAMS):
        raise argparse.ArgumentTypeError(
            f"expected X,Y or X,Y,TEAM with TEAM own or opp but got {text!r}"
        )
    team = parts[2] if len(parts) == 3 else DEFAULT_TEAM
    return CliStone(real(parts[0]), real(parts[1]), team)


def add_stones(p: argparse.ArgumentParser, what: str = "a resting stone") -> None:
    """``--stone X,Y[,TEAM]``, repeatable, the same in every command that takes stones."""
    p.add_argument(
        "--stone",
        action="append",
        type=stone,
        default=[],
        metavar="X,Y[,TEAM]",
        help=f"{what} at (X, Y) [m], TEAM own or opp (default opp); repeatable",
    )


def check_stones(stones: Sequence[CliStone], sheet=None, stone_params=None) -> None:
    """Refuse, in the user's terms, a ``--stone`` that is off the sheet or overlaps another.

    The rule for a valid position is the simulator's (:func:`sim.batch.check_stones`); only the
    wording differs: stones are numbered as given on the command line, from 1.

    Raises:
        UsageError: naming the ``--stone`` and its position.
    """
    from sim.batch import OVERLAP_TOL_M
    from sim.batch import check_stones as sim_check
    from sim.params import PAPER_SHEET, PAPER_STONE

    sheet = PAPER_SHEET if sheet is None else sheet
    stone_params = PAPER_STONE if stone_params is None else stone_params
    for k, s in enumerate(stones, start=1):
        try:
            sim_check(np.array([[s.x, s.y]]), np.zeros((1, 2)), sheet, stone_params)
        except InvalidParameter as e:
            raise UsageError(
                f"--stone {k} ({s.x:g}, {s.y:g}) is off the sheet: expected {e.bound}"
            ) from e
    two_r = 2.0 * stone_params.radius_m
    for a in range(len(stones)):
        for b in range(a + 1, len(stones)):
            sa, sb = stones[a], stones[b]
            gap = math.hypot(sa.x - sb.x, sa.y - sb.y)
            if gap < two_r - OVERLAP_TOL_M:
                raise UsageError(
                    f"--stone {a + 1} ({sa.x:g}, {sa.y:g}) and --stone {b + 1} ({sb.x:g}, "
                    f"{sb.y:g}) overlap: their centres are {gap:.4g} m apart, less than two "
                    f"radii ({two_r:g} m)"
                )


PLOT_SUFFIXES = (".png", ".pdf", ".svg")
"""File types a plot is written as (the first is appended to a name without a suffix)."""


def add_force(p: argparse.ArgumentParser) -> None:
    """``--force``: overwrite existing output files (otherwise they are refused before the work)."""
    p.add_argument(
        "--force", action="store_true", help="overwrite existing output files instead of refusing"
    )
