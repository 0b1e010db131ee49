"""Tests of ``curlbot robot``: its JSON against robots/README.md and against independent sources."""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from planning.cli import main
from robots.assets import kinova_urdf_path, scout_mini_urdf_path
from robots.params import PAPER_ROBOT, WHEEL_NAMES
from sim.params import PAPER_STONE

README = Path(__file__).resolve().parents[3] / "robots" / "README.md"


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    status = main(["robot", *argv])
    out = capsys.readouterr()
    return status, out.out, out.err


@pytest.fixture(scope="module")
def result():
    import io
    from contextlib import redirect_stdout

    buffer = io.StringIO()
    with redirect_stdout(buffer):
        assert main(["robot", "--json"]) == 0
    return json.loads(buffer.getvalue())


def _readme_table() -> dict[str, tuple[list[float], int]]:
    """Rows between <!-- robot-table --> and <!-- /robot-table -->: name -> (numbers, decimals)."""
    text = README.read_text(encoding="utf-8")
    block = text.split("<!-- robot-table -->", 1)[1].split("<!-- /robot-table -->", 1)[0]
    rows = {}
    for line in block.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 2 or cells[0] in ("field", "---"):
            continue
        numbers = [x.strip() for x in cells[1].split(",")]
        decimals = max(len(x.partition(".")[2]) for x in numbers)
        rows[cells[0]] = ([float(x) for x in numbers], decimals)
    return rows


def _urdf_mass(path: Path) -> float:
    return sum(float(m.get("value")) for m in ET.parse(path).getroot().iter("mass"))


def test_json_is_one_object_with_the_required_fields(capsys):
    """`curlbot robot --json` prints exactly one JSON object with the fields of docs/design.md
    section 8."""
    status, out, _ = _run(capsys, "--json")
    assert status == 0
    data = json.loads(out)
    assert out.count("\n") == 1
    for key in ("total_mass_kg", "wheel_positions_in_base", "handle_position_in_base"):
        assert key in data
    assert np.shape(data["wheel_positions_in_base"]) == (4, 3)
    assert np.shape(data["handle_position_in_base"]) == (3,)


def test_readme_table_matches_the_command(result):
    """Every row of robots/README.md's table equals the command's value (to its rounding)."""
    table = _readme_table()
    assert len(table) >= 19
    for key, (values, decimals) in table.items():
        match = re.fullmatch(r"(\w+)\[(\w+)\]", key)
        if match:
            got = result[match.group(1)][result["wheel_names"].index(match.group(2))]
        else:
            got = result[key]
        # The README rounds to its printed decimals (at least 4 where it prints fewer).
        atol = 0.5 * 10.0 ** -max(decimals, 4) + 1e-12
        np.testing.assert_allclose(np.ravel(got), values, rtol=0, atol=atol, err_msg=key)


def test_masses_are_the_urdf_masses(result):
    """Masses: base and arm are the sums of their URDF masses; the stone is PAPER_STONE's."""
    base, arm = _urdf_mass(scout_mini_urdf_path()), _urdf_mass(kinova_urdf_path())
    assert result["base_mass_kg"] == pytest.approx(base, abs=1e-9)
    assert result["arm_mass_kg"] == pytest.approx(arm, abs=1e-9)
    assert result["total_mass_kg"] == pytest.approx(base + arm, abs=1e-9)
    assert result["total_mass_with_stone_kg"] == pytest.approx(
        base + arm + PAPER_STONE.mass_kg, abs=1e-9
    )


def test_wheels_sit_at_half_the_table_1_tracks(result):
    """Wheel centres are at (±l_mobile/2, ±w_mobile/2, r), r from the URDF; contacts at z = 0."""
    root = ET.parse(scout_mini_urdf_path()).getroot()
    radius = float(next(root.iter("cylinder")).get("radius"))
    assert result["wheel_names"] == list(WHEEL_NAMES)
    for name, centre, contact in zip(
        WHEEL_NAMES,
        result["wheel_positions_in_base"],
        result["wheel_contact_points_in_base"],
        strict=True,
    ):
        sx = 1.0 if name.startswith("front") else -1.0
        sy = 1.0 if name.endswith("left") else -1.0
        np.testing.assert_allclose(centre, [sx * 0.45 / 2, sy * 0.43 / 2, radius], atol=1e-12)
        np.testing.assert_allclose(contact, [sx * 0.45 / 2, sy * 0.43 / 2, 0.0], atol=1e-12)


def test_handle_is_l_bh_ahead_at_handle_height(result):
    """The grasp's handle is l_b-h = 0.4 m ahead of the base centre at the spec's handle height."""
    np.testing.assert_allclose(
        result["handle_position_in_base"], [0.4, 0.0, PAPER_ROBOT.handle_height_m], atol=1e-6
    )
    np.testing.assert_allclose(result["stone_center_in_base"], [0.4, 0.0, 0.0], atol=1e-6)


def test_text_output_lists_the_wheels(capsys):
    """Without --json the command prints a readable summary naming each wheel."""
    status, out, _ = _run(capsys)
    assert status == 0
    for name in WHEEL_NAMES:
        assert name in out
    assert "handle (grasp) (+0.4000, +0.0000, +0.1200) m" in out


def test_unwritable_html_path_is_a_one_line_error(capsys, tmp_path):
    """--html into a missing directory exits 2 with one `error:` line and nothing on stdout."""
    status, out, err = _run(capsys, "--json", "--html", str(tmp_path / "missing" / "robot.html"))
    assert status == 2
    assert out == ""
    assert err.startswith("error: cannot write ") and err.count("\n") == 1
    assert "does not exist" in err
