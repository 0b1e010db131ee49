"""Calibrating a :class:`~sim.ice.params.CurlingIce` from observed stone tracks.

A track is a stone's observed positions ``(T, 2)`` [m] in the sheet frame at times ``(T,)`` [s],
from any tracker, with noise, and what is known of its spin: its value at the first sample
[rad/s], or only its sign. :func:`calibrate` fits the ice's friction ``a, b, c`` and curl
``k, p, q`` (or the subset asked for; the others stay at the initial ice's values) by nonlinear
least squares (Levenberg-Marquardt, :func:`_levenberg_marquardt`, on the logarithms of the
positive parameters and a logistic of the curl exponent, so that every iterate is a valid ice)
on the residuals of the exact glide (:class:`~sim.ice.glide.FreeGlide`) evaluated at the
observed times. The residuals are the position errors, unweighted: for independent Gaussian
tracking noise of one size that is the maximum-likelihood fit.

Launch states are fitted. Each track's state at its first sample (position, speed, heading:
four unknowns) is fitted together with the ice, starting from a quadratic fit to its first
second of samples. Taking it from the first samples instead would put their noise into every
later residual (two samples 0.1 s apart with 5 mm of noise give the speed to 0.07 m/s, some 2 m
of a draw's length); fitting it costs four unknowns per track against two residuals per sample.

What the positions identify:

* ``a, b, c``: the speed falls at ``g (a / (v + b) + c)``, so ``c`` is set by the fast part of
  the tracks and ``a, b`` by the slowing below about ``4 b`` (0.25 m/s on FCV1): they are
  identifiable from tracks followed to rest. ``b`` only appears through ``a``: with ``a`` fixed
  at 0 it is not identifiable and may not be fitted.
* ``k, p``: the heading turns at ``k v**-p``; each track sweeps the speeds from its launch to
  rest, so even a few tracks identify both.
* ``q``: positions depend on the spin only through the speed at which it stops (the curl stops
  there), so ``q`` is identifiable only from tracks whose spin value is known and stops before
  rest. With only the sign known, a track's spin is taken to outlast the glide (it turns to the
  end), and such tracks say nothing about ``q``; fitting ``q`` needs at least one track with a
  known spin value.
* ``g`` and ``v_min`` are never fitted (``g`` only scales ``a, c``; ``v_min`` acts in the last
  millimetre).

Measured (tests/sim/test_ice_calibration.py, whose docstring has the spread over ten seeds):
a calibration session of 48 draws on FCV1 ice from the hog line (1.90-2.14 m/s, every one to
rest in play) with known spins of both signs (0.2-1.5 rad/s), tracked at 30 Hz to 1 s after
rest with 3 mm of noise, fitted from a start 15-30 % off: ``a, c, k, p, q`` come back with
standard errors of 0.02-0.1 %, ``b`` with 0.52 %, every one within 2 % (``b``: at most 1.2 %
over ten seeds). ``b`` is the weakly identified parameter: the speed scale of the friction's
rise below a few tenths of a metre per second shows only in the last seconds of each track,
where the stone moves a few centimetres, and its estimate is correlated with those of ``a``
and ``c`` (0.98); its standard error falls as the noise over the square root of the sampling
rate and of the number of tracks followed to rest (eight tracks at 20 Hz with 5 mm of noise,
five of them takeouts that leave the sheet, give it to 2.9 %).

Standard errors come from the Jacobian at the solution, ``s**2 (J^T J)**-1`` with ``s**2`` the
residual variance; a parameter the data do not determine gets an infinite one. The normal
matrix ``J^T J`` is formed and solved in blocks (each track's launch meets only the ice's
unknowns), so a fit's work grows linearly with its tracks and samples: the 48 tracks above
(35 000 samples, 198 unknowns) take a few seconds.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robots._validate import non_negative, refuse_first
from robots.errors import CurlbotError, InvalidParameter
from sim.ice.glide import FreeGlide
from sim.ice.params import FCV1_ICE, CurlingIce
from sim.params import MAX_SPEED_M_S, real

__all__ = [
    "Track",
    "CalibrationResult",
    "CalibrationFailed",
    "calibrate",
    "ICE_PARAMETERS",
    "MIN_SAMPLES_PER_TRACK",
    "track_from_glide",
]

ICE_PARAMETERS: tuple[str, ...] = (
    "friction_a_m_s",
    "friction_b_m_s",
    "friction_c",
    "curl_gain",
    "curl_exponent",
    "spin_decay",
)
"""The fields of :class:`CurlingIce` that :func:`calibrate` can fit, in this order."""

MIN_SAMPLES_PER_TRACK = 5
"""Fewest samples a track may have: its launch state has four unknowns."""

_P_MAX = 0.99
"""Largest curl exponent a fit may reach (the family needs p < 1)."""

_STEP = 1e-7
"""Finite-difference step of the Jacobian in the fit's unknowns (logarithms, mostly)."""

