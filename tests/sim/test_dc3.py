"""Digital Curling 3's frame, stone and shots: the published check shot, mirror symmetry, the
rules of play, the frame conversions and the refusal of bad input; the fast mode against the
stepped mode, and the study of docs/curl_validation.md.

``CURLBOT_DC3_STUDY=1 .venv/bin/python -m pytest -q -p no:cacheprovider -s
tests/sim/test_dc3.py -k test_study`` prints the study's figures (10,000 shots; about 30 min).
"""

from __future__ import annotations

import os
import time

import numpy as np
import pytest
from _layouts import scatter
from scipy.integrate import quad

from robots.errors import InvalidParameter, OverlappingStones
from sim.batch import stepped_offset_m
from sim.dc3 import (
    BACK_BOARD_Y_M,
    BACK_LINE_Y_M,
    DC3_STONE,
    HACK_SHEET_X_M,
    HACK_SIM_Y_M,
    HOG_LINE_Y_M,
    HOUSE_RADIUS_M,
    NEAR_BOARD_Y_M,
    SHEET_WIDTH_M,
    SHOT_SPIN_RAD_S,
    TEE_Y_M,
    _fast_run,
    _fast_setup,
    from_sheet,
    simulate_shots,
    to_sheet,
    velocity_from_sheet,
    velocity_to_sheet,
)
from sim.ice import dynamics_for
from sim.ice.params import FCV1_ICE
from sim.ice.stepped import simulate_stepped
from sim.multistone import simulate
from sim.params import WCF_SHEET

F = np.float32
CHECK = (-0.50567, 38.356)  # Digital Curling's published result of vx = 0.1, vy = 2.4, ccw


@pytest.fixture(scope="module")
def shots():
    """One batch: the check shot, its mirror, a draw short of the hog line, a shot through the
    back line and one over the side line (the single call keeps the module quick)."""
    vx = [0.1, -0.1, 0.0, 0.0, 0.6]
    vy = [2.4, 2.4, 2.1, 3.0, 2.4]
    ccw = np.array([True, False, True, True, True])
    return simulate_shots(vx, vy, ccw)


def test_check_shot_lands_on_the_published_position(shots):
    # The published figures have five significant digits; 1 mm is the tolerance.
    assert shots.positions[0, 0] == pytest.approx(CHECK, abs=1e-3)
    # The float32 values this port computes (a regression pin, not a tolerance).
    assert tuple(shots.positions[0, 0]) == (float(F(-0.50566804)), float(F(38.356117)))
    assert shots.in_play[0, 0]


def test_mirrored_check_shot_mirrors_bit_for_bit(shots):
    x, y = shots.positions[0, 0]
    assert shots.positions[1, 0, 0] == -x and shots.positions[1, 0, 1] == y


def test_double_precision_lands_about_a_millimetre_long():
    double = simulate_shots(0.1, 2.4, True, dtype=np.float64).positions[0, 0]
    single = np.array([float(F(-0.50566804)), float(F(38.356117))])
    gap = double - single
    # Measured: 1.42 mm longer and 0.08 mm further left; the rounding of y += dt v in float32
    # (ulp 1.9e-6 m near DC3's y = -21 m) over 28,778 steps. The bounds only pin the order.
    assert 1.0e-3 < gap[1] < 2.0e-3
    assert abs(gap[0]) < 0.3e-3


def test_rules_of_play(shots):
    # A draw that stops short of the far hog line is out (NaN) once at rest.
    assert not shots.in_play[2, 0] and np.isnan(shots.positions[2, 0]).all()
    # A shot through the house leaves play once wholly beyond the back line.
    assert not shots.in_play[3, 0]
    # A shot angled over the side line leaves play there.
    assert not shots.in_play[4, 0]


def test_a_hit_knocks_out_the_struck_stone():
    # 3.2 m/s at a stone on the tee (vx = 0.08 m/s allows for the curl): the struck stone leaves
    # through the back line, the thrown stone stays in the house, the third stone is untouched.
    layout = [[0.0, TEE_Y_M], [1.5, 35.0]]
    res = simulate_shots(0.08, 3.2, True, layout)
    assert res.positions.shape == (1, 3, 2) and res.in_play.shape == (1, 3)
    assert list(res.in_play[0]) == [True, False, True]
    assert np.hypot(*(res.positions[0, 0] - [0.0, TEE_Y_M])) < 1.0
    # The untouched stone keeps its place (to the float32 round trip of DC3's frame).
    assert res.positions[0, 2] == pytest.approx(layout[1], abs=4e-6)
    # The thrown stone last in Box2D's body order changes the impact's last bits only.
    last = simulate_shots(0.08, 3.2, True, layout, thrown_index=2)
    assert np.array_equal(last.in_play, res.in_play)
    assert np.allclose(last.positions, res.positions, atol=1e-3, equal_nan=True)


def test_track_of_one_shot():
    res = simulate_shots([0.1, 0.0], [2.4, 2.0], np.array([True, True]), track=0)
    assert res.track_times is not None and res.track_positions is not None
    assert res.track_positions.shape == (res.track_times.size, 1, 2)
    assert res.track_positions[0, 0] == pytest.approx([0.0, 0.0], abs=1e-6)
    assert res.track_positions[-1, 0] == pytest.approx(res.positions[0, 0], abs=1e-12)
    # ccw curls to -x (the thrower's left) while the stone runs to +y.
    assert np.all(np.diff(res.track_positions[:, 0, 1]) >= 0)
    assert res.track_positions[-1, 0, 0] < 0


