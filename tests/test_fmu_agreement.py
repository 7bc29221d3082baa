"""The C FMU and the Python reference (fmu/reference.py) agree to round-off on random input sequences.

Both are driven with the same timing: at a sample instant the FMU's outputs must equal
``ReferenceController.sample``; between samples (H = T/2) they must equal the held sample;
a step H = 5T is five reference samples on the held inputs.
"""

from __future__ import annotations

import numpy as np
import pytest
from controller_fmu import ControllerFmu

from fmu.reference import ControllerOutputs, ReferenceController
from model.kinematics import quat_multiply, quat_to_rot, top_jacobian
from model.signals import ControllerInputs

SEQUENCES = 1000
TOLERANCE = 1e-9  # relative to |value| + 1 (N or N m)


def _random_inputs(rng: np.random.Generator, params, far_reference: bool, rotation) -> ControllerInputs:
    """A pose with cond_1(J_T) < 100, rates, a reference; quaternions up to 5e-4 off unit norm (renormalised by both)."""
    home = np.asarray(params.home_position)
    while True:
        base_q = rotation(rng, 0.2)
        base_p = rng.uniform(-0.01, 0.01, 3)
        top_q = quat_multiply(base_q, rotation(rng, 0.3))
        top_p = base_p + quat_to_rot(base_q) @ home + rng.uniform(-0.03, 0.03, 3)
        if np.linalg.cond(top_jacobian(params, top_p, top_q, base_p, base_q), 1) < 100:
            break
    if far_reference:  # about 1 m off: |f_i| beyond f_max, the saturation branch
        direction = rng.normal(size=3)
        offset = rng.uniform(0.8, 1.2) * direction / np.linalg.norm(direction)
    else:
        offset = rng.uniform(-0.02, 0.02, 3)
    return ControllerInputs(
        top_p=top_p,
        top_q=top_q * (1 + rng.uniform(-5e-4, 5e-4)),
        top_v=rng.uniform(-0.1, 0.1, 3),
        top_omega=rng.uniform(-0.5, 0.5, 3),
        base_p=base_p,
        base_q=base_q * (1 + rng.uniform(-5e-4, 5e-4)),
        base_v=rng.uniform(-0.2, 0.2, 3),
        base_omega=rng.uniform(-0.5, 0.5, 3),
        ref_p=home + offset,
    )


def _worst(fmu_out: np.ndarray, ref: ControllerOutputs) -> float:
    expected = np.concatenate([ref.f, ref.u_F, ref.u_tau])
    return float(np.max(np.abs(fmu_out - expected) / (np.abs(expected) + 1.0)))


@pytest.mark.parametrize(("divisor", "multiple", "points"), [(1, 1, 4), (2, 1, 6), (1, 5, 2)], ids=["H=T", "H=T/2", "H=5T"])
def test_fmu_agrees_with_reference(built_fmu, random_rotation, divisor, multiple, points):
    """1000 random sequences per step size; every output at every communication point within 1e-9 (|value| + 1)."""
    params, K = built_fmu.params, built_fmu.K
    rng = np.random.default_rng(20240 + 10 * divisor + multiple)
    fmu = ControllerFmu(built_fmu, f"agree-{divisor}-{multiple}")
    reference = ReferenceController(params, K)
    T = params.controller.sample_period
    H = multiple * T / divisor
    worst, saturated = 0.0, 0
    for n in range(SEQUENCES):
        fmu.slave.reset()
        fmu.start()
        reference.reset()
        held = None
        for k in range(points):
            inputs = _random_inputs(rng, params, far_reference=n % 10 == 0, rotation=random_rotation)
            fmu.set(inputs.groups())
            at_sample = k % divisor == 0
            if at_sample:
                held = reference.sample(inputs)
                saturated += held.saturated
            worst = max(worst, _worst(fmu.all_outputs(), held))
            fmu.step(k * H, H)
            if k % divisor == divisor - 1:  # the reference period ends with this step
                reference.advance()
                for _ in range(multiple - 1):  # H = N T: more samples on the held inputs
                    reference.sample(inputs)
                    reference.advance()
    fmu.free()
    assert worst <= TOLERANCE, f"largest relative difference {worst:.3g}"
    assert saturated > 0  # the anti-windup branch was exercised too
