"""Tests of the batch simulator (sim.batch): exactly the per-throw results, many at once."""

from __future__ import annotations

import numpy as np
import pytest
from _layouts import scatter
from hypothesis import given, settings
from hypothesis import strategies as st

import sim.batch
from robots.errors import EventLimitExceeded, InvalidParameter, OverlappingStones
from sim.batch import simulate_batch
from sim.dynamics import StraightLineDynamics
from sim.multistone import simulate_throw
from sim.params import PAPER_STONE, WCF_SHEET, WCF_STONE, Stone
from sim.throw import Throw

R = PAPER_STONE.radius_m
A = PAPER_STONE.deceleration_m_s2
LAYOUT = np.array([[8.0, 0.0], [8.6, 0.25], [9.4, -0.2], [9.2, 0.35], [7.2, -0.4]])
"""A layout that makes chains, moving-moving impacts and stones leaving play likely."""


def per_throw(y0, speed, heading, layout, x0=3.3, **kwargs):
    results = [
        simulate_throw(Throw(x0, y, u, h), layout, **kwargs)
        for y, u, h in zip(y0, speed, heading, strict=True)
    ]
    return (
        np.array([r.final_xy for r in results]),
        np.array([r.in_play for r in results]),
        np.array([r.collisions for r in results]),
        np.array([r.rest_time_s for r in results]),
    )


def assert_same(batch, reference, atol=1e-9):
    """Equal to the per-throw results: positions to 1e-9 m and rest times to 1e-9 s (the same
    engine; numpy's vectorised reductions round differently on other array shapes, ~1e-13),
    flags and impact counts exactly."""
    final_xy, in_play, collisions, rest = reference
    np.testing.assert_allclose(batch.final_xy, final_xy, atol=atol, rtol=0)
    np.testing.assert_array_equal(batch.in_play, in_play)
    np.testing.assert_array_equal(batch.collisions, collisions)
    np.testing.assert_allclose(batch.rest_time_s, rest, atol=atol, rtol=0)


def random_throws(seed, n, y=(-0.45, 0.45), speed=(0.7, 1.5), heading=(-0.06, 0.06)):
    rng = np.random.default_rng(seed)
    return rng.uniform(*y, n), rng.uniform(*speed, n), rng.uniform(*heading, n)


def test_batch_equals_per_throw_simulation_on_a_layout():
    """300 random throws into a five-stone layout equal simulate_throw one by one; the set
    includes misses, chains of impacts and stones knocked out of play."""
    y0, speed, heading = random_throws(1, 300)
    batch = simulate_batch(y0, speed, heading, LAYOUT)
    assert batch.final_xy.shape == (300, 6, 2) and batch.in_play.shape == (300, 6)
    assert {0, 1, 2} <= set(batch.collisions.tolist())
    assert not batch.in_play.all()
    assert_same(batch, per_throw(y0, speed, heading, LAYOUT))


