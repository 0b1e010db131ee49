"""What a CLI command returns: a typed result that renders itself as text or as JSON.

Every ``run(args)`` of :mod:`planning.commands` returns an object meeting
:class:`CommandResult`; :func:`planning.cli.main` prints ``as_text()`` or, with ``--json``,
``as_json()`` as one JSON object, and exits with ``exit_status`` (0 for a result; a command whose
result is a failed check, such as a failed verdict, sets another code). Commands compose by
calling each other's functions and reading these objects' attributes, never a dict by key.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

__all__ = ["CommandResult"]


@runtime_checkable
class CommandResult(Protocol):
    """A command's result (see the module docstring)."""

    @property
    def exit_status(self) -> int:
        """The process exit status this result stands for (0: success)."""
        ...

    def as_json(self) -> dict[str, Any]:
        """The result as one JSON object (numpy values allowed; converted by the CLI)."""
        ...

    def as_text(self) -> str:
        """The result for a person to read (empty: print nothing)."""
        ...
