"""Calibrated presets of the :class:`~sim.ice.params.CurlingIce` family, and how they were made.

Two presets, registered by name in :data:`sim.ice.params.ICE_MODELS`:

* :data:`WCF_ICE` (``"wcf"``): the full WCF sheet (:data:`sim.params.WCF_SHEET`), fitted to the
  published magnitudes of real ice;
* :data:`PAPER_CURL_ICE` (``"paper_curl"``): the paper's 10 m sheet
  (:data:`sim.params.PAPER_SHEET`) with the paper's constant friction and the same ratio of curl
  to travel.

A *tee draw* (:func:`tee_draw`) is a stone released at ``(sheet.throw_line_m, 0)`` along +x that
comes to rest at the travel ``sheet.house_center_m - sheet.throw_line_m`` from its release
point; its *curl* is the lateral offset of the rest point from the line of release, its *turns*
the angle the stone turns about its centre while sliding over 2 pi. :func:`derive_curl_preset`
is the derivation of both presets; :func:`measurement_table` measures them again::

    .venv/bin/python -c "from sim.ice.presets import measurement_table as m; print(m())"

Facts used (the sources' own figures):

* WCF sheet geometry (hog line to far tee 28.346 m; hack to far tee 38.405 m), as in
  :data:`sim.params.WCF_SHEET`.
* A stone travels some 28 m from the release line and its sideways deviation is "typically
  slightly more than a metre"; the curl is independent of the stone's rotational speed
  (H. Nyberg, S. Alfredson, S. Hogmark, S. Jacobson, "The asymmetrical friction mechanism that
  puts the curl in the curling stone", Wear 301 (2013) 583-589, abstract). The same group's
  work is summarised as 1-3 rotations over the 28 m and a curl of up to 1.2 m (W. T. Tysoe and
  N. D. Spencer, "Why do curling stones curl?", Tribology & Lubrication Technology, August
  2013). A curl "insensitive to angular velocity" is also the result of A. R. Penner's
  scratch-guide model ("A scratch-guide model for the motion of a curling rock").
* Digital Curling's FCV1 ice (:data:`sim.ice.params.FCV1_ICE`) for the friction law. FCV1
  measured with this module's glide: a tee draw from the hog line needs 2.0888 m/s straight
  (2.0897 m/s with +-pi/2 rad/s) and curls 1.467 m with 5.15 turns at +-pi/2 rad/s; from
  Digital Curling's own throw point, the hack (38.405 m from the tee), it needs 2.4033 m/s and
  curls 2.105 m with 6.06 turns at +-pi/2 rad/s. FCV1's spin decays so fast that a 0.5 rad/s
  stone stops spinning before it stops sliding (1.453 m of curl from the hog line instead of
  1.467 m).

Derivation (:func:`derive_curl_preset`, run by tests/sim/test_ice_glide.py):

1. Friction: WCF_ICE keeps FCV1's ``a, b, c``, so its draw weight is FCV1's: 2.0888 m/s glides
   the 28.346 m from the hog line to the tee straight; with the curl of each, the tee draw
   needs 2.0893 m/s on WCF_ICE and 2.0897 m/s on FCV1. PAPER_CURL_ICE has the paper's
   ``F/m = 0.3 N / 4 kg = 0.075 m/s^2`` (``a = 0``, ``c = 0.075 / g``; ``b`` then has no
   effect and is set to 1 m/s), so its tee draw from the throw line needs
   ``sqrt(2 * 0.075 * 6.1) = 0.9566`` m/s straight (0.9569 m/s with its curl).
2. Curl law: FCV1's spin-sign law with its exponent ``p = 0.8``, so the curl does not depend on
   how fast the stone turns as long as it turns; ``k`` solves "the tee draw curls the target"
   (1.10 m over the 28.346 m, the middle of the published 1.0-1.2 m; 0.2367 m over the paper's
   6.1 m, the same 3.88 % of the travel) with a spin that lasts.
3. Spin decay: ``q`` is set so that a release spin of 0.1 rad/s (a fifth of a typical one)
   just lasts until the tee draw stops (``D(v_draw) = 0.1 rad/s``); every spin of at least
   0.1 rad/s then gives the same curl, and a typical spin loses 0.1 rad/s over the glide (on
   WCF_ICE half of it over the last 0.33 m, on PAPER_CURL_ICE 71 % over the last 0.07 m).
   FCV1's ``v_min = 0.001`` m/s is kept.
4. The typical release spin is the one that turns the tee-draw stone twice (the middle of the
   published 1-3): 0.537 rad/s on the WCF sheet (a 24.3 s glide), 0.998 rad/s on the paper's
   (12.76 s).

Measured with the rounded constants below (:func:`measurement_table`; tee draws from the
throw line, curl in [m] at the release spins given in [rad/s]):

========== ========== ============== ========== =========== ============ ============
preset     draw [m/s] turns at spin  curl       curl, 0.1-3 curl at 0.05 curl at 0.02
========== ========== ============== ========== =========== ============ ============
wcf        2.0893     2.00 at 0.537  1.1000     1.1000      1.0975       0.9439
paper_curl 0.9569     2.00 at 0.998  0.2367     0.2367      0.2367       0.2293
========== ========== ============== ========== =========== ============ ============
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from robots._validate import positive
from robots.errors import InvalidParameter
from sim.ice.glide import FreeGlide
from sim.ice.params import FCV1_ICE, ICE_MODELS, CurlingIce
from sim.params import (
    MAX_SPEED_M_S,
    PAPER_SHEET,
    PAPER_STONE,
    WCF_SHEET,
    Sheet,
    real,
    require_sheet,
)
from sim.throw import MAX_SPIN_RAD_S

__all__ = [
    "WCF_ICE",
    "PAPER_CURL_ICE",
    "PRESETS",
    "TeeDraw",
    "tee_draw",
    "derive_curl_preset",
    "TYPICAL_SPIN_RAD_S",
    "measurement_table",
]

WCF_ICE = CurlingIce(
    name="wcf",
    friction_a_m_s=FCV1_ICE.friction_a_m_s,
    friction_b_m_s=FCV1_ICE.friction_b_m_s,
    friction_c=FCV1_ICE.friction_c,
    curl_gain=0.0061465,
    curl_exponent=0.8,
    spin_decay=0.0020571,
    spin_decay_min_speed_m_s=0.001,
    gravity_m_s2=FCV1_ICE.gravity_m_s2,
)
"""Ice of the full WCF sheet: FCV1's friction, a 1.10 m curl and 2 turns at 0.537 rad/s on a
tee draw from the hog line (module docstring)."""

PAPER_CURL_ICE = CurlingIce(
    name="paper_curl",
    friction_a_m_s=0.0,
    friction_b_m_s=1.0,
    friction_c=PAPER_STONE.deceleration_m_s2 / 9.80665,
    curl_gain=0.0064632,
    curl_exponent=0.8,
    spin_decay=0.00095376,
    spin_decay_min_speed_m_s=0.001,
    gravity_m_s2=9.80665,
)
"""Ice of the paper's 10 m sheet: the paper's constant friction (0.075 m/s^2), a 0.2367 m curl
(3.88 % of the 6.1 m travel, as on WCF_ICE) and 2 turns at 0.998 rad/s on a tee draw from the
throw line (module docstring)."""

PRESETS: dict[str, tuple[CurlingIce, Sheet]] = {
    "wcf": (WCF_ICE, WCF_SHEET),
    "paper_curl": (PAPER_CURL_ICE, PAPER_SHEET),
}
"""Each preset with the sheet it was calibrated on."""

ICE_MODELS.update({name: ice for name, (ice, _) in PRESETS.items()})

TYPICAL_SPIN_RAD_S: dict[str, float] = {"wcf": 0.537, "paper_curl": 0.998}
"""The release spin [rad/s] that turns each preset's tee-draw stone twice."""


