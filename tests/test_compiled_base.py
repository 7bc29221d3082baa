"""The paper's waves evaluated by the compiled stepper (model/cpp/stepper_base.hpp) against the numpy evaluation the node
grid makes (model/base_nodes.py: NodeGrid, model/base_motion.py: PaperWaves.sample), bit for bit: every node row, the
base's twist and acceleration at each step's end and the end's time, over runs through the waves' start, their ramp,
the payload's ramp and batch boundaries, for every option of the waves (ramp or none, frequency drift, extra tones,
offset, start) and of the payload (none, at once, ramped); and a plant stepped on them against the same plant on the
numpy rows. Then the forces' check on that path: a bad force is an error that changes nothing."""

from __future__ import annotations

import numpy as np
import pytest

from model.base_motion import PaperWaves
from model.base_nodes import BATCH_STEPS, NodeGrid
from model.bench import SERVO_GAINS, pd_forces
from model.compiled_run import InPlaceStepper
from model.multibody import MultibodyPlant
from model.parameters import StewartParameters
from model.plant import PlantInputError, split_step

MAIN_JOB = {"translation_amplitude": (0.0, 0.0, 0.005), "rotation_amplitude": (0.125, 0.25, 0.1), "start": 40.0, "ramp_time": 5.0}
"""the main job's waves (cosim/scenarios/paper_controlled_multibody.yaml); its payload: 6.5 kg ramped in over 30 s."""


class NumpyWaves(PaperWaves):
    """The paper's waves, which the compiled stepper leaves to the node grid (not exactly a PaperWaves)."""


def _check_rows(params: StewartParameters, motion: PaperWaves, steps: range, t0: float = 0.0, H: float = 0.01, **kw: object) -> None:
    plant = MultibodyPlant(params, motion, backend="compiled", **kw)
    stepper = plant.compiled_stepper
    assert isinstance(stepper, InPlaceStepper)
    grid = NodeGrid(motion, params, plant.method, t0, H, split_step(H, plant.substep)[0])
    stepper.bind(grid)
    assert stepper.waves is grid
    for k in steps:
        rows, base, t_end = stepper.wave_rows(k)
        _, times, bases = grid.run_batch(k)
        expected = grid.block(k).reshape(rows.shape)
        assert rows.tobytes() == expected.tobytes(), f"step {k}: rows differ at {np.argwhere(rows != expected)[:4].tolist()}"
        assert base.tobytes() == bases[k % BATCH_STEPS].tobytes(), f"step {k}: the base's twist and acceleration differ"
        assert t_end == times[k % BATCH_STEPS] == grid.time(k + 1), f"step {k}"


def test_the_main_jobs_waves_and_payload_ramp_are_the_numpy_rows_bit_for_bit() -> None:
    """The whole main job, 170 s of 10 ms steps (RK3: two distinct instants a step)."""
    params = StewartParameters().with_updates({"payload": {"mass": 6.5, "ramp_time": 30.0}})
    _check_rows(params, PaperWaves(sigma_p=params.sigma_p, **MAIN_JOB), range(17000))


@pytest.mark.parametrize(
    ("waves", "payload", "grid"),
    [
        ({"ramp_time": 0.0}, {"mass": 0.0}, {}),
        ({"ramp_time": 0.7, "start": 0.3}, {"mass": 2.0, "ramp_time": 0.0}, {"t0": 0.05}),
        ({"frequency_drift": (0.8, 1.3), "drift_time": 1.5}, {"mass": 6.5, "ramp_time": 0.9}, {"integrator": "rk4", "substep": 2.5e-3}),
        (
            {"tones": ((2, 0.002, 3.1), (4, 0.01, 0.7), (4, 0.003, 5.0)), "position_offset": (0.001, -0.002, 0.3), "ramp_time": 0.4},
            {"mass": 1.0, "ramp_time": 0.5},
            {"integrator": "rk2", "substep": 5e-3, "t0": 0.123, "H": 0.02},
        ),
        ({"sigma_p": 2.3, "start": -0.5, "ramp_time": 1.1, "rotation_ratio": (0.3, 1.7, 0.9)}, {"mass": 3.0, "ramp_time": 0.2}, {}),
    ],
)
def test_every_option_of_the_waves_and_the_payload_gives_the_numpy_rows_bit_for_bit(
    waves: dict[str, object], payload: dict[str, float], grid: dict[str, float | str]
) -> None:
    """Through the start and the ramps (and the drift's end), across a batch boundary, on grids of other methods and steps."""
    params = StewartParameters().with_updates({"payload": payload})
    motion = PaperWaves(**{"sigma_p": params.sigma_p, **waves})
    plant = {name: value for name, value in grid.items() if name not in ("t0", "H")}
    _check_rows(params, motion, range(2 * BATCH_STEPS + 17), float(grid.get("t0", 0.0)), float(grid.get("H", 0.01)), **plant)