def test_frames_round_trip_and_agree_with_the_wcf_sheet():
    rng = np.random.default_rng(0)
    xy = np.c_[rng.uniform(-2.4, 2.4, 100), rng.uniform(-2, 44, 100)]
    # 1e-12 m: one rounding of the 1.829 m offset each way.
    assert from_sheet(to_sheet(xy)) == pytest.approx(xy, abs=1e-12)
    assert to_sheet(from_sheet(xy)) == pytest.approx(xy, abs=1e-12)
    v = rng.normal(size=(100, 2))
    assert np.array_equal(velocity_from_sheet(velocity_to_sheet(v)), v)
    # A rotation (determinant +1), so spins carry over unchanged.
    basis = velocity_to_sheet(np.eye(2))
    assert np.linalg.det(basis.T) == pytest.approx(1.0)
    # DC3's lines where WCF_SHEET has them; the thrower's right is -y in the sheet frame.
    assert HACK_SHEET_X_M == WCF_SHEET.start_line_m
    assert to_sheet([0.0, TEE_Y_M]) == pytest.approx([WCF_SHEET.house_center_m, 0.0])
    assert to_sheet([0.0, BACK_LINE_Y_M])[0] == pytest.approx(WCF_SHEET.back_line_m)
    assert to_sheet([0.0, HOG_LINE_Y_M])[0] == pytest.approx(WCF_SHEET.house_center_m - 6.401)
    assert to_sheet([0.0, NEAR_BOARD_Y_M])[0] == pytest.approx(0.0)
    assert to_sheet([1.0, 0.0])[1] == -1.0
    assert 0.5 * SHEET_WIDTH_M == WCF_SHEET.half_width_m
    # DC3's sheet is 1 mm longer than WCF_SHEET (boards 22.8605 m either side of the middle).
    assert to_sheet([0.0, BACK_BOARD_Y_M])[0] - WCF_SHEET.length_m == pytest.approx(1e-3)
    assert SHOT_SPIN_RAD_S == float(F(3.14159265359) / F(2))


def test_dc3_stone_and_its_equivalent_friction():
    assert (DC3_STONE.radius_m, DC3_STONE.mass_kg, DC3_STONE.restitution) == (0.145, 19.96, 1.0)
    assert DC3_STONE.contact_friction == 0.2
    # A constant friction of F N makes a straight glide as long as FCV1's straight draw to the
    # tee: the FCV1 draw's launch speed glides U^2 / (2 F / m) = 38.405 m (to 1 cm).
    ice = FCV1_ICE

    def fcv1_glide(u):
        return quad(lambda v: v / ice.deceleration(v), 0.0, u)[0]

    u = 2.4021388
    assert fcv1_glide(u) == pytest.approx(38.405, abs=1e-3)
    assert DC3_STONE.glide_distance_m(u) == pytest.approx(38.405, abs=0.01)


def test_bad_input_is_refused_by_name():
    cases = [
        (dict(vx=float("nan")), "vx"),
        (dict(vy=[2.0, np.inf]), "vy[1]"),
        (dict(vx=3.0, vy=3.0), "speed"),
        (dict(ccw=1), "ccw"),
        (dict(vx=[[0.1]]), "vx"),
        (dict(vx=[0.1, 0.2, 0.3], vy=[2.0, 2.1]), "vx, vy, ccw"),
        (dict(layout_xy=[[0.0, 30.0, 1.0]]), "layout_xy"),
        (dict(layout_xy=[0.0, 30.0]), "layout_xy"),
        (dict(layout_xy=[[2.5, 30.0]]), "layout_xy[0]"),
        (dict(layout_xy=[[0.0, 30.0], [0.0, 44.0]]), "layout_xy[1]"),
        (dict(layout_xy=[[0.0, np.nan]]), "layout_xy[0, 1]"),
        (dict(vx="0.1"), "vx"),
        (dict(layout_xy=[("0", "38")]), "layout_xy"),
        (dict(layout_xy=np.zeros((16, 2))), "layout_xy"),
        (dict(mode="exact"), "mode"),
        (dict(sheet_width_m=0.2), "sheet_width_m"),
        (dict(dtype=np.float16), "dtype"),
        (dict(layout_xy=[[0.0, 30.0]], thrown_index=2), "thrown_index"),
    ]
    for change, name in cases:
        args = dict(vx=0.1, vy=2.4, ccw=True)
        args.update(change)
        with pytest.raises(InvalidParameter) as e:
            simulate_shots(**args)
        assert e.value.name == name, change
    with pytest.raises(OverlappingStones) as o:
        simulate_shots(0.1, 2.4, True, [[0.0, 30.0], [0.1, 30.1]])
    assert (o.value.i, o.value.j) == (1, 2)
    with pytest.raises(OverlappingStones):
        simulate_shots(0.1, 2.4, True, [[0.0, 0.1]])  # on the thrown stone at the hack
    for change, name in [
        (dict(mode="fast", max_events=0), "max_events"),
        (dict(mode="fast", track=1), "track"),
        (dict(contacts="yes"), "contacts"),
        (dict(mode="fast", layout_xy=[[0.0, 30.0]], thrown_index=-1), "thrown_index"),
    ]:
        with pytest.raises(InvalidParameter) as e:
            simulate_shots(0.1, 2.4, True, **change)
        assert e.value.name == name, change
    with pytest.raises(OverlappingStones) as o:
        simulate_shots(0.1, 2.4, True, [[0.0, 30.0], [0.1, 30.1]], mode="fast")
    assert (o.value.i, o.value.j) == (1, 2)


def test_empty_batch():
    for mode in ("stepped", "fast"):
        res = simulate_shots(np.zeros(0), np.zeros(0), np.zeros(0, bool), [[0.0, 38.0]], mode)
        assert res.positions.shape == (0, 2, 2) and res.in_play.shape == (0, 2)


# --- the fast mode --------------------------------------------------------------------------


