"""The exact free glide of a stone on :class:`~sim.ice.params.CurlingIce` ice, without steps.

On this family of ice (the laws in :mod:`sim.ice.params`) the speed obeys an ODE in the speed
alone, ``dv/dt = -f(v)`` with ``f(v) = g (a / (v + b) + c)`` > 0, so every cumulative quantity of
a glide is a function of the speed. Measured from rest, as functions of the speed ``v`` [m/s]:

* time to rest ``T(v) = int_0^v du / f(u)`` [s] and distance to rest
  ``S(v) = int_0^v u du / f(u)`` [m], both in closed form (below);
* heading change to rest ``H(v) = int_0^v k u**-p du / f(u)`` [rad] (positive spin);
* spin decay to rest ``D(v) = int_0^v q du / (max(u, v_min) f(u))`` [rad/s], in closed form;
* the complex displacement ``F(v) = int_0^v exp(-i H(u)) u du / f(u)`` [m] (its real part is
  along the launch velocity, its imaginary part, negative, to the right of it);
* ``G(v) = int_0^v D(u) du / f(u)`` [rad], for the angle the stone turns about its centre.

A stone launched at speed ``V`` with spin ``|w0|`` turns while its spin lasts. Its spin at speed
``u`` is ``|w0| - (D(V) - D(u))``, so it stops spinning at the speed ``u*`` with
``D(u*) = D(V) - |w0|`` (``u* = 0`` when ``D(V) <= |w0|``: the spin outlasts the glide), and
below ``u*`` it goes straight. In the frame of its launch velocity, positive spin, the
displacement from speed ``V`` down to ``u`` is

    exp(i H(V)) (F(V) - F(max(u, u*))) + exp(i (H(V) - H(u*))) (S(u*) - S(u))  [u < u* only],

its heading has turned by ``H(V) - H(max(u, u*))``, and the time is ``T(V) - T(u)``. Negative
spin is the mirror image: the lateral component and the heading change flip sign. The glide is
computed for ``|w0|`` and flipped by a multiplication with ``sgn(w0)``, so the mirror
``(y, vy, w) -> (-y, -vy, -w)`` holds bit for bit (negation commutes with IEEE rounding), and
``w0 = 0`` (``u* = V``) is a straight line.

Closed forms. With ``A = a + b c`` (> 0) and ``x = c v / A``,

    T(v) = v (v M(x) + b K(x)) / (g A),    S(v) = v**2 (v N(x) + b M(x)) / (g A),

where ``K(x) = log1p(x) / x``, ``M(x) = (x - log1p(x)) / x**2`` and
``N(x) = (log1p(x) - x + x**2 / 2) / x**3`` (their Taylor series below ``x = 0.1``, so the
constant-friction limits ``a = 0`` and ``c = 0`` are exact and nothing cancels). ``D`` is
``q T(v) / v_min`` up to ``v_min`` and adds, above it, with ``B = A + c v_min``,

    (q / g) [(a / A) (v - v_min) K(c (v - v_min) / B) / B + (b / A) ln(v / v_min)].

Speeds from times and spin-stop speeds from spin decays come from Newton's method on
these closed forms (``T`` and ``D`` are convex in ``v`` and ``ln v``, so the iterates cannot
overshoot), started from a table and run to rounding.

Tables. ``H``, ``F`` and ``G`` have no elementary form. ``F`` is kept as ``S + E`` with the
deviation ``E(v) = int_0^v (exp(-i H(u)) - 1) u du / f(u)`` (so no curl, ``k = 0``, is exactly
the closed-form straight glide, and the table holds only the small curl part). ``H``, ``E`` and
``G`` are tabulated once per ice (cached by :func:`functools.lru_cache` on the frozen ice) at
8193 nodes uniform in ``y = ln v`` on ``[ln 1e-7, ln MAX_SPEED_M_S]``. In ``y`` the integrands
``dH/dy = k v**(1-p) / f``, ``dE/dy = (exp(-i H) - 1) v**2 / f`` and ``dG/dy = v D / f`` are
smooth and bounded, and the power laws of the singular end are exponentials of ``y``, so the
relative interpolation error is the same at every scale. Each interval is integrated by 8-point
Gauss-Legendre quadrature; ``H`` at the interior Gauss nodes (which ``dE/dy`` needs) comes from
the spectral integration matrix of the same nodes; the sums accumulate in extended precision.
Below ``v_lo = 1e-7`` m/s the singular ``u**-p`` (integrable, as ``p < 1``) is integrated
analytically by the series of ``1 / f = (e0 + e1 u + ...) / g``, ``e0 = b / A``,
``e1 = a / A**2``: ``H(v) = (k / g) (e0 v**(1-p) / (1-p) + e1 v**(2-p) / (2-p))`` and
``E(v) = -i k e0**2 v**(3-p) / (g**2 (1-p) (3-p))`` (relative errors below ``1e-6``, on a
deviation below ``1e-14`` m). Between nodes the tables are read by cubic Hermite interpolation
with the exact derivatives above (error ``h**4 / 384`` times the fourth derivative,
``h = 0.00225``): the positions of a glide agree with a fine reference integration to about
``1e-10`` m (tests/sim/test_ice_glide.py).

After rest the stone stays where it is and a remaining spin keeps decaying at ``q / v_min``
(the spin law at ``v = 0``) until it stops.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.polynomial import legendre
from numpy.typing import ArrayLike, NDArray

from robots.errors import InvalidParameter
from sim.ice.params import CurlingIce
from sim.params import MAX_SPEED_M_S
from sim.throw import MAX_SPIN_RAD_S

__all__ = ["FreeGlide", "TABLE_INTERVALS"]

_V_LOW_M_S = 1e-7
"""Lowest table speed [m/s]; below it the series of the module docstring."""

TABLE_INTERVALS = 8192
"""Intervals of the tables, uniform in ln v (the default of :class:`FreeGlide`)."""

_GAUSS_NODES = 8
"""Gauss-Legendre nodes per table interval."""

_SERIES_BELOW = 0.1
"""K, M and N use their Taylor series (16 terms, error < 1e-17) below this argument."""

_SERIES_TERMS = 16

_NEWTON_STEPS = 4
"""Newton steps after the table's guess of a speed from a time or a distance: its relative
error (below 7e-7) squares at each step, to about 2e-15 after one and rounding after two; the
last two settle the final bit as they always have (a contact found on a speed one bit off can
move a stone of a crowded house by 1e-9 m after a chain of impacts)."""

_SPIN_NEWTON_STEPS = 4
"""Newton steps after the table's guess of a speed from a spin decay."""

_K_SERIES = np.array([(-1.0) ** n / (n + 1) for n in range(_SERIES_TERMS)])
_M_SERIES = np.array([(-1.0) ** n / (n + 2) for n in range(_SERIES_TERMS)])
_N_SERIES = np.array([(-1.0) ** n / (n + 3) for n in range(_SERIES_TERMS)])


def _horner(x: NDArray, coefficients: NDArray) -> NDArray:
    """``sum_n coefficients[n] x**n`` by Horner's rule."""
    out = np.full_like(x, coefficients[-1])
    for c in coefficients[-2::-1]:
        out *= x
        out += c
    return out


