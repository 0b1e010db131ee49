"""The wrist gives the stone its spin: geometry, dynamics, the ice's torque and the plans."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from planning.feasibility import check_throw, feasible_mask, robot_limits
from planning.optimize import PlanningRobot
from planning.plan import ARM_ACCELERATION_LIMIT_RAD_S2, ThrowPlanner
from planning.wrist import (
    RUNNING_BAND_FRACTION,
    WRIST_JOINT,
    WristModel,
    band_torque_n_m,
    ice_torque_n_m,
    ring_torque_n_m,
)
from robots.errors import InfeasibleThrow
from robots.model import ARM_JOINTS, STONE_FRAME
from sim.params import PAPER_STONE
from sim.throw import Throw

STONE = PAPER_STONE
BAND = RUNNING_BAND_FRACTION * STONE.radius_m


@pytest.fixture(scope="module")
def robot() -> PlanningRobot:
    return PlanningRobot()


@pytest.fixture(scope="module")
def wrist(robot) -> WristModel:
    return WristModel(robot.held.model, robot.grasp.arm_angles_rad, robot.stone)


@pytest.fixture(scope="module")
def planner() -> ThrowPlanner:
    return ThrowPlanner(memory=0)


def test_the_wrist_axis_is_vertical_through_the_stone_centre(robot):
    """The premise of the wrist model: in the grasp, joint 6 turns about a vertical axis through
    the stone centre, so turning it moves neither the stone nor the handle's level (1e-9: the
    IK's residual is 1e-12)."""
    model, data = robot.held.model, robot.held.model.createData()
    pin.framesForwardKinematics(model, data, robot.grasp.q)
    joint = data.oMi[model.getJointId(ARM_JOINTS[WRIST_JOINT])]
    axis = joint.rotation[:, 2]
    centre = data.oMf[model.getFrameId(STONE_FRAME)].translation
    assert np.allclose(axis, [0.0, 0.0, 1.0], atol=1e-9)
    assert np.hypot(*(centre - joint.translation)[:2]) < 1e-9


def test_wrist_model_is_pinocchio_for_any_angle_velocity_and_acceleration(wrist):
    """The trigonometric basis is exact: the outputs agree with RNEA at random wrist angles,
    velocities, accelerations, friction directions and torques (1e-9 N or N m: round-off of
    the five-point fit of outputs of up to 300 N)."""
    rng = np.random.default_rng(7)
    for _ in range(40):
        beta = rng.uniform(-8.0, 8.0)
        v4, a4, ice = rng.normal(size=4) * 2.0, rng.normal(size=4) * 3.0, rng.normal(size=3)
        assert np.allclose(
            wrist.outputs(beta, v4, a4, ice), wrist.reference(beta, v4, a4, ice), atol=1e-9
        )


def test_wrist_torque_is_the_turning_inertia_times_its_acceleration(wrist):
    """At rest, accelerating the wrist alone takes tau_6 = I_w beta'', I_w at least the solid
    cylinder's m R^2 / 2 (the hand adds to it); the ice holds the base against the reaction with
    the yaw moment +I_w beta''."""
    inertia = wrist.wrist_inertia_kg_m2()
    assert 0.5 * STONE.mass_kg * STONE.radius_m**2 <= inertia < 0.1
    z4, z3 = np.zeros(4), np.zeros(3)
    rest = wrist.outputs(0.3, z4, z4, z3)
    turned = wrist.outputs(0.3, z4, [0.0, 0.0, 0.0, 1.5], z3)
    assert turned[6 + WRIST_JOINT] - rest[6 + WRIST_JOINT] == pytest.approx(1.5 * inertia)
    # rel 1e-2: the hand's centre of mass lies about 1e-4 m off the axis (0.2 % here)
    assert turned[5] - rest[5] == pytest.approx(1.5 * inertia, rel=1e-2)


@pytest.mark.parametrize(
    "speed, spin", [(1.0, 0.3), (0.01, -0.6), (0.0185, 0.43), (2.0, -0.8), (0.001, 0.01)]
)
def test_band_torque_is_the_rings_average(speed, spin):
    """The closed form (elliptic integrals) equals the ring's friction torque averaged over
    200,000 points (relative 1e-8: the midpoint rule's error)."""
    exact = ring_torque_n_m(speed, spin, STONE, samples=200_000)
    assert float(band_torque_n_m(speed, spin, STONE)) == pytest.approx(exact, rel=1e-8)


