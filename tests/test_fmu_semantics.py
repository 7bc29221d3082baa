"""FMI semantics of the controller FMU: sampling and hold, variable steps, FMU states, reset, instances, logging."""

from __future__ import annotations

import numpy as np
import pytest
from controller_fmu import ControllerFmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Discard, fmi2LastSuccessfulTime

from model import signals


def _disturbed(params, k: int) -> dict[str, np.ndarray]:
    """A smooth, deterministic input sequence (pose off home, moving reference, rates)."""
    inputs = signals.home_inputs(params).groups()
    s = np.sin(0.7 * k + np.arange(3))
    inputs["top.p"] = inputs["top.p"] + 0.003 * s
    angle = 0.05 * np.sin(0.3 * k)
    inputs["top.q"] = np.array([np.cos(angle / 2), np.sin(angle / 2), 0.0, 0.0])
    inputs["top.v"] = 0.02 * np.cos(0.5 * k + np.arange(3))
    inputs["top.omega"] = 0.1 * s
    inputs["base.p"] = np.array([0.0, 0.0, 0.002 * np.sin(0.2 * k)])
    inputs["ref.p"] = inputs["ref.p"] + np.array([0.002, -0.001, 0.001])
    return inputs


def _run(fmu: ControllerFmu, params, ks, H: float | None = None) -> list[np.ndarray]:
    """Set the inputs of sample k, read outputs, step H (default T); returns the outputs."""
    H = fmu.T if H is None else H
    out = []
    for k in ks:
        fmu.set(_disturbed(params, k))
        out.append(fmu.all_outputs())
        fmu.step(k * fmu.T, H)
    return out


@pytest.fixture
def fmu(built_fmu):
    instance = ControllerFmu(built_fmu, "semantics").start()
    yield instance
    instance.free()


def test_outputs_follow_inputs_at_a_sample_instant(fmu, built_fmu, home_inputs):
    """Direct feedthrough: at one instant, changing an input and reading again gives the new outputs."""
    p = built_fmu.params
    fmu.set(home_inputs)
    at_home = fmu.all_outputs()
    fmu.set({"ref.p": np.asarray(p.home_position) + np.array([0.01, 0, 0])})
    moved = fmu.all_outputs()
    assert not np.array_equal(at_home, moved)
    fmu.set(home_inputs)
    np.testing.assert_array_equal(fmu.all_outputs(), at_home)


def test_half_steps_hold_outputs_and_match_full_steps(built_fmu):
    """H = T/2: outputs are held between samples whatever the inputs do; at each kT they equal the H = T run."""
    p = built_fmu.params
    full, half = ControllerFmu(built_fmu, "full").start(), ControllerFmu(built_fmu, "half").start()
    T = full.T
    for k in range(6):
        full.set(_disturbed(p, k))
        half.set(_disturbed(p, k))
        expected = full.all_outputs()
        np.testing.assert_array_equal(half.all_outputs(), expected)
        full.step(k * T, T)
        half.step(k * T, T / 2)
        half.set(_disturbed(p, k + 100))  # a mid-period input change is not sampled
        np.testing.assert_array_equal(half.all_outputs(), expected)
        half.step(k * T + T / 2, T / 2)
    full.free()
    half.free()


def test_multi_period_step_runs_samples_on_held_inputs_and_warns_once(built_fmu):
    """H = 5T equals five H = T steps with the inputs held; the warning is logged once per instance."""
    p = built_fmu.params
    ref, multi = ControllerFmu(built_fmu, "ref").start(), ControllerFmu(built_fmu, "multi", logging_on=True).start()
    T = ref.T
    for n in range(3):
        inputs = _disturbed(p, n)
        ref.set(inputs)
        multi.set(inputs)
        np.testing.assert_array_equal(multi.all_outputs(), ref.all_outputs())
        for i in range(5):
            ref.step((5 * n + i) * T, T)
        multi.step(5 * n * T, 5 * T)
    np.testing.assert_array_equal(multi.all_outputs(), ref.all_outputs())
    warnings = multi.log.messages("logStatusWarning")
    assert len(warnings) == 1 and "5 sample periods" in warnings[0]
    assert multi.slave.getRealStatus(fmi2LastSuccessfulTime) == 15 * T
    ref.free()
    multi.free()


def test_off_grid_communication_point_is_discarded_and_rollback_recovers(fmu, built_fmu):
    """A wrong currentCommunicationPoint or a step off the T grid returns fmi2Discard with the expected time; SetFMUstate recovers."""
    T = fmu.T
    _run(fmu, built_fmu.params, range(3))
    saved = fmu.slave.getFMUstate()
    t_bad = 3 * T + 0.3 * T
    with pytest.raises(FMICallException) as info:
        fmu.step(t_bad, T)
    assert info.value.status == fmi2Discard
    message = fmu.log.messages("logStatusDiscard")[-1]
    assert f"Expected currentCommunicationPoint = {3 * T:.16g} (the previous point {2 * T:.16g} plus the previous step {T:.16g}" in message
    assert message.endswith(f"but was {t_bad:.16g}")
    assert fmu.slave.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(3 * T, abs=1e-15)
    fmu.slave.setFMUstate(saved)
    with pytest.raises(FMICallException) as info:
        fmu.step(3 * T, 0.3 * T)
    assert info.value.status == fmi2Discard and "off the sample grid" in fmu.log.messages()[-1]
    fmu.slave.setFMUstate(saved)
    fmu.step(3 * T, T / 4)
    with pytest.raises(FMICallException) as info:  # the subdivision cannot change inside a period
        fmu.step(3 * T + T / 4, T / 2)
    assert info.value.status == fmi2Discard and "T / 4" in fmu.log.messages()[-1]
    fmu.slave.setFMUstate(saved)
    _run(fmu, built_fmu.params, range(3, 5))
    fmu.slave.freeFMUstate(saved)