_FIT_INTERVALS = 1024
"""Table intervals of the glides of a fit: good to about 4e-7 m, a ten-thousandth of the
noise of a tracked position, and eight times faster to build than the default."""

_GUESS_WINDOW_S = 1.0
"""Span [s] of the first samples a launch state's starting guess is fitted to."""


class CalibrationFailed(CurlbotError, RuntimeError):
    """The least-squares fit of an ice did not converge.

    Attributes:
        status: The solver's status: 0, the evaluation budget spent (or no step reduced the
            cost); -1, the glide refused the start or a point of a Jacobian.
        reason: Its message.
        rms_m: Residual RMS [m] where it stopped.
        evaluations: Residual evaluations made.
    """

    def __init__(self, status: int, reason: str, rms_m: float, evaluations: int) -> None:
        self.status = status
        self.reason = reason
        self.rms_m = rms_m
        self.evaluations = evaluations
        super().__init__(
            f"ice calibration did not converge (status {status}: {reason}); residual RMS "
            f"{rms_m:.6g} m after {evaluations} evaluations"
        )


@dataclass(frozen=True, eq=False)
class Track:
    """One observed stone track.

    Attributes:
        times_s: Sample times ``(T,)`` [s], strictly increasing, T >= 5.
        positions_m: Observed centre positions ``(T, 2)`` [m] in the sheet frame.
        spin_rad_s: The spin [rad/s] at the first sample, if known (counter-clockwise +).
        spin_sign: Its sign (+1, -1 or 0), when only that is known; derived from
            ``spin_rad_s`` when that is given. Exactly one of the two must be given.

    Raises:
        InvalidParameter: arrays of the wrong shape, non-finite values, times not strictly
            increasing, fewer than 5 samples, or the spin given both or neither way.
    """

    times_s: NDArray
    positions_m: NDArray
    spin_rad_s: float | None = None
    spin_sign: int | None = None

    def __post_init__(self) -> None:
        times = _real_array("times_s", self.times_s)
        positions = _real_array("positions_m", self.positions_m)
        if times.ndim != 1:
            raise InvalidParameter("times_s", times.shape, "a 1-D array (T,)")
        if positions.shape != (times.size, 2):
            raise InvalidParameter("positions_m", positions.shape, f"shape ({times.size}, 2)")
        if times.size < MIN_SAMPLES_PER_TRACK:
            raise InvalidParameter(
                "times_s", times.size, f">= {MIN_SAMPLES_PER_TRACK} samples per track"
            )
        for name, arr in (("times_s", times), ("positions_m", positions)):
            refuse_first(name, arr, ~np.isfinite(arr), "finite samples")
        steps = np.diff(times)
        if not (steps > 0.0).all():
            k = int(np.argmax(~(steps > 0.0))) + 1
            raise InvalidParameter(
                f"times_s[{k}]",
                float(times[k]),
                f"strictly increasing times (> times_s[{k - 1}] = {float(times[k - 1]):g} s)",
            )
        if (self.spin_rad_s is None) == (self.spin_sign is None):
            raise InvalidParameter(
                "spin", (self.spin_rad_s, self.spin_sign), "exactly one of spin_rad_s, spin_sign"
            )
        if self.spin_rad_s is not None:
            spin = real("spin_rad_s", self.spin_rad_s)
            object.__setattr__(self, "spin_rad_s", spin)
            object.__setattr__(self, "spin_sign", int(np.sign(spin)))
        elif self.spin_sign not in (-1, 0, 1) or isinstance(self.spin_sign, bool):
            raise InvalidParameter("spin_sign", self.spin_sign, "-1, 0 or +1")
        times.setflags(write=False)
        positions.setflags(write=False)
        object.__setattr__(self, "times_s", times)
        object.__setattr__(self, "positions_m", positions)

    @property
    def spin_known(self) -> bool:
        """Whether the spin's value (not only its sign) is known."""
        return self.spin_rad_s is not None


