"""The platform file (fmu.design.platform): its schema, and every bad field named with the file, the field and the value."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from fmu.design.platform import PLATE_THICKNESS_FRACTION, PlatformError, load_platform
from model.parameters import StewartParameters

PAPER = Path(__file__).resolve().parents[1] / "cosim" / "platforms" / "paper.yaml"
ISSUE_EXAMPLE: dict[str, Any] = {
    "platform": {
        "gravity": 9.81,
        "home_position": [0.0, 0.0, 2.2],
        "top": {"mass": 3000.0, "inertia": [1900.0, 1900.0, 3800.0], "radius": 1.6, "anchor_gap": 1.5708},
        "base": {"radius": 2.6, "anchor_gap": 0.5236},
        "legs": {
            "cylinder_mass": 220.0,
            "piston_mass": 110.0,
            "damping": 2500.0,
            "stroke": 0.9,
            "force_limit": 60000.0,
            "cylinder_radius": 0.14,
            "piston_radius": 0.08,
        },
    },
    "sea": {"sigma_p": 0.8, "translation_amplitude_m": [0.0, 0.0, 0.45], "rotation_amplitude_rad": [0.04, 0.06, 0.015]},
    "design": {"payload_max": 1500.0, "damping_range": [1000.0, 5000.0], "leg_mass_factor": [0.7, 1.3]},
}


def _write(tmp_path: Path, data: Any, name: str = "p.yaml") -> Path:
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return path


def _with(change: dict[str, Any]) -> dict[str, Any]:
    """The issue's example with ``change`` merged in (a None value deletes the key)."""
    data = copy.deepcopy(ISSUE_EXAMPLE)

    def merge(into: dict[str, Any], upd: dict[str, Any]) -> None:
        for k, v in upd.items():
            if v is None:
                into.pop(k, None)
            elif isinstance(v, dict) and isinstance(into.get(k), dict):
                merge(into[k], v)
            else:
                into[k] = v

    merge(data, change)
    return data


def test_the_paper_platform_file_is_the_parameter_objects_defaults() -> None:
    """cosim/platforms/paper.yaml describes exactly StewartParameters' defaults (the paper platform stays their default)."""
    assert load_platform(PAPER).parameters().model_dump() == StewartParameters().model_dump()


def test_the_issues_example_loads_with_its_fields_and_the_documented_defaults(tmp_path: Path) -> None:
    p = load_platform(_write(tmp_path, ISSUE_EXAMPLE))
    params = p.parameters()
    assert params.gravity == 9.81 and params.sigma_p == 0.8 and params.top.mass == 3000.0 and params.legs.stroke == 0.9
    assert params.controller.design_payload == 1500.0 and params.controller.sample_period == 0.01
    assert params.payload.mass == 0.0  # unknown to the controller
    assert params.top.thickness == pytest.approx(PLATE_THICKNESS_FRACTION * 1.6)
    d = p.design
    assert (d.payload_ramp_time, d.actuator_time_constant, d.delay_steps) == (30.0, 0.0, 1)
    assert d.alpha is None and d.rho is None and d.theta is None
    assert p.sea.band == (0.8, 0.8)
    assert p.payload() == {"mass": 1500.0, "offset": [0.0, 0.0, 0.0], "inertia": [0.0, 0.0, 0.0], "ramp_time": 30.0}


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        ({"platform": {"legs": {"stroke": -0.9}}}, "platform.legs.stroke = -0.9: Input should be greater than 0"),
        ({"platform": {"top": {"colour": "red"}}}, "platform.top.colour = 'red': unknown field"),
        ({"sea": {"heave": 1.0}}, "sea.heave = 1.0: unknown field"),
        ({"platform": {"top": {"mass": None}}}, "required field(s) missing: platform.top.mass"),
        ({"design": {"payload_max": None}}, "design.payload_max: required field is missing"),
        ({"platform": {"sigma_p": 0.8}}, "sigma_p is not accepted under platform: the sea's frequency is sea.sigma_p"),
        ({"platform": {"payload": {"mass": 1.0}}}, "payload is not accepted under platform"),
        ({"platform": {"controller": {"alpha": 0.5}}}, "controller.alpha is not accepted under platform: it is design.alpha"),
        ({"platform": {"controller": {"gain": 2.0}}}, "only controller.sample_period and controller.workspace_priority are"),
        ({"platform": {"controller": {"workspace_priority": "heave"}}}, "platform.controller.workspace_priority = 'heave'"),
        ({"design": {"damping_range": [5000.0, 1000.0]}}, "design.damping_range = [5000.0, 1000.0]: the low end must not exceed"),
        ({"design": {"payload_max": True}}, "design.payload_max = True: a boolean is not a number"),
        ({"design": {"delay_steps": 1.5}}, "design.delay_steps = 1.5"),
        ({"design": {"theta": 2.0}}, "design.theta = 2.0: Input should be less than"),
        ({"sea": {"sigma_p": float("nan")}}, "sea.sigma_p = nan"),
        ({"sea": {"frequency_range": [0.9, 1.0]}}, "sea.frequency_range = [0.9, 1.0]: must be increasing and hold sigma_p = 0.8"),
        ({"platform": {"top": {"inertia": [1.0, 1.0, 5.0]}}}, "platform.top.inertia = [1.0, 1.0, 5.0]"),
    ],
)
def test_a_bad_field_is_named_with_the_file_and_its_value(tmp_path: Path, change: dict[str, Any], expected: str) -> None:
    path = _write(tmp_path, _with(change))
    with pytest.raises(PlatformError) as err:
        load_platform(path)
    assert str(err.value).startswith(f"{path}: ")
    assert expected in str(err.value)


