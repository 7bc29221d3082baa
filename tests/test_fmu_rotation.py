"""The rotation law beyond eq. (22) and the damping feed-forward (fmu/CONTROLLER.md steps 5, 7b, 10, 11), FMU and reference.

Physics and math: the base twist from consecutive poses is that of a base moving at a constant twist, the feed-forward
term is ``c J_B [v_B; w_B]`` with J_B the base columns of :func:`model.kinematics.jacobian`, the rotation resonators
follow the closed-form solution of ``x'' = -w^2 x + e``; and every impossible parameter is refused naming itself.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from controller_fmu import ControllerFmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Error

from fmu.configuration_values import configuration_start_values
from fmu.design.gains import rotation_gains
from fmu.design.rotation import RotationGains
from fmu.hold_pose import hold_pose
from fmu.reference import ControllerInputError, ReferenceController
from fmu.reference_checks import validated_inputs
from model import kinematics as kin
from model.parameters import StewartParameters
from model.signals import ControllerInputs, home_inputs


@pytest.fixture(scope="module")
def params() -> StewartParameters:
    return StewartParameters()


def _exp_quat(phi: np.ndarray) -> np.ndarray:
    angle = float(np.linalg.norm(phi))
    if angle == 0.0:
        return np.array([1.0, 0.0, 0.0, 0.0])
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * phi / angle])


def _constant_twist_inputs(params, k: int, v_B: np.ndarray, w_B: np.ndarray) -> ControllerInputs:
    """Sample k of a base moving at the constant world twist (v_B, w_B) from a tilted start; the top offset from home on it."""
    T = params.controller.sample_period
    t = k * T
    q0 = kin.rot_to_quat(kin.euler_to_rot([0.03, -0.02, 0.05]))
    q_B = kin.quat_multiply(_exp_quat(w_B * t), q0)  # R_B(t) = exp(S(w_B) t) R_B(0): world angular velocity w_B
    p_B = np.array([0.002, -0.001, 0.003]) + v_B * t
    R_B = kin.quat_to_rot(q_B)
    top_q = kin.quat_multiply(q_B, kin.rot_to_quat(kin.euler_to_rot([0.01, 0.02, -0.01])))
    return ControllerInputs(
        top_p=p_B + R_B @ (np.asarray(params.home_position) + np.array([0.004, -0.002, 0.001])),
        top_q=top_q,
        top_v=np.array([0.01, 0.0, -0.02]),
        top_omega=np.array([0.05, -0.02, 0.01]),
        base_p=p_B,
        base_q=q_B,
        base_v=v_B.copy(),
        base_omega=R_B.T @ w_B,  # body frame
        base_a=np.zeros(3),  # a constant twist
        base_omega_dot=np.zeros(3),
        ref_p=np.asarray(params.home_position) + p_B,
    )


V_B, W_B = np.array([0.05, -0.03, 0.02]), np.array([0.2, -0.4, 0.3])


def test_twist_from_consecutive_poses_is_the_constant_twist(params):
    """Source 1: the pose difference over T recovers (v_B, w_B) of a base at a constant twist (none at the first sample)."""
    ctrl = ReferenceController(params, ff_damping=2.0, base_twist_source=1)
    first = ctrl.base_twist(validated_inputs(_constant_twist_inputs(params, 0, V_B, W_B)))
    assert not np.any(first[0]) and not np.any(first[1])
    for k in range(6):
        inputs = _constant_twist_inputs(params, k, V_B, W_B)
        v, w = ctrl.base_twist(validated_inputs(inputs))
        if k > 0:
            np.testing.assert_allclose(v, V_B, rtol=1e-9, atol=1e-12)
            np.testing.assert_allclose(w, W_B, rtol=1e-9, atol=1e-12)
        ctrl.sample(inputs)
        ctrl.advance()


@pytest.mark.parametrize("source", [1, 2])
def test_feed_forward_term_is_c_times_the_base_jacobian_twist(built_fmu, source):
    """ff.damping = c: f(with) - f(without) = c J_B [v_B; w_B] (model.kinematics.jacobian's base columns at step 6's hold pose),
    on the FMU and the reference, for both twist sources; source 1 adds nothing at the first sample after initialisation."""
    params = built_fmu.params
    c = 3.0
    # The damping term alone: the legs' weight and inertia feed-forwards off (their velocity-product terms follow the twist
    # too), and the resonators at sigma_r (the deck-frequency estimator, driven by the same twist, would re-tune them in one
    # controller and not the other), the estimates' adaptation off (it corrects the damping estimate in one and not the other).
    others_off = {"ff.cylinder_mass": 0.0, "ff.piston_mass": 0.0, "ff.leg_inertia": False, "freq.track": False, "adapt.enabled": False}
    values = {**configuration_start_values(params), **others_off}
    with_ff = ControllerFmu(built_fmu, f"ff-{source}").start(parameters={**values, "ff.damping": c, "base_twist_source": source})
    without = ControllerFmu(built_fmu, f"noff-{source}").start(parameters={**values, "ff.damping": 0.0, "base_twist_source": 0})
    fixed = params.controller.frequency.model_copy(update={"track": False})
    no_adaptation = params.controller.adaptation.model_copy(update={"enabled": False})
    ref_off = {"ff_cylinder_mass": 0.0, "ff_piston_mass": 0.0, "ff_leg_inertia": False, "frequency": fixed, "adaptation": no_adaptation}
    ref_with = ReferenceController(params, ff_damping=c, base_twist_source=source, **ref_off)
    ref_without = ReferenceController(params, ff_damping=0.0, base_twist_source=0, **ref_off)
    T = params.controller.sample_period
    for k in range(5):
        inputs = _constant_twist_inputs(params, k, V_B, W_B)
        lead = params.controller.active.jacobian_lead
        pose = hold_pose(lead, T, inputs.top_p, inputs.top_q, inputs.top_v, inputs.top_omega)
        deck = hold_pose(lead, T, inputs.base_p, inputs.base_q, inputs.base_v, inputs.base_omega)  # base.v constant: step 7a's too
        J_B = kin.jacobian(params, *pose, *deck)[:, 6:]  # at step 6's poses, as steps 7-7d
        expected = c * J_B @ np.concatenate([V_B, W_B]) if (source == 2 or k > 0) else np.zeros(6)
        assert np.max(np.abs(expected)) > 0.05 or (k == 0 and source == 1)
        for fmu in (with_ff, without):
            fmu.set(inputs.groups())
        a, b = ref_with.sample(inputs), ref_without.sample(inputs)
        assert not a.saturated and not b.saturated
        np.testing.assert_allclose(with_ff.get("f") - without.get("f"), expected, rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(a.f - b.f, expected, rtol=1e-8, atol=1e-10)
        np.testing.assert_array_equal(with_ff.get("u_F"), without.get("u_F"))  # the feed-forward acts on the legs only
        for fmu in (with_ff, without):
            fmu.step(k * T, T)
        ref_with.advance()
        ref_without.advance()
    with_ff.free()
    without.free()


def test_feed_forward_follows_the_plants_base_twist(params):
    """The rigid plant reports the deck's twist (base_v world, base_omega body) of its base motion; source 2 uses it."""
    from model.base_motion import PaperWaves
    from model.rigid import RigidPlant

    plant = RigidPlant(params, base_motion=PaperWaves())
    plant.step(np.zeros(6), 0.37)
    y = plant.outputs()
    base = PaperWaves()(y.t)
    np.testing.assert_allclose(y.base_v, base.v, rtol=1e-14)
    np.testing.assert_allclose(kin.quat_to_rot(y.base_q) @ y.base_omega, base.omega, rtol=1e-12, atol=1e-15)
    assert np.linalg.norm(base.v) > 0 and np.linalg.norm(base.omega) > 0
    inputs = ControllerInputs.from_plant(y, np.asarray(params.home_position))
    np.testing.assert_array_equal(inputs.base_v, y.base_v)
    np.testing.assert_array_equal(inputs.base_omega, y.base_omega)


