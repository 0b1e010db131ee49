"""Scoring an end from the stones at rest (docs/design.md, section 4).

A stone counts if it is in play and any part of it is within the house: its centre is at most
R_score + R_curling from the house centre. The team with the counting stone closest to the
centre scores one point for every counting stone of its own closer than the opponent's closest
counting stone (all of its counting stones if the opponent has none). If no stone counts, or the
two closest stones of the teams are at exactly the same distance, nobody scores (a blank end).

Teams are the strings ``"own"`` and ``"opp"`` (the labels of ``curlbot best --stone X,Y,TEAM``),
one per stone. A signed score is relative to one team: points if it scores, minus points if the
other team scores, 0 for a blank end.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robots.errors import InvalidParameter
from sim.params import PAPER_SHEET, PAPER_STONE, Sheet, Stone, require_sheet, require_stone

__all__ = ["TEAMS", "Score", "score", "signed_scores", "check_teams", "counting_stones"]

TEAMS = ("own", "opp")
"""The two team labels."""


class Score(NamedTuple):
    """The score of an end.

    Attributes:
        team: The scoring team, ``"own"`` or ``"opp"``; ``None`` for a blank end (points 0).
        points: Points scored, >= 0.
        relative_to: The team ``signed`` refers to.
        signed: ``points`` if ``team == relative_to``, ``-points`` if the other team scores,
            0 for a blank end.
    """

    team: str | None
    points: int
    relative_to: str
    signed: int


def check_teams(teams: Sequence[str], count: int, name: str = "teams") -> tuple[str, ...]:
    """``teams`` as a tuple of ``count`` labels from :data:`TEAMS`, or raise InvalidParameter."""
    if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < 0:
        raise InvalidParameter("count", count, "an integer >= 0 (the number of stones)")
    if isinstance(teams, str | bytes):
        raise InvalidParameter(name, teams, f"a sequence of {count} labels 'own'/'opp'")
    try:
        labels = tuple(teams)
    except TypeError as error:
        raise InvalidParameter(
            name, type(teams).__name__, f"a sequence of {count} labels 'own'/'opp'"
        ) from error
    if len(labels) != count:
        raise InvalidParameter(name, f"{len(labels)} labels", f"{count} labels, one per stone")
    for q, label in enumerate(labels):
        if not isinstance(label, str) or label not in TEAMS:
            raise InvalidParameter(f"{name}[{q}]", label, "'own' or 'opp'")
    return tuple(str(label) for label in labels)


def _flags(name: str, value: ArrayLike) -> NDArray:
    """``value`` as a bool array: bools, or the integers 0 and 1; anything else (strings,
    floats, other integers) raises InvalidParameter."""
    if isinstance(value, str | bytes):
        raise InvalidParameter(name, value, "flags (bool, or 0/1)")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as error:
        raise InvalidParameter(name, type(value).__name__, "flags (bool, or 0/1)") from error
    if raw.dtype.kind == "b":
        return raw
    if raw.size == 0 and raw.dtype.kind in "iuf":  # an empty list is float64
        return np.zeros(raw.shape, dtype=bool)
    if raw.dtype.kind in "iu" and np.all((raw == 0) | (raw == 1)):
        return raw.astype(bool)
    raise InvalidParameter(name, f"an array of dtype {raw.dtype}", "flags (bool, or 0/1)")


def _centres(name: str, value: ArrayLike) -> NDArray:
    """``value`` as a finite float array (..., 2), or InvalidParameter."""
    if isinstance(value, str | bytes):
        raise InvalidParameter(name, value, "real numbers of shape (..., 2)")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as error:
        raise InvalidParameter(name, type(value).__name__, "real numbers") from error
    if raw.dtype.kind not in "iuf":
        raise InvalidParameter(name, f"an array of dtype {raw.dtype}", "real numbers")
    xy = raw.astype(float)
    if xy.ndim < 1 or xy.shape[-1] != 2:
        raise InvalidParameter(name, f"an array of shape {xy.shape}", "shape (..., 2)")
    if not np.all(np.isfinite(xy)):
        raise InvalidParameter(name, "an array with NaN or inf", "finite numbers")
    return xy


def _real_xy(value: ArrayLike) -> NDArray:
    """``value`` as a float array, or InvalidParameter for non-real values (shape checked by the
    caller)."""
    if isinstance(value, str | bytes):
        raise InvalidParameter("final_xy", value, "real numbers")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as error:
        raise InvalidParameter("final_xy", type(value).__name__, "real numbers") from error
    if raw.dtype.kind not in "iuf" and not (raw.size == 0 and raw.dtype.kind in "iufbO"):
        raise InvalidParameter("final_xy", f"an array of dtype {raw.dtype}", "real numbers")
    return raw.astype(float)


def _relative(relative_to: str) -> str:
    if not isinstance(relative_to, str) or relative_to not in TEAMS:
        raise InvalidParameter("relative_to", relative_to, "'own' or 'opp'")
    return relative_to


def counting_stones(
    final_xy: ArrayLike, in_play: ArrayLike, sheet: Sheet = PAPER_SHEET, stone: Stone = PAPER_STONE
) -> NDArray:
    """Flags (..., M): in play and centre within R_score + R_curling [m] of the house centre.

    Raises:
        InvalidParameter: ``final_xy`` not finite reals of shape (..., M, 2), ``in_play`` not
            flags of shape (..., M), or a sheet/stone of the wrong type.
    """
    require_sheet(sheet)
    require_stone(stone)
    xy = _centres("final_xy", final_xy)
    flags = _flags("in_play", in_play)
    if flags.shape != xy.shape[:-1]:
        raise InvalidParameter(
            "in_play", f"shape {flags.shape}", f"shape {xy.shape[:-1]} (as final_xy without x, y)"
        )
    distance = np.hypot(xy[..., 0] - sheet.house_center_m, xy[..., 1])
    return flags & (distance <= sheet.house_radius_m + stone.radius_m)


def signed_scores(
    final_xy: ArrayLike,
    in_play: ArrayLike,
    teams: Sequence[str],
    sheet: Sheet = PAPER_SHEET,
    stone: Stone = PAPER_STONE,
    relative_to: str = "own",
) -> NDArray:
    """Signed scores (N,) of N ends at once, e.g. the outcomes of :func:`sim.batch.simulate_batch`.

    Args:
        final_xy: Stone centres (N, M, 2) in [m], sheet frame.
        in_play: (N, M) flags.
        teams: M labels ``"own"``/``"opp"``, the same for every end.
        sheet: Sheet (house centre and radius).
        stone: Stone (radius).
        relative_to: The team the sign refers to.

    Returns:
        Integer array (N,): > 0 if ``relative_to`` scores that many points, < 0 if the other
        team does, 0 for a blank end.
    """
    require_sheet(sheet)
    require_stone(stone)
    xy = _real_xy(final_xy)
    flags = _flags("in_play", in_play)
    if xy.ndim != 3 or xy.shape[2] != 2 or flags.shape != xy.shape[:2]:
        raise InvalidParameter(
            "final_xy, in_play", f"shapes {xy.shape}, {flags.shape}", "shapes (N, M, 2), (N, M)"
        )
    if not np.all(np.isfinite(xy)):
        raise InvalidParameter("final_xy", "an array with NaN or inf", "finite numbers")
    mine = np.asarray(check_teams(teams, xy.shape[1])) == _relative(relative_to)
    distance = np.hypot(xy[..., 0] - sheet.house_center_m, xy[..., 1])
    counts = counting_stones(xy, flags, sheet, stone)
    d_mine = np.where(counts & mine, distance, np.inf)
    d_theirs = np.where(counts & ~mine, distance, np.inf)
    best_mine = np.min(d_mine, axis=1, initial=np.inf)
    best_theirs = np.min(d_theirs, axis=1, initial=np.inf)
    # Only the team holding the closest stone can have stones closer than the other's closest;
    # on a tie (or with no counting stone) both counts are 0.
    points_mine = np.sum(d_mine < best_theirs[:, None], axis=1)
    points_theirs = np.sum(d_theirs < best_mine[:, None], axis=1)
    return (points_mine - points_theirs).astype(int)


def score(
    final_xy: ArrayLike,
    in_play: ArrayLike,
    teams: Sequence[str],
    sheet: Sheet = PAPER_SHEET,
    stone: Stone = PAPER_STONE,
    relative_to: str = "own",
) -> Score:
    """Score one end from the stones at rest.

    Args:
        final_xy: Stone centres (M, 2) in [m], sheet frame.
        in_play: (M,) flags; stones out of play never count.
        teams: M labels ``"own"``/``"opp"``.
        sheet: Sheet (house centre and radius).
        stone: Stone (radius).
        relative_to: The team ``Score.signed`` refers to.

    Returns:
        Score(team, points, relative_to, signed).
    """
    xy = _real_xy(final_xy)
    if xy.size == 0 and xy.ndim == 1:
        xy = xy.reshape(0, 2)
    if xy.ndim != 2:
        raise InvalidParameter("final_xy", f"an array of shape {xy.shape}", "shape (M, 2)")
    flags = _flags("in_play", in_play)
    if flags.size == 0 and flags.ndim == 1:
        flags = np.zeros(0, dtype=bool)
    signed = int(signed_scores(xy[None], flags[None], teams, sheet, stone, relative_to)[0])
    other = TEAMS[1] if relative_to == TEAMS[0] else TEAMS[0]
    team = relative_to if signed > 0 else other if signed < 0 else None
    return Score(team, abs(signed), relative_to, signed)