@dataclass(frozen=True)
class TeeDraw:
    """A measured tee draw (module docstring).

    Attributes:
        speed_m_s: Release speed [m/s] along +x.
        rest: Rest point (x, y) [m] in the sheet frame.
        curl_m: Lateral offset [m] of the rest point from the line of release (+ to the left).
        turns: Turns of the stone about its centre while it slides (signed as the spin).
        time_s: Time from the release to rest [s].
    """

    speed_m_s: float
    rest: tuple[float, float]
    curl_m: float
    turns: float
    time_s: float


def tee_draw(
    ice: CurlingIce, sheet: Sheet, spin_rad_s: float, release_x_m: float | None = None
) -> TeeDraw:
    """The tee draw of ``ice`` on ``sheet`` released with ``spin_rad_s`` [rad/s].

    The stone is released at ``(release_x_m, 0)`` [m] (default ``sheet.throw_line_m``) along +x
    at the speed [m/s] whose rest point lies at the distance to the tee
    ``sheet.house_center_m - release_x_m`` [m] from the release point (found to 1e-12 m).

    Raises:
        InvalidParameter: a bad sheet, spin or release point, or a tee out of reach below
            ``MAX_SPEED_M_S``.
    """
    from scipy.optimize import brentq  # type: ignore[import-untyped]

    sheet = require_sheet(sheet)
    glide = FreeGlide(ice)
    x0 = sheet.throw_line_m if release_x_m is None else float(release_x_m)
    travel = positive("sheet.house_center_m - release_x_m", sheet.house_center_m - x0)
    w = real("spin_rad_s", spin_rad_s)

    def chord(speed: float) -> float:
        rest = glide.rest_position([0.0, 0.0], [speed, 0.0], w)
        return float(np.hypot(rest[0], rest[1])) - travel

    if chord(MAX_SPEED_M_S) < 0.0:
        raise InvalidParameter("sheet", sheet, f"a tee within reach of {MAX_SPEED_M_S:g} m/s")
    speed = float(brentq(chord, 0.0, MAX_SPEED_M_S, xtol=1e-13, rtol=1e-15))
    rest = glide.rest_position([x0, 0.0], [speed, 0.0], w)
    return TeeDraw(
        speed_m_s=speed,
        rest=(float(rest[0]), float(rest[1])),
        curl_m=float(rest[1]),
        turns=float(glide.rotation_to_rest([speed, 0.0], w)) / (2.0 * math.pi),
        time_s=float(glide.rest_time([speed, 0.0], w)),
    )


