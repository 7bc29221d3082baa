"""No wind-up (slow, the main job's plant): after a burst of eq. (25) at 1.5 and at 2 times its amplitudes, during which the workspace
governor moves the reference, the tracking error returns within one period of eq. (25) to what the same run without the
burst has: the internal-model and integral states saw the tracking error only, not the deck's motion the legs let ride."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cosim.execution.runner import run_scenario_file
from model.base_motion import PaperWaves, smoothstep
from model.kinematics import rotation_angle
from model.parameters import StewartParameters

pytestmark = pytest.mark.slow

PERIOD = 50.0  # [s] eq. (25)'s common period
BURST = (80.0, 85.0, 95.0, 100.0)  # [s] up, held at 1.5x, down
DURATION = BURST[-1] + 2 * PERIOD


def _burst_factor(t: np.ndarray, peak: float) -> np.ndarray:
    """1, raised-cosine up to ``peak`` over BURST[0:2], ``peak``, down to 1 over BURST[2:4]."""
    a, b, c, d = BURST
    up = np.clip((t - a) / (b - a), 0.0, 1.0)
    down = np.clip((t - c) / (d - c), 0.0, 1.0)
    half = 0.5 * (peak - 1.0)
    return 1.0 + half * (1.0 - np.cos(math.pi * up)) - half * (1.0 - np.cos(math.pi * down))


def _scenario(folder: Path, burst: float | None) -> Path:
    """The main job with its deck written to a table, times the burst factor peaking at ``burst`` (or not)."""
    waves = PaperWaves(translation_amplitude=(0.0, 0.0, 0.005), rotation_amplitude=(0.125, 0.25, 0.1), start=40.0, ramp_time=5.0)
    t = np.arange(0.0, DURATION + 1.0, 0.01)
    amp = (*waves.translation_amplitude, *waves.rotation_amplitude)
    ratio = (*waves.translation_ratio, *waves.rotation_ratio)
    env = smoothstep(np.clip((t - waves.start) / waves.ramp_time, 0.0, 1.0))[0]  # PaperWaves' ramp (checked below)
    factor = np.ones_like(t) if burst is None else _burst_factor(t, burst)
    cols = [A * env * factor * np.sin(c * waves.sigma_p * (t - waves.start)) for A, c in zip(amp, ratio, strict=True)]
    csv = folder / "deck.csv"
    np.savetxt(csv, np.column_stack([t, *cols]), delimiter=",", header="t,x,y,z,alpha,beta,gamma", comments="")
    if burst is None:  # the table is eq. (25): the same deck as the main job's
        s = waves.sample(t[::50])
        np.testing.assert_allclose(np.column_stack(cols)[::50, 2], s[:, 2], atol=1e-9)
    path = folder / "s.yaml"
    path.write_text(
        f"duration: {DURATION}\nplant: {{type: multibody, parameters: {{payload: {{mass: 6.5, ramp_time: 30.0}}}}}}\n"
        f"base_motion: {{type: csv, path: {csv}}}\ncontroller: {{type: fmu, configuration: mechanism}}\n"
        "outputs: {plots: false, animation: false}\n"
    )
    return path


def _errors(folder: Path, burst: float | None) -> tuple[float, float, float]:
    """Translation error RMS [m], rotation RMS [rad] over the last period, and the time governed [s]."""
    folder.mkdir()
    (outcome,) = run_scenario_file(_scenario(folder, burst), folder / "out", progress=False)
    assert outcome.result.completed and outcome.metrics["end_stop_hits"] == 0
    p, q, _ = outcome.record.arrays()
    t = outcome.record.t
    last = t >= DURATION - PERIOD
    home = np.asarray(StewartParameters().home_position, dtype=float)  # the set reference
    err = np.linalg.norm(p[last] - home, axis=1)
    return (
        float(np.sqrt(np.mean(err**2))),
        float(np.sqrt(np.mean(rotation_angle(q[last]) ** 2))),
        outcome.metrics["governor"]["time_governed_s"],
    )


@pytest.mark.parametrize("peak", [1.5, 2.0])
def test_the_error_returns_within_one_period_after_a_governed_burst(tmp_path: Path, peak: float) -> None:
    calm = _errors(tmp_path / "calm", burst=None)
    stormy = _errors(tmp_path / "burst", burst=peak)
    assert calm[2] == 0.0 and stormy[2] > 5.0, "the burst is governed, the calm run never is"
    assert stormy[0] == pytest.approx(calm[0], rel=0.05), (stormy, calm)
    assert stormy[1] == pytest.approx(calm[1], rel=0.05), (stormy, calm)
