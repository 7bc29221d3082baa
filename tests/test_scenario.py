"""The scenario schema: shipped files resolve; bad files give errors naming file, field and value."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from cosim.scenario.loading import load_scenario
from cosim.scenario.resolve import resolve, window_period
from cosim.scenario.schema import ScenarioError

SCENARIOS = Path(__file__).resolve().parents[1] / "cosim" / "scenarios"
SHIPPED = sorted(SCENARIOS.glob("*.yaml"))


def _write(tmp_path: Path, text: str, name: str = "bad.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _error(path: Path) -> str:
    with pytest.raises(ScenarioError) as info:
        resolve(load_scenario(path), path)
    return str(info.value)


def test_the_four_paper_scenarios_differ_only_in_plant_and_controller() -> None:
    """The brief's four scenarios: each is what its name says, on the same base motion, payload and timeline (so their
    figures line up)."""
    expected = {  # name: (plant.type, controller.type, compare)
        "paper_uncontrolled": ("multibody", "uncontrolled", None),
        "paper_controlled_multibody": ("multibody", "fmu", None),
        "paper_controlled_rigid": ("rigid", "fmu", None),
        "compare_rigid_multibody": ("multibody", "fmu", ["rigid", "multibody"]),
    }
    specs = {name: resolve(load_scenario(SCENARIOS / f"{name}.yaml"), SCENARIOS / f"{name}.yaml") for name in expected}
    for name, spec in specs.items():
        sc = spec.scenario
        assert (sc.plant.type, sc.controller.type, sc.compare) == expected[name], name
    shared = {
        name: (sc.duration, sc.base_motion, spec.params.payload, spec.settled_at, sc.master.communication_step)
        for name, spec in specs.items()
        for sc in [spec.scenario]
    }
    first = shared["paper_uncontrolled"]
    assert all(v == first for v in shared.values()), {k: v for k, v in shared.items() if v != first}


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_shipped_scenarios_resolve_with_two_whole_windows(path: Path) -> None:
    """Paper scenarios: payload ramped in and waves started before settling, then >= 2 whole 50 s windows."""
    spec = resolve(load_scenario(path), path)
    assert spec.window_period == pytest.approx(50.0, rel=1e-12)
    assert spec.params.payload.mass == 6.5
    waves = spec.scenario.base_motion
    assert spec.params.payload.ramp_time <= waves.start, "payload must be in before the waves start"
    assert spec.settled_at >= waves.start + waves.ramp_time
    assert spec.scenario.duration - spec.settled_at >= 100.0
    assert spec.steps * spec.scenario.master.communication_step == pytest.approx(spec.scenario.duration)


def test_window_period_is_the_lcm_of_component_periods() -> None:
    """Eq. (25)'s 5, 10, 25 s components repeat after 50 s; 2 sigma_p and 2/3 sigma_p need 5 s and 15 s."""
    sigma = 0.4 * math.pi
    assert window_period(sigma, [0.5, 1.0, 0.2]) == pytest.approx(50.0)
    assert window_period(sigma, []) == pytest.approx(5.0)
    assert window_period(sigma, [2.0]) == pytest.approx(5.0)
    assert window_period(sigma, [2.0 / 3.0]) == pytest.approx(15.0)
    with pytest.raises(ValueError, match="not a ratio of small integers"):
        window_period(sigma, [math.sqrt(2)])


def test_unknown_key_is_rejected_with_file_and_field(tmp_path: Path) -> None:
    path = _write(tmp_path, "duration: 1.0\nplant: {type: rigid, substeps: 0.001}\n")
    msg = _error(path)
    assert str(path) in msg and "plant.substeps = 0.001" in msg and "unknown key" in msg


def test_unknown_key_inside_the_base_motion_union(tmp_path: Path) -> None:
    """The tagged union's tag does not leak into the field path."""
    path = _write(tmp_path, "duration: 1.0\nbase_motion: {type: paper, amplitude_mm: 3}\n")
    msg = _error(path)
    assert "base_motion.amplitude_mm = 3" in msg


