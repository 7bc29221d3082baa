"""The legs' gravity feed-forward (fmu/CONTROLLER.md, step 7c; fmu/leg_gravity.py): physics, FMU and reference, bad values.

Physics: with the top held still, the multibody plant's holding forces (Pinocchio's generalized gravity through the closed
chain, :meth:`model.multibody.MultibodyPlant.holding_forces`) equal the rigid top's statics plus the legs' gravity wrench of
the formula, ``f = J_T^-T (-W_top - W_legs)``, at tilted bases and off-home poses; so the feed-forward with the true leg
masses adds exactly what the legs' weight takes from the top. The FMU and the reference add ``-J_T^-T W_legs`` to f and
nothing to u_F or u_tau; every impossible value is refused naming itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from controller_fmu import ControllerFmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Error

from fmu.configuration_values import configuration_start_values
from fmu.feedforward import leg_inertia_estimates
from fmu.leg_gravity import leg_com_distances, legs_gravity_wrench
from fmu.reference import ControllerInputError, ReferenceController
from model import kinematics as kin
from model.base_motion import BaseKinematics
from model.multibody import MultibodyPlant
from model.parameters import FeedForward, LegParameters, ParameterError, StewartParameters
from model.signals import ControllerInputs


@pytest.fixture(scope="module")
def params() -> StewartParameters:
    return StewartParameters()


@dataclass(frozen=True)
class _FixedBase:
    """A base at rest at a fixed pose (tilted, off the origin)."""

    p: tuple[float, float, float]
    q: tuple[float, float, float, float]

    def __call__(self, t: float) -> BaseKinematics:
        z = np.zeros(3)
        return BaseKinematics(np.array(self.p), np.array(self.q), z, z, z, z)

    def sample(self, times: np.ndarray) -> np.ndarray:
        rows = np.zeros((np.asarray(times).size, 19))
        rows[:, 0:3], rows[:, 3:7] = self.p, self.q
        return rows


def _exp_quat(phi: np.ndarray) -> np.ndarray:
    angle = float(np.linalg.norm(phi))
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * phi / angle])


def _pose(rng: np.random.Generator, params: StewartParameters) -> tuple[np.ndarray, ...]:
    """(p, q, p_B, q_B): a base tilted by up to 0.2 rad, the top up to 3 cm and 0.2 rad off home on it."""
    q_B = _exp_quat(rng.uniform(-0.2, 0.2, 3))
    p_B = rng.uniform(-0.01, 0.01, 3)
    p = p_B + kin.quat_to_rot(q_B) @ np.asarray(params.home_position) + rng.uniform(-0.03, 0.03, 3)
    q = kin.quat_multiply(q_B, _exp_quat(rng.uniform(-0.2, 0.2, 3)))
    return p, q, p_B, q_B


def _true_wrench(params: StewartParameters, p, q, p_B, q_B) -> np.ndarray:
    legs = params.legs
    return legs_gravity_wrench(params, p, q, p_B, q_B, legs.cylinder_mass, legs.piston_mass, *leg_com_distances(params))


def _holding_forces(params: StewartParameters, p, q, p_B, q_B) -> np.ndarray:
    plant = MultibodyPlant(params, _FixedBase(tuple(p_B), tuple(q_B)), backend="python")
    plant.set_top_state(p, q, np.zeros(3), np.zeros(3))
    return plant.holding_forces()


# ---- physics ---------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", range(4))
def test_plant_holding_forces_are_rigid_statics_plus_the_legs_wrench(params, seed):
    """Pinocchio's holding forces of the whole mechanism = J_T^-T (-W_top - W_legs): the formula's wrench is the one the legs'
    weight puts on the top (signs included), to 1e-9 of the forces; without W_legs the statics miss by far (not vacuous)."""
    p, q, p_B, q_B = _pose(np.random.default_rng(seed), params)
    f = _holding_forces(params, p, q, p_B, q_B)
    J = kin.top_jacobian(params, p, q, p_B, q_B)
    W_top = np.array([0.0, 0.0, -params.top.mass * params.gravity, 0.0, 0.0, 0.0])  # the top's CoM is its centre
    W_legs = _true_wrench(params, p, q, p_B, q_B)
    expected = np.linalg.solve(J.T, -(W_top + W_legs))
    assert np.max(np.abs(f - expected)) <= 1e-9 * np.max(np.abs(f))
    assert np.max(np.abs(f - np.linalg.solve(J.T, -W_top))) > 0.1 * np.max(np.abs(f))


def test_plant_leg_weight_share_is_what_the_feed_forward_adds(built_fmu, params):
    """holding_forces(leg masses) - holding_forces(leg masses x 1e-9) = the FMU's and the reference's f(with) - f(without)
    with the true masses as estimates: the feed-forward compensates exactly the legs' weight the plant's top carries."""
    p, q, p_B, q_B = _pose(np.random.default_rng(11), params)
    legs = params.legs
    light = params.with_updates({"legs": {"cylinder_mass": legs.cylinder_mass * 1e-9, "piston_mass": legs.piston_mass * 1e-9}})
    share = _holding_forces(params, p, q, p_B, q_B) - _holding_forces(light, p, q, p_B, q_B)
    masses = {"ff.cylinder_mass": legs.cylinder_mass, "ff.piston_mass": legs.piston_mass}
    values = configuration_start_values(params)
    with_ff = ControllerFmu(built_fmu, "legs-share").start(parameters={**values, **masses})
    without = ControllerFmu(built_fmu, "legs-share-off").start(parameters={**values, "ff.cylinder_mass": 0.0, "ff.piston_mass": 0.0})
    inputs = ControllerInputs(p, q, *[np.zeros(3)] * 2, p_B, q_B, *[np.zeros(3)] * 4, p)
    for fmu in (with_ff, without):
        fmu.set(inputs.groups())
    a = ReferenceController(params, ff_cylinder_mass=legs.cylinder_mass, ff_piston_mass=legs.piston_mass).sample(inputs)
    b = ReferenceController(params, ff_cylinder_mass=0.0, ff_piston_mass=0.0).sample(inputs)
    assert not a.saturated and not b.saturated
    tol = 1e-8 * np.max(np.abs(share))
    np.testing.assert_allclose(with_ff.get("f") - without.get("f"), share, rtol=0, atol=tol)
    np.testing.assert_allclose(a.f - b.f, share, rtol=0, atol=tol)
    np.testing.assert_array_equal(with_ff.get("u_F"), without.get("u_F"))  # the legs' feed-forward acts on the legs only
    np.testing.assert_array_equal(with_ff.get("u_tau"), without.get("u_tau"))
    assert np.max(np.abs(share)) > 1.0  # [N] the legs weigh on the top
    with_ff.free()
    without.free()


def test_wrench_limits(params):
    """Massless legs: no wrench. Legs with only a piston at the top anchor (e_p = 0, d_c = 0): the whole piston weight on
    the top, W = (6 m_p g, sum a_i x m_p g)."""
    p, q, p_B, q_B = _pose(np.random.default_rng(5), params)
    zeros = np.zeros(6)
    assert not np.any(legs_gravity_wrench(params, p, q, p_B, q_B, 0.0, 0.0, *leg_com_distances(params)))
    m_p = 0.3
    W = legs_gravity_wrench(params, p, q, p_B, q_B, 0.7, m_p, zeros, zeros)
    g = np.array([0.0, 0.0, -params.gravity])
    a_T = params.top_anchors @ kin.quat_to_rot(q).T
    np.testing.assert_allclose(W, np.concatenate([6 * m_p * g, kin.cross(a_T, np.tile(m_p * g, (6, 1))).sum(axis=0)]), atol=1e-13)


# ---- the FMU's parameters ----------------------------------------------------------------------------------------------------
def test_start_values_per_configuration(built_fmu, params):
    """Off in ``paper`` (and in a bare FeedForward()); in ``mechanism`` (the FMU's start values) the design-time estimates,
    the default LegParameters' masses with their thin-rod inertias; the CoM distances' start values are the plant's
    (leg_com_distances)."""
    assert FeedForward().cylinder_mass == 0.0 and FeedForward().piston_mass == 0.0 and not FeedForward().leg_inertia
    paper = configuration_start_values(params, "paper")
    assert paper["ff.cylinder_mass"] == 0.0 and paper["ff.piston_mass"] == 0.0 and not paper["ff.leg_inertia"]
    design = LegParameters()
    mechanism = configuration_start_values(params, "mechanism")
    assert (mechanism["ff.cylinder_mass"], mechanism["ff.piston_mass"]) == (design.cylinder_mass, design.piston_mass)
    assert mechanism["ff.damping"] == design.damping and mechanism["base_twist_source"] == 2 and mechanism["ff.leg_inertia"]
    inertias = leg_inertia_estimates(params, design.cylinder_mass, design.piston_mass)
    assert (mechanism["ff.cylinder_inertia"], mechanism["ff.piston_inertia"]) == inertias
    start = {v.name: float(v.start) for v in built_fmu.model_description.modelVariables if v.type == "Real" and v.causality == "parameter"}
    d_c, e_p = leg_com_distances(params)
    for i in range(6):
        assert start[f"ff.cylinder_com_from_base[{i + 1}]"] == d_c[i]
        assert start[f"ff.piston_com_from_top[{i + 1}]"] == e_p[i]
    assert (start["ff.cylinder_mass"], start["ff.piston_mass"]) == (design.cylinder_mass, design.piston_mass)


def test_com_distance_parameters_are_used(built_fmu, params):
    """Per-leg CoM distances set on the FMU give the reference's forces with the same distances (and differ from the defaults)."""
    rng = np.random.default_rng(7)
    d_c, e_p = rng.uniform(0.01, 0.1, 6), rng.uniform(0.0, 0.1, 6)
    values = {**configuration_start_values(params), "ff.cylinder_mass": 0.4, "ff.piston_mass": 0.25}
    values.update({f"ff.cylinder_com_from_base[{i + 1}]": float(d_c[i]) for i in range(6)})
    values.update({f"ff.piston_com_from_top[{i + 1}]": float(e_p[i]) for i in range(6)})
    fmu = ControllerFmu(built_fmu, "legs-com").start(parameters=values)
    kwargs = dict(ff_cylinder_mass=0.4, ff_piston_mass=0.25)
    ref = ReferenceController(params, ff_cylinder_com_from_base=d_c, ff_piston_com_from_top=e_p, **kwargs)
    default = ReferenceController(params, **kwargs)
    p, q, p_B, q_B = _pose(rng, params)
    inputs = ControllerInputs(p, q, *[np.zeros(3)] * 2, p_B, q_B, *[np.zeros(3)] * 4, p)
    fmu.set(inputs.groups())
    out, other = ref.sample(inputs), default.sample(inputs)
    np.testing.assert_allclose(fmu.get("f"), out.f, rtol=1e-12, atol=1e-12)
    assert np.max(np.abs(out.f - other.f)) > 0.05
    fmu.free()


BAD = [
    ("ff.cylinder_mass", -0.1, "must be >= 0"),
    ("ff.piston_mass", -1e-3, "must be >= 0"),
    ("ff.piston_mass", 2e6, "must be <= 1000000"),
    ("ff.cylinder_com_from_base[3]", -0.05, "must be >= 0"),
    ("ff.piston_com_from_top[6]", 101.0, "must be <= 100"),
    ("ff.cylinder_mass", math.nan, "is not finite"),
    ("ff.piston_mass", math.inf, "is not finite"),
    ("ff.piston_com_from_top[2]", -math.inf, "is not finite"),
]


@pytest.mark.parametrize(("name", "value", "rule"), BAD)
def test_fmu_refuses_bad_leg_feed_forward_parameters(built_fmu, name, value, rule):
    fmu = ControllerFmu(built_fmu, "legs-bad")
    with pytest.raises(FMICallException) as info:
        fmu.set({name: value})
    assert info.value.status == fmi2Error
    assert fmu.log.messages("logStatusError")[-1] == f"fmi2SetReal: {name} = {value:.16g} {rule}"
    fmu.free()


@pytest.mark.parametrize(("name", "value", "rule"), BAD)
def test_reference_refuses_bad_leg_feed_forward_parameters_in_the_fmus_words(params, name, value, rule):
    group, _, index = name.partition("[")
    argument: float | np.ndarray = value
    if index:  # a per-leg group: that leg's value in the default six
        argument = np.array(leg_com_distances(params)[0 if "cylinder" in group else 1])
        argument[int(index[:-1]) - 1] = value
    with pytest.raises(ControllerInputError) as info:
        ReferenceController(params, **{"ff_" + group.removeprefix("ff."): argument})
    assert str(info.value) == f"{name} = {value:.16g} {rule}"


@pytest.mark.parametrize(("field", "value"), [("cylinder_mass", -0.2), ("piston_mass", math.nan), ("piston_mass", math.inf)])
def test_parameter_object_refuses_bad_leg_mass_estimates(params, field, value):
    with pytest.raises(ParameterError) as info:
        params.with_updates({"controller": {"configurations": {"mechanism": {"feed_forward": {field: value}}}}})
    assert f"feed_forward.{field}" in str(info.value)


# ---- the main job ------------------------------------------------------------------------------------------------------------
def test_main_job_is_not_worse_with_the_legs_feed_forward(tmp_path, params):
    """The main job (170 s, multibody plant, +6.5 kg) as shipped (the legs' feed-forwards on, design estimates = the plant's
    leg masses) against the same run with the leg masses' estimates 0 (weight and inertia off):
    rotation and translation attenuation and the error RMS no worse (the translation's better), and the run as clean (no
    end stop, never saturated)."""
    from pathlib import Path

    from cosim.execution.runner import run_scenario_file

    text = (Path(__file__).resolve().parents[1] / "cosim" / "scenarios" / "paper_controlled_multibody.yaml").read_text()
    assert "plots: true" in text
    text = text.replace("plots: true", "plots: false")
    lines = text.splitlines(keepends=True)
    (at,) = [i for i, line in enumerate(lines) if line.startswith("  configuration: mechanism")]
    lines.insert(at + 1, "  parameters: {ff.cylinder_mass: 0.0, ff.piston_mass: 0.0}\n")
    metrics = {}
    for name, scenario in (("on", text), ("off", "".join(lines))):
        path = tmp_path / f"{name}.yaml"
        path.write_text(scenario)
        (outcome,) = run_scenario_file(path, tmp_path / name, animation=False, progress=False)
        assert outcome.result.completed, outcome.result.stop_reason
        metrics[name] = outcome.metrics
    off, on = metrics["off"], metrics["on"]
    assert on["rotation_attenuation"] >= off["rotation_attenuation"]
    assert on["translation_attenuation"] > off["translation_attenuation"]  # strictly: the estimates reached the FMU
    assert on["translation_error"]["rms_m"] <= off["translation_error"]["rms_m"]
    assert on["rotation"]["rms_rad"] <= off["rotation"]["rms_rad"]
    assert on["end_stop_hits"] == 0 and on["leg_force"]["peak_whole_run_N"] < 200.0
