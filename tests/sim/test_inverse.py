"""The inverse stone model (eq 20-29): inverse then forward returns the target.

Tolerance 1e-9 m: forward and inverse are closed forms in double precision over paths of a
few metres; rounding in the square roots stays below 1e-12 m, so 1e-9 m is a strict bound that
still survives the ill-conditioning of near-grazing hits excluded below.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from robots.errors import CurlbotError, InvalidParameter, UnreachableTarget
from sim.inverse import aim_draw, aim_hit
from sim.model import first_contact, forward_single_collision, glide_end
from sim.params import PAPER_SHEET, PAPER_STONE, Sheet, Stone

R = PAPER_STONE.radius_m
A = PAPER_STONE.deceleration_m_s2
TOL = 1e-9
# On the paper's 1.6 m sheet one of the two hit branches nearly always needs a release off the
# sheet; a 6 m wide variant lets both be feasible.
WIDE = Sheet(10.0, 6.0, 0.6, 3.3, 9.4, 0.6)


@settings(max_examples=300, deadline=None)
@given(x=st.floats(3.5, 10.0), y=st.floats(-0.69, 0.69), y0=st.floats(-0.69, 0.69))
def test_draw_inverse_then_forward_returns_target(x, y, y0):
    """aim_draw then glide_end lands on the target to 1e-9 m (eq 20 then eq 6)."""
    throw = aim_draw(x, y, y0)
    xe, ye = glide_end(throw.x0, throw.y0, throw.speed, throw.heading)
    assert math.hypot(xe - x, ye - y) < TOL


def test_draw_matches_eq20_as_printed():
    """phi0 = arctan(dy/dx), U0 = sqrt(2F/m) sqrt(distance), as printed in eq 20."""
    throw = aim_draw(9.4, 0.3, -0.2)
    dx, dy = 9.4 - 3.3, 0.5
    assert throw.heading == pytest.approx(math.atan(dy / dx), abs=1e-15)
    expected = math.sqrt(2 * 0.3 / 4.0) * math.sqrt(math.hypot(dx, dy))
    assert throw.speed == pytest.approx(expected, rel=1e-14)


def _hit_case(y0, v_contact, phi0, x2, offset):
    """A forward hit from the throw line: the struck stone sits ``offset`` [m] beside the path
    line, and the release speed is chosen so that the thrown stone meets it at ``v_contact``."""
    y2 = y0 + (x2 - 3.3) * math.tan(phi0) + offset / math.cos(phi0)
    along = math.hypot(x2 - 3.3, y2 - y0) ** 2 - offset**2
    s_contact = math.sqrt(along) - math.sqrt(4 * R * R - offset**2)
    u0 = math.sqrt(v_contact**2 + 2 * A * s_contact)
    out = forward_single_collision(3.3, y0, u0, phi0, x2, y2)
    return y2, out


hit_inputs = dict(
    y0=st.floats(-0.5, 0.5),
    v_contact=st.floats(0.1, 1.0),
    phi0=st.floats(-0.08, 0.08),
    x2=st.floats(7.0, 9.6),
    offset=st.floats(-0.18, 0.18),
)


@settings(max_examples=300, deadline=None)
@given(**hit_inputs)
def test_hit_inverse_then_forward_returns_targets(y0, v_contact, phi0, x2, offset):
    """aim_hit then the forward model stops the thrown stone at the goal and moves the struck
    stone by the asked distance, both to 1e-9 m (the struck stone's direction is not part of the
    request: the two geometric branches send it either way).

    Cases come from forward hits, so a solution exists. Hits whose thrown stone ends out of play
    are excluded (the inverse rejects them), and so are near-grazing and near-head-on hits (either
    stone travelling under 1 mm after impact): there a stone's travel grows with the square of the
    cut angle, so the inverse amplifies a rounding error of 1e-16 m into ~1e-8 rad.
    """
    y2, out = _hit_case(y0, v_contact, phi0, x2, offset)
    assume(bool(out.hit))
    goal = out.thrown_final
    travel = float(np.linalg.norm(out.struck_final - [x2, y2]))
    thrown_travel = math.hypot(goal[0] - float(out.contact.x), goal[1] - float(out.contact.y))
    assume(travel > 1e-3 and thrown_travel > 1e-3 and abs(goal[1]) < PAPER_SHEET.half_width_m - R)
    assume(R <= goal[0] <= PAPER_SHEET.back_line_m + R and abs(y2) < 0.7)
    hit = aim_hit((x2, y2), goal, travel)
    t = hit.throw
    again = forward_single_collision(t.x0, t.y0, t.speed, t.heading, x2, y2)
    assert bool(again.hit)
    assert np.linalg.norm(again.thrown_final - goal) < TOL
    assert abs(np.linalg.norm(again.struck_final - [x2, y2]) - travel) < TOL
    assert math.hypot(*(np.array(hit.contact) - [again.contact.x, again.contact.y])) < TOL


def paper_eq22_29(x2, y2, x1g, y1g, x2g, y2g, x0):
    """Eq 22-29 as printed (the root of eq 24), plus the release y0 on x = x0."""
    a = (y2 - y1g) ** 2 + (x1g - x2) ** 2
    b = -8 * R**2 * (y2 - y1g)
    c = 16 * R**4 - 4 * R**2 * (x1g - x2) ** 2
    k = (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)
    x1, y1 = x2 - math.sqrt(4 * R**2 - k * k), y2 - k
    v1 = math.sqrt(2 * A) * math.sqrt(math.hypot(x1g - x1, y1g - y1))
    v2 = math.sqrt(2 * A) * math.sqrt(math.hypot(x2g - x2, y2g - y2))
    phi2 = math.atan((y2 - y1) / (x2 - x1))
    phi0 = phi2 - math.atan(v1 / v2)
    y0 = y1 - (x1 - x0) * math.tan(phi0)
    u0 = math.sqrt(v1**2 + v2**2 + 2 * A * math.hypot(x1 - x0, y1 - y0))
    return (x1, y1), phi0, u0


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(**{**hit_inputs, "offset": st.floats(0.002, 0.18)})
def test_paper_branch_matches_eq22_to_29(y0, v_contact, phi0, x2, offset):
    """Where eq 24's root is the physical contact, the ``paper`` branch is eq 23-28 as printed.

    Eq 24 takes the contact with the lower y and eq 28 (phi0 = phi2 - arctan(V1/V2)) puts the
    incoming path to the right of the line of centres: together they describe a stone struck on
    its left (offset > 0) whose lower contact is the physical one. Those cases are compared.
    """
    y2, out = _hit_case(y0, v_contact, phi0, x2, offset)
    assume(bool(out.hit) and offset > 1e-3)
    goal = out.thrown_final
    travel = float(np.linalg.norm(out.struck_final - [x2, y2]))
    thrown_travel = math.hypot(goal[0] - float(out.contact.x), goal[1] - float(out.contact.y))
    assume(travel > 1e-3 and thrown_travel > 1e-3)
    assume(abs(goal[1]) < 0.7 and abs(y2) < 0.7 and goal[0] <= 10.1)
    (x1, y1), phi_p, u_p = paper_eq22_29(x2, y2, *goal, *out.struck_final, 3.3)
    assume(math.hypot(x1 - out.contact.x, y1 - out.contact.y) < TOL)
    hit = aim_hit((x2, y2), goal, travel, solution="paper")
    assert math.hypot(hit.contact[0] - x1, hit.contact[1] - y1) < TOL
    assert abs(hit.throw.heading - phi_p) < 1e-9
    assert abs(hit.throw.speed - u_p) < 1e-9


def test_branches_follow_eq28_with_either_sign():
    """The paper branch turns the line of centres by +arctan(V1/V2) from the incoming heading
    (eq 28), the other branch by -arctan(V1/V2)."""
    for branch, sign in (("paper", 1.0), ("other", -1.0)):
        hit = aim_hit((8.51, -0.46), (9.96, -0.51), 0.11, solution=branch, sheet=WIDE)
        x1, y1 = hit.contact
        phi2 = math.atan2(-0.46 - y1, 8.51 - x1)
        turn = math.atan(hit.thrown_speed_after / hit.struck_speed_after)
        assert phi2 - hit.throw.heading == pytest.approx(sign * turn, abs=1e-12)


def test_mirroring_y_mirrors_the_hit():
    """Reflecting struck stone and goal in y = 0 reflects the throw."""
    a = aim_hit((9.0, 0.12), (9.3, -0.45), 0.5)
    b = aim_hit((9.0, -0.12), (9.3, 0.45), 0.5)
    assert a.throw.y0 == pytest.approx(-b.throw.y0, abs=1e-12)
    assert a.throw.heading == pytest.approx(-b.throw.heading, abs=1e-12)
    assert a.throw.speed == pytest.approx(b.throw.speed, rel=1e-12)


def test_auto_takes_the_slower_feasible_branch():
    """With both branches feasible, ``auto`` returns the one with the lower release speed."""
    hit = aim_hit((8.51, -0.46), (9.96, -0.51), 0.11, sheet=WIDE)
    assert hit.alternative is not None
    assert hit.throw.speed <= hit.alternative.speed


def test_blocked_path_raises():
    """A guard on the approach line blocks the hit: UnreachableTarget with reason 'blocked'."""
    free = aim_hit((9.0, 0.12), (9.3, -0.45), 0.5)
    t = free.throw
    guard = glide_end(t.x0, t.y0, 2 * A * 2.0, t.heading)  # a point 2 m along the approach
    guard_xy = (float(guard.x), float(guard.y))
    d = first_contact(t.x0, t.y0, t.speed, t.heading, *guard_xy)
    assert bool(d.hit)
    with pytest.raises(UnreachableTarget) as err:
        aim_hit((9.0, 0.12), (9.3, -0.45), 0.5, others_xy=[guard_xy], solution="paper")
    assert err.value.reason in ("blocked", "no_feasible_branch")


NAN, INF = float("nan"), float("inf")


@pytest.mark.parametrize(
    "call, error, text",
    [
        (lambda: aim_draw(NAN, 0.0), InvalidParameter, "target x = nan"),
        (lambda: aim_draw(9.4, INF), InvalidParameter, "target y = inf"),
        (lambda: aim_draw(9.4, 0.75), InvalidParameter, "target y = 0.75"),
        (lambda: aim_draw(12.0, 0.0), InvalidParameter, "target x = 12.0"),
        (lambda: aim_draw(2.0, 0.0), InvalidParameter, "target x = 2.0"),
        (lambda: aim_draw(9.4, 0.0, y0=5.0), InvalidParameter, "release y = 5.0"),
        (lambda: aim_hit((9.0, 0.0), (9.1, 0.0), 0.5), UnreachableTarget, "closer than two radii"),
        (lambda: aim_hit((9.0, 0.0), (8.0, 0.0), 0.5), UnreachableTarget, "no throw"),
        (lambda: aim_hit((9.0, 0.0), (9.3, 0.3), -1.0), InvalidParameter, "struck_travel = -1.0"),
        (lambda: aim_hit((9.0, NAN), (9.3, 0.3), 1.0), InvalidParameter, "struck y = nan"),
        (
            lambda: aim_hit((9.0, 0.0), (9.3, 0.3), 1.0, solution="left"),
            InvalidParameter,
            "solution",
        ),
        (
            lambda: aim_hit((9.0, 0.0), (9.3, 0.3), 1.0, stone=Stone(0.1, 4.0, 0.3, 0.8)),
            InvalidParameter,
            "restitution = 0.8",
        ),
    ],
)
def test_bad_inputs_raise_typed_errors(call, error, text):
    """Each bad input gets its own typed error whose message names the value."""
    with pytest.raises(error) as err:
        call()
    assert isinstance(err.value, CurlbotError)
    assert text in str(err.value)


# --- Inverse with curl: draws and hits on a curling ice, solved on the forward model ---------

import dataclasses  # noqa: E402

from sim.batch import as_spin_dynamics  # noqa: E402
from sim.ice import FreeGlide, dynamics_for, get_ice  # noqa: E402
from sim.inverse import ACCEPT_TOL_M  # noqa: E402
from sim.multistone import simulate_throw  # noqa: E402
from sim.params import WCF_SHEET, WCF_STONE  # noqa: E402
from sim.throw import Throw  # noqa: E402

W = math.pi / 2  # Digital Curling's release spin [rad/s]
MM = 1e-3
ICES = {"wcf": (WCF_SHEET, WCF_STONE), "paper_curl": (PAPER_SHEET, PAPER_STONE)}
DRAWS = {
    # (x, y) targets on each sheet: the tee, the sides of the house, the back and the front of
    # the house (the longest draws), and a short one (on the WCF sheet just past the hog line).
    "wcf": [
        (40.234, 0.0),
        (40.234, 1.75),
        (40.234, -1.75),
        (41.95, 0.6),
        (38.5, -0.9),
        (34.5, 0.5),
    ],
    "paper_curl": [(9.4, 0.0), (9.4, 0.62), (9.4, -0.62), (9.95, 0.3), (8.85, -0.4), (6.5, 0.2)],
}


def _draw_cases():
    for ice, targets in DRAWS.items():
        for spin in (W, -W):
            for target in targets:
                yield pytest.param(ice, spin, target, id=f"{ice}-{spin:+.2f}-{target}")


@pytest.mark.parametrize("ice, spin, target", list(_draw_cases()))
def test_curled_draw_rests_on_the_target(ice, spin, target):
    """The draw stays in play and rests on the target in the simulator to 1 mm (measured: below
    2e-13 m), and the exact glide agrees to the solve's tolerance."""
    sheet, stone = ICES[ice]
    y0 = 0.3 * sheet.half_width_m
    throw = aim_draw(*target, y0, sheet=sheet, stone=stone, spin=spin, ice=ice)
    assert (throw.x0, throw.y0, throw.spin) == (sheet.throw_line_m, y0, spin)
    result = simulate_throw(throw, (), sheet, stone, ice=ice)
    assert bool(result.in_play[0])
    assert math.hypot(*(result.final_xy[0] - target)) < MM
    rest = FreeGlide(get_ice(ice)).rest_position([throw.x0, throw.y0], throw.velocity, spin)
    assert math.hypot(*(rest - target)) < ACCEPT_TOL_M