@dataclass(frozen=True, eq=False)
class CalibrationResult:
    """What :func:`calibrate` found.

    Attributes:
        ice: The fitted ice (the initial one's values for the parameters not fitted).
        rms_m: Root mean square of the position residuals [m] (over both coordinates).
        standard_errors: Standard error of each fitted parameter, in its own unit (``inf`` for
            one the data do not determine).
        converged: Whether the solver met its tolerances (always True unless
            ``require_convergence=False`` was passed).
        fitted: Names of the fitted parameters.
        launch_states: Fitted state of each track at its first sample, ``(N, 4)``: x [m],
            y [m], speed [m/s], heading [rad].
        residuals_m: Position residuals of each track, ``(T_i, 2)`` [m], fitted minus observed.
        evaluations: Residual evaluations made.
        message: The solver's message.
    """

    ice: CurlingIce
    rms_m: float
    standard_errors: dict[str, float]
    converged: bool
    fitted: tuple[str, ...]
    launch_states: NDArray
    residuals_m: tuple[NDArray, ...]
    evaluations: int
    message: str


def _real_array(name: str, value: Any) -> NDArray:
    try:
        arr = np.array(value)
    except (TypeError, ValueError) as e:
        raise InvalidParameter(name, value, "a real array") from e
    if arr.dtype.kind not in "iuf":
        raise InvalidParameter(name, arr.dtype, "a real array")
    return arr.astype(float)


def _first_state(track: Track) -> tuple[float, float, float, float]:
    """x, y [m], vx, vy [m/s] at the first sample from a quadratic fit to the samples of the
    first second (at least the first five)."""
    t = track.times_s - track.times_s[0]
    n = max(MIN_SAMPLES_PER_TRACK, int(np.searchsorted(t, _GUESS_WINDOW_S, side="right")))
    t, xy = t[:n], track.positions_m[:n]
    scale = max(float(t[-1]), 1e-12)
    coeffs = np.polynomial.polynomial.polyfit(t / scale, xy, 2)
    x0, y0 = coeffs[0]
    vx, vy = coeffs[1] / scale
    return float(x0), float(y0), float(vx), float(vy)


def _launch_guess(track: Track) -> tuple[float, float, float, float]:
    """x, y [m], speed [m/s], heading [rad] at the first sample (:func:`_first_state`), the
    speed kept under ``MAX_SPEED_M_S``."""
    x0, y0, vx, vy = _first_state(track)
    speed = min(math.hypot(vx, vy), MAX_SPEED_M_S * 0.999)
    return x0, y0, float(speed), float(math.atan2(vy, vx))


def _check_track_speeds(tracks: Sequence[Track]) -> None:
    """Refuse a track whose first samples move faster than a stone can
    (``MAX_SPEED_M_S``, with a tenth for the noise): times in the wrong unit, or positions."""
    for i, track in enumerate(tracks):
        _, _, vx, vy = _first_state(track)
        speed = math.hypot(vx, vy)
        if not speed <= 1.1 * MAX_SPEED_M_S:
            raise InvalidParameter(
                f"tracks[{i}] (speed at its first samples)",
                speed,
                f"<= {MAX_SPEED_M_S:g} m/s, a stone's (times in s, positions in m?)",
            )


