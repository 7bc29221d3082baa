"""The mechanism in Pinocchio, hung off its prescribed base: models, frames, closures, and its dynamics at a base node.

Built from :func:`model.urdf.urdf_string` with the base as the root link and the top's free-flyer moved under it
(the URDF hangs the top off the world), so every moving body is in the tree below the base:

- ``fixed``: that tree with the base frame as Pinocchio's universe (nv = 24: per leg a universal joint and the
  prismatic actuator, and the top's free-flyer relative to the base). The plant's state ``(q, v)`` lives here and
  ``pinocchio.constraintDynamics`` solves on it with the 18 loop-closure rows (a 3D point constraint per leg, LOCAL,
  Baumgarte-stabilised), with gravity rotated into the base frame.
- ``full``: the same tree below a free-flyer base (nv = 30), whose configuration and velocity are the prescribed
  ``[q_B; q]``, ``[v_B; v]``. The base body is massless: its motion is prescribed, its inertia would only change the
  force that drives it.

A prescribed base needs no constraint rows: the base's coordinates are not solved for. The equations of the tree's
coordinates in the full model, ``M_rr a + M_rB a_B + b_r(q_B, q, v_B, v) = tau + J^T lambda``, are those of the fixed
model, ``M_rr a + b^fixed(q, v) = tau' + J^T lambda``, for the generalised force

    tau' = tau - rnea_full([q_B; q], [v_B; v], [a_B; 0])_r + rnea_fixed(q, v, 0)

(M_rr and J depend on the relative configuration only): the base's acceleration, its centrifugal and Coriolis terms
and gravity enter exactly through two RNEA passes. The deck wrench is the base joint's force in
``rnea_full(..., [a_B; a])``: the closure and actuator forces are internal to the tree and cancel there.

:meth:`Mechanism.acceleration` (the Python reference loop) takes that route with ``rnea_fixed`` and
``constraintDynamics``; the compiled loop (``model/cpp/stepper.cpp``) builds the same reduced system by hand
(``M = crba_fixed``, ``b = rnea_full(...)_r``, the closures' rows as constraintDynamics forms them) and solves it through
a Schur complement, M block by block (each branch off the base is its own block: ``model/cpp/stepper_blocks.hpp``),
which measures faster (``python -m model.bench``); the two agree to rounding.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from model import kinematics as kin
from model.base_nodes import BaseNode
from model.parameters import StewartParameters
from model.payload import top_with_payload
from model.urdf import closure_frame_pairs, urdf_string

__all__ = ["Mechanism", "base_rooted_urdf", "payload_dynamic_parameters"]


def base_rooted_urdf(text: str) -> str:
    """The URDF with the base as its root link and the top's floating joint under the base (the world link dropped)."""
    robot = ET.fromstring(text)
    for element in list(robot):
        if (element.tag == "link" and element.get("name") == "world") or (element.tag == "joint" and element.get("name") == "base_joint"):
            robot.remove(element)
    top = next(j for j in robot.iter("joint") if j.get("name") == "top_joint")
    parent = top.find("parent")
    if parent is None:
        raise ValueError("base_rooted_urdf: the URDF's top_joint has no <parent> element")
    parent.set("link", "base")
    return ET.tostring(robot, encoding="unicode")


def payload_dynamic_parameters(params: StewartParameters) -> tuple[np.ndarray, np.ndarray]:
    """Pinocchio dynamic parameters (m, m c, inertia about the top centre) of the top at payload share 0, and per unit share.

    The body of :func:`model.payload.top_with_payload` is linear in the share k in these coordinates (mass, first
    moment and inertia about the top centre each gain k times the payload's), so ``bare + k * share`` is that body at any k.
    """

    def dynamic_parameters(t: float) -> np.ndarray:
        body = top_with_payload(params, t)
        S = kin.skew(body.com)
        return pin.Inertia(body.mass, body.com, body.inertia + body.mass * S @ S).toDynamicParameters()

    ramp = params.payload.ramp_time
    if ramp <= 0.0:  # the whole payload from the start: the share is always 1
        return dynamic_parameters(0.0), np.zeros(10)
    bare = dynamic_parameters(0.0)  # share 0 at t = 0, share 1 at t = ramp
    return bare, dynamic_parameters(ramp) - bare


def _slice(model: pin.Model, joint: int, velocity: bool) -> slice:
    start, size = (model.idx_vs[joint], model.nvs[joint]) if velocity else (model.idx_qs[joint], model.nqs[joint])
    return slice(start, start + size)


