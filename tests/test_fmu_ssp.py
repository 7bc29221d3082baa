"""SSP 1.0: the paper and mechanism configurations as .ssv parameter sets and an .ssp binding one to the FMI 2.0 FMU
(fmu/ssp.py). Read with FMPy's read_ssd and read_ssv(validate=True), each set applied through FMU2Slave replays the main
job's recorded inputs exactly as the FMU run with the same configuration's values does."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest
from fmpy.ssp.ssd import read_ssd, read_ssv
from replay import INPUT_NAMES, OUTPUT_NAMES, recording, replay_fmi2

from fmu.configuration_values import configuration_start_values
from fmu.ssp import COMPONENT, FMU_RESOURCE, build_ssp


@pytest.fixture(scope="module")
def ssp(built_fmu, tmp_path_factory):
    return build_ssp(built_fmu.path, tmp_path_factory.mktemp("ssp") / "StewartController.ssp", built_fmu.params)


def _values(parameter_set) -> dict[str, float | bool | int]:
    """An FMPy ParameterSet as FMU values: Real as float, Integer as int, Boolean from its XML text."""
    convert = {"Real": float, "Integer": int, "Boolean": lambda s: s == "true"}
    return {p.name: convert[p.type](p.value) for p in parameter_set.parameters}


def test_ssd_validates_and_binds_a_shipped_parameter_set_to_the_fmu(ssp, built_fmu):
    """read_ssd validates the SSD against the SSP 1.0 schema; its one component is the packaged FMU (the same bytes) with one
    parameter binding, to the default configuration's .ssv, which read_ssv also validates; the 41 connectors are the FMU's I/O."""
    ssd = read_ssd(str(ssp), validate=True)
    (component,) = ssd.system.elements
    assert (component.name, component.source) == (COMPONENT, FMU_RESOURCE)
    assert [c.name for c in component.connectors] == INPUT_NAMES + OUTPUT_NAMES
    (binding,) = component.parameterBindings
    assert binding.source == f"resources/{built_fmu.params.controller.configuration}.ssv"
    assert binding.parameterValues[0].name == built_fmu.params.controller.configuration
    with zipfile.ZipFile(ssp) as zf:
        assert zf.read(FMU_RESOURCE) == built_fmu.path.read_bytes()
    read_ssv(str(ssp), resource=binding.source, validate=True)


@pytest.mark.parametrize("configuration", ["paper", "mechanism"])
def test_each_parameter_set_applied_through_fmu2slave_equals_the_configuration_run(ssp, built_fmu, configuration):
    """The .ssv holds exactly configuration_start_values (type and value); set through FMU2Slave, the FMU's outputs on the
    recorded main-job inputs equal those of the run given the configuration's values directly, and differ between the sets."""
    ssv = read_ssv(str(ssp), resource=f"resources/{configuration}.ssv", validate=True)
    values = _values(ssv)
    expected = configuration_start_values(built_fmu.params, configuration)
    assert values == expected and [type(v) for v in values.values()] == [type(v) for v in expected.values()]
    rec = recording()
    from_ssv = replay_fmi2(built_fmu, values, rec, name=f"ssv-{configuration}")
    direct = replay_fmi2(built_fmu, expected, rec, name=f"direct-{configuration}")
    np.testing.assert_array_equal(from_ssv, direct)
    other = "mechanism" if configuration == "paper" else "paper"
    other_run = replay_fmi2(built_fmu, configuration_start_values(built_fmu.params, other), rec, name=f"other-{configuration}")
    assert np.max(np.abs(other_run - direct)) > 1e-3  # the sets are not the same configuration under two names


def test_binding_another_configuration_changes_only_the_binding(built_fmu, tmp_path):
    """--configuration paper: the same FMU and .ssv files, the SSD's binding points at paper.ssv."""
    path = build_ssp(built_fmu.path, tmp_path / "paper.ssp", built_fmu.params, "paper")
    (component,) = read_ssd(str(path), validate=True).system.elements
    assert component.parameterBindings[0].source == "resources/paper.ssv"
    with pytest.raises(ValueError, match="not one of"):
        build_ssp(built_fmu.path, tmp_path / "bad.ssp", built_fmu.params, "no-such-configuration")
