"""Digital Curling 3: its shot frame, its stone, and its shots taken the way it takes them.

The model is Digital Curling 3's (DC3, github.com/digitalcurling/DigitalCurling3): the FCV1
simulator on Box2D 2.4.1, its coordinate systems (``coordinate.hpp``), and its shot and
play-area rules (``apply_move.cpp``). :func:`simulate_shots` runs many shots at once against
one resting layout in one of two modes:

* ``mode="stepped"``: :func:`sim.ice.stepped.simulate_stepped`, in single precision and in
  DC3's own simulation frame, so that its answers are DC3's to the last bit wherever the
  stepped mode is exact (see :mod:`sim.ice.stepped` for where it is not);
* ``mode="fast"``: curlbot's exact event engine (see "The fast mode" below), in double
  precision, with DC3's rules applied: the limit of DC3's model as its step shrinks.

**Frames** (all right-handed with +z up, so a spin is the same number in each):

* *Shot frame* (DC3's ``coordinate::Id::kShot0``; the frame players see, and this module's
  public frame): origin at the hack's centre, +y along the centre line towards the far house,
  +x to the thrower's right. The tee is at (0, 38.405), the far hog line y = 32.004, the far
  back line y = 40.234, the far back board y = 43.892 and the near one y = -1.829; the side
  lines are x = +-2.375 (sheet width 4.75 m).
* *Simulation frame* (DC3's ``kSimulation``): the same axes with the origin at the middle of
  the sheet, ``y_sim = y_shot - 21.0315``; DC3 computes in it, so the stepped mode does too (the
  rounding of ``y += dt * v`` depends on the origin). DC3 throws from the other end in odd ends
  (the shot frame ``kShot1``, a half turn of the sheet); that mirrors every operation exactly, so
  one end's results are the other's.
* *curlbot's sheet frame S* (docs/design.md, section 3): origin where the centre line meets the
  near end board, +x along the sheet, +y to the thrower's left. The hack centre is at
  ``x = 1.829`` (DC3: back board to hack 22.8605 - 21.0315 m; ``WCF_SHEET.start_line_m``), so
  ``x_S = 1.829 + y_dc`` and ``y_S = -x_dc``: the far tee at 40.234, the hog line at 33.833 and
  the back line at 42.063, as in ``WCF_SHEET``. DC3's sheet is 45.721 m long against
  ``WCF_SHEET.length_m = 45.72`` (its boards are 22.8605 m either side of the middle).
  A counter-clockwise spin (+pi/2 rad/s, DC3's ``ccw``) curls the stone to -x in the shot frame,
  to +y in the sheet frame: to the thrower's left in both.

**A shot** (``ApplyMove``): the thrown stone starts at the hack, (0, 0) in the shot frame, with
the shot's velocity and a spin of +pi/2 (``ccw``) or -pi/2 (``cw``) rad/s; the other stones rest
where the layout puts them. Before every 1 ms step a stone is taken out of play if it touches or
crosses a side line (``x + r < w/2`` and ``x - r > -w/2`` keep it), if it is wholly beyond the
far back line (``y - r < back line`` keeps it: a stone still touching the line is in), or if its
edge reaches the near end board (``y - r > -board`` keeps it); then the shot ends once no stone in
play has ``|v|^2 > eps`` or ``w > eps`` (DC3 compares the signed spin). At rest, every stone
whose near edge is not beyond the far hog line (``y - r > hog line`` keeps it) is out of play.
DC3's free guard zone rule, which restores the layout when a shot removes a guard of the
opponent early in an end, depends on the game's teams and shot number and is not applied here.

**The fast mode.** The same shots through :func:`sim.batch.simulate_batch` (the event engine
:func:`sim.batch.run_lanes`), every shot at once, in
the sheet frame S (:func:`to_sheet`, :func:`velocity_to_sheet`) on :func:`engine_sheet`: the
curled free glides of FCV1 ice from its tables (:func:`sim.ice.dynamics_for`), contacts found
by root finding at the instant two stones touch, an isolated pair's impact by
:func:`sim.ice.impact.pair_impact` with :data:`DC3_STONE`'s friction 0.2 and restitution 1 (the
impulse Box2D's solver converges to). The impact's normal is by default DC3's
(``contact_grid_s=DC3_STEP_S``, see :func:`sim.batch.simulate_batch`): the line of centres where
DC3's stepped stones are at the start of its first 1 ms step at or after the touch, which is
where Box2D finds the contact (the stones' exact glides there, each moved by what DC3's steps
put it off its exact glide, :func:`sim.batch.stepped_offset_m`); with ``contact_grid_s=None``
it is the exact normal at touching, the limit of DC3's model as its step shrinks. Where the
engine's rules differ from DC3's, DC3's apply:

* *Side lines and back line.* The same lines, but the engine takes a stone out at the instant
  its edge touches a side line or its near edge passes the back line; DC3 at the start of the
  first step that finds it there (up to 1 ms later, during which it can still strike a stone).
* *Near end board.* The engine's bottom line is passed once a stone is wholly behind it
  (``x_S + r < 0``); DC3 removes a stone whose edge reaches the board (``x_S - r <= 0``). That
  rule is applied at rest on top (nothing rests between the two, so a stone that passes
  ``x_S = r`` going back down the sheet is out either way).
* *Before the first step.* Layout stones DC3's rule finds out of play (over a side line, beyond
  the back line, at the near board) are out from the start and left out of the engine.
* *At rest.* The far hog line as in the stepped mode (wholly beyond it, ``y - r > hog line``).
  A lane of the stepped mode ends once every speed is below ``sqrt(eps)`` (0.35 mm/s); the
  engine's stones stop at speed 0 (the glide left below 0.35 mm/s is under a micrometre).
* *Overlaps.* DC3 accepts stones overlapping by up to 5 mm; the engine needs stones that do not
  overlap, so overlapping layout stones are moved apart along their line of centres until they
  touch (:func:`_separated`; the thrown stone stays at the hack).

What parts the modes (docs/curl_validation.md has the figures): the steps (DC3 moves a stone by
its velocity after the step's friction, so a glide ends about 0.95 mm short of the exact one),
DC3's single precision (the rounding of ``y += dt v`` near ``y = -21 m``: up to several
millimetres over a glide), and above all its contacts: Box2D finds a contact at the start of the
step in which the stones already overlap, by up to the distance they close in 1 ms (4 mm at
4 m/s), and takes the normal there. A thin hit's outcome turns on that normal (the struck stone's
speed is the closing speed times the cosine of the normal's angle), so with the exact normal
DC3's thin hits land up to decimetres from the fast mode's, and converge on them as its step
shrinks. DC3's normal (the default) follows the step, so the fast mode then lands within a
fraction of a millimetre of the stepped mode in double precision on a thin hit; against DC3 in
single precision its rounding remains: it moves a stone by up to about a millimetre along its
path by the time it reaches the house, which moves a thin hit's contact in the step as much as
the step does. A stone's offset is followed until its first impact (after one, its contacts
take the step's normal from its exact glide), and cluster impacts keep the exact normal. A
stone struck while it touches another is a cluster impact in the engine
(:mod:`sim.cluster_impact`: simultaneous, frictionless), where Box2D solves the touching
contacts one after another with friction.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robots._validate import refuse_first
from robots.errors import EventLimitExceeded, InvalidParameter, OverlappingStones
from sim.batch import check_contact_grid, check_max_events, real_array, simulate_batch
from sim.ice.params import FCV1_ICE
from sim.ice.stepped import (
    DEFAULT_MAX_STEPS,
    MAX_INITIAL_OVERLAP_M,
    SteppedContacts,
    SteppedResult,
    simulate_stepped,
)
from sim.multistone import SimulationResult, simulate
from sim.params import Sheet, Stone, real

__all__ = [
    "DC3_STONE",
    "DC3Shots",
    "DC3Contacts",
    "CONTACT_FRICTION",
    "HACK_SHEET_X_M",
    "HACK_SIM_Y_M",
    "TEE_Y_M",
    "HOG_LINE_Y_M",
    "BACK_LINE_Y_M",
    "BACK_BOARD_Y_M",
    "NEAR_BOARD_Y_M",
    "SHEET_WIDTH_M",
    "HOUSE_RADIUS_M",
    "SHOT_SPIN_RAD_S",
    "MAX_SHOT_SPEED_M_S",
    "MAX_LAYOUT_STONES",
    "to_sheet",
    "from_sheet",
    "velocity_to_sheet",
    "velocity_from_sheet",
    "DEFAULT_MAX_EVENTS",
    "DC3_STEP_S",
    "engine_sheet",
    "simulate_shots",
]

# DC3's lines in its simulation frame (coordinate.hpp), as single-precision literals there.
_HOG_SIM = 10.9725
_TEE_SIM = 17.3735
_BACK_LINE_SIM = 19.2025
_HACK_SIM = 21.0315
_BACK_BOARD_SIM = 22.8605
_PI = 3.14159265359  # DC3's kPi
_DT = 1e-3  # DC3's step [s]

DC3_STEP_S = _DT
"""DC3's step [s]: the fast mode's default ``contact_grid_s`` (the normal of its contacts)."""

HACK_SIM_Y_M = _HACK_SIM
"""Distance [m] from the middle of the sheet to the hack (DC3's simulation frame)."""

TEE_Y_M = 38.405
"""y of the tee in the shot frame [m] (17.3735 + 21.0315)."""

HOG_LINE_Y_M = 32.004
"""y of the far hog line in the shot frame [m] (10.9725 + 21.0315)."""

BACK_LINE_Y_M = 40.234
"""y of the far back line in the shot frame [m] (19.2025 + 21.0315)."""

BACK_BOARD_Y_M = 43.892
"""y of the far end board in the shot frame [m] (22.8605 + 21.0315)."""

NEAR_BOARD_Y_M = -1.829
"""y of the near end board in the shot frame [m] (21.0315 - 22.8605)."""

SHEET_WIDTH_M = 4.75
"""DC3's default sheet width [m] (``GameSetting::sheet_width``); side lines at x = +-2.375."""

HOUSE_RADIUS_M = 1.829
"""Radius of the house [m] (``coordinate::kHouseRadius``)."""

HACK_SHEET_X_M = 1.829
"""x of the hack's centre in curlbot's sheet frame S [m] (DC3: board to hack 1.829 m)."""

SHOT_SPIN_RAD_S = 1.5707963705062866
"""|spin| of a DC3 shot [rad/s]: ``kPi / 2`` in single precision (``ccw`` +, ``cw`` -)."""

MAX_SHOT_SPEED_M_S = 4.0
"""Largest shot speed [m/s] accepted: DC3's players clamp their shots to 4 m/s
(``PlayerNormalDistFactory::max_speed``)."""

MAX_LAYOUT_STONES = 15
"""Largest number of resting stones: DC3's sheet holds 16 stones, one of them thrown."""

CONTACT_FRICTION = 0.2
"""Box2D fixture friction of a DC3 stone (stone-stone contacts: sqrt(0.2 * 0.2))."""

DEFAULT_MAX_EVENTS = 5_000
"""Default cap on the events of one shot in the fast mode (as :func:`sim.batch.simulate_batch`)."""

DC3_STONE = Stone(
    radius_m=0.145,
    mass_kg=19.96,
    friction_force_n=1.4995,
    restitution=1.0,
    contact_friction=CONTACT_FRICTION,
)
"""DC3's stone (``kStoneRadius``, ``kStoneMass``, Box2D restitution 1 and friction 0.2).

``friction_force_n`` is used only by the paper's constant-friction ice (DC3's friction is FCV1's
speed-dependent law, :data:`sim.ice.params.FCV1_ICE`): it is the constant force that makes a
straight glide as long as FCV1's straight draw to the tee. FCV1 stops a stone launched at
2.40214 m/s after 38.405 m (``integral of v dv / (g mu(v))``), which a constant deceleration
does with ``mu = v0**2 / (2 g d) = 0.0076605``, i.e. ``F = m g mu = 1.4995 N``."""


class DC3Shots(NamedTuple):
    """The outcome of :func:`simulate_shots`, in DC3's shot frame.

    Attributes:
        positions: (N, 1 + M, 2) centres [m] at rest, the thrown stone first, then the layout's
            stones in their order; NaN for a stone out of play.
        in_play: (N, 1 + M) booleans.
        track_times: (T,) times [s] of the tracked shot's recorded states, or None.
        track_positions: (T, 1 + M, 2) centres [m] of the tracked shot at those times (NaN once
            out of play), or None.
        contacts: The stone-stone contacts of every shot (:class:`DC3Contacts`), with
            ``contacts=True``; else None.
    """

    positions: NDArray[np.float64]
    in_play: NDArray[np.bool_]
    track_times: NDArray[np.float64] | None = None
    track_positions: NDArray[np.float64] | None = None
    contacts: DC3Contacts | None = None


class DC3Contacts(NamedTuple):
    """Which pairs of stones touched in each shot, and how each pair's first contact began.

    The stepped mode's contact is Box2D's (:class:`sim.ice.stepped.SteppedContacts`): found
    at the start of the first step at which the centres are at most ``2 r`` apart, so the
    stones overlap by what that step's motion made. The fast mode's is an impact of the event
    engine (a binary impact, or a loaded pair of a cluster impact), at the instant the stones
    touch.

    Attributes:
        pairs: (P, 2) the pairs ``(i, j)``, ``i < j``, of the results' 1 + M stones (0 the
            thrown stone), i major.
        touched: (N, P) booleans: the pair made contact in the shot.
        time_s: (N, P) the time [s] its first contact began (the start of the step in the
            stepped mode; NaN for a pair that never touched).
        offset: (N, P, 2) ``p_j - p_i`` [m] in the shot frame when its first contact began
            (NaN for a pair that never touched).
        velocity: (N, P, 2) ``v_j - v_i`` [m/s] in the shot frame just before that contact's
            impulse (NaN likewise).
    """

    pairs: NDArray[np.intp]
    touched: NDArray[np.bool_]
    time_s: NDArray[np.float64]
    offset: NDArray[np.float64]
    velocity: NDArray[np.float64]


def _points(name: str, value: ArrayLike) -> NDArray[np.float64]:
    """``value`` as a finite float array whose last axis has length 2 (real numbers only:
    strings and booleans are refused)."""
    arr = real_array(name, value)
    if arr.ndim < 1 or arr.shape[-1] != 2:
        raise InvalidParameter(name, arr.shape, "an array whose last axis is (x, y)")
    refuse_first(name, arr, ~np.isfinite(arr), "finite coordinates [m]")
    return arr


def to_sheet(xy_dc: ArrayLike) -> NDArray[np.float64]:
    """Positions from DC3's shot frame to curlbot's sheet frame S.

    Args:
        xy_dc: (..., 2) positions [m] in the shot frame (origin at the hack, +y to the far house,
            +x to the thrower's right).

    Returns:
        (..., 2) positions [m] in S: ``(1.829 + y, -x)``.
    """
    p = _points("xy_dc", xy_dc)
    return np.stack([HACK_SHEET_X_M + p[..., 1], -p[..., 0]], axis=-1)


def from_sheet(xy_sheet: ArrayLike) -> NDArray[np.float64]:
    """Positions from curlbot's sheet frame S to DC3's shot frame (inverse of :func:`to_sheet`).

    Args:
        xy_sheet: (..., 2) positions [m] in S.

    Returns:
        (..., 2) positions [m] in the shot frame: ``(-y, x - 1.829)``.
    """
    p = _points("xy_sheet", xy_sheet)
    return np.stack([-p[..., 1], p[..., 0] - HACK_SHEET_X_M], axis=-1)


def velocity_to_sheet(v_dc: ArrayLike) -> NDArray[np.float64]:
    """Velocities from DC3's shot frame to the sheet frame S (a rotation: ``(vy, -vx)``).

    Args:
        v_dc: (..., 2) velocities [m/s] in the shot frame.

    Returns:
        (..., 2) velocities [m/s] in S. Spins [rad/s] need no conversion.
    """
    v = _points("v_dc", v_dc)
    return np.stack([v[..., 1], -v[..., 0]], axis=-1)


def velocity_from_sheet(v_sheet: ArrayLike) -> NDArray[np.float64]:
    """Velocities from the sheet frame S to DC3's shot frame (``(-vy, vx)``).

    Args:
        v_sheet: (..., 2) velocities [m/s] in S.

    Returns:
        (..., 2) velocities [m/s] in the shot frame.
    """
    v = _points("v_sheet", v_sheet)
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def _shots(vx: ArrayLike, vy: ArrayLike, ccw: ArrayLike):
    """The shots as 1-D arrays of one length N (scalars broadcast)."""
    arrays = [real_array(name, value) for name, value in (("vx", vx), ("vy", vy))]
    for name, a in zip(("vx", "vy"), arrays, strict=True):
        refuse_first(name, a, ~np.isfinite(a), "finite velocities [m/s]")
    spin = np.asarray(ccw)
    if spin.dtype != np.bool_:
        raise InvalidParameter("ccw", ccw, "booleans (True: ccw, +pi/2 rad/s; False: cw)")
    for name, a in (("vx", arrays[0]), ("vy", arrays[1]), ("ccw", spin)):
        if a.ndim > 1:
            raise InvalidParameter(name, a.shape, "a scalar or a 1-D array of N shots")
    try:
        a_vx, a_vy, a_ccw = np.broadcast_arrays(np.atleast_1d(arrays[0]), arrays[1], spin)
    except ValueError as e:
        shapes = (arrays[0].shape, arrays[1].shape, spin.shape)
        raise InvalidParameter("vx, vy, ccw", shapes, "arrays of one length N") from e
    speed = np.hypot(a_vx, a_vy)
    if speed.size and speed.max() > MAX_SHOT_SPEED_M_S:
        raise InvalidParameter(
            "speed", float(speed.max()), f"<= {MAX_SHOT_SPEED_M_S:g} m/s (DC3's largest shot)"
        )
    return a_vx, a_vy, a_ccw


def _layout(layout_xy: ArrayLike | None, width: float) -> NDArray[np.float64]:
    """The resting stones as an (M, 2) array on DC3's sheet."""
    if layout_xy is None:
        return np.zeros((0, 2))
    lay = _points("layout_xy", layout_xy)
    if lay.ndim != 2:
        raise InvalidParameter("layout_xy", lay.shape, "an array of shape (M, 2)")
    if lay.shape[0] > MAX_LAYOUT_STONES:
        raise InvalidParameter("layout_xy", lay.shape, f"at most {MAX_LAYOUT_STONES} stones")
    off = (np.abs(lay[:, 0]) > 0.5 * width) | (lay[:, 1] < NEAR_BOARD_Y_M)
    off |= lay[:, 1] > BACK_BOARD_Y_M
    if off.any():
        i = int(np.flatnonzero(off)[0])
        raise InvalidParameter(
            f"layout_xy[{i}]",
            tuple(lay[i]),
            f"a centre on the sheet: |x| <= {0.5 * width:g} m, "
            f"{NEAR_BOARD_Y_M:g} <= y <= {BACK_BOARD_Y_M:g} m",
        )
    return lay


def _in_play_rule(dtype, width: float):
    """DC3's check before each step (``IsStoneValidWhileSimulation``), simulation frame."""
    f = dtype
    r = f(DC3_STONE.radius_m)
    half = f(width) / f(2)
    back = f(_BACK_LINE_SIM)
    board = f(_BACK_BOARD_SIM)

    def in_play(x: NDArray, y: NDArray) -> NDArray:
        return (x + r < half) & (x - r > -half) & (y - r < back) & (y - r > -board)

    return in_play


def simulate_shots(
    vx: ArrayLike,
    vy: ArrayLike,
    ccw: ArrayLike,
    layout_xy: ArrayLike | None = None,
    mode: str = "stepped",
    *,
    sheet_width_m: float = SHEET_WIDTH_M,
    dtype: type = np.float32,
    max_steps: int = DEFAULT_MAX_STEPS,
    max_events: int = DEFAULT_MAX_EVENTS,
    track: int | None = None,
    thrown_index: int = 0,
    contacts: bool = False,
    contact_grid_s: float | None = DC3_STEP_S,
) -> DC3Shots:
    """Take N shots, each against the same resting layout, as Digital Curling 3 takes them.

    The shot, the model, the rules and the two modes are in the module docstring. In the
    stepped mode the stones are simulated in the layout's order with the thrown stone at place
    ``thrown_index``: the order decides which body of a contact is Box2D's A (the body whose
    broad-phase proxy came first), which changes the last bits of an impact and, through them,
    a hit's outcome by up to a few tenths of a millimetre. A fresh DC3 simulator enables its
    bodies in the order of their slots (team 0's stones 0-7, then team 1's 8-15; see
    ``GameState::StonesIndexToAllStonesIndex``): to match it, give the layout in slot order and
    the thrown stone's rank among the slots here.

    Args:
        vx: Shot velocities' x [m/s] in the shot frame (+x to the thrower's right), a scalar or
            (N,).
        vy: Shot velocities' y [m/s] (towards the far house), a scalar or (N,); every speed at
            most 4 m/s.
        ccw: Booleans, a scalar or (N,): True for ``ccw`` (+pi/2 rad/s, curls to -x), False for
            ``cw`` (-pi/2 rad/s).
        layout_xy: (M, 2) resting stones [m] in the shot frame, M <= 15, centres on the sheet
            (|x| <= w/2, -1.829 <= y <= 43.892); None for an empty sheet. Stones overlapping by
            more than 5 mm are refused.
        mode: ``"stepped"`` (DC3's 1 ms steps, exact) or ``"fast"`` (curlbot's exact event
            engine in double precision, DC3's rules applied).
        sheet_width_m: The sheet width [m] (DC3's ``GameSetting::sheet_width``), in (0.29, 10].
        dtype: Stepped mode: ``numpy.float32`` (DC3's precision) or ``numpy.float64`` (the same
            model in double precision, to measure what single precision changes). The fast
            mode computes in double precision whatever it is.
        max_steps: Stepped mode: cap on the 1 ms steps of the call.
        max_events: Fast mode: cap on the events of each shot (its event steps plus the work
            of its cluster impacts, as in :func:`sim.batch.run_lanes`).
        track: Index of one shot whose stones' positions are recorded at every 1 ms step (in
            the fast mode: sampled every 1 ms from the exact paths, up to the rest), or None.
        thrown_index: The thrown stone's place in the simulated order of the stones, in
            [0, M] (0: before the layout's stones); the fast mode's result does not depend on
            it. The results keep the thrown stone first.
        contacts: Whether to report the stone-stone contacts (:class:`DC3Contacts`). The fast
            mode then runs the shots one at a time (several times slower).
        contact_grid_s: Fast mode: the step [s] whose contact normal an isolated pair's impact
            takes (:func:`sim.batch.simulate_batch`): DC3's 1 ms by default (DC3's answers,
            fast), None for the exact normal at touching (the limit of DC3's model as its step
            shrinks).

    Returns:
        A :class:`DC3Shots`: positions (N, 1 + M, 2) [m] in the shot frame (NaN where out of
        play) and in-play flags (N, 1 + M).

    Raises:
        InvalidParameter: NaN or infinite input, a speed beyond 4 m/s, a layout stone off the
            sheet, more than 15 layout stones, arrays of the wrong shape, an unknown mode, a
            ``contact_grid_s`` neither None nor in (0, 0.01] s.
        OverlappingStones: Two stones (the thrown stone at the hack included) overlap by more
            than 5 mm.
        EventLimitExceeded: A shot is not at rest after ``max_steps`` steps (stepped mode) or
            needs more than ``max_events`` events (fast mode).
    """
    width = _check_options(mode, sheet_width_m, dtype)
    a_vx, a_vy, a_ccw = _shots(vx, vy, ccw)
    lay = _layout(layout_xy, width)
    order = _simulation_order(thrown_index, lay.shape[0])
    if not isinstance(contacts, bool | np.bool_):
        raise InvalidParameter("contacts", contacts, "True or False")
    grid = check_contact_grid(contact_grid_s)
    if mode == "fast":
        events = check_max_events(max_events)
        found = _track(track, a_vx.size)
        return _fast_shots(a_vx, a_vy, a_ccw, lay, width, (events, grid), found, bool(contacts))
    return _stepped_shots(
        a_vx, a_vy, a_ccw, lay, width, dtype, (max_steps, track, bool(contacts)), order
    )


def _check_options(mode: str, sheet_width_m: float, dtype: type) -> float:
    """The mode, the sheet width (returned as a float) and the dtype of :func:`simulate_shots`
    checked."""
    if mode not in ("stepped", "fast"):
        raise InvalidParameter("mode", mode, "'stepped' or 'fast'")
    width = real("sheet_width_m", sheet_width_m)
    if not 2.0 * DC3_STONE.radius_m < width <= 10.0:
        raise InvalidParameter("sheet_width_m", sheet_width_m, "in (0.29, 10] m")
    if dtype not in (np.float32, np.float64):
        raise InvalidParameter("dtype", dtype, "numpy.float32 or numpy.float64")
    return width


def _simulation_order(thrown_index: int, m: int) -> NDArray[np.intp]:
    """``order[k]``: the stone (0 thrown, 1 + i the layout's i-th) simulated at place ``k``,
    with the thrown stone at place ``thrown_index`` (checked to be in [0, m])."""
    if (
        isinstance(thrown_index, bool)
        or not isinstance(thrown_index, int | np.integer)
        or not 0 <= thrown_index <= m
    ):
        raise InvalidParameter("thrown_index", thrown_index, f"an integer in [0, {m}]")
    return np.r_[np.arange(1, thrown_index + 1), 0, np.arange(thrown_index + 1, m + 1)]


def _stepped_shots(
    a_vx: NDArray,
    a_vy: NDArray,
    a_ccw: NDArray,
    lay: NDArray,
    width: float,
    dtype: type,
    run: tuple[int, int | None, bool],
    order: NDArray[np.intp],
) -> DC3Shots:
    """The stepped mode of :func:`simulate_shots` on checked input: DC3's initial state in its
    simulation frame, each number rounded as DC3 rounds it, through
    :func:`sim.ice.stepped.simulate_stepped` in the simulated ``order`` of the stones (``run``:
    ``max_steps``, ``track``, ``contacts``)."""
    max_steps, track, contacts = run
    n, m = a_vx.size, lay.shape[0]
    f: Any = dtype
    hack = f(_HACK_SIM)
    pos = np.zeros((n, 1 + m, 2), dtype=f)
    pos[:, 0, 1] = f(0) - hack
    pos[:, 1:, 0] = lay[:, 0].astype(f)
    pos[:, 1:, 1] = lay[:, 1].astype(f) - hack
    vel = np.zeros((n, 1 + m, 2), dtype=f)
    vel[:, 0, 0] = a_vx.astype(f)
    vel[:, 0, 1] = a_vy.astype(f)
    spin = np.zeros((n, 1 + m), dtype=f)
    spin[:, 0] = np.where(a_ccw, f(1), f(-1)) * (f(_PI) / f(2))
    try:
        result = simulate_stepped(
            pos[:, order],
            vel[:, order],
            spin[:, order],
            FCV1_ICE,
            radius_m=DC3_STONE.radius_m,
            mass_kg=DC3_STONE.mass_kg,
            contact_friction=CONTACT_FRICTION,
            restitution=DC3_STONE.restitution,
            dt=_DT,
            max_steps=max_steps,
            dtype=dtype,
            in_play_fn=_in_play_rule(dtype, width),
            track=track,
            contacts=contacts,
        )
    except OverlappingStones as e:
        i, j = sorted((int(order[e.i]), int(order[e.j])))
        raise OverlappingStones(i, j, e.distance_m, e.minimum_m) from None
    return _stepped_outcome(result, order, f)


def _stepped_outcome(result: SteppedResult, order: NDArray[np.intp], f: Any) -> DC3Shots:
    """The stepped run's ``result`` (stones in the simulated ``order``) in the shot frame, DC3's
    rule at rest applied: out of play unless beyond the far hog line (``IsStoneInPlayArea``)."""
    place = np.argsort(order)
    hack = f(_HACK_SIM)
    r = f(DC3_STONE.radius_m)
    x_sim = result.positions[:, place, 0]
    y_sim = result.positions[:, place, 1]
    in_play = result.in_play[:, place] & (y_sim - r > f(_HOG_SIM))
    out = np.stack([x_sim, y_sim + hack], axis=-1).astype(np.float64)
    out[~in_play] = np.nan
    times = track_pos = None
    if result.track_positions is not None:
        track_pos = result.track_positions[:, place].copy()
        track_pos[..., 1] = (track_pos[..., 1].astype(f) + hack).astype(np.float64)
        times = result.track_times
    found = None if result.contacts is None else _stepped_contacts(result.contacts, order)
    return DC3Shots(out, in_play, times, track_pos, found)


def _stepped_contacts(log: SteppedContacts, order: NDArray[np.intp]) -> DC3Contacts:
    """The stepped mode's contacts (pairs of simulated places) in the results' order of the
    stones (``order[k]``: the stone at place ``k``)."""
    k = order.size
    i, j = np.triu_indices(k, 1)
    index = np.zeros((k, k), dtype=np.intp)
    index[i, j] = index[j, i] = np.arange(i.size)
    a, b = order[log.pairs[:, 0]], order[log.pairs[:, 1]]
    to = index[a, b]
    sign = np.where(a > b, -1.0, 1.0)[None, :, None]  # the pair's stones in the other order
    touched = np.zeros(log.first_step.shape, dtype=bool)
    touched[:, to] = log.first_step >= 0
    time_s = np.full(log.first_step.shape, np.nan)
    time_s[:, to] = np.where(log.first_step >= 0, log.first_step * _DT, np.nan)
    offset = np.full(log.offset.shape, np.nan)
    velocity = np.full(log.velocity.shape, np.nan)
    offset[:, to] = sign * log.offset
    velocity[:, to] = sign * log.velocity
    return DC3Contacts(np.stack([i, j], axis=-1), touched, time_s, offset, velocity)


def _track(track: int | None, n: int) -> int | None:
    """``track`` checked to be None or a shot index in [0, n)."""
    if track is None:
        return None
    if isinstance(track, bool) or not isinstance(track, int | np.integer):
        raise InvalidParameter("track", track, "a shot index or None")
    if not 0 <= track < n:
        raise InvalidParameter("track", track, f"in [0, {n - 1}]")
    return int(track)


def engine_sheet(width: float = SHEET_WIDTH_M) -> Sheet:
    """DC3's play area as the event engine's :class:`sim.params.Sheet`, in the sheet frame S.

    The side lines at ``y = +-width / 2``, the back line at ``x = 42.063`` (DC3's far back
    line), the bottom line at the near end board (``x = 0``) and the end board at ``x = 45.721``;
    the start line is the hack (1.829), the throw line the near hog line (11.888) and the house
    the far one (40.234, radius 1.829, less on a sheet narrower than 3.658 m, where only the
    engine's check of the house needs it). The far hog line is not given to the engine: the fast
    mode applies DC3's rule at rest itself.
    """
    return Sheet(
        length_m=HACK_SHEET_X_M + BACK_BOARD_Y_M,
        width_m=width,
        start_line_m=HACK_SHEET_X_M,
        throw_line_m=HACK_SHEET_X_M + (_HACK_SIM - _HOG_SIM),
        house_center_m=HACK_SHEET_X_M + TEE_Y_M,
        house_radius_m=min(HOUSE_RADIUS_M, 0.5 * width),
        back_line_m=HACK_SHEET_X_M + BACK_LINE_Y_M,
    )


class _FastSetup(NamedTuple):
    """The fast mode's input to the event engine (sheet frame S).

    Attributes:
        position, velocity: (N, K, 2) the stones in play at the start [m], [m/s]: the thrown
            stone, then the layout's stones DC3 keeps before its first step.
        spin: (N, K) spins [rad/s].
        kept: (K,) the results' index of each of the K stones.
        sheet: The engine's sheet (:func:`engine_sheet`).
        speed, heading: (N,) the thrown stone's launch [m/s], [rad] (its velocity is
            ``speed (cos heading, sin heading)``, as :func:`sim.batch.simulate_batch` makes it).
    """

    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    spin: NDArray[np.float64]
    kept: NDArray[np.intp]
    sheet: Sheet
    speed: NDArray[np.float64]
    heading: NDArray[np.float64]


def _fast_setup(
    a_vx: NDArray, a_vy: NDArray, a_ccw: NDArray, lay: NDArray, width: float
) -> _FastSetup:
    """The engine's input for the fast mode: the layout's stones out of play by DC3's rule at
    the start left out (DC3 removes them before its first step), overlaps of at most 5 mm
    (which DC3 allows) moved apart to touching (:func:`_separated`)."""
    n = a_vx.size
    r = DC3_STONE.radius_m
    stones = np.concatenate([np.zeros((1, 2)), lay])
    _check_overlap(stones, r)
    xy = to_sheet(stones)
    keep = _sheet_in_play(xy, width)
    keep[0] = True
    kept = np.flatnonzero(keep)
    xy = _separated(xy[kept], r)
    position = np.broadcast_to(xy, (n, kept.size, 2)).copy()
    # The launch as simulate_batch takes it (speed and heading), and the velocity it makes.
    v = velocity_to_sheet(np.stack([a_vx, a_vy], axis=-1))
    speed, heading = np.hypot(v[:, 0], v[:, 1]), np.arctan2(v[:, 1], v[:, 0])
    velocity = np.zeros((n, kept.size, 2))
    velocity[:, 0, 0], velocity[:, 0, 1] = speed * np.cos(heading), speed * np.sin(heading)
    spin = np.zeros((n, kept.size))
    spin[:, 0] = np.where(a_ccw, 1.0, -1.0) * (_PI / 2.0)
    return _FastSetup(position, velocity, spin, kept, engine_sheet(width), speed, heading)


def _sheet_in_play(xy: NDArray, width: float) -> NDArray[np.bool_]:
    """DC3's play area while moving (``IsStoneValidWhileSimulation``) for centres ``xy``
    (..., 2) [m] in the sheet frame: clear of both side lines, not wholly beyond the far back
    line, the near edge short of the near end board."""
    r = DC3_STONE.radius_m
    back = HACK_SHEET_X_M + BACK_LINE_Y_M
    return (np.abs(xy[..., 1]) + r < 0.5 * width) & (xy[..., 0] - r < back) & (xy[..., 0] > r)


def _check_overlap(stones: NDArray, r: float) -> None:
    """OverlappingStones for the first pair of ``stones`` (K, 2) closer than ``2 r - 5 mm``
    (as the stepped mode refuses them)."""
    i, j = np.triu_indices(len(stones), 1)
    dist = np.hypot(*(stones[j] - stones[i]).T)
    limit = 2.0 * r - MAX_INITIAL_OVERLAP_M
    bad = np.flatnonzero(dist < limit)
    if bad.size:
        q = int(bad[0])
        raise OverlappingStones(int(i[q]), int(j[q]), float(dist[q]), limit)


_SEPARATION_PASSES = 64


def _separated(xy: NDArray, r: float) -> NDArray:
    """``xy`` (K, 2) with overlapping stones (by at most 5 mm) moved apart along their line of
    centres until none overlaps: each pass moves both stones of every overlapping pair by half
    the overlap (the thrown stone, first, stays at the hack and its partner takes the whole).
    The event engine needs stones that do not overlap."""
    xy = xy.copy()
    i, j = np.triu_indices(len(xy), 1)
    for _ in range(_SEPARATION_PASSES):
        d = xy[j] - xy[i]
        dist = np.hypot(d[:, 0], d[:, 1])
        bad = np.flatnonzero(dist < 2.0 * r)
        if not bad.size:
            return xy
        push = ((2.0 * r - dist[bad]) * (1.0 + 1e-9) / dist[bad])[:, None] * d[bad]
        share = np.where(i[bad] == 0, 0.0, 0.5)[:, None]
        np.add.at(xy, i[bad], -share * push)
        np.add.at(xy, j[bad], (1.0 - share) * push)
    raise OverlappingStones(int(i[bad[0]]), int(j[bad[0]]), float(dist[bad[0]]), 2.0 * r)


def _fast_shots(
    a_vx: NDArray,
    a_vy: NDArray,
    a_ccw: NDArray,
    lay: NDArray,
    width: float,
    engine: tuple[int, float | None],
    track: int | None,
    contacts: bool,
) -> DC3Shots:
    """The fast mode of :func:`simulate_shots` on checked input: every shot at once through
    :func:`sim.batch.simulate_batch` on FCV1 ice (with ``contacts``, one at a time through
    :func:`_fast_run`, the same engine, which reports its impacts), then DC3's rules at rest
    (``engine``: ``max_events`` and ``contact_grid_s``)."""
    max_events, grid = engine
    setup = _fast_setup(a_vx, a_vy, a_ccw, lay, width)
    n, k = a_vx.size, 1 + lay.shape[0]
    runs = [_fast_run(setup, q, engine) for q in range(n)] if contacts else []
    if not n:
        rest, engine_in = np.zeros((0, setup.kept.size, 2)), np.zeros((0, setup.kept.size), bool)
    elif contacts:
        rest = np.stack([run.final_xy for run in runs])
        engine_in = np.stack([run.in_play for run in runs])
    else:
        hack = setup.position[0, 0]
        result = simulate_batch(
            hack[1], setup.speed, setup.heading, setup.position[0, 1:], setup.sheet, DC3_STONE,
            hack[0], spin=setup.spin[:, 0], ice=FCV1_ICE, max_events=max_events,
            contact_grid_s=grid,
        )  # fmt: skip
        rest, engine_in = result.final_xy, result.in_play
    in_play = np.zeros((n, k), dtype=bool)
    in_play[:, setup.kept] = engine_in & _at_rest_in_play(rest, width)
    out = np.full((n, k, 2), np.nan)
    out[:, setup.kept] = from_sheet(rest)
    out[~in_play] = np.nan
    times = track_pos = None
    if track is not None:
        run = runs[track] if contacts else _fast_run(setup, track, engine)
        times, track_pos = _fast_track(run, setup.kept, width, k)
    found = _fast_contacts(runs, setup.kept, k) if contacts else None
    return DC3Shots(out, in_play, times, track_pos, found)


def _fast_run(setup: _FastSetup, q: int, engine: tuple[int, float | None]) -> SimulationResult:
    """Shot ``q`` of ``setup`` alone through :func:`sim.multistone.simulate` (its events and
    exact paths), with ``engine``'s ``max_events`` and ``contact_grid_s``."""
    max_events, grid = engine
    p, v, w = setup.position[q], setup.velocity[q], setup.spin[q]
    try:
        return simulate(
            p, v, setup.sheet, DC3_STONE, max_events=max_events, spins=w, ice=FCV1_ICE,
            contact_grid_s=grid,
        )  # fmt: skip
    except EventLimitExceeded as error:
        raise EventLimitExceeded(error.limit, error.time_s, q, error.argument) from None


def _fast_contacts(runs: list[SimulationResult], kept: NDArray[np.intp], k: int) -> DC3Contacts:
    """The first contact of every pair in each run (its impacts), in the results' order of the
    ``k`` stones (``kept`` maps the engine's stones to it) and the shot frame."""
    i, j = np.triu_indices(k, 1)
    index = np.zeros((k, k), dtype=np.intp)
    index[i, j] = np.arange(i.size)
    touched = np.zeros((len(runs), i.size), dtype=bool)
    time_s = np.full((len(runs), i.size), np.nan)
    offset = np.full((len(runs), i.size, 2), np.nan)
    velocity = np.full((len(runs), i.size, 2), np.nan)
    for q, run in enumerate(runs):
        for event in run.events:
            p = index[kept[event.i], kept[event.j]]
            if touched[q, p]:
                continue
            touched[q, p] = True
            time_s[q, p] = event.time_s
            v = run.sample_velocity([event.time_s], limit="before")[0]
            offset[q, p] = velocity_from_sheet(2.0 * DC3_STONE.radius_m * np.array(event.normal))
            velocity[q, p] = velocity_from_sheet(v[event.j] - v[event.i])
    return DC3Contacts(np.stack([i, j], axis=-1), touched, time_s, offset, velocity)


def _at_rest_in_play(xy: NDArray, width: float) -> NDArray[np.bool_]:
    """DC3's rules on top of the engine's for stones at rest at ``xy`` (..., 2) [m], sheet
    frame: the near edge short of the near end board (the engine's bottom line is passed only
    when a stone is wholly behind it), and wholly beyond the far hog line."""
    r = DC3_STONE.radius_m
    hog = HACK_SHEET_X_M + HOG_LINE_Y_M
    return _sheet_in_play(xy, width) & (xy[..., 0] - r > hog)


def _fast_track(
    run: SimulationResult, kept: NDArray[np.intp], width: float, k: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Times [s] every 1 ms from 0 to the rest of the tracked shot's ``run`` and its ``k``
    stones' centres then [m] in the shot frame (NaN once out of play: from the engine's
    departures, and from the first sample at which a stone breaks DC3's play-area rule while
    moving), sampled from the exact paths."""
    times = np.arange(int(np.ceil(run.rest_time_s / _DT)) + 1, dtype=np.float64) * _DT
    xy = run.sample(times)
    gone = np.zeros(xy.shape[:2], dtype=bool)
    for event in run.out_events:
        gone[times >= event.time_s, event.index] = True
    gone |= np.logical_or.accumulate(~_sheet_in_play(xy, width), axis=0)
    positions: NDArray[np.float64] = np.full((times.size, k, 2), np.nan)
    positions[:, kept] = np.where(gone[..., None], np.nan, from_sheet(xy))
    return times, positions