class _Estrin(NamedTuple):
    """Series of 16 coefficients each, split for Estrin's scheme (:func:`_powers_sum`): the
    first coefficients (n,), the even and the odd ones (n, 8, 1)."""

    lead: NDArray
    even: NDArray
    odd: NDArray


def _estrin(*series: NDArray) -> _Estrin:
    coefficients = np.stack(series)
    return _Estrin(
        coefficients[:, 0].copy(),
        np.ascontiguousarray(coefficients[:, 0::2, None]),
        np.ascontiguousarray(coefficients[:, 1::2, None]),
    )


def _powers_sum(x: NDArray, series: _Estrin) -> list[NDArray]:
    """``sum_n s[n] x**n`` for each of the ``series`` at ``x`` (1-D, 0 <= x < 0.1), by
    Estrin's scheme for all of them at once: pairs ``s[2i] + s[2i+1] x``, then pairs of
    those with ``x**2``, ``x**4`` and ``x**8`` (a few array operations whatever the number of
    terms; each element's value is its own arithmetic, so it does not depend on the array
    it is computed in; the terms fall by a factor of 10 or more, so each sum is good to
    about one unit of rounding)."""
    where = np.flatnonzero(x)
    if where.size < x.size // 2:
        # Mostly x = 0 (a glide's rest): there every sum is its first coefficient, as the
        # scheme gives it exactly.
        out = [np.full(x.size, c) for c in series.lead]
        for full, part in zip(out, _powers_sum(np.take(x, where), series), strict=True):
            np.put(full, where, part)
        return out
    value = series.even + series.odd * x
    power = x
    while value.shape[1] > 1:
        power = power * power
        value = value[:, 0::2] + value[:, 1::2] * power
    return list(value[:, 0])


def _series_or_direct(x: NDArray, coefficients: NDArray, direct) -> NDArray:
    """``direct(x)`` for ``x >= 0.1``, the power series ``coefficients`` below (x >= 0)."""
    out = np.empty_like(x)
    small = x < _SERIES_BELOW
    if small.all():
        return _horner(x, coefficients)
    if small.any():
        out[small] = _horner(x[small], coefficients)
        big = ~small
        out[big] = direct(x[big])
        return out
    return direct(x)


def _series_pair(x: NDArray, pair: _Estrin, direct) -> tuple[NDArray, NDArray]:
    """Two of :func:`_k`, :func:`_m`, :func:`_n` at once (the same values): ``direct(x)``
    (both, sharing one logarithm) for ``x >= 0.1``, the two series of ``pair`` below
    (:func:`_powers_sum`)."""
    small = x < _SERIES_BELOW
    if not small.any():
        return direct(x)
    flat = x.ravel()
    if small.all():
        a, b = _powers_sum(flat, pair)
        return a.reshape(x.shape), b.reshape(x.shape)
    # The direct form everywhere (the series' arguments moved to 1, where it is finite),
    # then the series where it belongs.
    a, b = direct(np.where(small, 1.0, x))
    where = np.flatnonzero(small)
    low_a, low_b = _powers_sum(np.take(flat, where), pair)
    np.put(a, where, low_a)
    np.put(b, where, low_b)
    return a, b


_KM_ESTRIN = _estrin(_K_SERIES, _M_SERIES)
_MN_ESTRIN = _estrin(_M_SERIES, _N_SERIES)


def _km_direct(z: NDArray) -> tuple[NDArray, NDArray]:
    log = np.log1p(z)
    return log / z, (z - log) / (z * z)


def _mn_direct(z: NDArray) -> tuple[NDArray, NDArray]:
    log = np.log1p(z)
    return (z - log) / (z * z), (log - z + 0.5 * z * z) / z**3


def _k(x: NDArray) -> NDArray:
    return _series_or_direct(x, _K_SERIES, lambda z: np.log1p(z) / z)


def _m(x: NDArray) -> NDArray:
    return _series_or_direct(x, _M_SERIES, lambda z: (z - np.log1p(z)) / (z * z))


def _n(x: NDArray) -> NDArray:
    return _series_or_direct(x, _N_SERIES, lambda z: (np.log1p(z) - z + 0.5 * z * z) / z**3)


@dataclass(frozen=True, eq=False)
class _Laws:
    """The ice's constants and the closed forms of the module docstring (arrays of speeds)."""

    g: float
    a: float
    b: float
    c: float
    k: float
    p: float
    q: float
    v_min: float

    @property
    def big_a(self) -> float:
        return self.a + self.b * self.c

    @property
    def constant(self) -> bool:
        """True for a constant friction ``f = g c`` (``a = 0``): then ``T(v) = v / f`` and
        ``S(v) = v**2 / (2 f)``, the limits of the closed forms, without the series."""
        return self.a == 0.0

    def decel(self, v: NDArray) -> NDArray:
        return self.g * (self.a / (v + self.b) + self.c)

    def time(self, v: NDArray) -> NDArray:
        if self.constant:
            return v / (self.g * self.c)
        big_a = self.big_a
        x = (self.c / big_a) * v
        k, m = _series_pair(x, _KM_ESTRIN, _km_direct)
        return v * (v * m + self.b * k) / (self.g * big_a)

    def distance(self, v: NDArray) -> NDArray:
        if self.constant:
            return v * v / (2.0 * self.g * self.c)
        big_a = self.big_a
        x = (self.c / big_a) * v
        m, n = _series_pair(x, _MN_ESTRIN, _mn_direct)
        return v * v * (v * n + self.b * m) / (self.g * big_a)

    @functools.cached_property
    def time_at_v_min(self) -> float:
        """``T(v_min)`` [s] (the spin decay's part below ``v_min`` for every speed above it)."""
        return float(self.time(np.array([self.v_min]))[0])

    def spin_decay(self, v: NDArray) -> NDArray:
        vm, big_a = self.v_min, self.big_a
        # q T(min(v, v_min)) / v_min, with T(v_min) once for the speeds above it.
        out = np.full(v.shape, (self.q / vm) * self.time_at_v_min)
        slow = v < vm
        if slow.any():
            out[slow] = (self.q / vm) * self.time(v[slow])
        above = v > vm
        if above.any():
            va = v[above]
            rate = (self.b / big_a) * np.log(va / vm)
            if not self.constant:  # the friction's a-term (nothing at a = 0)
                den = big_a + self.c * vm
                log_term = (va - vm) * _k(self.c * (va - vm) / den) / den
                rate = (self.a / big_a) * log_term + rate
            out[above] += (self.q / self.g) * rate
        return out

    def heading_series(self, v: NDArray) -> NDArray:
        big_a, p = self.big_a, self.p
        e0, e1 = self.b / big_a, self.a / big_a**2
        return (self.k / self.g) * v ** (1.0 - p) * (e0 / (1.0 - p) + e1 * v / (2.0 - p))

    def deviation_series(self, v: NDArray) -> NDArray:
        big_a, p = self.big_a, self.p
        e0 = self.b / big_a
        lateral = self.k * e0 * e0 * v ** (3.0 - p) / (self.g**2 * (1.0 - p) * (3.0 - p))
        return -1j * lateral

    def rotation_series(self, v: NDArray) -> NDArray:
        # Exact below v_min, where D = q T / v_min; a bound of the order of 1e-20 rad above.
        return 0.5 * self.spin_decay(v) * self.time(v)


