"""Tests of sim.view_meshcat: the robot-on-the-sheet scene and its standalone HTML export."""

from __future__ import annotations

import base64
import re
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("meshcat")
import umsgpack  # noqa: E402  (a meshcat dependency)

from robots.errors import InvalidParameter  # noqa: E402
from sim.params import PAPER_SHEET, PAPER_STONE  # noqa: E402
from sim.view_meshcat import (  # noqa: E402
    ICE_APRON_M,
    default_base_pose,
    export_robot_scene_html,
    open_robot_scene,
)

STONES = [(9.4, 0.1), (8.9, -0.3)]


@pytest.fixture(scope="module")
def html(tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("view") / "robot.html"
    assert export_robot_scene_html(path, STONES) == path
    return path.read_text(encoding="utf-8")


def _commands(html: str) -> list[dict]:
    """The meshcat commands embedded in the static HTML, decoded."""
    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([^"]+)"\)', html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def _translations(html: str) -> dict[str, np.ndarray]:
    out = {}
    for c in _commands(html):
        if c["type"] == "set_transform":
            matrix = (
                np.frombuffer(c["matrix"], dtype=np.float32)
                if isinstance(c["matrix"], bytes)
                else np.asarray(c["matrix"], dtype=float)
            )
            out[c["path"]] = np.asarray(matrix, dtype=float).reshape(4, 4).T[:3, 3]
    return out


def test_html_is_standalone(html):
    """The HTML embeds the three.js viewer bundle and loads no script from the network."""
    assert html.lstrip().startswith("<!DOCTYPE html>")
    assert "MeshCat.Viewer" in html
    assert not re.search(r"<script[^>]+src=", html)
    assert "http://" not in html.split("<script>", 1)[0]


def test_scene_has_the_sheet_the_stones_and_the_robot(html):
    """The scene holds the ice, the house rings, each given stone, and the robot's visuals."""
    paths = {c["path"] for c in _commands(html) if c["type"] == "set_object"}
    assert "/meshcat/sheet/ice" in paths
    assert {f"/meshcat/sheet/house/ring_{k}" for k in range(4)} <= paths
    assert {f"/meshcat/stones/{k}/body" for k in range(len(STONES))} <= paths
    robot = [p for p in paths if p.startswith("/meshcat/curlbot/visuals/")]
    assert any("scout_base_link" in p for p in robot)
    assert any("held_stone" in p for p in robot)
    assert sum("j2s6s200" in p for p in robot) >= 10


def test_robot_stands_on_the_sheet_holding_the_stone_on_the_start_line(html):
    """The chassis is centred at the default base pose above the ice, its wheels touch the ice
    (centres one radius up), and the held stone is on the start line at l_b-h ahead."""
    where = _translations(html)
    x0, y0, _ = default_base_pose(PAPER_SHEET)
    chassis = next(v for p, v in where.items() if "visuals/scout_base_link_0" in p)
    np.testing.assert_allclose(chassis, [x0, y0, 0.1725], atol=1e-6)
    wheels = [v for p, v in where.items() if re.search(r"visuals/wheel_\w+_\d$", p)]
    assert len(wheels) == 4
    np.testing.assert_allclose([w[2] for w in wheels], 0.0875, atol=1e-6)
    stone = next(v for p, v in where.items() if p.endswith("visuals/held_stone"))
    np.testing.assert_allclose(stone[:2], [PAPER_SHEET.start_line_m, 0.0], atol=1e-6)
    assert 0.0 < stone[2] < 0.1
    footprint = [w[0] for w in wheels]
    assert -ICE_APRON_M < min(footprint) - 0.0875 and max(footprint) + 0.0875 < 1.0  # on the ice
    ice = next(c for c in _commands(html) if c["path"] == "/meshcat/sheet/ice")
    length = ice["object"]["geometries"][0]["width"]  # meshcat Box: width along x
    np.testing.assert_allclose(
        where["/meshcat/sheet/ice"][0] - 0.5 * length, -ICE_APRON_M, atol=1e-6
    )


def test_resting_stones_are_drawn_where_given(html):
    """Each stone body is centred over its (x, y), radius PAPER_STONE's, on the ice."""
    where = _translations(html)
    for k, (x, y) in enumerate(STONES):
        np.testing.assert_allclose(where[f"/meshcat/stones/{k}/body"][:2], [x, y], atol=1e-6)
    objects = {c["path"]: c for c in _commands(html) if c["type"] == "set_object"}
    geometry = objects["/meshcat/stones/0/body"]["object"]["geometries"][0]
    assert geometry["radiusTop"] == pytest.approx(PAPER_STONE.radius_m)


def test_closing_the_scene_stops_its_server():
    """open_robot_scene starts a meshcat server; closing the scene ends that process."""
    scene = open_robot_scene()
    proc = scene.viewer.window.server_proc
    assert proc.poll() is None
    scene.close()
    assert proc.poll() is not None


def test_bad_stones_and_paths_are_refused(tmp_path):
    """Non-finite stone positions and a missing output directory raise InvalidParameter."""
    with pytest.raises(InvalidParameter, match="stones_xy"):
        export_robot_scene_html(tmp_path / "a.html", [(float("nan"), 0.0)])
    with pytest.raises(InvalidParameter, match="an existing directory"):
        export_robot_scene_html(tmp_path / "missing" / "a.html")


def test_import_sim_stays_light():
    """`import sim` and `import sim.view_meshcat` load neither meshcat nor Pinocchio."""
    code = (
        "import sim, sim.view_meshcat, sys; "
        "print(sorted({'meshcat', 'pinocchio'} & set(sys.modules)))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
