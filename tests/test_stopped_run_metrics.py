"""The metrics of a run that stopped before its metric window: every window figure null (numbers or null, never another
type), the reason beside them, in summary.json and the terminal summary (a sweep row reads summary.json's); the figures
of the whole run (end-stop hits, the whole run's peak force) kept."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from cosim.execution.prepare import PreparedRun, load
from cosim.execution.runner import run_prepared, run_scenario_file
from cosim.execution.terminal import summary_text
from cosim.fmu_controller import FMUController
from cosim.master import MasterSettings
from cosim.metrics.reference import WINDOW_FIGURES
from model.rigid import RigidPlant

STOP_AT = 1.0  # [s]: the plant's sensor breaks here, long before the window (waves settled at 5 s + 2 s)


class _NaNAfter(RigidPlant):
    """A rigid plant whose reported top position turns NaN from ``STOP_AT`` (a broken sensor): the FMU refuses it."""

    def outputs(self):  # type: ignore[override]
        y = super().outputs()
        if self.t >= STOP_AT - 1e-12:
            y.top_p[:] = np.nan  # a view of the outputs' vector, the plant's new one each call
        return y


def _leaves(x: Any, path: str = "") -> list[tuple[str, Any]]:
    if isinstance(x, dict):
        return [leaf for k, v in x.items() for leaf in _leaves(v, f"{path}.{k}")]
    if isinstance(x, list):
        return [leaf for i, v in enumerate(x) for leaf in _leaves(v, f"{path}[{i}]")]
    return [(path, x)]


def test_a_run_stopped_before_its_window_reports_null_window_figures_and_why(tmp_path: Path) -> None:
    scenario = tmp_path / "s.yaml"
    scenario.write_text(
        "duration: 12.0\nplant: {type: rigid, substep: 0.005}\n"
        "base_motion: {type: paper, start: 0.0, ramp_time: 5.0}\n"
        "controller: {type: fmu, configuration: paper}\nmetrics: {settling_time: 2.0}\noutputs: {plots: false, animation: false}\n"
    )
    spec = load(scenario)
    from fmu.build import ensure_fmu

    path = ensure_fmu(spec.params)
    plant = _NaNAfter(spec.params, spec.base_motion, substep=0.005)
    settings = MasterSettings(H=0.01, steps=spec.steps, ref_p=tuple(spec.params.home_position))
    outcome = run_prepared(PreparedRun(spec, plant, FMUController(path), settings, path), tmp_path / "out", progress=False)
    assert not outcome.result.completed
    m = json.loads((tmp_path / "out" / "summary.json").read_text())["metrics"]
    assert m["window"]["count"] == 0 and m["window"]["complete"] is False
    reason = m["window"]["reason"]
    assert isinstance(reason, str) and "stopped at t = 1" in reason and "settling at 7 s" in reason
    assert "ControllerError" in json.loads((tmp_path / "out" / "summary.json").read_text())["stop_reason"]
    for key in WINDOW_FIGURES:
        for where, value in _leaves(m[key], key):
            assert value is None or where == "leg_force.peak_whole_run_N", f"{where} = {value!r} over a window the run never reached"
    assert m["rotation_attenuation"] is None and m["translation_attenuation"] is None
    # the whole run's figures stay: what the run did before it stopped
    assert isinstance(m["leg_force"]["peak_whole_run_N"], float) and m["leg_force"]["peak_whole_run_N"] > 0.0
    assert m["end_stop_hits"] == 0
    for where, value in _leaves(m):  # numbers or null (the reason apart), never another type (no NaN strings)
        assert value is None or isinstance(value, int | float | bool) or where == ".window.reason", (where, value)
    text = summary_text(outcome)
    assert "metric window not reached" in text and "rotation n/a, translation n/a" in text


def test_a_completed_run_keeps_its_figures_and_no_reason(tmp_path: Path) -> None:
    """Completed, even shorter than one window period: the figures over what there is (numbers), no reason."""
    scenario = tmp_path / "s.yaml"
    scenario.write_text(
        "duration: 3.0\nplant: {type: rigid, substep: 0.005}\nbase_motion: {type: paper, start: 0.0, ramp_time: 1.0}\n"
        "controller: {type: fmu, configuration: paper}\nmetrics: {settling_time: 1.0}\noutputs: {plots: false, animation: false}\n"
    )
    (outcome,) = run_scenario_file(scenario, tmp_path / "out", progress=False)
    m = json.loads((tmp_path / "out" / "summary.json").read_text())["metrics"]
    assert outcome.result.completed and m["window"]["reason"] is None
    assert isinstance(m["rotation_attenuation"], float) and m["rotation_attenuation"] > 1.0
    assert isinstance(m["rotation"]["rms_rad"], float)
