"""What a new user of the CLI meets: progress on stderr (and ``--quiet``), defaults in ``--help``,
no pointer to a viewer that is not running, and ``--no-html`` to skip the large animation."""

from __future__ import annotations

import contextlib
import io
import json

import pytest

from planning.cli import main

BEST = ["best", "--stone", "9.3,0.1,opp", "--stone", "9.6,-0.2,own"]


def run(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(argv))
        except SystemExit as e:  # --help
            code = e.code
    return code, out.getvalue(), err.getvalue()


def test_best_shows_progress_and_quiet_silences_it():
    """``best`` was silent for seconds; it now says what it does on stderr, and --quiet (every
    command has it) removes those lines without changing the result."""
    code, out, err = run(*BEST, "--json")
    assert code == 0
    assert err.startswith("[best] searching the best throw against 2 stone(s)")
    code_quiet, out_quiet, err_quiet = run(*BEST, "--json", "--quiet")
    assert code_quiet == 0 and err_quiet == ""
    assert json.loads(out_quiet)["throw"] == json.loads(out)["throw"]


@pytest.mark.parametrize(
    "command, shown", [("best", ["--seed", "(default: 0)", "(default: 32)"]), ("demo", ["out"])]
)
def test_help_shows_the_defaults(command, shown):
    code, out, _ = run(command, "--help")
    assert code == 0
    text = " ".join(out.split())  # argparse wraps lines
    for fragment in shown:
        assert fragment in text


def test_plan_out_without_html_and_without_a_dead_viewer_url(tmp_path):
    """``plan --out DIR --no-html`` writes the plan file and the plot only, and nothing on stderr
    sends the user to a meshcat URL (the exporter's server is gone when the command ends)."""
    folder = tmp_path / "draw"
    argv = ["plan", "--target", "9.4", "0", "--out", str(folder), "--no-html", "--json"]
    code, out, err = run(*argv)
    assert code == 0, err
    result = json.loads(out)
    assert sorted(p.name for p in folder.iterdir()) == ["plan.npz", "plan.png"]
    assert result["html"] is None
    assert "visualizer" not in err and "http://" not in err


def test_robot_html_does_not_print_a_dead_viewer_url(tmp_path):
    code, _, err = run("robot", "--html", str(tmp_path / "robot.html"), "--json")
    assert code == 0
    assert "visualizer" not in err and "http://" not in err


def test_one_stone_syntax_for_every_command():
    """``--stone X,Y[,TEAM]`` is one syntax: ``shot`` takes a team (validate said "expected X,Y"
    to it), ``best`` takes a stone without one (the opponent's)."""
    code, out, err = run("shot", "--y0=0", "--speed=0.95", "--heading=0", "--stone=9.4,0.1,own")
    assert code == 0, err
    code, out, err = run("best", "--stone=9.4,0.1", "--json", "--quiet")
    assert code == 0, err
    code, out, err = run("shot", "--y0=0", "--speed=1", "--heading=0", "--stone=9.4,0.1,red")
    assert code == 2 and "expected X,Y or X,Y,TEAM with TEAM own or opp" in err


@pytest.mark.parametrize(
    "stones, message",
    [
        (["12,0"], "error: --stone 1 (12, 0) is off the sheet: expected"),
        (["9,0.1", "9.4,0.95"], "error: --stone 2 (9.4, 0.95) is off the sheet: expected"),
        (["9,0", "9,0.05", "8,0"], "error: --stone 1 (9, 0) and --stone 2 (9, 0.05) overlap"),
    ],
)
@pytest.mark.parametrize("command", ["shot", "aim", "best", "plan"])
def test_stone_errors_speak_the_users_terms(command, stones, message):
    """Errors name the --stone as given (from 1; 0 was the thrown stone in the old wording) and
    its position, the same in every command."""
    head = {
        "shot": ["shot", "--y0=0", "--speed=1", "--heading=0"],
        "aim": ["aim", "--target", "9.4", "0"],
        "best": ["best"],
        "plan": ["plan", "--target", "9.4", "0"],
    }[command]
    code, out, err = run(*head, *(f"--stone={s}" for s in stones))
    assert code == 2 and out == ""
    assert err.startswith(message) and err.count("\n") == 1


@pytest.mark.parametrize(
    "argv, value",
    [
        (("shot", "--y0", "0", "--speed", "1", "--heading", "-1e-2"), -0.01),
        (("shot", "--y0", "-.05", "--speed", "1", "--heading", "0"), -0.05),
        (("shot", "--y0", "0", "--speed", "1", "--heading", "0", "--spin", "-1.5E-1"), -0.15),
    ],
)
def test_negative_numbers_are_values(argv, value):
    """A negative number in any notation is an option's value (argparse alone reads ``-1e-2``
    or ``-inf`` as an option and reports it missing)."""
    from planning.cli import build_parser

    args = build_parser().parse_args(list(argv))
    assert value in (args.heading, args.y0, args.spin)


@pytest.mark.parametrize("name", ["-1.npz", "-x.npz", "-inf.npz"])
def test_a_file_name_that_starts_with_a_dash_is_still_an_option(name):
    """Only numbers (and comma lists that start with one) are taken as values: ``-1.npz`` is
    an unknown option, as argparse has it, one error line and exit 2."""
    code, out, err = run("validate", name)
    assert code == 2 and out == "" and err.startswith("error: ") and err.count("\n") == 1
