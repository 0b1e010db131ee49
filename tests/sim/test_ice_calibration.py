"""Calibrating an ice from stone tracks (sim.ice.calibration): synthetic noisy tracks of known
ice come back as that ice, every fitted parameter within 2 %; bad input and a fit that cannot
converge raise typed errors.

The synthetic experiment (``synthetic_tracks``) is a calibration session of 48 draws, three
ends' worth of stones, released from the hog line at 1.90-2.14 m/s so that every stone comes to
rest in play, from a guard 5.3 m short of the tee to the back of the house; spins of both signs of
0.2-1.5 rad/s (on FCV1 ice three in four stop before the stone does, which is what identifies
q); tracked at 30 Hz, a video camera's frame rate, from the release to 1 s after rest, with
3 mm of independent Gaussian noise per coordinate (overhead-camera trackers report stone
positions to a few millimetres). The fits start 15-30 % off in every parameter.

Why this design. The friction's speed scale b shows only in the last seconds of a glide, below
a few tenths of a metre per second, where a stone moves a few centimetres, and its estimate is
correlated with those of a and c (0.98): its standard error falls as the noise over the square
root of the frame rate and of the number of tracks followed to rest. The former experiment
(eight tracks of 1.6-3.0 m/s at 20 Hz with 5 mm of noise, five of them takeouts cut at the back
line) gave b to a standard error of 2.9 % and an error of 3.5 %; eight draws alone give 2.6 %,
32 draws at 30 Hz with 3 mm 0.65 %, and these 48 draws 0.52 %, so that 2 % is almost four of
its standard errors.

Measured over the seeds 1-10 (each test uses one fixed seed): error RMS and largest error of

* FCV1, all six parameters: a 0.09 % (0.20 %), b 0.53 % (1.14 %), c 0.016 % (0.033 %),
  k 0.022 % (0.042 %), p 0.13 % (0.24 %), q 0.021 % (0.048 %); standard errors 0.097, 0.52,
  0.018, 0.019, 0.10 and 0.027 %;
* FCV1 with b known, a third of the tracks: a, c, k, q within 0.09 %, p 0.19 % (0.47 %);
* WCF ice with only the spins' signs known (q not fitted): a 0.09 % (0.20 %), b 0.54 %
  (1.18 %), c 0.016 % (0.034 %), k 0.013 % (0.025 %), p 0.12 % (0.21 %);
* the paper sheet's constant-friction ice (a 0.24 m curl; 24 draws of 0.7-1.2 m/s): c 0.004 %
  (0.009 %), k 0.30 % (0.57 %), p 0.50 % (0.92 %).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from robots.errors import CurlbotError, InvalidParameter
from sim.ice import FCV1_ICE, FreeGlide
from sim.ice.calibration import (
    ICE_PARAMETERS,
    CalibrationFailed,
    CalibrationResult,
    Track,
    calibrate,
    track_from_glide,
)
from sim.ice.presets import PAPER_CURL_ICE, WCF_ICE
from sim.params import WCF_SHEET

NOISE_M = 0.003
"""Tracking noise per coordinate [m]: overhead-camera trackers report a few millimetres."""
RATE_HZ = 30.0
"""Frame rate of the tracker [Hz]: a video camera's."""
DRAW_SPEEDS = (1.90, 2.14)
"""Release speeds [m/s] from the hog line: to rest from 5.3 m short of the tee to the back line."""
N_TRACKS = 48
SPINS = (0.3, 0.6, 1.5, 0.2)
TOLERANCE = 0.02
"""The requirement: every fitted parameter within 2 %."""