@pytest.mark.parametrize("ice", list(ICES))
def test_the_curl_shows_in_the_heading(ice):
    """A counter-clockwise stone curls left, so it is aimed right of the target; a clockwise
    one left of it; without spin the stone goes straight at the target (with the ice's
    friction: the speed that glides the chord)."""
    sheet, stone = ICES[ice]
    x = sheet.house_center_m
    ccw, cw, straight = (
        aim_draw(x, 0.0, sheet=sheet, stone=stone, spin=w, ice=ice) for w in (W, -W, 0.0)
    )
    assert ccw.heading < 0.0 < cw.heading and straight.heading == 0.0
    glide = FreeGlide(get_ice(ice))
    assert float(glide.distance_to_rest(straight.velocity)) == pytest.approx(
        x - sheet.throw_line_m, abs=1e-9
    )


@pytest.mark.parametrize("ice", list(ICES))
@pytest.mark.parametrize("target_side", [1.0, -1.0])
def test_draw_mirrors_with_the_spin(ice, target_side):
    """Target y -> -y, release y0 -> -y0 and spin -> -spin mirror the throw to 1e-9
    (measured: bit for bit, the glide is mirror-exact)."""
    sheet, stone = ICES[ice]
    x, y = DRAWS[ice][1]
    y0 = -0.2 * sheet.half_width_m
    a = aim_draw(x, target_side * y, y0, sheet=sheet, stone=stone, spin=W, ice=ice)
    b = aim_draw(x, -target_side * y, -y0, sheet=sheet, stone=stone, spin=-W, ice=ice)
    assert a.y0 == pytest.approx(-b.y0, abs=1e-9)
    assert a.heading == pytest.approx(-b.heading, abs=1e-9)
    assert a.speed == pytest.approx(b.speed, abs=1e-9)


