"""The ``curlbot`` command line.

Each sub-command lives in its own module under :mod:`planning.commands` and defines

* ``NAME`` and ``HELP``: the sub-command's name and one-line help;
* ``add_arguments(parser)``: its arguments (``--json`` is added for every command);
* ``run(args)``: does the work and returns a typed result
  (:class:`planning.commands._result.CommandResult`): with ``--json`` its ``as_json()`` is
  printed as one JSON object on stdout, otherwise its ``as_text()``; the exit status is its
  ``exit_status``.

Errors derived from :class:`robots.errors.CurlbotError` (and argument errors) print one line
``error: ...`` on stderr and exit with status 2, without a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import json
import re
import sys
from collections.abc import Sequence
from typing import Any

from planning.commands._json import json_safe
from planning.commands._progress import quiet
from robots._version import __version__
from robots.errors import CurlbotError

__all__ = ["main", "COMMANDS"]

COMMANDS = ("shot", "aim", "plan", "validate", "robot", "best", "demo", "studio")
"""Sub-command modules, in the order ``curlbot --help`` lists them."""


class _HelpFormatter(argparse.HelpFormatter):
    """Help that shows each option's default, unless the text already names it."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        default = action.default
        if (
            "default" in text
            or default is None
            or default is False  # a flag (0 and 0.0 are shown)
            or default == []
            or default == argparse.SUPPRESS
            or not action.option_strings
        ):
            return text
        return f"{text} (default: %(default)s)"


_NEGATIVE_VALUE = re.compile(
    r"^-(?:inf(?:inity)?|nan|(?:\d+\.?\d*|\.\d+)(?:e[+-]?\d+)?)(?:,[^,]*)*$", re.IGNORECASE
)
"""An argument that is a negative number, not an option: ``-0.6``, ``-.5``, ``-1e9``, ``-inf``,
``-nan``, or a comma list that starts with one, ``-0.6,0`` (argparse's own test takes only plain
decimals: ``--spin -inf`` would be read as an option missing its value, and ``real`` could not
name the value it refuses). Anything else that starts with a dash (``-1.npz``) is still an
option, as argparse has it."""


class _ArgumentParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one ``error: ...`` line and exit status 2, and
    which reads every negative number as a value (:data:`_NEGATIVE_VALUE`)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_VALUE

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"error: {message}\n")
        raise SystemExit(2)


def _load_commands() -> dict[str, Any]:
    modules = {}
    for name in COMMANDS:
        try:
            modules[name] = importlib.import_module(f"planning.commands.{name}")
        except ModuleNotFoundError as e:
            if e.name != f"planning.commands.{name}":
                raise
    return modules


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``curlbot`` with every available sub-command."""
    parser = _ArgumentParser(prog="curlbot", description="Plan, simulate and check curling throws.")
    parser.add_argument("--version", action="version", version=f"curlbot {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_ArgumentParser)
    sub.required = True
    for name, module in _load_commands().items():
        p = sub.add_parser(
            name, help=module.HELP, description=module.HELP, formatter_class=_HelpFormatter
        )
        p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
        p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
        module.add_arguments(p)
        p.set_defaults(_module=module)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``curlbot`` console script; returns the exit status.

    curlbot's own errors (:class:`robots.errors.CurlbotError`) and the file system's refusals
    (``OSError``: a disk full, a permission lost after the outputs were checked) print one line
    ``error: ...`` and return 2. Any other exception is a bug and propagates with its traceback.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    module = args._module
    try:
        with quiet(args.quiet):
            result = module.run(args)
            payload = json_safe(result.as_json()) if args.json else None
            text = None if args.json else result.as_text()
    except CurlbotError as e:
        sys.stderr.write(f"error: {e}\n")
        return 2
    except OSError as e:
        sys.stderr.write(f"error: {e}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("error: interrupted\n")
        return 130
    if payload is not None:
        sys.stdout.write(json.dumps(payload) + "\n")
    elif text:
        sys.stdout.write(text + "\n")
    return int(result.exit_status)


if __name__ == "__main__":
    sys.exit(main())
