"""Tests of robots.casadi_twin: the CasADi twin against Pinocchio and against finite differences."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from robots.casadi_twin import CasadiTwin
from robots.errors import InvalidParameter, ModelLoadError, UnsupportedJoint
from robots.model import (
    HANDLE_FRAME,
    STONE_FRAME,
    WHEEL_CONTACT_FRAMES,
    build_arm_model,
    build_robot_model,
)
from robots.params import StonePayload

N_STATES = 100
TOL = 1e-10
"""Twin against Pinocchio: the same arithmetic in another order, so agreement to rounding
(values of order 1-100, double precision): 1e-10 absolute leaves a margin of ~1e3."""

REFERENCES = {
    "local": pin.LOCAL,
    "world": pin.WORLD,
    "local_world_aligned": pin.LOCAL_WORLD_ALIGNED,
}

# Every joint type the twin supports, each about a different axis, on a planar root.
_ALL_JOINTS_URDF = """<?xml version="1.0"?>
<robot name="all_joints">
  <link name="l0"><inertial><mass value="2.0"/><origin xyz="0.1 0 0.2"/>
    <inertia ixx="0.1" ixy="0.01" ixz="0" iyy="0.2" iyz="0.02" izz="0.3"/></inertial></link>
  {links}
</robot>"""
_JOINTS = [
    ("revolute", "1 0 0"),
    ("revolute", "0 1 0"),
    ("revolute", "0.6 0 0.8"),
    ("continuous", "1 0 0"),
    ("continuous", "0 1 0"),
    ("continuous", "0 0.8 -0.6"),
    ("prismatic", "0 0 1"),
    ("prismatic", "0.48 0.6 0.64"),
]


def _all_joints_model() -> pin.Model:
    links = []
    for k, (kind, axis) in enumerate(_JOINTS, start=1):
        links.append(f"""
  <link name="l{k}"><inertial><mass value="{0.5 + 0.1 * k}"/><origin xyz="0.05 {0.01 * k} 0.1"/>
    <inertia ixx="0.01" ixy="0.001" ixz="0.002" iyy="0.02" iyz="0.001" izz="0.03"/>
    </inertial></link>
  <joint name="j{k}" type="{kind}"><parent link="l{k - 1}"/><child link="l{k}"/>
    <origin xyz="0.1 0.02 {0.15 + 0.01 * k}" rpy="0.{k} -0.2 0.3"/><axis xyz="{axis}"/>
    <limit lower="-2" upper="2" effort="10" velocity="1"/></joint>""")
    links.append("""
  <link name="tip"/>
  <joint name="tip_joint" type="fixed"><parent link="l8"/><child link="tip"/>
    <origin xyz="0.2 0 0.05" rpy="0.1 0.2 0.3"/></joint>""")
    urdf = _ALL_JOINTS_URDF.format(links="".join(links))
    return pin.buildModelFromXML(urdf, pin.JointModelPlanar())


_COMPOSITE = build_robot_model(payload=StonePayload(4.0, 0.1), geometry=False).model
_ARM = build_arm_model(payload=StonePayload(4.0, 0.1), geometry=False).model
_ALL = _all_joints_model()
MODELS = {"composite": _COMPOSITE, "arm": _ARM, "all_joint_types": _ALL}
WRENCH_FRAMES = {
    "composite": (*WHEEL_CONTACT_FRAMES, HANDLE_FRAME),
    "arm": (HANDLE_FRAME, STONE_FRAME),
    "all_joint_types": ("tip", "l3"),
}


def _states(model: pin.Model, n: int, seed: int):
    """n random states (q, v, a) inside the joint limits (unbounded coordinates within ±3)."""
    pin.seed(seed)
    rng = np.random.default_rng(seed)
    lower = np.maximum(model.lowerPositionLimit, -3.0)
    upper = np.minimum(model.upperPositionLimit, 3.0)
    for _ in range(n):
        q = pin.randomConfiguration(model, lower, upper)
        yield q, rng.normal(size=model.nv), rng.normal(size=model.nv)


def _pinocchio_fext(model, data, frames, wrenches):
    """Pinocchio's per-joint external forces (local joint frames) from world-aligned wrenches."""
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    for k, name in enumerate(frames):
        fid = model.getFrameId(name)
        frame = model.frames[fid]
        rot = data.oMf[fid].rotation
        local = pin.Force(rot.T @ wrenches[:3, k], rot.T @ wrenches[3:, k])
        fext[frame.parentJoint] += frame.placement.act(local)
    return fext