def synthetic_tracks(
    truth, n=N_TRACKS, rate_hz=RATE_HZ, speeds=DRAW_SPEEDS, known_spin=True, seed=1
):
    """``n`` tracks of ``truth`` released from the hog line at speeds evenly over ``speeds``,
    spins of alternating signs from SPINS, sampled at ``rate_hz`` until 1 s after rest (or the
    back line), with NOISE_M of noise (seeds ``100 * seed + i``)."""
    glide = FreeGlide(truth)
    end = WCF_SHEET.back_line_m + 0.145
    tracks = []
    for i in range(n):
        speed = speeds[0] + (speeds[1] - speeds[0]) * i / (n - 1)
        spin = (-1) ** i * SPINS[i % 4]
        v0 = np.array([speed, 0.02 * (i % 5 - 2)])
        t = np.arange(0.0, float(glide.rest_time(v0, spin)) + 1.0, 1.0 / rate_hz)
        p, _, _ = glide.state_at([WCF_SHEET.throw_line_m, 0.0], v0, spin, t)
        t = t[p[:, 0] <= end]
        tracks.append(
            track_from_glide(
                truth,
                [WCF_SHEET.throw_line_m, 0.0],
                v0,
                spin,
                t,
                noise_m=NOISE_M,
                seed=100 * seed + i,
                known_spin=known_spin,
            )
        )
    return tracks


def off_start(truth, scale=1.0):
    """A starting ice 15-30 % off the truth in every parameter."""
    return dataclasses.replace(
        truth,
        friction_a_m_s=truth.friction_a_m_s * (1 + 0.25 * scale),
        friction_b_m_s=truth.friction_b_m_s * (1 - 0.2 * scale),
        friction_c=truth.friction_c * (1 - 0.15 * scale),
        curl_gain=truth.curl_gain * (1 + 0.3 * scale),
        curl_exponent=truth.curl_exponent * (1 - 0.15 * scale),
        spin_decay=truth.spin_decay * (1 - 0.3 * scale),
    )


def relative_errors(result, truth):
    return {n: getattr(result.ice, n) / getattr(truth, n) - 1.0 for n in result.fitted}


def assert_recovered(result, truth, names):
    """Each of ``names`` within TOLERANCE of the truth, and TOLERANCE at least three of its
    standard errors (so that the bound is not met by a lucky draw)."""
    errors = relative_errors(result, truth)
    for name in names:
        se = result.standard_errors[name] / getattr(truth, name)
        assert abs(errors[name]) < TOLERANCE, (name, errors[name], se)
        assert se < TOLERANCE / 3, (name, se)


@pytest.fixture(scope="module")
def fcv1_fit():
    tracks = synthetic_tracks(FCV1_ICE)
    return tracks, calibrate(tracks, off_start(FCV1_ICE))


def test_recovers_fcv1_from_noisy_tracks(fcv1_fit):
    tracks, result = fcv1_fit
    assert isinstance(result, CalibrationResult) and result.converged
    assert result.fitted == ICE_PARAMETERS
    assert_recovered(result, FCV1_ICE, ICE_PARAMETERS)
    # b is the weakest: its standard error is 0.52 %, the others' 0.02-0.1 %.
    se = {n: result.standard_errors[n] / getattr(FCV1_ICE, n) for n in ICE_PARAMETERS}
    assert max(se, key=se.__getitem__) == "friction_b_m_s" and se["friction_b_m_s"] < 0.006
    assert all(se[n] < 0.0015 for n in ICE_PARAMETERS if n != "friction_b_m_s")
    # The residuals are the noise: RMS within 1 % of 3 mm, no pattern left in the mean.
    assert result.rms_m == pytest.approx(NOISE_M, rel=0.01)
    assert len(result.residuals_m) == len(tracks)
    assert all(
        r.shape == t.positions_m.shape for r, t in zip(result.residuals_m, tracks, strict=True)
    )
    assert abs(float(np.mean(np.concatenate(result.residuals_m)))) < 1e-4
    # The fitted launch states are the true ones: release at the hog line, along +x.
    assert result.launch_states.shape == (len(tracks), 4)
    assert np.allclose(result.launch_states[:, 0], WCF_SHEET.throw_line_m, atol=0.005)
    assert np.allclose(result.launch_states[:, 1], 0.0, atol=0.005)
    speeds = np.linspace(*DRAW_SPEEDS, N_TRACKS)
    true_speed = np.hypot(speeds, 0.02 * (np.arange(N_TRACKS) % 5 - 2))
    assert np.allclose(result.launch_states[:, 2], true_speed, rtol=1e-3)
    assert result.ice.name == "calibrated"
    assert result.ice.gravity_m_s2 == FCV1_ICE.gravity_m_s2


