"""The block-drawn input noise (cosim/input_noise.py) gives the bits of the per-step reference: one ``rng.normal(0, sigma,
3)`` per noisy group and step, added to a vector group or turned into ``q exp(dphi / 2)`` by numpy's 2-norm and
``model.kinematics.quat_multiply`` (the measurement channel's original code), over many blocks, on random states."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.input_noise import BLOCK_STEPS, InputNoise, perturbed
from model import kinematics as kin

# the inputs' groups in order: (size, is a quaternion); the Monte Carlo's levels on the first six, then all ten noisy
GROUPS = [(3, False), (4, True), (3, False), (3, False), (3, False), (4, True), (3, False), (3, False), (3, False), (3, False)]
MONTE_CARLO = [6e-6, 3e-5, 8.5e-4, 1.7e-3, 1e-4, 3.5e-4, 0.0, 0.0, 0.0, 0.0]
ALL = [1e-3, 2e-2, 0.5, 0.1, 1e-3, 0.3, 0.2, 0.4, 2.0, 5.0]


def _reference_rotation(q: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    dphi = rng.normal(0.0, sigma, 3)
    angle = float(np.linalg.norm(dphi))
    dq = np.concatenate([[math.cos(angle / 2)], (math.sin(angle / 2) / angle if angle > 0 else 0.5) * dphi])
    out = kin.quat_multiply(q, dq)
    return out / np.linalg.norm(out)


def _layout() -> list[slice]:
    parts, at = [], 0
    for size, _ in GROUPS:
        parts.append(slice(at, at + size))
        at += size
    return parts


def _states(rng: np.random.Generator, n: int) -> np.ndarray:
    """Random input vectors (unit quaternions in the quaternion groups, values of several magnitudes elsewhere)."""
    v = rng.normal(size=(n, 3 + sum(s for s, _ in GROUPS))) * rng.choice([1e-3, 1.0, 50.0], size=(n, 1))
    for part, (_, rot) in zip(_layout(), GROUPS, strict=True):
        if rot:
            v[:, part] /= np.linalg.norm(v[:, part], axis=1, keepdims=True)
    return v


@pytest.mark.parametrize("levels", [MONTE_CARLO, ALL, [0.0] * 9 + [0.7]], ids=["monte-carlo", "all", "last-only"])
def test_block_drawn_noise_has_the_bits_of_the_per_step_reference(levels: list[float]) -> None:
    steps = 3 * BLOCK_STEPS + 17  # several blocks and a partial one
    states = _states(np.random.default_rng(3), steps)
    parts = _layout()
    noise = InputNoise([(p, s, rot) for p, s, (_, rot) in zip(parts, levels, GROUPS, strict=True)], np.random.default_rng(2026))
    ref_rng = np.random.default_rng(2026)
    for k in range(steps):
        v = states[k]
        expected = v.copy()
        for part, sigma, (_, rot) in zip(parts, levels, GROUPS, strict=True):
            if sigma > 0:
                expected[part] = _reference_rotation(v[part], sigma, ref_rng) if rot else v[part] + ref_rng.normal(0.0, sigma, 3)
        got = noise.apply(v)
        assert got.tobytes() == expected.tobytes(), f"step {k}: {got - expected}"
        assert got is not v and np.array_equal(v, states[k])  # the caller's vector untouched
    assert noise.any


def test_the_rotation_in_plain_floats_is_the_numpy_one_bit_for_bit_and_a_unit_quaternion() -> None:
    rng = np.random.default_rng(7)
    for seed in range(20000):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        sigma = float(rng.choice([1e-6, 1e-3, 0.3, 3.0]))
        ref = _reference_rotation(q, sigma, np.random.default_rng(seed))
        got = np.array(perturbed(q, np.random.default_rng(seed).normal(0.0, sigma, 3)))
        assert got.tobytes() == ref.tobytes()
        assert abs(np.linalg.norm(got) - 1.0) < 1e-15
    assert perturbed(np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3)) == [1.0, 0.0, 0.0, 0.0]  # no rotation: angle 0 handled


def test_no_noisy_group_draws_nothing_and_leaves_the_vector_unchanged() -> None:
    rng = np.random.default_rng(5)
    state = rng.bit_generator.state
    noise = InputNoise([(p, 0.0, rot) for p, (_, rot) in zip(_layout(), GROUPS, strict=True)], rng)
    assert not noise.any
    v = _states(np.random.default_rng(1), 1)[0]
    assert noise.apply(v).tobytes() == v.tobytes()
    assert rng.bit_generator.state == state  # nothing drawn


def test_the_elements_without_noise_keep_their_bits_negative_zero_and_nan_included() -> None:
    """The vector groups' draws are added as one row with -0.0 where nothing is drawn: ``x + -0.0`` must be ``x`` itself."""
    parts = _layout()
    noise = InputNoise([(p, s, rot) for p, s, (_, rot) in zip(parts, MONTE_CARLO, GROUPS, strict=True)], np.random.default_rng(1))
    v = _states(np.random.default_rng(4), 1)[0]
    quiet = [i for p, s in zip(parts, MONTE_CARLO, strict=True) if s == 0 for i in range(p.start, p.stop)]
    quiet += list(range(parts[-1].stop, v.size))
    v[quiet] = np.resize([-0.0, 0.0, np.nan, -np.inf, 5e-324, -1.5], len(quiet))
    for _ in range(BLOCK_STEPS + 3):
        got = noise.apply(v)
        assert got[quiet].tobytes() == v[quiet].tobytes()
        assert np.signbit(got[quiet]).tolist() == np.signbit(v[quiet]).tolist()