def derive_curl_preset(
    base: CurlingIce,
    sheet: Sheet,
    curl_m: float,
    lasting_spin_rad_s: float = 0.1,
    turns: float = 2.0,
) -> tuple[CurlingIce, float]:
    """The derivation of the module docstring: ``base`` with its curl gain ``k`` and spin decay
    ``q`` set from a tee draw on ``sheet``, and the release spin [rad/s] that turns it ``turns``
    times.

    ``k`` makes a tee draw with a lasting spin curl ``curl_m`` [m]; ``q`` makes a release spin of
    ``lasting_spin_rad_s`` [rad/s] just last until that draw stops. ``base``'s friction, curl
    exponent and ``v_min`` are kept.

    Raises:
        InvalidParameter: a non-positive target, or a curl out of reach of ``k`` in (0, 1).
    """
    from scipy.optimize import brentq  # type: ignore[import-untyped]

    positive("curl_m", curl_m)
    positive("lasting_spin_rad_s", lasting_spin_rad_s)
    positive("turns", turns)

    def curl_of(k: float) -> float:
        ice = dataclasses.replace(base, curl_gain=k, spin_decay=0.0)
        return tee_draw(ice, sheet, 1.0).curl_m - curl_m

    if curl_of(1.0) < 0.0:
        raise InvalidParameter("curl_m", curl_m, "a curl reached with curl_gain < 1")
    k = float(brentq(curl_of, 0.0, 1.0, xtol=1e-15, rtol=1e-15))
    lasting = dataclasses.replace(base, curl_gain=k, spin_decay=0.0)
    speed = tee_draw(lasting, sheet, 1.0).speed_m_s
    unit = dataclasses.replace(base, curl_gain=k, spin_decay=1.0)
    decay_per_q = float(FreeGlide(unit).spin_decay_to_rest([speed, 0.0]))
    ice = dataclasses.replace(base, curl_gain=k, spin_decay=lasting_spin_rad_s / decay_per_q)
    glide = FreeGlide(ice)

    def turns_of(w: float) -> float:
        return float(glide.rotation_to_rest([speed, 0.0], w)) / (2.0 * math.pi) - turns

    spin = float(brentq(turns_of, lasting_spin_rad_s, MAX_SPIN_RAD_S, xtol=1e-14))
    return ice, spin


def measurement_table() -> str:
    """The measurements of the module docstring, made now, as lines of text."""
    rows = []
    for name, (ice, sheet) in PRESETS.items():
        spin = TYPICAL_SPIN_RAD_S[name]
        draw = tee_draw(ice, sheet, spin)
        curls = [tee_draw(ice, sheet, s).curl_m for s in (0.1, 0.25, 0.5, 1.0, 2.0, 3.0)]
        slow = tee_draw(ice, sheet, 0.05).curl_m
        rows.append(
            f"{name:<10} draw {draw.speed_m_s:.4f} m/s, curl {draw.curl_m:.4f} m, "
            f"{draw.turns:.2f} turns at {spin} rad/s, {draw.time_s:.2f} s; curl at 0.1-3 rad/s "
            f"{min(curls):.4f}-{max(curls):.4f} m; at 0.05 rad/s {slow:.4f} m"
        )
    fcv1 = [
        (label, x0, tee_draw(FCV1_ICE, WCF_SHEET, s, release_x_m=x0))
        for label, x0 in (("hog", WCF_SHEET.throw_line_m), ("hack", WCF_SHEET.start_line_m))
        for s in (math.pi / 2, -math.pi / 2)
    ]
    for label, _, d in fcv1:
        rows.append(
            f"fcv1 from the {label}: draw {d.speed_m_s:.4f} m/s, curl {d.curl_m:+.4f} m, "
            f"{d.turns:+.2f} turns, {d.time_s:.2f} s"
        )
    return "\n".join(rows)