@pytest.mark.parametrize(
    "ice, target, y0",
    [("wcf", (40.234, 2.1), 2.0), ("wcf", (41.0, 2.2), 2.2), ("paper_curl", (9.4, 0.65), 0.6)],
)
def test_a_target_the_curl_makes_unreachable(ice, target, y0):
    """From a release beside the left side line to a target beside it, a clockwise stone must
    be aimed further left and curls back: its only path crosses the side line, so the draw is
    refused (reason ``leaves_play``); the counter-clockwise stone, aimed right, makes it."""
    sheet, stone = ICES[ice]
    with pytest.raises(UnreachableTarget) as err:
        aim_draw(*target, y0, sheet=sheet, stone=stone, spin=-W, ice=ice)
    assert err.value.reason == "leaves_play" and "side line" in str(err.value)
    throw = aim_draw(*target, y0, sheet=sheet, stone=stone, spin=W, ice=ice)
    result = simulate_throw(throw, (), sheet, stone, ice=ice)
    assert bool(result.in_play[0]) and math.hypot(*(result.final_xy[0] - target)) < MM


def test_paper_ice_keeps_the_closed_forms():
    """spin = 0 on the paper's ice (None or by name) is today's eq 20 and eq 21-29, bit for bit;
    a spin there is carried by the throw and changes nothing else (frictionless stones)."""
    draw = aim_draw(9.4, 0.3, -0.2)
    assert aim_draw(9.4, 0.3, -0.2, spin=0.0, ice=None) == draw
    assert aim_draw(9.4, 0.3, -0.2, ice="paper") == draw
    spun = aim_draw(9.4, 0.3, -0.2, spin=1.0, ice="paper")
    assert dataclasses.replace(spun, spin=0.0) == draw and spun.spin == 1.0
    hit = aim_hit((9.0, 0.12), (9.3, -0.45), 0.5)
    assert aim_hit((9.0, 0.12), (9.3, -0.45), 0.5, spin=0.0, ice="paper") == hit
    spun_hit = aim_hit((9.0, 0.12), (9.3, -0.45), 0.5, spin=-1.0)
    assert dataclasses.replace(spun_hit.throw, spin=0.0) == hit.throw