def test_wrong_plant_type(tmp_path: Path) -> None:
    path = _write(tmp_path, "duration: 1.0\nplant: {type: rigd}\n")
    msg = _error(path)
    assert f"{path}: plant.type = 'rigd'" in msg and "multibody" in msg


def test_multibody_options_on_the_rigid_plant_are_rejected(tmp_path: Path) -> None:
    path = _write(tmp_path, "duration: 1.0\nplant: {type: rigid, integrator: rk3}\n")
    msg = _error(path)
    assert str(path) in msg and "plant" in msg and "multibody plant" in msg
    path = _write(tmp_path, "duration: 1.0\nplant: {type: multibody, integrator: rk5}\n")
    assert "plant.integrator = 'rk5'" in _error(path)


def test_wrong_value_type(tmp_path: Path) -> None:
    path = _write(tmp_path, "duration: soon\n")
    assert "duration = 'soon'" in _error(path)


def test_negative_duration(tmp_path: Path) -> None:
    path = _write(tmp_path, "duration: -5\n")
    msg = _error(path)
    assert "duration = -5" in msg and "greater than 0" in msg


def test_missing_duration(tmp_path: Path) -> None:
    path = _write(tmp_path, "plant: {type: rigid}\n")
    assert "duration: required field is missing" in _error(path)


def test_missing_fmu_file(tmp_path: Path) -> None:
    path = _write(tmp_path, "duration: 1.0\ncontroller: {type: fmu, fmu: nowhere/StewartController.fmu}\n")
    msg = _error(path)
    assert "controller.fmu = 'nowhere/StewartController.fmu': file not found" in msg


def test_bad_parameter_override_names_the_nested_field(tmp_path: Path) -> None:
    path = _write(tmp_path, "duration: 1.0\nplant: {parameters: {payload: {mass: -1.0}}}\n")
    msg = _error(path)
    assert "plant.parameters.payload.mass = -1.0" in msg


def test_a_check_across_parameters_names_the_field_not_the_whole_set(tmp_path: Path) -> None:
    path = _write(tmp_path, "duration: 1.0\nplant: {parameters: {legs: {stroke: 0.11}}}\n")
    msg = _error(path)
    assert "plant.parameters.legs.stroke = 0.11 m must be below half the home leg length" in msg
    assert "gravity" not in msg, "the message names the field, not a dump of every parameter"


def test_missing_csv_base_motion(tmp_path: Path) -> None:
    path = _write(tmp_path, "duration: 1.0\nbase_motion: {type: csv, path: waves.csv}\n")
    assert "base_motion.path = 'waves.csv'" in _error(path)


def test_csv_base_motion_relative_to_the_scenario_file(tmp_path: Path) -> None:
    (tmp_path / "waves.csv").write_text("t,x,y,z,alpha,beta,gamma\n" + "".join(f"{k},0,0,{0.001 * k},0,0,0\n" for k in range(5)))
    path = _write(tmp_path, "duration: 1.0\nbase_motion: {type: csv, path: waves.csv}\n")
    spec = resolve(load_scenario(path), path)
    assert spec.base_motion(2.0).p[2] == pytest.approx(0.002)


def test_duration_must_be_whole_steps(tmp_path: Path) -> None:
    path = _write(tmp_path, "duration: 1.005\nmaster: {communication_step: 0.01}\n")
    assert "duration = 1.005" in _error(path)


def test_the_time_grid_is_the_controllers_rule_not_the_scenarios(tmp_path: Path) -> None:
    """H = 15 ms against the FMU's T = 10 ms resolves: the FMU refuses the step itself (tests/test_run_folders.py)."""
    path = _write(tmp_path, "duration: 0.3\nmaster: {communication_step: 0.015}\n")
    assert resolve(load_scenario(path), path).steps == 20


def test_not_yaml_and_not_a_mapping(tmp_path: Path) -> None:
    assert "not valid YAML" in _error(_write(tmp_path, "duration: [1.0\n"))
    assert "expected a mapping" in _error(_write(tmp_path, "- 1\n- 2\n"))