def test_fixed_parameters_stay_and_the_rest_is_recovered(fcv1_fit):
    tracks, _ = fcv1_fit
    start = dataclasses.replace(off_start(FCV1_ICE), friction_b_m_s=FCV1_ICE.friction_b_m_s)
    fit = ("friction_a_m_s", "friction_c", "curl_gain", "curl_exponent", "spin_decay")
    # A third of the tracks (every spin of SPINS, both signs) is enough once b is known.
    result = calibrate(tracks[::3], start, fit=fit)
    assert result.fitted == fit and "friction_b_m_s" not in result.standard_errors
    assert result.ice.friction_b_m_s == FCV1_ICE.friction_b_m_s
    assert_recovered(result, FCV1_ICE, fit)


def test_spin_sign_only_fits_all_but_the_spin_decay():
    # WCF ice: every spin of these tracks lasts until rest, so the positions know only its sign.
    tracks = synthetic_tracks(WCF_ICE, known_spin=False, seed=2)
    assert all(not t.spin_known for t in tracks)
    result = calibrate(tracks, off_start(WCF_ICE, scale=0.5))
    assert "spin_decay" not in result.fitted
    assert result.ice.spin_decay == off_start(WCF_ICE, scale=0.5).spin_decay
    assert_recovered(result, WCF_ICE, result.fitted)
    assert result.fitted == tuple(n for n in ICE_PARAMETERS if n != "spin_decay")
    with pytest.raises(InvalidParameter, match="spin_decay"):
        calibrate(tracks, WCF_ICE, fit=("friction_c", "spin_decay"))


def test_constant_friction_ice_fits_c_and_the_curl():
    # a = 0: b means nothing, and the default fit leaves both alone. The paper sheet's curl is
    # small (0.24 m over its 6.1 m), so 24 draws of 0.7-1.2 m/s are needed for k and p (standard
    # errors 0.3 % and 0.5 %); and as every spin here outlasts its glide, the positions say
    # nothing about q: its standard error is infinite and it stays where it started.
    tracks = synthetic_tracks(PAPER_CURL_ICE, n=24, speeds=(0.7, 1.2), seed=3)
    start = dataclasses.replace(PAPER_CURL_ICE, friction_c=PAPER_CURL_ICE.friction_c * 1.2)
    start = dataclasses.replace(start, curl_gain=PAPER_CURL_ICE.curl_gain * 0.8)
    result = calibrate(tracks, start)
    assert result.fitted == ("friction_c", "curl_gain", "curl_exponent", "spin_decay")
    assert result.ice.friction_a_m_s == 0.0
    assert abs(relative_errors(result, PAPER_CURL_ICE)["friction_c"]) < 0.001
    assert_recovered(result, PAPER_CURL_ICE, ("friction_c", "curl_gain", "curl_exponent"))
    assert math.isinf(result.standard_errors["spin_decay"])
    assert result.ice.spin_decay == pytest.approx(PAPER_CURL_ICE.spin_decay, rel=1e-6)
    with pytest.raises(InvalidParameter, match="friction_b_m_s"):
        calibrate(tracks, PAPER_CURL_ICE, fit=("friction_b_m_s", "friction_c"))


def test_a_fit_that_cannot_converge_raises(fcv1_fit):
    tracks, _ = fcv1_fit
    with pytest.raises(CalibrationFailed) as caught:
        calibrate(tracks[:2], off_start(FCV1_ICE), max_evaluations=2)
    assert isinstance(caught.value, CurlbotError)
    assert caught.value.status == 0 and caught.value.evaluations >= 2
    result = calibrate(
        tracks[:2], off_start(FCV1_ICE), max_evaluations=2, require_convergence=False
    )
    assert not result.converged and math.isfinite(result.rms_m)