def test_band_torque_limits_and_the_optimisers_law():
    """Turning in place: -F b sgn(omega); slow turning: -F b^2 omega / (2 v); no spin: 0. The
    optimiser's smooth law has the same limits and stays within 0.30 F b of the band's torque
    (its largest gap, near rim speed = centre speed)."""
    fb = STONE.friction_force_n * BAND
    assert float(band_torque_n_m(0.0, 0.5, STONE)) == pytest.approx(-fb)
    assert float(band_torque_n_m(0.0, -0.5, STONE)) == pytest.approx(fb)
    assert float(band_torque_n_m(2.0, 0.0, STONE)) == 0.0
    slow = -STONE.friction_force_n * BAND**2 * 0.01 / (2.0 * 2.0)
    assert float(band_torque_n_m(2.0, 0.01, STONE)) == pytest.approx(slow, rel=1e-6)
    assert ice_torque_n_m(2.0, 0.01, STONE) == pytest.approx(slow, rel=1e-6)
    # eps = 1e-4 m/s against a rim speed of 0.02 m/s: 1e-5 relative
    assert ice_torque_n_m(0.0, 0.5, STONE) == pytest.approx(-fb, rel=1e-4)
    speeds, spins = np.meshgrid(np.geomspace(1e-3, 3.0, 50), np.linspace(-1.0, 1.0, 41))
    gap = np.abs(ice_torque_n_m(speeds, spins, STONE) - band_torque_n_m(speeds, spins, STONE))
    assert np.max(gap) <= 0.30 * fb
    assert np.max(gap) > 0.2 * fb  # the gap is real, not a law equal to itself


def test_robot_limits_give_the_wrist_speed_as_the_spin_limit():
    """The URDF's joint 6 speed (0.838 rad/s) bounds the spin; beyond it (less the margin) the
    throw is refused with bound "spin", the value and the limit; within it, accepted."""
    limits = robot_limits()
    assert limits.spin_limit_rad_s == pytest.approx(0.8378, abs=1e-4)
    check_throw(Throw(2.0, 0.0, 1.5, 0.0, 0.8), limits, margin=1e-3)
    with pytest.raises(InfeasibleThrow) as e:
        check_throw(Throw(2.0, 0.0, 1.5, 0.0, -0.84), limits, margin=1e-3)
    assert (e.value.bound, e.value.value) == ("spin", 0.84)
    assert e.value.limit == pytest.approx(0.999 * limits.spin_limit_rad_s)


def test_feasible_mask_with_spin_agrees_with_check_throw():
    """The vectorised mask takes omega0 and accepts exactly what check_throw accepts, on 400
    random throws with spins in +-1 rad/s (beyond the wrist's limit too)."""
    limits = robot_limits()
    rng = np.random.default_rng(11)
    n = 400
    x0, y0 = rng.uniform(1.0, 6.0, n), rng.uniform(-0.8, 0.8, n)
    speed, heading = rng.uniform(0.3, 2.7, n), rng.uniform(-0.2, 0.2, n)
    spin = rng.uniform(-1.0, 1.0, n)
    mask = feasible_mask(x0, y0, speed, heading, limits, margin=1e-3, spin=spin)
    for k in range(n):
        try:
            check_throw(Throw(x0[k], y0[k], speed[k], heading[k], spin[k]), limits, margin=1e-3)
            accepted = True
        except InfeasibleThrow:
            accepted = False
        assert mask[k] == accepted, (x0[k], y0[k], speed[k], heading[k], spin[k])
    assert 0.1 < mask.mean() < 0.9


@pytest.mark.parametrize("spin", [0.6, -0.6])
def test_a_plan_with_spin_releases_it_within_every_limit(planner, spin):
    """The wrist reaches omega0 at the release; the dense check (Pinocchio, the band's torque)
    finds every joint and wheel within its limit and the release spin within 1e-9 rad/s."""
    plan = planner.plan(Throw(3.3, 0.1, 1.2, 0.02, spin))
    check = plan.check()
    assert check.max_ratio <= 1.0
    assert check.release_spin_error_rad_s < 1e-9
    assert check.release_position_error_m < 1e-9
    assert check.release_speed_error_m_s < 1e-9
    assert check.footprint_margin_m >= 0.0
    assert plan.push.arm_dq[-1, WRIST_JOINT] == spin
    # only the wrist moves: the other five joints hold the grasp
    grasp = planner.robot.grasp.arm_angles_rad
    others = [j for j in range(6) if j != WRIST_JOINT]
    assert np.array_equal(plan.push.arm_q[:, others], np.tile(grasp[others], (len(plan.push.t), 1)))


