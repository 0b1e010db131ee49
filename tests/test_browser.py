"""Every exported HTML scene renders in headless Chromium (a non-blank screenshot).

Needs Debian's ``chromium`` (``.ci/run`` installs it). Without it the tests fail under CI and are
skipped, with the reason shown, elsewhere.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile

import numpy as np
import pytest

# Chromium renders a 20 MB animation page in ~10 s on an idle 2-core machine, several times that
# when the machine is shared; the suite's 120 s limit would fail it for load, not for a hang.
pytestmark = pytest.mark.timeout(600)

CHROMIUM = shutil.which("chromium")
if CHROMIUM is None:
    reason = "Debian's chromium is not installed (apt-get install chromium)"
    if os.environ.get("CI"):
        raise RuntimeError(reason)
    pytest.skip(reason, allow_module_level=True)

FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--window-size=1000,700",
]


def screenshot(url: str, path, budget_ms: int = 8000) -> np.ndarray:
    """Load ``url`` in headless Chromium, screenshot it to ``path``, return its pixels (H, W, C)."""
    import matplotlib.image

    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(
            [
                CHROMIUM,
                *FLAGS,
                f"--user-data-dir={profile}",
                f"--screenshot={path}",
                f"--virtual-time-budget={budget_ms}",
                url,
            ],
            check=True,
            capture_output=True,
            timeout=180,
        )
    return matplotlib.image.imread(str(path))[..., :3]


def dump_dom(url: str, budget_ms: int = 8000) -> str:
    """The page's DOM after its scripts ran, from headless Chromium."""
    with tempfile.TemporaryDirectory() as profile:
        proc = subprocess.run(
            [
                CHROMIUM,
                *FLAGS,
                f"--user-data-dir={profile}",
                f"--virtual-time-budget={budget_ms}",
                "--dump-dom",
                url,
            ],
            check=True,
            capture_output=True,
            text=True,
            timeout=180,
        )
    return proc.stdout


def assert_renders_a_scene(pixels: np.ndarray) -> None:
    """A rendered 3D scene has many colours and structure; a blank or error page has few."""
    quantised = (pixels * 31).astype(int)
    colours = len(np.unique(quantised.reshape(-1, 3), axis=0))
    assert colours > 200, f"only {colours} distinct colours: the page looks blank"
    assert float(pixels.std()) > 0.05


@pytest.mark.parametrize("name", ["plan.html", "drake.html"])
def test_demo_html_renders(demo_run, tmp_path, name):
    """The demo's meshcat animation of the plan and Drake's replay render a scene."""
    _, _, out, _ = demo_run
    pixels = screenshot((out / name).as_uri(), tmp_path / "shot.png")
    assert_renders_a_scene(pixels)


def test_robot_scene_html_renders(tmp_path):
    """``curlbot robot --html`` writes a page that renders the robot on the sheet."""
    from planning.cli import main

    html = tmp_path / "robot.html"
    assert main(["robot", "--html", str(html)]) == 0
    assert_renders_a_scene(screenshot(html.as_uri(), tmp_path / "shot.png"))


def test_studio_page_renders(tmp_path):
    """The studio's live page (Drake meshcat on localhost) renders the sheet and stones."""
    from planning.studio import Studio

    with Studio() as studio:
        assert_renders_a_scene(screenshot(studio.url, tmp_path / "shot.png", budget_ms=5000))
        dom = dump_dom(studio.url, budget_ms=5000)
    assert "Close Controls" in dom  # the control panel (sliders, buttons) is open
    assert "U0 [m/s]" in dom
