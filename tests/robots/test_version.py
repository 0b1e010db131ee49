"""The version has one source (pyproject.toml): the metadata, the packages and ``--version``."""

from __future__ import annotations

import pathlib
import subprocess
import sys
import tomllib
from importlib import metadata

import planning
import robots
import sim

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_every_place_reports_the_pyproject_version():
    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert metadata.version("curlbot") == declared
    assert robots.__version__ == sim.__version__ == planning.__version__ == declared
    proc = subprocess.run(
        [sys.executable, "-m", "planning.cli", "--version"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0 and proc.stdout == f"curlbot {declared}\n"


def test_the_packages_declare_their_types_and_the_licence_is_shipped():
    for package in ("robots", "sim", "planning"):
        assert (ROOT / package / "py.typed").is_file()
    licence = (ROOT / "LICENSE").read_text()
    assert "BSD 3-Clause" in licence
    assert metadata.metadata("curlbot")["License-Expression"] == "BSD-3-Clause"
