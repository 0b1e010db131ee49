"""The vector-form stone model against the paper's printed equations (section II).

Each ``paper_eq*`` helper below is the equation exactly as printed, with tan(phi0) and the
printed choice of quadratic root. They are defined only where tan is finite and the printed
root is the physical one (motion towards +x), so the tests draw inputs from that domain.
Tolerances: both sides are closed forms in double precision on O(10 m) quantities, so 1e-9 m
leaves three orders of magnitude for cancellation in the quadratic formulas.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from sim.model import collides, first_contact, forward_single_collision, glide_end
from sim.params import PAPER_STONE

F = PAPER_STONE.friction_force_n
M = PAPER_STONE.mass_kg
R = PAPER_STONE.radius_m
TOL = 1e-9


def paper_eq6(x0, y0, u0, phi0):
    x1 = x0 + M * u0**2 / (2 * F * math.sqrt(1 + math.tan(phi0) ** 2))
    return x1, y0 + (x1 - x0) * math.tan(phi0)


def paper_eq2(x0, y0, phi0, x2, y2):
    t = math.tan(phi0)
    return abs(x2 * t - y2 - x0 * t + y0) / math.sqrt(1 + t * t)


def paper_eq5(x0, y0, u0, phi0, x2, y2):
    x1, y1 = paper_eq6(x0, y0, u0, phi0)
    if x1 >= x2:
        return paper_eq2(x0, y0, phi0, x2, y2) <= 2 * R
    return math.hypot(x2 - x1, y2 - y1) <= 2 * R


def paper_eq9_11(x0, y0, u0, phi0, x2, y2):
    """Contact point (eq 8-10) and speed at contact (eq 11)."""
    t = math.tan(phi0)
    a = 1 + t * t
    b = -2 * (x2 + (x0 * t + y2 - y0) * t)
    c = x2**2 + (x0 * t + y2 - y0) ** 2 - 4 * R**2
    x1 = (-b - math.sqrt(b * b - 4 * a * c)) / (2 * a)
    y1 = y0 + (x1 - x0) * t
    v0 = math.sqrt(u0**2 - 2 * F / M * math.hypot(x1 - x0, y1 - y0))
    return x1, y1, v0


def paper_eq12_19(x0, y0, u0, phi0, x2, y2):
    """Rest positions after one collision, eq 12 and eq 15-16 (b with its tan) and eq 19."""
    x1, y1, v0 = paper_eq9_11(x0, y0, u0, phi0, x2, y2)
    phi02 = math.atan((y2 - y1) / (x2 - x1)) - phi0
    v1, v2 = v0 * math.sin(phi02), v0 * math.cos(phi02)
    th = math.tan(phi0 + phi02)
    d2 = M * v2**2 / (2 * F)
    a = 1 + th * th
    b = -2 * (x2 + (x1 * th + y2 - y1) * th)
    c = x2**2 + (x1 * th + y2 - y1) ** 2 - d2**2
    x2g = (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)
    y2g = y1 + (x2g - x1) * th
    cot = 1 / math.tan(phi0 + phi02)
    x1g = x1 + M * v1**2 / (2 * F * math.sqrt(1 + cot * cot))
    y1g = y1 - (x1g - x1) * cot
    return (x1g, y1g), (x2g, y2g), (v1, v2)


headings = st.floats(-1.2, 1.2)
speeds = st.floats(0.05, 2.5)


@settings(max_examples=300, deadline=None)
@given(y0=st.floats(-0.7, 0.7), u0=speeds, phi0=headings)
def test_free_glide_matches_eq6(y0, u0, phi0):
    """Eq 6 as printed equals the vector form for headings with cos(phi0) > 0."""
    x, y = glide_end(3.3, y0, u0, phi0)
    xp, yp = paper_eq6(3.3, y0, u0, phi0)
    assert abs(x - xp) < TOL and abs(y - yp) < TOL


@settings(max_examples=300, deadline=None)
@given(
    y0=st.floats(-0.7, 0.7),
    u0=speeds,
    phi0=st.floats(-0.5, 0.5),
    x2=st.floats(5.0, 9.9),
    y2=st.floats(-0.7, 0.7),
)
def test_collision_judgement_matches_eq5_where_its_cases_are_exact(y0, u0, phi0, x2, y2):
    """Eq 5 agrees with the exact judgement wherever its x-comparison picks the right case.

    Eq 5 tests the line distance when the path ends beyond x_2 and the end-point distance
    otherwise; that is exact when "x_1 >= x_2" coincides with "the stone passes the foot of the
    perpendicular from (x_2, y_2)", and the tested inputs are restricted to that case.
    """
    x1, y1 = paper_eq6(3.3, y0, u0, phi0)
    ux, uy = math.cos(phi0), math.sin(phi0)
    s_foot = (x2 - 3.3) * ux + (y2 - y0) * uy
    length = u0**2 / (2 * PAPER_STONE.deceleration_m_s2)
    assume((x1 >= x2) == (length >= s_foot))
    assert bool(collides(3.3, y0, u0, phi0, x2, y2)) == paper_eq5(3.3, y0, u0, phi0, x2, y2)


def _hits(y0, u0, phi0, x2, y2):
    c = first_contact(3.3, y0, u0, phi0, x2, y2)
    return bool(c.hit) and c.path_length > 0


@settings(max_examples=300, deadline=None)
@given(
    y0=st.floats(-0.5, 0.5),
    u0=st.floats(1.0, 2.5),
    phi0=st.floats(-0.2, 0.2),
    x2=st.floats(6.0, 9.5),
    offset=st.floats(-0.19, 0.19),
)
def test_one_collision_matches_eq7_to_19(y0, u0, phi0, x2, offset):
    """Contact point, speed and both rest positions equal eq 8-12, 15-16 and 19.

    The struck stone is placed on the path line with a lateral offset below two radii, so the
    stones collide whenever the thrown stone reaches it. Eq 19 sends the thrown stone off along
    phi0 + phi02 - pi/2 towards +x, which is its true direction when the line of centres points
    left of +x (phi0 + phi02 in (0, pi)): the tested domain. The mirrored case follows by the
    symmetry test below.
    """
    y2 = y0 + (x2 - 3.3) * math.tan(phi0) + offset / math.cos(phi0)
    assume(offset > 1e-3 and _hits(y0, u0, phi0, x2, y2))
    c = first_contact(3.3, y0, u0, phi0, x2, y2)
    assume(math.atan2(y2 - float(c.y), x2 - float(c.x)) > 1e-6)
    x1, y1, v0 = paper_eq9_11(3.3, y0, u0, phi0, x2, y2)
    assert abs(c.x - x1) < TOL and abs(c.y - y1) < TOL and abs(c.speed - v0) < TOL
    out = forward_single_collision(3.3, y0, u0, phi0, x2, y2)
    (x1g, y1g), (x2g, y2g), (v1, v2) = paper_eq12_19(3.3, y0, u0, phi0, x2, y2)
    assert np.allclose(out.thrown_final, [x1g, y1g], atol=TOL, rtol=0)
    assert np.allclose(out.struck_final, [x2g, y2g], atol=TOL, rtol=0)
    assert abs(np.linalg.norm(out.thrown_velocity) - abs(v1)) < TOL
    assert abs(np.linalg.norm(out.struck_velocity) - v2) < TOL


def test_printed_eq14_is_inconsistent_with_eq13():
    """Eq 14 as printed drops tan(theta) from its linear term: the true rest point of the struck
    stone satisfies eq 13 and eq 16's quadratic, but not eq 14's, unless tan(theta) = 1."""
    y0, u0, phi0, x2, y2 = 0.0, 1.8, 0.02, 8.5, 0.22
    (x1, y1, _v0) = paper_eq9_11(3.3, y0, u0, phi0, x2, y2)
    out = forward_single_collision(3.3, y0, u0, phi0, x2, y2)
    x2g, y2g = out.struck_final
    theta = math.atan2(y2 - y1, x2 - x1)
    th = math.tan(theta)
    d2 = M * float(np.linalg.norm(out.struck_velocity)) ** 2 / (2 * F)
    k = x1 * th + y2 - y1
    eq16 = x2g**2 * (1 + th * th) - 2 * x2g * (x2 + k * th) + x2**2 + k**2 - d2**2
    eq14 = x2g**2 * (1 + th * th) - 2 * x2g * (x2 + k) + x2**2 + k**2 - d2**2
    assert abs(eq16) < 1e-9
    assert abs(eq14) > 1e-3


@pytest.mark.parametrize("phi0", [math.pi / 2, -math.pi / 2, math.pi / 2 - 1e-12, math.pi, -3.0])
def test_headings_where_tan_fails(phi0):
    """Headings at or near +-pi/2 (tan undefined) and backwards give finite, exact results."""
    x, y = glide_end(5.0, 0.0, 0.5, phi0)
    length = 0.5**2 / (2 * PAPER_STONE.deceleration_m_s2)
    assert np.isfinite([x, y]).all()
    assert math.hypot(x - 5.0, y) == pytest.approx(length, abs=1e-12)
    # A stone straight ahead along the heading is struck head-on and takes all the speed.
    x2, y2 = 5.0 + 0.3 * math.cos(phi0), 0.3 * math.sin(phi0)
    out = forward_single_collision(5.0, 0.0, 0.5, phi0, x2, y2)
    assert bool(out.hit)
    assert np.isfinite(out.thrown_final).all() and np.isfinite(out.struck_final).all()
    assert np.linalg.norm(out.thrown_velocity) == pytest.approx(0.0, abs=1e-12)


def test_mirroring_y_mirrors_one_collision():
    """Reflecting the layout and the heading in y = 0 reflects both rest positions."""
    a = forward_single_collision(3.3, 0.1, 1.7, 0.03, 8.8, 0.35)
    b = forward_single_collision(3.3, -0.1, 1.7, -0.03, 8.8, -0.35)
    assert bool(a.hit) and bool(b.hit)
    flip = np.array([1.0, -1.0])
    assert np.allclose(a.thrown_final * flip, b.thrown_final, atol=1e-12)
    assert np.allclose(a.struck_final * flip, b.struck_final, atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(
    u0=st.floats(1.0, 2.5),
    phi0=st.floats(-0.15, 0.15),
    offset=st.floats(-0.199, 0.199),
    x2=st.floats(6.0, 9.5),
)
def test_elastic_collision_conserves_momentum_and_energy(u0, phi0, offset, x2):
    """With e = 1 the impact conserves momentum and kinetic energy of the two equal stones."""
    y2 = (x2 - 3.3) * math.tan(phi0) + offset / math.cos(phi0)
    out = forward_single_collision(3.3, 0.0, u0, phi0, x2, y2)
    assume(bool(out.hit))
    v0 = float(out.contact.speed) * np.array([math.cos(phi0), math.sin(phi0)])
    v1, v2 = out.thrown_velocity, out.struck_velocity
    assert np.allclose(v1 + v2, v0, atol=1e-12)
    assert v1 @ v1 + v2 @ v2 == pytest.approx(v0 @ v0, rel=1e-12, abs=1e-15)
    assert abs(v1 @ v2) < 1e-12  # equal masses, e = 1: the stones leave at right angles


def test_vector_model_has_no_nan_where_no_collision():
    """Misses return finite rest positions (the contact fields carry the miss explicitly)."""
    out = forward_single_collision(3.3, 0.0, np.linspace(0.0, 2.5, 50), 0.0, 9.4, 0.5)
    assert not out.hit.any()
    assert np.isfinite(out.thrown_final).all() and np.isfinite(out.struck_final).all()
