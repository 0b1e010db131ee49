"""A CasADi twin of a Pinocchio model: kinematics, Jacobians and inverse dynamics as SX Functions.

The PyPI ``pin`` wheel has no ``pinocchio.casadi``, so the twin rebuilds the expressions from the
model's own data: ``model.jointPlacements``, each joint's motion axis (read from Pinocchio's joint
data), ``model.inertias``, ``model.frames`` and ``model.gravity``. The recursions are Pinocchio's
(Featherstone's), in each joint's local frame.

Supported joints: planar (``JointModelPlanar``), revolute about any axis (``RX``, ``RY``, ``RZ``,
``RevoluteUnaligned``), continuous revolute (``RUBX``, ``RUBY``, ``RUBZ``,
``RevoluteUnboundedUnaligned``) and prismatic (``PX``, ``PY``, ``PZ``, ``PrismaticUnaligned``);
fixed URDF joints are frames. Any other joint raises :class:`UnsupportedJoint`.

Inputs are Pinocchio's: ``q`` (nq, with (cos, sin) pairs used as given), ``v`` and ``a`` (nv).

Reference frames of velocities and Jacobians (``reference=``), as in ``pinocchio.ReferenceFrame``:

* ``"local_world_aligned"`` (default): the frame origin's linear velocity and the angular
  velocity, both in world axes, i.e. ``(d/dt p_frame, ω)``.
* ``"world"``: the spatial velocity at the world origin, in world axes.
* ``"local"``: the body velocity in the frame's own axes.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cached_property

import casadi as ca
import numpy as np
import pinocchio as pin

from robots import _spatial as sp
from robots.errors import InvalidParameter, ModelLoadError, UnsupportedJoint

__all__ = ["CasadiTwin", "REFERENCES"]

REFERENCES = ("local_world_aligned", "world", "local")
"""Accepted values of the ``reference`` argument."""

_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
_UNBOUNDED = {"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ"}
_UNBOUNDED.add("JointModelRevoluteUnboundedUnaligned")
_PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}


def _motion_subspace(joint) -> np.ndarray:
    """The joint's constant motion subspace S (6 x nv, linear rows first) from Pinocchio."""
    data = joint.createData()
    q0 = np.zeros(joint.idx_q + joint.nq)
    if joint.shortname() in _UNBOUNDED:
        q0[joint.idx_q] = 1.0
    if joint.shortname() == "JointModelPlanar":
        q0[joint.idx_q + 2] = 1.0
    joint.calc(data, q0)
    return np.asarray(data.S).reshape(6, joint.nv)


def _joint_motion(short: str, axis: np.ndarray, q: ca.SX) -> sp.Placement:
    """Placement M_J(q) of a joint's child frame in its parent (joint) frame."""
    if short == "JointModelPlanar":
        rot = sp.rotation_about_axis(np.array([0.0, 0.0, 1.0]), q[2], q[3])
        return rot, ca.vertcat(q[0], q[1], 0.0)
    if short in _REVOLUTE:
        return sp.rotation_about_axis(axis, ca.cos(q[0]), ca.sin(q[0])), ca.SX.zeros(3, 1)
    if short in _UNBOUNDED:
        return sp.rotation_about_axis(axis, q[0], q[1]), ca.SX.zeros(3, 1)
    return ca.SX.eye(3), ca.SX(axis.reshape(3, 1)) * q[0]


