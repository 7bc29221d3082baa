"""A scenario that extends another: deep merge of mappings, lists replaced, relative paths against the file that states
them, a cycle refused, errors naming the file that holds the bad field; a sweep case given as such a file."""

from __future__ import annotations

from pathlib import Path

import pytest

from cosim.campaign.schema import SweepError
from cosim.campaign.spec import load_sweep
from cosim.scenario.loading import load_scenario
from cosim.scenario.resolve import resolve
from cosim.scenario.schema import ScenarioError

PARENT = """duration: 4.0
plant:
  type: rigid
  parameters:
    payload: {mass: 2.0, ramp_time: 1.0}
    top: {inertia: [1.0e-4, 1.0e-4, 2.0e-4]}
base_motion: {type: paper, start: 1.0, ramp_time: 0.5}
controller: {configuration: paper}
"""


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_mappings_merge_lists_and_values_replace(tmp_path: Path) -> None:
    _write(tmp_path / "parent.yaml", PARENT)
    child = _write(
        tmp_path / "child.yaml",
        "extends: parent.yaml\nplant: {parameters: {payload: {mass: 3.0}, top: {inertia: [2.0e-4, 2.0e-4, 3.0e-4]}}}\n",
    )
    s = load_scenario(child)
    assert s.plant.type == "rigid" and s.duration == 4.0 and s.controller.configuration == "paper"
    assert s.plant.parameters["payload"] == {"mass": 3.0, "ramp_time": 1.0}  # merged key by key
    assert s.plant.parameters["top"]["inertia"] == [2.0e-4, 2.0e-4, 3.0e-4]  # a list replaced whole
    assert s.base_motion.type == "paper" and s.base_motion.start == 1.0


def test_paths_resolve_against_the_file_that_states_them(tmp_path: Path) -> None:
    _write(tmp_path / "seas" / "deck.csv", "t,x,y,z,alpha,beta,gamma\n" + "".join(f"{k},0,0,{0.001 * k},0,0,0\n" for k in range(5)))
    _write(tmp_path / "seas" / "sea.yaml", PARENT.replace("{type: paper, start: 1.0, ramp_time: 0.5}", "{type: csv, path: deck.csv}"))
    child = _write(tmp_path / "cases" / "one" / "case.yaml", "extends: ../../seas/sea.yaml\nduration: 2.0\n")
    s = load_scenario(child)
    assert Path(s.base_motion.path) == (tmp_path / "seas" / "deck.csv").resolve()
    assert resolve(s, child).base_motion is not None  # the csv was found from the child's folder


def test_another_base_motion_type_replaces_the_mapping(tmp_path: Path) -> None:
    _write(tmp_path / "parent.yaml", PARENT)
    child = _write(tmp_path / "child.yaml", "extends: parent.yaml\nbase_motion: {type: still}\n")
    assert load_scenario(child).base_motion.type == "still"  # no paper-wave fields left over to refuse


def test_a_cycle_of_extends_is_refused(tmp_path: Path) -> None:
    a = _write(tmp_path / "a.yaml", "extends: b.yaml\nduration: 1.0\n")
    _write(tmp_path / "b.yaml", "extends: a.yaml\n")
    with pytest.raises(ScenarioError, match=r"a cycle of extends .*a\.yaml -> .*b\.yaml -> .*a\.yaml"):
        load_scenario(a)


def test_errors_name_the_file_that_holds_the_bad_field(tmp_path: Path) -> None:
    parent = _write(tmp_path / "parent.yaml", PARENT.replace("duration: 4.0", "duration: -4.0"))
    child = _write(tmp_path / "child.yaml", "extends: parent.yaml\nmaster: {communication_stepp: 0.01}\n")
    with pytest.raises(ScenarioError) as err:
        load_scenario(child)
    lines = str(err.value).splitlines()
    assert any(line.startswith(f"{parent}: duration = -4.0") for line in lines), lines
    assert any(line.startswith(f"{child}: master.communication_stepp") and "unknown key" in line for line in lines), lines
    missing = _write(tmp_path / "orphan.yaml", "extends: nowhere.yaml\n")
    with pytest.raises(ScenarioError, match=r"orphan\.yaml: extends = 'nowhere\.yaml': file not found"):
        load_scenario(missing)


def test_a_sweep_case_is_a_file_extending_the_sweep_base(tmp_path: Path) -> None:
    _write(tmp_path / "base.yaml", PARENT)
    _write(tmp_path / "cases" / "heavy.yaml", "extends: ../base.yaml\nplant: {parameters: {payload: {mass: 5.0}}}\n")
    _write(tmp_path / "cases" / "stray.yaml", "extends: ../other.yaml\n")
    sweep_text = "base: base.yaml\naxes:\n  - cases:\n      - {name: nominal}\n      - {name: heavy, scenario: cases/heavy.yaml}\n"
    sweep = load_sweep(_write(tmp_path / "s.yaml", sweep_text))
    masses = [c.spec.params.payload.mass for c in sweep.cases]
    assert masses == [2.0, 5.0] and sweep.cases[1].spec.params.payload.ramp_time == 1.0
    with pytest.raises(SweepError, match=r"stray\.yaml: extends = '\.\./other\.yaml': the scenario of sweep case 'stray' must extend"):
        load_sweep(_write(tmp_path / "t.yaml", sweep_text.replace("heavy, scenario: cases/heavy", "stray, scenario: cases/stray")))