def _choose_fit(fit: Sequence[str] | None, initial: CurlingIce, tracks: Sequence[Track]):
    known = any(t.spin_known for t in tracks)
    if fit is None:
        names = [n for n in ICE_PARAMETERS if n != "spin_decay" or known]
        if initial.friction_a_m_s == 0.0:
            names = [n for n in names if n not in ("friction_a_m_s", "friction_b_m_s")]
        return tuple(names)
    if isinstance(fit, str):
        raise InvalidParameter("fit", fit, "a sequence of parameter names")
    names = list(dict.fromkeys(fit))
    if not names:
        raise InvalidParameter("fit", fit, "at least one of " + ", ".join(ICE_PARAMETERS))
    for name in names:
        if name not in ICE_PARAMETERS:
            raise InvalidParameter("fit", name, "one of " + ", ".join(ICE_PARAMETERS))
    if "friction_b_m_s" in names and "friction_a_m_s" not in names:
        if initial.friction_a_m_s == 0.0:
            raise InvalidParameter(
                "fit", "friction_b_m_s", "not fitted while friction_a_m_s is fixed at 0"
            )
    if "spin_decay" in names and not known:
        raise InvalidParameter(
            "fit", "spin_decay", "fitted only with a track whose spin value is known"
        )
    return tuple(n for n in ICE_PARAMETERS if n in names)


def calibrate(
    tracks: Sequence[Track],
    initial: CurlingIce = FCV1_ICE,
    *,
    fit: Sequence[str] | None = None,
    name: str = "calibrated",
    max_evaluations: int = 200,
    require_convergence: bool = True,
) -> CalibrationResult:
    """Fit an ice to observed ``tracks`` (module docstring).

    Args:
        tracks: The observed tracks (at least one).
        initial: The starting ice; its values are kept for the parameters not fitted. A fitted
            parameter must start inside its range (``> 0``; ``curl_exponent`` in (0, 0.99)).
        fit: Names of the parameters to fit (a subset of :data:`ICE_PARAMETERS`). By default
            all six, without ``spin_decay`` unless a track's spin value is known, and without
            ``friction_a_m_s, friction_b_m_s`` if ``initial`` has ``friction_a_m_s = 0``.
        name: Registry name of the fitted ice.
        max_evaluations: Budget of residual evaluations of the solver (Jacobians not counted:
            each costs one table build per fitted ice parameter).
        require_convergence: Raise :class:`CalibrationFailed` if the solver stops without
            meeting its tolerances (else return the result with ``converged = False``).

    Returns:
        The :class:`CalibrationResult`.

    Raises:
        InvalidParameter: no tracks, a non-Track, an unknown or unidentifiable parameter in
            ``fit``, a fitted parameter starting outside its range, or fewer residuals (two per
            sample) than unknowns.
        CalibrationFailed: the fit did not converge (with ``require_convergence``).
    """
    if isinstance(tracks, Track):
        tracks = [tracks]
    if isinstance(tracks, str) or not isinstance(tracks, Iterable):
        raise InvalidParameter("tracks", type(tracks).__name__, "Tracks (a sequence of Track)")
    tracks = list(tracks)
    if not tracks:
        raise InvalidParameter("tracks", tracks, "at least one Track")
    for i, track in enumerate(tracks):
        if not isinstance(track, Track):
            raise InvalidParameter(f"tracks[{i}]", type(track).__name__, "a Track")
    if not isinstance(initial, CurlingIce):
        raise InvalidParameter("initial", type(initial).__name__, "a sim.ice.CurlingIce")
    if isinstance(max_evaluations, bool) or not isinstance(max_evaluations, int):
        raise InvalidParameter("max_evaluations", max_evaluations, "a positive integer")
    if max_evaluations < 1:
        raise InvalidParameter("max_evaluations", max_evaluations, "a positive integer")
    _check_track_speeds(tracks)
    names = _choose_fit(fit, initial, tracks)
    for n in names:
        value = getattr(initial, n)
        if n == "curl_exponent" and not 0.0 < value < _P_MAX:
            raise InvalidParameter(f"initial.{n}", value, f"in (0, {_P_MAX:g}) to be fitted")
        if n != "curl_exponent" and not value > 0.0:
            raise InvalidParameter(f"initial.{n}", value, "> 0 to be fitted")
    problem = _Problem(tracks, initial, names, name)
    if problem.n_residuals <= problem.n_unknowns:
        raise InvalidParameter(
            "tracks",
            f"{problem.n_residuals} residuals",
            f"more than the {problem.n_unknowns} unknowns",
        )
    try:
        solution = _levenberg_marquardt(
            problem.residuals, problem.jacobian, problem.start(), max_evaluations
        )
    except InvalidParameter as e:  # the iterates left what the glide accepts
        raise CalibrationFailed(-1, f"the fit left the valid parameters: {e}", math.nan, 0) from e
    return _result(problem, solution, require_convergence)


