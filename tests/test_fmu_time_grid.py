"""The FMU's time grid in the importers real users have (fmu/CONTROLLER.md, "Timing").

The sample clock is an integer count of periods, so the outputs must not depend on the start time nor on how a master
computes its time: fmpy's ``simulate_fmu`` (t_n = t_0 + n H, steps as differences), libcosim (integer nanoseconds
converted to double) and a master that accumulates ``t += H`` all give the outputs of a run from t = 0, bit for bit.
"""

from __future__ import annotations

import ctypes

import numpy as np
import pytest
from controller_fmu import ControllerFmu
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Discard, fmi2OK
from libcosim_runner import LibcosimRun

START_TIMES = (0.0, 1e6, 1e7)
fmi2True = 1
STEPS = 100_000
OFFSET = {"ref.p[1]": 1e-5, "ref.p[3]": -2e-5}  # a small constant error: integrators and resonators move all run long


def _ulp(x: float) -> float:
    return float(np.spacing(abs(x)))


@pytest.fixture(scope="module")
def setup(built_fmu):
    md = built_fmu.model_description
    vr = {v.name: v.valueReference for v in md.modelVariables}
    starts = {v.name: float(v.start) for v in md.modelVariables if v.causality == "input"}
    initial = {name: starts[name] + dx for name, dx in OFFSET.items()}
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    return vr, initial, outputs


@pytest.fixture(scope="module")
def from_zero(built_fmu, setup) -> np.ndarray:
    """The outputs after each of STEPS steps of T from t = 0 (fmpy, exact k T), the run every other start must equal."""
    vr, initial, outputs = setup
    fmu = ControllerFmu(built_fmu, "from-zero").start()
    fmu.set(initial)
    s, c, T = fmu.slave, fmu.slave.component, fmu.T
    out_vr = (ctypes.c_uint * len(outputs))(*[vr[n] for n in outputs])
    values = (ctypes.c_double * len(outputs))()
    rows = np.empty((STEPS, len(outputs)))
    for n in range(STEPS):
        assert s.fmi2DoStep(c, n * T, T, fmi2True) == fmi2OK
        s.fmi2GetReal(c, out_vr, len(outputs), values)
        rows[n] = values
    fmu.free()
    return rows


@pytest.mark.parametrize("t0", START_TIMES)
def test_simulate_fmu_from_a_large_start_time_equals_the_run_from_zero(built_fmu, setup, from_zero, t0):
    """fmpy.simulate_fmu, 10^5 steps of T from t0 = 0, 1e6, 1e7 s: no step refused, every output bit equal to the run from 0.

    (At 1e7 s fmpy itself ends one step early: its loop stops when ``isclose(time, stop_time)``, a relative 1e-9.)"""
    _, initial, outputs = setup
    T = built_fmu.params.controller.sample_period
    result = simulate_fmu(
        str(built_fmu.path), start_time=t0, stop_time=t0 + STEPS * T, output_interval=T, start_values=initial, output=outputs
    )
    assert len(result) >= STEPS
    got = np.column_stack([result[n] for n in outputs])[1:]
    assert got.tobytes() == from_zero[: len(got)].tobytes()


@pytest.mark.parametrize("t0", START_TIMES)
def test_libcosim_from_a_large_start_time_equals_fmpy(built_fmu, setup, from_zero, t0):
    """libcosim (a second importer), 10^5 steps of T from t0 = 0, 1e6, 1e7 s: every step accepted, outputs equal fmpy's bit for bit."""
    vr, initial, outputs = setup
    T = built_fmu.params.controller.sample_period
    run = LibcosimRun(built_fmu.path, t0, T, {vr[n]: x for n, x in initial.items()})
    run.run(STEPS - 1)
    before_last = run.outputs([vr[n] for n in outputs])
    run.run(1)
    assert before_last.tobytes() == from_zero[-2].tobytes()
    assert run.outputs([vr[n] for n in outputs]).tobytes() == from_zero[-1].tobytes()


