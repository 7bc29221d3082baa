"""How long the controller FMU takes per step: ``python -m fmu.bench [--steps N] [--full-lmi]``.

Prints, in microseconds per communication step (goal: the FMU's own cost < 5 us):

- the controller math alone (``controller_sample`` + ``controller_advance``), and
- one FMI cycle in C (fmi2SetReal of the 35 inputs, fmi2GetReal of the 12 outputs,
  fmi2DoStep of T), both from a small C harness compiled against the .fmu's ``sources/``;
- the same cycle through fmpy's high layer and through its low layer with preallocated
  ctypes arrays, and fmpy's per-call overhead (an empty fmi2GetReal);
- one step through libcosim (the Open Simulation Platform's co-simulation library, ``libcosimpy``):
  ``execution.step()`` called from Python, and inside libcosim's own loop (``simulate_until``);
  skipped with a message if ``libcosimpy`` cannot be imported;
- the LMI solve of :func:`fmu.design.synthesis.synthesize` (skipped with a message if absent).
"""

from __future__ import annotations

import argparse
import ctypes
import subprocess
import tempfile
import time
import zipfile
from collections.abc import Callable
from pathlib import Path

from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.model_description import ModelDescription, ModelVariable

from fmu.build import DEFAULT_FMU, ensure_fmu, find_c_compiler, fmi_headers_dir

__all__ = ["c_harness_timings", "fmpy_timings", "libcosim_timings", "lmi_timings", "main"]

_HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "fmu_model.h"
#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category, fmi2String message, ...) {
    (void)env; (void)name; (void)status; (void)category; (void)message;
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(int argc, char **argv) {
    const long n = argc > 1 ? atol(argv[1]) : 100000;
    const fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference in_vr[64], out_vr[64];
    fmi2Real in_val[64], out_val[64];
    size_t n_in = 0, n_out = 0, i;
    long k;
    double t0, sink = 0.0, T;
    ModelData *d;
    ControllerState state;
    ControllerOutputs out;
    ControllerSample sample;
    fmi2Component c = fmi2Instantiate("bench", fmi2CoSimulation, MODEL_GUID, "", &cb, fmi2False, fmi2False);
    if (c == NULL) return 1;
    for (i = 0; i < MODEL_NUMBER_OF_VARIABLES; i++) {
        if (MODEL_VARIABLES[i].causality == CAUSALITY_INPUT) {
            in_vr[n_in] = (fmi2ValueReference)i;
            in_val[n_in++] = MODEL_VARIABLES[i].start;
        }
        if (MODEL_VARIABLES[i].causality == CAUSALITY_OUTPUT) out_vr[n_out++] = (fmi2ValueReference)i;
    }
    d = fmu_data((ModelInstance *)c);
    T = d->params.T;

    /* controller math alone; the reference moves so that nothing is constant */
    state = d->state;
    t0 = now();
    for (k = 0; k < n; k++) {
        ControllerInputs in = d->inputs;
        in.ref_p[0] += 1e-3 * (double)(k % 7);
        if (controller_sample(&d->params, &state, &in, &out, &sample) != CONTROLLER_OK) return 2;
        controller_advance(&d->params, &state, &sample);
        sink += out.f[0];
    }
    printf("controller %.6g\n", (now() - t0) / (double)n * 1e6);

    /* one FMI cycle per step */
    fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    fmi2EnterInitializationMode(c);
    fmi2ExitInitializationMode(c);
    t0 = now();
    for (k = 0; k < n; k++) {
        in_val[n_in - 3] = 1e-3 * (double)(k % 7); /* ref.p[1] */
        if (fmi2SetReal(c, in_vr, n_in, in_val) != fmi2OK) return 3;
        if (fmi2GetReal(c, out_vr, n_out, out_val) != fmi2OK) return 4;
        if (fmi2DoStep(c, (double)k * T, T, fmi2True) != fmi2OK) return 5;
        sink += out_val[0];
    }
    printf("fmi_cycle %.6g\n", (now() - t0) / (double)n * 1e6);
    printf("sink %g\n", sink);
    fmi2FreeInstance(c);
    return 0;
}
"""


def _extract(fmu: Path, into: Path) -> Path:
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(into)
    return into


def c_harness_timings(fmu: Path, steps: int) -> dict[str, float]:
    """[us] per step of the controller math and of one C-level FMI cycle (compiled -O2 from sources/)."""
    with tempfile.TemporaryDirectory(prefix="fmu-bench-") as tmp:
        root = _extract(fmu, Path(tmp))
        sources = root / "sources"
        (root / "harness.c").write_text(_HARNESS)
        exe = root / "harness"
        cmd = [
            find_c_compiler(),
            "-std=c99",
            "-O2",
            f"-I{sources}",
            f"-I{fmi_headers_dir()}",
            str(root / "harness.c"),
            *sorted(str(p) for p in sources.glob("*.c")),
            "-o",
            str(exe),
            "-lm",
        ]
        subprocess.run(cmd, check=True, capture_output=True, text=True)
        lines = subprocess.run([str(exe), str(steps)], check=True, capture_output=True, text=True).stdout.split("\n")
    values = dict(line.split() for line in lines if line)
    return {"controller": float(values["controller"]), "fmi_cycle": float(values["fmi_cycle"])}


def _per_call(fn: Callable[[int], None], n: int) -> float:
    t0 = time.perf_counter()
    for k in range(n):
        fn(k)
    return (time.perf_counter() - t0) / n * 1e6


def _co_simulation(md: ModelDescription, fmu: Path) -> tuple[str | None, float]:
    """The FMU's co-simulation model identifier and default step size; a ValueError if it lacks either."""
    step = md.defaultExperiment.stepSize if md.defaultExperiment is not None else None
    if md.coSimulation is None or step is None:
        raise ValueError(f"{fmu}: the benchmark needs a co-simulation FMU with a default experiment step size")
    return md.coSimulation.modelIdentifier, float(step)


