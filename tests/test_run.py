"""End to end: every shipped scenario runs (shortened), the run folder holds what it should, errors stop cleanly."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cosim.execution.prepare import PreparedRun, load, prepare
from cosim.execution.runner import run_prepared, run_scenario_file
from cosim.fmu_controller import FMUController
from cosim.master import MasterSettings
from cosim.run import main
from cosim.scenario.schema import ScenarioError
from model import kinematics as kin
from model.multibody import DEFAULT_INTEGRATOR
from model.rigid import RigidPlant

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "cosim" / "scenarios"


def _csv(path: Path) -> tuple[list[str], np.ndarray]:
    with path.open() as fh:
        header = next(csv.reader(fh))
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def _summary(folder: Path) -> dict:
    return json.loads((folder / "summary.json").read_text())


def test_paper_uncontrolled_runs(tmp_path: Path) -> None:
    """The shipped scenario, shortened: legs locked at home length, Fig. 3 written."""
    (outcome,) = run_scenario_file(SCENARIOS / "paper_uncontrolled.yaml", tmp_path, duration=0.5, animation=False, progress=False)
    assert outcome.result.completed
    header, data = _csv(tmp_path / "timeseries.csv")
    assert data.shape[0] == 50 and "e_x_m" in header and "f1_N" in header and "top_wx_rad_s" in header
    legs = data[:, [header.index(f"leg{i}_length_m") for i in range(1, 7)]]
    np.testing.assert_allclose(legs, np.tile(load(SCENARIOS / "paper_uncontrolled.yaml").params.home_leg_lengths, (50, 1)), atol=1e-9)
    assert (tmp_path / "fig3_uncontrolled.png").read_bytes()[:4] == b"\x89PNG"


def test_locked_multibody_legs_match_the_kinematic_baseline(tmp_path: Path) -> None:
    """On the waving base, the locked multibody plant and forward kinematics agree: attenuation 1 to 1e-4."""
    scenario = tmp_path / "locked.yaml"
    scenario.write_text(
        "duration: 3.0\nplant: {type: multibody}\nbase_motion: {type: paper, ramp_time: 1.0}\n"
        "controller: {type: uncontrolled}\nmetrics: {settling_time: 0.0}\noutputs: {plots: false, animation: false}\n"
    )
    (outcome,) = run_scenario_file(scenario, tmp_path / "out", progress=False)
    m = outcome.metrics
    assert m["rotation"]["peak_rad"] > 0.05, "the waves must have moved the top"
    assert m["translation_attenuation"] == pytest.approx(1.0, abs=1e-4)
    assert m["rotation_attenuation"] == pytest.approx(1.0, abs=1e-4)
    header, data = _csv(tmp_path / "out" / "timeseries.csv")
    legs = data[:, [header.index(f"leg{i}_length_m") for i in range(1, 7)]]
    np.testing.assert_allclose(legs, np.tile(legs[0], (len(legs), 1)), atol=1e-6)


def test_paper_controlled_multibody_writes_the_run_folder(tmp_path: Path) -> None:
    run_scenario_file(SCENARIOS / "paper_controlled_multibody.yaml", tmp_path, duration=0.5, progress=False)
    s = _summary(tmp_path)
    assert s["completed"] and s["plant"] == "multibody" and s["controller"] == "fmu"
    assert s["steps_done"] == 50
    assert {"python", "pin", "fmpy", "numpy"} <= set(s["versions"])
    assert s["parameters"]["payload"]["mass"] == 6.5
    assert s["metrics"]["window"]["complete"] is False, "0.5 s holds no whole 50 s window: flagged, not faked"
    for name in (
        "timeseries.csv",
        "uncontrolled_baseline.csv",
        "fig3_uncontrolled.png",
        "fig4_controlled.png",
        "fig5_leg_forces.png",
        "animation.html",
    ):
        assert (tmp_path / name).stat().st_size > (100 if name.endswith(".csv") else 1000), name
    assert s["metrics"]["end_stop_hits"] == 0
    assert s["timings_s"]["loop_plant"] > 0 and s["timings_s"]["animation"] > 0
    assert s["plant_integration"] == {"backend": "compiled", "integrator": DEFAULT_INTEGRATOR, "substep": 0.01}
    e2e = s["real_time_factor_end_to_end"]
    assert 0 < e2e["with_rendering"] < e2e["rendering_excluded"] < s["real_time_factor"]  # each adds work to the loop's


def test_plant_integration_options_reach_the_plant(tmp_path: Path) -> None:
    """plant.integrator and plant.backend of a scenario build the multibody plant with them."""
    path = tmp_path / "rk3.yaml"
    path.write_text(
        "duration: 0.1\nplant: {type: multibody, integrator: rk3, backend: python, substep: 0.005}\ncontroller: {type: uncontrolled}\n"
    )
    run = prepare(load(path))
    assert (run.plant.integrator, run.plant.backend, run.plant.substep) == ("rk3", "python", 0.005)


def test_a_stroke_too_long_for_the_leg_visuals_runs_and_is_drawn_with_a_gap(tmp_path: Path) -> None:
    """legs.stroke = 0.065 m (beyond the 0.31 l0 the leg bodies can span, within the l0 / 2 the dynamics allow): the
    multibody plant (built from the URDF) runs, the animation is written, with a warning naming the field."""
    path = tmp_path / "stroke.yaml"
    path.write_text(
        "duration: 0.2\nplant: {type: multibody, parameters: {legs: {stroke: 0.065}}}\ncontroller: {type: uncontrolled}\n"
        "outputs: {plots: false}\n"
    )
    with pytest.warns(UserWarning, match=r"legs\.stroke = 0\.065 m is too long for the leg visuals"):
        (outcome,) = run_scenario_file(path, tmp_path / "out", progress=False)
    assert outcome.result.completed and outcome.summary["parameters"]["legs"]["stroke"] == 0.065
    assert (tmp_path / "out" / "animation.html").stat().st_size > 100_000


def test_paper_controlled_rigid_forces_are_the_jacobian_map_of_the_wrench(tmp_path: Path) -> None:
    """The FMU's f equals J_T^-T [u_F; R_T u_tau] at the recorded poses (model.kinematics, independently)."""
    run_scenario_file(SCENARIOS / "paper_controlled_rigid.yaml", tmp_path, duration=0.3, animation=False, progress=False)
    header, data = _csv(tmp_path / "timeseries.csv")

    def cols(*names: str) -> np.ndarray:
        return data[:, [header.index(n) for n in names]]

    q = ("q_eta", "q_eps1", "q_eps2", "q_eps3")
    u_F, u_tau = cols("u_F_x_N", "u_F_y_N", "u_F_z_N"), cols("u_tau_x_Nm", "u_tau_y_Nm", "u_tau_z_Nm")
    top_p, base_p = cols("top_x_m", "top_y_m", "top_z_m"), cols("base_x_m", "base_y_m", "base_z_m")
    top_q, base_q = cols(*(f"top_{c}" for c in q)), cols(*(f"base_{c}" for c in q))
    f_cmd = cols(*(f"f{i}_cmd_N" for i in range(1, 7)))
    params = load(SCENARIOS / "paper_controlled_rigid.yaml").params
    for k in (0, 10, 29):  # the CSV holds 10 significant digits
        f = kin.leg_forces(params, u_F[k], u_tau[k], top_p[k], top_q[k], base_p[k], base_q[k])
        np.testing.assert_allclose(f_cmd[k], f, rtol=1e-8, atol=1e-8 * (1 + np.abs(f).max()))
    assert np.all(np.isfinite(f_cmd))