class Mechanism:
    """The fixed and full models of the mechanism (see the module docstring) with its closures.

    ``locked``: a configuration of the fixed model at which the six prismatic joints are frozen (the legs locked:
    ``pin.buildReducedModel``, pistons merged into cylinders), or None for the free legs.
    """

    def __init__(self, params: StewartParameters, baumgarte: tuple[float, float], locked: np.ndarray | None = None) -> None:
        text = base_rooted_urdf(urdf_string(params))
        fixed = pin.buildModelFromXML(text)
        full = pin.buildModelFromXML(text, pin.JointModelFreeFlyer())
        full.inertias[1] = pin.Inertia.Zero()  # the base (see the module docstring)
        full.gravity = pin.Motion(np.array([0.0, 0.0, -params.gravity, 0.0, 0.0, 0.0]))  # world frame (serialised with it)
        prismatic = [fixed.getJointId(f"leg{i}_prismatic") for i in range(1, 7)]
        self.prismatic_q = np.array([fixed.idx_qs[j] for j in prismatic])
        self.prismatic_v = np.array([fixed.idx_vs[j] for j in prismatic])
        self.leg_offsets = np.array([fixed.frames[fixed.getFrameId(tip)].placement.translation[2] for tip, _ in closure_frame_pairs()])
        """[m] per leg, the leg length at zero prismatic coordinate (the tip frame's height on the prismatic axis)."""
        if locked is not None:
            fixed = pin.buildReducedModel(fixed, prismatic, locked)
            full = pin.buildReducedModel(full, [j + 1 for j in prismatic], np.concatenate((pin.neutral(full)[:7], locked)))
        if list(full.names)[2:] != list(fixed.names)[1:] or full.nq != fixed.nq + 7 or full.nv != fixed.nv + 6:
            raise RuntimeError("model.mechanism: the full model's tree below its base is not the fixed model")
        self.locked = locked is not None
        self.gravity = params.gravity
        self.fixed, self.full = fixed, full
        self.data, self.full_data = fixed.createData(), full.createData()
        self.top_joint = fixed.getJointId("top_joint")
        self.top_q, self.top_v = _slice(fixed, self.top_joint, False), _slice(fixed, self.top_joint, True)
        self.tip_frames = [fixed.getFrameId(tip) for tip, _ in closure_frame_pairs()]
        self.anchor_frames = [fixed.getFrameId(anchor) for _, anchor in closure_frame_pairs()]
        self.closures = [
            (fixed.frames[a].parentJoint, fixed.frames[a].placement, fixed.frames[b].parentJoint, fixed.frames[b].placement)
            for a, b in zip(self.tip_frames, self.anchor_frames, strict=True)
        ]
        corrector = pin.BaumgarteCorrectorParameters(*baumgarte)
        self.constraints = pin.StdVec_RigidConstraintModel()
        for closure in self.closures:
            cm = pin.RigidConstraintModel(pin.ContactType.CONTACT_3D, fixed, *closure, pin.ReferenceFrame.LOCAL)
            cm.setBaumgarteCorrectorParameters(corrector)
            self.constraints.append(cm)
        self.constraint_datas = pin.StdVec_RigidConstraintData()
        for cm in self.constraints:
            self.constraint_datas.append(cm.createData())
        pin.initConstraintDynamics(fixed, self.data, self.constraints, self.constraint_datas)
        self.settings = pin.ProximalSettings()  # defaults: mu = 0, one iteration = the exact KKT solve
        self.n_rows = 3 * len(self.constraints)
        self.payload = payload_dynamic_parameters(params)
        self._share: float | None = None
        self.set_payload(0.0)

    # ---- state in world terms --------------------------------------------------------
    def world_state(self, node: BaseNode, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) of the full model: the base at ``node``, the tree at (q, v)."""
        return np.concatenate((node.q, q)), np.concatenate((node.v, v))

    def top_world(self, node: BaseNode, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The top's world pose and twist: centre p [m], scalar-first quaternion, world velocity of the centre, body omega."""
        bMt = pin.XYZQUATToSE3(q[self.top_q])
        oMt = pin.XYZQUATToSE3(node.q) * bMt
        twist = pin.Motion(v[self.top_v]) + bMt.actInv(pin.Motion(node.v))
        x, y, z, w = pin.Quaternion(oMt.rotation).coeffs()
        return oMt.translation.copy(), np.array([w, x, y, z]), oMt.rotation @ twist.linear, twist.angular.copy()

    def relative_top(
        self, node: BaseNode, p: np.ndarray, quat: np.ndarray, v: np.ndarray, omega: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The top's free-flyer (configuration, velocity) relative to the base at ``node`` for its world pose (p, scalar-first
        quat), world centre velocity v and body omega: the inverse of :meth:`top_world`."""
        R_T = kin.quat_to_rot(quat)
        oMt = pin.SE3(R_T, np.asarray(p, dtype=float))
        bMt = pin.XYZQUATToSE3(node.q).actInv(oMt)
        twist = pin.Motion(np.concatenate((R_T.T @ np.asarray(v, dtype=float), omega))) - bMt.actInv(pin.Motion(node.v))
        return pin.SE3ToXYZQUAT(bMt), twist.vector

    # ---- dynamics at a node ----------------------------------------------------------
    def set_payload(self, share: float) -> None:
        """The top's inertia with the payload share ``share`` in both models (only rebuilt when the share changes)."""
        if share != self._share:
            bare, per_share = self.payload
            inertia = pin.Inertia.FromDynamicParameters(bare + share * per_share)
            self.fixed.inertias[self.top_joint] = inertia
            self.full.inertias[self.top_joint + 1] = inertia
            self._share = share

    def top_inertia(self) -> pin.Inertia:
        """The top's inertia (with its payload share) about the top centre, top frame."""
        return self.fixed.inertias[self.top_joint]

    def _at(self, node: BaseNode) -> None:
        self.set_payload(node.share)
        self.fixed.gravity = pin.Motion(np.concatenate((node.gravity, np.zeros(3))))

    def frame_force(self, node: BaseNode, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The moving base frame's generalised force on the fixed model, ``rnea_full([q_B; q], [v_B; v], [a_B; 0])_r -
        rnea_fixed(q, v, 0)``: tau' = tau - this."""
        self._at(node)
        qf, vf = self.world_state(node, q, v)
        af = np.concatenate((node.a, np.zeros(self.fixed.nv)))
        return pin.rnea(self.full, self.full_data, qf, vf, af)[6:] - pin.nonLinearEffects(self.fixed, self.data, q, v)

    def acceleration(self, node: BaseNode, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Joint accelerations of the fixed model under the joint forces ``tau``, the base at ``node``; the closures'
        forces are left in ``data.lambda_c``."""
        tau_prime = tau - self.frame_force(node, q, v)
        return pin.constraintDynamics(self.fixed, self.data, q, v, tau_prime, self.constraints, self.constraint_datas, self.settings)

    def deck_wrench(self, node: BaseNode, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """[N, N m] the mechanism's wrench on the deck (world frame, torque about the base origin) at accelerations ``a``:
        minus the base joint's force of ``rnea_full`` (what the world must apply to the massless base)."""
        self._at(node)
        qf, vf = self.world_state(node, q, v)
        f = pin.rnea(self.full, self.full_data, qf, vf, np.concatenate((node.a, a)))[:6]
        return -np.concatenate((node.R @ f[:3], node.R @ f[3:]))

    def energy(self, node: BaseNode, q: np.ndarray, v: np.ndarray) -> float:
        """[J] kinetic + gravity potential energy of top, legs and payload (world frame; the base is massless)."""
        self.set_payload(node.share)
        return float(pin.computeMechanicalEnergy(self.full, self.full_data, *self.world_state(node, q, v)))

    def closure_gap(self) -> float:
        """[m] largest tip-to-anchor distance at the state of the last :meth:`acceleration` call."""
        return max(math.sqrt(x * x + y * y + z * z) for x, y, z in (d.c1Mc2.translation.tolist() for d in self.constraint_datas))

    def closure_residual(self, q: np.ndarray) -> float:
        """[m] largest distance between a piston tip and its top anchor at q (its own kinematics pass)."""
        pin.framesForwardKinematics(self.fixed, self.data, q)
        return max(
            float(np.linalg.norm(self.data.oMf[a].translation - self.data.oMf[b].translation))
            for a, b in zip(self.tip_frames, self.anchor_frames, strict=True)
        )

    def momentum(self, node: BaseNode, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """[kg m/s] world linear momentum of everything but the (massless) base: the full model's mass times its CoM velocity."""
        self.set_payload(node.share)
        pin.centerOfMass(self.full, self.full_data, *self.world_state(node, q, v))
        return self.full_data.mass[0] * self.full_data.vcom[0]

    def closure_jacobian(self, q: np.ndarray) -> np.ndarray:
        """The closures' velocity rows (tip minus anchor velocity, base-frame axes; 18 x nv) at q."""
        model, data = self.fixed, self.data
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        aligned = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        return np.vstack(
            [
                pin.getFrameJacobian(model, data, tip, aligned)[:3] - pin.getFrameJacobian(model, data, anchor, aligned)[:3]
                for tip, anchor in zip(self.tip_frames, self.anchor_frames, strict=True)
            ]
        )

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """The fixed model's (symmetric) mass matrix at q: the full model's block of the tree's coordinates."""
        M = pin.crba(self.fixed, self.data, q)
        return np.triu(M) + np.triu(M, 1).T
