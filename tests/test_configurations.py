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
    """The main job: >= 100x rotation, translation >= 509x, its internal-model components vanish."""
    m = _run("paper_controlled_multibody.yaml", tmp_path)
    assert m["rotation_attenuation"] >= 100.0
    assert m["translation_attenuation"] >= 509.0
    assert m["translation_error"]["internal_model_components_max_m"] < 1e-9  # 0, sigma_p, 2 sigma_p: round-off
    assert m["end_stop_hits"] == 0
    assert m["leg_force"]["peak_whole_run_N"] < 200.0  # never saturated


@pytest.mark.parametrize("name", ["paper_controlled_rigid.yaml", "compare_rigid_multibody.yaml"])
def test_paper_scenarios_name_the_paper_configuration(name: str) -> None:
    assert "configuration: paper" in (SCENARIOS / name).read_text()