# ---- resonators ------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("column", range(1, 9))
def test_rotation_resonators_are_the_exact_solution(built_fmu, params, column):
    """Axis x driven by a constant rotation error e for N samples: the resonator state selected by rot.K[1, column] (x or x'
    of ratio h) equals the closed form of x'' = -w^2 x + e from rest, x = e (1 - cos w t) / w^2, x' = e sin(w t) / w."""
    h, derivative = (column - 1) // 2, (column - 1) % 2 == 1
    values = configuration_start_values(params)
    values.update({f"rot.K[{i},{j}]": 0.0 for i in range(1, 4) for j in range(1, 9)})
    values.update({"k1[1]": 0.0, "k2[1]": 0.0, f"rot.K[1,{column}]": 1.0})
    values["rot.schedule_nodes"] = 0  # rot.K itself (the schedule over the tracked frequency would replace it)
    fmu = ControllerFmu(built_fmu, f"res-{column}").start(parameters=values)
    ctrl = ReferenceController(params)
    inputs = home_inputs(params).groups()
    angle = 0.02
    inputs["top.q"] = np.array([math.cos(angle / 2), math.sin(angle / 2), 0.0, 0.0])
    fmu.set(inputs)
    e = -math.sin(angle / 2)  # e_rot_x = -sgn(eta) eps_x
    w = values[f"rot.ratio[{h + 1}]"] * params.sigma_r
    T = params.controller.sample_period
    x_inputs = ControllerInputs.from_groups(inputs)
    for n in range(400):
        t = n * T
        exact = e * math.sin(w * t) / w if derivative else e * (1.0 - math.cos(w * t)) / w**2
        assert fmu.get("u_tau")[0] == pytest.approx(exact, rel=1e-9, abs=1e-15)
        assert ctrl.rot_state[0, column - 1] == pytest.approx(exact, rel=1e-9, abs=1e-15)
        ctrl.sample(x_inputs)
        ctrl.advance()
        fmu.step(t, T)
    assert abs(exact) > 1e-4 * abs(e) / max(w, w**2)  # the state did move
    fmu.free()