@settings(max_examples=8, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_batch_equals_per_throw_with_sixteen_stones(seed):
    """Throws into 15 resting stones equal simulate_throw one by one."""
    rng = np.random.default_rng(seed)
    layout = scatter(rng, 15, (6.0, 9.9), 0.65, 2 * R)
    y0, speed, heading = random_throws(seed, 12)
    assert_same(simulate_batch(y0, speed, heading, layout), per_throw(y0, speed, heading, layout))


def test_batch_with_restitution_and_another_sheet():
    """Inelastic stones on the full-size sheet equal the per-throw results as well."""
    stone = Stone(WCF_STONE.radius_m, WCF_STONE.mass_kg, WCF_STONE.friction_force_n, 0.6)
    layout = [[38.0, 0.0], [40.0, 0.5]]
    y0, speed, heading = random_throws(3, 40, y=(-0.3, 0.3), speed=(2.0, 3.0))
    kwargs = {"sheet": WCF_SHEET, "stone": stone}
    batch = simulate_batch(y0, speed, heading, layout, x0=11.888, **kwargs)
    assert_same(batch, per_throw(y0, speed, heading, layout, x0=11.888, **kwargs))


def test_empty_layout_closed_form_equals_simulation():
    """On an empty sheet the closed form equals simulate_throw for every heading, zero speed,
    and stones leaving by a side line or the back line (to 1e-12 m: the closed form computes
    the same path with cos/sin instead of v/|v|)."""
    y0, speed, heading = random_throws(
        4, 400, y=(-0.69, 0.69), speed=(0.0, 1.6), heading=(-3.2, 3.2)
    )
    speed[:10] = 0.0
    batch = simulate_batch(y0, speed, heading)
    assert batch.final_xy.shape == (400, 1, 2)
    assert 0.2 < batch.in_play.mean() < 0.9
    assert_same(batch, per_throw(y0, speed, heading, []), atol=1e-12)
    straight = simulate_batch(0.0, [0.5, 0.9], 0.0)
    np.testing.assert_allclose(straight.final_xy[:, 0, 0], 3.3 + np.square([0.5, 0.9]) / (2 * A))


class _Delegating:
    """A dynamics model that is not StraightLineDynamics (so no closed form is used)."""

    def __init__(self):
        self._inner = StraightLineDynamics.for_stone(PAPER_STONE)

    def __getattr__(self, name):
        return getattr(self._inner, name)


def test_empty_layout_with_another_dynamics_uses_the_generic_path():
    """With a dynamics model other than the straight line the empty-sheet result comes from the
    model's own primitives and still equals the closed form (to 1e-12 m)."""
    y0, speed, heading = random_throws(5, 200, speed=(0.0, 1.6), heading=(-1.0, 1.0))
    generic = simulate_batch(y0, speed, heading, dynamics=_Delegating())
    assert_same(generic, tuple(simulate_batch(y0, speed, heading)), atol=1e-12)


def test_chunked_lanes_equal_one_chunk(monkeypatch):
    """Running the lanes in many small chunks changes nothing."""
    y0, speed, heading = random_throws(6, 50)
    whole = simulate_batch(y0, speed, heading, LAYOUT)
    monkeypatch.setattr(sim.batch, "_PAIRS_PER_CHUNK", 40)
    assert_same(simulate_batch(y0, speed, heading, LAYOUT), tuple(whole), atol=0.0)


def test_scalars_broadcast():
    """Scalar arguments broadcast against arrays."""
    batch = simulate_batch([0.0, 0.1, -0.1], 1.0, 0.0, [[8.0, 0.0]])
    assert batch.final_xy.shape == (3, 2, 2) and batch.collisions.shape == (3,)


def test_event_limit_names_the_throw():
    """A lane that exceeds the event cap raises EventLimitExceeded naming that throw."""
    stone = Stone(R, PAPER_STONE.mass_kg, PAPER_STONE.friction_force_n, restitution=0.0)
    with pytest.raises(EventLimitExceeded, match="simulation 1") as info:
        simulate_batch([-0.5, 0.0], 1.0, 0.0, [[7.0, 0.07]], x0=4.0, stone=stone, max_events=100)
    assert info.value.lane == 1


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        (
            {"speed": [1.0, -0.1]},
            InvalidParameter,
            r"speed\[1\] = -0.1 is invalid: expected a finite",
        ),
        ({"heading": [np.nan, 0.0]}, InvalidParameter, r"heading\[0\] = nan"),
        ({"heading": [0.0, 1e17]}, InvalidParameter, r"heading\[1\] = 1e\+17 .* <= 1e\+06 rad"),
        ({"y0": [[0.0, 0.1]]}, InvalidParameter, r"y0 .* expected scalars or 1-D"),
        ({"y0": [0.0, 0.75]}, InvalidParameter, r"release \(x0, y0\)\[1\].*side line"),
        ({"layout_xy": [[8.0, 0.0, 1.0]]}, InvalidParameter, r"layout_xy .* shape \(M, 2\)"),
        ({"layout_xy": [[8.0, 0.0], [8.1, 0.0]]}, OverlappingStones, "stones 0 and 1 overlap"),
        ({"layout_xy": [[8.0, np.inf]]}, InvalidParameter, r"layout_xy\[0\]"),
        ({"layout_xy": [[3.35, 0.05]]}, OverlappingStones, "stones 0 and 1 overlap"),
        ({"speed": [1.0, 1.0, 1.0]}, ValueError, "broadcast"),
    ],
)
def test_invalid_inputs_raise(kwargs, error, message):
    """Bad shapes, NaN/inf, negative speeds, out-of-play starts and overlaps raise clearly."""
    arguments = {"y0": [0.0, 0.1], "speed": [1.0, 1.0], "heading": [0.0, 0.0], "layout_xy": []}
    arguments.update(kwargs)
    with pytest.raises(error, match=message):
        simulate_batch(**arguments)