def _result(problem: _Problem, solution: _Solution, require_convergence: bool) -> CalibrationResult:
    """The :class:`CalibrationResult` of ``solution`` (or :class:`CalibrationFailed`)."""
    res = solution.fun
    rms = float(np.sqrt(np.mean(res * res)))
    converged = solution.status > 0 and math.isfinite(rms)
    if not converged and require_convergence:
        raise CalibrationFailed(solution.status, solution.message, rms, solution.nfev)
    z = solution.x
    dof = max(problem.n_residuals - problem.n_unknowns, 1)
    variance = float(res @ res) / dof
    se_z = np.sqrt(np.diag(_covariance(solution.normal)) * variance)
    values = problem.ice_values(z)
    slopes = np.where(problem.is_exponent, values * (1.0 - values / _P_MAX), values)
    errors = {n: float(se_z[j] * slopes[j]) for j, n in enumerate(problem.names)}
    launch = problem.launch_of(z)
    launch[:, 3] = (launch[:, 3] + math.pi) % (2.0 * math.pi) - math.pi
    split = np.cumsum(problem.sizes)[:-1]
    return CalibrationResult(
        ice=problem.ice_of(z),
        rms_m=rms,
        standard_errors=errors,
        converged=converged,
        fitted=problem.names,
        launch_states=launch,
        residuals_m=tuple(np.split(res.reshape(-1, 2), split)),
        evaluations=solution.nfev,
        message=solution.message,
    )


