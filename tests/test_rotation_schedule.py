"""The rotation resonators' gains scheduled over the deck-frequency estimator's range (fmu/design/rotation_schedule.py,
fmu/frequency.py ``scheduled_gains``, fmu/c/frequency.c ``frequency_rotation_gains``).

The interpolation gives a node's gains to the bit at its ratio, is continuous between nodes and holds the end nodes; the
shipped schedule is the pole placement of fmu/design/rotation.py repeated at its nodes with the design's own gains at 1;
the loop case the unscheduled gains lose at the range's top (1.4 sigma_r) is stable with the schedule; the FMU refuses a
schedule whose nodes do not ascend, in the reference's words.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from controller_fmu import ControllerFmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Error

from fmu.design.frequency_check import frozen_grid
from fmu.design.gains import rotation_gains, translation_gain
from fmu.design.loop_check import LoopCase
from fmu.design.rotation import RotationGains, design_rotation
from fmu.design.rotation_schedule import schedule_ratios
from fmu.frequency import scheduled_gains
from fmu.reference import ReferenceController
from fmu.reference_checks import ControllerInputError
from model.parameters import StewartParameters


@pytest.fixture(scope="module")
def params() -> StewartParameters:
    return StewartParameters()


@pytest.fixture(scope="module")
def shipped(params) -> RotationGains:
    return rotation_gains(params, "mechanism")


def test_interpolation_is_exact_at_the_nodes_continuous_and_held_at_the_ends(shipped):
    nodes, K = shipped.schedule_ratios, shipped.schedule_K
    assert K is not None
    for m, x in enumerate(nodes):
        np.testing.assert_array_equal(scheduled_gains(nodes, K, x), K[m])
    np.testing.assert_array_equal(scheduled_gains(nodes, K, nodes[0] - 0.2), K[0])
    np.testing.assert_array_equal(scheduled_gains(nodes, K, nodes[-1] + 0.2), K[-1])
    mid = 0.5 * (nodes[2] + nodes[3])
    np.testing.assert_allclose(scheduled_gains(nodes, K, mid), 0.5 * (K[2] + K[3]), rtol=1e-12)
    xs = np.linspace(nodes[0], nodes[-1], 2001)
    steps = np.array([np.max(np.abs(scheduled_gains(nodes, K, b) - scheduled_gains(nodes, K, a))) for a, b in itertools.pairwise(xs)])
    slope = max(np.max(np.abs(K[m + 1] - K[m])) / (nodes[m + 1] - nodes[m]) for m in range(len(nodes) - 1))
    assert np.max(steps) <= slope * (xs[1] - xs[0]) * (1 + 1e-9)  # Lipschitz: no jump anywhere, nodes included


def test_shipped_schedule_is_the_rotation_design_at_its_nodes(params, shipped):
    """Nodes from min_ratio to max_ratio with 1 among them; at 1 the shipped rot.K to the bit, elsewhere the pole placement
    with the resonators at that multiple of sigma_r (the PD gains unchanged)."""
    f = params.controller.frequency
    assert shipped.schedule_ratios == schedule_ratios(f.min_ratio, f.max_ratio)
    assert shipped.schedule_ratios[0] == f.min_ratio and shipped.schedule_ratios[-1] == f.max_ratio == 1.4
    assert shipped.schedule_K is not None
    spec = params.controller.configurations["mechanism"].rotation
    for x, K in zip(shipped.schedule_ratios, shipped.schedule_K, strict=True):
        if x == 1.0:
            np.testing.assert_array_equal(K, shipped.K_res)
            continue
        designed = design_rotation(params.with_updates({"controller": {"sigma_r": x * params.sigma_r}}), spec)
        np.testing.assert_allclose(K, designed.K_res, rtol=1e-8, atol=1e-9)
        assert np.max(np.abs(K - shipped.K_res)) > 1.0  # the schedule does change the gains away from 1


@pytest.mark.parametrize(
    "case",
    [LoopCase(1.36, 8.0, 0.5, "eq25-", "fmu"), LoopCase(10.1, 0.0, 1.5, "eq25+", "delay")],
    ids=["light-damped", "heavy-delayed"],
)
def test_top_of_the_range_is_stable_with_the_schedule(params, shipped, case):
    """At 1.4 sigma_r the unscheduled gains leave the light, damped top unstable (spectral radius > 1); scheduled, both it and
    the heavy delayed top (what scaling the gains with the frequency broke instead) are stable."""
    K = translation_gain(params)
    plain = RotationGains(shipped.k1, shipped.k2, shipped.K_res, shipped.ratios)
    (scheduled,) = frozen_grid(params, K, shipped, [1.4], [case])
    assert scheduled.radius < 1.0
    if case.timing == "fmu":
        (unscheduled,) = frozen_grid(params, K, plain, [1.4], [case])
        assert unscheduled.radius > 1.0


def test_schedule_nodes_not_ascending_are_refused_in_the_references_words(built_fmu, params, shipped):
    nodes = list(shipped.schedule_ratios)
    nodes[4] = nodes[3]
    fmu = ControllerFmu(built_fmu, "schedule-order")
    fmu.slave.setupExperiment(startTime=0.0)
    fmu.set_parameters({"rot.schedule_ratio[5]": nodes[4]})
    fmu.slave.enterInitializationMode()
    with pytest.raises(FMICallException) as info:
        fmu.slave.exitInitializationMode()
    assert info.value.status == fmi2Error
    message = fmu.log.messages("logStatusError")[-1]
    words = "rot.schedule_ratio[5] = 1 must be above rot.schedule_ratio[4] = 1: the schedule's 8 nodes must ascend strictly"
    assert message == "fmi2ExitInitializationMode: " + words
    fmu.free()
    bad = RotationGains(shipped.k1, shipped.k2, shipped.K_res, shipped.ratios, tuple(nodes), shipped.schedule_K)
    with pytest.raises(ControllerInputError) as err:
        ReferenceController(params, rotation=bad)
    assert message == "fmi2ExitInitializationMode: " + str(err.value)
    ok = ControllerFmu(built_fmu, "schedule-unused").start(parameters={"rot.schedule_ratio[5]": nodes[4], "rot.schedule_nodes": 4})
    ok.free()  # the rule is over the nodes used only