class CasadiTwin:
    """CasADi Functions that evaluate a Pinocchio model's kinematics and dynamics.

    The symbolic recursions are built once, at construction; each Function is created on first
    request and cached.

    Args:
        model: The Pinocchio model (not modified).
        wrench_frames: Frames where :attr:`rnea_with_wrenches` takes external wrenches, e.g. the
            wheel contact frames.
        snap_tol: Entries of the model's constant placements within ``snap_tol`` of 0 or ±1
            are taken as exactly that. URDF angles such as ``3.14159265359`` leave residues of
            ~2e-13 that otherwise stay in every expression; ``snap_tol=1e-12`` shortens the
            Functions by a quarter (forward kinematics of the hand 433 -> 270 instructions)
            at the price of agreeing with Pinocchio to ~1e-10 instead of ~1e-13. The default
            0 keeps the model exactly.
    """

    def __init__(
        self, model: pin.Model, wrench_frames: Sequence[str] = (), *, snap_tol: float = 0.0
    ) -> None:
        if not (np.isfinite(snap_tol) and 0.0 <= snap_tol < 1e-6):
            raise InvalidParameter("snap_tol", snap_tol, "in [0, 1e-6)")
        self._snap = float(snap_tol)
        self.model = model
        self.nq, self.nv = int(model.nq), int(model.nv)
        self.frame_names = tuple(f.name for f in model.frames)
        self.wrench_frames = tuple(wrench_frames)
        for name in self.wrench_frames:
            self._frame_index(name)
        self._q = ca.SX.sym("q", self.nq)
        self._v = ca.SX.sym("v", self.nv)
        self._a = ca.SX.sym("a", self.nv)
        self._joints = []
        for i in range(1, model.njoints):
            joint, short = model.joints[i], model.joints[i].shortname()
            if short not in _REVOLUTE | _UNBOUNDED | _PRISMATIC | {"JointModelPlanar"}:
                raise UnsupportedJoint(model.names[i], short)
            s = _motion_subspace(joint)
            axis = s[3:, 0] if short in _REVOLUTE | _UNBOUNDED else s[:3, 0]
            self._joints.append((joint.idx_q, joint.nq, joint.idx_v, joint.nv, short, axis, s))
        self._forward()
        self._cache: dict[tuple, ca.Function] = {}

    def _forward(self) -> None:
        """Placements, velocities and (gravity-biased) accelerations of every joint frame."""
        model = self.model
        # Indexed by joint; Pinocchio numbers a parent before its children, so appending in
        # joint order fills them. The universe's parent_M_i (entry 0) is never read.
        self._local: list[sp.Placement] = [(ca.SX.eye(3), ca.SX.zeros(3, 1))]  # parent_M_i
        self._world: list[sp.Placement] = [(ca.SX.eye(3), ca.SX.zeros(3, 1))]
        self._vel: list[sp.Pair] = [sp.zero()]
        gravity = np.asarray(model.gravity.linear).reshape(3, 1)
        self._acc: list[sp.Pair] = [(ca.SX(-gravity), ca.SX.zeros(3, 1))]
        for i, (iq, nq, iv, nv, short, axis, s) in enumerate(self._joints, start=1):
            parent = model.parents[i]
            joint_m = _joint_motion(short, axis, self._q[iq : iq + nq])
            local = sp.compose(
                sp.placement_from_pinocchio(model.jointPlacements[i], self._snap), joint_m
            )
            s_sx = ca.SX(s)
            v_joint = (
                ca.mtimes(s_sx[:3, :], self._v[iv : iv + nv]),
                ca.mtimes(s_sx[3:, :], self._v[iv : iv + nv]),
            )
            a_joint = (
                ca.mtimes(s_sx[:3, :], self._a[iv : iv + nv]),
                ca.mtimes(s_sx[3:, :], self._a[iv : iv + nv]),
            )
            self._local.append(local)
            self._world.append(sp.compose(self._world[parent], local))
            vel = sp.add(sp.motion_act_inverse(local, self._vel[parent]), v_joint)
            self._vel.append(vel)
            acc = sp.add(sp.motion_act_inverse(local, self._acc[parent]), a_joint)
            self._acc.append(sp.add(acc, sp.motion_cross_motion(vel, v_joint)))

    def _frame_index(self, frame: str) -> int:
        if not isinstance(frame, str):
            raise InvalidParameter("frame", frame, "a frame name (str)")
        if not self.model.existFrame(frame):
            raise ModelLoadError(f"the model has no frame {frame!r}")
        return int(self.model.getFrameId(frame))

    def _frame_world(self, frame: str) -> sp.Placement:
        f = self.model.frames[self._frame_index(frame)]
        return sp.compose(
            self._world[f.parentJoint], sp.placement_from_pinocchio(f.placement, self._snap)
        )

    @staticmethod
    def _reference(reference) -> str:
        if isinstance(reference, pin.ReferenceFrame):
            reference = str(reference.name).lower()
        if reference not in REFERENCES:
            raise InvalidParameter("reference", reference, f"one of {REFERENCES}")
        return reference

    def _frame_velocity_expr(self, frame: str, reference: str) -> sp.Pair:
        f = self.model.frames[self._frame_index(frame)]
        local = sp.motion_act_inverse(
            sp.placement_from_pinocchio(f.placement, self._snap), self._vel[f.parentJoint]
        )
        rot, pos = self._frame_world(frame)
        if reference == "local":
            return local
        if reference == "world":
            return sp.motion_act((rot, pos), local)
        return ca.mtimes(rot, local[0]), ca.mtimes(rot, local[1])

    def frame_placement(self, frame: str) -> ca.Function:
        """Function ``(q) -> (position [m] (3,), rotation (3, 3))`` of ``frame`` in the world."""
        key = ("placement", frame)
        if key not in self._cache:
            rot, pos = self._frame_world(frame)
            self._cache[key] = ca.Function(
                f"placement_{frame}", [self._q], [pos, rot], ["q"], ["position", "rotation"]
            )
        return self._cache[key]

    def frame_velocity(self, frame: str, reference="local_world_aligned") -> ca.Function:
        """Function ``(q, v) -> (linear [m/s] (3,), angular [rad/s] (3,))`` of ``frame``."""
        reference = self._reference(reference)
        key = ("velocity", frame, reference)
        if key not in self._cache:
            lin, ang = self._frame_velocity_expr(frame, reference)
            self._cache[key] = ca.Function(
                f"velocity_{frame}_{reference}",
                [self._q, self._v],
                [lin, ang],
                ["q", "v"],
                ["linear", "angular"],
            )
        return self._cache[key]

    def frame_jacobian(self, frame: str, reference="local_world_aligned") -> ca.Function:
        """Function ``(q) -> J (6, nv)``, linear rows first, with ``velocity = J v``."""
        reference = self._reference(reference)
        key = ("jacobian", frame, reference)
        if key not in self._cache:
            lin, ang = self._frame_velocity_expr(frame, reference)
            jac = ca.jacobian(ca.vertcat(lin, ang), self._v)
            self._cache[key] = ca.Function(
                f"jacobian_{frame}_{reference}", [self._q], [jac], ["q"], ["J"]
            )
        return self._cache[key]

    @cached_property
    def rnea_with_wrenches(self) -> ca.Function:
        """Function ``(q, v, a, wrenches (6, K)) -> tau (nv,)``: inverse dynamics with contacts.

        Column k of ``wrenches`` is the wrench ``(force [N], moment [N m])`` that the environment
        applies at the origin of ``wrench_frames[k]``, in world-aligned axes (the frame's
        ``local_world_aligned`` convention). Gravity is ``model.gravity``. The result is
        ``tau = M(q) a + b(q, v) - sum_k J_k(q)^T wrench_k`` with J_k the frame's
        ``local_world_aligned`` Jacobian.
        """
        model = self.model
        wrenches = ca.SX.sym("wrenches", 6, len(self.wrench_frames))
        external = [sp.zero() for _ in range(model.njoints)]
        for k, name in enumerate(self.wrench_frames):
            f = model.frames[self._frame_index(name)]
            rot, _ = self._frame_world(name)
            in_frame = (ca.mtimes(rot.T, wrenches[:3, k]), ca.mtimes(rot.T, wrenches[3:, k]))
            in_joint = sp.force_act(sp.placement_from_pinocchio(f.placement, self._snap), in_frame)
            external[f.parentJoint] = sp.add(external[f.parentJoint], in_joint)
        forces = [sp.zero() for _ in range(model.njoints)]
        for i in range(1, model.njoints):
            body = model.inertias[i]
            args = (float(body.mass), np.asarray(body.lever), np.asarray(body.inertia))
            momentum = sp.inertia_times_motion(*args, self._vel[i])
            f = sp.add(
                sp.inertia_times_motion(*args, self._acc[i]),
                sp.motion_cross_force(self._vel[i], momentum),
            )
            forces[i] = sp.sub(f, external[i])
        tau_last_first: list[ca.SX] = []
        for i in range(model.njoints - 1, 0, -1):
            *_, s = self._joints[i - 1]
            tau_last_first.append(ca.mtimes(ca.SX(s).T, ca.vertcat(*forces[i])))
            parent = model.parents[i]
            if parent > 0:
                forces[parent] = sp.add(forces[parent], sp.force_act(self._local[i], forces[i]))
        return ca.Function(
            "rnea_with_wrenches",
            [self._q, self._v, self._a, wrenches],
            [ca.vertcat(*reversed(tau_last_first))],
            ["q", "v", "a", "wrenches"],
            ["tau"],
        )

    @cached_property
    def rnea(self) -> ca.Function:
        """Function ``(q, v, a) -> tau (nv,)``: inverse dynamics with gravity, no external force."""
        zero = ca.DM.zeros(6, len(self.wrench_frames))
        tau = self.rnea_with_wrenches(self._q, self._v, self._a, zero)
        return ca.Function("rnea", [self._q, self._v, self._a], [tau], ["q", "v", "a"], ["tau"])