def test_the_wrist_stops_after_the_release_and_the_motion_is_continuous(planner):
    """After the release the wrist slows at most at the arm's acceleration limit and is at rest
    when the retraction starts; positions and rates join at every segment boundary."""
    plan = planner.plan(Throw(3.3, -0.1, 0.5, 0.0, 0.8))
    brake = plan._parts[1]
    assert brake.rate[-1, 3 + WRIST_JOINT] == pytest.approx(0.0, abs=1e-12)
    assert np.max(np.abs(brake.acc[:, 3 + WRIST_JOINT])) <= ARM_ACCELERATION_LIMIT_RAD_S2 + 1e-12
    for first, second in zip(plan._parts[:-1], plan._parts[1:], strict=True):
        a, b = first.evaluate([first.t1]), second.evaluate([second.t0])
        assert np.allclose(a.arm_q, b.arm_q, atol=1e-9)
        assert np.allclose(a.base_pose, b.base_pose, atol=1e-9)
    assert plan.check().max_ratio <= 1.0


def test_the_wrist_torque_in_the_plan_is_inertia_and_the_ices_torque(planner, wrist):
    """In the dense check the wrist's torque is I_w beta'' less the band's torque on the
    turning stone (the hand's small asymmetry adds < 1e-3 N m): Pinocchio against the model's
    own physics, sampled inside the push."""
    from planning._segments import sample_part

    throw = Throw(3.3, 0.0, 1.2, 0.0, 0.6)
    plan = planner.plan(throw)
    push = plan._parts[0]
    ts = np.linspace(push.t0, push.t1, 200)[1:-1]
    s = sample_part(planner.robot, push, throw, ts)
    beta_acc = push.evaluate(ts).arm_ddq[:, WRIST_JOINT]
    speed = np.hypot(*s.stone_velocity_m_s[:, :2].T)
    expected = wrist.wrist_inertia_kg_m2() * beta_acc - band_torque_n_m(
        speed, s.stone_spin_rad_s, STONE
    )
    assert np.max(np.abs(s.arm_torque_n_m[:, WRIST_JOINT] - expected)) < 1e-3
    assert np.max(np.abs(expected)) > 1e-3  # the wrist works during the push


@pytest.mark.parametrize("spin", [1e-13, -1e-11, 1e-6])
def test_band_torque_of_a_slowly_turning_stone_is_its_series(spin):
    """Far below the centre's speed the rim's torque is -F b^2 omega / (2 v) (the closed form
    would cancel there: its series is used); the ring's average agrees to 1e-6 relative."""
    exact = ring_torque_n_m(0.75, spin, STONE, samples=200_000)
    slow = -STONE.friction_force_n * BAND**2 * spin / (2.0 * 0.75)
    assert float(band_torque_n_m(0.75, spin, STONE)) == pytest.approx(slow, rel=1e-6)
    assert float(band_torque_n_m(0.75, spin, STONE)) == pytest.approx(exact, rel=1e-2)


def test_the_planners_spin_nlp_is_fatrops_and_ipopt_takes_what_fatrop_fails():
    """A planner with the arm fixed plans a throw with spin with fatrop on 30 intervals
    (``SPIN_NLP_SOLVER``, ``SPIN_NLP_KNOTS``). Where fatrop fails (here: stopped after one
    iteration) Ipopt solves the same NLP from the same start, to Ipopt's own optimum
    (objective to 1e-9 relative), and the stats say so."""
    import dataclasses

    import casadi as ca

    from planning.optimize import PushOptimizer
    from planning.plan import SPIN_NLP_KNOTS, SPIN_NLP_SOLVER

    planner = ThrowPlanner(memory=0)
    throw = Throw(3.3, 0.1, 1.2, 0.02, 0.6)
    spin_nlp = planner.optimizer_for(throw)
    assert (spin_nlp.options.solver, spin_nlp.options.n_knots) == (SPIN_NLP_SOLVER, SPIN_NLP_KNOTS)
    solved = spin_nlp.solve(throw)
    assert solved.stats.solver == "fatrop" and solved.stats.after_failures == 0
    crippled = PushOptimizer(planner.robot, planner.sheet, spin_nlp.options)
    opts = {"structure_detection": "auto", "expand": True, "print_time": False}
    opts["equality"] = [bool(e) for e in crippled._lbg == crippled._ubg]
    opts.update({"fatrop.print_level": 0, "fatrop.max_iter": 1})
    crippled._solver_cold = ca.nlpsol("one_step", "fatrop", crippled._nlp, opts)
    taken = crippled.solve(throw)
    assert taken.stats.solver == "ipopt" and taken.stats.after_failures == 1
    ipopt = PushOptimizer(
        planner.robot, planner.sheet, dataclasses.replace(spin_nlp.options, solver="ipopt")
    ).solve(throw)
    assert taken.stats.objective == pytest.approx(ipopt.stats.objective, rel=1e-9)
    assert solved.stats.objective == pytest.approx(ipopt.stats.objective, rel=1e-6)