def test_fast_check_shot_lands_within_millimetres_of_the_stepped_mode(shots):
    fast = simulate_shots([0.1, -0.1], [2.4, 2.4], np.array([True, False]), mode="fast")
    gap = fast.positions[0, 0] - shots.positions[0, 0]
    # Measured: 2.36 mm longer, 0.035 mm further left. Of that, 1.42 mm is DC3's float32
    # rounding (test_double_precision_lands_about_a_millimetre_long) and 0.94 mm the lag of its
    # steps (each step moves by the velocity after the step's friction).
    assert 2.0e-3 < gap[1] < 2.7e-3 and abs(gap[0]) < 0.1e-3
    double = simulate_shots(0.1, 2.4, True, dtype=np.float64).positions[0, 0]
    assert np.hypot(*(fast.positions[0, 0] - double)) == pytest.approx(0.94e-3, abs=0.05e-3)
    # The engine mirrors bit for bit, as the stepped mode does.
    assert fast.positions[1, 0, 0] == -fast.positions[0, 0, 0]
    assert fast.positions[1, 0, 1] == fast.positions[0, 0, 1]


def test_fast_mode_applies_the_rules_of_play(shots):
    vx = [0.1, -0.1, 0.0, 0.0, 0.6]
    vy = [2.4, 2.4, 2.1, 3.0, 2.4]
    fast = simulate_shots(vx, vy, np.array([True, False, True, True, True]), mode="fast")
    # Short of the hog line, through the back line, over the side line: as the stepped mode.
    assert np.array_equal(fast.in_play, shots.in_play)
    assert np.array_equal(np.isnan(fast.positions), np.isnan(shots.positions))
    # Layout stones DC3 takes out before its first step (over a side line, beyond the back
    # line, the edge past the near board), one short of the hog line at rest, two in play.
    layout = [[2.3, 38.0], [0.0, 40.5], [0.5, -1.75], [0.0, 30.0], [-1.0, 38.0], [-0.71, 38.0]]
    for mode in ("stepped", "fast"):
        res = simulate_shots(0.0, 2.0, True, layout, mode)
        assert res.in_play[0].tolist() == [False] * 5 + [True, True], mode
        assert res.positions[0, 5:] == pytest.approx(np.array(layout[4:]), abs=4e-6)


def test_fast_hit_and_its_contacts_against_the_stepped_mode():
    layout = [[0.0, TEE_Y_M], [1.5, 35.0]]
    stepped = simulate_shots(0.08, 3.2, True, layout, contacts=True)
    fast = simulate_shots(0.08, 3.2, True, layout, mode="fast", contacts=True)
    assert np.array_equal(fast.in_play, stepped.in_play)
    # Measured 3.8 mm on the thrown stone with DC3's contact normal (the fast mode's default),
    # 9.1 mm with the exact one: DC3 finds the contact at the start of the step in which the
    # stones overlap (here by 2.1 mm), which turns the normal of this half-ball hit.
    assert np.hypot(*(fast.positions - stepped.positions)[0, 0]) < 0.006
    exact = simulate_shots(0.08, 3.2, True, layout, mode="fast", contact_grid_s=None)
    assert 0.006 < np.hypot(*(exact.positions - stepped.positions)[0, 0]) < 0.012
    assert fast.positions[0, 2] == pytest.approx(layout[1], abs=1e-12)
    for res in (stepped, fast):
        assert res.contacts is not None
        assert res.contacts.pairs.tolist() == [[0, 1], [0, 2], [1, 2]]
        assert res.contacts.touched.tolist() == [[True, False, False]]
    s, f = stepped.contacts, fast.contacts
    assert s is not None and f is not None
    assert np.hypot(*f.offset[0, 0]) == pytest.approx(2 * DC3_STONE.radius_m, abs=1e-9)
    assert np.hypot(*s.offset[0, 0]) < 2 * DC3_STONE.radius_m
    assert np.hypot(*(s.offset[0, 0] - f.offset[0, 0])) < 3e-3
    assert np.hypot(*(s.velocity[0, 0] - f.velocity[0, 0])) < 1e-3
    assert abs(s.time_s[0, 0] - f.time_s[0, 0]) < 2e-3
    # The stepped mode reports its contacts in the results' order whatever the body order.
    last = simulate_shots(0.08, 3.2, True, layout, contacts=True, thrown_index=2).contacts
    assert last is not None and np.array_equal(last.touched, s.touched)
    assert last.offset[0, 0] == pytest.approx(s.offset[0, 0], abs=1e-5)


def test_fast_track_and_overlapping_layouts():
    res = simulate_shots([0.1, 0.6], [2.4, 2.4], np.array([True, True]), mode="fast", track=1)
    assert res.track_times is not None and res.track_positions is not None
    assert res.track_times[1] == pytest.approx(1e-3)
    assert res.track_positions[0, 0] == pytest.approx([0.0, 0.0], abs=1e-12)
    # Over the side line: NaN from the sample at which it touches it, and for good.
    gone = np.isnan(res.track_positions[:, 0, 0])
    assert gone[-1] and np.all(gone[np.argmax(gone) :])
    assert np.all(np.abs(res.track_positions[~gone, 0, 0]) + DC3_STONE.radius_m < 2.375 + 5e-3)
    kept = simulate_shots(0.1, 2.4, True, mode="fast", track=0)
    assert kept.track_positions is not None
    assert kept.track_positions[-1, 0] == pytest.approx(kept.positions[0, 0], abs=1e-9)
    # Stones overlapping by 3 mm (DC3 allows 5 mm): the fast mode moves them apart to touching.
    pair = simulate_shots(0.0, 2.4, True, [[0.0, 38.0], [0.287, 38.0]], mode="fast")
    assert pair.positions[0, 1:] == pytest.approx(
        np.array([[-1.5e-3, 38.0], [0.2885, 38.0]]), abs=1e-9
    )


