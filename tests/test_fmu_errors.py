"""Bad input never crashes the host: each case returns the FMI status the standard asks for and logs what was wrong."""

from __future__ import annotations

import numpy as np
import pytest
from controller_fmu import ControllerFmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Error, fmi2OK, fmi2Warning


@pytest.fixture
def fmu(built_fmu):
    instance = ControllerFmu(built_fmu, "errors").start()
    yield instance
    instance.free()


def _error(call, fmu: ControllerFmu) -> str:
    """Run call, expect fmi2Error, return the last error message."""
    with pytest.raises(FMICallException) as info:
        call()
    assert info.value.status == fmi2Error
    return fmu.log.messages("logStatusError")[-1]


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("name", ["top.p[2]", "top.q[1]", "top.omega[3]", "base.q[4]", "ref.p[1]"])
def test_non_finite_input_is_an_error_naming_it(fmu, name, value):
    """fmi2SetReal with NaN or +-inf: fmi2Error, the message names the variable and the value."""
    message = _error(lambda: fmu.set({name: value}), fmu)
    assert f"{name} = {value}" in message and "not finite" in message


def test_error_state_refuses_stepping_until_reset(fmu, home_inputs):
    """After an error the instance is in the error state (FMI rules); fmi2Reset makes it usable again."""
    _error(lambda: fmu.set({"top.p[1]": np.nan}), fmu)
    assert "must not be called in state error" in _error(lambda: fmu.step(0.0, fmu.T), fmu)
    fmu.slave.reset()
    fmu.start()
    fmu.set(home_inputs)
    assert np.all(np.isfinite(fmu.all_outputs()))


@pytest.mark.parametrize("which", ["top.q", "base.q"])
def test_quaternion_far_from_unit_norm_is_an_error(fmu, which):
    """| |q| - 1 | > 1e-3: fmi2Error when the outputs are computed, naming the quaternion and its norm."""
    fmu.set({which: [1.002, 0.0, 0.0, 0.0]})
    message = _error(fmu.all_outputs, fmu)
    assert message.startswith(f"{which} = [1.002, 0, 0, 0]") and "has norm 1.002" in message


def test_quaternion_near_unit_norm_is_renormalised(built_fmu, home_inputs):
    """Within 1e-3 of unit norm the quaternion is renormalised: the outputs equal those of the unit quaternion."""
    exact, scaled = ControllerFmu(built_fmu, "exact").start(), ControllerFmu(built_fmu, "scaled").start()
    q = np.array([np.cos(0.1), np.sin(0.1) * 0.6, 0.0, np.sin(0.1) * 0.8])
    for fmu, factor in ((exact, 1.0), (scaled, 1.0 + 9e-4)):
        inputs = dict(home_inputs)
        inputs["top.q"], inputs["base.q"], inputs["top.omega"] = factor * q, factor * q[[0, 2, 1, 3]], [0.1, 0.2, 0.3]
        fmu.set(inputs)
    np.testing.assert_allclose(scaled.all_outputs(), exact.all_outputs(), rtol=1e-13, atol=1e-12)
    exact.free()
    scaled.free()


def test_singular_jacobian_is_an_error(fmu, built_fmu):
    """Top platform in the base plane: every leg is horizontal, J_T has no z column; fmi2Error names J_T and the pose."""
    fmu.set({"top.p": [0.0, 0.0, 0.0], "ref.p": [0.0, 0.0, 0.0]})
    message = _error(fmu.all_outputs, fmu)
    assert message.startswith("the top Jacobian J_T is singular at t = 0: top.p = [0, 0, 0], top.q = [1, 0, 0, 0]")


def test_ill_conditioned_jacobian_is_an_error(built_fmu):
    """cond_1(J_T D) (J_T made dimensionless) above cond_max: fmi2Error with the condition number and the limit (home, cond_max = 2)."""
    from model.kinematics import top_jacobian
    from model.scale import jacobian_condition

    p = built_fmu.params
    cond = jacobian_condition(top_jacobian(p, p.home_position, [1, 0, 0, 0], [0, 0, 0], [1, 0, 0, 0]), p, 1)
    fmu = ControllerFmu(built_fmu, "cond").start(parameters={"cond_max": 2.0})
    message = _error(fmu.all_outputs, fmu)
    got = float(message.split("cond_1(J_T D) = ")[1].split()[0])
    assert got == pytest.approx(cond, rel=1e-5) and "> cond_max = 2" in message
    fmu.free()
    relaxed = ControllerFmu(built_fmu, "relaxed").start(parameters={"cond_max": cond * 1.001})
    assert np.all(np.isfinite(relaxed.all_outputs()))
    relaxed.free()