def test_communication_time_does_not_drift(built_fmu):
    """After 10^4 steps from t0 = 1.5 s the FMU's time is exactly t0 + n T (integer counter); t = 0 is then refused."""
    fmu = ControllerFmu(built_fmu, "clock").start(start_time=1.5)
    T = fmu.T
    for n in range(10_000):
        fmu.step(1.5 + n * T, T)
    assert fmu.slave.getRealStatus(fmi2LastSuccessfulTime) == 1.5 + 10_000 * T
    with pytest.raises(FMICallException) as info:
        fmu.step(0.0, T)
    assert info.value.status == fmi2Discard
    fmu.free()


def test_rollback_gives_bit_identical_outputs(fmu, built_fmu):
    """GetFMUstate, run, SetFMUstate, run again with the same inputs: every output bit is the same."""
    p = built_fmu.params
    _run(fmu, p, range(5))
    saved = fmu.slave.getFMUstate()
    first = _run(fmu, p, range(5, 12))
    fmu.slave.setFMUstate(saved)
    second = _run(fmu, p, range(5, 12))
    assert all(a.tobytes() == b.tobytes() for a, b in zip(first, second, strict=True))
    fmu.slave.freeFMUstate(saved)


def test_serialized_state_restores_another_instance(built_fmu):
    """Serialize in one instance, deserialize into a fresh one: both continue identically; foreign bytes are refused."""
    p = built_fmu.params
    a, b = ControllerFmu(built_fmu, "a").start(), ControllerFmu(built_fmu, "b").start()
    _run(a, p, range(7))
    state = a.slave.getFMUstate()
    blob = a.slave.serializeFMUstate(state)
    restored = b.slave.deSerializeFMUstate(blob)
    b.slave.setFMUstate(restored)
    out_a, out_b = _run(a, p, range(7, 12)), _run(b, p, range(7, 12))
    assert all(x.tobytes() == y.tobytes() for x, y in zip(out_a, out_b, strict=True))
    corrupt = bytes(blob[:8]) + b"{not-this-guid}" + bytes(blob[23:])
    with pytest.raises(FMICallException):
        b.slave.deSerializeFMUstate(corrupt)
    assert "not a state of this FMU" in b.log.messages("logStatusError")[-1]
    a.slave.freeFMUstate(state)
    b.slave.freeFMUstate(restored)
    a.free()
    b.free()


def test_reset_returns_to_the_start(fmu, built_fmu):
    """fmi2Reset restores start values (parameters too) and clears states and counters: the run repeats bit for bit."""
    p = built_fmu.params
    first = _run(fmu, p, range(8))
    other = ControllerFmu(built_fmu, "retuned").start(parameters={"k1[1]": 3.0, "f_max": 20.0})
    retuned = _run(other, p, range(8))
    assert not all(a.tobytes() == b.tobytes() for a, b in zip(first, retuned, strict=True))
    other.slave.reset()
    other.start()
    again = _run(other, p, range(8))
    assert all(a.tobytes() == b.tobytes() for a, b in zip(first, again, strict=True))
    other.free()


def test_two_instances_are_independent(built_fmu):
    """Two instances of the same binary, interleaved with different inputs, each match a run on its own."""
    p = built_fmu.params
    solo = ControllerFmu(built_fmu, "solo").start()
    alone = _run(solo, p, range(10))
    solo.free()
    a, b = ControllerFmu(built_fmu, "a").start(), ControllerFmu(built_fmu, "b").start(parameters={"k1[1]": 3.0})
    out_a = []
    for k in range(10):
        b.set(_disturbed(p, k + 50))
        b.all_outputs()
        out_a += _run(a, p, [k])
        b.step(k * b.T, b.T)
    assert all(x.tobytes() == y.tobytes() for x, y in zip(alone, out_a, strict=True))
    a.free()
    b.free()


def test_log_categories_filter_messages(built_fmu):
    """Only enabled categories reach the logger (errors always do); logAll enables everything."""
    p = built_fmu.params
    saturating = {"ref.p": np.asarray(p.home_position) + np.array([0.5, 0, 0])}

    def scenario(inst: ControllerFmu) -> None:
        inst.start(parameters={"f_max": 50.0})
        inst.set(saturating)
        inst.step(0.0, 5 * inst.T)

    quiet = ControllerFmu(built_fmu, "quiet")
    scenario(quiet)
    assert quiet.log.records == []
    only_sat = ControllerFmu(built_fmu, "sat")
    only_sat.slave.setDebugLogging(True, ["logSaturation"])
    scenario(only_sat)
    assert {c for _, c, _ in only_sat.log.records} == {"logSaturation"}
    everything = ControllerFmu(built_fmu, "all")
    everything.slave.setDebugLogging(True, ["logAll"])
    scenario(everything)
    assert {"logSaturation", "logStatusWarning", "logFmiCalls"} <= {c for _, c, _ in everything.log.records}
    with pytest.raises(FMICallException):
        quiet.slave.setDebugLogging(True, ["logNoSuchThing"])
    assert 'unknown log category "logNoSuchThing"' in quiet.log.messages("logStatusError")[-1]
    for inst in (quiet, only_sat, everything):
        inst.free()