def test_the_fast_mode_with_the_exact_normal_is_the_engine_bit_for_bit():
    """With ``contact_grid_s=None`` the fast mode's one-at-a-time run (for its contacts) is
    :func:`sim.multistone.simulate` bit for bit: its rests, flags, events and paths."""
    layout = np.array([[0.0, TEE_Y_M], [0.35, 38.2], [1.5, 35.0]])
    setup = _fast_setup(np.array([0.08, 0.0]), np.array([3.2, 2.4]), np.array([True, False]),
                        layout, SHEET_WIDTH_M)  # fmt: skip
    for q in range(2):
        run = _fast_run(setup, q, (5_000, None))
        engine = simulate(
            setup.position[q], setup.velocity[q], setup.sheet, DC3_STONE,
            dynamics=dynamics_for(FCV1_ICE, DC3_STONE), spins=setup.spin[q],
        )  # fmt: skip
        np.testing.assert_array_equal(run.final_xy, engine.final_xy)
        np.testing.assert_array_equal(run.in_play, engine.in_play)
        assert run.events == engine.events and run.out_events == engine.out_events
        times = np.linspace(0.0, engine.rest_time_s, 57)
        np.testing.assert_array_equal(run.sample(times), engine.sample(times))
        assert run.collisions >= 1


def _thin_hits(speed, depth, ccw, phases):
    """Shots at ``speed`` [m/s] whose thrown stone passes ``depth`` [m] inside the contact
    circle of a stone on the centre line at the tee (a thin hit), the stone moved up the sheet
    by fractions of a step of the closing (2.5 mm) so that the contact begins at ``phases``
    points spread over DC3's step; (vx, vy, layouts)."""
    stone = np.c_[np.zeros(phases), TEE_Y_M + np.arange(phases) * 2.5e-3 / phases][:, None]
    across = np.c_[stone[:, 0, 1], -stone[:, 0, 0]] / np.hypot(*stone[:, 0].T)[:, None]
    target = stone[:, 0] + (2.0 * R - depth) * across
    vx, vy = _aim(np.full(phases, speed), np.full(phases, ccw), target)
    return vx, vy, stone


def test_dc3_contact_normal_follows_the_stepped_mode_on_a_thin_hit():
    """A thin hit (3.3 m/s, 3 mm inside the contact circle) at 4 phases of DC3's step: the fast
    mode with DC3's contact normal (its default) rests within 1 cm of the stepped mode in double
    precision at every phase, where the exact normal parts from it by more.

    Measured: 0.2 mm with DC3's normal at every phase (what is left is the impact's instant: the
    stepped mode moves the stones on from where they overlap at the step); 16-45 mm with the
    exact normal, varying with the phase. The stepped mode in float32 (DC3 itself) is not the
    reference: its rounding has moved the thrown stone by up to about 1.3 mm along its path by
    the time it reaches the house, which shifts a thin hit's phase in the step as much as the
    step itself does (9-53 mm from the fast mode here), and no engine in double precision
    follows that."""
    vx, vy, layouts = _thin_hits(3.3, 0.003, True, 8)
    gaps = []
    for q in (0, 2, 4, 6):
        stepped = simulate_shots(vx[q], vy[q], True, layouts[q], dtype=np.float64).positions[0]
        fast = [
            simulate_shots(vx[q], vy[q], True, layouts[q], mode="fast", contact_grid_s=grid)
            for grid in (DT, None)
        ]
        assert all(np.array_equal(f.in_play[0], [False, True]) for f in fast)
        gaps.append([np.hypot(*(f.positions[0, 1] - stepped[1])) for f in fast])
    dc3, exact = np.array(gaps).T
    assert np.all(dc3 < 0.01) and np.max(exact) > 0.01
    assert np.max(dc3) < np.min(exact[exact > 0.005])


def test_the_stepped_glide_is_where_sim_batch_puts_it():
    """:func:`sim.batch.stepped_offset_m` against DC3's stepped glide in double precision: the
    check shot tracked every 1 ms, the stepped centre less the exact one at the same time is the
    model's offset within 0.1 mm at every step (measured 0.07 mm; without Euler's gain on the
    exact speeds the trapezoid's term alone is 0.25 mm off near rest)."""
    stepped = simulate_shots(0.1, 2.4, True, track=0, dtype=np.float64)
    fast = simulate_shots(0.1, 2.4, True, mode="fast", track=0)
    n = min(len(stepped.track_times), len(fast.track_times))
    exact = fast.track_positions[:n, 0]
    velocity = np.gradient(exact, DT, axis=0)
    moving = np.hypot(*velocity.T) > 0.05
    model = stepped_offset_m(DT, np.array([0.1, 2.4]), velocity, FCV1_ICE)
    error = np.hypot(*(stepped.track_positions[:n, 0] - exact - model)[moving].T)
    assert moving.sum() > 25_000 and error.max() < 1e-4
    trapezoid = np.hypot(
        *(stepped.track_positions[:n, 0] - exact - 0.5 * DT * (velocity - [0.1, 2.4]))[moving].T
    )
    assert trapezoid.max() > 2e-4


@pytest.mark.parametrize("value", [0.0, 0.02, np.nan, "1 ms"])
def test_bad_contact_grid_is_refused(value):
    with pytest.raises(InvalidParameter, match="contact_grid_s"):
        simulate_shots(0.1, 2.4, True, mode="fast", contact_grid_s=value)


# --- the study ------------------------------------------------------------------------------


