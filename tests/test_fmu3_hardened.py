"""The FMI 3.0 variant is hardened exactly as the FMI 2.0 FMU (outputs never non-finite, validated states; the serialized-state tests of
``tests/test_fmu_state_validation.py`` run on both): the same shared glue refuses a sample whose outputs would not be
finite, naming the culprit, holds every output of the last good sample in the error state with fmi3Warning, and handles
an error of the state update (``model_advance``), here on both standards.
"""

from __future__ import annotations

import ctypes

import numpy as np
import pytest
from controller_fmu import ControllerFmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Error, fmi2Warning
from replay import Fmu3

from model.signals import OUTPUTS

fmi3Error, fmi3Warning = 3, 1
N_OUT = sum(g.size for g in OUTPUTS)
T = 0.01


def _set(fmu: Fmu3, groups: dict) -> None:
    """Set inputs given by FMI 3 array name (whole) or FMI 2 scalar name (one element, the others at their start)."""
    whole = {name: np.atleast_1d(np.asarray(v, float)) for name, v in groups.items() if "[" not in name}
    for name, values in {**whole, **fmu.arrays_for({k: v for k, v in groups.items() if "[" in k})}.items():
        fmu.slave.setFloat64([fmu.vars[name].valueReference], [float(x) for x in values])


def _outputs_status(fmu: Fmu3) -> tuple[int, np.ndarray]:
    """fmi3GetFloat64 of all 12 outputs through the bare C function: (status, values), without fmpy raising."""
    vr = (ctypes.c_uint * len(OUTPUTS))(*[fmu.vars[g.name].valueReference for g in OUTPUTS])
    values = (ctypes.c_double * N_OUT)()
    status = fmu.slave.dll.fmi3GetFloat64(fmu.slave.component, vr, ctypes.c_size_t(len(OUTPUTS)), values, ctypes.c_size_t(N_OUT))
    return int(status), np.array(values)


@pytest.mark.parametrize(
    ("name", "value"),
    [("top.v[1]", 1e307), ("top.v[3]", -1e307), ("ref.p[2]", 1e306), ("base.v[1]", 1e307)],
)
def test_an_overflowing_input_is_an_error_naming_it_and_the_outputs_stay_the_last_good_ones(built_fmu3, home_inputs, name, value):
    """The issue's |top.v| >= 1e307, |ref.p| >= 1e306 on FMI 3: fmi3Error naming the input element and its value; afterwards
    fmi3GetFloat64 returns the last good sample's outputs, all 12, with fmi3Warning saying so."""
    fmu = Fmu3(*built_fmu3, name="overflow", logging_on=True).start({"ff.damping": 50.0, "base_twist_source": 2})
    _set(fmu, home_inputs)
    _set(fmu, {"ref.p": home_inputs["ref.p"] + np.array([0.01, 0.0, 0.0])})
    fmu.slave.doStep(0.0, T)
    status, good = _outputs_status(fmu)
    assert status == 0 and np.all(np.isfinite(good)) and np.any(good != 0.0)
    _set(fmu, {name: value})
    status, _ = _outputs_status(fmu)
    assert status == fmi3Error
    message = fmu.logged("logStatusError")[-1]
    assert f"input {name} = {value:.16g} is too large" in message
    # the velocities reach J_T through step 6's hold poses first (fmu/hold_pose.py), ref.p the outputs
    assert ("at step 6's hold poses" if ".v[" in name else "would not be finite") in message
    status, held = _outputs_status(fmu)
    assert status == fmi3Warning and held.tobytes() == good.tobytes()
    assert (
        f"fmi3GetFloat64: the instance is in the error state: outputs are those of the last good sample (t = {T:.16g})"
        in (fmu.logged("logStatusWarning")[-1])
    )
    fmu.free()


