"""The plant's outputs reach the controller FMU's inputs unchanged: read back through the FMU's own fmi2GetReal on a
tilted, moving deck, each input group equals the plant output of the same name (the deck's pose also against the
base motion itself), so a mapping that swaps or reorders components anywhere on the way fails here."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cosim.execution.runner import load, prepare
from cosim.fmu_controller import FMUController
from cosim.master import StepSample, run_cosimulation
from model.base_motion import sample
from model.signals import INPUTS, ControllerInputs

SCENARIO = """duration: 1.5
plant: {type: rigid}
controller: {configuration: paper}  # the rigid plant's configuration
base_motion: {type: paper, start: 0.0, ramp_time: 0.2, translation_amplitude_mm: [3.0, 2.0, 5.0]}
outputs: {plots: false, animation: false}
"""


def test_fmu_inputs_read_back_equal_the_plant_outputs_on_a_tilted_moving_deck(tmp_path: Path) -> None:
    scenario = tmp_path / "tilted.yaml"
    scenario.write_text(SCENARIO)
    spec = load(scenario)
    run = prepare(spec)
    controller = run.controller
    assert isinstance(controller, FMUController)
    seen: list[tuple[float, ControllerInputs, ControllerInputs]] = []
    ref = np.asarray(run.settings.ref_p, dtype=float)

    def observe(s: StepSample) -> None:
        y = s.plant
        expected = ControllerInputs(
            top_p=y.top_p,
            top_q=y.top_q,
            top_v=y.top_v,
            top_omega=y.top_omega,
            base_p=y.base_p,
            base_q=y.base_q,
            base_v=y.base_v,
            base_omega=y.base_omega,
            base_a=y.base_a,
            base_omega_dot=y.base_omega_dot,
            ref_p=ref,
        )
        seen.append((s.t, expected, controller.held_inputs()))

    result = run_cosimulation(run.plant, controller, run.settings, observer=observe)
    assert result.completed and len(seen) == run.settings.steps
    tilted = moving = 0
    for t, expected, held in seen:
        for g in INPUTS:
            np.testing.assert_allclose(getattr(held, g.attr), getattr(expected, g.attr), rtol=0, atol=1e-15, err_msg=f"{g.name} at t = {t}")
        pose = sample(spec.base_motion, np.array([t]))[0]
        np.testing.assert_allclose(held.base_p, pose[0:3], rtol=0, atol=1e-12, err_msg=f"base.p at t = {t}")
        np.testing.assert_allclose(held.base_q, pose[3:7], rtol=0, atol=1e-12, err_msg=f"base.q at t = {t}")
        if abs(held.base_q[1]) > 1e-3 and abs(held.base_q[2]) > 1e-3 and abs(held.base_q[3]) > 1e-3:
            tilted += 1
        moving += bool(min(np.linalg.norm(held.base_v), np.linalg.norm(held.base_a)) > 1e-5 and np.linalg.norm(held.base_omega) > 1e-3)
    assert tilted > len(seen) // 2 and moving > len(seen) // 2  # most samples on a deck tilted about all three axes, moving