class _Problem:
    """The least-squares problem of a fit: the unknowns ``z`` (the fitted ice parameters'
    logarithms, or the curl exponent's logit, then ``x, y, log speed, heading`` of each track's
    launch), the residuals (fitted minus observed positions, flattened) and their Jacobian."""

    def __init__(
        self, tracks: list[Track], initial: CurlingIce, names: tuple[str, ...], name: str
    ) -> None:
        self.tracks, self.initial, self.names, self.name = tracks, initial, names, name
        self.n_ice, self.n_tracks = len(names), len(tracks)
        self.n_unknowns = self.n_ice + 4 * self.n_tracks
        self.sizes = [t.times_s.size for t in tracks]
        self.n_residuals = 2 * sum(self.sizes)
        self.rows = np.repeat(np.arange(self.n_tracks), self.sizes)
        self.times = np.concatenate([t.times_s - t.times_s[0] for t in tracks])
        self.observed = np.concatenate([t.positions_m for t in tracks])
        self.sign = np.array([float(t.spin_sign or 0) for t in tracks])
        self.known = np.array([t.spin_known for t in tracks])
        self.spin_value = np.array([t.spin_rad_s if t.spin_known else 0.0 for t in tracks])
        self.is_exponent = np.array([n == "curl_exponent" for n in names], dtype=bool)
        self._last: tuple[NDArray, NDArray] | None = None  # the last residuals' z, positions

    def start(self) -> NDArray:
        """The unknowns of the initial ice and of each launch's guess (:func:`_launch_guess`)."""
        start = np.array([getattr(self.initial, n) for n in self.names], dtype=float)
        logit = np.log(start / np.where(self.is_exponent, _P_MAX - start, 1.0))
        z_ice = np.where(self.is_exponent, logit, np.log(start))
        guesses = np.array([_launch_guess(t) for t in self.tracks])
        guesses[:, 2] = np.log(np.maximum(guesses[:, 2], 1e-3))
        return np.concatenate([z_ice, guesses.ravel()])

    def ice_values(self, z: NDArray) -> NDArray:
        """The ice parameters of the unknowns ``z``: exp for the positive ones, a logistic
        onto (0, 0.99) for the curl exponent."""
        zi = z[: self.n_ice]
        return np.where(self.is_exponent, _P_MAX / (1.0 + np.exp(-zi)), np.exp(zi))

    def ice_of(self, z: NDArray) -> CurlingIce:
        """The ice of the unknowns ``z``."""
        values = {n: float(v) for n, v in zip(self.names, self.ice_values(z), strict=True)}
        return dataclasses.replace(self.initial, name=self.name, **values)

    def glide_of(self, z: NDArray) -> FreeGlide:
        """The glide of the ice of ``z``, on the fit's tables."""
        return FreeGlide(self.ice_of(z), intervals=_FIT_INTERVALS)

    def launch_of(self, z: NDArray) -> NDArray:
        """The launch states ``(N, 4)`` of ``z``: x, y [m], speed [m/s], heading [rad]."""
        launch = z[self.n_ice :].reshape(self.n_tracks, 4).copy()
        launch[:, 2] = np.minimum(np.exp(launch[:, 2]), MAX_SPEED_M_S)
        return launch

    def positions(self, glide: FreeGlide, launch: NDArray) -> NDArray:
        """The glide's positions ``(sum T, 2)`` [m] at every track's sample times."""
        x0, y0, speed, heading = launch.T
        v = np.stack([speed * np.cos(heading), speed * np.sin(heading)], axis=1)
        # A spin of known sign only outlasts the glide: more than it can lose.
        lasting = self.sign * (glide.spin_decay_to_rest(v) + 1.0)
        w = np.where(self.known, self.spin_value, lasting)
        rows = self.rows
        p, _, _ = glide.state_at(np.stack([x0, y0], axis=1)[rows], v[rows], w[rows], self.times)
        return p

    def residuals(self, z: NDArray) -> NDArray:
        """Fitted minus observed positions [m], flattened ``(2 sum T,)``."""
        p = self.positions(self.glide_of(z), self.launch_of(z))
        self._last = (z.copy(), p)
        return (p - self.observed).ravel()

    def jacobian(self, z: NDArray) -> _Jacobian:
        """d residuals / d z (:class:`_Jacobian`): forward differences in the ice's unknowns
        (one table build each), the launch's in closed form or, for the speed, central
        differences of every track at once (each depends on its own only)."""
        n_ice, rows = self.n_ice, self.rows
        glide, launch = self.glide_of(z), self.launch_of(z)
        last = self._last
        base = last[1] if last and np.array_equal(last[0], z) else self.positions(glide, launch)
        ice = np.empty((self.n_residuals, n_ice))
        for j in range(n_ice):
            moved = z.copy()
            moved[j] += _STEP
            ice[:, j] = ((self.positions(self.glide_of(moved), launch) - base) / _STEP).ravel()
        hi, lo = z.copy(), z.copy()
        hi[n_ice + 2 :: 4] += _STEP
        lo[n_ice + 2 :: 4] -= _STEP
        d = self.positions(glide, self.launch_of(hi)) - self.positions(glide, self.launch_of(lo))
        rel = base - launch[rows, :2]
        own = np.zeros((rows.size, 2, 4))
        own[:, 0, 0] = 1.0  # position: the whole path translates
        own[:, 1, 1] = 1.0
        own[:, :, 2] = d / (2 * _STEP)
        own[:, 0, 3] = -rel[:, 1]  # heading: the whole path rotates about the launch point
        own[:, 1, 3] = rel[:, 0]
        starts = 2 * np.concatenate([[0], np.cumsum(self.sizes)[:-1]])
        return _Jacobian(ice, own.reshape(-1, 4), starts)


@dataclass(frozen=True)
class _Jacobian:
    """The Jacobian of a fit's residuals in its two blocks: ``ice (2 sum T, n_ice)``, dense,
    and ``launch (2 sum T, 4)``, each row's derivatives by its own track's four launch unknowns
    (by the other tracks' they are 0); ``starts`` is each track's first row."""

    ice: NDArray
    launch: NDArray
    starts: NDArray

    def normal(self) -> _Normal:
        """``J^T J`` in blocks, in time and memory linear in the samples."""
        cross = np.add.reduceat(self.ice[:, :, None] * self.launch[:, None, :], self.starts)
        own = np.add.reduceat(self.launch[:, :, None] * self.launch[:, None, :], self.starts)
        return _Normal(np.einsum("ri,rj->ij", self.ice, self.ice), cross, own)

    def gradient(self, r: NDArray) -> NDArray:
        """``J^T r`` ``(n_ice + 4 N,)`` for residuals ``r (2 sum T,)``."""
        along = np.add.reduceat(self.launch * r[:, None], self.starts)
        return np.concatenate([np.einsum("ri,r->i", self.ice, r), along.ravel()])