@pytest.mark.parametrize("normal", ["dc3", "exact"])
def test_fast_mode_misses_no_contact_on_random_shots_among_8_stones(normal):
    """The reduced study (docs/curl_validation.md): 160 random shots at 4 layouts of 7 stones,
    with the fast mode's default contact normal (DC3's) and with the exact one."""
    fig = compare_modes(4, 40, refine=(2.5e-4,), contact_grid_s=DT if normal == "dc3" else None)
    assert fig["shots"] == 160 and fig["stepped contacts"] > 160
    # No contact the steps cannot explain is missing from either mode where nothing before it
    # differs (a shot's first contact); none at all once the paths may part by the free glides'
    # gap. (The 10,000 shots of the study have one first contact missed by the strict test: a
    # graze 0.58 mm deep at 0.35 m/s: DC3's float32 drift and the curl of its steps.)
    assert fig["of them first contacts"] == 0 and fig["of them first contacts (fast)"] == 0
    assert fig["of them first contacts (gap)"] == 0
    assert fig["of them first contacts (fast, gap)"] == 0
    # Measured on these shots, with either normal: one shot whose contact sets differ (a chain
    # after a thin hit; with the exact normal it has the fast mode's contacts once the stepped
    # mode's step is 0.25 ms); one stone in play in one mode only, in a shot with the same
    # contacts in both (a line between its rests).
    assert fig["shots whose contacts differ"] <= 4
    if normal == "exact":
        assert fig["differing shots, stepped at 0.25 ms: as fast"] >= 1
    assert fig["shots with an in-play disagreement"] <= 4
    # Free glides: within the largest gap of the benchmark's (measured up to 6.7 mm here).
    n, median, _, largest = fig["rest gaps [m], no contact"]
    assert n > 10 and median < 4e-3 and largest < GLIDE_GAP_M
    # One contact: millimetres as a rule (median 1.0 mm exact, 0.9 mm with DC3's normal); thin
    # hits part by up to 15 cm with the exact normal, as DC3's outcome of a thin hit depends on
    # where in a step the stones first overlap, and by up to 8 cm with DC3's, as it also depends
    # on DC3's float32 rounding of the path before.
    n, median, _, _ = fig["rest gaps [m], one contact"]
    assert n > 50 and median < 3e-3


def test_the_missed_contact_check_can_fail():
    layout = [[0.0, TEE_Y_M], [1.5, 35.0]]
    stepped = simulate_shots(0.08, 3.2, True, layout, contacts=True).contacts
    fast = simulate_shots(0.08, 3.2, True, layout, mode="fast", contacts=True).contacts
    assert stepped is not None and fast is not None
    assert required_misses(stepped, fast)[0].size == 0
    lost = fast._replace(touched=np.zeros_like(fast.touched))
    shot, pair, first = required_misses(stepped, lost)
    assert shot.tolist() == [0] and pair.tolist() == [0] and first.tolist() == [True]
    # A graze, and a stone about to stop, are within what the steps explain.
    reach, step, required = contact_reach(
        np.array([[0.0, 0.29], [0.0, 0.29]]), np.array([[1.0, -0.005], [0.0, -0.02]])
    )
    assert required.tolist() == [False, False]
    assert reach[0] < step[0] and reach[1] < step[1] + GLIDE_GAP_M


@pytest.mark.skipif(not os.environ.get("CURLBOT_DC3_STUDY"), reason="CURLBOT_DC3_STUDY=1 runs it")
@pytest.mark.timeout(7200)
def test_study():
    """Prints the figures of docs/curl_validation.md: 10,000 shots at 100 layouts."""
    started = time.perf_counter()
    gaps, worst, worst_grid = benchmark_gaps(2000)
    for name, found in gaps.items():
        over = f"over 1 cm: {(found > 0.01).sum()}, over 5 cm: {(found > 0.05).sum()}"
        print(f"benchmark, {name}: {_spread(found)}, {over}")
    steps = (1, 0.5, 0.25, 0.125, 0.0625)
    for dt, found in zip(steps, converging(worst), strict=True):
        print(f"ten largest one-contact gaps [mm] (exact normal), stepped at {dt} ms: "
              f"{np.round(found * 1e3, 1)}")  # fmt: skip
    for dt, found in zip(steps, converging(worst_grid, grid=True), strict=True):
        print(f"ten largest one-contact gaps [mm] (step's normal), stepped at {dt} ms: "
              f"{np.round(found * 1e3, 1)}")  # fmt: skip
    print(f"benchmark wall {time.perf_counter() - started:.0f} s")
    fig = compare_modes(100, 100)
    for key, value in fig.items():
        print(f"{key}: {value}")
    print(f"wall {time.perf_counter() - started:.0f} s")


# --- the fast mode against the stepped mode (docs/curl_validation.md) -------------------------

R = DC3_STONE.radius_m
DT = 1e-3  # DC3's step [s]
STUDY_SEED = 20240607
GLIDE_GAP_M = 0.009
"""The largest rest gap between the modes on free glides, rounded up (measured 8.15 mm on the
benchmark's 1991 draws, 8.71 mm on the study's 1548 shots without a contact: DC3's float32
rounding of its position updates, and the steps' lag of about 0.95 mm): how far a stepped
stone's path may part from the exact glide."""


def _straight_paths(speed, ccw, samples=600):
    """(S, samples, 2) points [m] of the free glides launched straight up the sheet from the hack
    at ``speed`` (S,) [m/s] with DC3's spins, from the launch to rest, in the shot frame (the
    exact glide of the fast mode)."""
    dyn = dynamics_for(FCV1_ICE, DC3_STONE)
    s = len(speed)
    p = np.broadcast_to(to_sheet([0.0, 0.0]), (s, samples, 2))
    v = np.zeros((s, samples, 2))
    v[..., 0] = np.asarray(speed)[:, None]
    w = np.broadcast_to(np.where(ccw, SHOT_SPIN_RAD_S, -SHOT_SPIN_RAD_S)[:, None], (s, samples))
    rest = dyn.rest_time(v[:, 0], w[:, 0])
    t = rest[:, None] * np.linspace(0.0, 1.0, samples)[None, :]
    xy, _, _ = dyn.advance(p, v, w, t)
    return from_sheet(xy)


