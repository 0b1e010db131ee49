"""``curlbot shot``: simulate one throw from the throw line among resting stones."""

from __future__ import annotations

import argparse
import pathlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from planning.commands._args import PLOT_SUFFIXES, add_force, add_stones, check_stones, real
from planning.outputs import Outputs
from sim.inverse import check_in_play
from sim.multistone import SimulationResult
from sim.params import PAPER_SHEET, PAPER_STONE
from sim.throw import Throw

NAME = "shot"
HELP = "simulate one throw from (l_throw, Y0) among the given stones"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``curlbot shot``'s options to ``p``: the throw (``--y0``, ``--speed``, ``--heading``),
    the layout (``--stone``), ``--plot`` and ``--force``."""
    p.add_argument("--y0", type=real, required=True, help="release y on the throw line [m]")
    p.add_argument("--speed", type=real, required=True, help="release speed U0 [m/s]")
    p.add_argument("--heading", type=real, required=True, help="release heading phi0 [rad]")
    add_stones(p, "a resting stone")
    p.add_argument("--plot", metavar="FILE.png", help="draw the sheet, paths and rest positions")
    add_force(p)


def run(args: argparse.Namespace) -> ShotResult:
    """Simulate the throw of ``args`` from the throw line among the ``--stone`` layout.

    Returns:
        ``throw``, ``final`` (every stone's rest position [m], the thrown stone first),
        ``in_play``, ``collisions``, ``rest_time_s`` [s] and, with ``--plot``, ``plot`` (its path).

    Raises:
        UsageError: A ``--stone`` is off the sheet or overlaps another.
        OutputError: The ``--plot`` file cannot be written (or exists, without ``--force``).
        InvalidParameter: The throw is invalid or its release is not in play.
    """
    check_stones(args.stone)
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
        plot: The sheet plot written, if any.
    """

    throw: Throw
    result: SimulationResult
    plot: pathlib.Path | None = None
    exit_status: int = 0

    def as_json(self) -> dict[str, Any]:
        """``throw``, ``final`` [m], ``in_play``, ``collisions``, ``rest_time_s`` [s] and, with a
        plot, ``plot``."""
        r = self.result
        out: dict[str, Any] = {
            "throw": self.throw.as_dict(),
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
        lines = [f"{len(r.events)} collision(s); at rest after {float(r.rest_time_s):.2f} s"]
        for i, ((x, y), alive) in enumerate(zip(r.final_xy, r.in_play, strict=True)):
            who = "thrown" if i == 0 else f"stone {i}"
            lines.append(f"  {who:8s} ({x:.4f}, {y:.4f}) m {'in play' if alive else 'OUT'}")
        if self.plot is not None:
            lines.append(f"plot: {self.plot}")
        return "\n".join(lines)


def _shot(args: argparse.Namespace, outputs: Outputs, plot: pathlib.Path | None) -> ShotResult:
    from sim.multistone import simulate_throw

    throw = Throw(PAPER_SHEET.throw_line_m, args.y0, args.speed, args.heading)
    check_in_play("release (--y0)", throw.x0, throw.y0, PAPER_SHEET, PAPER_STONE)
    layout = np.array([(s.x, s.y) for s in args.stone], dtype=float).reshape(-1, 2)
    result = simulate_throw(throw, layout)
    if plot is not None:
        from sim.plot import plot_shot

        times = np.linspace(0.0, float(result.rest_time_s), 400)
        samples = result.sample(times)
        starts = np.vstack([[throw.x0, throw.y0], layout])
        title = (
            f"y0 = {throw.y0:.3f} m, U0 = {throw.speed:.3f} m/s, "
            f"phi0 = {throw.heading:.4f} rad, {len(result.events)} collision(s)"
        )
        plot_shot(
            str(outputs.stage(plot)),
            result.final_xy,
            result.in_play,
            teams=["own"] + [s.team for s in args.stone],
            paths=[samples[:, i] for i in range(samples.shape[1])],
            starts_xy=starts,
            title=title,
        )
    return ShotResult(throw, result, plot)