def _input_start(v: ModelVariable) -> float:
    if v.start is None:  # FMI 2.0 requires a start value on every input
        raise ValueError(f"input {v.name} has no start value")
    return float(v.start)


def fmpy_timings(fmu: Path, steps: int) -> dict[str, float]:
    """[us] per step through fmpy (high and low layer) and fmpy's cost of one empty call."""
    with tempfile.TemporaryDirectory(prefix="fmu-bench-") as tmp:
        root = _extract(fmu, Path(tmp))
        md = read_model_description(str(fmu))
        model_identifier, T = _co_simulation(md, fmu)
        slave = FMU2Slave(guid=md.guid, unzipDirectory=str(root), modelIdentifier=model_identifier, instanceName="bench")
        slave.instantiate()
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        inputs = [v for v in md.modelVariables if v.causality == "input"]
        in_vr = [v.valueReference for v in inputs]
        in_val = [_input_start(v) for v in inputs]
        out_vr = [v.valueReference for v in md.modelVariables if v.causality == "output"]

        def high(k: int) -> None:
            slave.setReal(in_vr, in_val)
            slave.getReal(out_vr)
            slave.doStep(k * T, T)

        c_in_vr = (ctypes.c_uint * len(in_vr))(*in_vr)
        c_in_val = (ctypes.c_double * len(in_val))(*in_val)
        c_out_vr = (ctypes.c_uint * len(out_vr))(*out_vr)
        c_out_val = (ctypes.c_double * len(out_vr))()
        c = slave.component

        def low(k: int) -> None:
            slave.fmi2SetReal(c, c_in_vr, len(in_vr), c_in_val)
            slave.fmi2GetReal(c, c_out_vr, len(out_vr), c_out_val)
            slave.fmi2DoStep(c, (steps + k) * T, T, 1)

        raw_get = slave.dll.fmi2GetReal

        def empty_fmpy(k: int) -> None:
            slave.fmi2GetReal(c, c_out_vr, 0, c_out_val)

        def empty_ctypes(k: int) -> None:
            raw_get(c, c_out_vr, 0, c_out_val)

        n_small = max(steps // 5, 1000)
        result = {
            "fmpy_high": _per_call(high, steps),
            "fmpy_low": _per_call(low, steps),
            "fmpy_empty_call": _per_call(empty_fmpy, n_small),
            "ctypes_empty_call": _per_call(empty_ctypes, n_small),
        }
        slave.terminate()
        slave.freeInstance()
    return result


def libcosim_timings(fmu: Path, steps: int) -> dict[str, float] | str:
    """[us] per step of the FMU in a libcosim execution (step T, no connections): from Python and inside libcosim."""
    try:
        from ctypes import POINTER, c_int64

        from libcosimpy._internal import libcosimc, wrap_function
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimSlave import CosimLocalSlave
    except (ImportError, OSError) as exc:
        return f"skipped: libcosimpy cannot be imported ({exc})"
    log_output_level(CosimLogLevel.ERROR)
    _, T = _co_simulation(read_model_description(str(fmu)), fmu)
    step_ns = round(T * 1e9)
    create = wrap_function(lib=libcosimc(), funcname="cosim_execution_create", argtypes=[c_int64, c_int64], restype=POINTER(CosimExecution))
    execution = CosimExecution(CosimExecution._CosimExecution__create_key, create(0, step_ns))
    execution.add_local_slave(CosimLocalSlave(fmu_path=str(fmu), instance_name="bench"))
    python_loop = _per_call(lambda k: execution.step(), steps)
    t0 = time.perf_counter()
    if not execution.simulate_until((2 * steps + 1) * step_ns):
        return f"failed: {execution.status()}"
    inside = (time.perf_counter() - t0) / (steps + 1) * 1e6
    return {"libcosim_step": python_loop, "libcosim_internal": inside}


def lmi_timings(full: bool) -> dict[str, float] | str:
    """[s] wall time of the translation-gain synthesis (per-axis LMI; the 21-state one if ``full``)."""
    try:
        from fmu.design.synthesis import synthesize
    except ImportError as exc:
        return f"skipped: fmu.design.synthesis is not available ({exc})"
    from model.parameters import StewartParameters

    params = StewartParameters()
    out = {}
    for form in ("axis", "full") if full else ("axis",):
        t0 = time.perf_counter()
        res = synthesize(params, form=form)
        out[f"lmi_{form}"] = time.perf_counter() - t0
        out[f"lmi_{form}_mu"] = res.mu
    return out


def main(argv: list[str] | None = None) -> int:
    """Print the figures."""
    parser = argparse.ArgumentParser(prog="python -m fmu.bench", description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100_000, help="communication steps per measurement (default 100000)")
    parser.add_argument("--fmu", type=Path, default=None, help=f"the .fmu to measure (default: build if stale, {DEFAULT_FMU})")
    parser.add_argument("--full-lmi", action="store_true", help="also time the 21-state LMI (several seconds)")
    args = parser.parse_args(argv)
    fmu = args.fmu if args.fmu is not None else ensure_fmu()

    c = c_harness_timings(fmu, args.steps)
    py = fmpy_timings(fmu, max(args.steps // 5, 1000))
    print(f"FMU {fmu}")
    print(f"  controller math alone (sample + advance)           {c['controller']:8.3f} us/step")
    print(
        f"  FMI cycle in C (set 29, get 12, doStep)            {c['fmi_cycle']:8.3f} us/step   goal < 5 us: "
        f"{'met' if c['fmi_cycle'] < 5 else 'NOT met'}"
    )
    print(f"  same cycle through fmpy, high layer                {py['fmpy_high']:8.3f} us/step")
    print(f"  same cycle through fmpy, low layer (ctypes arrays) {py['fmpy_low']:8.3f} us/step")
    print(
        f"  fmpy overhead of one empty fmi2GetReal             {py['fmpy_empty_call']:8.3f} us/call "
        f"(bare ctypes {py['ctypes_empty_call']:.3f} us)"
    )
    cosim = libcosim_timings(fmu, max(args.steps // 5, 1000))
    if isinstance(cosim, str):
        print(f"  libcosim: {cosim}")
    else:
        print(f"  {'one step through libcosim, step() from Python':<51}{cosim['libcosim_step']:8.3f} us/step")
        print(f"  {'one step inside libcosim (simulate_until)':<51}{cosim['libcosim_internal']:8.3f} us/step")
    lmi = lmi_timings(args.full_lmi)
    if isinstance(lmi, str):
        print(f"  LMI synthesis: {lmi}")
    else:
        for form in ("axis", "full"):
            if f"lmi_{form}" in lmi:
                seconds, mu = lmi[f"lmi_{form}"], lmi[f"lmi_{form}_mu"]
                print(f"  LMI synthesis ({form} form)                        {seconds:8.3f} s      mu = {mu:.4g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
