"""Curled throws through the batch path (sim.batch.simulate_batch with spin= and ice=): the same
results as one simulation per throw, the lone glide in one engine step, the sweep's pruned
searches equal to the unpruned ones, and no contact missed on thousands of random shots."""

from __future__ import annotations

import numpy as np
import pytest
from _layouts import scatter

import sim.ice.dynamics as ice_dynamics
from robots.errors import InvalidParameter
from sim.batch import simulate_batch
from sim.ice import get_ice
from sim.ice.dynamics import CurlDynamics, dynamics_for
from sim.ice.glide import FreeGlide
from sim.multistone import simulate_throw
from sim.params import PAPER_SHEET, PAPER_STONE, WCF_SHEET, WCF_STONE, Stone
from sim.throw import Throw

WCF_FRICTION = Stone(WCF_STONE.radius_m, WCF_STONE.mass_kg, WCF_STONE.friction_force_n, 1.0, 0.2)
"""A full-size stone with friction 0.2 between stones (Digital Curling's), restitution 1."""

PAPER_FRICTION = Stone(PAPER_STONE.radius_m, PAPER_STONE.mass_kg, 0.3, 1.0, 0.2)

# (sheet, stone, ice, release x, speeds [m/s], house x range, house half width, heading
# spread [rad], heading against the curl [rad])
WCF_CASE = (
    WCF_SHEET, WCF_FRICTION, "fcv1", WCF_SHEET.start_line_m, (2.2, 3.3), (38.0, 41.8), 1.3,
    0.02, 0.013,
)  # fmt: skip
PAPER_CASE = (
    PAPER_SHEET, PAPER_FRICTION, "paper_curl", 3.3, (1.0, 1.7), (7.6, 10.0), 0.65, 0.06, 0.02
)  # fmt: skip


def shots(rng, count, case):
    """Release y [m], speed [m/s], heading [rad] and spin [rad/s] of ``count`` curled throws
    of ``case`` from near the centre line, both spins, aimed to either side so that they draw,
    hit and leave play."""
    speeds, spread, against = case[4], case[7], case[8]
    y0 = rng.uniform(-0.3, 0.3, count)
    speed = rng.uniform(*speeds, count)
    spin = rng.choice([-1.0, 1.0], count) * rng.uniform(0.3, 2.0, count)
    # Against the curl, so the stones curl back into the house.
    heading = rng.uniform(-spread, spread, count) - against * np.sign(spin)
    return y0, speed, heading, spin


def one_by_one(y0, speed, heading, spin, layout, sheet, stone, ice, x0):
    results = [
        simulate_throw(Throw(x0, y, u, h, w), layout, sheet, stone, ice=ice)
        for y, u, h, w in zip(y0, speed, heading, spin, strict=True)
    ]
    return (
        np.array([r.final_xy for r in results]),
        np.array([r.in_play for r in results]),
        np.array([r.collisions for r in results]),
        np.array([r.rest_time_s for r in results]),
    )


@pytest.mark.parametrize("case", [WCF_CASE, PAPER_CASE], ids=["fcv1", "paper_curl"])
def test_batch_equals_single_simulations_on_curled_shots(case):
    """60 random curled draws and hits into 6 resting stones (seeds 3 and 4): the batch's rest
    positions equal simulate_throw's to 1e-6 m (the issue's bound; both run the same engine,
    which computes every stone's state elementwise, so they agree far closer), flags, impact
    counts and rest times (1e-6 s) too."""
    sheet, stone, ice, x0, _, xs, half = case[:7]
    rng = np.random.default_rng(3 if ice == "fcv1" else 4)
    layout = scatter(rng, 6, xs, half, 2 * stone.radius_m + 1e-3)
    y0, speed, heading, spin = shots(rng, 60, case)
    batch = simulate_batch(
        y0, speed, heading, layout, sheet, stone, x0, spin=spin, ice=ice
    )  # fmt: skip
    final_xy, in_play, collisions, rest = one_by_one(
        y0, speed, heading, spin, layout, sheet, stone, ice, x0
    )
    assert {0, 1} <= set(batch.collisions.tolist()) and batch.collisions.max() >= 2
    assert not batch.in_play.all()
    np.testing.assert_allclose(batch.final_xy, final_xy, atol=1e-6, rtol=0)
    np.testing.assert_array_equal(batch.in_play, in_play)
    np.testing.assert_array_equal(batch.collisions, collisions)
    np.testing.assert_allclose(batch.rest_time_s, rest, atol=1e-6, rtol=0)