@functools.cache
def _gauss_rule() -> tuple[NDArray, NDArray, NDArray]:
    """Gauss-Legendre nodes and weights on [-1, 1] and their integration matrix."""
    nodes, weights = legendre.leggauss(_GAUSS_NODES)
    return nodes, weights, _integration_matrix(nodes)


def _integration_matrix(nodes: NDArray) -> NDArray:
    """``Q`` with ``int_{-1}^{nodes[i]} g = sum_l Q[i, l] g(nodes[l])`` for polynomials g of
    degree < len(nodes) (the spectral integration matrix of the nodes)."""
    m = nodes.size
    vander = legendre.legvander(nodes, m - 1)
    integrals = np.empty((m, m))
    for n in range(m):
        unit = np.zeros(m)
        unit[n] = 1.0
        integrals[:, n] = legendre.legval(nodes, legendre.legint(unit, lbnd=-1.0))
    return integrals @ np.linalg.inv(vander)


def _hermite_coefficients(values: NDArray, slopes: NDArray, h: float) -> NDArray:
    """Per-interval cubic coefficients (N, 4) in the local ``t in [0, 1]`` of a cubic Hermite
    interpolant of node ``values`` (N + 1) with derivatives ``slopes`` (per unit of y)."""
    y0, y1 = values[:-1], values[1:]
    d0, d1 = h * slopes[:-1], h * slopes[1:]
    return np.stack([y0, d0, 3.0 * (y1 - y0) - 2.0 * d0 - d1, 2.0 * (y0 - y1) + d0 + d1], axis=1)


def _cumulative(increments: NDArray, start: complex) -> NDArray:
    """``start`` followed by the running sums of ``increments``, summed in extended precision."""
    if np.iscomplexobj(increments):
        return _cumulative(increments.real, start.real) + 1j * _cumulative(
            increments.imag, start.imag
        )
    first = float(start.real)
    sums = np.cumsum(increments.astype(np.longdouble)) + np.longdouble(first)
    return np.concatenate([[first], sums.astype(float)])