@pytest.fixture(scope="module", params=list(MODELS))
def case(request):
    name = request.param
    model = MODELS[name]
    return name, model, CasadiTwin(model, WRENCH_FRAMES[name])


def test_twin_matches_pinocchio_at_random_states(case):
    """At 100 random states, every frame's placement, velocity (3 references) and Jacobian, and
    the RNEA torques with and without external wrenches, equal Pinocchio's to 1e-10."""
    name, model, twin = case
    data = model.createData()
    rng = np.random.default_rng(7)
    worst = {"placement": 0.0, "velocity": 0.0, "jacobian": 0.0, "rnea": 0.0, "rnea_ext": 0.0}
    frame_ids = range(model.nframes) if name != "composite" else range(0, model.nframes, 3)
    for q, v, a in _states(model, N_STATES, seed=11):
        pin.forwardKinematics(model, data, q, v, a)
        pin.updateFramePlacements(model, data)
        pin.computeJointJacobians(model, data, q)
        for fid in frame_ids:
            frame = model.frames[fid].name
            position, rotation = twin.frame_placement(frame)(q)
            placement = data.oMf[fid]
            worst["placement"] = max(
                worst["placement"],
                np.abs(np.array(position).ravel() - placement.translation).max(),
                np.abs(np.array(rotation) - placement.rotation).max(),
            )
            for ref, pin_ref in REFERENCES.items():
                lin, ang = twin.frame_velocity(frame, ref)(q, v)
                expected = pin.getFrameVelocity(model, data, fid, pin_ref)
                got = np.r_[np.array(lin).ravel(), np.array(ang).ravel()]
                worst["velocity"] = max(worst["velocity"], np.abs(got - expected.vector).max())
                jac = np.array(twin.frame_jacobian(frame, ref)(q))
                expected_jac = pin.getFrameJacobian(model, data, fid, pin_ref)
                worst["jacobian"] = max(worst["jacobian"], np.abs(jac - expected_jac).max())
        tau = np.array(twin.rnea(q, v, a)).ravel()
        worst["rnea"] = max(worst["rnea"], np.abs(tau - pin.rnea(model, data, q, v, a)).max())
        wrenches = rng.normal(scale=20.0, size=(6, len(twin.wrench_frames)))
        pin.framesForwardKinematics(model, data, q)
        fext = _pinocchio_fext(model, data, twin.wrench_frames, wrenches)
        tau_ext = np.array(twin.rnea_with_wrenches(q, v, a, wrenches)).ravel()
        worst["rnea_ext"] = max(
            worst["rnea_ext"], np.abs(tau_ext - pin.rnea(model, data, q, v, a, fext)).max()
        )
    assert max(worst.values()) < TOL, worst


def test_external_wrenches_enter_through_the_jacobian_transpose(case):
    """rnea_with_wrenches(q, v, a, W) = rnea(q, v, a) - Σ J_kᵀ W_k (Pinocchio's LWA Jacobians)."""
    _, model, twin = case
    data = model.createData()
    rng = np.random.default_rng(5)
    for q, v, a in _states(model, 10, seed=3):
        wrenches = rng.normal(scale=10.0, size=(6, len(twin.wrench_frames)))
        expected = pin.rnea(model, data, q, v, a).copy()
        for k, name in enumerate(twin.wrench_frames):
            jac = pin.computeFrameJacobian(
                model, data, q, model.getFrameId(name), pin.LOCAL_WORLD_ALIGNED
            )
            expected -= jac.T @ wrenches[:, k]
        got = np.array(twin.rnea_with_wrenches(q, v, a, wrenches)).ravel()
        np.testing.assert_allclose(got, expected, atol=TOL)


