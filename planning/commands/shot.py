"""``curlbot shot``: simulate one throw among resting stones, on a chosen sheet and ice.

Two ways to give the throw:

* from the throw line of ``--sheet`` (``--y0``, ``--speed``, ``--heading``, and a spin with
  ``--spin`` or ``--rotation``), on ``--ice`` (default: the sheet's own ice), stones and results
  in the sheet frame;
* ``--dc3``: a shot exactly as Digital Curling 3 takes it (:mod:`sim.dc3`): the stone leaves
  the hack with ``--vx``, ``--vy`` and ``--rotation``, on the WCF sheet and FCV1 ice in the
  stepped mode, stones and results in Digital Curling's shot frame.
"""

from __future__ import annotations

import argparse
import math
import pathlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from planning.commands._args import PLOT_SUFFIXES, add_force, add_stones, check_stones, real
from planning.outputs import Outputs
from robots.errors import InvalidParameter, UsageError
from sim.inverse import check_in_play
from sim.multistone import SimulationResult
from sim.params import PAPER_SHEET, PAPER_STONE, WCF_SHEET, WCF_STONE, Sheet, Stone
from sim.throw import Throw

NAME = "shot"
HELP = "simulate one throw from the throw line (or a Digital Curling shot) among given stones"

DEFAULT_SHEET = "paper"
"""The ``--sheet`` of a command given none."""

SHEETS: dict[str, tuple[Sheet, Stone, str]] = {
    "paper": (PAPER_SHEET, PAPER_STONE, "paper"),
    "wcf": (WCF_SHEET, WCF_STONE, "wcf"),
}
"""``--sheet`` choices: the sheet, its stone and its default ``--ice``."""

ROTATION_RAD_S = {"ccw": math.pi / 2, "cw": -math.pi / 2}
"""``--rotation``: Digital Curling's two spins [rad/s] (counter-clockwise curls left)."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``curlbot shot``'s options to ``p``: the throw (``--y0``, ``--speed``, ``--heading``,
    ``--spin`` or ``--rotation``), ``--sheet``, ``--ice``, the layout (``--stone``), the Digital
    Curling mode (``--dc3``, ``--vx``, ``--vy``), ``--plot`` and ``--force``."""

    p.add_argument("--y0", type=real, help="release y on the throw line [m] (required)")
    p.add_argument("--speed", type=real, help="release speed U0 [m/s] (required)")
    p.add_argument("--heading", type=real, help="release heading phi0 [rad] (required)")
    add_conditions(p)
    add_stones(p, "a resting stone")
    p.add_argument(
        "--dc3",
        action="store_true",
        help="take a Digital Curling 3 shot: --vx, --vy, --rotation; stones in its shot frame",
    )
    p.add_argument("--vx", type=real, help="with --dc3: shot velocity x [m/s] (to the right)")
    p.add_argument("--vy", type=real, help="with --dc3: shot velocity y [m/s] (down the sheet)")
    p.add_argument("--plot", metavar="FILE.png", help="draw the sheet, paths and rest positions")
    add_force(p)


def add_conditions(p: argparse.ArgumentParser) -> None:
    """The throw's spin (``--spin`` or ``--rotation``), ``--sheet`` and ``--ice``, the same in
    every command that throws."""
    from sim.ice import ICE_MODELS

    spin = p.add_mutually_exclusive_group()
    spin.add_argument(
        "--spin", type=real, default=None, help="release spin omega0 [rad/s], ccw > 0 (default 0)"
    )
    spin.add_argument(
        "--rotation", choices=sorted(ROTATION_RAD_S), help="spin of +-pi/2 rad/s: ccw or cw"
    )
    p.add_argument("--sheet", choices=sorted(SHEETS), help=f"sheet (default: {DEFAULT_SHEET})")
    p.add_argument(
        "--ice",
        choices=sorted(ICE_MODELS),
        help="ice model (default: the sheet's own: paper on paper, wcf on wcf)",
    )


def sheet_of(args: argparse.Namespace) -> str:
    """The ``--sheet`` name ``args`` ask for (:data:`DEFAULT_SHEET` unless given)."""
    return DEFAULT_SHEET if args.sheet is None else args.sheet