@dataclass(frozen=True)
class _Normal:
    """A fit's normal matrix ``J^T J`` in blocks: ``ice (n_ice, n_ice)``, ``cross
    (N, n_ice, 4)`` (the ice's unknowns against each track's launch) and ``launch (N, 4, 4)``
    (each track's own launch; two tracks' launches never meet). The unknowns are ordered as in
    ``z``: the ice's, then four per track."""

    ice: NDArray
    cross: NDArray
    launch: NDArray

    def diagonal(self) -> NDArray:
        """The diagonal ``(n_ice + 4 N,)``."""
        return np.concatenate([np.diag(self.ice), np.einsum("kii->ki", self.launch).ravel()])

    def scaled(self, d: NDArray) -> _Normal:
        """``D^-1 (J^T J) D^-1`` for the unknowns' scales ``d (n_ice + 4 N,)``."""
        n_ice = self.ice.shape[0]
        di, dl = d[:n_ice], d[n_ice:].reshape(-1, 4)
        return _Normal(
            self.ice / np.outer(di, di),
            self.cross / (di[None, :, None] * dl[:, None, :]),
            self.launch / (dl[:, :, None] * dl[:, None, :]),
        )

    def schur(self, mu: float) -> tuple[NDArray, NDArray]:
        """The Schur complement of the launches in ``J^T J + mu I`` (the ice's block after
        eliminating every track's launch) and each launch block's (pseudo-)inverse."""
        n_ice = self.ice.shape[0]
        inv = np.linalg.pinv(self.launch + mu * np.eye(4), rcond=1e-14, hermitian=True)
        weighted = np.einsum("kia,kab->kib", self.cross, inv)
        schur = self.ice + mu * np.eye(n_ice) - np.einsum("kib,kjb->ij", weighted, self.cross)
        return schur, inv

    def solve(self, g: NDArray, mu: float) -> NDArray:
        """``(J^T J + mu I)^+ g`` by eliminating each track's launch (the Schur complement),
        so that only ``n_ice``-square and 4-square systems are factorised."""
        n_ice = self.ice.shape[0]
        gi, gl = g[:n_ice], g[n_ice:].reshape(-1, 4)
        schur, inv = self.schur(mu)
        rhs = gi - np.einsum("kia,kab,kb->i", self.cross, inv, gl)
        hi = np.linalg.pinv(schur, rcond=1e-14, hermitian=True) @ rhs
        hl = np.einsum("kab,kb->ka", inv, gl - np.einsum("kia,i->ka", self.cross, hi))
        return np.concatenate([hi, hl.ravel()])


@dataclass(frozen=True)
class _Solution:
    """Where :func:`_levenberg_marquardt` stopped: the unknowns, their residuals and normal
    matrix, the status (0: budget spent or no descent; 1, 2, 3: the Gauss-Newton reduction,
    the cost reduction or the step below the tolerance), the residual evaluations made and a
    message."""

    x: NDArray
    fun: NDArray
    normal: _Normal
    status: int
    nfev: int
    message: str


_TOLERANCE = 1e-12
"""Relative tolerance of the fit's cost reduction and step (:func:`_levenberg_marquardt`)."""