def test_lone_curled_glides_take_one_engine_step():
    """An empty sheet: 400 curled glides (seed 5) aimed across the whole sheet, so that they
    rest in play, leave by either side line (a curl can bring a stone back to the side it
    leaves from), the back line or stop short of the hog line, equal the engine's answer
    (simulate_throw) to 1e-9 m and in the flags exactly; none needs more than one step."""
    rng = np.random.default_rng(5)
    count = 400
    y0 = rng.uniform(-1.5, 1.5, count)
    speed = rng.uniform(0.0, 3.2, count)
    speed[:5] = 0.0
    spin = rng.choice([-1.0, 1.0], count) * rng.uniform(0.2, 2.5, count)
    spin[5:10] = 0.0
    heading = rng.uniform(-0.09, 0.09, count)
    x0 = WCF_SHEET.start_line_m
    batch = simulate_batch(
        y0, speed, heading, (), WCF_SHEET, WCF_FRICTION, x0, spin=spin, ice="fcv1"
    )
    final_xy, in_play, collisions, rest = one_by_one(
        y0, speed, heading, spin, np.zeros((0, 2)), WCF_SHEET, WCF_FRICTION, "fcv1", x0
    )
    np.testing.assert_allclose(batch.final_xy, final_xy, atol=1e-9, rtol=0)
    np.testing.assert_array_equal(batch.in_play, in_play)
    np.testing.assert_allclose(batch.rest_time_s, rest, atol=1e-9, rtol=0)
    assert not collisions.any()
    # Every way of ending is exercised: at rest beyond the hog line, short of it, over a side
    # line (both), through the back line.
    y_end, x_end = final_xy[:, 0, 1], final_xy[:, 0, 0]
    limit = WCF_SHEET.half_width_m - WCF_FRICTION.radius_m
    assert in_play.any() and (~in_play & (x_end < WCF_SHEET.hog_line_m)).any()
    assert (np.abs(y_end - limit) < 1e-9).any() and (np.abs(y_end + limit) < 1e-9).any()
    assert (np.abs(x_end - WCF_SHEET.back_line_m - WCF_FRICTION.radius_m) < 1e-9).any()


def test_spin_zero_on_the_paper_ice_is_todays_batch_bit_for_bit():
    """spin=0 and ice="paper" (or None) leave the straight engine's results unchanged, bit for
    bit, with a layout and without."""
    rng = np.random.default_rng(6)
    layout = scatter(rng, 5, (7.6, 9.9), 0.6, 2 * PAPER_STONE.radius_m)
    y0, speed, heading = (
        rng.uniform(-0.4, 0.4, 80),
        rng.uniform(0.6, 1.6, 80),
        rng.uniform(-0.1, 0.1, 80),
    )
    for lay in (layout, ()):
        today = simulate_batch(y0, speed, heading, lay)
        for kwargs in ({"spin": 0.0}, {"spin": np.zeros(80), "ice": "paper"}):
            again = simulate_batch(y0, speed, heading, lay, **kwargs)
            for a, b in zip(today, again, strict=True):
                np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"spin": [0.0, 11.0]}, r"spin\[1\] = 11"),
        ({"spin": [np.nan, 0.0]}, r"spin\[0\] = nan"),
        ({"spin": [[0.0, 1.0]]}, r"spin .* scalars or 1-D"),
        ({"spin": [1.0, 1.0, 1.0]}, "broadcast"),
        ({"ice": "glass"}, "ice"),
        ({"ice": "fcv1", "dynamics": dynamics_for(get_ice("fcv1"), PAPER_STONE)}, "ice"),
    ],
)
def test_bad_spins_and_ices_are_refused(kwargs, message):
    with pytest.raises(InvalidParameter, match=message):
        simulate_batch([0.0, 0.1], 1.0, 0.0, **kwargs)


# --- the sweep's searches against the unpruned ones --------------------------------------------


class _Unswept:
    """The exact glide behind the generic curved-path searches (not a FreeGlide, so
    CurlDynamics searches without the sweep: every step from t = 0, nothing pruned)."""

    def __init__(self, glide):
        self._glide = glide

    def __getattr__(self, name):
        return getattr(self._glide, name)


def _random_glides(rng, count):
    p = np.column_stack([rng.uniform(35.0, 40.0, count), rng.uniform(-1.5, 1.5, count)])
    heading = rng.uniform(-np.pi, np.pi, count)
    speed = rng.uniform(0.05, 3.0, count)
    v = speed[:, None] * np.column_stack([np.cos(heading), np.sin(heading)])
    w = rng.choice([-1.0, 0.0, 1.0], count) * rng.uniform(0.2, 3.0, count)
    return p, v, w