def test_duration_override() -> None:
    """--duration replaces the file's duration and is validated like it."""
    path = SCENARIOS / "paper_controlled_rigid.yaml"
    assert resolve(load_scenario(path, {"duration": 0.5}), path).steps == 50
    with pytest.raises(ScenarioError, match="duration = -1"):
        load_scenario(path, {"duration": -1})


def test_sea_state_base_motion_is_the_generators_record(tmp_path: Path) -> None:
    """``type: sea_state`` is model.sea_state's record (same seed, same options) splined over the whole run, its largest
    leg excursion the one asked for; another seed is another sea."""
    import numpy as np

    from model.sea_state import irregular_sea, leg_excursion

    text = (
        "duration: 60.0\nbase_motion: {type: sea_state, seed: 4, hs_m: 3.0, tp_s: 9.0, heading_deg: 120, start: 5.0,"
        " max_leg_excursion_mm: 30}\n"
    )
    spec = resolve(load_scenario(_write(tmp_path, text, "sea.yaml")), tmp_path / "sea.yaml")
    record = irregular_sea(4, hs=3.0, tp=9.0, heading_deg=120.0, duration=60.1, start=5.0, max_excursion=0.03, params=spec.params)
    for k in (0, 137, 600, 1201):
        b = spec.base_motion(float(record.t[k]))
        assert np.allclose(b.p, record.poses[k, :3], atol=1e-12)
    assert leg_excursion(spec.params, record.poses) == pytest.approx(0.03, rel=1e-9)
    assert spec.settled_at == pytest.approx(5.0 + 5.0 + spec.scenario.metrics.settling_time)
    other = resolve(load_scenario(_write(tmp_path, text.replace("seed: 4", "seed: 5"), "b.yaml")), tmp_path / "b.yaml")
    assert not np.allclose(other.base_motion(30.0).q, spec.base_motion(30.0).q)


@pytest.mark.parametrize(
    ("motion", "field"),
    [
        ("{type: sea_state, tp_s: -8}", "base_motion.tp_s = -8"),
        ("{type: sea_state, gamma: 0.5}", "base_motion.gamma = 0.5"),
        ("{type: sea_state, seed: true}", "base_motion.seed = True"),
        ("{type: sea_state, start: 50, ramp_time: 20}", "start + ramp_time"),
        ("{type: paper, frequency_drift: [0.9, 0]}", "base_motion.frequency_drift[1] = 0"),
        ("{type: paper, tones: [{axis: w, amplitude: 0.1, period_s: 1}]}", "base_motion.tones[0].axis = 'w'"),
    ],
)
def test_bad_sea_state_or_drift_names_the_field(tmp_path: Path, motion: str, field: str) -> None:
    assert field in _error(_write(tmp_path, f"duration: 60.0\nbase_motion: {motion}\n"))


def test_paper_tone_and_drift_reach_the_motion(tmp_path: Path) -> None:
    """A 1 s heave tone of 5 mm adds 5 mm at t = 0.25 s past start; a drift scales the frequencies over the run."""
    tone = "tones: [{axis: z, amplitude: 0.005, period_s: 1.0}]"
    text = f"duration: 100.0\nbase_motion: {{type: paper, translation_amplitude_mm: [0, 0, 0], {tone}}}\n"
    spec = resolve(load_scenario(_write(tmp_path, text, "t.yaml")), tmp_path / "t.yaml")
    assert spec.base_motion(0.25).p[2] == pytest.approx(0.005)
    assert spec.window_period == pytest.approx(50.0)  # eq. (25)'s alpha, gamma at 0.5, 0.2 sigma_p; the tone at 5 sigma_p
    text = "duration: 100.0\nbase_motion: {type: paper, frequency_drift: [0.92, 1.08]}\n"
    spec = resolve(load_scenario(_write(tmp_path, text, "d.yaml")), tmp_path / "d.yaml")
    assert spec.base_motion.drift_time == pytest.approx(100.0) and spec.base_motion.frequency_drift == (0.92, 1.08)
