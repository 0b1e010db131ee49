"""``curlbot studio``: the three sliders (y0, U0, phi0) of the paper's section IV."""

from __future__ import annotations

import argparse
import sys

from planning.commands._args import real, stone_xy_team

NAME = "studio"
HELP = "interactive studio in the browser: sliders y0, U0, phi0 (localhost only, behind a check)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--stone",
        action="append",
        type=stone_xy_team,
        default=None,
        metavar="X,Y,TEAM",
        help="a resting stone (default: an embedded layout); repeatable",
    )
    p.add_argument(
        "--duration",
        type=real,
        default=None,
        help="stop after this many seconds (default: until Ctrl-C)",
    )


def run(args: argparse.Namespace) -> dict:
    from planning.studio import DEFAULT_LAYOUT, Studio

    with Studio(args.stone if args.stone is not None else DEFAULT_LAYOUT) as studio:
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
        return {"url": studio.url, "throw": state.throw.as_dict(), "score": state.score}
