"""The legs' effective inertia used by the controller design, against the Pinocchio model."""

from __future__ import annotations

import numpy as np
import pytest

from fmu.design.effective_inertia import legs_effective_inertia
from model.base_motion import StillBase
from model.multibody import MultibodyPlant
from model.parameters import StewartParameters
from model.urdf import leg_frame, leg_rod_inertia


@pytest.mark.parametrize("offset", [(0.0, 0.0, 0.0), (0.015, -0.01, 0.008)], ids=["home", "off-home"])
def test_kinetic_energy_argument_matches_the_multibody_model(offset: tuple[float, float, float]) -> None:
    """0.5 xi^T (M_top + M_legs) xi equals the multibody kinetic energy for random top twists xi.

    fmu.design.effective_inertia derives M_legs from each leg's kinematics (kinetic-energy argument);
    the multibody plant gets the same energy from Pinocchio's crba over the assembled chain.
    Two independent computations; the design's mass and inertia ranges rest on the first.

    The design neglects the legs' small axial inertia (model/urdf.py: ``m r^2 / 2`` of the visual radius). Through the
    universal joint a leg turns about its own axis n only at ``w_a = u1' sin(u2)`` (u1 about the base-fixed axis e_x,
    u2 about the cross): zero at home, where the design is exact, and second order off it. The expected energy adds
    that term, computed from the swing rate ``w_perp = n x u / l``: ``w_a = (w_perp . e_x) (e_x . n) / (1 - (e_x . n)^2)``
    (without it the off-home case differs by ~1e-5 relative).
    """
    params = StewartParameters()
    plant = MultibodyPlant(params, StillBase())
    p = np.asarray(params.home_position) + np.asarray(offset)
    q = np.array([1.0, 0.0, 0.0, 0.0])
    pose = (p, q, np.zeros(3), q)
    M = legs_effective_inertia(params, pose).matrix + np.diag([params.top.mass] * 3 + list(params.top.inertia))
    plant.set_top_state(p, q, np.zeros(3), np.zeros(3))
    e_rest = plant.energy()
    rng = np.random.default_rng(7)
    for _ in range(5):
        xi = rng.normal(size=6) * np.array([0.05, 0.05, 0.05, 0.5, 0.5, 0.5])
        plant.set_top_state(p, q, xi[:3], xi[3:])  # at q = identity the body omega is the world one
        kinetic = plant.energy() - e_rest
        assert kinetic == pytest.approx(0.5 * xi @ M @ xi + _axial_energy(params, p, xi), rel=1e-9)


def _axial_energy(params: StewartParameters, p: np.ndarray, xi: np.ndarray) -> float:
    """[J] kinetic energy of the legs' spin about their own axes (base still at the origin, top at p, unrotated)."""
    legs = params.legs
    energy = 0.0
    for i in range(6):
        rod = legs.rod_length_fraction * params.home_leg_lengths[i]
        bodies = ((legs.cylinder_mass, legs.cylinder_radius), (legs.piston_mass, legs.piston_radius))
        axial = sum(leg_rod_inertia(m, rod, r)[1] for m, r in bodies)
        a = params.top_anchors[i]
        L = p + a - params.base_anchors[i]
        n = L / np.linalg.norm(L)
        u = xi[:3] + np.cross(xi[3:], a)
        w_perp = np.cross(n, u) / np.linalg.norm(L)
        e_x = leg_frame(params, i)[:, 0]
        c = e_x @ n
        energy += 0.5 * axial * ((w_perp @ e_x) * c / (1 - c * c)) ** 2
    return energy


def test_legs_add_tens_of_top_inertias() -> None:
    """The legs add 20-50 I_m in rotation and about half a kilogram in translation (DESIGN.md: roughly 20-35x)."""
    params = StewartParameters()
    legs = legs_effective_inertia(params)
    ratio = legs.inertia / np.asarray(params.top.inertia)
    assert np.all((ratio > 15) & (ratio < 60))
    assert 0.3 < legs.mass < 0.9