def _path_point(glide, throw, x):
    """Where the glide of ``throw`` crosses x [m]: its centre (2,) and velocity (2,)."""
    p0, v0 = np.array([throw.x0, throw.y0]), np.array(throw.velocity)
    low, high = 0.0, float(glide.rest_time(v0, throw.spin))
    for _ in range(60):
        mid = 0.5 * (low + high)
        if glide.state_at(p0, v0, throw.spin, mid)[0].reshape(2)[0] < x:
            low = mid
        else:
            high = mid
    p, v, _ = glide.state_at(p0, v0, throw.spin, low)
    return p.reshape(2), v.reshape(2)


def forward_hit(ice, sheet, stone, throw, x_hit, offset):
    """A hit made forwards: the struck stone sits ``offset`` radii to the left of the thrown
    stone's path where it crosses ``x_hit`` (|offset| -> 2: the thinnest cut, 0: head on).
    Returns the request it meets (struck stone, the thrown stone's rest, the struck stone's
    travel to the end of its free glide) and the simulation."""
    glide = FreeGlide(get_ice(ice))
    p, v = _path_point(glide, throw, x_hit)
    u = v / np.hypot(*v)
    p2 = p + offset * stone.radius_m * np.array([-u[1], u[0]])
    result = simulate_throw(throw, [p2], sheet, stone, ice=ice)
    assert result.collisions == 1 and bool(result.in_play[0])
    travel = struck_travel(result, ice, p2)
    return p2, result.final_xy[0], travel


