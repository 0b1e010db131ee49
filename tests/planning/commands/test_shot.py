"""``curlbot shot``: spin, ice and sheet choices, and Digital Curling's shots in its own frame."""

from __future__ import annotations

import json
import math

import pytest

from planning.cli import main
from sim.ice import FreeGlide, get_ice
from sim.params import WCF_SHEET

DC3_CHECK_SHOT = (-0.50567, 38.356)
"""Digital Curling 3's published rest position of the shot vx = 0.1, vy = 2.4 m/s, ccw."""


def run(capsys, *argv):
    try:
        code = main(list(argv))
    except SystemExit as e:  # argparse: bad usage
        code = e.code
    out = capsys.readouterr()
    return code, out.out, out.err


def dc3_final(capsys, *argv):
    code, out, err = run(capsys, "shot", "--dc3", *argv, "--json")
    assert code == 0 and err == ""
    return json.loads(out)["final"]


def test_the_digital_curling_check_shot_lands_where_digital_curling_says(capsys):
    """Within 1 mm of the published position (printed there to 5 and 3 decimals)."""
    (stone,) = dc3_final(capsys, "--vx", "0.1", "--vy", "2.4", "--rotation", "ccw")
    assert stone["in_play"]
    assert math.hypot(stone["x"] - DC3_CHECK_SHOT[0], stone["y"] - DC3_CHECK_SHOT[1]) < 1e-3


def test_the_mirrored_check_shot_mirrors_exactly(capsys):
    (ccw,) = dc3_final(capsys, "--vx", "0.1", "--vy", "2.4", "--rotation", "ccw")
    (cw,) = dc3_final(capsys, "--vx", "-0.1", "--vy", "2.4", "--rotation", "cw")
    assert (cw["x"], cw["y"]) == (-ccw["x"], ccw["y"])


def test_a_stone_out_of_play_has_null_coordinates_and_the_order_is_kept(capsys):
    """A shot that stops short of the far hog line is out of play; the layout stone follows."""
    short, guard = dc3_final(
        capsys, "--vx", "0", "--vy", "1.5", "--rotation", "cw", "--stone", "0.5,36"
    )
    assert short == {"x": None, "y": None, "in_play": False}
    assert guard == {"x": 0.5, "y": 36.0, "in_play": True}


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (("--vx", "0", "--vy", "4.5", "--rotation", "cw"), "4 m/s"),
        (("--vx", "0", "--vy", "2", "--rotation", "cw", "--y0", "0"), "drop --y0"),
        (("--vx", "0", "--vy", "2", "--rotation", "cw", "--ice", "wcf"), "drop --ice"),
        (("--vx", "0", "--vy", "2", "--rotation", "cw", "--sheet", "paper"), "drop --sheet"),
        (("--vx", "0", "--vy", "2"), "needs --rotation"),
        (("--vx", "0", "--vy", "2", "--rotation", "cw", "--stone", "3,10"), "--stone 1 (3, 10)"),
    ],
)
def test_bad_digital_curling_requests_get_one_error_line(capsys, argv, needle):
    code, out, err = run(capsys, "shot", "--dc3", *argv)
    assert code == 2 and out == ""
    assert err.startswith("error: ") and err.count("\n") == 1 and needle in err


def test_spin_on_the_papers_ice_changes_nothing(capsys):
    """The paper's ice does not curl: a spinning throw rests where the same throw without spin
    does, bit for bit."""
    base = ("shot", "--y0", "0.05", "--speed", "0.95", "--heading", "0.01", "--json")
    _, plain, _ = run(capsys, *base)
    _, spun, _ = run(capsys, *base, "--spin", "1.2")
    assert json.loads(spun)["final"] == json.loads(plain)["final"]
    assert json.loads(spun)["throw"]["spin"] == 1.2


def test_a_draw_on_the_wcf_ice_curls_as_its_glide_says(capsys):
    """ccw curls to the left (+y) by the glide's own amount; cw mirrors it exactly."""
    base = ("shot", "--sheet", "wcf", "--y0", "0", "--speed", "2.09", "--heading", "0", "--json")
    _, left, _ = run(capsys, *base, "--rotation", "ccw")
    _, right, _ = run(capsys, *base, "--rotation", "cw")
    (xl, yl), (xr, yr) = json.loads(left)["final"][0], json.loads(right)["final"][0]
    expected = FreeGlide(get_ice("wcf")).rest_position(
        [WCF_SHEET.throw_line_m, 0.0], [2.09, 0.0], math.pi / 2
    )
    assert (xl, yl) == pytest.approx(tuple(expected), abs=1e-9)
    assert yl > 1.0 and (xr, yr) == (xl, -yl)
    assert json.loads(left)["ice"] == "wcf" and json.loads(left)["sheet"] == "wcf"


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (("--spin", "nan"), "--spin"),
        (("--spin", "-inf"), "expected a finite number but got '-inf'"),
        (("--spin", "-nan"), "expected a finite number but got '-nan'"),
        (("--spin", "-1e9"), "-1000000000.0 is invalid: expected |spin| <= 10"),
        (("--spin", "11"), "spin"),
        (("--ice", "slush"), "--ice"),
        (("--spin", "1", "--rotation", "cw"), "not allowed with"),
        (("--vx", "1"), "add --dc3"),
    ],
)
def test_bad_spin_and_ice_get_one_error_line(capsys, extra, needle):
    code, out, err = run(capsys, "shot", "--y0", "0", "--speed", "1", "--heading", "0", *extra)
    assert code == 2 and out == ""
    assert err.startswith("error: ") and err.count("\n") == 1 and needle in err