def _aim(speed, ccw, target):
    """Shot velocities (vx, vy) [m/s] of ``speed`` (S,) whose glides pass through ``target``
    (S, 2): the glide is the same in every direction, so the straight launch's path is turned
    about the hack until its point as far from the hack as the target lies on it."""
    path = _straight_paths(speed, ccw)
    reach = np.hypot(path[..., 0], path[..., 1])
    far = np.hypot(target[:, 0], target[:, 1])
    at = np.clip((reach < far[:, None]).sum(axis=1), 1, path.shape[1] - 1)
    rows = np.arange(len(speed))
    lo, hi = path[rows, at - 1], path[rows, at]
    r_lo, r_hi = reach[rows, at - 1], reach[rows, at]
    share = np.clip((far - r_lo) / np.maximum(r_hi - r_lo, 1e-12), 0.0, 1.0)
    point = lo + share[:, None] * (hi - lo)
    turn = np.arctan2(target[:, 1], target[:, 0]) - np.arctan2(point[:, 1], point[:, 0])
    return -speed * np.sin(turn), speed * np.cos(turn)


def study_shots(rng, layout, count):
    """``count`` shots at ``layout`` (M, 2): half draws, half hits, both spins at random.

    A draw comes to rest at a point near a random stone (normal spread 0.25 m per axis) or, one
    time in 2.5, anywhere in the house; a hit passes, at a random speed in [2.6, 4.0] m/s,
    through a random stone's centre shifted sideways (across the line from the hack) by up to
    0.33 m: from full hits to thin ones and near misses. Returns vx, vy (count,) [m/s], ccw
    (count,) booleans and the kinds (count,) (True: hit)."""
    ccw = rng.random(count) < 0.5
    hit = rng.random(count) < 0.5
    aim = layout[rng.integers(len(layout), size=count)]
    target = aim + rng.normal(0.0, 0.25, (count, 2))
    house = rng.random(count) < 0.4
    radius = HOUSE_RADIUS_M * np.sqrt(rng.random(count))
    turn = rng.uniform(-np.pi, np.pi, count)
    around_tee = np.c_[radius * np.cos(turn), TEE_Y_M + radius * np.sin(turn)]
    target = np.where(house[:, None], around_tee, target)
    across = np.c_[aim[:, 1], -aim[:, 0]] / np.hypot(aim[:, 0], aim[:, 1])[:, None]
    side = rng.uniform(-0.33, 0.33, count)[:, None]
    target = np.where(hit[:, None], aim + side * across, target)
    # Draws: the speed whose glide ends as far from the hack as the target.
    grid = np.linspace(1.9, 2.9, 401)
    ends = _straight_paths(grid, np.ones(grid.size, bool), samples=2)[:, -1]
    far = np.hypot(target[:, 0], target[:, 1])
    speed = np.where(hit, rng.uniform(2.6, 4.0, count), np.interp(far, np.hypot(*ends.T), grid))
    vx, vy = _aim(speed, ccw, target)
    return vx, vy, ccw, hit


def study_layout(rng):
    """7 resting stones in and around the house: centres uniform in |x| <= 1.9 m,
    33.0 <= y <= 40.3 m (guards from 1 m beyond the hog line to the back line), at least
    2 r + 1 mm apart."""
    return scatter(rng, 7, (33.0, 40.3), 1.9, 2.0 * R + 1e-3)[:, ::-1].copy()


def contact_reach(offset, velocity, slack=0.0):
    """How far a contact would carry the pair into each other, and whether the steps explain it.

    Arrays (...) for contacts (..., 2) given by ``offset`` ``p_j - p_i`` [m] and ``velocity``
    ``v_j - v_i`` [m/s] (:class:`sim.dc3.DC3Contacts`). Returns:

    * the reach [m]: the smaller of the depth of the relative straight path in the contact
      circle, ``2 r - b`` (``b`` its distance from the centre: a head-on hit 2 r, a graze 0),
      and the glide left at the relative speed (the distance to rest of a free stone at that
      speed: a stone about to stop barely reaches the other); NaN for a pair at rest relative
      to the other;
    * one 1 ms step of the relative motion, ``|u| dt`` [m];
    * whether the other mode must have the contact: its depth exceeds one step (a shallower
      graze can fall between two steps) plus ``slack`` [m], and its glide left exceeds one step
      plus :data:`GLIDE_GAP_M` (a stepped stone stops up to that far from the exact rest).

    ``slack=0`` is the strict test (what one step can explain); ``slack=GLIDE_GAP_M`` also lets
    the paths part sideways by as much as the free glides' gap (DC3's float32 drift)."""
    speed = np.hypot(velocity[..., 0], velocity[..., 1])
    cross = offset[..., 0] * velocity[..., 1] - offset[..., 1] * velocity[..., 0]
    glide = dynamics_for(FCV1_ICE, DC3_STONE).glide
    left = glide.distance_to_rest(np.stack([np.nan_to_num(speed), np.zeros(speed.shape)], -1))
    with np.errstate(invalid="ignore", divide="ignore"):
        depth = 2.0 * R - np.abs(cross) / speed
    step = np.nan_to_num(speed) * DT
    required = (depth > step + slack) & (left > step + GLIDE_GAP_M)
    return np.where(speed > 0.0, np.minimum(depth, left), np.nan), step, required


def required_misses(found, other, slack=0.0):
    """The contacts of ``found`` that ``other`` must have and lacks (both
    :class:`sim.dc3.DC3Contacts` of the same shots): (shot, pair) index arrays of the contacts
    the steps do not explain (:func:`contact_reach` with ``slack``) which ``other`` does not
    have, and whether each was its shot's first contact (nothing before it differs between the
    modes but the glides' steps and precision)."""
    _, _, required = contact_reach(found.offset, found.velocity, slack)
    shot, pair = np.nonzero(found.touched & required & ~other.touched)
    first_time = np.min(np.where(found.touched, found.time_s, np.inf), axis=1)
    first = found.time_s[shot, pair] <= first_time[shot] + 0.5 * DT
    return shot, pair, first