def test_internal_model_off_keeps_the_rotation_states_at_zero(params):
    """rot.internal_model off: the resonator states stay zero whatever the error, and add nothing."""
    ctrl = ReferenceController(params, internal_model=False)
    inputs = home_inputs(params)
    q = np.array([math.cos(0.05), math.sin(0.05), 0.0, 0.0])
    x = inputs.replace(top_q=q)
    for _ in range(20):
        out = ctrl.sample(x)
        ctrl.advance()
    assert not np.any(ctrl.rot_state)
    g = rotation_gains(params)
    np.testing.assert_allclose(out.u_tau, -g.k1 * q[1:], rtol=1e-15)


# ---- bad parameters --------------------------------------------------------------------------------------------------------
def _refused(call, fmu: ControllerFmu) -> str:
    with pytest.raises(FMICallException) as info:
        call()
    assert info.value.status == fmi2Error
    return fmu.log.messages("logStatusError")[-1]


@pytest.mark.parametrize(("value", "rule"), [(3, "<= 2"), (-1, ">= 0")])
def test_base_twist_source_outside_0_to_2_is_refused(built_fmu, value, rule):
    fmu = ControllerFmu(built_fmu, "source")
    message = _refused(lambda: fmu.slave.setInteger([fmu.vr["base_twist_source"]], [value]), fmu)
    assert message == f"fmi2SetInteger: base_twist_source = {value} must be {rule}"
    fmu.free()


def test_resonator_at_nyquist_is_refused_when_set(built_fmu):
    """Resonators at fixed frequencies (freq.track off): rot.ratio[h] sigma_r >= pi / T is refused with fmi2Error at
    fmi2SetReal, naming the ratio, its value and pi / T; just below is accepted."""
    p = built_fmu.params
    limit = math.pi / p.controller.sample_period / p.sigma_r
    fixed = {"freq.track": False}
    ok = ControllerFmu(built_fmu, "below").start(parameters={**fixed, "rot.ratio[3]": 0.999 * limit})
    ok.free()
    fmu = ControllerFmu(built_fmu, "nyquist")
    fmu.set_parameters(fixed)
    message = _refused(lambda: fmu.set({"rot.ratio[3]": limit * 1.0000001}), fmu)
    assert message.startswith(f"fmi2SetReal: rot.ratio[3] = {limit * 1.0000001:.16g}: rot.ratio[3] * sigma_r = ")
    assert "at or above the Nyquist frequency pi / T" in message
    fmu.free()