def test_swept_contact_times_equal_the_unpruned_searches():
    """3,000 random pairs on FCV1 ice (seed 7), one or both moving, aimed roughly at each
    other, with spins of both signs and none: the sweep (capsules, skipped pieces, searches on
    the speed) finds the same contacts as the plain advancement from t = 0 (none missed, none
    invented) at the same times to 1e-9 s (both stop within a gap of 1e-12 m)."""
    rng = np.random.default_rng(7)
    glide = FreeGlide(get_ice("fcv1"))
    swept, plain = CurlDynamics(glide), CurlDynamics(_Unswept(glide))
    count, r = 3_000, WCF_STONE.radius_m
    p_i, v_i, w_i = _random_glides(rng, count)
    aim = rng.uniform(0.5, 6.0, count)[:, None] * v_i / np.hypot(*v_i.T)[:, None]
    p_j = p_i + aim + rng.normal(0.0, 0.3, (count, 2))
    v_j = np.where(rng.random(count)[:, None] < 0.5, 0.0, rng.normal(0.0, 0.8, (count, 2)))
    w_j = rng.choice([-1.0, 0.0, 1.0], count)
    keep = np.hypot(*(p_j - p_i).T) > 2 * r + 1e-6
    args = (p_i[keep], v_i[keep], w_i[keep], p_j[keep], v_j[keep], w_j[keep], 2 * r)
    fast, slow = swept.contact_time(*args), plain.contact_time(*args)
    hit = np.isfinite(slow)
    assert 600 < np.count_nonzero(hit) < len(slow) - 600  # contacts and misses both
    assert np.count_nonzero(hit & (np.abs(v_j[keep]).sum(axis=1) > 0)) > 200  # both moving
    np.testing.assert_array_equal(np.isfinite(fast), hit)
    assert np.max(np.abs(fast[hit] - slow[hit])) < 1e-9


def test_swept_line_crossings_equal_the_unpruned_searches():
    """2,000 random glides (seed 8) against the side, back and bottom levels of the full sheet:
    the same crossings as the plain advancement, at the same times to 1e-9 s."""
    rng = np.random.default_rng(8)
    glide = FreeGlide(get_ice("fcv1"))
    swept, plain = CurlDynamics(glide), CurlDynamics(_Unswept(glide))
    p, v, w = _random_glides(rng, 2_000)
    levels = ((0.0, 1.0, 2.23), (0.0, -1.0, 2.23), (1.0, 0.0, 42.2), (-1.0, 0.0, -36.0))
    for nx, ny, offset in levels:
        fast = swept.crossing_time(p, v, w, (nx, ny), offset)
        slow = plain.crossing_time(p, v, w, (nx, ny), offset)
        hit = np.isfinite(slow)
        assert 50 < np.count_nonzero(hit) < len(slow) - 50
        np.testing.assert_array_equal(np.isfinite(fast), hit)
        assert np.max(np.abs(fast[hit] - slow[hit])) < 1e-9


# --- no contact missed: a dense check of the exact paths ---------------------------------------

COARSE_S = 0.05
"""Spacing [s] of the first samples of the dense check."""

SPLIT = 32
"""Sub-intervals per refinement of the dense check."""

OVERLAP_TOL_M = 1e-6
"""Deepest overlap [m] of two live stones the dense check accepts: the engine's contacts are
found within 1e-12 m, so a stone that touches another never overlaps it by more than rounding;
a contact the engine missed lets the stones run into each other (by up to a diameter)."""