def test_jacobians_match_finite_differences(case):
    """Each LWA Jacobian column k equals the central difference of the frame's position and
    rotation along Pinocchio's tangent direction e_k.

    Step h = 1e-5: truncation O(h² |d³x|) ≈ 1e-10 and rounding eps/h ≈ 1e-11 for unit-size
    kinematics, so a tolerance of 1e-8 keeps a 100x margin and still catches any wrong column.
    """
    name, model, twin = case
    frames = {
        "composite": (HANDLE_FRAME, STONE_FRAME, WHEEL_CONTACT_FRAMES[0]),
        "arm": (HANDLE_FRAME, STONE_FRAME),
        "all_joint_types": ("tip", "l4"),
    }[name]
    h = 1e-5
    for q, _, _ in _states(model, 10, seed=21):
        for frame in frames:
            place = twin.frame_placement(frame)
            jac = np.array(twin.frame_jacobian(frame)(q))
            for k in range(model.nv):
                step = np.zeros(model.nv)
                step[k] = h
                p_plus, r_plus = (np.array(x) for x in place(pin.integrate(model, q, step)))
                p_minus, r_minus = (np.array(x) for x in place(pin.integrate(model, q, -step)))
                linear = (p_plus - p_minus).ravel() / (2 * h)
                angular = pin.log3(r_plus @ r_minus.T) / (2 * h)
                np.testing.assert_allclose(jac[:3, k], linear, atol=1e-8)
                np.testing.assert_allclose(jac[3:, k], angular, atol=1e-8)


def test_functions_accept_casadi_symbols():
    """The Functions compose with MX symbols (as in an Opti problem) and keep their sizes."""
    twin = CasadiTwin(_COMPOSITE, WHEEL_CONTACT_FRAMES)
    q, v, a = ca.MX.sym("q", twin.nq), ca.MX.sym("v", twin.nv), ca.MX.sym("a", twin.nv)
    wrenches = ca.MX.sym("w", 6, 4)
    tau = twin.rnea_with_wrenches(q, v, a, wrenches)
    lin, _ = twin.frame_velocity(HANDLE_FRAME)(q, v)
    assert tau.shape == (9, 1) and lin.shape == (3, 1)
    assert twin.frame_jacobian(HANDLE_FRAME)(q).shape == (6, 9)


def test_functions_are_built_once():
    """Asking twice for a frame's Function returns the same object."""
    twin = CasadiTwin(_ARM)
    assert twin.frame_placement(HANDLE_FRAME) is twin.frame_placement(HANDLE_FRAME)
    assert twin.frame_jacobian(HANDLE_FRAME, pin.WORLD) is twin.frame_jacobian(
        HANDLE_FRAME, "world"
    )
    assert twin.rnea is twin.rnea


@pytest.mark.parametrize(
    ("joint", "short"),
    [
        (pin.JointModelSpherical(), "JointModelSpherical"),
        (pin.JointModelFreeFlyer(), "JointModelFreeFlyer"),
        (pin.JointModelTranslation(), "JointModelTranslation"),
    ],
)
def test_unsupported_joint_raises_naming_it(joint, short):
    """A joint type outside the supported set raises UnsupportedJoint with its name and type."""
    model = pin.Model()
    first = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "fine")
    model.addJoint(first, joint, pin.SE3.Identity(), "odd")
    with pytest.raises(UnsupportedJoint) as info:
        CasadiTwin(model)
    assert (info.value.joint_name, info.value.joint_type) == ("odd", short)
    assert f"joint 'odd' has unsupported type {short}" == str(info.value)


