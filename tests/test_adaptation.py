"""The feed-forward's leg estimates adapted online (fmu/CONTROLLER.md, step 14; fmu/adaptation.py, fmu/c/adaptation.c).

Estimator (its model: the legs need ``sum_k rho*_k Phi_k``, the feed-forward gives ``Phi_k + dr_k (Phi_k - Phi_k,0)``, the
feedback the rest, plus constants): it converges to the plant's ratios from a regressor like the deck's (a large constant,
lines at the sea's frequencies), stops at its bounds for a plant outside them, does not move on a still deck even under a
load coming in, and makes no step at a saturated sample. Controller: the adaptation frozen (gain 0) gives the design
feed-forward's outputs bit for bit (FMU and reference), and the FMU agrees with the reference while the estimates move.
"""

from __future__ import annotations

import numpy as np
from controller_fmu import run_sequence

from fmu.adaptation import ADAPTED, EstimateAdaptation
from fmu.configuration_values import configuration_start_values
from fmu.reference import ReferenceController
from model.base_motion import PaperWaves
from model.parameters import FeedForwardAdaptation, StewartParameters
from model.signals import ControllerInputs

T = 0.01


def _regressor(t: float) -> np.ndarray:
    """(2, 6) a deck-like regressor: the damping's at the deck's lines, the legs' weight a large constant plus other lines."""
    w = 0.4 * np.pi
    phase = np.arange(6) * 1.1
    phi = np.empty((ADAPTED, 6))
    phi[0] = 0.08 * np.sin(w * t + phase) + 0.03 * np.sin(0.5 * w * t + 2 * phase)
    phi[1] = 3.0 + 0.05 * np.cos(2 * w * t - phase) + 0.02 * np.sin(0.2 * w * t + phase)
    return phi


def _run(rho_true: np.ndarray, seconds: float) -> EstimateAdaptation:
    est = EstimateAdaptation(T, FeedForwardAdaptation())
    for k in range(round(seconds / T)):
        t = k * T
        phi = _regressor(t)
        given = phi + est.dr[:, None] * (phi - est.phi0) if est.primed else phi
        fb = (rho_true[:, None] * phi - given).sum(axis=0) + 40.0  # the legs' need less what the feed-forward gave
        est.advance(phi, fb, hold=False)
    return est


def test_estimates_converge_to_the_plants_ratios():
    """The plant at x2 and x0.6 of the design (the issue's estimates off by x0.5, x1.5 and between): within 1 % after 60 s."""
    for rho in ((2.0, 2.0), (0.6, 1.5), (1.0, 0.5)):
        est = _run(np.array(rho), 60.0)
        np.testing.assert_allclose(1.0 + est.dr, rho, rtol=0.01)


def test_estimates_stop_at_their_bounds():
    """A plant's damping at x6, then its legs' masses at x0.1 of the design (outside [0.25, 4]): that estimate ends on its
    bound, never past it, the other at the plant's."""
    est = _run(np.array([6.0, 1.0]), 60.0)
    assert 1.0 + est.dr[0] == 4.0 and abs(est.dr[1]) < 0.01
    est = _run(np.array([1.0, 0.1]), 60.0)
    assert 1.0 + est.dr[1] == 0.25 and abs(est.dr[0]) < 0.01


def test_still_deck_and_a_load_coming_in_leave_the_estimates_alone():
    """A constant regressor (the deck still) while a 64 N load ramps in over 30 s: the estimates stay exactly at the design."""
    est = EstimateAdaptation(T, FeedForwardAdaptation(gain=5.0))
    phi = _regressor(0.0)
    for k in range(6000):
        est.advance(phi, np.full(6, 64.0 * min(k * T / 30.0, 1.0)), hold=False)
    assert np.all(est.dr == 0.0)


