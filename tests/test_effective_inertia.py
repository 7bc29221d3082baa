"""The legs' effective inertia used by the controller design, against the Pinocchio model."""

from __future__ import annotations

import numpy as np
import pytest

from fmu.design.effective_inertia import legs_effective_inertia
from model.base_motion import StillBase
from model.multibody import MultibodyPlant
from model.parameters import StewartParameters


@pytest.mark.parametrize("offset", [(0.0, 0.0, 0.0), (0.015, -0.01, 0.008)], ids=["home", "off-home"])
def test_kinetic_energy_argument_matches_the_multibody_model(offset: tuple[float, float, float]) -> None:
    """0.5 xi^T (M_top + M_legs) xi equals the multibody kinetic energy for random top twists xi.

    fmu.design.effective_inertia derives M_legs from each leg's kinematics (kinetic-energy argument);
    the multibody plant gets the same energy from Pinocchio's crba over the assembled chain.
    Two independent computations; the design's mass and inertia ranges rest on the first.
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
        assert kinetic == pytest.approx(0.5 * xi @ M @ xi, rel=1e-9)


def test_legs_add_tens_of_top_inertias() -> None:
    """The legs add 20-50 I_m in rotation and about half a kilogram in translation (DESIGN.md: roughly 20-35x)."""
    params = StewartParameters()
    legs = legs_effective_inertia(params)
    ratio = legs.inertia / np.asarray(params.top.inertia)
    assert np.all((ratio > 15) & (ratio < 60))
    assert 0.3 < legs.mass < 0.9
