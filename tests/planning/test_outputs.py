"""Atomic outputs (planning.outputs): every output is checked before the work, written under a
temporary name and renamed only when the whole command succeeded; existing files are refused
without ``--force``; the JSON names the paths actually written."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys

import pytest

import planning.commands.validate
from planning.cli import main
from planning.outputs import Outputs
from robots.errors import CurlbotError, OutputError

SHOT = ["shot", "--y0", "0", "--speed", "0.95", "--heading", "0", "--stone", "9.4,0.1"]


def run_cli(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def listing(folder: pathlib.Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_a_name_without_suffix_gets_it_and_the_json_names_it(capsys, tmp_path):
    """``--plot noext`` writes noext.png and the JSON reports noext.png (it reported ``noext``)."""
    code, out, err = run_cli(capsys, *SHOT, "--plot", str(tmp_path / "noext"), "--json")
    assert code == 0, err
    reported = json.loads(out)["plot"]
    assert reported == str(tmp_path / "noext.png")
    assert listing(tmp_path) == ["noext.png"]
    assert pathlib.Path(reported).read_bytes().startswith(b"\x89PNG")


def test_an_existing_file_is_refused_without_force_and_kept(capsys, tmp_path):
    """An existing output is an error before the work (its bytes untouched); --force replaces it."""
    target = tmp_path / "sheet.png"
    target.write_bytes(b"precious")
    code, out, err = run_cli(capsys, *SHOT, "--plot", str(target))
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "exists (pass --force" in err
    assert target.read_bytes() == b"precious"
    code, out, err = run_cli(capsys, *SHOT, "--plot", str(target), "--force")
    assert code == 0, err
    assert target.read_bytes().startswith(b"\x89PNG")
    assert listing(tmp_path) == ["sheet.png"]


def test_a_bad_plot_suffix_fails_before_planning_and_leaves_nothing(capsys, tmp_path, monkeypatch):
    """``plan --out E1 --plot bad.xyz`` kept E1/plan.npz after exiting 2; now it stops before
    the optimiser runs and removes the folder it created."""
    import planning.plan

    def no_planning(*args, **kwargs):
        raise AssertionError("the planner ran although an output was invalid")

    monkeypatch.setattr(planning.plan, "plan_throw", no_planning)
    folder = tmp_path / "E1"
    argv = ["plan", "--target", "9.4", "0", "--out", str(folder), "--plot", str(tmp_path / "b.xyz")]
    code, out, err = run_cli(capsys, *argv)
    assert code == 2 and out == ""
    errors = [line for line in err.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "not .xyz" in errors[0]
    assert not folder.exists()
    assert listing(tmp_path) == []


def test_validate_checks_its_output_before_the_drake_run(capsys, tmp_path, monkeypatch):
    """``validate --html /nonexistent/x.html`` lost a whole Drake run; now the plan file is not
    even read before the refusal."""

    def no_run(*args, **kwargs):
        raise AssertionError("the validation ran although its output cannot be written")

    monkeypatch.setattr(planning.commands.validate, "validate_and_write", no_run)
    code, out, err = run_cli(capsys, "validate", "plan.npz", "--html", "/nonexistent/x.html")
    assert code == 2 and out == ""
    assert err.startswith("error: cannot write '/nonexistent/x.html'") and err.count("\n") == 1


def test_a_failing_demo_leaves_no_file_behind(capsys, tmp_path, monkeypatch):
    """The demo wrote plan.npz, plan.html and plan.png, then failed in Drake and left them without
    report.json; now a failure at step 3 removes every staged file and the folder it made."""

    def drake_fails(*args, **kwargs):
        raise CurlbotError("Drake is unavailable")

    monkeypatch.setattr(planning.commands.validate, "validate_and_write", drake_fails)
    folder = tmp_path / "demo"
    code, out, err = run_cli(capsys, "demo", "--out", str(folder))
    assert code == 2 and out == ""
    assert "error: Drake is unavailable" in err
    assert not folder.exists()


def test_a_write_cut_by_a_file_size_limit_leaves_no_partial_file(tmp_path):
    """Under a 20 kB file-size limit the PNG cannot be written: the command exits 2 with one
    error line, and neither the final name nor a temporary one is left."""
    script = (
        "import resource, signal, sys\n"
        "signal.signal(signal.SIGXFSZ, signal.SIG_IGN)\n"
        "resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))\n"
        "from planning.cli import main\n"
        "sys.exit(main(sys.argv[1:]))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", script, *SHOT, "--plot", str(tmp_path / "p.png")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("error: ") and proc.stderr.count("\n") == 1
    assert listing(tmp_path) == []


def test_outputs_publish_together_or_not_at_all(tmp_path):
    """Staged files appear under their final names only at commit; an exception in the block
    removes them and the folders the set created; a second claim of a name is refused."""
    with pytest.raises(RuntimeError), Outputs() as outputs:
        folder = outputs.folder(tmp_path / "a" / "b")
        first = outputs.claim(folder / "x.json", "report", (".json",))
        outputs.stage(first).write_text("{}")
        with pytest.raises(OutputError, match="already the report output"):
            outputs.claim(folder / "x.json", "copy", (".json",))
        assert listing(folder) != [] and not first.exists()
        raise RuntimeError("the work failed")
    assert listing(tmp_path) == []

    with Outputs() as outputs:
        folder = outputs.folder(tmp_path / "c")
        first = outputs.claim(folder / "x", "report", (".json",))
        outputs.stage(first).write_text("{}")
        assert outputs.commit() == [str(folder / "x.json")]
    assert listing(folder) == ["x.json"]


def test_an_unwritable_directory_is_refused(tmp_path):
    """A folder without write permission is an OutputError at the claim (skipped as root, who
    may write anywhere)."""
    if os.geteuid() == 0:
        pytest.skip("root may write into a read-only folder")
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        with pytest.raises(OutputError, match="not writable"):
            Outputs().claim(folder / "x.png", "plot", (".png",))
    finally:
        folder.chmod(0o700)