def struck_travel(result, ice, p2):
    """The struck stone's travel [m] in ``result``: from ``p2`` to the end of its free glide
    after the impact (a stone that left play is followed beyond the line)."""
    t_hit = result.events[0].time_s
    v, w = result.velocity_at(t_hit)[1:2], result.sample_spin([t_hit])[0, 1:2]
    glide = as_spin_dynamics(dynamics_for(get_ice(ice), result.stone))
    end, _, _ = glide.advance(np.reshape(p2, (1, 2)), v, w, glide.rest_time(v, w))
    return float(np.hypot(*(end[0] - p2)))


def assert_hit_meets(hit, p2, goal, travel, ice, sheet, stone, others=()):
    """The returned hit, simulated: one impact, the thrown stone first on the struck one, the
    thrown stone in play within 1 mm of its goal, the struck stone's travel within 1 mm."""
    result = simulate_throw(hit.throw, [p2, *others], sheet, stone, ice=ice)
    assert [(e.i, e.j) for e in result.events] == [(0, 1)]
    assert bool(result.in_play[0])
    assert math.hypot(*(result.final_xy[0] - goal)) < MM
    assert abs(struck_travel(result, ice, p2) - travel) < MM
    return result


HITS = {
    # (release y0 [m], speed [m/s], x of the hit [m], offset [radii]) of the forward hits.
    "wcf": [
        (0.0, 2.2, 40.2, 1.0),  # half a stone on the tee: a takeout (the struck stone leaves)
        (0.0, 2.2, 38.5, -1.5),  # thin, the struck stone rolls to the side of the house
        (0.3, 2.2, 37.0, 0.2),  # nearly head on: the thrown stone stops near the contact
        (-0.4, 2.1, 39.0, 1.96),  # the thinnest cut: the struck stone moves 0.05 m
        (0.0, 2.5, 41.0, -0.6),  # a hard hit at the back of the house
    ],
    "paper_curl": [
        (0.1, 1.05, 9.4, 1.0),
        (-0.2, 1.0, 8.8, -1.5),
        (0.0, 1.1, 9.0, 0.2),
        (0.2, 0.98, 9.0, 1.97),
        (-0.1, 1.2, 9.7, -0.6),
    ],
}