def spin_of(args: argparse.Namespace) -> float:
    """The release spin [rad/s] ``args`` ask for: ``--rotation``'s, ``--spin`` or 0."""
    if args.rotation is not None:
        return ROTATION_RAD_S[args.rotation]
    return 0.0 if args.spin is None else args.spin


def run(args: argparse.Namespace) -> ShotResult | Dc3ShotResult:
    """Simulate the throw of ``args`` among the ``--stone`` layout.

    Returns:
        A :class:`ShotResult` (sheet frame), or with ``--dc3`` a :class:`Dc3ShotResult`
        (Digital Curling's shot frame).

    Raises:
        UsageError: Options that contradict each other or are missing, or a ``--stone`` off
            the sheet or overlapping another.
        OutputError: The ``--plot`` file cannot be written (or exists, without ``--force``).
        InvalidParameter: The throw is invalid or its release is not in play.
    """
    if args.dc3:
        return _dc3_shot(args)
    missing = [f"--{n}" for n in ("y0", "speed", "heading") if getattr(args, n) is None]
    if missing:
        raise UsageError(f"the throw needs {', '.join(missing)} (or use --dc3 with --vx, --vy)")
    if args.vx is not None or args.vy is not None:
        raise UsageError("--vx and --vy give a Digital Curling shot: add --dc3")
    sheet, stone, _ = SHEETS[sheet_of(args)]
    check_stones(args.stone, sheet, stone)
    with Outputs(force=args.force) as outputs:
        plot = None if args.plot is None else outputs.claim(args.plot, "plot", PLOT_SUFFIXES)
        result = _shot(args, outputs, plot)
        outputs.commit()
    return result


@dataclass(frozen=True)
class ShotResult:
    """One simulated throw among the given stones.

    Attributes:
        throw: The throw simulated.
        result: The exact simulation (thrown stone first, then the stones as given).
        sheet: The ``--sheet`` name.
        ice: The ice model's name.
        plot: The sheet plot written, if any.
    """

    throw: Throw
    result: SimulationResult
    sheet: str = "paper"
    ice: str = "paper"
    plot: pathlib.Path | None = None
    exit_status: int = 0

    def as_json(self) -> dict[str, Any]:
        """``throw``, ``sheet``, ``ice``, ``final`` [m], ``in_play``, ``collisions``,
        ``rest_time_s`` [s] and, with a plot, ``plot``."""
        r = self.result
        out: dict[str, Any] = {
            "throw": self.throw.as_dict(),
            "sheet": self.sheet,
            "ice": self.ice,
            "final": r.final_xy.tolist(),
            "in_play": [bool(b) for b in r.in_play],
            "collisions": len(r.events),
            "rest_time_s": float(r.rest_time_s),
        }
        if self.plot is not None:
            out["plot"] = str(self.plot)
        return out

    def as_text(self) -> str:
        """The collision count and rest time, one line per stone, and the plot's path."""
        r = self.result
        lines = [
            f"{len(r.events)} collision(s); at rest after {float(r.rest_time_s):.2f} s "
            f"({self.sheet} sheet, {self.ice} ice)"
        ]
        for i, ((x, y), alive) in enumerate(zip(r.final_xy, r.in_play, strict=True)):
            who = "thrown" if i == 0 else f"stone {i}"
            lines.append(f"  {who:8s} ({x:.4f}, {y:.4f}) m {'in play' if alive else 'OUT'}")
        if self.plot is not None:
            lines.append(f"plot: {self.plot}")
        return "\n".join(lines)