def deepest_overlap(result, speed_bound):
    """The deepest overlap [m] of two live stones anywhere along the exact paths of ``result``
    (a SimulationResult), certified to ``OVERLAP_TOL_M``, and the number of samples taken.

    Between two samples ``a``, ``b`` with no event in between, each stone's speed only falls,
    so a pair's gap changes no faster than the sum ``s`` of their speeds just after ``a``, and
    its minimum is at least ``(g_a + g_b - s (b - a)) / 2``. The check starts from samples
    every COARSE_S seconds and at every event (``speed_bound`` bounds the speeds at the
    events' instants from both sides); an interval whose bound is below ``-OVERLAP_TOL_M`` is
    cut into SPLIT parts and sampled again, until every bound clears it or a sample shows an
    overlap. So an overlap deeper than ``OVERLAP_TOL_M`` cannot hide between samples.
    """
    r = result.stone.radius_m
    end = result.rest_time_s
    grid = np.unique(np.concatenate([np.arange(0.0, end, COARSE_S), result.event_times_s, [end]]))
    out_at = np.full(result.final_xy.shape[0], np.inf)
    for event in result.out_events:
        out_at[event.index] = min(out_at[event.index], event.time_s)
    i, j = np.triu_indices(result.final_xy.shape[0], 1)
    if not i.size:
        return 0.0, 0

    def gaps(times):
        xy = result.sample(times)
        gap = np.hypot(*(xy[:, i] - xy[:, j]).transpose(2, 0, 1)) - 2.0 * r
        live = (times[:, None] <= out_at[i]) & (times[:, None] <= out_at[j])
        return np.where(live, gap, np.inf)

    starts, ends = grid[:-1], grid[1:]
    speed = np.hypot(*result.sample_velocity(starts, "after").transpose(2, 0, 1))
    bound = np.minimum(speed[:, i] + speed[:, j], speed_bound)
    g = gaps(grid)
    deepest, samples = float(-g.min()), grid.size
    low = (g[:-1] + g[1:] - bound * (ends - starts)[:, None]) / 2.0
    while True:
        k, p = np.nonzero(low < -OVERLAP_TOL_M)
        if not k.size or deepest > OVERLAP_TOL_M:
            return deepest, samples
        # Each flagged (interval, pair): SPLIT + 1 samples across it.
        t = starts[k, None] + (ends - starts)[k, None] * np.linspace(0.0, 1.0, SPLIT + 1)
        sub = gaps(t.ravel()).reshape(k.size, SPLIT + 1, -1)[np.arange(k.size), :, p]
        samples += t.size
        deepest = max(deepest, float(-sub.min()))
        starts, ends = t[:, :-1].ravel(), t[:, 1:].ravel()
        b = np.repeat(bound[k, p], SPLIT)
        low = ((sub[:, :-1] + sub[:, 1:]).ravel() - b * (ends - starts)) / 2.0
        low, bound = low[:, None], b[:, None]


def random_shots(rng, case, layouts, per_layout):
    """``layouts`` random layouts of 0-7 resting stones in and around the house, each with
    ``per_layout`` random curled throws: (layout, y0, speed, heading, spin) tuples."""
    stone, xs, half = case[1], case[5], case[6]
    out = []
    for _ in range(layouts):
        count = int(rng.integers(0, 8))
        layout = (
            scatter(rng, count, xs, half, 2 * stone.radius_m + 1e-3) if count else np.zeros((0, 2))
        )
        out.append((layout, *shots(rng, per_layout, case)))
    return out


def check_no_contact_missed(case, plan):
    """Run every throw of ``plan`` (random_shots) through the batch and one simulation at a
    time; the batch must equal the single runs (1e-6 m), and the single runs' exact paths must
    never let two live stones overlap (deepest_overlap). Returns the deepest overlap [m], the
    number of impacts and the samples taken."""
    sheet, stone, ice, x0 = case[:4]
    deepest, impacts, samples = 0.0, 0, 0
    for layout, y0, speed, heading, spin in plan:
        batch = simulate_batch(y0, speed, heading, layout, sheet, stone, x0, spin=spin, ice=ice)
        for q in range(len(y0)):
            throw = Throw(x0, y0[q], speed[q], heading[q], spin[q])
            result = simulate_throw(throw, layout, sheet, stone, ice=ice)
            np.testing.assert_allclose(batch.final_xy[q], result.final_xy, atol=1e-6, rtol=0)
            assert batch.collisions[q] == result.collisions
            # No stone is ever faster than all the energy in one stone allows.
            top = 2.0 * np.hypot(speed[q], stone.radius_m * spin[q] / np.sqrt(2.0)) + 1e-9
            overlap, taken = deepest_overlap(result, top)
            deepest, impacts, samples = (
                max(deepest, overlap),
                impacts + result.collisions,
                samples + taken,
            )
    return deepest, impacts, samples


@pytest.mark.parametrize(
    ("case", "layouts", "per_layout", "seed"),
    [(PAPER_CASE, 110, 12, 9), (WCF_CASE, 40, 10, 10)],
    ids=["paper_curl", "fcv1"],
)
def test_no_contact_is_missed_on_random_curled_shots(case, layouts, per_layout, seed):
    """1,320 curled shots among up to 8 stones on the paper's sheet (seed 9) and 400 on the full
    sheet (seed 10), stone friction 0.2: the batch equals one simulation per shot, and along
    those exact paths no two live stones ever overlap by more than OVERLAP_TOL_M (the
    certified dense check, deepest_overlap). A contact that the sweep's pruning or the
    searches missed would let the stones run into each other and fail here; the test below
    shows it does."""
    plan = random_shots(np.random.default_rng(seed), case, layouts, per_layout)
    deepest, impacts, _ = check_no_contact_missed(case, plan)
    assert impacts > 0.4 * layouts * per_layout  # the shots do hit stones
    assert deepest <= OVERLAP_TOL_M