def _levenberg_marquardt(residuals, jacobian, z: NDArray, max_evaluations: int) -> _Solution:
    """Minimise ``|residuals(z)|**2`` by Levenberg-Marquardt on the normal equations.

    The unknowns are scaled by the largest column norms of the Jacobian met so far (MINPACK's
    scaling), so the scaled normal matrix has a diagonal of at most 1 and its damping ``mu``
    is relative; ``mu`` is updated from the ratio of the actual to the predicted reduction
    (Nielsen's rule). The normal matrix is formed and solved in blocks (:class:`_Normal`):
    each track's four launch unknowns meet only the ice's, so they are eliminated track by
    track and the work is linear in the number of tracks and samples, where a QR
    factorisation of the whole Jacobian costs the residuals times the unknowns squared. The
    scaled normal matrix's condition number is some 1e5 for a fit of all six parameters, well
    within double precision. A trial step whose ice or launch the glide refuses
    (``InvalidParameter``) is rejected like one that does not reduce the cost.

    Stops with status 1 when even the undamped (Gauss-Newton) step would reduce the cost by
    less than :data:`_TOLERANCE` of it, 2 when an accepted step did (actual and predicted), 3
    when the step is below :data:`_TOLERANCE` of the scaled unknowns, and 0 once
    ``max_evaluations`` residual evaluations are spent.
    """
    r = residuals(z)
    nfev = 1
    cost = 0.5 * float(r @ r)
    jac = jacobian(z)
    normal = jac.normal()
    scale = np.zeros(z.size)
    mu, nu = 1e-3, 2.0
    while True:
        scale = np.maximum(scale, np.sqrt(normal.diagonal()))
        d = np.where(scale > 0.0, scale, 1.0)
        a = normal.scaled(d)
        g = jac.gradient(r) / d
        if 0.5 * float(g @ a.solve(g, 0.0)) <= _TOLERANCE * cost:
            return _Solution(z, r, normal, 1, nfev, "the cost cannot fall by the tolerance")
        while True:
            if nfev >= max_evaluations:
                return _Solution(z, r, normal, 0, nfev, f"{max_evaluations} evaluations spent")
            h = -a.solve(g, mu)
            predicted = 0.5 * float(mu * (h @ h) - g @ h)
            trial = z + h / d
            try:
                r_new = residuals(trial)
            except InvalidParameter:
                r_new = np.full_like(r, np.inf)
            nfev += 1
            cost_new = 0.5 * float(r_new @ r_new)
            rho = (cost - cost_new) / predicted if predicted > 0.0 else -1.0
            if rho > 1e-4:
                break
            mu, nu = mu * nu, nu * 2.0
            if mu > 1e20:
                return _Solution(z, r, normal, 0, nfev, "no step reduces the cost")
        mu, nu = mu * max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3), 2.0
        small_cost = cost - cost_new <= _TOLERANCE * cost and predicted <= _TOLERANCE * cost
        small_step = np.linalg.norm(h) <= _TOLERANCE * (np.linalg.norm(d * z) + _TOLERANCE)
        z, r, cost = trial, r_new, cost_new
        jac = jacobian(z)
        normal = jac.normal()
        if small_cost:
            return _Solution(z, r, normal, 2, nfev, "the cost reduction is below the tolerance")
        if small_step:
            return _Solution(z, r, normal, 3, nfev, "the step is below the tolerance")


def _covariance(normal: _Normal) -> NDArray:
    """The ice's block of ``(J^T J)**-1``: the inverse of the launches' Schur complement, from
    its eigen-decomposition scaled to a unit diagonal; directions with eigenvalues below 1e-12
    of the largest (the data do not determine them) give ``inf`` on the diagonal of the
    parameters they involve."""
    schur, _ = normal.schur(0.0)
    norms = np.sqrt(np.maximum(np.diag(schur), 0.0))
    safe = np.where(norms > 0.0, norms, 1.0)
    eigval, eigvec = np.linalg.eigh(schur / np.outer(safe, safe))
    good = eigval > 1e-12 * eigval[-1]
    inv = (eigvec[:, good] / eigval[good]) @ eigvec[:, good].T
    cov = inv / np.outer(safe, safe)
    weak = (np.abs(eigvec[:, ~good]) > 1e-6).any(axis=1) | (norms == 0.0)
    cov[np.diag_indices_from(cov)] = np.where(weak, np.inf, np.diag(cov))
    return cov


def track_from_glide(
    ice: CurlingIce,
    position: ArrayLike,
    velocity: ArrayLike,
    spin: float,
    times: ArrayLike,
    noise_m: float = 0.0,
    seed: int | None = None,
    known_spin: bool = True,
) -> Track:
    """A synthetic track: the glide of ``ice`` from ``position`` [m], ``velocity`` [m/s] and
    ``spin`` [rad/s] sampled at ``times (T,)`` [s] from the launch, with Gaussian noise of
    ``noise_m`` [m] per coordinate (``seed`` for the generator), keeping the spin value
    (``known_spin``) or only its sign."""
    times = np.asarray(times, dtype=float)
    p, _, _ = FreeGlide(ice).state_at(position, velocity, spin, times)
    noise_m = non_negative("noise_m", noise_m)
    if noise_m:
        p = p + np.random.default_rng(seed).normal(0.0, noise_m, p.shape)
    if known_spin:
        return Track(times, p, spin_rad_s=spin)
    return Track(times, p, spin_sign=int(np.sign(spin)))