def test_a_mechanism_that_cannot_exist_is_refused_naming_the_field(tmp_path: Path) -> None:
    """The parameter object's checks across fields: a stroke beyond half the home leg length."""
    path = _write(tmp_path, _with({"platform": {"legs": {"stroke": 2.0}}}))
    with pytest.raises(PlatformError, match=r"p\.yaml: the platform:\n  legs\.stroke = 2\.0 m must be below half the home leg length"):
        load_platform(path)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("platform: [1, 2", "not valid YAML"),
        ("- 1\n- 2\n", "expected a mapping with sections platform, sea and design, got list"),
        ("sea: {sigma_p: 1.0, sigma_p: 2.0}\n", r"line 1: field\(s\) sigma_p given twice"),
    ],
)
def test_files_that_are_not_platform_mappings_are_refused(tmp_path: Path, text: str, expected: str) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(PlatformError, match=expected):
        load_platform(path)


def test_a_missing_file_is_named(tmp_path: Path) -> None:
    with pytest.raises(PlatformError, match=r"nothere\.yaml: cannot read the platform file"):
        load_platform(tmp_path / "nothere.yaml")


def test_the_plate_thickness_default_follows_the_radius_and_an_explicit_one_is_kept(tmp_path: Path) -> None:
    p = load_platform(_write(tmp_path, _with({"platform": {"base": {"thickness": 0.05}}}))).parameters()
    assert p.base.thickness == 0.05
    assert np.isclose(p.top.thickness, 0.08 * p.top.radius)


@pytest.mark.parametrize(("priority", "code"), [(None, 0), ("translation", 0), ("rotation", 1)])
def test_the_workspace_priority_reaches_the_governors_start_values(tmp_path: Path, priority: str | None, code: int) -> None:
    """``platform.controller.workspace_priority`` (default translation) is the designed configuration's governor priority,
    and so the FMU's ``ws.priority`` start value (fmu/CONTROLLER.md, step 0)."""
    from fmu.configuration_values import configuration_start_values
    from fmu.design.platform_design import design_parameters
    from fmu.design.synthesis import DRegion
    from model.parameters import RotationDesign

    change = {} if priority is None else {"platform": {"controller": {"workspace_priority": priority}}}
    platform = load_platform(_write(tmp_path, _with(change)))
    params = design_parameters(platform, DRegion(0.5, 80.0, 1.2), RotationDesign())
    assert params.controller.active.workspace.priority == (priority or "translation")
    assert configuration_start_values(params)["ws.priority"] == code
    assert platform.parameters().model_dump() == load_platform(_write(tmp_path, _with({}))).parameters().model_dump()
