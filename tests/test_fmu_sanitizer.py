"""Opt-in (``-m slow``): the FMI 2.0 binary rebuilt with UndefinedBehaviorSanitizer runs the cases where counters meet
their limits and a replay of the recorded inputs, and UBSan reports nothing.

The cases: restored states with each counter at the largest value of its C type (refused), the sample clock one period
before its last instant (the step runs) and at it (refused before k could overflow), the saturation counter at its cap
during a saturation episode (it saturates), and the main job's recorded inputs with forces saturating. The library is
the shipped sources compiled with the FMU's flags plus ``-fsanitize=undefined``. UBSan reads its options only from the
environment a process starts with, so the cases run in a child pytest (this file, STEWART_UBSAN_LIBRARY naming the
library, UBSAN_OPTIONS its log files), and the parent checks that they passed and that UBSan logged nothing.

    python -m pytest tests/test_fmu_sanitizer.py -m slow -q
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from controller_fmu import ControllerFmu
from fmpy.fmi1 import FMICallException
from replay import recording, replay_fmi2
from test_fmu_state_validation import CLOCK_CAP, COUNTERS, PARAMETERS, _Fmi2, _with

from fmu import build
from fmu.configuration_values import configuration_start_values

pytestmark = pytest.mark.slow
_LIBRARY = os.environ.get("STEWART_UBSAN_LIBRARY")
_child = pytest.mark.skipif(_LIBRARY is None, reason="a case of test_undefined_behaviour_sanitizer_reports_nothing (run by it)")


def test_undefined_behaviour_sanitizer_reports_nothing(built_fmu, tmp_path):
    """Build the sanitized library, run the cases below in a child pytest with UBSan logging to files: they pass, and no
    report was written."""
    if _LIBRARY is not None:
        pytest.skip("the child run")
    library = tmp_path / "StewartController.so"
    sources = built_fmu.unzipdir / "sources"
    c_files = sorted(p.name for p in sources.glob("*.c"))
    flags = [*build.CFLAGS, "-fsanitize=undefined", "-fno-omit-frame-pointer", "-g"]
    cmd = [build.find_c_compiler(), *flags, "-shared", "-I.", f"-I{build.fmi_headers_dir()}", *c_files, "-o", str(library), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=sources)
    symbols = subprocess.run(["nm", "-D", str(library)], check=True, capture_output=True, text=True).stdout
    assert "__ubsan_handle_add_overflow" in symbols  # instrumented: the check is not vacuous
    log = tmp_path / "report"
    env = {**os.environ, "STEWART_UBSAN_LIBRARY": str(library), "UBSAN_OPTIONS": f"log_path={log}:print_stacktrace=1:halt_on_error=0"}
    child = [sys.executable, "-m", "pytest", __file__, "-m", "slow", "-q", "-p", "no:cacheprovider", "-k", "not reports_nothing"]
    result = subprocess.run(child, capture_output=True, text=True, env=env, cwd=Path(__file__).parents[1], timeout=1200, check=False)
    assert result.returncode == 0 and re.search(r"\b2 passed", result.stdout), result.stdout[-3000:]
    reports = "\n".join(p.read_text() for p in sorted(tmp_path.glob("report*")))
    assert reports == "", reports


@_child
def test_counters_at_their_limits_raise_no_undefined_behaviour(built_fmu, tmp_path):
    library = Path(str(_LIBRARY))

    def target(name: str) -> ControllerFmu:
        return ControllerFmu(built_fmu, name, library=library)

    side = _Fmi2(built_fmu, None)
    side.target = target  # type: ignore[method-assign]
    blob = side.blob()
    offsets = _probe_offsets(built_fmu, tmp_path)
    for field, ctype, value in COUNTERS:
        t = target("counter")
        with pytest.raises(FMICallException):
            t.slave.deSerializeFMUstate(_with(blob, offsets, {field: (ctype, value)}))
        t.free()
    T = 0.01
    for k, runs in ((CLOCK_CAP - 1, True), (CLOCK_CAP, False)):
        values = {"clock.k": ("long long", k), "data.saturated_samples": ("long long", CLOCK_CAP), "data.saturation_active": ("int", 1)}
        values |= {"data.params.f_max": ("double", 1e-3)}  # the next sample saturates: the episode's counter stays at its cap
        values |= {"clock.start_time": ("double", 0.0), "clock.last_point": ("double", k * T - T), "clock.last_step": ("double", T)}
        t = target("cap")
        t.slave.setFMUstate(t.slave.deSerializeFMUstate(_with(blob, offsets, values)))
        if runs:
            t.slave.doStep(k * T, T)
        else:
            with pytest.raises(FMICallException):
                t.slave.doStep(k * T, T)
        t.free()


@_child
def test_a_saturating_replay_raises_no_undefined_behaviour(built_fmu):
    rec = recording()
    params = {**configuration_start_values(built_fmu.params, rec["configuration"]), **PARAMETERS, "f_max": 5.0}
    out = replay_fmi2(built_fmu, params, rec, name="ubsan-replay", library=Path(str(_LIBRARY)))
    assert np.all(np.isfinite(out)) and np.max(np.abs(out[:, :6])) <= 5.0 * (1 + 1e-12)


def _probe_offsets(built_fmu, tmp_path) -> dict[str, int]:
    """offsetof(InstanceState, field) for the fields set here, from the FMU's sources (as the state tests' probe)."""
    extra = {"clock.start_time", "clock.last_point", "clock.last_step", "data.saturation_active", "data.params.f_max"}
    names = sorted({f for f, _, _ in COUNTERS} | extra)
    lines = "\n".join(f'    printf("%s %%zu\\n", offsetof(InstanceState, {n}));' % n for n in names)
    (tmp_path / "probe.c").write_text(f'#include <stdio.h>\n#include "fmu_instance.h"\nint main(void) {{\n{lines}\n    return 0;\n}}\n')
    exe = tmp_path / "probe"
    cmd = [build.find_c_compiler(), "-std=c99", f"-I{built_fmu.unzipdir / 'sources'}", str(tmp_path / "probe.c"), "-o", str(exe)]
    subprocess.run(cmd, check=True, capture_output=True)
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    return {name: int(offset) for name, offset in (line.split() for line in out.splitlines())}
