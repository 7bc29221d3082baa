"""The FMI 3.0 variant (StewartController3.fmu): validation, array variables, equality with the FMI 2.0 FMU on the main job's
recorded inputs, the time grid, FMU state."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu
from replay import Fmu3, recording, replay_fmi2, replay_fmi3

from fmu.configuration_values import configuration_start_values
from model.signals import INPUTS, OUTPUTS


def test_fmi3_variant_validates(built_fmu3):
    """fmpy's FMI 3 validation (schema of modelDescription.xml, names, ModelStructure, start values) finds nothing."""
    path, _ = built_fmu3
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path), validate=True)
    assert md.fmiVersion == "3.0" and md.coSimulation is not None and md.modelExchange is None


def test_arrays_carry_the_fmi2_scalars(built_fmu, built_fmu3):
    """top.p is a Float64 array of 3, K one of 3 x 21, ...: each FMI 3 array holds exactly the FMI 2 scalars' start values, row-major."""
    md2, md3 = built_fmu.model_description, read_model_description(str(built_fmu3[0]))
    v3 = {v.name: v for v in md3.modelVariables}
    assert [d.start for d in v3["top.p"].dimensions] == [3] and v3["top.p"].type == "Float64"
    assert [d.start for d in v3["K"].dimensions] == [3, 21]
    assert [d.start for d in v3["rot.K"].dimensions] == [3, 8] and [d.start for d in v3["anchor.top"].dimensions] == [6, 3]
    assert v3["base_twist_source"].type == "Int32" and v3["rot.internal_model"].type == "Boolean"
    assert v3["time"].causality == "independent"
    starts3: list[str] = []
    for v in md3.modelVariables:
        if v.causality != "independent" and v.start is not None:
            starts3 += str(v.start).split()
    starts2 = [v.start for v in md2.modelVariables if v.start is not None]
    assert len(starts3) == len(starts2)
    for a, b in zip(starts2, starts3, strict=True):
        assert (a == b) if a in ("true", "false") else float(a) == float(b)
    assert sum(1 for v in md2.modelVariables if v.causality == "input") == sum(
        int(np.prod([d.start for d in v.dimensions])) for v in md3.modelVariables if v.causality == "input"
    )


@pytest.mark.parametrize("configuration", ["mechanism", "paper", "mechanism+legs"])
def test_fmi3_equals_fmi2_on_the_main_jobs_inputs(built_fmu, built_fmu3, configuration):
    """Replaying the main job's recorded inputs: the FMI 3 outputs equal the FMI 2 ones bit for bit (one model, two glues);
    ``+legs``: with the legs' gravity feed-forward on (the plant's leg masses as estimates)."""
    rec = recording()
    name, legs, _ = configuration.partition("+legs")
    params = configuration_start_values(built_fmu.params, name)
    if legs:
        params.update({"ff.cylinder_mass": built_fmu.params.legs.cylinder_mass, "ff.piston_mass": built_fmu.params.legs.piston_mass})
    out2 = replay_fmi2(built_fmu, params, rec, name=f"fmi2-{configuration}")
    out3 = replay_fmi3(Fmu3(*built_fmu3, name=f"fmi3-{configuration}"), params, rec)
    assert np.all(np.isfinite(out2)) and np.ptp(out2[:, :6], axis=0).min() > 0.5  # [N] the forces move (waves, not a constant)
    np.testing.assert_array_equal(out3, out2)


@pytest.mark.parametrize("start_time", [0.0, 1e6, 1e7])
def test_time_grid_accepts_real_masters_and_refuses_off_grid_steps(built_fmu3, start_time):
    """From start times up to 1e7 s: a master that accumulates t += H, then one that counts steps (t_k = t0 + k H, step
    t_(k+1) - t_k, as libcosim does) pass the chained check; a step 2e-6 T off the grid is discarded, with a message."""
    fmu = Fmu3(*built_fmu3, name=f"grid-{start_time:g}").start({}, start_time=start_time)
    T = 0.01
    t = start_time
    for _ in range(10000):
        fmu.slave.doStep(t, T)
        t += T
    t0 = t
    for k in range(10000):
        t_k, t_next = t0 + k * T, t0 + (k + 1) * T
        fmu.slave.doStep(t_k, t_next - t_k)
    with pytest.raises(FMICallException, match="discard"):
        fmu.slave.doStep(t_next, T * (1 + 2e-6))
    assert any("off the sample grid" in m for _, _, m in fmu.messages)
    fmu.free()