def test_no_step_at_a_saturated_sample():
    """Saturated samples throughout: the filters run, the estimates do not move; the same run unsaturated moves them."""
    rho = np.array([2.0, 2.0])
    est = EstimateAdaptation(T, FeedForwardAdaptation())
    for k in range(2000):
        phi = _regressor(k * T)
        est.advance(phi, ((rho[:, None] - 1.0) * phi).sum(axis=0), hold=True)
    assert np.all(est.dr == 0.0) and np.all(est.power > 0.0)
    assert np.all(_run(rho, 20.0).dr > 0.5)


def _deck_inputs(params: StewartParameters, motion: PaperWaves, t: float, rng: np.random.Generator) -> ControllerInputs:
    """The deck's eq. (25) motion, the top near home with a pose error that follows the deck (the feedback then carries
    a part correlated with the regressor, so the estimates move)."""
    b = motion(t)
    home = np.asarray(params.home_position)
    p = home + 0.2 * b.p + rng.uniform(-1e-4, 1e-4, 3)
    z = np.zeros(3)
    return ControllerInputs(p, np.array([1.0, 0, 0, 0]), 0.2 * b.v, z, b.p, b.q, b.v, b.R.T @ b.omega, b.a, b.R.T @ b.alpha, home)


def _sequence(params: StewartParameters, n: int) -> list[ControllerInputs]:
    rng = np.random.default_rng(7)
    motion = PaperWaves(sigma_p=params.sigma_p, start=0.0, translation_amplitude=(0.0, 0.0, 0.02))
    return [_deck_inputs(params, motion, 3.0 + k * T, rng) for k in range(n)]


def _fmu_run(built_fmu, values: dict, inputs: list[ControllerInputs], name: str) -> np.ndarray:
    return run_sequence(built_fmu, values, inputs, name, T)


def _reference(
    params: StewartParameters, settings: FeedForwardAdaptation, seq: list[ControllerInputs]
) -> tuple[np.ndarray, ReferenceController]:
    ctrl = ReferenceController(params, adaptation=settings)
    rows = []
    for x in seq:
        rows.append(ctrl.sample(x).vector())
        ctrl.advance()
    return np.array(rows), ctrl


def test_frozen_adaptation_gives_the_design_feed_forward_bit_for_bit(built_fmu):
    """Adaptation on with gain 0 = adaptation off, every output bit for bit, FMU and reference, over 1000 samples of a moving
    deck; with the gain on the outputs differ (not vacuous)."""
    params = built_fmu.params
    values = configuration_start_values(params)
    seq = _sequence(params, 1000)
    off = _fmu_run(built_fmu, {**values, "adapt.enabled": False}, seq, "adapt-off")
    frozen = _fmu_run(built_fmu, {**values, "adapt.enabled": True, "adapt.gain": 0.0}, seq, "adapt-frozen")
    on = _fmu_run(built_fmu, {**values, "adapt.enabled": True, "adapt.gain": 5.0}, seq, "adapt-on")
    np.testing.assert_array_equal(frozen, off)
    assert np.max(np.abs(on - off)) > 0.0
    ref_off, _ = _reference(params, FeedForwardAdaptation(enabled=False), seq)
    ref_frozen, _ = _reference(params, FeedForwardAdaptation(gain=0.0), seq)
    np.testing.assert_array_equal(ref_frozen, ref_off)


def test_fmu_agrees_with_the_reference_while_the_estimates_move(built_fmu):
    """Every feed-forward, the frequency tracking and the adaptation (gain 5 / s) on, the deck moving and the feedback
    carrying a part correlated with it: FMU and reference within 1e-9 (|value| + 1) over 2000 samples, the estimates
    moved by more than 1 %."""
    params = built_fmu.params
    seq = _sequence(params, 2000)
    settings = FeedForwardAdaptation(gain=5.0)
    fmu = _fmu_run(built_fmu, {**configuration_start_values(params), "adapt.gain": 5.0}, seq, "adapt-agree")
    ref, ctrl = _reference(params, settings, seq)
    assert np.max(np.abs(ctrl.adaptation.dr)) > 0.01
    assert np.max(np.abs(fmu - ref) / (np.abs(ref) + 1.0)) <= 1e-9
