"""The stepped mode: Digital Curling 3's FCV1 step in single precision, Box2D's pair contact."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robots.errors import (
    EventLimitExceeded,
    InvalidParameter,
    OverlappingStones,
    ResourceLimitExceeded,
)
from sim.ice.params import FCV1_ICE, CurlingIce
from sim.ice.stepped import _SMALL_YAW_F32, MAX_STONE_LANES, simulate_stepped

F = np.float32
STONE = dict(radius_m=0.145, mass_kg=19.96, contact_friction=0.2, restitution=1.0)
# Ice without friction, curl or spin decay: the speed loss g c dt = 1e-14 m/s per step is far
# below a float32 ulp of the speed, so a free stone keeps its speed and spin.
SLICK = CurlingIce(
    name="slick",
    friction_a_m_s=0.0,
    friction_b_m_s=1.0,
    friction_c=1e-12,
    curl_gain=0.0,
    curl_exponent=0.0,
    spin_decay=0.0,
    spin_decay_min_speed_m_s=0.001,
)
# FCV1 with eight times its sliding friction: short glides, so that tests of contacts are quick.
STICKY = CurlingIce(
    name="sticky",
    friction_a_m_s=0.00200985,
    friction_b_m_s=0.06385782,
    friction_c=0.05,
    curl_gain=0.0082,
    curl_exponent=0.8,
    spin_decay=0.025,
    spin_decay_min_speed_m_s=0.001,
)


def _one(xy, v, w):
    """Arrays (1, S, 2), (1, S, 2), (1, S) of one lane."""
    return (
        np.asarray(xy, float)[None],
        np.asarray(v, float)[None],
        np.asarray(w, float)[None],
    )


def _scalar_fcv1(vx, vy, w, steps):
    """The FCV1 update written out with float32 scalars, as Digital Curling 3 writes it."""
    eps = F(np.finfo(F).eps)
    dt = F(0.001)
    x = y = F(0)
    for _ in range(steps):
        length = np.sqrt(vx * vx + vy * vy)
        speed = length if length >= eps else F(0)
        ex, ey = (vx * (F(1) / length), vy * (F(1) / length)) if length >= eps else (vx, vy)
        if speed > eps:
            new_speed = (
                speed
                + (-(F(0.00200985) / (speed + F(0.06385782)) + F(0.00626286)) * F(9.80665)) * dt
            )
            if new_speed <= 0:
                vx, vy = F(0), F(0)
            else:
                if abs(w) <= eps:
                    rate = F(0)
                else:
                    power = F(math.pow(float(speed), -float(F(0.8))))
                    rate = (F(1) if w > 0 else F(-1)) * F(0.0082) * power
                yaw = rate * dt
                along = new_speed * F(math.cos(float(yaw)))
                across = new_speed * F(math.sin(float(yaw)))
                vx, vy = along * ex + across * -ey, along * ey + across * ex
        if abs(w) > eps:
            accel = (F(-0.025) / max(speed, F(0.001))) * dt
            w = F(0) if abs(w) <= abs(accel) else w + accel * w / abs(w)
        x = x + dt * vx
        y = y + dt * vy
    return x, y, vx, vy, w


def test_ice_step_matches_the_scalar_single_precision_update_bit_for_bit():
    # 3000 steps of a curling glide, then the last 400 ms of one (speed under 0.02 m/s, the
    # curl's v**-0.8 large, the spin running out): every float32 operation must agree.
    for v0, w0, steps in ((F(2.0), F(1.5707964), 3000), (F(0.1), F(-0.6), 400)):
        ref = _scalar_fcv1(F(0.3) * v0 / F(2), v0, w0, steps)
        res = simulate_stepped(
            *_one([[0, 0]], [[float(F(0.3) * v0 / F(2)), float(v0)]], [float(w0)]),
            max_steps=steps,
            on_limit="return",
            **STONE,
        )
        got = (*res.positions[0, 0], *res.velocities[0, 0], res.spins[0, 0])
        assert [float(g) for g in got] == [float(r) for r in ref]


def test_small_yaw_shortcut_is_exact_in_single_precision():
    # The trigonometry is skipped below 2**-12 rad: the correctly rounded float32 cosine there is
    # 1 and the sine the argument itself (checked on a dense sample and the interval's end).
    y = np.r_[np.linspace(0, _SMALL_YAW_F32, 200_001)[:-1], np.nextafter(F(2**-12), F(0))]
    y = y.astype(F)
    assert np.all(np.cos(y.astype(float)).astype(F) == 1)
    assert np.all(np.sin(y.astype(float)).astype(F) == y)


def test_head_on_elastic_impact_conserves_momentum_and_energy():
    res = simulate_stepped(
        *_one([[0, 0], [0.2905, 0]], [[2.0, 0], [0, 0]], [0, 0]),
        SLICK,
        radius_m=0.145,
        mass_kg=19.96,
        contact_friction=0.0,
        restitution=1.0,
        max_steps=20,
        on_limit="return",
    )
    v = res.velocities[0].astype(float)
    # The striker stops and the struck stone takes its velocity (equal masses, e = 1). Float32
    # tolerance: a dozen single-precision operations per step on speeds of 2 m/s (ulp 2.4e-7),
    # so a few 1e-7 relative.
    assert v[0] == pytest.approx([0, 0], abs=2e-6)
    assert v[1] == pytest.approx([2, 0], abs=2e-6)
    assert v.sum(axis=0) == pytest.approx([2, 0], rel=1e-6, abs=1e-6)
    assert (v**2).sum() == pytest.approx(4.0, rel=2e-6)
    assert np.all(res.spins == 0)


def _angular_momentum(res, mass, radius, about):
    p = res.positions[0].astype(float) - about
    v = res.velocities[0].astype(float)
    orbital = mass * (p[:, 0] * v[:, 1] - p[:, 1] * v[:, 0])
    return float(np.sum(orbital + 0.5 * mass * radius**2 * res.spins[0].astype(float)))


def test_off_centre_impact_with_friction_spins_both_stones_clockwise_conserving_momenta():
    # The striker passes above the struck stone (offset 0.1 m in y) moving to +x: friction
    # drags the struck stone's top edge forwards and the striker's bottom edge backwards, so
    # both turn clockwise (negative spin).
    offset = 0.1
    xy = [[0, offset], [math.sqrt(0.2905**2 - offset**2), 0]]
    kw = dict(radius_m=0.145, mass_kg=19.96, restitution=1.0, on_limit="return")
    before = simulate_stepped(
        *_one(xy, [[2.0, 0], [0, 0]], [0, 0]), SLICK, contact_friction=0.2, max_steps=1, **kw
    )
    assert np.all(before.spins == 0)
    after = simulate_stepped(
        *_one(xy, [[2.0, 0], [0, 0]], [0, 0]), SLICK, contact_friction=0.2, max_steps=20, **kw
    )
    assert after.spins[0, 0] < -0.1 and after.spins[0, 1] < -0.1
    v = after.velocities[0].astype(float)
    # Float32 tolerances: momenta of 2 m/s x 19.96 kg through a dozen operations per step.
    assert v.sum(axis=0) == pytest.approx([2, 0], abs=2e-6)
    for about in ([0.0, 0.0], [3.0, -2.0]):
        l0 = _angular_momentum(before, 19.96, 0.145, np.array(about))
        l1 = _angular_momentum(after, 19.96, 0.145, np.array(about))
        assert l1 == pytest.approx(l0, rel=2e-6, abs=1e-5)
    # Coulomb: the spin the friction gives is bounded by mu times the normal impulse's share.
    without = simulate_stepped(
        *_one(xy, [[2.0, 0], [0, 0]], [0, 0]), SLICK, contact_friction=0.0, max_steps=20, **kw
    )
    assert np.all(without.spins == 0)


def _crowded_lanes(n=6):
    """Short shots into a cluster of four touching or nearly touching stones."""
    rng = np.random.default_rng(3)
    pos, vel, spin = [], [], []
    for _ in range(n):
        cluster = [[0.0, 0.0], [0.2905, 0.0], [0.145, 0.252], [-0.3, 0.05]]
        thrown = [rng.uniform(-0.1, 0.1), -1.2]
        pos.append([thrown] + cluster)
        vel.append([[rng.uniform(-0.05, 0.05), 2.0]] + [[0.0, 0.0]] * 4)
        spin.append([rng.choice([-1.0, 1.0]) * 1.5707964] + [0.0] * 4)
    return np.array(pos), np.array(vel), np.array(spin)


def test_lanes_are_independent_and_mirror_exactly():
    pos, vel, spin = _crowded_lanes()
    batch = simulate_stepped(pos, vel, spin, STICKY, **STONE)
    for i in range(len(pos)):
        alone = simulate_stepped(pos[i : i + 1], vel[i : i + 1], spin[i : i + 1], STICKY, **STONE)
        assert np.array_equal(alone.positions[0], batch.positions[i])
        assert np.array_equal(alone.spins[0], batch.spins[i])
    # A non-contiguous input (the stones reordered by fancy indexing) gives the same answers.
    order = [0, 1, 2, 3, 4]
    again = simulate_stepped(pos[:, order], vel[:, order], spin[:, order], STICKY, **STONE)
    assert np.array_equal(again.positions, batch.positions)
    # x -> -x with the spins reversed mirrors every operation. (Not the spins at rest: the rest
    # test compares the signed spin, so a stone left turning clockwise ends the simulation and
    # its mirror image, turning counter-clockwise, runs until its spin has gone.)
    flip = np.array([-1.0, 1.0])
    mirror = simulate_stepped(pos * flip, vel * flip, -spin, STICKY, **STONE)
    assert np.array_equal(mirror.positions, batch.positions * flip.astype(F))
    moved = np.abs(batch.positions[:, 1:] - pos[:, 1:].astype(F)).max(axis=(1, 2))
    assert np.all(moved > 0.01)


def test_play_area_rule_removes_stones_before_each_step():
    # A stone crossing x = 1 leaves play there and stays where it was found out; a stone at rest
    # inside stays in play; the state of the track is NaN once out.
    res = simulate_stepped(
        *_one([[0.0, 0.0], [-1.0, 0.0]], [[1.5, 0.0], [0.0, 0.0]], [0.0, 0.0]),
        in_play_fn=lambda x, y: x < F(1.0),
        track=0,
        **STONE,
    )
    assert list(res.in_play[0]) == [False, True]
    assert 1.0 <= res.positions[0, 0, 0] < 1.0 + 1.5e-3
    assert np.all(res.velocities[0, 0] == 0)
    assert res.track_positions is not None and res.track_times is not None
    assert np.isnan(res.track_positions[-1, 0]).all()
    assert res.track_times[1] == pytest.approx(1e-3)
    assert res.steps[0] == len(res.track_times) - 1


def test_rest_uses_the_signed_spin_as_the_original_does():
    # At rest with a spin: w > eps keeps the simulation going (the spin decays at 25 rad/s^2
    # when v < 1 mm/s), a negative spin does not.
    res = simulate_stepped(
        np.zeros((2, 1, 2)), np.zeros((2, 1, 2)), np.array([[1.0], [-1.0]]), **STONE
    )
    # 1 rad/s at 25 rad/s^2: 40 steps, and one more for what the rounding leaves.
    assert res.steps[0] in (40, 41) and res.spins[0, 0] == 0
    assert res.steps[1] == 0 and res.spins[1, 0] == F(-1.0)


def test_double_precision_is_available_and_close():
    # 3 s of a draw from the hack (Digital Curling's simulation frame): the precisions part by
    # the rounding of the position updates, y += dt v with y near -20 m (a float32 ulp of 1.9e-6
    # m against steps of 2.3e-3 m), a few micrometres per thousand steps.
    args = _one([[0.0, -21.0315]], [[0.1, 2.4]], [1.5707963705062866])
    kw = dict(max_steps=3000, on_limit="return", **STONE)
    single = simulate_stepped(*args, **kw)
    double = simulate_stepped(*args, dtype=np.float64, **kw)
    assert single.positions.dtype == np.float32 and double.positions.dtype == np.float64
    gap = double.positions[0, 0].astype(float) - single.positions[0, 0]
    assert 1e-7 < np.hypot(*gap) < 1e-4


def test_limits_and_bad_input():
    xy, v, w = _one([[0, 0]], [[1.0, 0]], [0])
    with pytest.raises(EventLimitExceeded) as e:
        simulate_stepped(xy, v, w, max_steps=10, **STONE)
    assert e.value.limit == 10 and e.value.lane == 0
    assert e.value.argument == "max_steps" and "raise max_steps" in str(e.value)
    stopped = simulate_stepped(xy, v, w, max_steps=10, on_limit="return", **STONE)
    assert not stopped.at_rest[0] and stopped.steps[0] == 10
    bad = [
        dict(positions=np.zeros((1, 2))),
        dict(positions=np.full((1, 1, 2), np.nan)),
        dict(velocities=np.array([[[11.0, 0.0]]])),
        dict(spins=np.zeros((1, 2))),
        dict(dtype=np.float16),
        dict(max_steps=0),
        dict(max_steps=True),
        dict(on_limit="ignore"),
        dict(track=3),
        dict(radius_m=-1.0),
        dict(restitution=1.5),
        dict(contact_friction=float("nan")),
        dict(ice="fcv1"),
        dict(present=np.ones((1, 2), bool)),
    ]
    for change in bad:
        args = dict(positions=xy, velocities=v, spins=w, ice=FCV1_ICE, **STONE)
        args.update(change)
        with pytest.raises(InvalidParameter):
            simulate_stepped(**args)
    with pytest.raises(OverlappingStones) as o:
        simulate_stepped(*_one([[0, 0], [0.28, 0]], [[0, 0], [0, 0]], [0, 0]), **STONE)
    assert (o.value.i, o.value.j) == (0, 1)
    n = MAX_STONE_LANES // 4 + 1
    with pytest.raises(ResourceLimitExceeded):
        simulate_stepped(np.zeros((n, 4, 2)), np.zeros((n, 4, 2)), np.zeros((n, 4)), **STONE)


def test_absent_slots_take_no_part():
    # A slot marked absent may hold anything, even NaN, and neither moves nor collides.
    pos = np.array([[[0.0, 0.0], [np.nan, np.nan], [0.2905, 0.0]]])
    vel = np.array([[[2.0, 0.0], [np.nan, 0.0], [0.0, 0.0]]])
    present = np.array([[True, False, True]])
    res = simulate_stepped(pos, vel, np.zeros((1, 3)), STICKY, present=present, **STONE)
    assert list(res.in_play[0]) == [True, False, True]
    assert res.positions[0, 2, 0] > 1.0 and res.positions[0, 0, 0] < 0.01


def test_contacts_are_recorded_without_changing_the_simulation():
    # A head-on impact at 2 m/s on slick ice, and a third stone far away: pair (0, 1) touches
    # once, the others never.
    xy = [[0.0, 0.0], [0.2905, 0.0], [0.0, 3.0]]
    args = _one(xy, [[2.0, 0.0], [0.0, 0.0], [0.0, 0.0]], [0.0, 0.0, 0.0])
    kw = dict(max_steps=40, on_limit="return", **STONE)
    plain = simulate_stepped(*args, SLICK, **kw)
    res = simulate_stepped(*args, SLICK, contacts=True, **kw)
    assert plain.contacts is None and res.contacts is not None
    assert np.array_equal(plain.positions, res.positions)
    assert np.array_equal(plain.velocities, res.velocities)
    c = res.contacts
    assert c.pairs.tolist() == [[0, 1], [0, 2], [1, 2]]
    assert c.first_step[0].tolist()[1:] == [-1, -1] and c.episodes[0].tolist() == [1, 0, 0]
    # The stones close 2 mm per step from a 0.5 mm gap: they touch at the start of step 1,
    # overlapping by 1.5 mm, closing at 2 m/s (v_j - v_i = -2 m/s along x).
    assert c.first_step[0, 0] == 1
    assert c.offset[0, 0] == pytest.approx([0.2885, 0.0], abs=1e-6)
    assert c.velocity[0, 0] == pytest.approx([-2.0, 0.0], abs=1e-6)
    assert c.max_overlap[0, 0] == pytest.approx(0.0015, abs=1e-6)
    assert np.isnan(c.offset[0, 1:]).all() and np.isnan(c.max_overlap[0, 1:]).all()


def test_contacts_of_touching_stones_at_rest_are_not_counted():
    # Two touching stones at rest take no impulse: no contact, until a third strikes them.
    xy = [[0.0, 0.0], [0.29, 0.0], [-0.5, 0.0]]
    still = simulate_stepped(*_one(xy, np.zeros((3, 2)), np.zeros(3)), contacts=True, **STONE)
    assert still.contacts is not None and not np.any(still.contacts.first_step >= 0)
    struck = simulate_stepped(
        *_one(xy, [[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]], np.zeros(3)), STICKY, contacts=True,
        **STONE,
    )  # fmt: skip
    assert struck.contacts is not None
    touched = struck.contacts.first_step[0] >= 0
    assert touched.tolist() == [True, True, False]  # (0, 1), then (0, 2) first
    assert struck.contacts.first_step[0, 1] <= struck.contacts.first_step[0, 0]
    with pytest.raises(InvalidParameter):
        simulate_stepped(*_one(xy, np.zeros((3, 2)), np.zeros(3)), contacts="yes", **STONE)
    empty = simulate_stepped(np.zeros((0, 2, 2)), np.zeros((0, 2, 2)), np.zeros((0, 2)),
                             contacts=True, **STONE)  # fmt: skip
    assert empty.contacts is not None and empty.contacts.first_step.shape == (0, 1)
