"""The master's FMU adapter: each instance's log messages reach that instance's log, whoever else uses fmpy in the process."""

from __future__ import annotations

import gc

import numpy as np
import pytest

from cosim.fmu_controller import FMUController
from cosim.master import ControllerError
from model.parameters import StewartParameters
from model.signals import home_inputs


def _bad_sample(controller: FMUController) -> ControllerError:
    """Feed a non-finite input: the FMU refuses it with an error it logs."""
    bad = home_inputs(StewartParameters()).replace(top_p=np.array([np.nan, 0.0, 0.18]))
    with pytest.raises(ControllerError) as err:
        controller.outputs(bad)
    return err.value


def test_two_live_instances_keep_their_own_logs(built_fmu) -> None:
    """fmpy keeps one logger per process: the messages of one instance must not land in another's log."""
    a, b = FMUController(built_fmu.path, instance_name="run"), FMUController(built_fmu.path, instance_name="run")
    try:
        a.start(0.0)
        b.start(0.0)  # started last: a process-wide callback of its own would now receive a's messages too
        _bad_sample(a)
        assert any("top.p" in line for line in a.log)
        assert not any("top.p" in line for line in b.log)
    finally:
        a.close()
        b.close()


def test_a_closed_instance_leaves_the_logger_working(built_fmu) -> None:
    """After an instance is closed and collected, the next instance's messages are still logged (no freed callback)."""
    first = FMUController(built_fmu.path)
    first.start(0.0)
    second = FMUController(built_fmu.path)
    second.start(0.0)
    first.close()
    del first
    gc.collect()
    error = _bad_sample(second)
    assert any("top.p" in line for line in error.log)
    second.close()


def test_stepping_without_a_live_instance_names_the_problem(built_fmu) -> None:
    """outputs() and advance() before start() or after close() raise an error saying so (not an AttributeError on None)."""
    controller = FMUController(built_fmu.path)
    inputs = home_inputs(StewartParameters())
    try:
        with pytest.raises(RuntimeError, match=r"outputs\(\) needs a started instance"):
            controller.outputs(inputs)
        controller.start(0.0)
        controller.outputs(inputs)  # a live instance steps
        controller.advance(0.0, 1e-3)
    finally:
        controller.close()
    with pytest.raises(RuntimeError, match=r"advance\(\) needs a started instance"):
        controller.advance(1e-3, 1e-3)


def test_a_probed_instance_starts_afresh_on_the_library_the_probe_loaded(built_fmu) -> None:
    """probe() keeps the FMU's library loaded for start(): the run after a probe (whose step changed the probed instance's
    state) gives the same forces, bit for bit, as a controller never probed, and its log still receives the FMU's messages."""
    inputs = home_inputs(StewartParameters()).replace(top_p=np.array([0.004, -0.002, 0.18]))
    forces = []
    for probed in (False, True):
        controller = FMUController(built_fmu.path)
        try:
            if probed:
                controller.probe(0.0, 1e-3)
            controller.start(0.0)
            steps = []
            for k in range(5):
                steps.append(controller.outputs(inputs).f.copy())
                controller.advance(k * 1e-3, 1e-3)
            forces.append(np.array(steps))
            if probed:
                assert any("top.p" in line for line in _bad_sample(controller).log)
        finally:
            controller.close()
    assert np.any(forces[0] != 0.0)
    assert np.array_equal(forces[0], forces[1])