AIM_OFF = {"wcf": 0.02, "paper_curl": 0.03}
"""Heading [rad] of the forward hits against their curl."""


def _hit_cases():
    for ice, cases in HITS.items():
        for spin in (W, -W):
            for y0, speed, x_hit, offset in cases:
                yield pytest.param(
                    ice, spin, y0, speed, x_hit, offset, id=f"{ice}-{spin:+.2f}-{x_hit}-{offset}"
                )


@pytest.mark.parametrize("ice, spin, y0, speed, x_hit, offset", list(_hit_cases()))
def test_curled_hit_meets_the_request(ice, spin, y0, speed, x_hit, offset):
    """Requests made by forward hits (so a solution exists), from half-ball to the thinnest cuts
    and nearly head-on hits: the throw aim_hit returns meets them in the simulator to 1 mm
    (measured: below 1e-9 m), and with the branch the forward hit took it is that hit's throw
    (to 1e-6; measured 1e-14 to 5e-9)."""
    sheet, stone = ICES[ice]
    heading = -AIM_OFF[ice] * math.copysign(1.0, spin)  # aimed against the curl
    made = Throw(sheet.throw_line_m, y0, speed, heading, spin)
    p2, goal, travel = forward_hit(ice, sheet, stone, made, x_hit, offset)
    hit = aim_hit(p2, goal, travel, sheet=sheet, stone=stone, spin=spin, ice=ice)
    assert hit.throw.spin == spin
    assert_hit_meets(hit, p2, goal, travel, ice, sheet, stone)
    branch = "paper" if offset > 0 else "other"
    same = aim_hit(p2, goal, travel, sheet=sheet, stone=stone, spin=spin, ice=ice, solution=branch)
    assert same.branch == branch
    t = same.throw
    assert abs(t.y0 - made.y0) < 1e-6 and abs(t.heading - made.heading) < 1e-6
    assert abs(t.speed - made.speed) < 1e-6


