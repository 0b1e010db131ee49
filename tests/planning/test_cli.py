"""The CLI contract (docs/design.md, section 8): --json prints one object; bad input prints one line
``error: ...`` on stderr and exits non-zero, without a traceback."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from planning.cli import main
from sim.model import glide_end


def run_cli(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_aim_draw_json_lands_on_target(capsys):
    """``aim --target`` prints x0, y0, speed, heading of a throw that stops on the target."""
    code, out, err = run_cli(capsys, "aim", "--target", "9.4", "0.2", "--y0", "-0.1", "--json")
    assert code == 0 and err == ""
    result = json.loads(out)
    assert set(result) >= {"x0", "y0", "speed", "heading"}
    x, y = glide_end(result["x0"], result["y0"], result["speed"], result["heading"])
    assert math.hypot(x - 9.4, y - 0.2) < 1e-9


def test_aim_hit_json(capsys):
    """``aim --hit`` prints the throw and the branch taken."""
    code, out, _ = run_cli(
        capsys,
        "aim",
        "--hit",
        "9.2",
        "0.1",
        "--thrown-goal",
        "9.2596",
        "-0.6159",
        "--struck-travel",
        "5.1",
        "--json",
    )
    assert code == 0
    assert set(json.loads(out)) >= {"x0", "y0", "speed", "heading", "branch"}


BAD = [
    (["aim", "--target", "9.4", "nan"], "expected a finite number"),
    (["aim", "--target", "9.4", "inf"], "expected a finite number"),
    (["aim", "--target", "11.5", "0"], "target x = 11.5"),
    (["aim", "--target", "9.4", "0.9"], "target y = 0.9"),
    (["aim"], "give exactly one of --target"),
    (
        ["aim", "--hit", "9.0", "0.0", "--thrown-goal", "9.05", "0.0", "--struck-travel", "1"],
        "closer than two radii",
    ),
    (
        ["aim", "--hit", "9.0", "0.0", "--thrown-goal", "9.3", "0.3", "--struck-travel", "-1"],
        "struck_travel = -1.0",
    ),
    (["aim", "--target", "x", "0"], "expected a number but got 'x'"),
    (["nosuchcommand"], "invalid choice"),
]


@pytest.mark.parametrize("argv, text", BAD)
def test_bad_input_is_one_error_line(capsys, argv, text):
    """Each bad input exits non-zero with exactly one ``error: ...`` line naming the problem."""
    try:
        code = main(argv)
    except SystemExit as e:  # argparse errors
        code = e.code
    out = capsys.readouterr()
    assert code != 0
    lines = out.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and text in lines[0]
    assert out.out == ""


def test_console_script_prints_no_traceback():
    """Through the installed console script, a bad value gives one line and status 2."""
    proc = subprocess.run(
        [sys.executable, "-m", "planning.cli", "aim", "--target", "9.4", "5"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2
    assert proc.stderr.startswith("error: ") and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_shot_json_lists_thrown_stone_first(capsys, tmp_path):
    """``shot --json`` gives final positions (thrown first), in-play flags and the collision
    count; ``--plot`` writes a PNG image."""
    png = tmp_path / "shot.png"
    code, out, _ = run_cli(
        capsys,
        "shot",
        "--y0",
        "0",
        "--speed",
        "1.3",
        "--heading",
        "0.005",
        "--stone",
        "9.2,0.1",
        "--stone",
        "9.6,-0.2",
        "--plot",
        str(png),
        "--json",
    )
    assert code == 0
    result = json.loads(out)
    assert len(result["final"]) == 3 and len(result["in_play"]) == 3
    assert result["collisions"] == 1
    assert result["final"][2] == [9.6, -0.2]  # untouched stone stays put
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000


@pytest.mark.parametrize(
    "argv, text",
    [
        (["shot", "--y0", "0", "--speed", "-1", "--heading", "0"], "speed"),
        (
            [
                "shot",
                "--y0",
                "0",
                "--speed",
                "1",
                "--heading",
                "0",
                "--stone",
                "9.4,0",
                "--stone",
                "9.45,0",
            ],
            "overlap",
        ),
        (["shot", "--y0", "0", "--speed", "1", "--heading", "0", "--stone", "9.4"], "expected X,Y"),
        (["shot", "--y0", "3", "--speed", "1", "--heading", "0"], "release"),
    ],
)
def test_shot_bad_input(capsys, argv, text):
    """Bad shot input: one ``error:`` line that names the problem, non-zero status."""
    try:
        code = main(argv)
    except SystemExit as e:
        code = e.code
    err = capsys.readouterr().err.strip().splitlines()
    assert code != 0 and len(err) == 1 and err[0].startswith("error: ") and text in err[0]
