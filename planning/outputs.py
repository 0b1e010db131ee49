"""The files a command writes: checked before the work, written under temporary names, published
together.

A command that writes files first *claims* each output (:meth:`Outputs.claim`): the name gets its
expected suffix, its folder must exist and be writable, and an existing file is refused unless
overwriting was asked for (``--force``). All of this happens before minutes of planning or
simulation, so a typo costs milliseconds. The writers then write to a temporary name in the same
folder (:meth:`Outputs.stage`); :meth:`Outputs.commit` renames every staged file to its final
name (``os.replace``, atomic on one file system) only when the whole command succeeded. If
anything fails, :meth:`Outputs.discard` (or leaving the ``with`` block by an exception) removes
the temporary files and any folder the command created and left empty: a failed command leaves
nothing half-written behind.

    with Outputs(force=args.force) as outputs:
        png = outputs.claim(args.plot, "plot", (".png", ".pdf", ".svg"))
        ...                               # the long work
        plot_shot(outputs.stage(png), ...)
        outputs.commit()                  # the report then names png, the path written
"""

from __future__ import annotations

import os
import pathlib
import secrets
from types import TracebackType

from robots.errors import OutputError

__all__ = ["Outputs"]


class Outputs:
    """The set of files one command writes (see the module docstring).

    Args:
        force: Overwrite existing files instead of refusing them.
    """

    def __init__(self, *, force: bool = False) -> None:
        self.force = force
        self._claimed: dict[pathlib.Path, str] = {}
        self._staged: dict[pathlib.Path, pathlib.Path] = {}
        self._made: list[pathlib.Path] = []
        self._token = secrets.token_hex(4)

    def folder(self, path: str | os.PathLike) -> pathlib.Path:
        """Create the output folder ``path`` (and its parents) now; removed again by
        :meth:`discard` if the command fails and leaves it empty."""
        folder = pathlib.Path(path)
        if folder.exists() and not folder.is_dir():
            raise OutputError(str(folder), "it exists and is not a directory")
        missing = [p for p in (folder, *folder.parents) if not p.exists()]
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise OutputError(str(folder), e.strerror or str(e)) from e
        self._made.extend(missing)  # deepest first: the order to remove them in
        return folder

    def claim(self, path: str | os.PathLike, what: str, suffixes: tuple[str, ...]) -> pathlib.Path:
        """Check that ``path`` can be written and reserve it; return the final path.

        Args:
            path: The name the user gave.
            what: What the file is, for messages (e.g. ``"plot"``).
            suffixes: Accepted suffixes, the first being the default: a name without a suffix
                gets it appended; a name with another suffix is refused.

        Raises:
            OutputError: if the suffix is not accepted, the folder is missing or not writable,
                the file exists (without ``force``) or is claimed twice.
        """
        final = pathlib.Path(path)
        if final.suffix.lower() not in suffixes:
            if final.suffix:
                raise OutputError(
                    str(final), f"a {what} is {' or '.join(suffixes)}, not {final.suffix}"
                )
            final = final.with_name(final.name + suffixes[0])
        parent = final.parent
        if not parent.is_dir():
            raise OutputError(str(final), f"its directory does not exist ({str(parent)!r})")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise OutputError(str(final), f"its directory is not writable ({str(parent)!r})")
        if final.is_dir():
            raise OutputError(str(final), "it is a directory")
        if final.exists() and not self.force:
            raise OutputError(str(final), "it exists (pass --force to overwrite it)")
        key = final.resolve()
        if key in self._claimed:
            raise OutputError(str(final), f"it is already the {self._claimed[key]} output")
        self._claimed[key] = what
        return final

    def stage(self, final: pathlib.Path) -> pathlib.Path:
        """The temporary name to write the claimed ``final`` under (same folder and suffix)."""
        if final.resolve() not in self._claimed:
            raise OutputError(str(final), "it was not claimed before the work")
        temp = final.with_name(f".{final.stem}.{self._token}.partial{final.suffix}")
        self._staged[final] = temp
        return temp

    def commit(self) -> list[str]:
        """Rename every staged file to its final name; return the final paths written."""
        written = []
        for final, temp in self._staged.items():
            if not temp.is_file():
                raise OutputError(str(final), "its writer did not produce the file")
            try:
                os.replace(temp, final)
            except OSError as e:
                raise OutputError(str(final), e.strerror or str(e)) from e
            written.append(str(final))
        self._staged.clear()
        self._made.clear()
        return written

    def discard(self) -> None:
        """Remove the staged files and the folders this command created (if left empty)."""
        for temp in self._staged.values():
            temp.unlink(missing_ok=True)
        self._staged.clear()
        for folder in self._made:
            try:
                folder.rmdir()
            except OSError:
                break  # not empty (or not ours to remove): keep it and its parents
        self._made.clear()

    def __enter__(self) -> Outputs:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        self.discard()  # after commit() nothing is left to remove