@pytest.mark.parametrize("ice", list(ICES))
def test_hit_mirrors_with_the_spin(ice):
    """The mirrored request (every y -> -y) with the opposite spin gives the mirrored throw to
    1e-9 (y0 -> -y0, phi0 -> -phi0, the same speed), the branch names swapped."""
    sheet, stone = ICES[ice]
    y0, speed, x_hit, offset = HITS[ice][0]
    made = Throw(sheet.throw_line_m, y0, speed, -AIM_OFF[ice], W)
    p2, goal, travel = forward_hit(ice, sheet, stone, made, x_hit, offset)
    flip = np.array([1.0, -1.0])
    a = aim_hit(p2, goal, travel, sheet=sheet, stone=stone, spin=W, ice=ice)
    b = aim_hit(p2 * flip, goal * flip, travel, sheet=sheet, stone=stone, spin=-W, ice=ice)
    assert a.throw.y0 == pytest.approx(-b.throw.y0, abs=1e-9)
    assert a.throw.heading == pytest.approx(-b.throw.heading, abs=1e-9)
    assert a.throw.speed == pytest.approx(b.throw.speed, abs=1e-9)
    assert {a.branch, b.branch} == {"paper", "other"}


@pytest.mark.parametrize("ice", list(ICES))
@pytest.mark.parametrize("spin", [W, -W])
def test_hit_with_stone_friction_accounts_for_it(ice, spin):
    """With Digital Curling's stone friction (0.2) the impact turns the stones off the line of
    centres and the thrown stone's spin enters the slip: the solve uses the exact impact, so the
    request is met in the simulator to 1 mm; the same throw without stone friction misses it by
    centimetres."""
    sheet, stone = ICES[ice]
    rough = dataclasses.replace(stone, contact_friction=0.2)
    y0, speed, x_hit, offset = HITS[ice][0]
    made = Throw(sheet.throw_line_m, y0, speed, -AIM_OFF[ice] * math.copysign(1.0, spin), spin)
    p2, goal, travel = forward_hit(ice, sheet, rough, made, x_hit, offset)
    hit = aim_hit(p2, goal, travel, sheet=sheet, stone=rough, spin=spin, ice=ice)
    result = assert_hit_meets(hit, p2, goal, travel, ice, sheet, rough)
    assert abs(float(result.sample_spin([result.events[0].time_s])[0, 1])) > 0.1  # it turns
    smooth = simulate_throw(hit.throw, [p2], sheet, stone, ice=ice)  # friction left out
    assert math.hypot(*(smooth.final_xy[0] - goal)) > 0.01


def test_stone_friction_on_the_paper_ice_is_solved_too():
    """On the paper's straight ice stone friction alone breaks eq 21-29 (the struck stone does
    not leave along the normal); the forward solve meets the request (the eq 21-29 throw misses
    it by centimetres)."""
    rough = dataclasses.replace(PAPER_STONE, contact_friction=0.2)
    request = ((9.0, 0.12), (9.3, -0.45), 0.5)
    hit = aim_hit(*request, stone=rough)
    assert_hit_meets(hit, np.array(request[0]), request[1], request[2], "paper", PAPER_SHEET, rough)
    paper = aim_hit(*request).throw
    missed = simulate_throw(paper, [request[0]], PAPER_SHEET, rough).final_xy[0]
    assert math.hypot(*(missed - request[1])) > 0.01


