"""Tests of a plan's figure (ThrowPlan.plot, planning.plan_plot) and of the helpers of
sim.view_plan on a synthetic trajectory (sim.view_plan may not depend on the planner)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from robots.errors import InvalidParameter
from robots.trajectory import ReleaseState, Trajectory
from sim.model import glide_end
from sim.params import PAPER_STONE
from sim.view_plan import stone_glide_xy

ACCEL_M_S2 = 0.2
T_RELEASE_S = 5.0


def _trajectory() -> Trajectory:
    """Base accelerating along +x from x = 0.2 m at 0.2 m/s^2 for 5 s, then at rest for 1 s."""
    t = np.r_[np.linspace(0.0, T_RELEASE_S, 51), np.linspace(T_RELEASE_S, 6.0, 11)[1:]]
    push = t <= T_RELEASE_S
    x = np.where(push, 0.2 + 0.5 * ACCEL_M_S2 * t**2, 0.2 + 0.5 * ACCEL_M_S2 * T_RELEASE_S**2)
    vx = np.where(push, ACCEL_M_S2 * t, 0.0)
    pose = np.column_stack([x, np.zeros_like(t), np.zeros_like(t)])
    u0 = ACCEL_M_S2 * T_RELEASE_S
    return Trajectory(
        t=t,
        base_pose=pose,
        arm_q=np.zeros((t.size, 6)),
        stone_xy=np.column_stack([x[push] + 0.4, np.zeros(push.sum())]),
        release_time_s=T_RELEASE_S,
        release=ReleaseState(float(x[push][-1] + 0.4), 0.0, u0, 0.0),
        base_velocity=np.column_stack([vx, np.zeros((t.size, 2))]),
        arm_dq=np.zeros((t.size, 6)),
    )


@pytest.fixture(scope="module")
def plan():
    """A planned draw to the button from the centre line."""
    from planning.plan import plan_throw
    from sim.inverse import aim_draw

    return plan_throw(aim_draw(9.4, 0.0))


def test_a_plan_draws_itself_as_a_png(tmp_path, plan):
    """ThrowPlan.plot writes a PNG (magic bytes, width >= 1000 px) and returns its path; resting
    stones of both teams are drawn with it."""
    out = plan.plot(tmp_path / "p.png", stones=[(9.2, 0.3, "opp"), (8.8, -0.3, "own")])
    data = (tmp_path / "p.png").read_bytes()
    assert out == str(tmp_path / "p.png")
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and int.from_bytes(data[16:20], "big") >= 1000


def test_a_curled_plan_draws_its_curled_glide(tmp_path, monkeypatch):
    """On a curling ice the sheet panel draws the glide the plan's ice and spin give (curved,
    resting on the draw's target), not the straight glide of the paper's ice; the title names
    the spin and the ice."""
    from matplotlib.figure import Figure

    from planning.plan import plan_throw
    from sim.inverse import aim_draw

    drawn = []
    save = Figure.savefig
    monkeypatch.setattr(
        Figure, "savefig", lambda fig, *a, **k: (drawn.append(fig), save(fig, *a, **k))
    )
    curl = plan_throw(aim_draw(9.0, 0.3, 0.0, spin=-0.5, ice="paper_curl"), ice="paper_curl")
    curl.plot(tmp_path / "curl.png")
    sheet = drawn[0].axes[0]
    (glide,) = [line for line in sheet.get_lines() if line.get_label() == "stone, gliding"]
    xy = np.asarray(glide.get_xydata())
    assert np.allclose(xy[-1], [9.0, 0.3], atol=1e-6)
    chord = (xy[-1] - xy[0]) / np.hypot(*(xy[-1] - xy[0]))
    off = (xy - xy[0]) @ np.array([-chord[1], chord[0]])
    assert np.max(np.abs(off)) > 0.05  # the curl's sag from the chord, over 5 cm on 5.7 m
    assert "omega0 = -0.50 rad/s" in sheet.get_title() and "paper_curl ice" in sheet.get_title()


def test_the_glide_is_drawn_among_the_resting_stones(tmp_path, plan, monkeypatch):
    """With resting stones the sheet panel draws the glide the simulator gives among them: a
    draw onto a stone on the button stops at the impact's outcome, not on the button, and the
    struck stone's path is drawn to its rest; a stone it does not reach gets no path."""
    from matplotlib.figure import Figure

    from sim.multistone import simulate_throw
    from sim.throw import Throw

    drawn = []
    save = Figure.savefig
    monkeypatch.setattr(
        Figure, "savefig", lambda fig, *a, **k: (drawn.append(fig), save(fig, *a, **k))
    )
    stones = [(9.4, 0.0, "opp"), (5.0, 0.5, "own")]
    plan.plot(tmp_path / "hit.png", stones=stones)
    sheet = drawn[0].axes[0]
    (glide,) = [line for line in sheet.get_lines() if line.get_label() == "stone, gliding"]
    rel = plan.release
    out = simulate_throw(
        Throw(rel.x_m, rel.y_m, rel.speed_m_s, rel.heading_rad), np.array([(9.4, 0.0), (5.0, 0.5)])
    )
    assert np.allclose(glide.get_xydata()[-1], out.final_xy[0], atol=1e-9)
    assert np.hypot(*(out.final_xy[0] - [9.4, 0.0])) > 0.1  # it struck: not on the button
    dotted = [line for line in sheet.get_lines() if line.get_linestyle() == ":"]
    assert len(dotted) == 1 and np.allclose(dotted[0].get_xydata()[-1], out.final_xy[1], atol=1e-9)


def test_a_stone_of_an_unknown_team_is_refused(tmp_path, plan):
    with pytest.raises(InvalidParameter, match="team in"):
        plan.plot(tmp_path / "p.png", stones=[(9.2, 0.3, "red")])


def test_glide_follows_the_analytic_model():
    """stone_glide_xy is the release point at (and before) the release, the rest position of
    sim.model.glide_end from the time U0 / a after it on, and covers U0 s - a s^2 / 2 between."""
    traj = _trajectory()
    rel, a = traj.release, PAPER_STONE.deceleration_m_s2
    t_rest = T_RELEASE_S + rel.speed_m_s / a
    xy = stone_glide_xy(traj, [0.0, T_RELEASE_S, T_RELEASE_S + 2.0, t_rest, t_rest + 5.0])
    rest = glide_end(rel.x_m, rel.y_m, rel.speed_m_s, rel.heading_rad)
    np.testing.assert_allclose(xy[0], [rel.x_m, 0.0], atol=1e-12)
    np.testing.assert_allclose(xy[1], [rel.x_m, 0.0], atol=1e-12)
    np.testing.assert_allclose(xy[2, 0], rel.x_m + rel.speed_m_s * 2.0 - 0.5 * a * 4.0, atol=1e-12)
    np.testing.assert_allclose(xy[3:], [[float(rest[0]), float(rest[1])]] * 2, atol=1e-12)


def test_sim_view_plan_does_not_import_the_planner():
    """Importing sim.view_plan loads no module of the planning package (the layers contract:
    sim sits below planning)."""
    code = (
        "import sys, sim.view_plan; "
        "bad = [m for m in sys.modules if m == 'planning' or m.startswith('planning.')]; "
        "assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