def test_serialized_state_round_trips_and_refuses_a_changed_byte(built_fmu3):
    """A serialized state restores the outputs exactly; the same bytes with one byte changed are refused (checksum)."""
    rec = recording()
    fmu = Fmu3(*built_fmu3, name="state").start({}, start_time=float(rec["t"][0]))
    s = fmu.slave
    in_vr = [fmu.vars[g.name].valueReference for g in INPUTS]
    out_vr = [fmu.vars[g.name].valueReference for g in OUTPUTS]
    for t, u in zip(rec["t"][:50], rec["inputs"][:50], strict=True):
        s.setFloat64(in_vr, list(u))
        s.doStep(float(t), rec["H"])
    blob = s.serializeFMUState(s.getFMUState())
    before = s.getFloat64(out_vr, sum(g.size for g in OUTPUTS))
    for t, u in zip(rec["t"][50:80], rec["inputs"][50:80], strict=True):
        s.setFloat64(in_vr, list(u))
        s.doStep(float(t), rec["H"])
    s.setFMUState(s.deserializeFMUState(blob))
    assert s.getFloat64(out_vr, sum(g.size for g in OUTPUTS)) == before
    corrupt = bytearray(blob)
    corrupt[len(corrupt) // 2] ^= 0x40
    with pytest.raises(FMICallException):
        s.deserializeFMUState(bytes(corrupt))
    assert any("checksum" in m for _, _, m in fmu.messages)
    fmu.free()


def _fmi2_step_status(fmu, t: float, H: float) -> int:
    import ctypes

    return int(fmu.slave.dll.fmi2DoStep(fmu.slave.component, ctypes.c_double(t), ctypes.c_double(H), ctypes.c_int(1)))


def _fmi3_step_status(fmu: Fmu3, t: float, H: float) -> int:
    import ctypes

    flag, last = ctypes.c_bool(), ctypes.c_double()
    refs = [ctypes.byref(flag), ctypes.byref(ctypes.c_bool()), ctypes.byref(ctypes.c_bool()), ctypes.byref(last)]
    return int(fmu.slave.dll.fmi3DoStep(fmu.slave.component, ctypes.c_double(t), ctypes.c_double(H), ctypes.c_bool(True), *refs))


@pytest.mark.parametrize("start_time", [0.0, 1e7, 1e8])
def test_both_standards_share_the_grid_tolerance_and_the_cap(built_fmu, built_fmu3, start_time):
    """One grid (fmu/c/sample_grid.c) for both: a point and step each off by 4 ulp of max(|t|, H) accepted, 2.5 times that
    discarded, 10^6 T in one step accepted and 10^6 + 1 refused, with the same statuses in FMI 2 and FMI 3. At 1e8 s the 4 ulp
    (6e-6 T) exceed 1e-6 T, where the FMI 3 glue's former min(4 ulp, 1e-6 T) refused what FMI 2 accepted."""
    from controller_fmu import ControllerFmu

    T = 0.01
    tol = 4 * float(np.spacing(max(start_time, T)))
    cases = [(start_time + tol, T - tol), (start_time + 2.5 * tol, T), (start_time, T + 2.5 * tol), (start_time, 1_000_000 * T)]
    cases.append((start_time, 1_000_001 * T))
    statuses = {}
    for standard in ("fmi2", "fmi3"):
        got = []
        for t, H in cases:
            if standard == "fmi2":
                fmu = ControllerFmu(built_fmu, "grid2").start(start_time=start_time)
                got.append(_fmi2_step_status(fmu, t, H))
            else:
                fmu = Fmu3(*built_fmu3, name="grid3").start({}, start_time=start_time)
                got.append(_fmi3_step_status(fmu, t, H))
            fmu.free()
        statuses[standard] = got
    assert statuses["fmi2"] == statuses["fmi3"] == [0, 2, 2, 1, 2]  # OK, Discard, Discard, Warning (N T, once), Discard