def test_a_stone_on_the_curled_approach_blocks_the_hit():
    """A guard on the curled approach (not on the straight line from release to contact) is
    hit first in the simulator: the hit is refused as ``blocked``."""
    sheet, stone = ICES["wcf"]
    y0, speed, x_hit, offset = HITS["wcf"][0]
    made = Throw(sheet.throw_line_m, y0, speed, -AIM_OFF["wcf"], W)
    p2, goal, travel = forward_hit("wcf", sheet, stone, made, x_hit, offset)
    free = aim_hit(p2, goal, travel, sheet=sheet, stone=stone, spin=W, ice="wcf", solution="paper")
    guard, _ = _path_point(FreeGlide(get_ice("wcf")), free.throw, 36.0)
    with pytest.raises(UnreachableTarget) as err:
        aim_hit(
            p2, goal, travel, others_xy=[guard], sheet=sheet, stone=stone, spin=W, ice="wcf",
            solution="paper",
        )  # fmt: skip
    assert err.value.reason == "blocked"


def test_a_hit_the_curl_puts_out_of_reach():
    """A request whose release would be off the sheet (the struck stone on the left side of
    the house, the thrown stone to stop far right of it) is refused with the reasons of both
    branches; so is a thrown goal short of the WCF sheet's far hog line (out of play there)."""
    sheet, stone = ICES["wcf"]
    with pytest.raises(UnreachableTarget) as err:
        aim_hit((40.0, 2.0), (40.3, -2.1), 1.0, sheet=sheet, stone=stone, spin=W, ice="wcf")
    assert err.value.reason == "no_feasible_branch"
    assert "paper:" in str(err.value) and "other:" in str(err.value)
    with pytest.raises(InvalidParameter, match="hog line"):
        aim_hit((36.0, 0.0), (33.0, 0.5), 1.0, sheet=sheet, stone=stone, spin=W, ice="wcf")
    with pytest.raises(InvalidParameter, match="hog line"):
        aim_draw(33.9, 0.0, sheet=sheet, stone=stone, spin=W, ice="wcf")


@pytest.mark.parametrize(
    "call, text",
    [
        (lambda: aim_draw(9.4, 0.0, spin=NAN, ice="paper_curl"), "spin = nan"),
        (lambda: aim_draw(9.4, 0.0, spin=INF), "spin = inf"),
        (lambda: aim_draw(9.4, 0.0, spin=11.0, ice="paper_curl"), "spin = 11.0"),
        (lambda: aim_draw(9.4, 0.0, spin="1"), "spin"),
        (lambda: aim_draw(9.4, 0.0, ice="pebble"), "ice = 'pebble'"),
        (lambda: aim_draw(9.4, 0.0, ice=3), "ice = 'int'"),
        (lambda: aim_hit((9.0, 0.12), (9.3, -0.45), 0.5, spin=NAN), "spin = nan"),
        (lambda: aim_hit((9.0, 0.12), (9.3, -0.45), 0.5, ice="pebble"), "one of fcv1"),
    ],
)
def test_bad_spin_or_ice_raises_invalid_parameter(call, text):
    with pytest.raises(InvalidParameter) as err:
        call()
    assert text in str(err.value)


def test_a_hit_among_overlapping_stones_is_refused_as_such():
    """An other stone overlapping the struck one, or two others on one spot, is no layout:
    OverlappingStones naming them (the struck stone is stone 0), not a blocked path."""
    from robots.errors import OverlappingStones

    with pytest.raises(OverlappingStones, match="stones 0 and 1 overlap"):
        aim_hit((8.0, 0.0), (8.5, -0.4), 0.5, others_xy=[(8.0, 0.05)])
    with pytest.raises(OverlappingStones, match="stones 1 and 2 overlap"):
        aim_hit((8.0, 0.0), (8.5, -0.4), 0.5, others_xy=[(6.0, 0.5), (6.0, 0.5)])