def test_tracked_resonator_at_nyquist_is_refused_naming_the_ratio_and_the_range(built_fmu, params):
    """Resonators following the deck (freq.track, the default): they reach rot.ratio[h] freq.max_ratio sigma_r, so that must
    stay below pi / T; just below is accepted, just above refused naming the ratio and freq.max_ratio, in the reference's
    words; freq.track switched on over such a ratio is refused too."""
    limit = math.pi / params.controller.sample_period / params.sigma_r / params.controller.frequency.max_ratio
    ok = ControllerFmu(built_fmu, "tracked-below").start(parameters={"rot.ratio[4]": 0.999 * limit})
    ok.free()
    fmu = ControllerFmu(built_fmu, "tracked-nyquist")
    message = _refused(lambda: fmu.set({"rot.ratio[4]": limit * 1.0000001}), fmu)
    assert message.startswith(f"fmi2SetReal: rot.ratio[4] = {limit * 1.0000001:.16g} with freq.max_ratio = ")
    with pytest.raises(ControllerInputError) as info:
        ReferenceController(params, rotation=_gains(ratios=(0.2, 0.5, 1.0, limit * 1.0000001)))
    assert message == "fmi2SetReal: " + str(info.value)
    fmu.free()
    fmu = ControllerFmu(built_fmu, "tracked-switch")
    fmu.set_parameters({"freq.track": False})
    fmu.set({"rot.ratio[4]": 0.999 * limit * params.controller.frequency.max_ratio})
    with pytest.raises(FMICallException):
        fmu.slave.setBoolean([fmu.vr["freq.track"]], [True])
    assert fmu.log.messages("logStatusError")[-1].startswith("fmi2SetBoolean: rot.ratio[4] = ")
    fmu.free()


@pytest.mark.parametrize("first", ["sigma_r", "freq.max_ratio"])
def test_tracked_range_pushing_the_translation_resonator_past_nyquist_is_refused(built_fmu, params, first):
    """With tracking, 2 freq.max_ratio sigma_r <= pi / T: sigma_r = 60 rad/s and freq.max_ratio = 3, each allowed alone, are
    refused together, whichever is set last, naming freq.max_ratio in the reference's words."""
    values = {"sigma_r": 60.0, "freq.max_ratio": 3.0}
    last = "freq.max_ratio" if first == "sigma_r" else "sigma_r"
    fmu = ControllerFmu(built_fmu, f"range-{first}")
    fmu.set({"rot.ratio[4]": 1.0, first: values[first]})  # every ratio * 3 * 60 rad/s below pi / T
    message = _refused(lambda: fmu.set({last: values[last]}), fmu)
    assert message.startswith("fmi2SetReal: freq.max_ratio = 3: freq.max_ratio * sigma_r = 180 rad/s must be <= 0.5 pi / T")
    fmu.free()
    tracking = params.controller.frequency.model_copy(update={"max_ratio": 3.0})
    with pytest.raises(ControllerInputError) as info:
        ReferenceController(
            params.with_updates({"controller": {"sigma_r": 60.0}}), rotation=_gains(ratios=(0.2, 0.5, 1.0, 1.0)), frequency=tracking
        )
    assert message == "fmi2SetReal: " + str(info.value)


@pytest.mark.parametrize(("name", "value"), [("T", 0.6), ("sigma_r", 70.0)])
def test_sample_period_or_sigma_r_pushing_a_resonator_past_nyquist_is_refused(built_fmu, name, value):
    """Changing T or sigma_r re-checks every ratio: the message names the resonator now at or above pi / T
    (rot.ratio[4] = 5 first, so that the resonator passes Nyquist while sigma_r <= 0.5 pi / T still holds); the fixed-frequency
    rule is checked, and named, before the tracked range's."""
    fmu = ControllerFmu(built_fmu, f"nyq-{name}")
    fmu.set({"rot.ratio[4]": 5.0})
    message = _refused(lambda: fmu.set({name: value}), fmu)
    assert message.startswith("fmi2SetReal: rot.ratio[4] = 5: rot.ratio[4] * sigma_r = ") and "Nyquist" in message
    fmu.free()