def test_compare_scenario_runs_both_plants(tmp_path: Path) -> None:
    outcomes = run_scenario_file(SCENARIOS / "compare_rigid_multibody.yaml", tmp_path, duration=0.2, progress=False)
    assert [o.summary["plant"] for o in outcomes] == ["rigid", "multibody"]
    data = json.loads((tmp_path / "comparison.json").read_text())
    assert set(data["runs"]) == {"rigid", "multibody"}
    diff = data["differences"]["multibody_minus_rigid"]
    # the differences, recomputed from the two runs' timeseries.csv (10 significant digits)
    runs = {k: _csv(tmp_path / k / "timeseries.csv") for k in ("rigid", "multibody")}

    def col(kind: str, names: list[str]) -> np.ndarray:
        header, data = runs[kind]
        return data[:, [header.index(n) for n in names]]

    top = [f"top_{c}_m" for c in "xyz"]
    forces = [f"f{i}_cmd_N" for i in range(1, 7)]
    de = np.linalg.norm(col("multibody", top) - col("rigid", top), axis=1)
    df = col("multibody", forces) - col("rigid", forces)
    assert diff["samples"] == 20 == len(de)
    assert diff["position_rms_m"] == pytest.approx(np.sqrt(np.mean(de**2)), rel=1e-6, abs=1e-10)
    assert diff["position_peak_m"] == pytest.approx(de.max(), rel=1e-6, abs=1e-10)
    assert diff["leg_force_rms_N"] == pytest.approx(np.sqrt(np.mean(df**2)), rel=1e-6, abs=1e-8)
    assert diff["leg_force_peak_N"] > 0.0, "the two plants' legs differ (the multibody legs have mass), so must the forces"
    assert (tmp_path / "comparison.png").read_bytes()[:4] == b"\x89PNG" and _summary(tmp_path / "rigid")["plant"] == "rigid"