@dataclass(frozen=True, eq=False)
class _Tables:
    laws: _Laws
    intervals: int
    y_low: float
    h: float
    heading: NDArray
    deviation: NDArray
    node_speeds: NDArray
    node_times: NDArray
    node_spin_decay: NDArray

    @functools.cached_property
    def rotation(self) -> NDArray:
        """The table of ``G`` (built on first use: only the stone's own turning needs it)."""
        laws, h = self.laws, self.h
        gauss, weights, _ = _gauss_rule()
        v_gauss = np.exp(
            self.y_low + h * np.arange(self.intervals)[:, None] + 0.5 * h * (gauss[None, :] + 1.0)
        )
        f_gauss = laws.decel(v_gauss)
        dg_gauss = v_gauss * laws.spin_decay(v_gauss.ravel()).reshape(v_gauss.shape) / f_gauss
        start = complex(laws.rotation_series(np.array([_V_LOW_M_S]))[0])
        rotation = _cumulative(0.5 * h * (dg_gauss @ weights), start)
        v_nodes = self.node_speeds
        slopes = v_nodes * self.node_spin_decay / laws.decel(v_nodes)
        return _hermite_coefficients(rotation, slopes, h)

    def _local(self, v: NDArray) -> tuple[NDArray, NDArray]:
        s = (np.log(v) - self.y_low) / self.h
        j = np.clip(np.floor(s), 0, self.intervals - 1).astype(np.intp)
        return j, s - j

    def _read(self, coefficients: NDArray, v: NDArray, series) -> NDArray:
        """The table ``coefficients`` at speeds ``v`` >= 0 (series below the table)."""
        low = v <= _V_LOW_M_S
        if low.all():
            return series(v)
        j, t = self._local(np.where(low, 1.0, v))
        c = coefficients[j]
        out = c[:, 0] + t * (c[:, 1] + t * (c[:, 2] + t * c[:, 3]))
        if low.any():
            out[low] = series(v[low])
        return out

    def heading_to_rest(self, v: NDArray) -> NDArray:
        return self._read(self.heading, v, self.laws.heading_series)

    @functools.cached_property
    def packed(self) -> NDArray:
        """The heading and deviation tables side by side, (N, 12): per interval the cubic
        coefficients of ``H``, of the deviation's real part and of its imaginary part (one
        gather of contiguous rows reads all)."""
        return np.ascontiguousarray(
            np.concatenate([self.heading, self.deviation.real, self.deviation.imag], axis=1)
        )

    def heading_and_displacement(self, v: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """``H(v)`` and the real and imaginary parts of ``F(v)`` at speeds ``v`` >= 0 [m/s] of
        any shape: the values of :meth:`heading_to_rest` and :meth:`displacement_to_rest`,
        locating ``v`` in the tables once and reading them in one gather."""
        if not v.any():  # at rest: all three are 0
            return np.zeros_like(v), np.zeros_like(v), np.zeros_like(v)
        low = v <= _V_LOW_M_S
        laws = self.laws
        distance = laws.distance(v)
        if low.all():
            deviation = laws.deviation_series(v)
            return laws.heading_series(v), distance + deviation.real, deviation.imag
        j, t = self._local(np.where(low, 1.0, v))
        c = np.take(self.packed, j, axis=0)
        heading, along, across = (
            c[..., n] + t * (c[..., n + 1] + t * (c[..., n + 2] + t * c[..., n + 3]))
            for n in (0, 4, 8)
        )
        if low.any():
            heading[low] = laws.heading_series(v[low])
            deviation = laws.deviation_series(v[low])
            along[low], across[low] = deviation.real, deviation.imag
        return heading, distance + along, across

    def displacement_to_rest(self, v: NDArray) -> NDArray:
        """``F(v) = S(v) + E(v)``: the closed-form distance and the tabulated deviation."""
        return self.laws.distance(v) + self._read(self.deviation, v, self.laws.deviation_series)

    def rotation_integral(self, v: NDArray) -> NDArray:
        return self._read(self.rotation, v, self.laws.rotation_series)

    def speed_at_time(self, tau: NDArray) -> NDArray:
        """The speed [m/s] whose time to rest is ``tau`` [s] (0 <= tau <= T(MAX_SPEED))."""
        laws = self.laws
        e0g = laws.decel(np.zeros(1))[0]
        if laws.constant:
            return np.where(tau > 0.0, e0g * tau, 0.0)
        log_tau = np.log(np.where(tau > 0.0, tau, 1.0))
        log_t, log_v = self.log_times
        guess = np.exp(np.interp(log_tau, log_t, log_v))
        v = np.where(tau < self.node_times[0], e0g * tau, guess)
        for _ in range(_NEWTON_STEPS):
            v = v - (laws.time(v) - tau) * laws.decel(v)
        return np.where(tau > 0.0, np.maximum(v, 0.0), 0.0)

    @functools.cached_property
    def log_times(self) -> tuple[NDArray, NDArray]:
        """``ln T`` and ``ln v`` at the table's nodes (for :meth:`speed_at_time`)."""
        return np.log(self.node_times), np.log(self.node_speeds)

    @functools.cached_property
    def log_distances(self) -> tuple[NDArray, NDArray]:
        """``ln S`` and ``ln v`` at the table's nodes (for :meth:`speed_at_distance`)."""
        return np.log(self.laws.distance(self.node_speeds)), np.log(self.node_speeds)

    def speed_at_distance(self, path: NDArray) -> NDArray:
        """The speed [m/s] whose distance to rest is ``path`` [m] (0 <= path <= S(MAX_SPEED)):
        from the tables' guess (``S ~ v**2 / (2 g mu(0))`` below the first node), Newton's
        method on ``S(v) = path`` with ``S'(v) = v / f(v)``."""
        laws = self.laws
        if laws.constant:
            return np.sqrt(2.0 * laws.decel(np.zeros(1))[0] * np.maximum(path, 0.0))
        log_s, log_v = self.log_distances
        log_path = np.log(np.where(path > 0.0, path, 1.0))
        guess = np.exp(np.interp(log_path, log_s, log_v))
        start = np.sqrt(2.0 * laws.decel(np.zeros(1))[0] * np.maximum(path, 0.0))
        v = np.where(log_path < log_s[0], start, guess)
        for _ in range(_NEWTON_STEPS):
            safe = np.maximum(v, 1e-300)
            v = np.maximum(v - (laws.distance(v) - path) * laws.decel(v) / safe, 0.0)
        return np.where(path > 0.0, v, 0.0)

    def speed_at_spin_decay(self, d: NDArray) -> NDArray:
        """The speed [m/s] with ``D(speed) = d`` [rad/s], for 0 < d <= D(MAX_SPEED), q > 0."""
        laws = self.laws
        d_min = (laws.q / laws.v_min) * laws.time(np.array([laws.v_min]))[0]
        out = np.empty_like(d)
        below = d <= d_min
        if below.any():
            out[below] = self.speed_at_time(d[below] * laws.v_min / laws.q)
        above = ~below
        if above.any():
            target = d[above]
            y = np.interp(target, self.node_spin_decay, np.log(self.node_speeds))
            y = np.maximum(y, math.log(laws.v_min))
            for _ in range(_SPIN_NEWTON_STEPS):
                v = np.exp(y)
                y = y - (laws.spin_decay(v) - target) * laws.decel(v) / laws.q
            out[above] = np.exp(y)
        return out


def _turn_minus_one(heading: NDArray) -> NDArray:
    """``exp(-i heading) - 1`` without cancellation at small headings."""
    half_sin = np.sin(0.5 * heading)
    return -2.0 * half_sin * half_sin - 1j * np.sin(heading)


@functools.lru_cache(maxsize=64)
def _tables(ice: CurlingIce, intervals: int = TABLE_INTERVALS) -> _Tables:
    """The tables of ``ice`` (module docstring) on ``intervals``, built once per ice."""
    laws = _Laws(
        g=ice.gravity_m_s2,
        a=ice.friction_a_m_s,
        b=ice.friction_b_m_s,
        c=ice.friction_c,
        k=ice.curl_gain,
        p=ice.curl_exponent,
        q=ice.spin_decay,
        v_min=ice.spin_decay_min_speed_m_s,
    )
    y_low, y_high = math.log(_V_LOW_M_S), math.log(MAX_SPEED_M_S)
    h = (y_high - y_low) / intervals
    y_nodes = y_low + h * np.arange(intervals + 1)
    y_nodes[-1] = y_high
    v_nodes = np.exp(y_nodes)
    gauss, weights, q_matrix = _gauss_rule()
    half = 0.5 * h
    v_gauss = np.exp(y_nodes[:-1, None] + half * (gauss[None, :] + 1.0))
    f_gauss = laws.decel(v_gauss)
    k, p = laws.k, laws.p

    dh_gauss = k * v_gauss ** (1.0 - p) / f_gauss
    v_low = np.array([_V_LOW_M_S])
    start_h, start_f = (
        complex(series(v_low)[0]) for series in (laws.heading_series, laws.deviation_series)
    )
    heading = _cumulative(half * (dh_gauss @ weights), start_h)
    h_gauss = heading[:-1, None] + half * (dh_gauss @ q_matrix.T)
    de_gauss = _turn_minus_one(h_gauss) * v_gauss * v_gauss / f_gauss
    deviation = _cumulative(half * (de_gauss @ weights), start_f)

    f_nodes = laws.decel(v_nodes)
    spin_decay_nodes = laws.spin_decay(v_nodes)
    return _Tables(
        laws=laws,
        intervals=intervals,
        y_low=y_low,
        h=h,
        heading=_hermite_coefficients(heading, k * v_nodes ** (1.0 - p) / f_nodes, h),
        deviation=_hermite_coefficients(
            deviation, _turn_minus_one(heading) * v_nodes * v_nodes / f_nodes, h
        ),
        node_speeds=v_nodes,
        node_times=laws.time(v_nodes),
        node_spin_decay=spin_decay_nodes,
    )


def _array(name: str, value: ArrayLike) -> NDArray:
    """``value`` as a float array; ``InvalidParameter`` naming ``name`` unless it is a real
    (integer or floating) array. Finiteness and ranges are the callers' checks."""
    if isinstance(value, str | bytes):
        raise InvalidParameter(name, value, "a finite real array")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as e:
        raise InvalidParameter(name, value, "a finite real array") from e
    if raw.dtype == object or raw.dtype.kind not in "iuf":
        raise InvalidParameter(name, value, "a finite real array")
    return raw.astype(float)


def _first_bad(arr: NDArray, bad: NDArray) -> float:
    return float(arr[bad].ravel()[0]) if bad.any() else float("nan")


def _positions(value: ArrayLike, name: str = "position") -> NDArray:
    arr = _array(name, value)
    if arr.ndim < 1 or arr.shape[-1] != 2:
        raise InvalidParameter(name, arr.shape, "an array of shape (..., 2)")
    bad = ~np.isfinite(arr)
    if bad.any():
        raise InvalidParameter(name, _first_bad(arr, bad), "finite [m]")
    return arr


def _velocities(value: ArrayLike, name: str = "velocity") -> NDArray:
    arr = _array(name, value)
    if arr.ndim < 1 or arr.shape[-1] != 2:
        raise InvalidParameter(name, arr.shape, "an array of shape (..., 2)")
    if not np.isfinite(arr).all():
        raise InvalidParameter(name, _first_bad(arr, ~np.isfinite(arr)), "finite")
    speed = np.hypot(arr[..., 0], arr[..., 1])
    if (speed > MAX_SPEED_M_S).any():
        raise InvalidParameter(
            name + " (speed)",
            _first_bad(speed, speed > MAX_SPEED_M_S),
            f"<= {MAX_SPEED_M_S:g} m/s (see sim.params.MAX_SPEED_M_S)",
        )
    return arr


def _spins(value: ArrayLike, name: str = "spin") -> NDArray:
    arr = _array(name, value)
    bad = ~np.isfinite(arr) | (np.abs(arr) > MAX_SPIN_RAD_S)
    if bad.any():
        bound = f"finite, |spin| <= {MAX_SPIN_RAD_S:g} rad/s (see sim.throw.MAX_SPIN_RAD_S)"
        raise InvalidParameter(name, _first_bad(arr, bad), bound)
    return arr


def _batch_shape(**shapes: tuple[int, ...]) -> tuple[int, ...]:
    """The batch shape the arguments' ``shapes`` broadcast to; InvalidParameter naming each
    argument's shape when they do not."""
    try:
        return np.broadcast_shapes(*shapes.values())
    except ValueError as error:
        given = ", ".join(f"{name} {shape}" for name, shape in shapes.items())
        raise InvalidParameter(
            ", ".join(shapes), f"batch shapes {given}", "batch shapes that broadcast together"
        ) from error


def _durations(value: ArrayLike, name: str = "t") -> NDArray:
    arr = _array(name, value)
    bad = np.isnan(arr) | (arr < 0.0)
    if bad.any():
        raise InvalidParameter(name, _first_bad(arr, bad), ">= 0 s")
    return arr


DECELERATION_RANGE_M_S2 = (0.005, 20.0)
"""The decelerations ``g mu(v)`` [m/s^2] of the ices a :class:`FreeGlide` takes: from a twelfth
of FCV1's least (0.063 at 10 m/s; a stone at 10 m/s would glide 10 km) to twice gravity's.
Below about 1e-4 m/s^2 the glide's closed forms (times and paths as differences of large
integrals) lose their accuracy: a glide on friction 1e-5 was metres off an integration of its
equations; at the floor it agrees with one to 2e-9 m over a minute of glide."""


def _check_glide_range(ice: CurlingIce) -> None:
    """Refuse an ice whose deceleration leaves :data:`DECELERATION_RANGE_M_S2` at a speed up
    to ``MAX_SPEED_M_S`` (mu(v) falls with the speed: its least at the top speed, its largest
    at rest)."""
    low, high = DECELERATION_RANGE_M_S2
    for speed in (MAX_SPEED_M_S, 0.0):
        decel = ice.deceleration(speed)
        if not low <= decel <= high:
            raise InvalidParameter(
                f"gravity_m_s2 * mu({speed:g} m/s) of the ice {ice.name!r}",
                decel,
                f"in [{low:g}, {high:g}] m/s^2 (the deceleration at every speed up to "
                f"{MAX_SPEED_M_S:g} m/s, where the glide's closed forms hold their accuracy; "
                "real ice is near 0.06-0.4)",
            )


class FreeGlide:
    """The exact free glide of stones on one :class:`CurlingIce` (module docstring).

    Every method is vectorised: positions ``(..., 2)`` [m] and velocities ``(..., 2)`` [m/s] in
    the sheet frame, spins ``(...)`` [rad/s] (counter-clockwise positive) and times ``(...)``
    [s] broadcast against each other. Building one costs about 10-20 ms the first time an ice
    is used (the tables are cached per ice), nothing afterwards.

    ``intervals`` sets the tables' resolution: the default 8192 is good to about 1e-10 m;
    1024 builds eight times faster and is good to about 4e-7 m (what a fit to observed tracks
    needs, :mod:`sim.ice.calibration`).

    Positions need only be finite: the glide does not depend on where it starts, and a glide
    may well end beyond ``MAX_COORDINATE_M`` (a 4 m/s stone on FCV1 slides 120 m), so its end
    state is always a valid start; the sheets check their own lines.

    Raises:
        InvalidParameter: ``ice`` is not a :class:`CurlingIce`; in the methods, a NaN or
            infinite input, an array of the wrong shape or type, a speed beyond
            ``MAX_SPEED_M_S``, a negative or NaN time.
    """

    __slots__ = ("ice", "_t")

    def __init__(self, ice: CurlingIce, *, intervals: int = TABLE_INTERVALS) -> None:
        if not isinstance(ice, CurlingIce):
            raise InvalidParameter("ice", type(ice).__name__, "a sim.ice.CurlingIce")
        if isinstance(intervals, bool) or not isinstance(intervals, int | np.integer):
            raise InvalidParameter("intervals", intervals, "an integer in [256, 65536]")
        if not 256 <= intervals <= 65536:
            raise InvalidParameter("intervals", intervals, "an integer in [256, 65536]")
        _check_glide_range(ice)
        self.ice = ice
        self._t = _tables(ice, int(intervals))

    def __repr__(self) -> str:
        return f"FreeGlide({self.ice.name!r})"

    # --- speed-only quantities -------------------------------------------------------------

    def distance_to_rest(self, velocity: ArrayLike) -> NDArray:
        """Path length [m] a stone of ``velocity (..., 2)`` [m/s] glides to rest, ``S(|v|)``."""
        v = _velocities(velocity)
        speed = np.hypot(v[..., 0], v[..., 1])
        return self._t.laws.distance(speed.ravel()).reshape(speed.shape)

    def spin_decay_to_rest(self, velocity: ArrayLike) -> NDArray:
        """Spin [rad/s] a stone of ``velocity (..., 2)`` [m/s] loses from its launch to rest if
        it keeps spinning, ``D(|v|)``; a smaller release spin stops before the stone does."""
        v = _velocities(velocity)
        speed = np.hypot(v[..., 0], v[..., 1])
        return self._t.laws.spin_decay(speed.ravel()).reshape(speed.shape)

    def rest_time(self, velocity: ArrayLike, spin: ArrayLike) -> NDArray:
        """Time [s] until each stone of ``velocity (..., 2)`` [m/s] and ``spin (...)`` [rad/s]
        stops sliding (0 if it is at rest); shape: the broadcast of the two batch shapes.

        The friction of this family does not depend on the spin; ``spin`` is checked and
        broadcast so that every method takes the same arguments.
        """
        v, w = _velocities(velocity), _spins(spin)
        shape = _batch_shape(velocity=v.shape[:-1], spin=w.shape)
        speed = np.broadcast_to(np.hypot(v[..., 0], v[..., 1]), shape)
        return self._t.laws.time(np.ascontiguousarray(speed).ravel()).reshape(shape)

    def time_at_speed(self, velocity: ArrayLike, speed: ArrayLike) -> NDArray:
        """Time [s] after the launch at ``velocity (..., 2)`` [m/s] at which the speed has
        fallen to ``speed (...)`` [m/s], ``T(|v|) - T(speed)``.

        Raises:
            InvalidParameter: ``speed`` NaN, negative or above the launch speed.
        """
        v, target = _velocities(velocity), _array("speed", speed)
        launch = np.hypot(v[..., 0], v[..., 1])
        shape = _batch_shape(velocity=launch.shape, speed=target.shape)
        launch, target = np.broadcast_to(launch, shape), np.broadcast_to(target, shape)
        bad = ~(target >= 0.0) | (target > launch)
        if bad.any():
            raise InvalidParameter("speed", _first_bad(target, bad), "in [0, launch speed] m/s")
        laws = self._t.laws
        out = laws.time(launch.ravel()) - laws.time(target.ravel())
        return out.reshape(launch.shape)

    def acceleration_bound(self, speed: ArrayLike) -> NDArray:
        """An upper bound [m/s^2] of the magnitude of the acceleration for the rest of a glide
        now at ``speed (...)`` [m/s]: ``hypot(g mu(0), k speed**(1 - p))``, since the friction
        ``g mu(u)`` is largest at rest and the curl's ``k u**(1 - p)`` at the highest speed."""
        u = _array("speed", speed)
        bad = ~(np.isfinite(u) & (u >= 0.0))
        if bad.any():
            raise InvalidParameter("speed", _first_bad(u, bad), "finite, >= 0 m/s")
        laws = self._t.laws
        return np.hypot(laws.g * (laws.a / laws.b + laws.c), laws.k * u ** (1.0 - laws.p))

    # --- the glide ----------------------------------------------------------------------------

    def state_at(
        self, position: ArrayLike, velocity: ArrayLike, spin: ArrayLike, t: ArrayLike
    ) -> tuple[NDArray, NDArray, NDArray]:
        """The state a time ``t`` after the launch state ``(position, velocity, spin)``.

        Args:
            position: Launch positions ``(..., 2)`` [m].
            velocity: Launch velocities ``(..., 2)`` [m/s].
            spin: Launch spins ``(...)`` [rad/s].
            t: Times since the launch ``(...)`` [s], >= 0 (``inf`` gives the rest state).

        Returns:
            Positions ``(B, 2)`` [m], velocities ``(B, 2)`` [m/s] and spins ``B`` [rad/s], with
            ``B`` the broadcast of the four batch shapes.
        """
        p, v = _positions(position), _velocities(velocity)
        w, t_arr = _spins(spin), _durations(t)
        shape = _batch_shape(
            position=p.shape[:-1], velocity=v.shape[:-1], spin=w.shape, t=t_arr.shape
        )
        p2, v2 = _flat2(p, shape), _flat2(v, shape)
        w1, t1 = _flat(w, shape), _flat(t_arr, shape)
        pos, vel, w_out = self._state(self._launch(p2, v2, w1), t1)
        return pos.reshape(shape + (2,)), vel.reshape(shape + (2,)), w_out.reshape(shape)

    def rest_position(self, position: ArrayLike, velocity: ArrayLike, spin: ArrayLike) -> NDArray:
        """Where each stone comes to rest, ``(B, 2)`` [m], from launch positions ``(..., 2)``
        [m], velocities ``(..., 2)`` [m/s] and spins ``(...)`` [rad/s]."""
        p, v, w = _positions(position), _velocities(velocity), _spins(spin)
        shape = _batch_shape(position=p.shape[:-1], velocity=v.shape[:-1], spin=w.shape)
        p2, v2, w1 = _flat2(p, shape), _flat2(v, shape), _flat(w, shape)
        launch = self._launch(p2, v2, w1)
        x, y, _, _ = self._at_speed(launch, np.zeros_like(launch.speed))
        return np.stack([x, y], axis=1).reshape(shape + (2,))

    def rotation_to_rest(self, velocity: ArrayLike, spin: ArrayLike) -> NDArray:
        """Angle [rad] (signed as the spin) the stone turns about its centre while it slides,
        from the launch ``velocity (..., 2)`` [m/s] and ``spin (...)`` [rad/s] to rest; divide
        by 2 pi for the number of turns. A spin left at rest is not counted."""
        v, w = _velocities(velocity), _spins(spin)
        shape = _batch_shape(velocity=v.shape[:-1], spin=w.shape)
        v2, w1 = _flat2(v, shape), _flat(w, shape)
        tables, laws = self._t, self._t.laws
        launch = np.hypot(v2[:, 0], v2[:, 1])
        spin_mag = np.abs(w1)
        decay0 = laws.spin_decay(launch)
        stop = self._spin_stop_speed(launch, spin_mag, decay0, np.sign(w1))
        t_spinning = laws.time(launch) - laws.time(stop)
        angle = (spin_mag - decay0) * t_spinning + (
            tables.rotation_integral(launch) - tables.rotation_integral(stop)
        )
        return (np.sign(w1) * np.maximum(angle, 0.0)).reshape(shape)

    # --- internals ----------------------------------------------------------------------------

    def _spin_stop_speed(
        self, launch: NDArray, spin_mag: NDArray, decay0: NDArray, sign: NDArray
    ) -> NDArray:
        """``u*``: the launch speed without spin, 0 if the spin outlasts the glide."""
        excess = decay0 - spin_mag
        stop = np.where(sign == 0.0, launch, 0.0)
        stops = (sign != 0.0) & (excess > 0.0)
        if stops.any():
            stop[stops] = np.minimum(self._t.speed_at_spin_decay(excess[stops]), launch[stops])
        return stop

    # --- unchecked paths: flat arrays, valid by the caller's checks (sim.ice.dynamics) -------

    def _checked(
        self, position: ArrayLike, velocity: ArrayLike, spin: ArrayLike
    ) -> tuple[NDArray, NDArray, NDArray, tuple[int, ...]]:
        """``position``, ``velocity`` and ``spin`` checked as :meth:`state_at` checks them and
        broadcast flat: (B, 2), (B, 2), (B,), with the broadcast batch shape."""
        p, v, w = _positions(position), _velocities(velocity), _spins(spin)
        shape = _batch_shape(position=p.shape[:-1], velocity=v.shape[:-1], spin=w.shape)
        return _flat2(p, shape), _flat2(v, shape), _flat(w, shape), shape

    def _launch(self, p: NDArray, v: NDArray, w: NDArray) -> _Launch:
        """The launch record of glides from positions ``p`` (B, 2) [m], velocities ``v``
        (B, 2) [m/s] and spins ``w`` (B,) [rad/s], unchecked (finite, speeds in range)."""
        tables, laws = self._t, self._t.laws
        launch = np.hypot(v[:, 0], v[:, 1])
        moving = launch > 0.0
        safe = np.where(moving, launch, 1.0)
        c0 = np.where(moving, v[:, 0] / safe, 1.0)
        s0 = np.where(moving, v[:, 1] / safe, 0.0)
        sign = np.sign(w)
        spin_mag = np.abs(w)
        decay0 = laws.spin_decay(launch)
        stop = self._spin_stop_speed(launch, spin_mag, decay0, sign)
        h0, f_along, f_across = tables.heading_and_displacement(launch)
        cos_h, sin_h = np.cos(h0), np.sin(h0)
        # The turning part, which is all done once the speed is below u*: H and F at u*, which
        # are those at the launch without spin and 0 when the spin outlasts the glide.
        h_stop, f_stop, g_stop = np.zeros_like(h0), np.zeros_like(h0), np.zeros_like(h0)
        same = stop == launch
        h_stop[same], f_stop[same], g_stop[same] = h0[same], f_along[same], f_across[same]
        between = ~same & (stop > 0.0)
        if between.any():
            h_stop[between], f_stop[between], g_stop[between] = tables.heading_and_displacement(
                stop[between]
            )
        turned = h0 - h_stop
        rest_x, rest_y = f_along - f_stop, f_across - g_stop
        return _Launch(
            p[:, 0], p[:, 1], c0, s0, sign, spin_mag, launch, laws.time(launch), decay0, stop,
            h0, cos_h, sin_h, f_along, f_across, laws.distance(stop),
            cos_h * rest_x - sin_h * rest_y, cos_h * rest_y + sin_h * rest_x,
            np.cos(turned), np.sin(turned),
        )  # fmt: skip

    def _at_speed(self, launch: _Launch, end: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """Position (x, y) [m] and velocity (vx, vy) [m/s], each (B,), of the glides of
        ``launch`` where their speed has fallen to ``end`` (B,) [m/s] (0 <= end <= launch
        speed): the displacement of the module docstring, a turning part down to
        ``max(end, u*)`` and a straight part below ``u*``. The launch's arrays may instead be
        (B, 1) against ``end`` (B, K): then every result is (B, K)."""
        below = end < launch.stop
        turning = (launch.heading, launch.along, launch.across, launch.turn_cos, launch.turn_sin)
        straight = (
            launch.straight, launch.stop_along, launch.stop_across, launch.stop_cos,
            launch.stop_sin,
        )  # fmt: skip
        if below.all():
            along, across, cos_t, sin_t = self._straight_part(*straight, end)
        elif not below.any():
            along, across, cos_t, sin_t = self._turning_part(*turning, end)
        else:
            # Each part on its own cells (np.take and np.put on flat indices: the fast paths),
            # the launch's values read from each cell's glide.
            flat = below.ravel()
            low_at, high_at = np.flatnonzero(flat), np.flatnonzero(~flat)
            per = end.shape[1] if end.ndim == 2 else 1
            low = [np.take(a.ravel(), low_at // per) for a in straight]
            high = [np.take(a.ravel(), high_at // per) for a in turning]
            parts = [np.empty(end.size) for _ in range(4)]
            for out, a, b in zip(
                parts,
                self._straight_part(low[0], low[1], low[2], low[3], low[4], end.flat[low_at]),
                self._turning_part(high[0], high[1], high[2], high[3], high[4], end.flat[high_at]),
                strict=True,
            ):
                np.put(out, low_at, a)
                np.put(out, high_at, b)
            along, across, cos_t, sin_t = (part.reshape(end.shape) for part in parts)
        return self._placed(launch, end, (along, across, cos_t, sin_t))

    def _at_launch_speed(
        self, launch: _Launch, end: NDArray
    ) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """:meth:`_at_speed` where ``end`` is each glide's launch speed (never below u*, so
        the turning part): a turning part of no travel, whose turn and displacement are +0
        exactly (``H`` and ``F`` read at the launch speed again are the launch's own), with
        the same arithmetic and without the tables."""
        zero = np.zeros(end.shape)
        cos_h, sin_h = launch.turn_cos, launch.turn_sin
        along, across = cos_h * zero - sin_h * zero, cos_h * zero + sin_h * zero
        return self._placed(launch, end, (along, across, np.ones(end.shape), zero))

    def _placed(
        self, launch: _Launch, end: NDArray, part: tuple[NDArray, NDArray, NDArray, NDArray]
    ) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """Positions and velocities of the glides of ``launch`` at speeds ``end`` from the
        displacement (along, across) in the launch frame and the cosine and sine of the turn
        (``part``, :meth:`_turning_part` or :meth:`_straight_part`)."""
        along, across, cos_t, sin_t = part
        c0, s0, sign = launch.c0, launch.s0, launch.sign
        dx, dy = along, sign * across
        x = launch.x + (c0 * dx - s0 * dy)
        y = launch.y + (s0 * dx + c0 * dy)
        sin_t = sign * sin_t
        vx = end * (c0 * cos_t - s0 * sin_t)
        vy = end * (s0 * cos_t + c0 * sin_t)
        return x, y, vx, vy

    def _rest_xy(self, launch: _Launch) -> tuple[NDArray, NDArray]:
        """The rest positions x, y [m] (B,) of the glides of ``launch``: :meth:`_at_speed` at
        speed 0, which is always below or at ``u*`` (the straight part to rest is nothing
        where the spin outlasts the glide), so the straight part gives it alone."""
        end = np.zeros_like(launch.speed)
        along, across, _, _ = self._straight_part(
            launch.straight, launch.stop_along, launch.stop_across, launch.stop_cos,
            launch.stop_sin, end,
        )  # fmt: skip
        c0, s0, dy = launch.c0, launch.s0, launch.sign * across
        return launch.x + (c0 * along - s0 * dy), launch.y + (s0 * along + c0 * dy)

    def _turning_part(
        self,
        heading: NDArray,
        along: NDArray,
        across: NDArray,
        cos_h: NDArray,
        sin_h: NDArray,
        end: NDArray,
    ) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """The displacement in the launch frame (along, across) [m] and the cosine and sine of
        the turn, at speeds ``end`` >= u*: ``exp(i H(V)) (F(V) - F(end))`` and
        ``H(V) - H(end)``, in real arithmetic (every operation correctly rounded, so a glide's
        state does not depend on the array it is computed in); from the launch's ``H(V)``,
        ``F(V)`` (``along``, ``across``) and the cosine and sine of ``H(V)``."""
        h_end, f_along, f_across = self._t.heading_and_displacement(end)
        turned = heading - h_end
        rest_x, rest_y = along - f_along, across - f_across
        return (
            cos_h * rest_x - sin_h * rest_y,
            cos_h * rest_y + sin_h * rest_x,
            np.cos(turned),
            np.sin(turned),
        )

    def _straight_part(
        self,
        straight: NDArray,
        stop_along: NDArray,
        stop_across: NDArray,
        cos_t: NDArray,
        sin_t: NDArray,
        end: NDArray,
    ) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """:meth:`_turning_part` at speeds ``end`` < u*: the turning part to u* and the
        straight part ``exp(i (H(V) - H(u*))) (S(u*) - S(end))``, from the launch's ``S(u*)``,
        turning part and turn at u*."""
        rest = straight - self._t.laws.distance(end)
        return (
            stop_along + cos_t * rest,
            stop_across + sin_t * rest,
            np.broadcast_to(cos_t, end.shape),
            np.broadcast_to(sin_t, end.shape),
        )

    def _end_speed(self, launch: _Launch, t: NDArray) -> NDArray:
        """Speed [m/s] (B,) of the glides of ``launch`` a time ``t`` (B,) [s] >= 0 after it."""
        remaining = launch.rest - t
        end = np.zeros_like(remaining)
        moving = remaining > 0.0
        if moving.any():
            end[moving] = self._t.speed_at_time(remaining[moving])
        return end

    def _state(self, launch: _Launch, t: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """Position (B, 2) [m], velocity (B, 2) [m/s] and spin (B,) [rad/s] of the glides of
        ``launch`` a time ``t`` (B,) [s] >= 0 after it (what :meth:`state_at` returns)."""
        laws = self._t.laws
        remaining = launch.rest - t
        end = self._end_speed(launch, t)
        x, y, vx, vy = self._at_speed(launch, end)
        sign, spin_mag, decay0 = launch.sign, launch.spin, launch.decay
        moving = remaining > 0.0
        spin_end = sign * np.maximum(spin_mag - decay0 + laws.spin_decay(end), 0.0)
        # After rest a remaining spin decays at q / v_min until it stops.
        still_spinning = (
            spin_mag - decay0 + np.where(moving, 0.0, remaining) * (laws.q / laws.v_min)
        )
        w_out = np.where(moving, spin_end, sign * np.maximum(still_spinning, 0.0))
        return np.stack([x, y], axis=1), np.stack([vx, vy], axis=1), w_out

    def _deceleration(self, speed: NDArray) -> NDArray:
        """``f(v) = g mu(v)`` [m/s^2] at ``speed`` [m/s], unchecked."""
        return self._t.laws.decel(speed)

    def _acceleration_bound(self, speed: NDArray) -> NDArray:
        """:meth:`acceleration_bound`, unchecked."""
        laws = self._t.laws
        return np.hypot(laws.g * (laws.a / laws.b + laws.c), laws.k * speed ** (1.0 - laws.p))

    def _approach_bound(
        self,
        speed: NDArray,
        cosine: NDArray,
        side: NDArray,
        sign: NDArray,
        closing: NDArray,
        terms: _ApproachTerms | None = None,
    ) -> tuple[NDArray, NDArray]:
        """For glides now at ``speed`` [m/s] (> 0) with spin signs ``sign`` whose heading
        ``u_hat`` makes the angle ``theta`` with a fixed unit direction ``d`` (``cosine`` =
        d . u_hat, ``side`` = ``sign (d x u_hat)``): a bound ``B`` [m/s^2] with
        ``-d . a >= -B`` (``B`` may be negative) and the time [s] for which it holds, fitted
        to ``closing`` [s], an estimate of the step it is for.

        The acceleration is the friction ``-f u_hat`` and the curl ``c w_hat``, ``w_hat`` the
        heading turned a quarter turn towards the spin, so ``-d . a = f cos(beta) +
        c sin(beta)`` with ``beta = sign theta`` (cos beta = ``cosine``, sin beta = ``side``).
        The heading only turns towards the spin, so ``beta`` grows, by at most ``turn`` while
        the speed stays above half its value (``turn``: the largest yaw rate
        ``k (speed / 2)**-p`` over 1.5 ``closing``, within [1e-4, 0.5] rad; the time is the
        smaller of ``turn`` over that yaw rate and the speed lost at the largest friction);
        then ``f`` lies between ``f(speed)`` and ``f(speed / 2)`` and ``c`` between 0 (once the
        spin has stopped) and ``k speed**(1 - p)``. So the friction term is at least the
        least cosine over [beta, beta + turn] (an end's, or -1 across pi) times the smallest
        friction if it is positive, the largest if not, and the curl term at least ``c``
        times the least sine there (an end's, or -1 across -pi/2) when that is negative.
        Without spin nothing turns: the bound is the friction's alone. ``terms`` are
        :meth:`_approach_terms` of ``speed`` and ``sign`` when a caller has them already.
        """
        least, most, yaw, curl_most, slowing = (
            self._approach_terms(speed, sign) if terms is None else terms
        )
        spins = sign != 0.0
        turn = np.where(spins, np.clip(1.5 * yaw * closing, 1e-4, 0.5), 0.0)
        beta = np.arctan2(side, cosine)
        end = beta + turn
        # beta <= pi always (arctan2): the turn crosses pi where it ends beyond it.
        cos_low = np.where(end >= np.pi, -1.0, np.minimum(cosine, np.cos(end)))
        half = -0.5 * np.pi
        sin_low = np.where((beta <= half) & (end >= half), -1.0, np.minimum(side, np.sin(end)))
        along = np.where(cos_low >= 0.0, least, most) * cos_low
        curl = curl_most * np.minimum(sin_low, 0.0)
        longest = np.where(spins, np.minimum(turn / yaw, slowing), slowing)
        return -(along + curl), longest

    def _approach_terms(self, speed: NDArray, sign: NDArray) -> _ApproachTerms:
        """The parts of :meth:`_approach_bound` that depend on the speed and the spin sign
        alone (shared by the bounds of one glide along several directions)."""
        laws = self._t.laws
        low = 0.5 * speed
        least, most = laws.decel(speed), laws.decel(low)
        power = speed**-laws.p
        yaw = np.maximum((laws.k * 2.0**laws.p) * power, 1e-300)
        curl_most = np.where(sign != 0.0, laws.k * speed * power, 0.0)
        return _ApproachTerms(least, most, yaw, curl_most, (speed - low) / most)

    def _speed_at_distance(self, path: NDArray) -> NDArray:
        """The speed [m/s] whose distance to rest is ``path`` [m], unchecked."""
        return self._t.speed_at_distance(path)

    def _time_to_rest(self, speed: NDArray) -> NDArray:
        """``T(v)`` [s] at ``speed`` [m/s] >= 0 (the glide's time from that speed to rest)."""
        return self._t.laws.time(speed)

    def _distance_to_rest(self, speed: NDArray) -> NDArray:
        """``S(v)`` [m] at ``speed`` [m/s] >= 0 (the path length from that speed to rest)."""
        return self._t.laws.distance(speed)

    @property
    def _intervals(self) -> int:
        """The tables' number of intervals (their resolution)."""
        return self._t.intervals


class _ApproachTerms(NamedTuple):
    """The speed's parts of :meth:`FreeGlide._approach_bound`: the friction at the speed and
    at half of it [m/s^2], the largest yaw rate [rad/s], the largest curl acceleration
    [m/s^2] (0 without spin) and the time [s] to lose half the speed at the largest
    friction."""

    least: NDArray
    most: NDArray
    yaw: NDArray
    curl_most: NDArray
    slowing: NDArray


class _Launch(NamedTuple):
    """What a glide's state at any later speed needs from its launch, for B glides (flat (B,)
    arrays): computed once by :meth:`FreeGlide._launch`, read by :meth:`FreeGlide._at_speed`.

    Attributes:
        x, y: Launch position [m].
        c0, s0: Cosine and sine of the launch heading.
        sign: ``sgn(w0)``; spin: ``|w0|`` [rad/s].
        speed: Launch speed ``V`` [m/s]; rest: ``T(V)`` [s]; decay: ``D(V)`` [rad/s].
        stop: ``u*`` [m/s], the speed at which the spin stops (module docstring).
        heading: ``H(V)`` [rad]; turn_cos, turn_sin: its cosine and sine.
        along, across: The real and imaginary parts of ``F(V)`` [m].
        straight: ``S(u*)`` [m].
        stop_along, stop_across: The turning part of the displacement in the launch frame,
            ``exp(i H(V)) (F(V) - F(u*))`` [m] (real and imaginary parts).
        stop_cos, stop_sin: The cosine and sine of the turn at u*, ``H(V) - H(u*)``.
    """

    x: NDArray
    y: NDArray
    c0: NDArray
    s0: NDArray
    sign: NDArray
    spin: NDArray
    speed: NDArray
    rest: NDArray
    decay: NDArray
    stop: NDArray
    heading: NDArray
    turn_cos: NDArray
    turn_sin: NDArray
    along: NDArray
    across: NDArray
    straight: NDArray
    stop_along: NDArray
    stop_across: NDArray
    stop_cos: NDArray
    stop_sin: NDArray

    def take(self, rows: NDArray) -> _Launch:
        """The glides ``rows`` (an index or boolean array; gathered by np.compress or
        np.take, the fast paths)."""
        if rows.dtype == bool:
            return _Launch(*(np.compress(rows, a) for a in self))
        return _Launch(*(np.take(a, rows) for a in self))


def _flat(arr: NDArray, shape: tuple[int, ...]) -> NDArray:
    return np.ascontiguousarray(np.broadcast_to(arr, shape)).ravel()


def _flat2(arr: NDArray, shape: tuple[int, ...]) -> NDArray:
    return np.ascontiguousarray(np.broadcast_to(arr, shape + (2,))).reshape(-1, 2)