@pytest.mark.parametrize(
    ("name", "value", "rule"),
    [
        ("T", 0.0, ">= 1e-05"),
        ("T", -0.01, ">= 1e-05"),
        ("T", 1.5, "<= 1"),
        ("f_max", 0.0, ">= 0.001"),
        ("m_design", 1e308, "<= 1000000"),
        ("cond_max", 0.5, ">= 1"),
        ("k1[1]", -1.0, ">= 0"),
        ("k2[3]", -0.5, ">= 0"),
        ("ff.damping", -1.0, ">= 0"),
        ("rot.ratio[2]", 0.0, ">= 0.001"),
        ("rot.ratio[3]", -0.5, ">= 0.001"),
        ("sigma_r", 0.0, ">= 0.001"),
        ("sigma_r", 1e-170, ">= 0.001"),
    ],
)
def test_parameter_out_of_range_is_an_error(built_fmu, name, value, rule):
    """T <= 0 and other impossible parameters (and the issue's sigma_r = 1e-170, m_design = 1e308): fmi2Error at fmi2SetReal
    naming the parameter and the bound."""
    fmu = ControllerFmu(built_fmu, "range")
    message = _error(lambda: fmu.set({name: value}), fmu)
    assert message == f"fmi2SetReal: {name} = {value:.16g} must be {rule}"
    fmu.free()


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("K[2,7]", np.nan),
        ("k1[2]", np.inf),
        ("k2[1]", np.nan),
        ("anchor.top[3,1]", np.inf),
        ("rot.ratio[1]", np.inf),
        ("rot.K[3,8]", np.nan),
        ("ff.damping", np.inf),
    ],
)
def test_non_finite_parameter_is_an_error(built_fmu, name, value):
    """A non-finite gain or geometry value: fmi2Error naming it."""
    fmu = ControllerFmu(built_fmu, "gains")
    assert f"{name} = {value}" in _error(lambda: fmu.set({name: value}), fmu)
    fmu.free()


def test_setting_a_parameter_after_initialisation_is_an_error(fmu):
    """Parameters are fixed: setting one in stepComplete is fmi2Error (FMI 2.0 rules)."""
    message = _error(lambda: fmu.set({"k1[1]": 1.0}), fmu)
    assert "k1[1] is a fixed parameter and can only be set before fmi2ExitInitializationMode" in message


def test_setting_an_output_is_an_error(fmu):
    """Outputs cannot be set."""
    assert "f[1] is an output and cannot be set" in _error(lambda: fmu.set({"f[1]": 1.0}), fmu)


def test_unknown_value_reference_is_an_error(fmu):
    """A value reference outside the model: fmi2Error naming it."""
    assert "unknown value reference 99999" in _error(lambda: fmu.slave.setReal([99999], [0.0]), fmu)


def test_saturation_scales_forces_and_is_logged_once_per_episode(built_fmu, home_inputs):
    """|f_i| > f_max: f, u_F, u_tau scaled by one factor (direction kept), integrators held; one message per episode."""
    p = built_fmu.params
    free_run = ControllerFmu(built_fmu, "unlimited").start()
    limited = ControllerFmu(built_fmu, "limited").start(parameters={"f_max": 50.0})
    limited.slave.setDebugLogging(True, ["logSaturation"])
    T = limited.T
    far = dict(home_inputs)
    far["ref.p"] = far["ref.p"] + [0.3, 0.0, 0.0]
    far["top.omega"] = [0.5, -0.5, 0.2]
    free_run.set(far)
    limited.set(far)
    unlimited = free_run.outputs()
    clipped = limited.outputs()
    scale = np.max(np.abs(unlimited["f"])) / 50.0
    assert scale > 1
    for name in ("f", "u_F", "u_tau"):
        np.testing.assert_allclose(clipped[name], unlimited[name] / scale, rtol=1e-13, atol=1e-13)
    assert np.max(np.abs(clipped["f"])) == pytest.approx(50.0, rel=1e-14)
    statuses = []
    schedule = [far] * 4 + [home_inputs] * 3 + [far] * 2 + [home_inputs]
    for k, inputs in enumerate(schedule):
        limited.set(inputs)
        limited.all_outputs()
        statuses.append(limited.slave.fmi2DoStep(limited.slave.component, k * T, T, True))
    assert set(statuses) == {fmi2OK}
    starts = [m for s, _, m in limited.log.records if s == fmi2Warning and m.startswith("saturation at")]
    ends = [m for m in limited.log.messages("logSaturation") if m.startswith("saturation ended")]
    assert len(starts) == 2 and len(ends) == 2
    assert "after 4 samples" in ends[0] and "after 2 samples" in ends[1]
    # anti-windup: saturated samples left the integrators (and the undriven resonators) at zero,
    # so back at home the controller gives exactly the feedforward
    limited.set(home_inputs)
    np.testing.assert_allclose(limited.get("u_F"), [0.0, 0.0, p.top.mass * p.gravity], atol=1e-12)
    free_run.free()
    limited.free()
