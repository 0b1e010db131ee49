"""Progress lines of the CLI on stderr (``[command] message``), silenced by ``--quiet``.

The setting is a context variable that :func:`planning.cli.main` sets for the duration of one
command, so a command calling another's functions (``demo`` calls ``plan`` and ``validate``)
shares it without passing it down.
"""

from __future__ import annotations

import contextlib
import contextvars
import sys
from collections.abc import Iterator

_quiet = contextvars.ContextVar("curlbot_quiet", default=False)


def progress(tag: str, message: str) -> None:
    """Write ``[tag] message`` on stderr unless the current command runs ``--quiet``."""
    if not _quiet.get():
        sys.stderr.write(f"[{tag}] {message}\n")
        sys.stderr.flush()


@contextlib.contextmanager
def quiet(enabled: bool) -> Iterator[None]:
    """Silence (or not) :func:`progress` inside the block."""
    token = _quiet.set(enabled)
    try:
        yield
    finally:
        _quiet.reset(token)