def test_a_rejected_jacobian_leaves_every_output_of_the_previous_sample(built_fmu, built_fmu3, home_inputs):
    """After a sample refused for an ill-conditioned J_T, f, u_F and u_tau all equal the previous sample's (FMI 3)."""
    from model.kinematics import top_jacobian
    from model.scale import jacobian_condition

    p = built_fmu.params
    cond = jacobian_condition(top_jacobian(p, p.home_position, [1, 0, 0, 0], [0, 0, 0], [1, 0, 0, 0]), p, 1)
    fmu = Fmu3(*built_fmu3, name="cond").start({"cond_max": cond * 1.0001})
    _set(fmu, home_inputs)
    fmu.slave.doStep(0.0, T)
    good = _outputs_status(fmu)[1]
    _set(fmu, {"top.q": [np.cos(0.2), np.sin(0.2), 0.0, 0.0], "ref.p": np.asarray(p.home_position) + np.array([0.05, 0, 0])})
    status, _ = _outputs_status(fmu)
    assert status == fmi3Error and "ill-conditioned" in fmu.logged("logStatusError")[-1]
    status, held = _outputs_status(fmu)
    assert status == fmi3Warning and held.tobytes() == good.tobytes()
    fmu.free()


def test_no_sample_ever_succeeded_gives_zeros_with_a_warning(built_fmu3):
    """An error at the very first sample (J_T singular on the base plane): the outputs are the reset zeros, with a warning."""
    fmu = Fmu3(*built_fmu3, name="first", logging_on=True).start({})
    _set(fmu, {"top.p": [0.0, 0.0, 0.0]})
    assert _outputs_status(fmu)[0] == fmi3Error
    status, values = _outputs_status(fmu)
    assert status == fmi3Warning and np.all(values == 0.0)
    assert "no sample succeeded" in fmu.logged("logStatusWarning")[-1]
    fmu.free()


# K = 0 and no rotation resonators: the outputs do not depend on the internal states, so with a translation error of 1e306 m
# every sample is finite while the integrators grow by T e = 1e304 per period and overflow after about 1.8e4 periods, in
# the state update (model_advance), not in a sample.
RUNAWAY = {**{f"K[{i},{j}]": 0.0 for i in range(1, 4) for j in range(1, 22)}, "rot.internal_model": False}
PERIODS = 30_000


def test_a_state_update_that_would_overflow_is_an_error_holding_the_last_good_outputs_in_both_standards(built_fmu, built_fmu3, home_inputs):
    """doStep over PERIODS periods on that error: fmi2Error and fmi3Error with the same message ("internal states would not
    be finite after t = ..."), and the outputs read afterwards are the last good sample's, finite, with the warning status,
    bit for bit the same in both standards."""
    error = {"ref.p": home_inputs["ref.p"] + np.array([1e306, 0.0, 0.0])}
    fmu3 = Fmu3(*built_fmu3, name="runaway", logging_on=True).start(RUNAWAY)
    _set(fmu3, home_inputs)
    _set(fmu3, error)
    with pytest.raises(FMICallException) as info:
        fmu3.slave.doStep(0.0, PERIODS * T)
    assert info.value.status == fmi3Error
    message3 = fmu3.logged("logStatusError")[-1]
    status3, held3 = _outputs_status(fmu3)
    assert "outputs are those of the last good sample" in fmu3.logged("logStatusWarning")[-1]
    fmu3.free()

    fmu2 = ControllerFmu(built_fmu, "runaway", logging_on=True).start(parameters=RUNAWAY)
    fmu2.set(home_inputs)
    fmu2.set(error)
    with pytest.raises(FMICallException) as info:
        fmu2.step(0.0, PERIODS * T)
    assert info.value.status == fmi2Error
    message2 = fmu2.log.messages("logStatusError")[-1]
    names = [f"{g.name}[{i + 1}]" for g in OUTPUTS for i in range(g.size)]
    vr = (ctypes.c_uint * N_OUT)(*[fmu2.vr[n] for n in names])
    values = (ctypes.c_double * N_OUT)()
    status2 = fmu2.slave.dll.fmi2GetReal(fmu2.slave.component, vr, ctypes.c_size_t(N_OUT), values)
    held2 = np.array(values)
    fmu2.free()

    assert message3 == message2 and message2.startswith("the controller's internal states would not be finite after t = ")
    assert (status2, status3) == (fmi2Warning, fmi3Warning)
    assert np.all(np.isfinite(held2)) and held3.tobytes() == held2.tobytes()