def test_nyquist_is_checked_again_at_the_end_of_initialisation(built_fmu, tmp_path):
    """Start values past Nyquist (an FMU built with T = 1 s, sigma_r = 2 rad/s: the resonator at 2 sigma_r is above pi / T)
    are refused at fmi2ExitInitializationMode, naming sigma_r; the reference refuses them with the same words."""
    from controller_fmu import BuiltFmu

    from fmu.build import build_fmu

    params = built_fmu.params.with_updates({"controller": {"sample_period": 1.0, "sigma_r": 2.0, "K": built_fmu.K.tolist()}})
    path = build_fmu(params, tmp_path / "slow.fmu", K=built_fmu.K)
    import zipfile

    with zipfile.ZipFile(path) as zf:
        zf.extractall(tmp_path / "x")
    fmu = ControllerFmu(BuiltFmu(path, tmp_path / "x", params, built_fmu.K), "slow")
    fmu.slave.setupExperiment(startTime=0.0)
    fmu.slave.enterInitializationMode()
    message = _refused(fmu.slave.exitInitializationMode, fmu)
    assert message.startswith("fmi2ExitInitializationMode: sigma_r = 2 rad/s must be <= 0.5 pi / T = 1.570796326794897 rad/s")
    fmu.free()
    with pytest.raises(ControllerInputError) as info:
        ReferenceController(params)
    assert message == "fmi2ExitInitializationMode: " + str(info.value)


def _gains(k1=(1.0, 1.0, 1.0), k2=(0.1, 0.1, 0.1), ratios=(0.2, 0.5, 1.0, 2.0)) -> RotationGains:
    return RotationGains(np.asarray(k1, float), np.asarray(k2, float), np.zeros((3, 2 * len(ratios))), tuple(ratios))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"rotation": _gains(ratios=(0.2, 0.0, 1.0, 2.0))}, "rot.ratio[2] = 0 must be >= 0.001"),
        ({"rotation": _gains(ratios=(0.2, 0.5, -1.0, 2.0))}, "rot.ratio[3] = -1 must be >= 0.001"),
        ({"rotation": _gains(ratios=(0.2, 0.5, 1.0, math.inf))}, "rot.ratio[4] = inf is not finite"),
        ({"rotation": _gains(ratios=(0.2, 0.5, 1.0, 300.0))}, "rot.ratio[4] = 300: rot.ratio[4] * sigma_r = "),
        ({"rotation": _gains(k1=(1.0, -1.0, 1.0))}, "k1[2] = -1 must be >= 0"),
        ({"rotation": _gains(k2=(1.0, 1.0, math.nan))}, "k2[3] = nan is not finite"),
        ({"ff_damping": -0.5}, "ff.damping = -0.5 must be >= 0"),
        ({"ff_damping": math.inf}, "ff.damping = inf is not finite"),
        ({"base_twist_source": 3}, "base_twist_source = 3 must be 0, 1 or 2"),
        ({"base_twist_source": "sideways"}, "base_twist_source = 'sideways' must be 0, 1 or 2"),
    ],
)
def test_reference_refuses_bad_parameters_naming_them(params, kwargs, message):
    with pytest.raises(ControllerInputError) as info:
        ReferenceController(params, **kwargs)
    assert str(info.value).startswith(message)


def test_fmu_and_reference_word_the_same_refusal(built_fmu, params):
    """A ratio at or above Nyquist: the FMU's message (after the function name) is the reference's."""
    fmu = ControllerFmu(built_fmu, "wording")
    message = _refused(lambda: fmu.set({"rot.ratio[4]": 300.0}), fmu)
    with pytest.raises(ControllerInputError) as info:
        ReferenceController(params, rotation=_gains(ratios=(0.2, 0.5, 1.0, 300.0)))
    assert message == "fmi2SetReal: " + str(info.value)
    fmu.free()
