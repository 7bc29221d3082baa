"""The legs' whole feed-forward (fmu/CONTROLLER.md, steps 7b, 7c, 7d) against the multibody plant's inverse dynamics.

With the top held still in the world while the deck moves, the forces the six actuators must apply are the plant's own
inverse dynamics: the tree's accelerations that keep the top still (the assembled states of the closed chain at nearby
instants, differenced), Pinocchio's RNEA of the whole tree with the moving base, and the closures' forces solved out as
in the holding forces. They must equal the rigid top's statics plus the feed-forward of the legs' damping, weight and
inertia with the true leg parameters as estimates; without the inertia term they miss by far.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from fmu.feedforward import leg_inertia_estimates
from fmu.reference import ReferenceController
from model import kinematics as kin
from model.base_motion import PaperWaves
from model.base_nodes import BaseNode, node_row
from model.multibody import MultibodyPlant
from model.parameters import StewartParameters
from model.signals import ControllerInputs

# thin legs: the plant's axial inertia m r^2 / 2, which the feed-forward leaves out, becomes negligible
THIN = {"legs": {"cylinder_radius": 1e-5, "piston_radius": 1e-5}}


def _deck(seed: int) -> PaperWaves:
    """A deck moving on all six axes at several frequencies (bigger and faster than eq. 25, so the inertia counts)."""
    rng = np.random.default_rng(seed)
    return PaperWaves(
        sigma_p=2.5,
        translation_amplitude=tuple(rng.uniform(0.01, 0.03, 3)),
        translation_ratio=(0.7, 1.0, 1.3),
        rotation_amplitude=tuple(rng.uniform(0.05, 0.15, 3)),
        rotation_ratio=(0.9, 1.1, 0.6),
        start=-10.0,
    )


def _needed_forces(params: StewartParameters, motion: PaperWaves, t: float, p_T: np.ndarray, q_T: np.ndarray) -> np.ndarray:
    """[N] the actuator forces that keep the top at (p_T, q_T), still, at time t: inverse dynamics of the plant."""
    plant = MultibodyPlant(params, motion, backend="python")
    mech = plant.free
    zero = np.zeros(3)

    def state(tau: float) -> tuple[BaseNode, np.ndarray, np.ndarray]:
        node = BaseNode(node_row(motion, params, tau), params.gravity)
        return (node, *plant.assemble(node, p_T, q_T, zero, zero))

    h = 1e-4
    node, q, v = state(t)
    a = (state(t + h)[2] - state(t - h)[2]) / (2 * h)
    mech.set_payload(node.share)
    qf, vf = mech.world_state(node, q, v)
    tau = pin.rnea(mech.full, mech.full_data, qf, vf, np.concatenate((node.a, a)))[6:]
    S = np.zeros((mech.fixed.nv, 6))
    S[mech.prismatic_v, np.arange(6)] = 1.0
    f = np.linalg.solve(np.hstack([S, mech.closure_jacobian(q).T]), tau)[:6]
    return f + params.legs.damping * v[mech.prismatic_v]  # the actuators' damping -c ldot also acts on the legs


def _inputs(params: StewartParameters, motion: PaperWaves, t: float, p_T: np.ndarray, q_T: np.ndarray) -> ControllerInputs:
    b = motion(t)
    z = np.zeros(3)
    return ControllerInputs(p_T, q_T, z, z, b.p, b.q, b.v, b.R.T @ b.omega, b.a, b.R.T @ b.alpha, p_T)


def _feed_forward(params: StewartParameters, inputs: ControllerInputs, inertia: bool = True) -> np.ndarray:
    """The reference's feed-forward alone: its forces with the true leg parameters as estimates minus with none."""
    legs = params.legs
    at_the_instant = {"jacobian_lead": 0.0}  # the inverse dynamics at the sampled poses (not step 6's hold poses)
    on = ReferenceController(
        params,
        ff_damping=legs.damping,
        base_twist_source="inputs",
        ff_cylinder_mass=legs.cylinder_mass,
        ff_piston_mass=legs.piston_mass,
        ff_leg_inertia=inertia,
        **at_the_instant,
    )
    off = ReferenceController(params, ff_damping=0.0, ff_cylinder_mass=0.0, ff_piston_mass=0.0, ff_leg_inertia=False, **at_the_instant)
    return on.sample(inputs).f - off.sample(inputs).f


@pytest.mark.parametrize("seed", range(3))
def test_feed_forward_is_the_plants_inverse_dynamics_of_the_legs(seed):
    """At three deck states (twist and acceleration on every axis, the top off home and tilted): the forces that hold the
    top still = the rigid top's statics + the feed-forward of damping, weight and inertia, to 1e-5 of the inertia's share
    (so without it the check fails by five orders of magnitude)."""
    params = StewartParameters().with_updates({**THIN, "payload": {"mass": 0.0}})
    motion = _deck(seed)
    rng = np.random.default_rng(100 + seed)
    t = float(rng.uniform(0.0, 20.0))
    b = motion(t)
    p_T = b.p + b.R @ np.asarray(params.home_position) + rng.uniform(-0.01, 0.01, 3)
    q_T = kin.quat_multiply(b.q, np.array([math.cos(0.05), *(math.sin(0.05) * np.array([0.6, 0.0, 0.8]))]))
    needed = _needed_forces(params, motion, t, p_T, q_T)
    J = kin.top_jacobian(params, p_T, q_T, b.p, b.q)
    rigid = np.linalg.solve(J.T, np.array([0.0, 0.0, params.top.mass * params.gravity, 0.0, 0.0, 0.0]))
    inputs = _inputs(params, motion, t, p_T, q_T)
    ff = _feed_forward(params, inputs)
    inertia = np.max(np.abs(ff - _feed_forward(params, inputs, inertia=False)))
    assert np.max(np.abs(needed - rigid - ff)) <= 1e-5 * inertia


def test_shipped_legs_axial_inertia_is_a_small_remainder():
    """With the shipped leg radii (axial inertia m r^2 / 2, which the feed-forward leaves out) the feed-forward still gives
    the plant's inverse dynamics to 0.1 % of the inertia's share."""
    params = StewartParameters().with_updates({"payload": {"mass": 0.0}})
    motion = _deck(7)
    t = 3.3
    b = motion(t)
    p_T = b.p + b.R @ np.asarray(params.home_position)
    needed = _needed_forces(params, motion, t, p_T, b.q)
    J = kin.top_jacobian(params, p_T, b.q, b.p, b.q)
    rigid = np.linalg.solve(J.T, np.array([0.0, 0.0, params.top.mass * params.gravity, 0.0, 0.0, 0.0]))
    inputs = _inputs(params, motion, t, p_T, b.q)
    ff = _feed_forward(params, inputs)
    inertia = np.max(np.abs(ff - _feed_forward(params, inputs, inertia=False)))
    assert np.max(np.abs(needed - rigid - ff)) <= 1e-3 * inertia


def test_inertia_estimates_are_the_plants_thin_rods():
    """leg_inertia_estimates of the plant's masses = the URDF's transverse rod inertia m (f l0)^2 / 12."""
    from model.urdf import leg_rod_inertia

    params = StewartParameters()
    legs = params.legs
    rod = legs.rod_length_fraction * params.home_leg_lengths[0]
    J_c, J_p = leg_inertia_estimates(params, legs.cylinder_mass, legs.piston_mass)
    assert J_c == pytest.approx(leg_rod_inertia(legs.cylinder_mass, rod, legs.cylinder_radius)[0], rel=1e-12)
    assert J_p == pytest.approx(leg_rod_inertia(legs.piston_mass, rod, legs.piston_radius)[0], rel=1e-12)