def stepped_with_step(vx, vy, ccw, layouts, dt):
    """The stepped mode in double precision with a step of ``dt`` [s] (DC3's model and rules,
    its simulation frame): shots (S,) each with its own layout (S, M, 2). Returns the rest
    positions (S, 1 + M, 2) [m] (shot frame, NaN out of play) and the touched pairs (S, P)."""
    s, m = layouts.shape[:2]
    pos = np.zeros((s, 1 + m, 2))
    pos[:, 0, 1] = -HACK_SIM_Y_M
    pos[:, 1:] = layouts - [0.0, HACK_SIM_Y_M]
    vel = np.zeros((s, 1 + m, 2))
    vel[:, 0] = np.c_[vx, vy]
    spin = np.zeros((s, 1 + m))
    spin[:, 0] = np.where(ccw, 1.0, -1.0) * 3.14159265359 / 2

    def in_play(x, y):
        return (
            (np.abs(x) + R < 0.5 * SHEET_WIDTH_M)
            & (y - R < BACK_LINE_Y_M - HACK_SIM_Y_M)
            & (y - R > NEAR_BOARD_Y_M - HACK_SIM_Y_M)
        )

    res = simulate_stepped(
        pos, vel, spin, FCV1_ICE, radius_m=R, mass_kg=DC3_STONE.mass_kg, contact_friction=0.2,
        restitution=1.0, dt=dt, dtype=np.float64, in_play_fn=in_play, max_steps=10**7,
        contacts=True,
    )  # fmt: skip
    xy = res.positions + [0.0, HACK_SIM_Y_M]
    xy[~(res.in_play & (xy[..., 1] - R > HOG_LINE_Y_M))] = np.nan
    return xy, res.contacts.first_step >= 0


def compare_modes(
    n_layouts, shots_per_layout, seed=STUDY_SEED, refine=(5e-4, 2.5e-4), contact_grid_s=DT
):
    """The study: ``n_layouts`` random layouts (:func:`study_layout`), ``shots_per_layout``
    random shots at each (:func:`study_shots`), through both modes with their contacts (the
    fast mode with ``contact_grid_s``: DC3's contact normal, or None for the exact one); then
    the shots whose contact sets differ again through the stepped mode with the finer steps
    ``refine`` [s]. Returns the figures of docs/curl_validation.md as a dict."""
    rng = np.random.default_rng(seed)
    rows = []
    for _ in range(n_layouts):
        layout = study_layout(rng)
        vx, vy, ccw, _ = study_shots(rng, layout, shots_per_layout)
        stepped = simulate_shots(vx, vy, ccw, layout, contacts=True)
        fast = simulate_shots(
            vx, vy, ccw, layout, mode="fast", contacts=True, contact_grid_s=contact_grid_s
        )
        rows.append((stepped, fast, (vx, vy, ccw, layout)))
    figures = _figures(rows)
    figures.update(_refined(rows, refine))
    return figures


def _figures(rows):
    """The study's figures from its (stepped, fast, shots) batches."""
    count = dict.fromkeys(
        ("shots", "stepped contacts", "fast contacts", "shots whose contacts differ",
         "required stepped contacts missed", "of them first contacts",
         "required fast contacts the stepped mode lacks", "of them first contacts (fast)",
         "with the glide gap: stepped contacts missed", "of them first contacts (gap)",
         "with the glide gap: fast contacts missing", "of them first contacts (fast, gap)",
         "stones in play in one mode only", "shots with an in-play disagreement",
         "of them with the same contacts", "one-contact stones over 1 cm apart"),
        0,
    )  # fmt: skip
    gaps: dict[str, list] = {"all": [], "no contact": [], "one contact": [], "more": []}
    for stepped, fast, _ in rows:
        s, f = stepped.contacts, fast.contacts
        same = np.all(s.touched == f.touched, axis=1)
        missed, extra = required_misses(s, f), required_misses(f, s)
        missed_gap = required_misses(s, f, GLIDE_GAP_M)
        extra_gap = required_misses(f, s, GLIDE_GAP_M)
        for key, value in zip(
            count,
            (len(same), s.touched.sum(), f.touched.sum(), (~same).sum(), missed[0].size,
             missed[2].sum(), extra[0].size, extra[2].sum(), missed_gap[0].size,
             missed_gap[2].sum(), extra_gap[0].size, extra_gap[2].sum(),
             (stepped.in_play != fast.in_play).sum(),
             np.any(stepped.in_play != fast.in_play, axis=1).sum(),
             (np.any(stepped.in_play != fast.in_play, axis=1) & same).sum(), 0),
            strict=True,
        ):  # fmt: skip
            count[key] += int(value)
        gap = np.hypot(*(stepped.positions - fast.positions).transpose(2, 0, 1))
        # The stones that moved: the thrown stone and every stone of a contact in either mode.
        moved = _struck(s.pairs, s.touched | f.touched, gap.shape[1])
        moved[:, 0] = True
        both = stepped.in_play & fast.in_play & moved
        n_contacts = s.touched.sum(axis=1)[:, None]
        gaps["all"].append(gap[both])
        gaps["no contact"].append(gap[both & same[:, None] & (n_contacts == 0)])
        gaps["one contact"].append(gap[both & same[:, None] & (n_contacts == 1)])
        gaps["more"].append(gap[both & same[:, None] & (n_contacts > 1)])
        count["one-contact stones over 1 cm apart"] += int((gaps["one contact"][-1] > 0.01).sum())
    return count | {f"rest gaps [m], {k}": _spread(np.concatenate(v)) for k, v in gaps.items()}