def test_overlapping_throw_note_names_the_throw():
    """A release overlapping a layout stone is reported with the throw's index and release."""
    with pytest.raises(OverlappingStones) as info:
        simulate_batch([0.4, 0.0], 1.0, 0.0, [[3.35, 0.05]])
    assert info.value.__notes__ == ["throw 1: release (3.3, 0) m"]


def test_batch_equals_per_throw_in_a_crowded_house():
    """Hard throws into 15 stones packed in the house, where struck stones run into other moving
    stones (moving-moving impacts, found by the quartic), equal simulate_throw one by one."""
    rng = np.random.default_rng(11)
    layout = scatter(rng, 15, (7.5, 9.9), 0.6, 2 * R)
    y0, speed, heading = random_throws(12, 40, y=(-0.3, 0.3), speed=(1.0, 1.6))
    batch = simulate_batch(y0, speed, heading, layout)
    assert_same(batch, per_throw(y0, speed, heading, layout))
    both_moving = 0
    for y, u, h in zip(y0, speed, heading, strict=True):
        result = simulate_throw(Throw(3.3, y, u, h), layout)
        for event in result.events:
            before = result.velocity_at(event.time_s, "before")
            both_moving += bool(np.any(before[event.i]) and np.any(before[event.j]))
    assert both_moving > 0


def _crowded_layout():
    """15 stones scattered in the house and a touching pair in front of it (cluster impacts)."""
    layout = scatter(np.random.default_rng(11), 15, (7.5, 9.9), 0.6, 2 * R)
    return np.vstack([layout, [[6.5, 0.3], [6.5 + 2 * R, 0.3]]])


def test_batch_within_a_memory_limit_is_chunked_and_identical():
    """1500 throws into 17 stones with a 12 MB limit run in 7 chunks of ~230 throws: the
    results are bit for bit those of one chunk (the lanes are independent), and the memory
    the call allocates (tracemalloc, numpy included) stays below the limit."""
    import tracemalloc

    layout = _crowded_layout()
    y0, speed, heading = random_throws(21, 1500, y=(-0.3, 0.5), speed=(1.0, 1.8))
    whole = simulate_batch(y0, speed, heading, layout)
    assert whole.collisions.max() >= 3
    tracemalloc.start()
    parts = simulate_batch(y0, speed, heading, layout, memory_limit_mb=12.0)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    for a, b in zip(whole, parts, strict=True):
        np.testing.assert_array_equal(a, b)
    assert peak <= 12e6


def test_cluster_impacts_solved_in_parts_are_identical():
    """Forty cluster impacts solved one by one (a tiny working-memory bound) equal the same
    impacts solved together, bit for bit."""
    from sim.cluster_impact import resolve_clusters

    rng = np.random.default_rng(4)
    row = np.array([[9.0 + 2 * R * k, 0.0] for k in range(3)])
    cut = rng.uniform(-1.0, 1.0, 40)
    thrower = row[0] - 2 * R * np.stack([np.cos(cut), np.sin(cut)], axis=-1)
    position = np.concatenate([thrower[:, None], np.broadcast_to(row, (40, 3, 2))], axis=1)
    velocity = np.zeros_like(position)
    velocity[:, 0] = rng.uniform(0.3, 1.5, (40, 1)) * np.stack([np.cos(cut), np.sin(cut)], -1)
    together = resolve_clusters(position, velocity, R, 1.0, 10_000)
    apart = resolve_clusters(position, velocity, R, 1.0, 10_000, memory_mb=1e-6)
    for a, b in zip(together, apart, strict=True):
        np.testing.assert_array_equal(a, b)


def test_event_limit_names_the_throw_in_a_later_chunk(monkeypatch):
    """With one throw per chunk, the throw that exceeds the cap is still named by its index in
    the whole batch."""
    monkeypatch.setattr(sim.batch, "_PAIRS_PER_CHUNK", 1)
    stone = Stone(R, PAPER_STONE.mass_kg, PAPER_STONE.friction_force_n, restitution=0.0)
    with pytest.raises(EventLimitExceeded) as info:
        simulate_batch([-0.5, 0.0], 1.0, 0.0, [[7.0, 0.07]], x0=4.0, stone=stone, max_events=100)
    assert info.value.lane == 1
