"""The rotation design on the mechanism: the poles land where the design asks, on the mechanism's axis model."""

from __future__ import annotations

import numpy as np
import pytest

from fmu.design.effective_inertia import leg_damping_matrix, legs_effective_inertia
from fmu.design.rotation import axis_model, design_rotation, mechanism_axes
from model.parameters import RotationDesign, StewartParameters


@pytest.fixture(scope="module")
def params() -> StewartParameters:
    return StewartParameters()


def test_poles_are_placed_as_specified(params: StewartParameters) -> None:
    """Each axis' sampled closed loop has the PD pair at (wn, zeta) and each resonator at its frequency with the set decay."""
    spec = RotationDesign()
    gains = design_rotation(params, spec)
    T = params.controller.sample_period
    omegas = tuple(r * params.sigma_r for r in spec.ratios)
    inertia, damping = mechanism_axes(params)
    wn, zeta = spec.natural_frequency, spec.damping_ratio
    wanted = [complex(-zeta * wn, wn * np.sqrt(1 - zeta**2))] + [complex(-spec.resonator_decay, w) for w in omegas]
    wanted = np.exp(np.array(wanted + [w.conjugate() for w in wanted]) * T)
    for j in range(3):
        Phi, Gam = axis_model(float(inertia[j]), float(damping[j]), T, omegas)
        G = np.concatenate([[0.5 * gains.k1[j], gains.k2[j]], -gains.K_res[j]])  # u = -G z with theta = 2 eps
        got = np.linalg.eigvals(Phi - Gam @ G[None, :])
        for z in wanted:
            assert np.min(np.abs(got - z)) < 1e-8


def test_axes_are_the_mechanism_not_the_bare_top(params: StewartParameters) -> None:
    """The design inertia is I_m plus the legs' (about 25 times I_m), the damping the actuators' rotational share."""
    inertia, damping = mechanism_axes(params)
    legs = np.diag(legs_effective_inertia(params).matrix[3:, 3:])
    np.testing.assert_allclose(inertia, np.asarray(params.top.inertia) + legs)
    assert np.all(inertia > 20 * np.asarray(params.top.inertia))
    np.testing.assert_allclose(damping, np.diag(leg_damping_matrix(params))[3:])


def test_stiffer_design_gives_larger_gains(params: StewartParameters) -> None:
    soft, stiff = (design_rotation(params, RotationDesign(natural_frequency=w)) for w in (15.0, 30.0))
    assert np.all(stiff.k1 > soft.k1) and np.all(stiff.k2 > soft.k2)


def test_bad_ratios_are_refused() -> None:
    with pytest.raises(ValueError, match="ratios"):
        RotationDesign(ratios=(0.2, 0.5, 0.0, 2.0))
    with pytest.raises(ValueError, match="ratios"):
        RotationDesign(ratios=(0.2, 0.5, 0.5, 2.0))
