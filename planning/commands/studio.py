"""``curlbot studio``: the three sliders (y0, U0, phi0) of the paper's section IV."""

from __future__ import annotations

import argparse
import sys

from planning.commands._args import add_stones, check_stones, real

NAME = "studio"
HELP = "interactive studio in the browser: sliders y0, U0, phi0 (localhost only, behind a check)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_stones(p, "a resting stone (default: an embedded layout)")
    p.add_argument(
        "--duration",
        type=real,
        default=None,
        help="stop after this many seconds (default: until Ctrl-C)",
    )


def run(args: argparse.Namespace) -> dict:
    from planning.studio import DEFAULT_LAYOUT, Studio

    check_stones(args.stone)
    with Studio(args.stone or DEFAULT_LAYOUT) as studio:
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