def _servoed_run(params: StewartParameters, motion: PaperWaves, steps: int) -> tuple[np.ndarray, MultibodyPlant]:
    """The outputs of every step of a plant with servoed legs (through the end stops with the payload), one row each."""
    plant = MultibodyPlant(params, motion, t0=0.2, backend="compiled")
    hold, rows = plant.holding_forces(), []
    for k in range(steps):
        out = plant.outputs()
        rows.append(out.vector().copy())
        plant.step(pd_forces(params, out, hold, SERVO_GAINS["multibody"]) + 10.0 * np.sin(0.3 * k + np.arange(6)), 0.01)
    return np.array(rows), plant


def test_a_plant_on_the_compiled_waves_equals_one_on_the_numpy_rows_bit_for_bit() -> None:
    """The compiled waves' plant takes the in-place step with its base evaluated in the C++ call (its stepper bound to
    them); the twin, on the same waves as another type, takes the node grid's numpy rows: every output the same bits,
    through the end stops (a step redone substep by substep) and a batch boundary."""
    params = StewartParameters().with_updates({"payload": {"mass": 6.5, "ramp_time": 0.5}})
    kw = {"sigma_p": params.sigma_p, "start": 0.3, "ramp_time": 0.4, "tones": ((3, 0.02, 2.5),)}
    compiled, plant = _servoed_run(params, PaperWaves(**kw), BATCH_STEPS + 40)
    numpy_rows, twin = _servoed_run(params, NumpyWaves(**kw), BATCH_STEPS + 40)
    assert plant.compiled_stepper is not None and plant.compiled_stepper.waves is not None
    assert twin.compiled_stepper is not None and twin.compiled_stepper.waves is None
    assert plant.outputs().end_stop_hits > 0  # the redo path was taken
    assert compiled.tobytes() == numpy_rows.tobytes()
    assert plant.q.tobytes() == twin.q.tobytes() and plant.v.tobytes() == twin.v.tobytes()


@pytest.mark.parametrize("bad", [np.array([0.0, 1.0, np.nan, 0.0, 0.0, 0.0]), np.full(6, np.inf), np.zeros(5), np.zeros((1, 6)), 3.0])
def test_a_bad_force_on_the_in_place_step_is_named_and_changes_nothing(bad: object) -> None:
    params = StewartParameters()
    motion = PaperWaves(sigma_p=params.sigma_p, ramp_time=0.2)
    plant, twin = (MultibodyPlant(params, motion, backend="compiled") for _ in range(2))
    forces = plant.holding_forces()
    for p in (plant, twin):
        p.step(forces, 0.01)
        p.outputs()
    stepper = plant.compiled_stepper
    assert stepper is not None and stepper.waves is not None and stepper.in_place  # the next step takes the C++ waves' path
    with pytest.raises(PlantInputError, match="forces"):
        plant.step(bad, 0.01)
    assert plant.steps == 1
    assert plant.outputs().vector().tobytes() == twin.outputs().vector().tobytes()
    for p in (plant, twin):
        p.step(forces + 1.0, 0.01)
    assert plant.outputs().vector().tobytes() == twin.outputs().vector().tobytes()
