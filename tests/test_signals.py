"""model.signals: the one table of the FMU's inputs and outputs agrees with the generated variables and ControllerInputs."""

from __future__ import annotations

import numpy as np

from fmu.variables import fmu_variables
from model.parameters import StewartParameters
from model.signals import INPUT_SIZE, INPUTS, OUTPUTS, ControllerInputs, PlantOutputs, home_inputs


def test_fmu_variables_follow_the_signal_table():
    """Inputs then outputs, group by group in table order, with the table's units, C fields and start values."""
    params = StewartParameters()
    variables = fmu_variables(params)
    for causality, groups in (("input", INPUTS), ("output", OUTPUTS)):
        rows = [v for v in variables if v.causality == causality]
        expected = [(name, g.unit, g.c_field, i) for g in groups for i, name in enumerate(g.names)]
        assert [(v.name, v.unit, v.field, v.element) for v in rows] == expected
    starts = [v.start for v in variables if v.causality == "input"]
    assert starts == home_inputs(params).vector().tolist()
    assert len(starts) == INPUT_SIZE


def test_controller_inputs_map_by_the_table():
    """from_plant takes each plant-sourced group from the plant output of the same name; vector() and groups() keep table order."""
    rng = np.random.default_rng(1)
    values = {g.attr: rng.normal(size=g.size) for g in INPUTS}
    ref = values.pop("ref_p")
    y = PlantOutputs(
        t=0.0,
        leg_lengths=np.zeros(6),
        leg_rates=np.zeros(6),
        closure_residual=0.0,
        deck_wrench=np.zeros(6),
        energy=0.0,
        jacobian_cond=1.0,
        end_stop=np.zeros(6, dtype=bool),
        end_stop_hits=0,
        **values,
    )
    x = ControllerInputs.from_plant(y, ref)
    assert list(x.groups()) == [g.name for g in INPUTS]
    np.testing.assert_array_equal(x.vector(), np.concatenate([ref if g.source == "reference" else values[g.attr] for g in INPUTS]))
    assert ControllerInputs.from_groups(x.groups()).vector().tolist() == x.vector().tolist()