def test_the_dense_check_finds_a_missed_contact(monkeypatch):
    """With a pruning that is not a bound (capsules of radius 0: a curve bowing out of its
    chord is skipped), the engine misses contacts, and on 40 shots of the same kind (seed 11)
    the dense check sees stones run into each other (measured: 11 of them, by up to 0.14 m)."""
    monkeypatch.setattr(ice_dynamics, "_capsule_radius", lambda path, chord, error: 0.0 * path)
    plan = random_shots(np.random.default_rng(11), PAPER_CASE, 4, 10)
    deepest, _, _ = check_no_contact_missed(PAPER_CASE, plan)
    assert deepest > 100 * OVERLAP_TOL_M


def test_a_touch_closing_at_a_rounding_rate_is_not_a_contact():
    """Two touching stones, one sliding past the other: a normal rate of 1e-17 m/s (rounding;
    the impact, computed another way, may see it with the other sign) is not a contact, and
    the search goes on past it; a rate above CLOSING_TOL_M_S is one, at once."""
    dynamics = dynamics_for(get_ice("fcv1"), WCF_STONE)
    r = WCF_STONE.radius_m
    p_i, p_j = np.array([[20.0, 0.0]] * 2), np.array([[20.0 + 2 * r, 0.0]] * 2)
    v_i = np.array([[1e-17, 1.0], [1e-9, 1.0]])
    zero = np.zeros(2)
    found = dynamics.contact_time(p_i, v_i, zero, p_j, np.zeros((2, 2)), zero, 2 * r)
    assert np.isinf(found[0]) and found[1] == 0.0


# --- a stepped simulator's contact normal (contact_grid_s) ------------------------------------


def _fcv1_hits():
    """The 60 curled shots into 6 stones of the FCV1 case (seed 3): draws, hits and chains."""
    rng = np.random.default_rng(3)
    sheet, stone, ice, x0 = WCF_CASE[:4]
    layout = scatter(rng, 6, WCF_CASE[5], WCF_CASE[6], 2 * stone.radius_m + 1e-3)
    y0, speed, heading, spin = shots(rng, 60, WCF_CASE)
    return (y0, speed, heading, layout, sheet, stone, x0), {"spin": spin, "ice": ice}


def test_no_contact_grid_is_the_exact_engine_bit_for_bit():
    """``contact_grid_s=None`` is the default's result bit for bit; a grid changes only the
    throws with an impact (it acts at impacts and nowhere else)."""
    args, kwargs = _fcv1_hits()
    exact = simulate_batch(*args, **kwargs)
    again = simulate_batch(*args, **kwargs, contact_grid_s=None)
    for a, b in zip(exact, again, strict=True):
        np.testing.assert_array_equal(a, b)
    grid = simulate_batch(*args, **kwargs, contact_grid_s=1e-3)
    free = exact.collisions == 0
    assert 10 < free.sum() < 50
    np.testing.assert_array_equal(grid.final_xy[free], exact.final_xy[free])
    np.testing.assert_array_equal(grid.collisions[free], 0)
    assert not np.array_equal(grid.final_xy[~free], exact.final_xy[~free])


def test_a_fine_contact_grid_tends_to_the_exact_normal():
    """The step's normal is taken up to one step of closing late: as the step shrinks it tends
    to the exact one (first order; measured largest rest gaps on these shots 0.26 m at 1 ms,
    5.7 mm at 0.1 ms, 18 um at 0.1 us)."""
    args, kwargs = _fcv1_hits()
    exact = simulate_batch(*args, **kwargs)
    gaps = []
    for step in (1e-4, 1e-7):
        grid = simulate_batch(*args, **kwargs, contact_grid_s=step)
        np.testing.assert_array_equal(grid.collisions, exact.collisions)
        gaps.append(np.max(np.hypot(*(grid.final_xy - exact.final_xy).transpose(2, 0, 1))))
    assert gaps[1] < 1e-4 and gaps[1] < gaps[0] / 50


@pytest.mark.parametrize("value", [0.0, -1e-3, 0.0101, np.nan, np.inf, "1ms", True, [1e-3]])
def test_bad_contact_grids_are_refused_by_name_and_bound(value):
    with pytest.raises(InvalidParameter, match=r"contact_grid_s .* \(0, 0\.01\] s") as info:
        simulate_batch(0.0, 1.0, 0.0, contact_grid_s=value)
    assert info.value.name == "contact_grid_s"