def test_bad_frame_and_reference_are_refused():
    """An unknown frame raises ModelLoadError; an unknown reference raises InvalidParameter."""
    twin = CasadiTwin(_ARM)
    with pytest.raises(ModelLoadError, match="no frame 'elbow_pad'"):
        twin.frame_placement("elbow_pad")
    with pytest.raises(ModelLoadError, match="no frame 'nowhere'"):
        CasadiTwin(_ARM, wrench_frames=("nowhere",))
    with pytest.raises(InvalidParameter, match="expected one of"):
        twin.frame_velocity(HANDLE_FRAME, "body")


def test_the_synthetic_model_covers_every_supported_joint_type():
    """The all-joint-types model really holds each joint type the twin claims to support."""
    types = {j.shortname() for j in _ALL.joints[1:]}
    assert types == {
        "JointModelPlanar",
        "JointModelRX",
        "JointModelRY",
        "JointModelRevoluteUnaligned",
        "JointModelRUBX",
        "JointModelRUBY",
        "JointModelRevoluteUnboundedUnaligned",
        "JointModelPZ",
        "JointModelPrismaticUnaligned",
    }


def test_snapping_shortens_the_functions_and_stays_close():
    """snap_tol=1e-12 removes the URDF's round-off residues: fewer instructions, and placements
    and torques still within 1e-9 of Pinocchio (the residues are ~2e-13 times lever arms and
    wrenches of order 10)."""
    exact = CasadiTwin(_COMPOSITE, WHEEL_CONTACT_FRAMES)
    snapped = CasadiTwin(_COMPOSITE, WHEEL_CONTACT_FRAMES, snap_tol=1e-12)
    assert (
        snapped.frame_placement(HANDLE_FRAME).n_instructions()
        < 0.8 * exact.frame_placement(HANDLE_FRAME).n_instructions()
    )
    data = _COMPOSITE.createData()
    for q, v, a in _states(_COMPOSITE, 20, seed=8):
        pin.framesForwardKinematics(_COMPOSITE, data, q)
        position, _ = snapped.frame_placement(HANDLE_FRAME)(q)
        expected = data.oMf[_COMPOSITE.getFrameId(HANDLE_FRAME)].translation
        np.testing.assert_allclose(np.array(position).ravel(), expected, atol=1e-9)
        tau = np.array(snapped.rnea(q, v, a)).ravel()
        np.testing.assert_allclose(tau, pin.rnea(_COMPOSITE, data, q, v, a), atol=1e-9)
    with pytest.raises(InvalidParameter, match="snap_tol"):
        CasadiTwin(_ARM, snap_tol=0.1)


def test_ice_normal_force_at_the_stone_carries_its_weight():
    """At rest in the grasp, the ice's normal force m g at STONE_FRAME cancels the payload's
    weight: the joint torques equal those of the robot without the stone."""
    from robots.ik import grasp_configuration

    bare = build_robot_model(geometry=False)
    held = build_robot_model(payload=StonePayload(4.0, 0.1), geometry=False)
    q = grasp_configuration(bare).q
    zero = np.zeros(bare.model.nv)
    tau_bare = np.array(CasadiTwin(bare.model).rnea(q, zero, zero)).ravel()
    twin = CasadiTwin(held.model, (STONE_FRAME,))
    weight = 4.0 * -held.model.gravity.linear[2]
    normal = np.array([[0.0, 0.0, weight, 0.0, 0.0, 0.0]]).T
    tau_held = np.array(twin.rnea_with_wrenches(q, zero, zero, normal)).ravel()
    np.testing.assert_allclose(tau_held, tau_bare, atol=TOL)
    assert abs(np.array(twin.rnea(q, zero, zero)).ravel()[4] - tau_bare[4]) > 5.0