def test_bad_tracks_are_refused():
    t = np.linspace(0.0, 1.0, 10)
    xy = np.stack([t, 0.0 * t], axis=1)
    with pytest.raises(InvalidParameter, match="samples"):
        Track(t[:4], xy[:4], spin_rad_s=0.5)
    with pytest.raises(InvalidParameter, match="positions_m"):
        Track(t, xy[:, :1], spin_rad_s=0.5)
    with pytest.raises(InvalidParameter, match="positions_m"):
        Track(t, np.where(t[:, None] > 0.5, np.nan, xy), spin_rad_s=0.5)
    with pytest.raises(InvalidParameter, match="increasing"):
        Track(t[::-1], xy, spin_rad_s=0.5)
    with pytest.raises(InvalidParameter, match="spin"):
        Track(t, xy)
    with pytest.raises(InvalidParameter, match="spin"):
        Track(t, xy, spin_rad_s=0.5, spin_sign=1)
    with pytest.raises(InvalidParameter, match="spin_rad_s"):
        Track(t, xy, spin_rad_s=math.nan)
    with pytest.raises(InvalidParameter, match="spin_sign"):
        Track(t, xy, spin_sign=2)
    with pytest.raises(InvalidParameter, match="times_s"):
        Track(np.stack([t, t]), xy, spin_rad_s=0.5)
    with pytest.raises(InvalidParameter, match=r"times_s\[3\] = nan"):
        Track(np.where(np.arange(10) == 3, np.nan, t), xy, spin_rad_s=0.5)
    with pytest.raises(InvalidParameter, match=r"positions_m\[6, 0\] = nan"):
        Track(t, np.where(t[:, None] > 0.6, np.nan, xy), spin_rad_s=0.5)
    with pytest.raises(InvalidParameter, match=r"times_s\[5\] = 0.1 .*> times_s\[4\]"):
        Track(np.where(np.arange(10) == 5, 0.1, t), xy, spin_rad_s=0.5)
    track = Track(t, xy, spin_rad_s=-0.5)
    assert track.spin_sign == -1 and track.spin_known
    for tracks in (None, "track", 5):
        with pytest.raises(InvalidParameter, match="tracks"):
            calibrate(tracks)  # type: ignore[arg-type]
    with pytest.raises(InvalidParameter, match="fit = \\[\\] .* at least one"):
        calibrate([track] * 2, fit=[])
    fast = Track(t * 1e-3, xy, spin_rad_s=0.5)  # times in ms: 1000 m/s
    with pytest.raises(InvalidParameter, match=r"tracks\[1\] \(speed at its first samples\)"):
        calibrate([track, fast])
    for noise in (-1.0, math.nan):
        with pytest.raises(InvalidParameter, match="noise_m"):
            track_from_glide(FCV1_ICE, [0.0, 0.0], [2.0, 0.0], 0.5, t, noise_m=noise)
    with pytest.raises(ValueError):
        track.times_s[0] = 3.0  # the arrays are read-only


def test_bad_fits_are_refused():
    tracks = synthetic_tracks(FCV1_ICE, n=2, rate_hz=2.0)
    with pytest.raises(InvalidParameter, match="tracks"):
        calibrate([])
    with pytest.raises(InvalidParameter, match="tracks"):
        calibrate([tracks[0], "track"])  # type: ignore[list-item]
    with pytest.raises(InvalidParameter, match="fit"):
        calibrate(tracks, fit=("friction_d",))
    with pytest.raises(InvalidParameter, match="fit"):
        calibrate(tracks, fit="curl_gain")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameter, match="initial"):
        calibrate(tracks, initial="fcv1")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameter, match="initial.curl_gain"):
        calibrate(tracks, dataclasses.replace(FCV1_ICE, curl_gain=0.0), fit=("curl_gain",))
    with pytest.raises(InvalidParameter, match="max_evaluations"):
        calibrate(tracks, max_evaluations=0)
    # Too few points: one five-sample track has 10 residuals for 4 + 6 unknowns.
    few = Track(tracks[0].times_s[:5], tracks[0].positions_m[:5], spin_rad_s=0.3)
    with pytest.raises(InvalidParameter, match="unknowns"):
        calibrate([few])
