"""The stepped mode: Digital Curling 3's FCV1 simulation, step by step, in single precision.

This is a port of the simulator of Digital Curling 3 (``SimulatorFCV1``,
``src/simulators_simulator_fcv1.cpp``), which moves the stones with fixed steps of
``dt = 1 ms``, each step in two parts:

1. **The ice** (FCV1's own update, for every stone, from the state at the start of the step):
   the speed ``v`` falls by ``g mu(v) dt``; if that leaves nothing the stone stops, otherwise
   the velocity turns by the yaw ``sgn(w) k v**-p dt`` (both from the *old* speed) and takes the
   new speed. Then the spin ``w`` decays by ``q / max(v, v_min) dt`` (again the old speed),
   stopping at 0. The laws are those of :class:`sim.ice.params.CurlingIce`.
2. **Box2D** (``b2World::Step`` with 8 velocity and 3 position iterations, Box2D 2.4.1 as
   Digital Curling 3 vendors it): contacts found at the positions the step starts from, the
   contact impulses (warm-started from the previous step), the position update ``c += dt v``,
   then the position correction of deep contacts.

Everything is computed in the working ``dtype`` (``float32`` by default, as the original does)
and in the same order of operations, so that the results agree bit for bit where the two
computations are the same (see below). ``pow``, ``cos`` and ``sin`` are evaluated in double
precision and rounded once to single: that is the correctly rounded single-precision result,
which is what the C library's ``powf``, ``cosf`` and ``sinf`` return for all but a vanishing
fraction of arguments.

A stone-stone contact is resolved as Box2D resolves one contact point between two discs: the
normal impulse with restitution (a velocity bias of ``-e v_rel`` when the stones approach; the
fixture's restitution threshold is 0), the Coulomb tangential impulse limited by
``mu * normal impulse`` with ``mu = sqrt(f1 f2)`` (Box2D's friction mixing; ``f1 = f2 =
contact_friction``), discs of inertia ``m r**2 / 2`` so the tangential impulse transfers spin,
the tangent solved before the normal in each of the 8 iterations, the impulses of a contact that
touched in the previous step used as its warm start (scaled by ``dtRatio``), and Box2D's
position correction (Baumgarte factor 0.2, linear slop 5 mm, at most 0.2 m, up to 3 passes).

**Where this differs from Box2D.**

* *Three or more stones touching at once.* Box2D solves the contacts of an island (stones
  linked by touching contacts) one after another in the order of its island search; here the
  contacts of one simulation are solved one after another in the order of their stone pairs
  ``(i, j)``, ``i < j``. The iteration counts and the formulas are the same, so a cluster
  reaches the same solution to the solver's convergence, but not bit for bit. A contact of two
  stones that touch nothing else is exact (contacts that share no stone do not interact, so
  their order does not matter).
* *Which stone is body A.* Box2D orders a pair by its broad-phase proxy ids, which follow the
  history of the world (the order in which bodies were enabled); here stone ``i < j`` is A, so
  give the stones in the order the original enabled them. The two orders round the relative
  velocity differently in its last bit, which an impact can carry to a few tenths of a
  millimetre at rest.
* *Position correction.* Box2D stops its position passes per island, once that island's
  deepest overlap is under 3 linear slops; here per simulation. The two differ only when one
  simulation has two separate contacts overlapping by more than 5 mm in the same step.
* *Not modelled:* Box2D's sleeping (a stone sleeps after 0.5 s below 1 cm/s and 2 deg/s; a
  sleeping stone has zero velocity and spin, and the contacts of such stones change nothing here
  either), continuous collision (Digital Curling's stones are bullets; Box2D's time of impact
  only acts when two centres come within 2 r - 13.75 mm, and with speeds up to 4 m/s a step
  closes at most 6 mm), the largest translation and rotation of a step (2 m and pi/2 per step,
  i.e. 2 km/s and 1571 rad/s) and the body angle (nothing here depends on it).

Compared with Box2D 2.4.1 itself (built with the same step loop, in the same stone order), the
results were identical on draws, on hits among up to 15 stones, and on 197 of 200 hits into
clusters of touching stones (the other three within 10 micrometres).

The mode is vectorised over N independent simulations ("lanes", the leading axis): every step
advances all unfinished lanes at once, lanes drop out when their stones are all at rest, and only
pairs of stones that could touch within the next few steps are examined. Finished lanes keep the
state of the step at which they stopped.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import partial

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robots.errors import (
    EventLimitExceeded,
    InvalidParameter,
    OverlappingStones,
    ResourceLimitExceeded,
)
from sim.ice.params import FCV1_ICE, CurlingIce
from sim.params import MAX_COORDINATE_M, MAX_SPEED_M_S, real

__all__ = [
    "SteppedResult",
    "SteppedContacts",
    "simulate_stepped",
    "InPlayFn",
    "DEFAULT_MAX_STEPS",
    "MAX_STONE_LANES",
    "MAX_INITIAL_OVERLAP_M",
    "VELOCITY_ITERATIONS",
    "POSITION_ITERATIONS",
]

VELOCITY_ITERATIONS = 8
"""Velocity iterations of the contact solver per step (Digital Curling 3's ``world_.Step``)."""

POSITION_ITERATIONS = 3
"""Position iterations of the contact solver per step (likewise)."""

DEFAULT_MAX_STEPS = 300_000
"""Default cap on the steps of one call: 300 s of ice at 1 ms. FCV1's deceleration is at least
``g c = 0.061 m/s^2``, so a stone launched at the largest accepted speed (10 m/s) stops within
163 s; the cap leaves room for the impacts of a crowded sheet."""

MAX_STONE_LANES = 4_000_000
"""Largest number of stones over all lanes (N times S) one call accepts: about 40 bytes of
state per stone plus the pair search, so a few hundred MB at most."""

MAX_INITIAL_OVERLAP_M = 0.005
"""Largest overlap [m] of two stones at the start (Box2D's linear slop). A resting layout from a
Digital Curling game has stones that touch or overlap by a fraction of a millimetre; deeper
overlaps would be pushed apart by the position correction and, beyond 13.75 mm, by Box2D's
continuous collision, which this mode does not model."""

_LINEAR_SLOP = 0.005
_BAUMGARTE = 0.2
_MAX_LINEAR_CORRECTION = 0.2
_REFRESH_STEPS = 16
_SHRINK_STEPS = 32
_REFRESH_CHUNK_PAIRS = 1 << 21

InPlayFn = Callable[[NDArray, NDArray], NDArray]
"""A play-area rule: ``f(x, y) -> in_play``, elementwise: ``x``, ``y`` are centres [m] of
stones (1-D arrays of one length, in the working dtype) and the result is a boolean array of
that length, True for a stone still in play. It is asked before every step about every stone
whose position changed in the step before (the others' answers cannot change)."""


@dataclass(frozen=True)
class SteppedResult:
    """The outcome of :func:`simulate_stepped` (arrays in the working dtype).

    Attributes:
        positions: (N, S, 2) centres [m] at rest; a stone taken out of play keeps the position at
            which the rule found it out.
        velocities: (N, S, 2) velocities [m/s] at the end (zero, or below the rest threshold;
            zero for stones out of play).
        spins: (N, S) angular velocities [rad/s] at the end (counter-clockwise positive).
        in_play: (N, S) booleans: the stone is present and was never found out of play.
        steps: (N,) steps run before the lane came to rest (or stopped at the cap).
        at_rest: (N,) booleans: the lane came to rest (False only with ``on_limit="return"``).
        track_times: (T,) times [s] of the recorded states of the tracked lane (``k dt``), or None.
        track_positions: (T, S, 2) centres [m] of the tracked lane at those times, NaN for stones
            out of play, or None.
        contacts: The stone-stone contacts of every lane (:class:`SteppedContacts`), with
            ``contacts=True``; else None.
    """

    positions: NDArray
    velocities: NDArray
    spins: NDArray
    in_play: NDArray
    steps: NDArray
    at_rest: NDArray
    track_times: NDArray | None = None
    track_positions: NDArray | None = None
    contacts: SteppedContacts | None = None


@dataclass(frozen=True)
class SteppedContacts:
    """The stone-stone contacts the stepped mode resolved, pair by pair (float64 arrays).

    A contact is a pair of stones in play whose centres are at most ``2 r`` apart at the start
    of a step and which the solver works on (not both exactly at rest without a stored
    impulse); it starts at a step where the pair did not touch in the step before.

    Attributes:
        pairs: (P, 2) the pairs ``(i, j)``, ``i < j``, of the S stones (i major).
        first_step: (N, P) the step of each pair's first contact, -1 for a pair that never
            touched.
        offset: (N, P, 2) ``p_j - p_i`` [m] at the start of that step (NaN without a contact):
            at most ``2 r`` long, by the overlap the step's motion made.
        velocity: (N, P, 2) ``v_j - v_i`` [m/s] the contact solver starts from in that step
            (after the ice's part of the step, before any impulse; NaN without a contact).
        episodes: (N, P) the number of separate contacts of each pair.
        max_overlap: (N, P) the deepest overlap ``2 r - |p_j - p_i|`` [m] at the start of any
            step of its contacts (NaN without a contact).
    """

    pairs: NDArray
    first_step: NDArray
    offset: NDArray
    velocity: NDArray
    episodes: NDArray
    max_overlap: NDArray


def _as_state(
    name: str, value: ArrayLike, shape: tuple[int, ...], here: NDArray[np.bool_]
) -> NDArray[np.float64]:
    """``value`` as a float64 array of ``shape``, finite where a stone is present (absent
    slots are set to 0); InvalidParameter otherwise."""
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise InvalidParameter(name, value, "an array of real numbers") from e
    if arr.shape != shape:
        raise InvalidParameter(name, arr.shape, f"an array of shape {shape}")
    if not np.all(np.isfinite(arr[here])):
        raise InvalidParameter(name, "non-finite entries", "finite values for present stones")
    arr[~here] = 0.0
    return arr


def _pow_cos_sin(fn, x: NDArray, dtype) -> NDArray:
    """``fn(x)`` correctly rounded to ``dtype``: evaluated in double precision, rounded once."""
    if dtype == np.float64:
        return fn(x)
    return fn(x.astype(np.float64)).astype(dtype)


class _Constants:
    """The model's constants in the working dtype, computed as the original computes them."""

    def __init__(self, ice: CurlingIce, radius, mass, friction, restitution, dt, dtype) -> None:
        f = dtype
        self.dtype = dtype
        self.eps = f(np.finfo(dtype).eps)
        self.dt = f(dt)
        self.a = f(ice.friction_a_m_s)
        self.b = f(ice.friction_b_m_s)
        self.c = f(ice.friction_c)
        self.g = f(ice.gravity_m_s2)
        self.k = f(ice.curl_gain)
        self.p = f(ice.curl_exponent)
        self.minus_p64 = -np.float64(self.p)
        self.q = f(ice.spin_decay)
        self.v_min = f(ice.spin_decay_min_speed_m_s)
        self.r = f(radius)
        # Box2D: the fixture's density m / (pi r r), the body's mass density * pi * r * r, the
        # inertia of a disc about its centre mass * (0.5 r r), and their inverses.
        pi = f(3.14159265359)
        density = f(mass) / (pi * self.r * self.r)
        m = density * pi * self.r * self.r
        inertia = m * (f(0.5) * self.r * self.r)
        self.inv_m = f(1) / m
        self.inv_i = f(1) / inertia
        self.mass = m
        self.inertia = inertia
        # Box2D's mixing laws for two fixtures of the same material.
        self.friction = np.sqrt(f(friction) * f(friction))
        self.restitution = max(f(restitution), f(restitution))
        self.threshold = f(0)
        self.radius_sum = self.r + self.r
        self.radius_sum_sq = self.radius_sum * self.radius_sum
        inv_dt = f(1) / self.dt
        self.dt_ratio = inv_dt * self.dt
        self.slop = f(_LINEAR_SLOP)
        self.baumgarte = f(_BAUMGARTE)
        self.max_correction = f(_MAX_LINEAR_CORRECTION)
        self.ok_separation = f(-3) * self.slop


_SMALL_YAW_F32 = 2.0**-12
"""Below this |yaw| [rad] the correctly rounded single-precision cosine is 1 and sine is the
argument itself (the terms dropped, ``y**2 / 2`` and ``y**3 / 6``, are under a quarter of the
spacing of single floats there), so the trigonometry can be skipped in float32."""


def _ice_step(x: _Constants, vx: NDArray, vy: NDArray, w: NDArray, speed_sq: NDArray) -> None:
    """FCV1's update of velocities and spins (in place), from the state at the step's start.

    ``speed_sq`` is ``vx * vx + vy * vy`` (as Box2D's length computes it). Runs under
    ``np.errstate(all="ignore")``: stones at rest give infinities that are never used.
    """
    f = x.dtype
    # b2Vec2::Normalize: the length (the speed; Box2D reports 0 below FLT_EPSILON, which only
    # enters below through max(v, v_min) and v > eps, where both give the same), and the unit
    # vector from the reciprocal of the length.
    speed = np.sqrt(speed_sq)
    moving = speed > x.eps
    abs_w = np.abs(w)
    spinning = abs_w > x.eps
    if moving.any():
        inv = f(1) / speed
        ex = vx * inv
        ey = vy * inv
        # Longitudinal: v + (-(a / (v + b) + c) g) dt, from the old speed.
        new_speed = speed + (-(x.a / (speed + x.b) + x.c) * x.g) * x.dt
        # Curl: the yaw sgn(w) k v**-p over the step, from the old speed and spin.
        power = _pow_cos_sin(lambda s: np.power(s, x.minus_p64), speed, f)
        yaw = np.where(spinning & moving, np.where(w > f(0), x.k, -x.k) * power, f(0)) * x.dt
        if f == np.float32 and np.abs(yaw).max() < _SMALL_YAW_F32:
            along = new_speed
            across = new_speed * yaw
        else:
            along = new_speed * _pow_cos_sin(np.cos, yaw, f)
            across = new_speed * _pow_cos_sin(np.sin, yaw, f)
        # e_transverse = e_longitudinal.Skew() = (-ey, ex).
        new_vx = along * ex + across * -ey
        new_vy = along * ey + across * ex
        stops = new_speed <= f(0)
        np.copyto(vx, np.where(stops, f(0), new_vx), where=moving)
        np.copyto(vy, np.where(stops, f(0), new_vy), where=moving)
    if spinning.any():
        # Spin: w + (a_w * w) / |w| with a_w = (-q / max(v, v_min)) dt, stopping at 0.
        spin_accel = (-x.q / np.maximum(speed, x.v_min)) * x.dt
        decayed = w + spin_accel * w / abs_w
        np.copyto(w, np.where(abs_w <= np.abs(spin_accel), f(0), decayed), where=spinning)


def _cross_sv(s, ax, ay):
    """Box2D's ``b2Cross(float s, b2Vec2 a)`` = ``(-s a.y, s a.x)``."""
    return -s * ay, s * ax


def _clamp(a, low, high):
    """Box2D's ``b2Clamp(a, low, high)`` = ``b2Max(low, b2Min(a, high))``, signed zeros included."""
    m = np.where(a < high, a, high)
    return np.where(low > m, low, m)


class _Contacts:
    """The touching contacts of one step, in solver order, with their velocity constraints."""

    def __init__(self, x: _Constants, lanes, pairs, ia, ib, px, py, vx, vy, w, ni, ti) -> None:
        f = x.dtype
        self.lanes, self.pairs, self.ia, self.ib = lanes, pairs, ia, ib
        # Rounds: the k-th contact of each lane (contacts are sorted by lane, then pair).
        first = np.r_[True, lanes[1:] != lanes[:-1]]
        start = np.maximum.accumulate(np.where(first, np.arange(lanes.size), 0))
        rank = np.arange(lanes.size) - start
        self.rounds = [np.flatnonzero(rank == k) for k in range(int(rank.max()) + 1)]
        pax, pay, pbx, pby = px[ia], py[ia], px[ib], py[ib]
        # b2WorldManifold::Initialize for two circles (normal from A to B).
        dx = pbx - pax
        dy = pby - pay
        far = dx * dx + dy * dy > x.eps * x.eps
        nx, ny = _normalised(x, dx, dy)
        nx = np.where(far, nx, f(1))
        ny = np.where(far, ny, f(0))
        cax = pax + x.r * nx
        cay = pay + x.r * ny
        cbx = pbx - x.r * nx
        cby = pby - x.r * ny
        pointx = f(0.5) * (cax + cbx)
        pointy = f(0.5) * (cay + cby)
        self.rax, self.ray = pointx - pax, pointy - pay
        self.rbx, self.rby = pointx - pbx, pointy - pby
        self.nx, self.ny = nx, ny
        self.tx, self.ty = ny, -nx  # b2Cross(normal, 1.0f)
        m, i = x.inv_m, x.inv_i
        rn_a = self.rax * ny - self.ray * nx
        rn_b = self.rbx * ny - self.rby * nx
        k_normal = m + m + i * rn_a * rn_a + i * rn_b * rn_b
        self.normal_mass = np.where(k_normal > f(0), f(1) / k_normal, f(0))
        rt_a = self.rax * self.ty - self.ray * self.tx
        rt_b = self.rbx * self.ty - self.rby * self.tx
        k_tangent = m + m + i * rt_a * rt_a + i * rt_b * rt_b
        self.tangent_mass = np.where(k_tangent > f(0), f(1) / k_tangent, f(0))
        # The restitution bias from the relative normal velocity before any impulse.
        dvx, dvy = self._relative_velocity(vx[ia], vy[ia], w[ia], vx[ib], vy[ib], w[ib], None)
        v_rel = nx * dvx + ny * dvy
        self.bias = np.where(v_rel < -x.threshold, -x.restitution * v_rel, f(0))
        self.ni = x.dt_ratio * ni
        self.ti = x.dt_ratio * ti

    def _relative_velocity(self, vax, vay, wa, vbx, vby, wb, sel):
        """``vB + cross(wB, rB) - vA - cross(wA, rA)`` of the contacts ``sel`` (None: all)."""
        if sel is None:
            rax, ray, rbx, rby = self.rax, self.ray, self.rbx, self.rby
        else:
            rax, ray, rbx, rby = self.rax[sel], self.ray[sel], self.rbx[sel], self.rby[sel]
        cbx, cby = _cross_sv(wb, rbx, rby)
        cax, cay = _cross_sv(wa, rax, ray)
        return (vbx + cbx) - vax - cax, (vby + cby) - vay - cay

    def _apply(self, x, sel, vax, vay, wa, vbx, vby, wb, pxv, pyv):
        """Box2D's application of the impulse P to A (minus) and B (plus)."""
        m, i = x.inv_m, x.inv_i
        vax = vax - m * pxv
        vay = vay - m * pyv
        wa = wa - i * (self.rax[sel] * pyv - self.ray[sel] * pxv)
        vbx = vbx + m * pxv
        vby = vby + m * pyv
        wb = wb + i * (self.rbx[sel] * pyv - self.rby[sel] * pxv)
        return vax, vay, wa, vbx, vby, wb

    def warm_start(self, x: _Constants, vx, vy, w) -> None:
        """b2ContactSolver::WarmStart: apply the stored impulses, contact by contact."""
        for sel in self.rounds:
            ia, ib = self.ia[sel], self.ib[sel]
            ni, ti = self.ni[sel], self.ti[sel]
            pxv = ni * self.nx[sel] + ti * self.tx[sel]
            pyv = ni * self.ny[sel] + ti * self.ty[sel]
            out = self._apply(x, sel, vx[ia], vy[ia], w[ia], vx[ib], vy[ib], w[ib], pxv, pyv)
            vx[ia], vy[ia], w[ia], vx[ib], vy[ib], w[ib] = out

    def solve_velocities(self, x: _Constants, vx, vy, w) -> None:
        """One pass of b2ContactSolver::SolveVelocityConstraints (tangent, then normal)."""
        f = x.dtype
        for sel in self.rounds:
            ia, ib = self.ia[sel], self.ib[sel]
            vax, vay, wa, vbx, vby, wb = vx[ia], vy[ia], w[ia], vx[ib], vy[ib], w[ib]
            nx, ny, tx, ty = self.nx[sel], self.ny[sel], self.tx[sel], self.ty[sel]
            ni, ti = self.ni[sel], self.ti[sel]
            # Tangent (Coulomb friction limited by the accumulated normal impulse).
            dvx, dvy = self._relative_velocity(vax, vay, wa, vbx, vby, wb, sel)
            vt = dvx * tx + dvy * ty
            lam = self.tangent_mass[sel] * -vt
            max_friction = x.friction * ni
            new_ti = _clamp(ti + lam, -max_friction, max_friction)
            lam = new_ti - ti
            vax, vay, wa, vbx, vby, wb = self._apply(
                x, sel, vax, vay, wa, vbx, vby, wb, lam * tx, lam * ty
            )
            # Normal (non-penetration with the restitution bias, accumulated impulse >= 0).
            dvx, dvy = self._relative_velocity(vax, vay, wa, vbx, vby, wb, sel)
            vn = dvx * nx + dvy * ny
            lam = -self.normal_mass[sel] * (vn - self.bias[sel])
            total = ni + lam
            new_ni = np.where(total > f(0), total, f(0))
            lam = new_ni - ni
            vax, vay, wa, vbx, vby, wb = self._apply(
                x, sel, vax, vay, wa, vbx, vby, wb, lam * nx, lam * ny
            )
            self.ni[sel] = new_ni
            self.ti[sel] = new_ti
            vx[ia], vy[ia], w[ia], vx[ib], vy[ib], w[ib] = vax, vay, wa, vbx, vby, wb

    def correct_positions(self, x: _Constants, px, py, n_lanes: int) -> None:
        """b2ContactSolver::SolvePositionConstraints, up to 3 passes (per lane, see module)."""
        f = x.dtype
        pending = np.ones(n_lanes, dtype=bool)
        for _ in range(POSITION_ITERATIONS):
            min_sep = np.zeros(n_lanes, dtype=f)
            changed = False
            for sel in self.rounds:
                sel = sel[pending[self.lanes[sel]]]
                if sel.size == 0:
                    continue
                ia, ib = self.ia[sel], self.ib[sel]
                cax, cay, cbx, cby = px[ia], py[ia], px[ib], py[ib]
                nx, ny = _normalised(x, cbx - cax, cby - cay)
                pointx = f(0.5) * (cax + cbx)
                pointy = f(0.5) * (cay + cby)
                sep = ((cbx - cax) * nx + (cby - cay) * ny - x.r) - x.r
                lanes = self.lanes[sel]
                np.minimum.at(min_sep, lanes, sep)
                corr = _clamp(x.baumgarte * (sep + x.slop), -x.max_correction, f(0))
                act = corr != f(0)
                if not act.any():
                    continue
                changed = True
                rax, ray = pointx - cax, pointy - cay
                rbx, rby = pointx - cbx, pointy - cby
                rn_a = rax * ny - ray * nx
                rn_b = rbx * ny - rby * nx
                m, i = x.inv_m, x.inv_i
                k = m + m + i * rn_a * rn_a + i * rn_b * rn_b
                impulse = np.where(k > f(0), -corr / np.where(k > f(0), k, f(1)), f(0))
                pxv = impulse * nx
                pyv = impulse * ny
                px[ia] = np.where(act, cax - m * pxv, cax)
                py[ia] = np.where(act, cay - m * pyv, cay)
                px[ib] = np.where(act, cbx + m * pxv, cbx)
                py[ib] = np.where(act, cby + m * pyv, cby)
            pending &= min_sep < x.ok_separation
            if not changed or not pending.any():
                break


def _normalised(x: _Constants, dx, dy):
    """b2Vec2::Normalize: ``(dx, dy) * (1 / length)``, unchanged below FLT_EPSILON."""
    f = x.dtype
    length = np.sqrt(dx * dx + dy * dy)
    ok = length >= x.eps
    inv = f(1) / np.where(ok, length, f(1))
    return np.where(ok, dx * inv, dx), np.where(ok, dy * inv, dy)


def _pair_tables(s: int) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """The pairs ``(i, j)``, ``i < j``, of ``s`` stones in order (i major)."""
    i, j = np.triu_indices(s, k=1)
    return i.astype(np.intp), j.astype(np.intp)


def simulate_stepped(
    positions: ArrayLike,
    velocities: ArrayLike,
    spins: ArrayLike,
    ice: CurlingIce = FCV1_ICE,
    *,
    radius_m: float,
    mass_kg: float,
    contact_friction: float,
    restitution: float,
    dt: float = 1e-3,
    max_steps: int = DEFAULT_MAX_STEPS,
    dtype: type = np.float32,
    present: ArrayLike | None = None,
    in_play_fn: InPlayFn | None = None,
    track: int | None = None,
    on_limit: str = "raise",
    contacts: bool = False,
) -> SteppedResult:
    """Run N independent simulations of S stones with Digital Curling 3's stepped FCV1 model.

    The model and its differences from Box2D are in the module docstring. Each step, as Digital
    Curling 3's shot loop does: the play-area rule ``in_play_fn`` removes the stones it finds
    out of play; if every stone left has ``|v|**2 <= eps`` and ``w <= eps`` (``eps`` the dtype's
    machine epsilon; the original compares the signed spin) the lane is at rest and stops;
    otherwise one step (ice, then contacts and positions) is run.

    Args:
        positions: (N, S, 2) initial centres [m], in any frame with +z up (the rounding of the
            position update depends on the origin: give the frame the original computes in).
        velocities: (N, S, 2) initial velocities [m/s], each speed at most ``MAX_SPEED_M_S``.
        spins: (N, S) initial angular velocities [rad/s], counter-clockwise positive.
        ice: The ice laws (:class:`sim.ice.params.CurlingIce`); FCV1 by default.
        radius_m: Stone radius [m] (> 0).
        mass_kg: Stone mass [kg] (> 0).
        contact_friction: Box2D fixture friction of a stone (>= 0); the pair's friction is
            ``sqrt(f * f)``.
        restitution: Box2D fixture restitution of a stone, in [0, 1].
        dt: Step [s] (> 0, at most 0.1).
        max_steps: Cap on the steps of the call (a positive integer).
        dtype: ``numpy.float32`` (the original's precision) or ``numpy.float64``.
        present: (N, S) booleans, False for a slot without a stone (default: all present).
        in_play_fn: The play-area rule (see :data:`InPlayFn`), or None for an unbounded sheet.
        track: Index of one lane whose states are recorded at every step, or None.
        on_limit: What happens to lanes not at rest after ``max_steps`` steps: ``"raise"``
            (:class:`EventLimitExceeded`) or ``"return"`` (their state after ``max_steps``
            steps, with ``at_rest`` False: a way to run a fixed number of steps).
        contacts: Whether to record the stone-stone contacts (:class:`SteppedContacts`, about
            50 bytes per pair of stones per lane); they change nothing in the simulation.

    Returns:
        A :class:`SteppedResult` (arrays in ``dtype``).

    Raises:
        InvalidParameter: A bad shape, a non-finite value, a speed beyond ``MAX_SPEED_M_S``, a
            coordinate beyond ``MAX_COORDINATE_M``, a bad parameter or dtype.
        OverlappingStones: Two present stones of a lane overlap by more than
            ``MAX_INITIAL_OVERLAP_M``.
        ResourceLimitExceeded: N times S exceeds ``MAX_STONE_LANES``.
        EventLimitExceeded: With ``on_limit="raise"``, a lane is not at rest after
            ``max_steps`` steps (``limit`` is the cap, ``time_s`` the time reached, ``lane`` the
            first such lane).
    """
    radius, mass, friction, rest, step_s = _model_parameters(
        ice, dtype, radius_m, mass_kg, contact_friction, restitution, dt
    )
    _check_run_options(max_steps, on_limit, contacts)
    pos, vel, spin, here = _lane_state(positions, velocities, spins, present)
    if track is not None:
        if isinstance(track, bool) or not isinstance(track, int | np.integer):
            raise InvalidParameter("track", track, "a lane index or None")
        if not 0 <= track < here.shape[0]:
            raise InvalidParameter("track", track, f"in [0, {here.shape[0] - 1}]")
    _check_overlaps(pos, here, radius)

    x = _Constants(ice, radius, mass, friction, rest, step_s, dtype)
    log = _ContactLog(here.shape, radius) if contacts else None
    with np.errstate(all="ignore"):
        return _run(x, pos, vel, spin, here, int(max_steps), in_play_fn, track, on_limit, log)


def _model_parameters(
    ice, dtype, radius_m, mass_kg, contact_friction, restitution, dt
) -> tuple[float, float, float, float, float]:
    """The model's parameters of :func:`simulate_stepped` checked: ``(radius, mass, friction,
    restitution, dt)`` as floats; InvalidParameter naming the first bad one."""
    if not isinstance(ice, CurlingIce):
        raise InvalidParameter("ice", type(ice).__name__, "a sim.ice.params.CurlingIce")
    if dtype not in (np.float32, np.float64):
        raise InvalidParameter("dtype", dtype, "numpy.float32 or numpy.float64")
    radius = real("radius_m", radius_m)
    mass = real("mass_kg", mass_kg)
    friction = real("contact_friction", contact_friction)
    rest = real("restitution", restitution)
    step_s = real("dt", dt)
    if radius <= 0.0:
        raise InvalidParameter("radius_m", radius_m, "> 0")
    if mass <= 0.0:
        raise InvalidParameter("mass_kg", mass_kg, "> 0")
    if friction < 0.0:
        raise InvalidParameter("contact_friction", contact_friction, ">= 0")
    if not 0.0 <= rest <= 1.0:
        raise InvalidParameter("restitution", restitution, "in [0, 1]")
    if not 0.0 < step_s <= 0.1:
        raise InvalidParameter("dt", dt, "in (0, 0.1] s")
    return radius, mass, friction, rest, step_s


def _check_run_options(max_steps, on_limit, contacts) -> None:
    """InvalidParameter unless ``max_steps`` is a positive integer, ``on_limit`` ``"raise"`` or
    ``"return"`` and ``contacts`` a boolean (see :func:`simulate_stepped`)."""
    if isinstance(max_steps, bool) or not isinstance(max_steps, int | np.integer) or max_steps < 1:
        raise InvalidParameter("max_steps", max_steps, "a positive integer")
    if on_limit not in ("raise", "return"):
        raise InvalidParameter("on_limit", on_limit, "'raise' or 'return'")
    if not isinstance(contacts, bool | np.bool_):
        raise InvalidParameter("contacts", contacts, "True or False")


def _lane_state(positions, velocities, spins, present):
    """The initial state of :func:`simulate_stepped` checked: float64 ``(pos, vel, spin)`` of
    shapes (N, S, 2), (N, S, 2), (N, S) with absent slots set to 0, and the (N, S) booleans of
    the present stones; InvalidParameter (or ResourceLimitExceeded for too many stones)."""
    pos_arr = np.asarray(positions, dtype=np.float64) if _is_real_array(positions) else None
    if pos_arr is None or pos_arr.ndim != 3 or pos_arr.shape[2] != 2:
        shape = getattr(pos_arr, "shape", positions)
        raise InvalidParameter("positions", shape, "an array of shape (N, S, 2)")
    n_lanes, n_stones = pos_arr.shape[:2]
    if n_lanes * n_stones > MAX_STONE_LANES:
        raise ResourceLimitExceeded(
            "stepped simulation size",
            n_lanes * n_stones,
            MAX_STONE_LANES,
            "stones",
            "run the lanes in smaller batches",
        )
    if present is None:
        here = np.ones((n_lanes, n_stones), dtype=bool)
    else:
        here = np.asarray(present)
        if here.dtype != np.bool_ or here.shape != (n_lanes, n_stones):
            raise InvalidParameter(
                "present", here.shape, f"booleans of shape {(n_lanes, n_stones)}"
            )
        here = here.copy()
    pos = _as_state("positions", pos_arr, (n_lanes, n_stones, 2), here)
    vel = _as_state("velocities", velocities, (n_lanes, n_stones, 2), here)
    spin = _as_state("spins", spins, (n_lanes, n_stones), here)
    if np.any(np.abs(pos[here]) > MAX_COORDINATE_M):
        raise InvalidParameter("positions", "a coordinate", f"|x|, |y| <= {MAX_COORDINATE_M:g} m")
    speed_sq = np.sum(vel * vel, axis=2)
    if np.any(speed_sq[here] > MAX_SPEED_M_S**2):
        raise InvalidParameter(
            "velocities", float(np.sqrt(speed_sq[here].max())), f"speeds <= {MAX_SPEED_M_S:g} m/s"
        )
    return pos, vel, spin, here


def _is_real_array(value: ArrayLike) -> bool:
    """Whether ``value`` converts to a float array."""
    try:
        np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        return False
    return True


def _check_overlaps(pos: NDArray, here: NDArray, radius: float) -> None:
    """OverlappingStones for the first pair of present stones overlapping by more than the
    allowed ``MAX_INITIAL_OVERLAP_M``."""
    n_lanes, n_stones = here.shape
    if n_stones < 2 or n_lanes == 0:
        return
    pa, pb = _pair_tables(n_stones)
    limit = 2.0 * radius - MAX_INITIAL_OVERLAP_M
    chunk = max(1, _REFRESH_CHUNK_PAIRS // pa.size)
    for lo in range(0, n_lanes, chunk):
        d = pos[lo : lo + chunk, pb] - pos[lo : lo + chunk, pa]
        dist = np.hypot(d[..., 0], d[..., 1])
        bad = (dist < limit) & here[lo : lo + chunk, pa] & here[lo : lo + chunk, pb]
        if bad.any():
            lane, p = np.argwhere(bad)[0]
            raise OverlappingStones(int(pa[p]), int(pb[p]), float(dist[lane, p]), limit)


def _run(
    x: _Constants, pos, vel, spin, here, max_steps, in_play_fn, track, on_limit, log=None
) -> SteppedResult:
    """The step loop over the lanes (see :func:`simulate_stepped`).

    The work of a step follows the stones that move: ``dyn`` holds the flat indices of every
    stone whose velocity or spin is not exactly zero, and some at rest (stones that stopped or
    left play since ``dyn`` was last pruned). The others are left alone by the ice (a stone at
    rest stays at rest), by the position update and by the play-area rule (their positions do
    not change), and they enter ``dyn`` only through a contact. ``log`` (a
    :class:`_ContactLog`, or None) records the contacts.
    """
    if here.shape[0] == 0:
        empty = _empty_result(here.shape[1], x.dtype)
        return empty if log is None else replace(empty, contacts=log.result())
    loop = _Loop(x, pos, vel, spin, here, track, log)
    while True:
        if in_play_fn is not None:
            loop.apply_play_rule(in_play_fn)
        loop.record_track()
        moving = loop.gather()
        running = loop.running(moving)
        if loop.step >= max_steps and running.any():
            if on_limit == "raise":
                lane = int(loop.lanes[running][0])
                raise EventLimitExceeded(max_steps, loop.step * float(x.dt), lane, "max_steps")
            loop.out_rest[loop.lanes[running]] = False
            running[:] = False
        if not running.all():
            if not running.any():
                loop.store_finished(running)
                break
            moving = loop.drop_finished(running, moving)
        movers = loop.ice(moving)
        loop.move(movers)
    return loop.result()


def _empty_result(s: int, f) -> SteppedResult:
    """The result of a call without lanes."""
    return SteppedResult(
        positions=np.zeros((0, s, 2), dtype=f),
        velocities=np.zeros((0, s, 2), dtype=f),
        spins=np.zeros((0, s), dtype=f),
        in_play=np.zeros((0, s), dtype=bool),
        steps=np.zeros(0, dtype=np.int64),
        at_rest=np.zeros(0, dtype=bool),
    )


class _Loop:
    """The state of :func:`_run`'s step loop: the running lanes, their stones, the warm-start
    store, the pair search and the outputs of the lanes that have finished.

    The state arrays ``px, py, vx, vy, w, act`` are (n, S), C order, with ``flat`` their flat
    views (the updates write through them); ``lanes`` maps their rows to the call's lanes.
    ``dyn`` holds the flat indices of the stones the step works on (see :func:`_run`), ``dense``
    whether that is every stone (then whole arrays stand for the gathered ones), ``check`` the
    stones whose position changed in the step before (the play-area rule asks about those).
    """

    def __init__(self, x: _Constants, pos, vel, spin, here, track, log) -> None:
        f = x.dtype
        self.x = x
        self.log = log
        n_all, self.s = here.shape
        # C order throughout: the updates write through flat views of these arrays.
        self.px = np.ascontiguousarray(pos[..., 0], dtype=f)
        self.py = np.ascontiguousarray(pos[..., 1], dtype=f)
        self.vx = np.ascontiguousarray(vel[..., 0], dtype=f)
        self.vy = np.ascontiguousarray(vel[..., 1], dtype=f)
        self.w = np.ascontiguousarray(spin, dtype=f)
        self.act = np.array(here, dtype=bool, order="C")
        self.vx[~self.act] = 0
        self.vy[~self.act] = 0
        self.w[~self.act] = 0
        self.lanes = np.arange(n_all)
        self.out_state = [a.copy() for a in self.state]
        self.out_steps = np.zeros(n_all, dtype=np.int64)
        self.out_rest = np.ones(n_all, dtype=bool)
        self.pairs = _Pairs(self.s)
        self.track = track
        self.track_row = track
        self.track_t: list[float] = []
        self.track_xy: list[NDArray] = []
        # Warm-start store: (lane * n_pairs + pair) keys, sorted, and the impulses of the
        # contacts that touched in the previous step.
        self.prev_keys = np.zeros(0, dtype=np.int64)
        self.prev_ni = np.zeros(0, dtype=f)
        self.prev_ti = np.zeros(0, dtype=f)
        self.cand = None
        self.step = 0
        self.refresh_at = 0
        self.flat = _flat_views(self.state)
        flat = self.flat
        self.dyn = np.flatnonzero((flat[2] != 0) | (flat[3] != 0) | (flat[4] != 0))
        self.dense = self.dyn.size == flat[0].size
        self.check = np.flatnonzero(flat[5])

    @property
    def state(self) -> tuple[NDArray, ...]:
        """The (n, S) state arrays ``px, py, vx, vy, w, act`` of the running lanes."""
        return (self.px, self.py, self.vx, self.vy, self.w, self.act)

    def apply_play_rule(self, in_play_fn: InPlayFn) -> None:
        """Take the stones the play-area rule finds out of play out (they stay in ``dyn``, at
        rest: ``dyn`` may hold stones at rest)."""
        pxf, pyf, vxf, vyf, wf, actf = self.flat
        check = self.check
        if not check.size:
            return
        if self.dense:
            ok = np.asarray(in_play_fn(pxf, pyf), dtype=bool)
            out = np.flatnonzero(~ok & actf)
        else:
            ok = np.asarray(in_play_fn(pxf[check], pyf[check]), dtype=bool)
            out = check[~ok & actf[check]]
        if out.size:
            actf[out] = False
            vxf[out] = 0
            vyf[out] = 0
            wf[out] = 0

    def record_track(self) -> None:
        """Record the tracked lane's positions (NaN out of play) at this step's time."""
        row = self.track_row
        if row is None:
            return
        xy = np.stack([self.px[row], self.py[row]], axis=-1).astype(np.float64)
        xy[~self.act[row]] = np.nan
        self.track_t.append(self.step * float(self.x.dt))
        self.track_xy.append(xy)

    def gather(self) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """The velocities, spins and squared speeds of the stones of ``dyn`` (the flat views
        themselves when ``dense``)."""
        _, _, vxf, vyf, wf, _ = self.flat
        if self.dense:
            vx_d, vy_d, w_d = vxf, vyf, wf
        else:
            vx_d, vy_d, w_d = vxf[self.dyn], vyf[self.dyn], wf[self.dyn]
        return vx_d, vy_d, w_d, vx_d * vx_d + vy_d * vy_d

    def running(self, moving) -> NDArray:
        """(n,) the lanes not at rest: a stone in play with ``|v|^2 > eps`` or ``w > eps``
        (Digital Curling's test; stones out of play have zero velocity and spin)."""
        _, _, w_d, speed_sq = moving
        alive = (speed_sq > self.x.eps) | (w_d > self.x.eps)
        if self.dense:
            return alive.reshape(self.lanes.size, self.s).any(axis=1)
        running = np.zeros(self.lanes.size, dtype=bool)
        running[self.dyn[alive] // self.s] = True
        return running

    def store_finished(self, running: NDArray) -> None:
        """Copy the state of the lanes that are not ``running`` to the outputs."""
        done = ~running
        ids = self.lanes[done]
        for out, a in zip(self.out_state, self.state, strict=True):
            out[ids] = a[done]
        self.out_steps[ids] = self.step

    def drop_finished(self, running: NDArray, moving):
        """Store the finished lanes and keep only the running ones (``running`` has at least
        one); returns ``moving`` (:meth:`gather`) for the stones kept."""
        self.store_finished(running)
        s = self.s
        keep = np.flatnonzero(running)
        remap = np.full(self.lanes.size, -1, dtype=np.int64)
        remap[keep] = np.arange(keep.size)
        self.lanes = self.lanes[keep]
        self.px, self.py, self.vx, self.vy, self.w, self.act = (a[keep] for a in self.state)
        self.flat = _flat_views(self.state)
        kept = running[self.dyn // s]
        self.dyn = remap[self.dyn[kept] // s] * s + self.dyn[kept] % s
        vx_d, vy_d, w_d, speed_sq = moving
        speed_sq = speed_sq[kept]
        if self.dense:
            _, _, vx_d, vy_d, w_d, _ = self.flat
        else:
            vx_d, vy_d, w_d = vx_d[kept], vy_d[kept], w_d[kept]
        if self.prev_keys.size:
            n_pairs = self.pairs.n
            new_lane = remap[self.prev_keys // n_pairs]
            found = new_lane >= 0
            self.prev_keys = new_lane[found] * n_pairs + self.prev_keys[found] % n_pairs
            self.prev_ni, self.prev_ti = self.prev_ni[found], self.prev_ti[found]
        if self.track_row is not None:
            rows = np.flatnonzero(self.lanes == self.track)
            self.track_row = int(rows[0]) if rows.size else None
        self.refresh_at = self.step
        return vx_d, vy_d, w_d, speed_sq

    def ice(self, moving) -> NDArray:
        """The ice's part of the step for the stones of ``dyn``; returns the flat indices of the
        stones to move (``dyn``, less the stones at rest every ``_SHRINK_STEPS`` steps: they
        leave ``dyn``, meanwhile they are no-ops there)."""
        vx_d, vy_d, w_d, speed_sq = moving
        _ice_step(self.x, vx_d, vy_d, w_d, speed_sq)
        if not self.dense:
            _, _, vxf, vyf, wf, _ = self.flat
            vxf[self.dyn], vyf[self.dyn], wf[self.dyn] = vx_d, vy_d, w_d
        movers = self.dyn
        if self.step % _SHRINK_STEPS == 0:
            moves = (vx_d != 0) | (vy_d != 0) | (w_d != 0)
            if not moves.all():
                movers = self.dyn[moves]
        return movers

    def move(self, movers: NDArray) -> None:
        """Box2D's part of the step (contacts, positions, position correction), then the next
        step's ``dyn``: the ``movers`` and the stones of the contacts solved."""
        x = self.x
        pxf, pyf, vxf, vyf, _, _ = self.flat
        all_move = self.dense and movers.size == self.dyn.size
        touched = None
        if self.pairs.n:
            if self.step >= self.refresh_at:
                self.cand = _candidates(
                    x, self.flat, self.dyn, self.lanes.size, self.pairs, self.prev_keys
                )
                self.refresh_at = self.step + _REFRESH_STEPS
            self.prev_keys, self.prev_ni, self.prev_ti, touched = _solve_contacts(
                x,
                self.cand,
                self.state,
                self.flat,
                self.pairs.n,
                self.prev_keys,
                self.prev_ni,
                self.prev_ti,
                None if all_move else movers,
                None if self.log is None else partial(self.log.record, self.lanes, self.step),
            )
        elif all_move:
            self.px += x.dt * self.vx
            self.py += x.dt * self.vy
        else:
            pxf[movers] += x.dt * vxf[movers]
            pyf[movers] += x.dt * vyf[movers]
        if touched is not None:
            self.dyn = np.union1d(movers, touched)
            if self.dyn.size > movers.size:
                self.refresh_at = self.step + 1  # a stone set in motion: its pairs join the search
        else:
            self.dyn = movers
        self.dense = self.dyn.size == pxf.size
        self.check = self.dyn
        self.step += 1

    def result(self) -> SteppedResult:
        """The outputs, once every lane has finished."""
        s = self.s
        out_px, out_py, out_vx, out_vy, out_w, out_act = self.out_state
        times = None if self.track is None else np.asarray(self.track_t)
        track_pos = None if self.track is None else np.asarray(self.track_xy).reshape(-1, s, 2)
        return SteppedResult(
            positions=np.stack([out_px, out_py], axis=-1),
            velocities=np.stack([out_vx, out_vy], axis=-1),
            spins=out_w,
            in_play=out_act,
            steps=self.out_steps,
            at_rest=self.out_rest,
            track_times=times,
            track_positions=track_pos,
            contacts=None if self.log is None else self.log.result(),
        )


class _ContactLog:
    """The record behind :class:`SteppedContacts`, filled by :func:`_solve_contacts`."""

    def __init__(self, shape: tuple[int, int], radius: float) -> None:
        n, s = shape
        self.pairs = np.stack(_pair_tables(s), axis=-1)
        p = self.pairs.shape[0]
        self.radius = radius
        self.first_step = np.full((n, p), -1, dtype=np.int64)
        self.offset = np.full((n, p, 2), np.nan)
        self.velocity = np.full((n, p, 2), np.nan)
        self.episodes = np.zeros((n, p), dtype=np.int64)
        self.max_overlap = np.full((n, p), np.nan)

    def record(self, lanes, step, rows, pairs, new, offset, velocity) -> None:
        """Record the contacts of one step: rows (C,) of the running lanes (``lanes`` maps them
        to the call's lanes), their ``pairs`` (C,), whether each is ``new`` (C,) and the
        relative positions and velocities (2, C) in the working dtype."""
        lane = lanes[rows]
        dx, dy = (np.asarray(a, dtype=np.float64) for a in offset)
        overlap = 2.0 * self.radius - np.hypot(dx, dy)
        self.max_overlap[lane, pairs] = np.fmax(self.max_overlap[lane, pairs], overlap)
        self.episodes[lane[new], pairs[new]] += 1
        first = new & (self.first_step[lane, pairs] < 0)
        lf, pf = lane[first], pairs[first]
        self.first_step[lf, pf] = step
        self.offset[lf, pf] = np.stack([dx[first], dy[first]], axis=-1)
        dvx, dvy = (np.asarray(a, dtype=np.float64)[first] for a in velocity)
        self.velocity[lf, pf] = np.stack([dvx, dvy], axis=-1)

    def result(self) -> SteppedContacts:
        """The record as :class:`SteppedContacts`."""
        return SteppedContacts(
            pairs=self.pairs,
            first_step=self.first_step,
            offset=self.offset,
            velocity=self.velocity,
            episodes=self.episodes,
            max_overlap=self.max_overlap,
        )


def _flat_views(arrays) -> list[NDArray]:
    """Flat views of the (n, S) state arrays (which must be C-contiguous: the updates write
    through these views)."""
    views = [a.reshape(-1) for a in arrays]
    if not all(v.size == 0 or np.shares_memory(v, a) for v, a in zip(views, arrays, strict=True)):
        raise AssertionError("the stone state must be C-contiguous")
    return views


class _Pairs:
    """The pairs ``(i, j)``, ``i < j``, of ``s`` stones: their order and their indices."""

    def __init__(self, s: int) -> None:
        self.s = s
        self.a, self.b = _pair_tables(s)
        self.n = self.a.size
        self.index = np.zeros((s, s), dtype=np.int64)
        self.index[self.a, self.b] = np.arange(self.n)
        self.index[self.b, self.a] = np.arange(self.n)


def _candidates(x: _Constants, flat, dyn, n_lanes: int, pairs: _Pairs, prev_keys):
    """Pairs that may touch within the next ``_REFRESH_STEPS`` steps, as flat arrays.

    Only pairs with a moving stone (in ``dyn``) can close, and pairs that touched in the last
    step keep their warm start. A lane's stones can move no faster than ``v_bound = sqrt(sum
    |v|^2 + (r^2 / 2) sum w^2)`` while its energy does not grow (friction on the ice and between
    stones only takes energy); a pair is kept when its gap is within twice ``2 v_bound`` times
    the window, plus 2 cm. A stone that starts to move between two searches starts a new one.
    """
    pxf, pyf, vxf, vyf, wf, actf = flat
    s = pairs.s
    lane_d = dyn // s
    v2 = vxf[dyn].astype(np.float64) ** 2 + vyf[dyn].astype(np.float64) ** 2
    v2 += 0.5 * float(x.r) ** 2 * wf[dyn].astype(np.float64) ** 2
    energy = np.bincount(lane_d, weights=v2, minlength=n_lanes)
    reach = 2.0 * float(x.r) + 4.0 * np.sqrt(energy) * _REFRESH_STEPS * float(x.dt) + 0.02
    found = [prev_keys]
    chunk = max(1, _REFRESH_CHUNK_PAIRS // s)
    for lo in range(0, dyn.size, chunk):
        d = dyn[lo : lo + chunk]
        lane = np.repeat(d // s, s)
        me = np.repeat(d % s, s)
        other = np.tile(np.arange(s), d.size)
        other_flat = lane * s + other
        me_flat = np.repeat(d, s)
        dx = pxf[other_flat].astype(np.float64) - pxf[me_flat]
        dy = pyf[other_flat].astype(np.float64) - pyf[me_flat]
        near = (me != other) & actf[other_flat] & (dx * dx + dy * dy < reach[lane] ** 2)
        found.append(lane[near] * pairs.n + pairs.index[me[near], other[near]])
    keys = np.unique(np.concatenate(found))
    cl, cp = keys // pairs.n, keys % pairs.n
    return cl, cp, cl * s + pairs.a[cp], cl * s + pairs.b[cp]


def _solve_contacts(x, cand, state, flat, n_pairs, prev_keys, prev_ni, prev_ti, movers, log):
    """Contacts (velocity solve), position update and position correction of one step.

    ``movers`` are the flat indices of the stones to move when there is no contact (None: all).
    ``log`` (or None) is given each step's contacts before they are solved: their lanes, pairs,
    which are new, and their relative positions and velocities. Returns the warm-start store
    for the next step and the flat indices of the stones of the contacts solved (None if there
    were none).
    """
    f = x.dtype
    px, py, vx, vy, w, act = state
    cl, cp, ia, ib = cand
    pxf, pyf, vxf, vyf, wf, actf = flat  # views of ``state`` (see _flat_views)
    touching = np.zeros(0, dtype=np.intp)
    if cl.size:
        dx = pxf[ib] - pxf[ia]
        dy = pyf[ib] - pyf[ia]
        hit = (dx * dx + dy * dy <= x.radius_sum_sq) & actf[ia] & actf[ib]
        touching = np.flatnonzero(hit)
    sel = touching
    if touching.size:
        lanes, pairs = cl[touching], cp[touching]
        ia, ib = ia[touching], ib[touching]
        keys = lanes.astype(np.int64) * n_pairs + pairs
        ni = np.zeros(keys.size, dtype=f)
        ti = np.zeros(keys.size, dtype=f)
        found = np.zeros(keys.size, dtype=bool)
        if prev_keys.size:
            at = np.minimum(np.searchsorted(prev_keys, keys), prev_keys.size - 1)
            found = prev_keys[at] == keys
            ni[found] = prev_ni[at[found]]
            ti[found] = prev_ti[at[found]]
        # A pair of stones both exactly at rest, without a stored impulse, receives no impulse.
        still = (vxf[ia] == 0) & (vyf[ia] == 0) & (wf[ia] == 0) & (vxf[ib] == 0)
        still &= (vyf[ib] == 0) & (wf[ib] == 0) & (ni == 0) & (ti == 0)
        sel = np.flatnonzero(~still)
    if sel.size == 0:
        if movers is None:
            px += x.dt * vx
            py += x.dt * vy
        else:
            pxf[movers] += x.dt * vxf[movers]
            pyf[movers] += x.dt * vyf[movers]
        return prev_keys[:0], prev_ni[:0], prev_ti[:0], None
    lanes, pairs, ia, ib, keys = lanes[sel], pairs[sel], ia[sel], ib[sel], keys[sel]
    if log is not None:
        offset = (pxf[ib] - pxf[ia], pyf[ib] - pyf[ia])
        log(lanes, pairs, ~found[sel], offset, (vxf[ib] - vxf[ia], vyf[ib] - vyf[ia]))
    contacts = _Contacts(x, lanes, pairs, ia, ib, pxf, pyf, vxf, vyf, wf, ni[sel], ti[sel])
    contacts.warm_start(x, vxf, vyf, wf)
    for _ in range(VELOCITY_ITERATIONS):
        contacts.solve_velocities(x, vxf, vyf, wf)
    px += x.dt * vx
    py += x.dt * vy
    contacts.correct_positions(x, pxf, pyf, act.shape[0])
    return keys, contacts.ni.copy(), contacts.ti.copy(), np.unique(np.r_[ia, ib])
