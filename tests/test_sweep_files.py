"""The shipped sweep files (cosim/sweeps/): they load and expand, the robustness sweep's cases are exactly the
single-run scenario files of cosim/scenarios/robustness/, the feed-forward sweep sets only FMU parameters, the Monte
Carlo draws its 500 cases inside the stated ranges; the 500-case run itself is the slow test."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from cosim.campaign.spec import load_sweep
from cosim.scenario.loading import load_scenario

REPO = Path(__file__).resolve().parents[1]
SWEEPS = REPO / "cosim" / "sweeps"
SCENARIOS = REPO / "cosim" / "scenarios"


def _dump(scenario, here: Path) -> dict:
    d = scenario.model_dump(mode="json", exclude={"name", "description", "outputs"})
    if d["base_motion"].get("path"):
        d["base_motion"]["path"] = str((here / d["base_motion"]["path"]).resolve())
    return d


def test_robustness_sweep_cases_are_the_robustness_scenarios() -> None:
    sweep = load_sweep(SWEEPS / "robustness.yaml")
    names = [c.columns["case"] for c in sweep.cases]
    assert names[0] == "main" and set(names[1:]) == {p.stem for p in (SCENARIOS / "robustness").glob("*.yaml")}
    for case in sweep.cases:
        name = case.columns["case"]
        f = SCENARIOS / ("paper_controlled_multibody.yaml" if name == "main" else f"robustness/{name}.yaml")
        assert _dump(case.spec.scenario, Path("/")) == _dump(load_scenario(f), f.parent), name
        assert case.columns["set"] in ("checked", "reported")
    assert not any(c.spec.scenario.outputs.animation or c.spec.scenario.outputs.plots for c in sweep.cases), "metrics only"


def test_feed_forward_sweep_sets_only_fmu_parameters_each_within_its_range() -> None:
    """Each case is the main job with feed-forward parameters of the FMU (none a typo, each accepted by its range check);
    the first is the main job as shipped."""
    from fmu.variables import check_parameter, fmu_variables
    from model.parameters import StewartParameters

    sweep = load_sweep(SWEEPS / "feed_forward.yaml")
    names = {v.name for v in fmu_variables(StewartParameters())}
    main = _dump(load_scenario(SCENARIOS / "paper_controlled_multibody.yaml"), SCENARIOS)
    assert _dump(sweep.cases[0].spec.scenario, Path("/")) == main
    for case in sweep.cases[1:]:
        parameters = case.spec.scenario.controller.parameters
        assert parameters and set(parameters) <= names, case.columns
        for name, value in parameters.items():
            check_parameter(name, value)
        assert any(n.startswith("ff.") for n in parameters), case.columns


def test_monte_carlo_draws_500_cases_in_its_ranges() -> None:
    sweep = load_sweep(SWEEPS / "monte_carlo.yaml")
    assert len(sweep.cases) == 500
    for c in sweep.cases:
        p = c.spec.params
        assert 0 <= p.payload.mass <= 10 and 0 <= p.legs.damping <= 8
        assert p.legs.cylinder_mass == pytest.approx(2 * p.legs.piston_mass) and 0.1 <= p.legs.cylinder_mass <= 0.3
        noise = c.spec.scenario.realism.noise
        assert noise.seed == 20251 and noise.top_rotation_rad / 3.0e-5 == pytest.approx(c.columns["noise_scale"])
        assert p.controller.configuration == "mechanism" and c.spec.scenario.duration == 170.0


@pytest.mark.slow
def test_monte_carlo_runs_to_completion(tmp_path: Path) -> None:
    """The Monte Carlo of cosim/RESULTS.md (500 cases of 170 s: tens of minutes on 2 cores)."""
    from cosim.campaign.cli import main

    code = main([str(SWEEPS / "monte_carlo.yaml"), "--out", str(tmp_path / "mc"), "--no-progress"])
    assert code in (0, 1)
    with (tmp_path / "mc" / "results.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 500 and all(r["status"] in ("completed", "stopped") for r in rows), "every case a row, none lost"
