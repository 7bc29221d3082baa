"""The C FMU and the Python reference (fmu/reference.py) agree to round-off on random input sequences.

Both are driven with the same timing: at a sample instant the FMU's outputs must equal
``ReferenceController.sample``; between samples (H = T/2) they must equal the held sample;
a step H = 5T is five reference samples on the held inputs.
"""

from __future__ import annotations

import zlib

import numpy as np
import pytest
from controller_fmu import ControllerFmu

from fmu.reference import ControllerOutputs, ReferenceController
from fmu.workspace import GovernorParameters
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
        base_a=rng.uniform(-2.0, 2.0, 3),
        base_omega_dot=rng.uniform(-3.0, 3.0, 3),
        ref_p=home + offset,
    )


GOVERNED_TOLERANCE = 1e-7
"""Relative, at samples where the workspace governor moves the reference (a riding fraction above 0): the reference's twist
there is a difference quotient over 1 ms of two least-squares fits (LAPACK in the reference, hand-written in C), so the
fits' round-off reaches the forces multiplied by 1e3 and the velocity gains."""


def _worst(fmu_out: np.ndarray, ref: ControllerOutputs) -> float:
    """The largest relative difference, in units of the tolerance that applies (TOLERANCE, or GOVERNED_TOLERANCE where
    governed) times TOLERANCE."""
    expected = ref.vector()
    governed = bool(np.any(ref.ride > 0.0))
    scale = TOLERANCE / GOVERNED_TOLERANCE if governed else 1.0
    return scale * float(np.max(np.abs(fmu_out - expected) / (np.abs(expected) + 1.0)))


# The control law's random coverage is H = T's 1000 sequences; the other step sizes check the time grid (held outputs
# between samples, several samples in one step), which a few hundred sequences exercise as well.
@pytest.mark.parametrize(
    ("divisor", "multiple", "points", "sequences"), [(1, 1, 4, SEQUENCES), (2, 1, 6, 300), (1, 5, 2, 200)], ids=["H=T", "H=T/2", "H=5T"]
)
def test_fmu_agrees_with_reference(built_fmu, random_rotation, divisor, multiple, points, sequences):
    """Random sequences per step size; every output at every communication point within 1e-9 (|value| + 1)."""
    params, K = built_fmu.params, built_fmu.K
    rng = np.random.default_rng(20240 + 10 * divisor + multiple)
    fmu = ControllerFmu(built_fmu, f"agree-{divisor}-{multiple}")
    reference = ReferenceController(params, K)
    T = params.controller.sample_period
    H = multiple * T / divisor
    worst, saturated = 0.0, 0
    for n in range(sequences):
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


def _configuration(params, name: str) -> tuple[dict, dict]:
    """(FMU parameter values, ReferenceController keyword arguments) of a named case: a configuration, maybe with the damping
    feed-forward on (``+ff-poses``, ``+ff-inputs``) and the legs' gravity feed-forward (``+legs``: leg-mass estimates off the
    plant's by 1.2 and 0.8, with the legs' inertia, its estimates 1.1 times their thin rods'))."""
    from fmu.configuration_values import configuration_start_values
    from fmu.design.gains import rotation_gains
    from fmu.feedforward import leg_inertia_estimates

    name, legs, _ = name.partition("+legs")
    base, _, source = name.partition("+ff-")
    values = configuration_start_values(params, base)
    if source:
        values.update({"ff.damping": 2.5, "base_twist_source": {"poses": 1, "inputs": 2}[source]})
    if legs:
        masses = (1.2 * params.legs.cylinder_mass, 0.8 * params.legs.piston_mass)
        values.update({"ff.cylinder_mass": masses[0], "ff.piston_mass": masses[1], "ff.leg_inertia": True})
        values["ff.cylinder_inertia"], values["ff.piston_inertia"] = (1.1 * J for J in leg_inertia_estimates(params, *masses))
    kwargs = dict(
        rotation=rotation_gains(params, base),
        internal_model=values["rot.internal_model"],
        ff_damping=values["ff.damping"],
        base_twist_source=values["base_twist_source"],
        ff_cylinder_mass=values["ff.cylinder_mass"],
        ff_piston_mass=values["ff.piston_mass"],
        workspace=GovernorParameters.from_fmu(values),
        ff_leg_inertia=values["ff.leg_inertia"],
        ff_inertias=(values["ff.cylinder_inertia"], values["ff.piston_inertia"]),
        jacobian_lead=values["jacobian_lead"],
    )
    return values, kwargs


@pytest.mark.parametrize(
    "case", ["mechanism", "paper", "mechanism+ff-poses", "mechanism+ff-inputs", "paper+ff-poses", "mechanism+legs", "paper+ff-inputs+legs"]
)
def test_fmu_agrees_with_reference_in_every_configuration(built_fmu, random_rotation, case):
    """Configurations set as parameters on the one FMU (internal model on / off, feed-forwards under each twist source, legs'
    gravity):
    outputs within 1e-9 of the reference over random sequences crossing saturated samples; halfway through each sequence the
    FMU state is serialised, the run continued, restored and re-run (the rotation states and the previous base pose with it)."""
    import copy

    params, K = built_fmu.params, built_fmu.K
    values, kwargs = _configuration(params, case)
    rng = np.random.default_rng(zlib.crc32(case.encode()))
    fmu = ControllerFmu(built_fmu, f"agree-{case}")
    T = params.controller.sample_period
    worst, saturated, points, split = 0.0, 0, 6, 3
    for n in range(150):
        fmu.slave.reset()
        fmu.start(parameters=values)
        reference = ReferenceController(params, K, **kwargs)
        sequence = [_random_inputs(rng, params, far_reference=n % 10 == 0, rotation=random_rotation) for _ in range(points)]
        saved = blob = None
        for k, inputs in enumerate(sequence):
            if k == split:
                blob = fmu.serialized_state()
                saved = copy.deepcopy(reference)
            fmu.set(inputs.groups())
            out = reference.sample(inputs)
            saturated += out.saturated
            worst = max(worst, _worst(fmu.all_outputs(), out))
            fmu.step(k * T, T)
            reference.advance()
        fmu.restore_state(blob)
        for k, inputs in enumerate(sequence[split:], start=split):
            fmu.set(inputs.groups())
            out = saved.sample(inputs)
            worst = max(worst, _worst(fmu.all_outputs(), out))
            fmu.step(k * T, T)
            saved.advance()
    fmu.free()
    assert worst <= TOLERANCE, f"largest relative difference {worst:.3g}"
    assert saturated > 0


def test_paper_configuration_is_eq_22(built_fmu, random_rotation):
    """The paper configuration on the FMU: u_tau = -k1 sgn(eta) eps - k2 omega exactly as eq. (22) (no resonator term),
    whatever the rotation states would have been."""
    params = built_fmu.params
    values, _ = _configuration(params, "paper")
    k1, k2 = params.controller.configurations["paper"].rotation.k1, params.controller.configurations["paper"].rotation.k2
    fmu = ControllerFmu(built_fmu, "paper-eq22").start(parameters=values)
    rng = np.random.default_rng(22)
    T = params.controller.sample_period
    for k in range(50):
        inputs = _random_inputs(rng, params, far_reference=False, rotation=random_rotation)
        fmu.set(inputs.groups())
        q = inputs.top_q / np.linalg.norm(inputs.top_q)
        expected = -k1 * np.sign(q[0]) * q[1:] - k2 * inputs.top_omega
        np.testing.assert_allclose(fmu.get("u_tau"), expected, rtol=1e-14, atol=1e-15)
        fmu.step(k * T, T)
    fmu.free()
