"""Step 7a's blend of the deck's attitude with its integrated rates (fmu/deck_blend.py, fmu/c/deck_attitude.c).

On eq. (25)'s deck without noise the blend follows the measured attitude without lag (the prediction integrates the
deck's own rates); with a motion reference unit's attitude noise it takes most of that noise out; the first sample and
a controller without the deck's twist inputs take base.q as given; the FMU agrees with the reference on a noisy deck.
"""

from __future__ import annotations

import numpy as np
from controller_fmu import run_sequence

from fmu.configuration_values import configuration_start_values
from fmu.deck_blend import DeckBlend
from fmu.reference import ReferenceController, rotation_vector
from model import kinematics as kin
from model.base_motion import PaperWaves
from model.signals import ControllerInputs

T = 0.01


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    """[rad] the rotation between two unit quaternions."""
    return float(np.linalg.norm(rotation_vector(kin.quat_multiply(a * np.array([1.0, -1.0, -1.0, -1.0]), b))))


def _blended(motion: PaperWaves, n: int, attitude_noise: float, rng: np.random.Generator) -> tuple[list[float], list[float]]:
    """Per sample: the blend's and the measurement's angle from the deck's true attitude."""
    blend = DeckBlend(T, 2.0, on=True)
    ours, measured = [], []
    for k in range(n):
        b = motion(10.0 + k * T)
        q = kin.quat_multiply(b.q, np.array([1.0, *(0.5 * rng.normal(0.0, attitude_noise, 3))]))
        q = q / np.linalg.norm(q)
        used = blend.attitude(q)
        blend.predict(np.zeros(3), np.zeros(3), used, b.R.T @ b.omega, b.R.T @ b.alpha)
        ours.append(_angle(used, b.q))
        measured.append(_angle(q, b.q))
    return ours, measured


def test_blend_follows_a_noise_free_deck_without_lag():
    """Eq. (25)'s deck (0.25 rad of pitch at 1.26 rad/s): after 5 s the blend is within 1e-5 rad of the attitude: the
    prediction's truncation, T^3 / 6 times the rate's second derivative per sample (8e-8 rad), over the blend's pull-back
    k T = 0.02 a sample, is about 4e-6 rad (against the measurement-noise case's 3.5e-4 rad)."""
    ours, _ = _blended(PaperWaves(start=0.0, ramp_time=5.0), 1000, 0.0, np.random.default_rng(1))
    assert max(ours[500:]) < 1e-5


def test_blend_takes_most_of_the_attitude_noise_out():
    """3.5e-4 rad of white attitude noise (the measurement-noise case's motion reference unit): the blend's error RMS is
    under a fifth of the measurement's (the gyro's integral carries the motion; the noise is low-passed at 2 rad/s)."""
    ours, measured = _blended(PaperWaves(start=0.0, ramp_time=5.0), 3000, 3.5e-4, np.random.default_rng(2))
    rms = [float(np.sqrt(np.mean(np.square(x[500:])))) for x in (ours, measured)]
    assert rms[1] > 3.5e-4  # three axes of noise
    assert rms[0] < 0.2 * rms[1], rms


def test_first_sample_and_no_twist_inputs_take_base_q_as_given():
    q = np.array([0.9, 0.1, -0.3, 0.2]) / np.linalg.norm([0.9, 0.1, -0.3, 0.2])
    blend = DeckBlend(T, 2.0, on=True)
    assert blend.attitude(q) is q
    off = DeckBlend(T, 2.0, on=False)
    off.predict(np.zeros(3), np.zeros(3), q, np.ones(3), np.ones(3))
    assert off.attitude(q) is q


def test_fmu_agrees_with_the_reference_on_a_noisy_deck(built_fmu):
    """The shipped start values on eq. (25) with the measurement-noise case's attitude noise on base.q (and noise on the
    deck's rates): FMU and reference within 1e-9 (|value| + 1) over 2000 samples."""
    params = built_fmu.params
    motion = PaperWaves(start=0.0, ramp_time=5.0)
    rng = np.random.default_rng(7)
    home = np.asarray(params.home_position)
    seq = []
    for k in range(2000):
        b = motion(3.0 + k * T)
        q_B = kin.quat_multiply(b.q, np.array([1.0, *(0.5 * rng.normal(0.0, 3.5e-4, 3))]))
        w, w_dot = b.R.T @ b.omega + rng.normal(0.0, 8.6e-4, 3), b.R.T @ b.alpha + rng.normal(0.0, 0.12, 3)
        p = b.p + b.R @ home + rng.uniform(-2e-3, 2e-3, 3)
        seq.append(ControllerInputs(p, b.q, rng.uniform(-0.01, 0.01, 3), np.zeros(3), b.p, q_B, b.v, w, b.a, w_dot, home))
    fmu = run_sequence(built_fmu, configuration_start_values(params), seq, "deck-blend", T)
    ctrl = ReferenceController(params)
    worst = 0.0
    for k, x in enumerate(seq):
        expected = ctrl.sample(x).vector()
        worst = max(worst, float(np.max(np.abs(fmu[k] - expected) / (np.abs(expected) + 1.0))))
        ctrl.advance()
    assert ctrl.deck.q_pred is not None
    assert worst <= 1e-9
