"""The robustness set (cosim/scenarios/robustness/): each scenario extends the main job with its one change, loads,
resolves and runs (shortened); the report command (cosim/robustness.py) runs the robustness sweep and tabulates it."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import pytest
import yaml

from cosim.campaign import robustness
from cosim.campaign.spec import load_sweep
from cosim.execution.prepare import load
from cosim.run import main as run_main
from cosim.scenario.loading import load_scenario
from model.parameters import LegParameters

REPO = Path(__file__).resolve().parents[1]
MAIN_JOB = REPO / "cosim" / "scenarios" / "paper_controlled_multibody.yaml"
ROBUSTNESS = REPO / "cosim" / "scenarios" / "robustness"
SCENARIO_FILES = sorted(ROBUSTNESS.glob("*.yaml"))

# the one change of each scenario (dotted paths into the validated scenario), beyond its description and the animation
HARDEST_CORNER = {
    "plant.parameters.payload.mass": 8.74,
    "plant.parameters.legs.damping": 0.0,
    "plant.parameters.legs.cylinder_mass": 0.5,
    "plant.parameters.legs.piston_mass": 0.5,
    "realism.measurement_delay_steps": 1,
}
"""The uncertainty set's hardest corner at the governor's poses: the heaviest supported mass, undamped, legs x0.5, a delay."""
EXPECTED_CHANGES = {
    "damping_0": {"plant.parameters.legs.damping": 0.0},
    "damping_0p5": {"plant.parameters.legs.damping": 0.5},
    "damping_8": {"plant.parameters.legs.damping": 8.0},
    "leg_mass_x0p5": {"plant.parameters.legs.cylinder_mass": 0.5, "plant.parameters.legs.piston_mass": 0.5},
    "leg_mass_x1p5": {"plant.parameters.legs.cylinder_mass": 1.5, "plant.parameters.legs.piston_mass": 1.5},
    "payload_0": {"plant.parameters.payload.mass": 0.0},
    "delay_1_step": {"realism.measurement_delay_steps": 1},
    "actuator_lag_5ms": {"realism.actuator_time_constant": 0.005},
    "measurement_noise": {"realism.noise.*": None},
    "measurement_noise_delay": {"realism.noise.*": None, "realism.measurement_delay_steps": 1},
    "frequency_off_2pct": {"base_motion.sigma_p": 1.02 * 0.4 * math.pi},
    "irregular_sea": {"base_motion.*": None, "metrics.settling_time": 40.0},
    "waves_x1p2": {"base_motion.translation_amplitude_mm": [0.0, 0.0, 6.0], "base_motion.rotation_amplitude_rad": [0.15, 0.3, 0.12]},
    "waves_x1p5": {"base_motion.translation_amplitude_mm": [0.0, 0.0, 7.5], "base_motion.rotation_amplitude_rad": [0.1875, 0.375, 0.15]},
    "waves_x2": {"base_motion.translation_amplitude_mm": [0.0, 0.0, 10.0], "base_motion.rotation_amplitude_rad": [0.25, 0.5, 0.2]},
    "rotation_only_x2": {"base_motion.translation_amplitude_mm": [0.0, 0.0, 0.0], "base_motion.rotation_amplitude_rad": [0.25, 0.5, 0.2]},
    "irregular_sea_x1p6": {"base_motion.*": None, "metrics.settling_time": 40.0},
    "heave_1s": {"base_motion.tones": None},
    "heavy_undamped_x1p5_delay": {
        "base_motion.translation_amplitude_mm": [0.0, 0.0, 7.5],
        "base_motion.rotation_amplitude_rad": [0.1875, 0.375, 0.15],
        **HARDEST_CORNER,
    },
    "heavy_undamped_x2_delay_rotation_first": {
        "base_motion.translation_amplitude_mm": [0.0, 0.0, 10.0],
        "base_motion.rotation_amplitude_rad": [0.25, 0.5, 0.2],
        **HARDEST_CORNER,
        "controller.parameters.ws.priority": 1,
    },
}
LEG_MASS_DEFAULTS = {"cylinder_mass": LegParameters().cylinder_mass, "piston_mass": LegParameters().piston_mass}


def _flat(d: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(d, dict):
        out: dict[str, Any] = {}
        for k, v in d.items():
            out |= _flat(v, f"{prefix}{k}.")
        return out
    return {prefix[:-1]: d}


def _changes(path: Path) -> dict[str, tuple[Any, Any]]:
    main, other = (_flat(load_scenario(p).model_dump(mode="json")) for p in (MAIN_JOB, path))
    keys = (set(main) | set(other)) - {"description", "outputs.animation"}
    return {k: (main.get(k), other.get(k)) for k in sorted(keys) if main.get(k) != other.get(k)}


def test_every_robustness_scenario_is_a_case_and_every_case_a_file() -> None:
    sweep = load_sweep(robustness.ROBUSTNESS_SWEEP)
    cases = {c.columns["case"]: c.columns["set"] for c in sweep.cases}
    assert {p.stem for p in SCENARIO_FILES} == set(cases) - {"main"} == set(EXPECTED_CHANGES)
    checked = {name for name, kind in cases.items() if kind == "checked"}
    assert checked == {"main", "damping_0", "damping_0p5", "damping_8", "leg_mass_x0p5", "leg_mass_x1p5", "payload_0"} | {
        "delay_1_step",
        "actuator_lag_5ms",
    }


@pytest.mark.parametrize("path", SCENARIO_FILES, ids=lambda p: p.stem)
def test_scenario_is_the_main_job_with_one_change(path: Path) -> None:
    raw = yaml.safe_load(path.read_text())
    assert raw["extends"] == "../paper_controlled_multibody.yaml" and raw["outputs"] == {"animation": False}
    lines = len(path.read_text().split("\nextends:", 1)[1].splitlines())
    assert lines <= 18, "only the few fields it changes (the noise cases: one line per channel, ten channels; and the delay)"
    assert path.read_text().startswith("# Robustness set") and "# Varies:" in path.read_text()
    spec = load(path)
    assert spec.scenario.duration == 170.0 and spec.params.controller.configuration == "mechanism"
    assert spec.settled_at == pytest.approx(70.0), "metric windows from 70 s, as in the main job"
    changes = _changes(path)
    expected = EXPECTED_CHANGES[path.stem]
    for key, value in expected.items():
        if key.endswith(".*"):
            assert any(k.startswith(key[:-1]) for k in changes), f"{key} must differ from the main job"
            continue
        assert key in changes, f"{key} must differ from the main job"
        if value is None:  # a structured field (a list): that it differs is the check
            continue
        if key.startswith("plant.parameters.legs.") and key.endswith("_mass"):
            value = value * LEG_MASS_DEFAULTS[key.rsplit(".", 1)[1]]  # a factor of model/parameters.py's default
        assert changes[key][1] == pytest.approx(value, rel=1e-12)
    unexpected = [k for k in changes if not any(k == e or (e.endswith(".*") and k.startswith(e[:-1])) for e in expected)]
    assert not unexpected, f"{path.name} changes more than its one thing: {unexpected}"


def test_noise_scenario_sets_every_channel_and_a_seed() -> None:
    noise = load(ROBUSTNESS / "measurement_noise.yaml").scenario.realism.noise
    assert all(v > 0 for k, v in noise.model_dump().items() if k != "seed")
    assert "seed" in yaml.safe_load((ROBUSTNESS / "measurement_noise.yaml").read_text())["realism"]["noise"]


def test_frequency_off_keeps_the_internal_model() -> None:
    spec = load(ROBUSTNESS / "frequency_off_2pct.yaml")
    assert spec.sigma_p == pytest.approx(1.02 * 0.4 * math.pi, rel=1e-15)
    assert spec.params.sigma_r == pytest.approx(0.4 * math.pi, rel=1e-15)


@pytest.mark.parametrize("path", SCENARIO_FILES, ids=lambda p: p.stem)
def test_scenario_runs_for_two_seconds(path: Path, tmp_path: Path) -> None:
    assert run_main([str(path), "--out", str(tmp_path), "--duration", "2", "--no-animation", "--no-progress"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["completed"] and summary["t_end_s"] == pytest.approx(2.0)


def test_report_command_on_two_cases(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = ["--cases", "damping_8,measurement_noise", "--duration", "2", "--workers", "1", "--out", str(tmp_path)]
    assert robustness.main(args) == 0
    printed = capsys.readouterr().out
    md = (tmp_path / "robustness.md").read_text()
    assert md.strip() in printed
    rows = [line for line in md.splitlines() if line.startswith("| ") and not line.startswith("| case")]
    assert [r.split("|")[1].strip() for r in rows] == ["damping_8", "measurement_noise"]
    number = re.compile(r"^-?\d+(\.\d+)?(e[-+]?\d+)?$")
    for row, kind in zip(rows, ["checked", "reported"], strict=True):
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert cells[1] == kind and cells[-1] == "completed"
        assert number.match(cells[5]) and number.match(cells[6]), f"peak leg forces must be numbers: {cells}"
        assert re.match(r"^\d+ / 200$", cells[7]) and cells[8] == "0"
    data = json.loads((tmp_path / "robustness.json").read_text())
    assert [c["case"] for c in data["cases"]] == ["damping_8", "measurement_noise"]
    assert all(c["peak_leg_force_run_N"] > 0 and c["samples"] == 200 for c in data["cases"])
    assert (tmp_path / "results.csv").is_file(), "the sweep's own results folder"


def test_report_command_rejects_unknown_cases(tmp_path: Path) -> None:
    with pytest.raises(SystemExit) as exc:
        robustness.main(["--cases", "damping_9", "--out", str(tmp_path)])
    assert exc.value.code == 2


def test_outcome_of_a_stopped_run_fits_one_cell() -> None:
    reason = (
        "stopped at t = 31.6000 s: ControllerError: X.fmu: fmi2GetReal(outputs): fmi2GetReal failed with status 3 (error).\n"
        "FMU log (last 2 messages):\n  [WARNING] [logSaturation] saturation at t = 31.02: max |f_i| = 347.9 N\n"
        "  [ERROR] [logStatusError] the top Jacobian J_T is ill-conditioned: cond_1(J_T) = 2626.03 > cond_max = 1000 at t = 31.6: top.p"
    )
    row = {"completed": False, "status": "stopped", "stop_reason": reason, "t_end_s": 31.6}
    assert robustness.outcome_cell(row) == (
        "stopped at 31.60 s: ControllerError (the top Jacobian J_T is ill-conditioned: cond_1(J_T) = 2626.03 > cond_max = 1000)"
    )
    assert robustness.outcome_cell({"completed": False, "stop_reason": "a | b\nc", "t_end_s": 1.0}) == "stopped at 1.00 s: a / b"