def test_libcosim_with_changing_inputs_equals_fmpy_bit_for_bit(built_fmu, setup):
    """New inputs every step through libcosim's override manipulator from t0 = 1e6 s equal fmpy's FMU2Slave from 0, bit for bit."""
    vr, _, outputs = setup
    T = built_fmu.params.controller.sample_period
    names = ["top.p[1]", "top.p[3]", "top.v[2]", "top.omega[1]", "base.p[3]", "ref.p[2]"]
    starts = {v.name: float(v.start) for v in built_fmu.model_description.modelVariables if v.causality == "input"}
    rng = np.random.default_rng(11)
    sequence = [[starts[n] + 0.003 * rng.standard_normal() for n in names] for _ in range(500)]
    run = LibcosimRun(built_fmu.path, 1e6, T)
    fmu = ControllerFmu(built_fmu, "fmpy-twin").start()
    in_vr, out_vr = [vr[n] for n in names], [vr[n] for n in outputs]
    for k, values in enumerate(sequence):
        run.step(in_vr, values)
        fmu.slave.setReal(in_vr, values)
        fmu.step(k * T, T)
        assert run.outputs(out_vr).tobytes() == np.array(fmu.slave.getReal(out_vr)).tobytes(), f"step {k}"
    fmu.free()


def test_accumulating_master_is_accepted_for_a_million_steps(built_fmu, setup, from_zero):
    """A master doing t += H for 10^6 steps (its t drifts from k T by rounding): every step accepted; the clock stays k T."""
    vr, initial, outputs = setup
    fmu = ControllerFmu(built_fmu, "accumulating").start()
    fmu.set(initial)
    s, c, T = fmu.slave, fmu.slave.component, fmu.T
    t = 0.0
    for n in range(1_000_000):
        status = s.fmi2DoStep(c, t, T, fmi2True)
        if status != fmi2OK:
            pytest.fail(f"step {n} at t = {t!r} refused: {fmu.log.messages()[-1:]}")
        t += T
        if n == STEPS - 1:
            assert np.array(s.getReal([vr[n] for n in outputs])).tobytes() == from_zero[-1].tobytes()
    assert abs(t - 1_000_000 * T) > 0  # the master's time did drift from the grid ...
    assert s.getRealStatus(2) == 1_000_000 * T  # ... the FMU's (fmi2LastSuccessfulTime) did not
    fmu.free()


@pytest.mark.parametrize("t0", START_TIMES)
@pytest.mark.parametrize("factor", [1 + 1.01e-6, 1 - 1.01e-6, 2 + 1.01e-6, 0.5 - 1.01e-6, 0.75, 1.5])
def test_a_step_off_the_grid_is_refused_at_every_start_time(built_fmu, t0, factor):
    """A step more than 1e-6 T from every N T and T / N: fmi2Discard at t0 = 0, 1e6, 1e7 s (4 ulp of 1e7 s is 7.5e-7 T)."""
    fmu = ControllerFmu(built_fmu, "off-grid").start(start_time=t0)
    with pytest.raises(FMICallException) as info:
        fmu.step(t0, factor * fmu.T)
    assert info.value.status == fmi2Discard and "off the sample grid" in fmu.log.messages("logStatusDiscard")[-1]
    fmu.free()


@pytest.mark.parametrize("t0", START_TIMES)
def test_rounding_of_the_point_and_step_is_accepted_within_4_ulp_and_refused_beyond(built_fmu, t0):
    """The chained point check and the step check allow 4 ulp of max(|t|, H), no more (2.5 times that is refused)."""
    T = built_fmu.params.controller.sample_period
    fmu = ControllerFmu(built_fmu, "ulp").start(start_time=t0)
    tol = 4 * _ulp(max(t0, T))
    saved = fmu.slave.getFMUstate()
    fmu.step(t0 + tol, T - tol)  # both at the edge: accepted
    t1 = t0 + tol + T - tol
    fmu.step(t1, T)
    fmu.slave.setFMUstate(saved)
    for t, H in ((t0 + 2.5 * tol, T), (t0, T + 2.5 * tol)):
        with pytest.raises(FMICallException) as info:
            fmu.step(t, H)
        assert info.value.status == fmi2Discard
        fmu.slave.setFMUstate(saved)
    fmu.slave.freeFMUstate(saved)
    fmu.free()


def test_one_do_step_covers_at_most_a_million_periods(built_fmu):
    """H = 10^6 T runs (10^6 samples on held inputs); H = (10^6 + 1) T is refused naming the cap."""
    fmu = ControllerFmu(built_fmu, "cap").start()
    T = fmu.T
    fmu.step(0.0, 1_000_000 * T)
    with pytest.raises(FMICallException) as info:
        fmu.step(1_000_000 * T, 1_000_001 * T)
    assert info.value.status == fmi2Discard
    assert "covers 1000001 sample periods" in fmu.log.messages()[-1] and "at most 1000000" in fmu.log.messages()[-1]
    fmu.free()
