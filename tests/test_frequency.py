"""The deck-frequency estimator and the resonators it re-tunes (fmu/CONTROLLER.md, step 12; fmu/frequency.py, fmu/c/frequency.c).

Estimator: driven by the leg rates the deck's eq. (25) motion causes (the top held at home), it converges to the deck's
frequency anywhere in the design range, stays at its bound for a deck outside it, follows a step at no more than its
rate bound, and does not move on a still deck. Resonators: the exact discretisation at the current frequency (a pair
driven at its own frequency grows like the continuous solution), a frozen frequency gives the fixed-frequency
controller's outputs bit for bit (FMU and reference), and the FMU agrees with the reference with the tracking on.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from controller_fmu import run_sequence

from fmu.configuration_values import configuration_start_values
from fmu.frequency import FrequencyEstimator
from fmu.reference import ReferenceController, _resonator_step
from model import kinematics as kin
from model.base_motion import PaperWaves, sample
from model.parameters import FrequencyTracking, StewartParameters
from model.signals import ControllerInputs

T = 0.01


def _leg_rates(params: StewartParameters, motion, times: np.ndarray) -> np.ndarray:
    """(n, 6) the deck-caused leg rates ldot_B with the top held at home over the base (step 7b's formula)."""
    rows = sample(motion, times)
    out = np.empty((times.size, 6))
    for k, r in enumerate(rows):
        p_B, q_B, v, w = r[0:3], r[3:7], r[7:10], r[10:13]
        a_B = params.base_anchors @ kin.quat_to_rot(q_B).T
        L = params.top_anchors + np.asarray(params.home_position) - a_B - p_B
        n = L / np.linalg.norm(L, axis=1)[:, None]
        out[k] = -(n @ v) - kin.cross(a_B, n) @ w
    return out


def _run(params: StewartParameters, rates: np.ndarray, tracking: FrequencyTracking | None = None) -> np.ndarray:
    """sigma_hat / sigma_r after each sample."""
    est = FrequencyEstimator(params.sigma_r, T, tracking or params.controller.frequency)
    out = np.empty(len(rates))
    for k, u in enumerate(rates):
        est.advance(u)
        out[k] = est.sigma / params.sigma_r
    return out


def _waves(params: StewartParameters, factor: float) -> PaperWaves:
    return PaperWaves(sigma_p=params.sigma_p * factor, start=0.0, ramp_time=5.0)


@pytest.mark.parametrize("factor", [0.7, 0.85, 1.0, 1.2, 1.4])
def test_estimate_converges_to_the_deck_frequency_in_the_design_range(factor):
    """Eq. (25) at factor x sigma_p over the estimate's range (0.7 ... 1.4): within 1 % of the deck's fundamental after 40 s, and
    stays there (30 s more; the other tones of eq. 25 leave a small ripple)."""
    params = StewartParameters()
    t = np.arange(0.0, 70.0, T)
    k = _run(params, _leg_rates(params, _waves(params, factor), t))
    settled = k[t >= 40.0]
    assert np.max(np.abs(settled / factor - 1.0)) < 0.01


@pytest.mark.parametrize(("factor", "bound"), [(0.5, 0.7), (1.8, 1.4)])
def test_estimate_stays_in_the_design_range(factor, bound):
    """A deck outside the range: the estimate ends at its bound and never leaves [min_ratio, max_ratio]."""
    params = StewartParameters()
    t = np.arange(0.0, 60.0, T)
    k = _run(params, _leg_rates(params, _waves(params, factor), t))
    f = params.controller.frequency
    assert np.all((k >= f.min_ratio) & (k <= f.max_ratio))
    assert k[-1] == pytest.approx(bound, abs=1e-12)


def test_frequency_step_is_followed_at_the_rate_bound():
    """The deck's frequency steps from sigma_p to 1.3 sigma_p at t = 40 s: the estimate never changes faster than
    max_rate, reaches 1.3 within 1 % by 40 s later, and was at 1 before the step."""
    params = StewartParameters()
    t = np.arange(0.0, 80.0, T)
    before = _leg_rates(params, _waves(params, 1.0), t[t < 40.0])
    after = _leg_rates(params, PaperWaves(sigma_p=1.3 * params.sigma_p, start=0.0), t[t >= 40.0])
    k = _run(params, np.vstack([before, after]))
    rate = params.controller.frequency.max_rate
    assert np.max(np.abs(np.diff(k))) <= rate * T * (1 + 1e-9)
    assert abs(k[t.searchsorted(39.9)] - 1.0) < 0.01
    assert abs(k[-1] / 1.3 - 1.0) < 0.01
    assert np.max(np.abs(np.diff(k))) > 0.5 * rate * T  # the bound was reached: the test exercises it


def test_still_or_noisy_deck_leaves_the_design_frequency():
    """No deck motion: exactly sigma_r. Leg-rate noise of 1 mm/s (a motion sensor's velocity noise at the legs): within
    1 % of sigma_r after 100 s."""
    params = StewartParameters()
    assert np.all(_run(params, np.zeros((500, 6))) == 1.0)
    noise = np.random.default_rng(3).normal(0.0, 1e-3, (10000, 6))
    assert np.max(np.abs(_run(params, noise) - 1.0)) < 0.01


def test_resonator_step_is_the_exact_solution_at_its_frequency():
    """x'' = -w^2 x + e held: after n steps from rest x = e (1 - cos(w t)) / w^2, for frequencies across the range."""
    for w in (0.7 * 1.2566, 1.2566, 1.4 * 2 * 1.2566):
        x = np.zeros(2)
        for _ in range(1000):
            x = _resonator_step(x, w, T, 0.3)
        t = 1000 * T
        np.testing.assert_allclose(x, [0.3 * (1 - math.cos(w * t)) / w**2, 0.3 * math.sin(w * t) / w], rtol=1e-9, atol=1e-12)


def _deck_inputs(params: StewartParameters, motion: PaperWaves, t: float, rng: np.random.Generator) -> ControllerInputs:
    b = motion(t)
    home = np.asarray(params.home_position)
    p = b.p + b.R @ home + rng.uniform(-2e-3, 2e-3, 3)
    z = np.zeros(3)
    return ControllerInputs(p, b.q, rng.uniform(-0.01, 0.01, 3), z, b.p, b.q, b.v, b.R.T @ b.omega, b.a, b.R.T @ b.alpha, home)


def _fmu_run(built_fmu, values: dict, inputs: list[ControllerInputs], name: str) -> np.ndarray:
    return run_sequence(built_fmu, values, inputs, name, T)


def _sequence(params: StewartParameters, factor: float, n: int) -> list[ControllerInputs]:
    rng = np.random.default_rng(5)
    motion = PaperWaves(sigma_p=factor * params.sigma_p, start=0.0)
    return [_deck_inputs(params, motion, 3.0 + k * T, rng) for k in range(n)]


def test_frozen_frequency_gives_the_fixed_frequency_outputs_bit_for_bit(built_fmu):
    """Tracking on with the loop's gain 0 (the estimate frozen at sigma_r) = tracking off, every output bit for bit, on the
    FMU and on the reference, over 300 samples of a moving deck; with the gain on the outputs differ (not vacuous)."""
    params = built_fmu.params
    values = configuration_start_values(params)
    seq = _sequence(params, 1.3, 300)
    off = _fmu_run(built_fmu, {**values, "freq.track": False}, seq, "freq-off")
    frozen = _fmu_run(built_fmu, {**values, "freq.track": True, "freq.gain": 0.0}, seq, "freq-frozen")
    on = _fmu_run(built_fmu, {**values, "freq.track": True}, seq, "freq-on")
    np.testing.assert_array_equal(frozen, off)
    assert np.max(np.abs(on - off)) > 0.0
    refs = {}
    for name, tracking in (("off", FrequencyTracking(track=False)), ("frozen", FrequencyTracking(gain=0.0))):
        ctrl = ReferenceController(params, frequency=tracking)
        rows = []
        for x in seq:
            o = ctrl.sample(x)
            rows.append(np.concatenate([o.f, o.u_F, o.u_tau]))
            ctrl.advance()
        refs[name] = np.array(rows)
    np.testing.assert_array_equal(refs["frozen"], refs["off"])


def test_fmu_agrees_with_the_reference_with_everything_on(built_fmu):
    """The shipped start values (feed-forwards of damping, weight, inertia; the frequency tracking) on a deck at 1.3
    sigma_p: FMU and reference within 1e-9 (|value| + 1) over 3000 samples (30 s: the estimate moves by about 25 %)."""
    params = built_fmu.params
    seq = _sequence(params, 1.3, 3000)
    fmu = _fmu_run(built_fmu, configuration_start_values(params), seq, "freq-agree")
    ctrl = ReferenceController(params)
    worst = 0.0
    for k, x in enumerate(seq):
        expected = ctrl.sample(x).vector()  # every output, the governor's too
        worst = max(worst, float(np.max(np.abs(fmu[k] - expected) / (np.abs(expected) + 1.0))))
        ctrl.advance()
    assert ctrl.frequency.sigma / params.sigma_r > 1.2  # the estimate did move
    assert worst <= 1e-9