def _refined(rows, refine):
    """The shots whose contact sets differ between the modes, through the stepped mode with the
    steps ``refine``: how many then have the fast mode's contact set, and how many change their
    own set from the 1 ms one."""
    picked = []
    for stepped, fast, (vx, vy, ccw, layout) in rows:
        for q in np.flatnonzero(np.any(stepped.contacts.touched != fast.contacts.touched, axis=1)):
            picked.append((vx[q], vy[q], ccw[q], layout, stepped.contacts.touched[q],
                           fast.contacts.touched[q]))  # fmt: skip
    out = {}
    for dt in refine:
        out[f"differing shots, stepped at {dt * 1e3:g} ms: as fast"] = 0
        out[f"differing shots, stepped at {dt * 1e3:g} ms: set changed from 1 ms"] = 0
    if not picked:
        return out
    vx, vy, ccw, layouts, at_1ms, fast = (np.array(a) for a in zip(*picked, strict=True))
    for dt in refine:
        _, touched = stepped_with_step(vx, vy, ccw, layouts, dt)
        out[f"differing shots, stepped at {dt * 1e3:g} ms: as fast"] = int(
            np.all(touched == fast, axis=1).sum()
        )
        out[f"differing shots, stepped at {dt * 1e3:g} ms: set changed from 1 ms"] = int(
            np.any(touched != at_1ms, axis=1).sum()
        )
    return out


def _struck(pairs, touched, k):
    """(N, k) booleans: the stone is one of a touched pair (``touched`` (N, P) of ``pairs``)."""
    out = np.zeros((touched.shape[0], k), dtype=bool)
    for column in (0, 1):
        for p, stone in enumerate(pairs[:, column]):
            out[:, stone] |= touched[:, p]
    return out


def _spread(gaps):
    """How many ``gaps``, and their median, 99th percentile and largest."""
    if not gaps.size:
        return (0, np.nan, np.nan, np.nan)
    return (int(gaps.size), *np.percentile(gaps, [50, 99, 100]).tolist())


def benchmark_gaps(n=400, seed=STUDY_SEED):
    """The benchmark shots: the draws among ``n`` shots at a study layout (:func:`study_shots`)
    taken on an empty sheet, and ``n`` shots at one resting stone in or near the house (draws
    and hits, 20 per stone); the rest gaps [m] between the modes of the stones in play in both,
    by name: ``"free glides"``; for the fast mode with DC3's contact normal (its default,
    ``"dc3"``) and with the exact one (``contact_grid_s=None``, ``"exact"``), the stones of the
    shots with the one contact in both modes, against the stepped mode (DC3's float32) and, as
    ``"..., vs float64 stepped"``, against it in double precision; and ``"stepped float32 vs
    float64"``, the stepped mode against itself in double precision (the stones of the shots
    with the one contact in all three). Also the shots (vx, vy, ccw, stone) of the ten largest
    one-contact gaps with the exact normal, and with DC3's."""
    rng = np.random.default_rng(seed)
    vx, vy, ccw, hit = study_shots(rng, study_layout(rng), 2 * n)
    vx, vy, ccw = vx[~hit][:n], vy[~hit][:n], ccw[~hit][:n]
    stepped = simulate_shots(vx, vy, ccw)
    fast = simulate_shots(vx, vy, ccw, mode="fast")
    both = stepped.in_play[:, 0] & fast.in_play[:, 0]
    gaps = {"free glides": [np.hypot(*(stepped.positions - fast.positions)[both, 0].T)]}
    gaps["stepped float32 vs float64"] = []
    worst: dict[str, list] = {"dc3": [], "exact": []}
    for _ in range(n // 20):
        stone = np.array([[rng.uniform(-1.6, 1.6), rng.uniform(35.0, 40.2)]])
        vx, vy, ccw, _ = study_shots(rng, stone, 20)
        stepped = simulate_shots(vx, vy, ccw, stone, contacts=True)
        fine = simulate_shots(vx, vy, ccw, stone, dtype=np.float64, contacts=True)
        for name, grid in (("dc3", DT), ("exact", None)):
            fast = simulate_shots(
                vx, vy, ccw, stone, mode="fast", contacts=True, contact_grid_s=grid
            )
            one = stepped.contacts.touched[:, 0] & fast.contacts.touched[:, 0]
            keep = one[:, None] & stepped.in_play & fast.in_play
            gap = np.hypot(*(stepped.positions - fast.positions).transpose(2, 0, 1))
            gaps.setdefault(name, []).append(gap[keep])
            one = fine.contacts.touched[:, 0] & fast.contacts.touched[:, 0]
            keep64 = one[:, None] & fine.in_play & fast.in_play
            double = np.hypot(*(fine.positions - fast.positions).transpose(2, 0, 1))[keep64]
            gaps.setdefault(name + ", vs float64 stepped", []).append(double)
            if name == "exact":
                own = np.hypot(*(fine.positions - stepped.positions).transpose(2, 0, 1))
                gaps["stepped float32 vs float64"].append(own[keep & keep64])
            largest = np.where(keep, gap, 0.0).max(axis=1)
            worst[name] += [(largest[q], vx[q], vy[q], ccw[q], stone) for q in range(len(vx))]
    tops = {
        name: [w[1:] for w in sorted(found, key=lambda w: -w[0])[:10]]
        for name, found in worst.items()
    }
    return {name: np.concatenate(parts) for name, parts in gaps.items()}, tops["exact"], tops["dc3"]


def converging(shots, steps=(1e-3, 5e-4, 2.5e-4, 1.25e-4, 6.25e-5), grid=False):
    """The largest rest gap [m] of each of the ``shots`` (vx, vy, ccw, layout) between the fast
    mode and the stepped mode in double precision with each of the ``steps`` [s]: (len(steps),
    len(shots)). The fast mode takes the exact normal, or with ``grid`` the normal of each
    step (``contact_grid_s`` = the step)."""
    vx, vy, ccw, layouts = (np.array(a) for a in zip(*shots, strict=True))
    out = []
    for dt in steps:
        fast = np.stack(
            [
                simulate_shots(
                    *shot[:3], shot[3], mode="fast", contact_grid_s=dt if grid else None
                ).positions[0]
                for shot in shots
            ]
        )
        xy, _ = stepped_with_step(vx, vy, ccw, layouts, dt)
        out.append(np.nanmax(np.hypot(*(xy - fast).transpose(2, 0, 1)), axis=1))
    return np.array(out)
