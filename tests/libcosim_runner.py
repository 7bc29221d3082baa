"""The controller FMU in a second importer: the Open Simulation Platform's libcosim (``libcosimpy``), shared by the FMU tests.

libcosim keeps time as integer nanoseconds and hands the FMU ``double`` points and steps converted from them, so at a
large start time its communication step differs from T by up to an ulp of t: the case the FMU's time grid must accept
(fmu/CONTROLLER.md, "Timing"). ``libcosimpy``'s ``CosimExecution.from_step_size`` always starts at t = 0; :func:`execution`
calls libcosim's ``cosim_execution_create(start, step)`` itself to start anywhere.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest


def require_libcosim():
    """The ``libcosimpy`` package; skips the test if it cannot be imported locally, fails it on CI (``$CI`` set)."""
    try:
        import libcosimpy.CosimExecution
    except (ImportError, OSError) as exc:
        if os.environ.get("CI"):
            pytest.fail(f"libcosimpy (test extra) cannot be imported on CI: {exc}")
        pytest.skip(f"libcosimpy cannot be imported ({exc}); pip install -e .[test]")
    import libcosimpy
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.ERROR)  # libcosim echoes every FMU message and FMI call otherwise
    return libcosimpy


def _ns(seconds: float) -> int:
    return round(seconds * 1e9)


class LibcosimRun:
    """One controller instance in a libcosim execution from ``start`` [s] with step ``step`` [s]; inputs by override."""

    def __init__(self, fmu: Path, start: float, step: float, initial: dict[int, float] | None = None) -> None:
        require_libcosim()
        from ctypes import POINTER, c_int64

        from libcosimpy._internal import libcosimc, wrap_function
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimManipulator import CosimManipulator
        from libcosimpy.CosimObserver import CosimObserver
        from libcosimpy.CosimSlave import CosimLocalSlave

        create = wrap_function(
            lib=libcosimc(), funcname="cosim_execution_create", argtypes=[c_int64, c_int64], restype=POINTER(CosimExecution)
        )
        self.start_ns, self.step_ns = _ns(start), _ns(step)
        self.execution = CosimExecution(CosimExecution._CosimExecution__create_key, create(self.start_ns, self.step_ns))
        self.slave = self.execution.add_local_slave(CosimLocalSlave(fmu_path=str(fmu), instance_name="controller"))
        self.observer = CosimObserver.create_last_value()
        self.execution.add_observer(self.observer)
        self.manipulator = CosimManipulator.create_override()
        self.execution.add_manipulator(self.manipulator)
        for vr, value in (initial or {}).items():
            self.execution.real_initial_value(self.slave, vr, value)
        self.steps = 0

    def run(self, steps: int) -> None:
        """``steps`` communication steps inside libcosim (no Python per step); raises if one fails."""
        target = self.start_ns + (self.steps + steps) * self.step_ns
        if not self.execution.simulate_until(target):
            raise RuntimeError(f"libcosim stopped before t = {target * 1e-9} s: {self.execution.status()}")
        self.steps += steps

    def step(self, vrs: Sequence[int] = (), values: Sequence[float] = ()) -> None:
        """Override the inputs ``vrs`` with ``values``, then one step."""
        if len(vrs):
            self.manipulator.slave_real_values(self.slave, list(vrs), list(values))
        if not self.execution.step():
            raise RuntimeError(f"libcosim step {self.steps + 1} failed: {self.execution.status()}")
        self.steps += 1

    def outputs(self, vrs: Sequence[int]) -> np.ndarray:
        return np.array(self.observer.last_real_values(self.slave, list(vrs)))
