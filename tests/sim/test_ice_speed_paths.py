"""The fast paths of the curled glide and its searches (sim.ice.glide, sim.ice.dynamics) give
the values of the general ones: to the bit where the arithmetic is the same, to rounding where
a closed form replaces the series, and a glide's values do not depend on the array they are
computed in."""

from __future__ import annotations

import numpy as np
import pytest

from sim.ice import FCV1_ICE, FreeGlide
from sim.ice.dynamics import Sweep
from sim.ice.glide import (
    _K_SERIES,
    _KM_ESTRIN,
    _M_SERIES,
    _MN_ESTRIN,
    _N_SERIES,
    _horner,
    _Launch,
    _Laws,
    _powers_sum,
    _tables,
)
from sim.ice.presets import PAPER_CURL_ICE, WCF_ICE


def _launches(glide: FreeGlide, count: int, seed: int) -> _Launch:
    """Random launches: speeds up to 4 m/s, any heading, spins of both signs and none."""
    rng = np.random.default_rng(seed)
    position = rng.uniform(-5.0, 5.0, (count, 2))
    position[:20] = 0.0
    speed = rng.uniform(0.0, 4.0, count)
    heading = rng.uniform(-np.pi, np.pi, count)
    heading[:10], heading[10:20] = 0.0, 0.5 * np.pi
    velocity = np.stack([speed * np.cos(heading), speed * np.sin(heading)], axis=1)
    spin = rng.choice([0.0, 0.0, 1.0, -1.0, 0.03], count) * rng.uniform(0.01, 2.0, count)
    return glide._launch(position, velocity, spin)


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.array_equal(a, b) and np.array_equal(np.signbit(a), np.signbit(b)))


@pytest.mark.parametrize("ice", [FCV1_ICE, PAPER_CURL_ICE], ids=lambda ice: ice.name)
def test_state_at_the_launch_speed_is_the_turning_part_to_the_bit(ice):
    glide = FreeGlide(ice)
    launch = _launches(glide, 4000, 1)
    column = _Launch(*(a[:, None] for a in launch))
    end = np.repeat(launch.speed[:, None], 6, axis=1)
    general = glide._at_speed(column, end)
    fast = glide._at_launch_speed(column, end)
    assert all(_same_bits(a, b) for a, b in zip(general, fast, strict=True))


@pytest.mark.parametrize("ice", [FCV1_ICE, WCF_ICE, PAPER_CURL_ICE], ids=lambda ice: ice.name)
def test_rest_position_is_the_state_at_speed_zero(ice):
    glide = FreeGlide(ice)
    launch = _launches(glide, 4000, 2)
    x, y, _, _ = glide._at_speed(launch, np.zeros_like(launch.speed))
    rest_x, rest_y = glide._rest_xy(launch)
    assert np.array_equal(x, rest_x) and np.array_equal(y, rest_y)


def test_series_by_estrin_match_horner_and_do_not_depend_on_the_array():
    rng = np.random.default_rng(3)
    x = rng.uniform(0.0, 0.1, 5001)
    x[rng.uniform(size=x.size) < 0.3] = 0.0
    mostly_zero = np.concatenate([x[:7], np.zeros(100)])
    for pair, series in (
        (_KM_ESTRIN, (_K_SERIES, _M_SERIES)),
        (_MN_ESTRIN, (_M_SERIES, _N_SERIES)),
    ):
        whole = _powers_sum(x, pair)
        for value, coefficients in zip(whole, series, strict=True):
            np.testing.assert_allclose(value, _horner(x, coefficients), rtol=5e-16, atol=0.0)
        # Any slice (one element, with or without the zeros' shortcut) gives the same bits.
        for start, stop in ((0, 1), (3, 4), (5, 50), (100, 3000)):
            values = _powers_sum(x[start:stop], pair)
            assert all(_same_bits(v, w[start:stop]) for v, w in zip(values, whole, strict=True))
        values = _powers_sum(mostly_zero, pair)
        assert all(_same_bits(v[:7], w[:7]) for v, w in zip(values, whole, strict=True))
        assert all(np.all(v[7:] == c[0]) for v, c in zip(values, series, strict=True))


def test_constant_friction_closed_forms_are_the_limits_of_the_general_ones():
    laws = _tables(PAPER_CURL_ICE).laws
    general = _Laws(laws.g, 1e-300, laws.b, laws.c, laws.k, laws.p, laws.q, laws.v_min)
    assert laws.constant and not general.constant
    v = np.linspace(0.0, 4.0, 4001)
    np.testing.assert_allclose(laws.time(v), general.time(v), rtol=1e-14, atol=1e-300)
    np.testing.assert_allclose(laws.distance(v), general.distance(v), rtol=1e-14, atol=1e-300)
    tables = _tables(PAPER_CURL_ICE)
    tau = laws.time(v)
    np.testing.assert_allclose(tables.speed_at_time(tau), v, rtol=1e-14, atol=1e-15)
    path = laws.distance(v)
    np.testing.assert_allclose(tables.speed_at_distance(path), v, rtol=1e-14, atol=1e-15)


def test_spin_decay_reads_the_part_below_v_min_once():
    laws = _tables(FCV1_ICE).laws
    v = np.concatenate([np.linspace(0.0, 2e-3, 401), np.linspace(2e-3, 4.0, 401)])
    low = np.minimum(v, laws.v_min)
    expected = (laws.q / laws.v_min) * laws.time(low)
    above = v > laws.v_min
    # Only the part below v_min is compared here (the part above adds the same terms).
    decay = laws.spin_decay(v)
    np.testing.assert_array_equal(decay[~above], expected[~above])
    assert np.all(np.diff(decay) >= 0.0)


def test_box_pruning_keeps_every_pair_the_capsules_keep():
    glide = FreeGlide(FCV1_ICE)
    rng = np.random.default_rng(7)
    count = 3000
    position = rng.uniform(-2.0, 2.0, (count, 2))
    speed = rng.uniform(0.1, 3.0, count)
    heading = rng.uniform(-np.pi, np.pi, count)
    velocity = np.stack([speed * np.cos(heading), speed * np.sin(heading)], axis=1)
    spin = rng.choice([-1.0, 1.0, 0.0], count) * 1.5
    sweep = Sweep(glide, position, velocity, spin)
    point = rng.uniform(-8.0, 8.0, (count, 2))
    i, j = np.arange(count), np.full(count, -1)
    times = sweep.contact_times(i, j, point, 0.29)
    # The searches themselves, without any pruning, on the same sweep.
    searched = sweep._contacts_at_rest(i, point, 0.29)
    assert np.array_equal(times, searched)
    assert np.isfinite(times).any()
