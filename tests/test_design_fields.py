"""No silent overrides: a design field a scenario cannot apply to the controller FMU is refused, naming the field and
why; the fields that reach the FMU keep working; a scenario that names an FMU runs that FMU's own start values."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from fmpy import read_model_description

from cosim.execution.runner import load, prepare
from cosim.fmu_controller import FMUController
from cosim.scenario.schema import ScenarioError
from fmu.build import ensure_fmu
from fmu.configuration_values import configuration_start_values
from model.parameters import StewartParameters

RIGID = "duration: 0.1\nplant:\n  type: rigid\n"


def _scenario(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "s.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("parameters", "field", "why"),
    [
        (
            "{controller: {configurations: {paper: {rotation: {kind: paper, k1: 2.0}}}}}",
            "controller.configurations.paper.rotation",
            "gains.json",
        ),
        (
            "{controller: {configurations: {mechanism: {rotation: {kind: mechanism, natural_frequency: 30.0}}}}}",
            "controller.configurations.mechanism.rotation",
            "re-design",
        ),
        ("{controller: {alpha: 0.8}}", "controller.alpha", "re-design"),
        ("{controller: {rho: 60.0}}", "controller.rho", "re-design"),
        ("{controller: {theta: 1.0}}", "controller.theta", "re-design"),
        ("{controller: {design_payload: 3.0}}", "controller.design_payload", "re-design"),
        ("{controller: {K: [[0.0]]}}", "controller.K", "K[1,1]"),
    ],
)
def test_a_design_field_the_fmu_never_sees_is_refused_by_name(tmp_path: Path, parameters: str, field: str, why: str) -> None:
    path = _scenario(tmp_path, RIGID + f"  parameters: {parameters}\n")
    with pytest.raises(ScenarioError) as err:
        load(path)
    message = str(err.value)
    assert f"{path}: plant.parameters.{field}" in message and why in message


def test_fields_that_reach_the_fmu_keep_working(tmp_path: Path) -> None:
    """The FMU's parameters as design fields (sigma_r, a configuration's feed-forward) resolve and reach the FMU's values."""
    path = _scenario(
        tmp_path,
        RIGID
        + "  parameters: {controller: {sigma_r: 1.3, configurations: {paper: {feed_forward: {damping: 1.5, base_twist_source: inputs}}}}}\n"
        "controller: {configuration: paper}\n",
    )
    run = prepare(load(path))
    controller = run.controller
    assert isinstance(controller, FMUController)
    try:
        controller.start(0.0)
        assert controller.read_reals(["sigma_r", "ff.damping"]).tolist() == [1.3, 1.5]
    finally:
        controller.close()


def test_a_named_fmu_runs_its_own_start_values_and_explicit_parameters_still_win(tmp_path: Path) -> None:
    """An FMU built with the paper configuration's gains, named by a scenario of the default (mechanism) configuration:
    it runs its own k1, not the configuration's; controller.parameters still override; stating a configuration is refused."""
    paper = StewartParameters().with_updates({"controller": {"configuration": "paper"}})
    fmu = tmp_path / "paper.fmu"
    shutil.copy(ensure_fmu(paper), fmu)
    own = {v.name: float(v.start) for v in read_model_description(str(fmu)).modelVariables if v.name.startswith("k1[")}
    mechanism = configuration_start_values(StewartParameters(), "mechanism")
    assert own != {k: mechanism[k] for k in own}  # the two configurations differ, so the test can tell them apart
    for extra, expected in (
        ("", [own["k1[1]"], own["k1[2]"], own["k1[3]"]]),
        (', parameters: {"k1[2]": 0.9}', [own["k1[1]"], 0.9, own["k1[3]"]]),
    ):
        run = prepare(load(_scenario(tmp_path, RIGID + f"controller: {{fmu: paper.fmu{extra}}}\n")))
        controller = run.controller
        assert isinstance(controller, FMUController)
        try:
            controller.start(0.0)
            assert controller.read_reals(["k1[1]", "k1[2]", "k1[3]"]).tolist() == pytest.approx(expected, rel=1e-15)
        finally:
            controller.close()
    with pytest.raises(ScenarioError, match=r"controller.configuration: .* runs its own start values"):
        load(_scenario(tmp_path, RIGID + "controller: {fmu: paper.fmu, configuration: mechanism}\n"))
    with pytest.raises(ScenarioError, match=r"plant.parameters.controller.sigma_r: the FMU named by controller.fmu"):
        load(_scenario(tmp_path, RIGID + "  parameters: {controller: {sigma_r: 1.3}}\ncontroller: {fmu: paper.fmu}\n"))
