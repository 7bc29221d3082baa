"""The compiled plant stepped in place (model/compiled_run.py) against the copy-in/copy-out route it replaces, bit for bit:
the same mechanism on a second stepper advanced by advance() from the plant's own state each step, its outputs vector
built by model.compiled_outputs.fill_outputs (the base part from the grid's start of the next step), across a batch
boundary of the node grid and through a change of the step."""

from __future__ import annotations

import numpy as np
import pytest

from model.base_motion import PaperWaves
from model.base_nodes import BATCH_STEPS, NodeGrid
from model.bench import SERVO_GAINS, pd_forces
from model.compiled_outputs import fill_outputs
from model.multibody import MultibodyPlant
from model.parameters import StewartParameters
from model.plant import PlantDivergedError, split_step


@pytest.fixture(scope="module")
def params() -> StewartParameters:
    return StewartParameters()


def test_in_place_steps_equal_the_copying_route_bit_for_bit(params: StewartParameters) -> None:
    motion = PaperWaves(sigma_p=params.sigma_p, ramp_time=0.5)
    plant = MultibodyPlant(params, motion, t0=0.3, substep=0.005, backend="compiled")
    twin = MultibodyPlant(params, motion, t0=0.3, substep=0.005, backend="compiled").compiled_stepper  # only advance() of it
    assert twin is not None
    rng = np.random.default_rng(3)
    hold, grid, k0 = plant.holding_forces(), None, 0
    for k in range(BATCH_STEPS + 30):
        H = 0.01 if k < BATCH_STEPS + 10 else 0.02  # a new grid after the batch boundary
        if grid is None or H != grid.H:
            grid, k0 = NodeGrid(motion, params, plant.method, plant.t, H, split_step(H, plant.substep)[0]), k
        # off the end stops (the plant redoes such a step); no outputs() before the first step (it would evaluate there,
        # which the step then reuses, a solve the twin makes afresh: the same to rounding only)
        servo = hold if k == 0 else pd_forces(params, plant.outputs(), hold, SERVO_GAINS["multibody"])
        forces = servo + rng.normal(0.0, 2.0, 6)
        q, v = plant.q, plant.v
        plant.step(forces, H)
        q_end, v_end, _, out, _ = twin.advance(q, v, forces, H / grid.n, grid.n, grid.block(k - k0))
        expected = fill_outputs(grid.time(k - k0 + 1), out, grid.start_base(k - k0 + 1), np.zeros(7)).vector()
        np.testing.assert_array_equal(plant.outputs().vector(), expected, err_msg=f"step {k}")
        np.testing.assert_array_equal(plant.q, q_end)
        np.testing.assert_array_equal(plant.v, v_end)


def test_state_arrays_outlive_the_next_step_and_an_advance_on_the_stepper_does_not_move_the_plant(params: StewartParameters) -> None:
    plant = MultibodyPlant(params, PaperWaves(sigma_p=params.sigma_p, ramp_time=0.2), backend="compiled")
    forces = plant.holding_forces()
    plant.step(forces, 0.01)
    q1 = plant.q
    kept = q1.copy()
    plant.step(forces + 3.0, 0.01)
    assert np.array_equal(q1, kept) and not np.array_equal(plant.q, kept)  # the old array is not the stepper's buffer
    q2, v2 = plant.q.copy(), plant.v.copy()
    stepper = plant.compiled_stepper
    assert stepper is not None
    stepper.advance(q1, plant.v, forces, 0.01, 1, np.tile(plant.node().row, (stepper.stages + 1, 1)))  # writes its buffers
    np.testing.assert_array_equal(plant.q, q2)
    twin = MultibodyPlant(params, PaperWaves(sigma_p=params.sigma_p, ramp_time=0.2), backend="compiled")
    for f in (forces, forces + 3.0, forces - 2.0):
        twin.step(f, 0.01)
    plant.step(forces - 2.0, 0.01)  # from q2, v2 (reloaded), as the twin
    # to rounding: the plant's first stage is a fresh solve (the stepper's last evaluation was the foreign advance's), the
    # twin's reuses its end evaluation
    np.testing.assert_allclose(plant.q, twin.q, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(plant.outputs().vector(), twin.outputs().vector(), rtol=1e-10, atol=1e-12)
    assert not np.array_equal(plant.v, v2)


def test_a_failed_in_place_step_keeps_the_state_and_the_plant_goes_on_from_it(params: StewartParameters) -> None:
    motion = PaperWaves(sigma_p=params.sigma_p, ramp_time=0.2)
    plant, twin = (MultibodyPlant(params, motion, backend="compiled") for _ in range(2))
    forces = plant.holding_forces()
    plant.step(forces, 0.01)
    plant.outputs()  # the state stays in the stepper (not read before the failing step)
    with pytest.raises(PlantDivergedError):
        plant.step(np.full(6, 1e300), 0.01)
    assert plant.steps == 1
    plant.step(forces, 0.01)  # goes on from the kept state, as a plant that never failed
    for _ in range(2):
        twin.step(forces, 0.01)
    np.testing.assert_allclose(plant.q, twin.q, rtol=1e-12, atol=1e-15)  # to rounding: a fresh first solve after the failure
    np.testing.assert_allclose(plant.outputs().vector(), twin.outputs().vector(), rtol=1e-10, atol=1e-12)
