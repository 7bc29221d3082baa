"""The two shipped controller configurations, each on the plant it is for, over the whole paper scenario.

These run the shipped scenarios end to end (170 s simulated each, about half a minute together):
the paper's configuration keeps the paper's result on the paper's rigid model, the mechanism's
holds the paper's rotation claim on the leg-dynamics model while the translation keeps its
asymptotic rejection.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from cosim.execution.runner import run_scenario_file

SCENARIOS = Path(__file__).resolve().parents[1] / "cosim" / "scenarios"


def _run(name: str, out: Path) -> dict:
    (outcome,) = run_scenario_file(SCENARIOS / name, out, animation=False, progress=False)
    assert outcome.result.completed, outcome.result.stop_reason
    return outcome.metrics


def test_paper_configuration_on_the_rigid_plant(tmp_path: Path) -> None:
    """Eq. (22) alone on eq. (3): more than a hundredfold rotation reduction (the paper's claim) and the translation's."""
    m = _run("paper_controlled_rigid.yaml", tmp_path)
    assert m["rotation_attenuation"] > 130.0
    assert m["translation_attenuation"] > 5000.0


def test_mechanism_configuration_on_the_multibody_plant(tmp_path: Path) -> None:
    """The main job: >= 100x rotation, translation >= 509x. Its resonators follow the deck-frequency estimate, which eq. (25)'s
    other tones (roll at 0.5 sigma_p, outside the estimate's range) move about sigma_p: the error's components at 0, sigma_p
    and 2 sigma_p are no longer round-off but stay below its broadband residual (at fixed frequencies they vanish, below)."""
    m = _run("paper_controlled_multibody.yaml", tmp_path)
    assert m["rotation_attenuation"] >= 100.0
    assert m["translation_attenuation"] >= 509.0
    tr = m["translation_error"]
    assert tr["internal_model_components_max_m"] < tr["residual_rms_m"]
    assert m["end_stop_hits"] == 0
    assert m["leg_force"]["peak_whole_run_N"] < 200.0  # never saturated


def test_mechanism_configuration_at_fixed_frequencies_rejects_its_internal_model_components(tmp_path: Path) -> None:
    """The same with freq.track off (resonators at sigma_r = sigma_p exactly) and the feed-forward's estimates fixed (their
    adaptation makes the loop time-varying): the internal-model principle, the error's components at 0, sigma_p and 2 sigma_p
    vanish to round-off."""
    scenario = tmp_path / "fixed.yaml"
    scenario.write_text(
        f"extends: {SCENARIOS / 'paper_controlled_multibody.yaml'}\n"
        "controller: {parameters: {freq.track: false, adapt.enabled: false}}\noutputs: {plots: false, animation: false}\n"
    )
    (outcome,) = run_scenario_file(scenario, tmp_path / "out", animation=False, progress=False)
    assert outcome.result.completed, outcome.result.stop_reason
    m = outcome.metrics
    assert m["rotation_attenuation"] >= 100.0
    assert m["translation_error"]["internal_model_components_max_m"] < 1e-9  # 0, sigma_p, 2 sigma_p: round-off


@pytest.mark.parametrize("name", ["paper_controlled_rigid.yaml", "compare_rigid_multibody.yaml"])
def test_paper_scenarios_name_the_paper_configuration(name: str) -> None:
    assert "configuration: paper" in (SCENARIOS / name).read_text()