def _shot(args: argparse.Namespace, outputs: Outputs, plot: pathlib.Path | None) -> ShotResult:
    from sim.ice import get_ice
    from sim.multistone import simulate_throw

    name = sheet_of(args)
    sheet, stone, default_ice = SHEETS[name]
    ice_name = default_ice if args.ice is None else args.ice
    throw = Throw(sheet.throw_line_m, args.y0, args.speed, args.heading, spin_of(args))
    check_in_play("release (--y0)", throw.x0, throw.y0, sheet, stone)
    layout = np.array([(s.x, s.y) for s in args.stone], dtype=float).reshape(-1, 2)
    result = simulate_throw(throw, layout, sheet, stone, ice=get_ice(ice_name))
    if plot is not None:
        from sim.plot import plot_shot

        times = np.linspace(0.0, float(result.rest_time_s), 400)
        samples = result.sample(times)
        starts = np.vstack([[throw.x0, throw.y0], layout])
        title = (
            f"y0 = {throw.y0:.3f} m, U0 = {throw.speed:.3f} m/s, phi0 = {throw.heading:.4f} rad, "
            f"omega0 = {throw.spin:.3f} rad/s, {len(result.events)} collision(s)"
        )
        plot_shot(
            str(outputs.stage(plot)),
            result.final_xy,
            result.in_play,
            teams=["own"] + [s.team for s in args.stone],
            paths=[samples[:, i] for i in range(samples.shape[1])],
            starts_xy=starts,
            title=title,
            sheet=sheet,
            stone=stone,
        )
    return ShotResult(throw, result, name, ice_name, plot)


@dataclass(frozen=True)
class Dc3ShotResult:
    """A Digital Curling 3 shot, in its shot frame (origin at the hack, +y down the sheet).

    Attributes:
        vx, vy: The shot velocity [m/s].
        rotation: ``"ccw"`` or ``"cw"``.
        final: (1 + M, 2) rest positions [m], the thrown stone first; NaN when out of play.
        in_play: (1 + M,) flags.
    """

    vx: float
    vy: float
    rotation: str
    final: np.ndarray
    in_play: np.ndarray
    exit_status: int = 0

    def as_json(self) -> dict[str, Any]:
        """``{"final": [{"x", "y", "in_play"}, ...]}``: the thrown stone first, ``x`` and ``y``
        null when out of play."""
        stones = []
        for (x, y), alive in zip(self.final, self.in_play, strict=True):
            stones.append(
                {
                    "x": float(x) if alive else None,
                    "y": float(y) if alive else None,
                    "in_play": bool(alive),
                }
            )
        return {"final": stones}

    def as_text(self) -> str:
        """One line per stone, in Digital Curling's shot frame."""
        lines = [f"Digital Curling shot vx = {self.vx:g}, vy = {self.vy:g} m/s, {self.rotation}"]
        for i, ((x, y), alive) in enumerate(zip(self.final, self.in_play, strict=True)):
            who = "thrown" if i == 0 else f"stone {i}"
            where = f"({x:.5f}, {y:.5f}) m" if alive else "OUT"
            lines.append(f"  {who:8s} {where}")
        return "\n".join(lines)


def _dc3_shot(args: argparse.Namespace) -> Dc3ShotResult:
    """A shot as Digital Curling 3 takes it (:func:`sim.dc3.simulate_shots`, stepped mode)."""
    from sim.dc3 import simulate_shots

    conflicting = [
        f"--{n.replace('_', '-')}"
        for n in ("y0", "speed", "heading", "spin", "ice", "plot")
        if getattr(args, n) is not None
    ]
    if args.sheet is not None:
        conflicting.append("--sheet")
    if conflicting:
        raise UsageError(
            f"--dc3 takes the shot as Digital Curling does (WCF sheet, fcv1 ice, from the hack): "
            f"drop {', '.join(conflicting)}"
        )
    missing = [n for n in ("--vx", "--vy", "--rotation") if getattr(args, n[2:]) is None]
    if missing:
        raise UsageError(f"--dc3 needs {', '.join(missing)}")
    layout = np.array([(s.x, s.y) for s in args.stone], dtype=float).reshape(-1, 2)
    try:
        shots = simulate_shots(args.vx, args.vy, args.rotation == "ccw", layout, mode="stepped")
    except InvalidParameter as e:
        if not e.name.startswith("layout_xy["):
            raise
        k = int(e.name[len("layout_xy[") : -1])
        s = args.stone[k]
        raise UsageError(
            f"--stone {k + 1} ({s.x:g}, {s.y:g}) is off Digital Curling's sheet (its shot frame): "
            f"expected {e.bound}"
        ) from e
    return Dc3ShotResult(args.vx, args.vy, args.rotation, shots.positions[0], shots.in_play[0])
