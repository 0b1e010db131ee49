"""The exact free glide on CurlingIce ice (sim.ice.glide) against a fine ODE integration, its
symmetries and its contract; the calibrated presets and FCV1's magnitudes (sim.ice.presets).

Tolerances. The reference is scipy's DOP853 at rtol 1e-12, atol 1e-14, restarted at every kink
of the laws (the spin stopping, the speed crossing v_min); it is converged to about 1e-11 m
(rtol 1e-13 moves it by less). On 240 random launches (up to 4 m/s, spins 1e-3 to 3 rad/s of
both signs) the glide measured within 7e-11 m of it at rest and 4e-10 m along the way, so 1e-8 m
is a bound with a factor of 25 of margin that still fails on any real defect (the target is
1e-6 m). Identities that hold by construction (the mirror, a
straight line without spin) are checked exactly; compositions to rounding (1e-9 m).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from robots.errors import InvalidParameter
from sim.dynamics import StraightLineDynamics
from sim.ice import FCV1_ICE, ICE_MODELS, CurlingIce, FreeGlide, PaperIce, get_ice
from sim.ice.glide import _tables
from sim.ice.presets import (
    PAPER_CURL_ICE,
    PRESETS,
    TYPICAL_SPIN_RAD_S,
    WCF_ICE,
    derive_curl_preset,
    tee_draw,
)
from sim.params import MAX_SPEED_M_S, PAPER_SHEET, PAPER_STONE, WCF_SHEET

REFERENCE_TOL_M = 1e-8


def reference(ice, p0, v0, w0, times=()):
    """Fine time-domain integration of (x, y, v, heading, w); the states at ``times`` and at
    rest (the speed cut at 1e-10 m/s, 3e-10 s and 1e-19 m before the true rest)."""
    g, a, b, c = ice.gravity_m_s2, ice.friction_a_m_s, ice.friction_b_m_s, ice.friction_c
    k, p, q, vm = ice.curl_gain, ice.curl_exponent, ice.spin_decay, ice.spin_decay_min_speed_m_s
    state = np.array([p0[0], p0[1], math.hypot(*v0), math.atan2(v0[1], v0[0]), float(w0)])
    times = np.asarray(times, dtype=float)
    t, out = 0.0, {}

    def rhs(_t, s, spinning):
        v = max(s[2], 0.0)
        sign = math.copysign(1.0, s[4]) if spinning else 0.0
        turn = sign * k * v**-p if v > 0.0 else 0.0
        return [
            v * math.cos(s[3]),
            v * math.sin(s[3]),
            -g * (a / (v + b) + c),
            turn,
            -sign * q / max(v, vm),
        ]

    def stop(_t, s, _spinning):
        return s[2] - 1e-10

    def spin_ends(_t, s, _spinning):
        return s[4]

    def slow(_t, s, _spinning):
        return s[2] - vm

    for event in (stop, spin_ends, slow):
        event.terminal = True
    while True:
        spinning = state[4] != 0.0
        events = [stop] + ([spin_ends] if spinning else []) + ([slow] if state[2] > vm else [])
        sol = solve_ivp(
            rhs,
            (t, 1e4),
            state,
            method="DOP853",
            rtol=1e-12,
            atol=1e-14,
            events=events,
            args=(spinning,),
            dense_output=True,
        )
        inside = times[(times >= t) & (times <= sol.t[-1])]
        for ti in inside:
            out[float(ti)] = sol.sol(ti)
        t, state = sol.t[-1], sol.y[:, -1].copy()
        fired = {events[i] for i, e in enumerate(sol.t_events) if len(e)}
        if stop in fired or sol.status == 0:
            break
        if spin_ends in fired:
            state[4] = 0.0
        if slow in fired:
            state[2] = min(state[2], vm * (1.0 - 1e-16))
    rest = state.copy()
    for ti in times[times > t]:
        out[float(ti)] = rest
    return out, rest, t


# Launch speed [m/s], spin [rad/s]: draws to takeouts, both spins, spins that stop early
# (FCV1 loses about 1.0 rad/s of spin on a 2 m/s glide), no spin, a slow stone.
CASES = [
    (2.09, math.pi / 2),
    (2.09, -math.pi / 2),
    (4.0, 1.0),
    (3.5, -0.8),
    (3.0, 0.0),
    (2.0, 0.3),
    (2.0, -0.05),
    (1.0, 0.05),
    (0.5, -0.01),
    (0.2, 3.0),
]


@pytest.mark.parametrize("ice", [FCV1_ICE, WCF_ICE, PAPER_CURL_ICE], ids=lambda i: i.name)
def test_rest_positions_and_times_match_the_reference(ice):
    glide = FreeGlide(ice)
    worst = 0.0
    for speed, spin in CASES:
        if ice is PAPER_CURL_ICE and speed > 2.0:
            continue  # a 0.075 m/s^2 stone at 4 m/s glides 107 m: beyond MAX_COORDINATE_M
        heading = 0.3 * spin - 0.1
        v0 = (speed * math.cos(heading), speed * math.sin(heading))
        _, rest, t_rest = reference(ice, (1.5, -0.25), v0, spin)
        got = glide.rest_position([1.5, -0.25], v0, spin)
        worst = max(worst, float(np.hypot(*(got - rest[:2]))))
        assert float(glide.rest_time(v0, spin)) == pytest.approx(t_rest, abs=1e-8)
    assert worst < REFERENCE_TOL_M


def test_states_along_the_glide_match_the_reference():
    glide = FreeGlide(FCV1_ICE)
    times = np.concatenate([np.linspace(0.0, 30.0, 61), [1e-6, 24.2, 24.29]])
    for speed, spin in [(2.09, 0.3), (3.0, -1.2), (1.2, 0.02)]:
        v0 = (speed, 0.05 * speed)
        states, _, _ = reference(FCV1_ICE, (11.888, 0.1), v0, spin, times)
        p, v, w = glide.state_at([11.888, 0.1], v0, spin, times)
        ref = np.array([states[float(t)] for t in times])
        ref_v = ref[:, 2:3] * np.stack([np.cos(ref[:, 3]), np.sin(ref[:, 3])], axis=1)
        assert np.max(np.hypot(*(p - ref[:, :2]).T)) < REFERENCE_TOL_M
        assert np.max(np.hypot(*(v - ref_v).T)) < 1e-9
        assert np.max(np.abs(w - ref[:, 4])) < 1e-9


def test_the_slowest_ice_accepted_keeps_the_glides_accuracy():
    """At the floor of the decelerations an ice may have (0.005 m/s^2 at 10 m/s) the closed
    forms still agree with the reference (measured 1.6e-9 m); below it, where they part by
    metres, the glide refuses the ice naming the deceleration and its range (the ice itself,
    which the stepped mode also takes, is valid)."""
    from sim.ice.glide import DECELERATION_RANGE_M_S2

    floor = DECELERATION_RANGE_M_S2[0]
    scale = floor / FCV1_ICE.deceleration(MAX_SPEED_M_S)
    slow = dataclasses.replace(
        FCV1_ICE, friction_a_m_s=FCV1_ICE.friction_a_m_s * scale,
        friction_c=FCV1_ICE.friction_c * scale,
    )  # fmt: skip
    assert slow.deceleration(MAX_SPEED_M_S) == pytest.approx(floor)
    glide, times = FreeGlide(slow), np.array([5.0, 30.0, 60.0])
    for speed, spin in [(3.0, math.pi / 2), (1.0, -0.4)]:
        states, _, _ = reference(slow, (0.0, 0.0), (speed, 0.0), spin, times)
        p, _, _ = glide.state_at([0.0, 0.0], [speed, 0.0], spin, times)
        ref = np.array([states[float(t)][:2] for t in times])
        assert np.max(np.hypot(*(p - ref).T)) < REFERENCE_TOL_M
    for kw in (dict(gravity_m_s2=1e-3), dict(friction_a_m_s=0.0, friction_c=1e-6)):
        with pytest.raises(InvalidParameter, match=r"mu\(10 m/s\).*in \[0.005, 20\] m/s\^2"):
            FreeGlide(dataclasses.replace(FCV1_ICE, **kw))
    with pytest.raises(InvalidParameter, match=r"mu\(0 m/s\)"):
        FreeGlide(dataclasses.replace(FCV1_ICE, friction_a_m_s=5.0))


def test_batch_shapes_that_do_not_broadcast_and_huge_spins_are_refused():
    """Each public method names the arguments whose batch shapes do not broadcast (numpy's own
    ValueError before), and a spin beyond MAX_SPIN_RAD_S is refused as everywhere else (a
    spin of 1e300 was taken, and the turn to rest came out inf)."""
    glide = FreeGlide(FCV1_ICE)
    p3, v2 = np.zeros((3, 2)), np.tile([2.0, 0.0], (2, 1))
    calls = [
        lambda: glide.rest_position(p3, v2, 0.5),
        lambda: glide.state_at(p3, v2, 0.5, 1.0),
        lambda: glide.rest_time(v2, np.zeros(3)),
        lambda: glide.rotation_to_rest(v2, np.zeros(3)),
        lambda: glide.time_at_speed(v2, np.zeros(3)),
    ]
    for call in calls:
        with pytest.raises(InvalidParameter, match="batch shapes that broadcast"):
            call()
    for spin in (1e300, -11.0):
        with pytest.raises(InvalidParameter, match=r"\|spin\| <= 10 rad/s"):
            glide.rotation_to_rest([2.0, 0.0], spin)
        with pytest.raises(InvalidParameter, match=r"\|spin\| <= 10 rad/s"):
            glide.state_at([0.0, 0.0], [2.0, 0.0], spin, 1.0)


def test_spin_that_stops_before_the_stone_then_goes_straight():
    # FCV1 loses 1.0 rad/s of spin on this 2 m/s glide: 0.3 rad/s stops while it still slides.
    glide = FreeGlide(FCV1_ICE)
    v0 = (2.0, 0.0)
    assert float(glide.spin_decay_to_rest(v0)) > 0.3
    rest_time = float(glide.rest_time(v0, 0.3))
    t = np.linspace(0.0, rest_time, 4001)
    p, v, w = glide.state_at([0.0, 0.0], v0, 0.3, t)
    stopped = np.flatnonzero(w == 0.0)
    assert stopped.size and stopped[0] > 0 and t[stopped[0]] < rest_time - 1.0
    assert np.all(w[: stopped[0]] > 0.0) and np.all(w[stopped[0] :] == 0.0)
    # From there on the heading is constant and the path a straight segment.
    moving = stopped[:-1]
    headings = np.arctan2(v[moving, 1], v[moving, 0])
    assert np.ptp(headings) < 1e-12
    d = p[stopped] - p[stopped[0]]
    lateral = d[:, 0] * math.sin(headings[0]) - d[:, 1] * math.cos(headings[0])
    assert np.max(np.abs(lateral)) < 1e-11
    # Before the stop the heading still turns (to the left for positive spin).
    assert headings[0] > 0.05
    # The reference agrees on where it ends.
    _, rest, _ = reference(FCV1_ICE, (0.0, 0.0), v0, 0.3)
    assert np.hypot(*(p[-1] - rest[:2])) < REFERENCE_TOL_M


def test_mirror_symmetry_is_exact():
    rng = np.random.default_rng(7)
    n = 2000
    glide = FreeGlide(FCV1_ICE)
    speed = rng.uniform(0.0, 4.0, n)
    speed[:5] = 0.0
    heading = rng.uniform(-math.pi, math.pi, n)
    p = np.stack([rng.uniform(0.0, 40.0, n), rng.uniform(-2.0, 2.0, n)], axis=1)
    v = np.stack([speed * np.cos(heading), speed * np.sin(heading)], axis=1)
    w = rng.choice([-1.0, 1.0], n) * rng.choice([0.0, 0.01, 0.3, 1.0, math.pi / 2, 5.0], n)
    t = rng.uniform(0.0, 40.0, n)
    flip = np.array([1.0, -1.0])
    rest, rest_m = glide.rest_position(p, v, w), glide.rest_position(p * flip, v * flip, -w)
    assert np.array_equal(rest_m, rest * flip)
    (p1, v1, w1), (p2, v2, w2) = (
        glide.state_at(p, v, w, t),
        glide.state_at(p * flip, v * flip, -w, t),
    )
    assert np.array_equal(p2, p1 * flip)
    assert np.array_equal(v2, v1 * flip)
    assert np.array_equal(w2, -w1)
    rot = glide.rotation_to_rest(v, w)
    assert np.array_equal(glide.rotation_to_rest(v * flip, -w), -rot)


def test_no_spin_is_a_straight_line():
    glide = FreeGlide(FCV1_ICE)
    t = np.linspace(0.0, 40.0, 401)
    p, v, w = glide.state_at([11.888, 0.37], [2.3, 0.0], 0.0, t)
    assert np.all(p[:, 1] == 0.37) and np.all(v[:, 1] == 0.0) and np.all(w == 0.0)
    # Along any heading: on the line of launch to rounding, and as long as S(v0).
    direction = np.array([math.cos(2.0), math.sin(2.0)])
    p, _, _ = glide.state_at([30.0, 1.0], 2.5 * direction, 0.0, t)
    d = p - [30.0, 1.0]
    assert np.max(np.abs(d[:, 0] * direction[1] - d[:, 1] * direction[0])) < 1e-13
    assert np.hypot(*d[-1]) == pytest.approx(float(glide.distance_to_rest([2.5, 0.0])), 1e-14)


def test_composition_of_state_at():
    rng = np.random.default_rng(11)
    n = 3000
    glide = FreeGlide(FCV1_ICE)
    speed = rng.uniform(0.0, 4.0, n)
    heading = rng.uniform(-0.3, 0.3, n)
    p = np.stack([np.full(n, 11.888), rng.uniform(-1.0, 1.0, n)], axis=1)
    v = np.stack([speed * np.cos(heading), speed * np.sin(heading)], axis=1)
    w = rng.uniform(-2.0, 2.0, n)
    w[:300] = rng.uniform(-0.05, 0.05, 300)  # spins that stop early, often between t1 and t2
    rest = glide.rest_time(v, w)
    t1 = rng.uniform(0.0, 1.1, n) * rest
    t2 = rng.uniform(0.0, 1.1, n) * rest
    t1[:10] = 0.0
    once = glide.state_at(p, v, w, t1 + t2)
    twice = glide.state_at(*glide.state_at(p, v, w, t1), t2)
    assert np.max(np.hypot(*(twice[0] - once[0]).T)) < 1e-9
    assert np.max(np.hypot(*(twice[1] - once[1]).T)) < 1e-11
    assert np.max(np.abs(twice[2] - once[2])) < 1e-11


def test_state_at_is_continuous_and_its_velocity_the_derivative():
    glide = FreeGlide(FCV1_ICE)
    for spin in (math.pi / 2, 0.2, -0.02):
        rest = float(glide.rest_time([2.2, 0.0], spin))
        t = np.linspace(0.0, rest + 1.0, 20001)
        p, v, w = glide.state_at([0.0, 0.0], [2.2, 0.0], spin, t)
        step = np.hypot(*np.diff(p, axis=0).T)
        speed = np.hypot(*v.T)
        assert np.all(step <= speed[:-1] * np.diff(t) * (1 + 1e-9) + 1e-15)
        dt = 1e-5
        inner = t[1:-1][t[1:-1] < rest - 0.01]
        pp, _, _ = glide.state_at([0.0, 0.0], [2.2, 0.0], spin, inner + dt)
        pm, _, _ = glide.state_at([0.0, 0.0], [2.2, 0.0], spin, inner - dt)
        _, vc, _ = glide.state_at([0.0, 0.0], [2.2, 0.0], spin, inner)
        # Central differences: truncation ~ |a'| dt^2 / 6, rounding ~ 1e-14 m / 1e-5 s.
        assert np.max(np.hypot(*((pp - pm) / (2 * dt) - vc).T)) < 1e-7
        assert np.all(np.diff(np.abs(w)) <= 0.0)  # the spin only decays


def test_time_at_speed_and_speed_at_time_round_trip():
    glide = FreeGlide(WCF_ICE)
    v0 = np.array([2.0, 0.5])
    speeds = np.array([0.0, 1e-9, 1e-4, 0.001, 0.01, 0.5, 1.9, float(np.hypot(*v0))])
    t = glide.time_at_speed(v0, speeds)
    assert t[-1] == 0.0 and t[0] == pytest.approx(float(glide.rest_time(v0, 0.5)), abs=1e-12)
    assert np.all(np.diff(t) < 0.0)
    _, v, _ = glide.state_at([0.0, 0.0], v0, 0.5, t)
    assert np.allclose(np.hypot(*v.T), speeds, rtol=1e-12, atol=1e-15)


def test_closed_forms_match_quadrature():
    for ice in (FCV1_ICE, PAPER_CURL_ICE, dataclasses.replace(FCV1_ICE, friction_c=0.0)):
        laws = _tables(ice).laws

        def decel(u, ice=ice):
            return ice.deceleration(u)

        vm, q = ice.spin_decay_min_speed_m_s, ice.spin_decay
        for v in (1e-6, 1e-3, 0.05, 0.7, 2.3, 4.0, 10.0):
            arr = np.array([v])
            t_ref = quad(lambda u: 1.0 / decel(u), 0.0, v, epsabs=0, epsrel=2e-14)[0]
            s_ref = quad(lambda u: u / decel(u), 0.0, v, epsabs=0, epsrel=2e-14)[0]
            d_ref = quad(
                lambda u, q=q, vm=vm: q / (max(u, vm) * decel(u)),
                0.0,
                v,
                points=[vm] if v > vm else None,
                epsabs=0,
                epsrel=2e-14,
                limit=200,
            )[0]
            assert laws.time(arr)[0] == pytest.approx(t_ref, rel=1e-12)
            assert laws.distance(arr)[0] == pytest.approx(s_ref, rel=1e-12)
            assert laws.spin_decay(arr)[0] == pytest.approx(d_ref, rel=1e-11)


def test_heading_and_displacement_tables_match_quadrature():
    ice = FCV1_ICE
    tables = _tables(ice)
    k, p = ice.curl_gain, ice.curl_exponent

    def heading(v):
        # The u**-p singularity integrated exactly by QUADPACK's algebraic weight.
        return quad(
            lambda u: k / ice.deceleration(u), 0.0, v, weight="alg", wvar=(-p, 0.0), epsrel=1e-13
        )[0]

    for v in (1e-8, 3e-5, 0.004, 0.1, 1.3, 3.7, 9.9):
        arr = np.array([v])
        assert tables.heading_to_rest(arr)[0] == pytest.approx(heading(v), rel=1e-11, abs=1e-15)
        parts = [
            quad(
                lambda u, part=part: part(np.exp(-1j * heading(u))) * u / ice.deceleration(u),
                0.0,
                v,
                epsabs=1e-13,
                epsrel=1e-12,
                limit=200,
            )[0]
            for part in (np.real, np.imag)
        ]
        got = tables.displacement_to_rest(arr)[0]
        assert abs(got - complex(*parts)) < 1e-9 * max(1.0, abs(got))


def test_constant_friction_is_the_straight_line_model():
    straight = StraightLineDynamics.for_stone(PAPER_STONE)
    glide = FreeGlide(dataclasses.replace(PAPER_CURL_ICE, curl_gain=0.0))
    v = np.array([[0.9566, 0.0], [0.3, 0.4], [2.0, -1.0]])
    assert np.allclose(glide.rest_time(v, 0.5), straight.rest_time(v), rtol=1e-14)
    rest = glide.rest_position(np.zeros(2), v, 0.5)
    expected, _ = straight.advance(np.zeros((3, 2)), v, straight.rest_time(v))
    assert np.allclose(rest, expected, rtol=1e-15, atol=1e-15)


def test_acceleration_bound_holds_along_glides():
    glide = FreeGlide(FCV1_ICE)
    t = np.linspace(0.0, 30.0, 30001)
    _, v, _ = glide.state_at([0.0, 0.0], [3.0, 0.0], 1.0, t)
    accel = np.hypot(*(np.diff(v, axis=0) / np.diff(t)[:, None]).T)
    speed = np.hypot(*v.T)
    assert np.all(accel <= glide.acceleration_bound(speed[:-1]) * (1 + 1e-6))


def test_bad_input_is_refused():
    glide = FreeGlide(FCV1_ICE)
    p, v = [0.0, 0.0], [2.0, 0.0]
    with pytest.raises(InvalidParameter, match="spin"):
        glide.state_at(p, v, math.nan, 1.0)
    with pytest.raises(InvalidParameter, match="spin"):
        glide.rest_position(p, v, [0.1, math.inf])
    with pytest.raises(InvalidParameter, match="t = -0.5"):
        glide.state_at(p, v, 0.1, [1.0, -0.5])
    with pytest.raises(InvalidParameter, match="t = nan"):
        glide.state_at(p, v, 0.1, math.nan)
    with pytest.raises(InvalidParameter, match="MAX_SPEED_M_S"):
        glide.rest_position(p, [MAX_SPEED_M_S, 0.1], 0.1)
    with pytest.raises(InvalidParameter, match="MAX_SPEED_M_S"):
        glide.rest_time([[1.0, 0.0], [0.0, 10.5]], 0.0)
    with pytest.raises(InvalidParameter, match="position"):
        glide.rest_position([math.nan, 0.0], v, 0.1)
    with pytest.raises(InvalidParameter, match="position"):
        glide.rest_position([[0.0, 0.0], [math.inf, 0.0]], v, 0.1)
    with pytest.raises(InvalidParameter, match="velocity"):
        glide.rest_position(p, [1.0, 0.0, 0.0], 0.1)
    with pytest.raises(InvalidParameter, match="velocity"):
        glide.rest_position(p, "fast", 0.1)
    with pytest.raises(InvalidParameter, match="spin"):
        glide.rest_position(p, v, 0.1 + 1j)
    with pytest.raises(InvalidParameter, match="speed"):
        glide.time_at_speed(v, 2.5)
    with pytest.raises(InvalidParameter, match="speed"):
        glide.acceleration_bound(-1.0)
    with pytest.raises(InvalidParameter, match="ice"):
        FreeGlide(PaperIce())  # type: ignore[arg-type]
    assert glide.state_at(p, v, 0.1, math.inf)[1].tolist() == [0.0, 0.0]


def test_shapes_broadcast():
    glide = FreeGlide(FCV1_ICE)
    p, v, w = glide.state_at(
        [0.0, 0.0], [[2.0, 0.0], [1.0, 0.1]], 0.5, np.linspace(0, 5, 6)[:, None]
    )
    assert p.shape == (6, 2, 2) and v.shape == (6, 2, 2) and w.shape == (6, 2)
    assert glide.rest_position([0.0, 0.0], [2.0, 0.0], 0.5).shape == (2,)
    assert glide.rest_time([2.0, 0.0], [0.5, -0.5, 0.0]).shape == (3,)
    assert np.array_equal(
        p[:, 1], glide.state_at([0.0, 0.0], [1.0, 0.1], 0.5, np.linspace(0, 5, 6))[0]
    )


def test_spin_after_rest_decays_at_q_over_v_min():
    ice = dataclasses.replace(FCV1_ICE, spin_decay=0.001)
    glide = FreeGlide(ice)
    rest = float(glide.rest_time([1.0, 0.0], 2.0))
    left = 2.0 - float(glide.spin_decay_to_rest([1.0, 0.0]))
    _, v, w = glide.state_at([0.0, 0.0], [1.0, 0.0], 2.0, [rest, rest + 1.0, rest + 1e4])
    assert np.all(v == 0.0)
    assert w[0] == pytest.approx(left, abs=1e-12)
    assert w[1] == pytest.approx(left - 0.001 / 0.001 * 1.0, abs=1e-12)
    assert w[2] == 0.0


def test_rotation_to_rest_matches_the_integrated_spin():
    glide = FreeGlide(FCV1_ICE)
    for spin in (math.pi / 2, -0.3, 0.05, 3.0):
        rest = float(glide.rest_time([2.4, 0.0], spin))
        t = np.linspace(0.0, rest, 200001)
        _, _, w = glide.state_at([0.0, 0.0], [2.4, 0.0], spin, t)
        integral = float(np.sum(0.5 * (w[1:] + w[:-1]) * np.diff(t)))
        assert float(glide.rotation_to_rest([2.4, 0.0], spin)) == pytest.approx(integral, rel=2e-6)


def test_tables_are_cached_and_fast():
    _tables.cache_clear()
    start = time.perf_counter()
    FreeGlide(FCV1_ICE)
    build = time.perf_counter() - start
    start = time.perf_counter()
    FreeGlide(FCV1_ICE)
    assert time.perf_counter() - start < 0.01
    assert build < 0.5
    rng = np.random.default_rng(3)
    n = 100_000
    speed = rng.uniform(0.5, 4.0, n)
    v = np.stack([speed, rng.uniform(-0.1, 0.1, n)], axis=1)
    p = np.stack([np.full(n, 11.888), rng.uniform(-1.0, 1.0, n)], axis=1)
    w = rng.uniform(-3.0, 3.0, n)
    glide = FreeGlide(FCV1_ICE)
    best = math.inf
    for _ in range(3):
        start = time.perf_counter()
        glide.rest_position(p, v, w)
        best = min(best, time.perf_counter() - start)
    # Measured about 1.1e6 per second on one core; 1e5 is the requirement.
    assert n / best > 1e5


# --- FCV1's magnitudes and the presets ------------------------------------------------------


def test_fcv1_tee_draw_magnitudes():
    # From Digital Curling's throw point (the hack, 38.405 m from the tee): the issue's "about
    # 2.1 m and about 6 turns" at +-pi/2 rad/s; from the hog line 1.467 m and 5.15 turns.
    for spin in (math.pi / 2, -math.pi / 2):
        hack = tee_draw(FCV1_ICE, WCF_SHEET, spin, release_x_m=WCF_SHEET.start_line_m)
        assert hack.speed_m_s == pytest.approx(2.4033, abs=1e-4)
        assert math.copysign(1.0, spin) * hack.curl_m == pytest.approx(2.105, abs=0.001)
        assert math.copysign(1.0, spin) * hack.turns == pytest.approx(6.06, abs=0.01)
        assert 2.0 < abs(hack.curl_m) < 2.2 and 5.5 < abs(hack.turns) < 6.5
        hog = tee_draw(FCV1_ICE, WCF_SHEET, spin)
        assert hog.speed_m_s == pytest.approx(2.0897, abs=1e-4)
        assert abs(hog.curl_m) == pytest.approx(1.467, abs=0.001)
        assert abs(hog.turns) == pytest.approx(5.15, abs=0.01)
        # The rest point is on the tee circle of the release point, the curl to the spin's side.
        rest = np.array(hog.rest) - [WCF_SHEET.throw_line_m, 0.0]
        assert np.hypot(*rest) == pytest.approx(28.346, abs=1e-9)
        assert math.copysign(1.0, hog.curl_m) == math.copysign(1.0, spin)


def test_presets_are_registered():
    assert get_ice("wcf") is WCF_ICE and get_ice("paper_curl") is PAPER_CURL_ICE
    assert {"paper", "fcv1", "wcf", "paper_curl"} <= set(ICE_MODELS)
    assert all(isinstance(ICE_MODELS[name], CurlingIce) for name in PRESETS)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_presets_meet_their_targets(name):
    ice, sheet = PRESETS[name]
    travel = sheet.house_center_m - sheet.throw_line_m
    target = 1.1 if name == "wcf" else 1.1 / 28.346 * travel
    spin = TYPICAL_SPIN_RAD_S[name]
    draw = tee_draw(ice, sheet, spin)
    assert draw.curl_m == pytest.approx(target, rel=1e-4)
    assert draw.turns == pytest.approx(2.0, abs=0.005)
    # The curl does not depend on how fast the stone turns (0.1-3 rad/s), both ways.
    for s in (0.1, 0.25, 1.0, 3.0, -0.5):
        assert tee_draw(ice, sheet, s).curl_m == pytest.approx(math.copysign(target, s), rel=1e-4)
    if name == "wcf":
        assert (ice.friction_a_m_s, ice.friction_b_m_s, ice.friction_c) == (
            FCV1_ICE.friction_a_m_s,
            FCV1_ICE.friction_b_m_s,
            FCV1_ICE.friction_c,
        )
        assert draw.speed_m_s == pytest.approx(tee_draw(FCV1_ICE, sheet, spin).speed_m_s, 1e-3)
    else:
        assert ice.friction_a_m_s == 0.0
        assert ice.deceleration(1.0) == pytest.approx(PAPER_STONE.deceleration_m_s2, 1e-15)
        assert draw.speed_m_s == pytest.approx(math.sqrt(2 * 0.075 * travel), rel=1e-3)
    assert sheet is (WCF_SHEET if name == "wcf" else PAPER_SHEET)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_presets_are_their_derivation_rounded(name):
    ice, sheet = PRESETS[name]
    target = 1.1 if name == "wcf" else 1.1 / 28.346 * (sheet.house_center_m - sheet.throw_line_m)
    derived, spin = derive_curl_preset(ice, sheet, target)
    assert ice.curl_gain == pytest.approx(derived.curl_gain, rel=1e-4)
    assert ice.spin_decay == pytest.approx(derived.spin_decay, rel=1e-4)
    assert TYPICAL_SPIN_RAD_S[name] == pytest.approx(spin, abs=6e-4)


def test_the_papers_ice_has_one_name():
    """PaperIce is the paper's ice by name: another name would label its straight glides as
    an ice they were not simulated on."""
    assert PaperIce().name == "paper"
    for name in ("fcv1", "", 5):
        with pytest.raises(InvalidParameter, match="'paper'"):
            PaperIce(name=name)  # type: ignore[arg-type]
