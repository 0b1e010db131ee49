"""Argument types shared by the CLI sub-commands: each raises a one-line argparse error."""

from __future__ import annotations

import argparse
import math


def real(text: str) -> float:
    """A finite float; NaN and inf are refused."""
    try:
        value = float(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(f"expected a number but got {text!r}") from e
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number but got {text!r}")
    return value


def stone_xy(text: str) -> tuple[float, float]:
    """A stone position ``X,Y`` in [m]."""
    parts = text.split(",")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"expected X,Y but got {text!r}")
    return real(parts[0]), real(parts[1])


def stone_xy_team(text: str) -> tuple[float, float, str]:
    """A stone ``X,Y,TEAM`` with TEAM ``own`` or ``opp``."""
    parts = text.split(",")
    if len(parts) != 3 or parts[2] not in ("own", "opp"):
        raise argparse.ArgumentTypeError(f"expected X,Y,TEAM with TEAM own or opp but got {text!r}")
    return real(parts[0]), real(parts[1]), parts[2]


PLOT_SUFFIXES = (".png", ".pdf", ".svg")
"""File types a plot is written as (the first is appended to a name without a suffix)."""


def add_force(p: argparse.ArgumentParser) -> None:
    """``--force``: overwrite existing output files (otherwise they are refused before the work)."""
    p.add_argument(
        "--force", action="store_true", help="overwrite existing output files instead of refusing"
    )