def test_bad_scenario_from_the_script_path_writes_nothing(tmp_path: Path) -> None:
    """`python cosim/run.py` as a script: exit status 2, message names file and field, no output folder."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("duration: 1.0\nplant: {type: rigd}\n")
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, str(REPO / "cosim" / "run.py"), str(bad), "--out", str(out)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=False,
    )
    assert proc.returncode == 2, proc.stderr
    assert f"{bad}: plant.type = 'rigd'" in proc.stderr
    assert not out.exists()


def test_script_path_runs_a_scenario(tmp_path: Path) -> None:
    scenario = tmp_path / "still.yaml"
    scenario.write_text(
        "duration: 0.1\nplant: {type: rigid}\nbase_motion: {type: still}\ncontroller: {type: uncontrolled}\noutputs: {plots: false}\n"
    )
    proc = subprocess.run(
        [sys.executable, str(REPO / "cosim" / "run.py"), str(scenario), "--no-animation", "--no-progress"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert "completed" in proc.stdout
    assert _summary(tmp_path / "runs" / "still")["steps_done"] == 10, "default folder runs/<scenario name>/"


def test_unknown_fmu_parameter_is_rejected_before_anything_is_written(tmp_path: Path) -> None:
    scenario = tmp_path / "p.yaml"
    scenario.write_text("duration: 0.1\nplant: {type: rigid}\ncontroller: {type: fmu, parameters: {k_1: 0.7}}\n")
    with pytest.raises(ScenarioError, match=r"controller.parameters.k_1 = 0.7: the FMU has no such variable \(did you mean k1"):
        run_scenario_file(scenario, tmp_path / "out", progress=False)
    assert not (tmp_path / "out").exists()


def test_fmu_parameter_override_reaches_the_fmu(tmp_path: Path) -> None:
    """f_max set by name saturates the forces at that value (and the run records it)."""
    scenario = tmp_path / "fmax.yaml"
    scenario.write_text(
        "duration: 0.2\nplant: {type: rigid, substep: 0.005, parameters: {payload: {mass: 6.5}}}\n"
        "base_motion: {type: still}\ncontroller: {type: fmu, parameters: {f_max: 3.0}}\n"
        "outputs: {plots: false, animation: false}\n"
    )
    (outcome,) = run_scenario_file(scenario, tmp_path / "out", progress=False)
    assert np.max(np.abs(outcome.record.arrays()[2])) == pytest.approx(3.0, rel=1e-6)  # float32 as recorded
    assert any("saturation" in line.lower() for line in outcome.result.controller_log)


class _NaNAfter(RigidPlant):
    """A rigid plant whose reported top position turns NaN from t = 0.05 s (a broken sensor)."""

    def outputs(self):  # type: ignore[override]
        y = super().outputs()
        if self.t >= 0.05 - 1e-12:
            y.top_p[:] = np.nan  # a view of the outputs' vector, the plant's new one each call
        return y


def test_fmu_error_stops_the_run_cleanly_with_partial_outputs(tmp_path: Path) -> None:
    """fmi2Error from the FMU (NaN input): the run stops, says why with the FMU's message, and keeps the first 5 steps."""
    spec = load(SCENARIOS / "paper_controlled_rigid.yaml", duration=0.2, animation=False)
    from fmu.build import ensure_fmu

    path = ensure_fmu(spec.params)
    plant = _NaNAfter(spec.params, spec.base_motion, substep=0.005)
    settings = MasterSettings(H=0.01, steps=spec.steps, ref_p=tuple(spec.params.home_position))
    run = PreparedRun(spec, plant, FMUController(path), settings, path)
    outcome = run_prepared(run, tmp_path, progress=False)
    s = _summary(tmp_path)
    assert not s["completed"] and s["steps_done"] == 5
    assert "t = 0.0500 s" in s["stop_reason"] and "ControllerError" in s["stop_reason"]
    assert "top.p" in s["stop_reason"], "the FMU's log message names the variable"
    assert "top.p" in (tmp_path / "controller_log.txt").read_text()
    _, data = _csv(tmp_path / "timeseries.csv")
    assert data.shape[0] == 5 and np.all(np.isfinite(data[:, 0]))
    assert outcome.metrics["window"]["samples"] == 5


def test_main_reports_a_stopped_run_with_exit_status_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A run the FMU stops (ill-conditioned Jacobian limit set absurdly low) exits 1 and says why."""
    scenario = tmp_path / "cond.yaml"
    scenario.write_text(
        "duration: 0.1\nplant: {type: rigid, substep: 0.005}\nbase_motion: {type: still}\n"
        "controller: {type: fmu, parameters: {cond_max: 1.5}}\noutputs: {plots: false, animation: false}\n"
    )
    assert main([str(scenario), "--out", str(tmp_path / "out"), "--no-progress"]) == 1
    out = capsys.readouterr().out
    assert "STOPPED EARLY" in out and "cond" in out
    assert (tmp_path / "out" / "summary.json").exists()


def test_bad_fmu_parameter_value_is_rejected_before_anything_is_written(tmp_path: Path) -> None:
    """The FMU is probed with the overrides during validation: its refusal (and log) is the message."""
    scenario = tmp_path / "fmax.yaml"
    scenario.write_text("duration: 0.1\nplant: {type: rigid}\ncontroller: {type: fmu, parameters: {f_max: -1.0}}\n")
    with pytest.raises(ScenarioError, match=r"controller.parameters = \{'f_max': -1.0\}: the FMU refused them") as info:
        run_scenario_file(scenario, tmp_path / "out", progress=False)
    assert "f_max = -1" in str(info.value)
    assert not (tmp_path / "out").exists()
