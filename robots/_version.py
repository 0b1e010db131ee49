"""The installed distribution's version, read from its metadata (pyproject.toml is the source)."""

from __future__ import annotations

from importlib import metadata

try:
    __version__ = metadata.version("curlbot")
except metadata.PackageNotFoundError:  # a source tree on sys.path that was never installed
    __version__ = "0+unknown"
