"""The compiled integration loop (model/cpp/stepper.cpp) against the Python reference loop (model/integrators.py).

Two implementations of the same stages on the same Pinocchio model: they must agree step by step to
rounding, in every integrator, with several substeps per step, with a payload ramp, waves and forces
that change every step, with locked legs and after releasing them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from model import backend as backend_choice
from model import compiled_stepper
from model.base_motion import PaperWaves, StillBase
from model.compiled_stepper import CompiledStepperError
from model.multibody import MultibodyPlant
from model.parameters import StewartParameters
from model.plant import PlantDivergedError, PlantInputError


@pytest.fixture(scope="module")
def params() -> StewartParameters:
    return StewartParameters().with_updates({"payload": {"mass": 6.5, "ramp_time": 0.3, "offset": (0.01, -0.02, 0.03)}})


def _pair(params: StewartParameters, **kw) -> tuple[MultibodyPlant, MultibodyPlant]:
    waves = PaperWaves(sigma_p=params.sigma_p, ramp_time=0.2)
    fast = MultibodyPlant(params, waves, t0=0.05, backend="compiled", **kw)
    slow = MultibodyPlant(params, waves, t0=0.05, backend="python", **kw)
    assert (fast.backend, slow.backend) == ("compiled", "python")
    return fast, slow


def _assert_same(fast: MultibodyPlant, slow: MultibodyPlant, scale_v: float) -> None:
    np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.v, slow.v, rtol=0, atol=1e-10 * max(scale_v, 1.0))


@pytest.mark.parametrize(("integrator", "substep"), [("rk3", 1e-2), ("rk4", 1e-2), ("rk4", 2.5e-3), ("rk2", 5e-3), ("euler", 2e-3)])
def test_compiled_steps_equal_python_steps(params: StewartParameters, integrator: str, substep: float) -> None:
    """Servoed legs over waves and a payload ramp (new forces every step): states and outputs agree at every step.

    Explicit Euler's first-order error leaves legs resting on their stops, where each substep decides on a hair whether a
    leg is past its stop (a contact is discontinuous): rounding-level differences of the two loops then become a stop one
    substep earlier or later. Its case runs with the stops only counted; the other methods' cases go through stops.
    """
    stops = {"end_stops": False} if integrator == "euler" else {}
    fast, slow = _pair(params, integrator=integrator, substep=substep, **stops)
    f0 = slow.holding_forces()
    moved = 0.0
    for k in range(40):
        of, os_ = fast.outputs(), slow.outputs()
        np.testing.assert_allclose(of.deck_wrench, os_.deck_wrench, rtol=0, atol=1e-9 * np.abs(os_.deck_wrench).max())
        assert of.energy == pytest.approx(os_.energy, rel=1e-12, abs=1e-12)
        assert of.closure_residual == pytest.approx(os_.closure_residual, rel=1e-6, abs=1e-15)
        assert of.jacobian_cond == pytest.approx(os_.jacobian_cond, rel=1e-10)  # C++ (eigenvalues of J^T J) vs LAPACK's SVD
        rates_atol = 1e-10 * max(float(np.abs(slow.v).max()), 1.0)  # what _assert_same holds the velocity state to
        for name in ("top_p", "top_q", "base_p", "base_q", "leg_lengths"):  # C++ vs Python too
            np.testing.assert_allclose(getattr(of, name), getattr(os_, name), rtol=0, atol=1e-11, err_msg=name)
        for name in ("top_v", "top_omega", "leg_rates"):
            np.testing.assert_allclose(getattr(of, name), getattr(os_, name), rtol=0, atol=rates_atol, err_msg=name)
        forces = f0 - 300.0 * (os_.leg_lengths - params.home_leg_lengths) - 5.0 * os_.leg_rates + 2.0 * np.sin(np.arange(6) + k)
        fast.step(forces, 0.01)
        slow.step(forces, 0.01)
        moved = max(moved, float(np.abs(slow.outputs().top_v).max()))
        _assert_same(fast, slow, float(np.abs(slow.v).max()))
    assert moved > 1e-3  # the comparison saw motion, not a mechanism at rest
    assert fast.t == slow.t == pytest.approx(0.05 + 40 * 0.01, abs=1e-12)
    assert fast.outputs().end_stop_hits == slow.outputs().end_stop_hits


def test_compiled_locked_legs_equal_python(params: StewartParameters) -> None:
    """The paper's baseline (reduced model, legs locked) and the release back to the full model agree too."""
    fast, slow = _pair(params)
    for plant in (fast, slow):
        plant.lock_legs(params.home_leg_lengths + 0.004 * np.array([1, -1, 1, -1, 1, -1]))
    for _ in range(60):
        of, os_ = fast.outputs(), slow.outputs()
        assert of.energy == pytest.approx(os_.energy, rel=1e-11)  # reduced model (compiled) vs full model (Python)
        np.testing.assert_allclose(of.deck_wrench, os_.deck_wrench, rtol=0, atol=1e-9 * np.abs(os_.deck_wrench).max())
        fast.step(np.zeros(6), 0.01)
        slow.step(np.zeros(6), 0.01)
        _assert_same(fast, slow, float(np.abs(slow.v).max()))
    for plant in (fast, slow):
        plant.lock_legs(None)
    # the same state, now force-controlled (zero forces): the last step's evaluation (reduced model) must not be reused
    np.testing.assert_allclose(fast.outputs().deck_wrench, slow.outputs().deck_wrench, rtol=1e-9)
    f = slow.holding_forces()
    for _ in range(10):
        fast.step(f, 0.01)
        slow.step(f, 0.01)
    _assert_same(fast, slow, float(np.abs(slow.v).max()))


def test_reused_solve_is_exact_in_the_compiled_stepper(params: StewartParameters) -> None:
    """Reading outputs() before a step (whose solve the step reuses, corrected for the new forces) changes nothing."""
    waves = PaperWaves(sigma_p=params.sigma_p, ramp_time=0.2)
    read, unread = (MultibodyPlant(params, waves, t0=0.5, backend="compiled") for _ in range(2))
    f0 = read.holding_forces()
    for k in range(20):
        forces = f0 + np.sin(np.arange(6) + k)
        read.outputs()
        read.step(forces, 0.01)
        unread.step(forces, 0.01)
    assert np.linalg.norm(read.v) > 1e-3
    np.testing.assert_allclose(read.q, unread.q, rtol=0, atol=1e-13)
    np.testing.assert_allclose(read.v, unread.v, rtol=0, atol=1e-11)


def test_an_evaluation_does_not_depend_on_the_steppers_earlier_work(params: StewartParameters) -> None:
    """The stepper's evaluation reuses work inside itself (the deck wrench's RNEA runs on what the solve's RNEA left at the
    same state; the closures' Jacobians keep their zero columns; the Cholesky factors overwrite their matrices): at a
    state, after other evaluations and steps, it gives a fresh stepper's numbers bit for bit."""
    waves = PaperWaves(sigma_p=params.sigma_p, ramp_time=0.2)
    used, fresh = (MultibodyPlant(params, waves, t0=0.5, backend="compiled") for _ in range(2))
    f0 = used.holding_forces()
    start = (used.q.copy(), used.v.copy(), used.node().row.copy())
    for k in range(10):
        used.step(f0 + np.sin(np.arange(6) + k), 0.01)
    state, forces = (used.q.copy(), used.v.copy(), used.node().row.copy()), f0 + np.cos(np.arange(6))
    stepper, other = used.compiled_stepper, fresh.compiled_stepper
    assert stepper is not None and other is not None
    stepper.evaluate(start[0], start[1], f0, start[2])  # somewhere else first
    again = stepper.evaluate(state[0], state[1], forces, state[2])
    first = other.evaluate(state[0], state[1], forces, state[2])
    assert np.abs(first[compiled_stepper.WRENCH]).max() > 1.0  # the deck carries the platform's weight
    assert np.array_equal(again, first)


def test_backend_choice_and_errors(params: StewartParameters, monkeypatch: pytest.MonkeyPatch) -> None:
    def spring(t: float, lengths: np.ndarray, rates: np.ndarray) -> np.ndarray:
        return np.zeros(6)

    assert MultibodyPlant(params, StillBase()).backend == "compiled"
    assert MultibodyPlant(params, StillBase(), leg_force_hook=spring).backend == "python"  # a Python callable per evaluation
    with pytest.raises(PlantInputError, match="backend"):
        MultibodyPlant(params, StillBase(), backend="fortran")
    with pytest.raises(PlantInputError, match="leg_force_hook"):
        MultibodyPlant(params, StillBase(), backend="compiled", leg_force_hook=spring)

    def unavailable() -> None:
        raise CompiledStepperError("no C++ compiler found (tried c++): install g++, or set CXX")

    monkeypatch.setattr(backend_choice, "load_library", unavailable)
    with pytest.warns(UserWarning, match="no C\\+\\+ compiler"):
        assert MultibodyPlant(params, StillBase()).backend == "python"
    with pytest.raises(CompiledStepperError, match="compiler"):
        MultibodyPlant(params, StillBase(), backend="compiled")


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_a_diverging_state_is_an_error_not_nans(params: StewartParameters, backend: str) -> None:
    """Forces far beyond anything the mechanism can take blow the state up: both backends say so and keep the last state."""
    plant = MultibodyPlant(params, StillBase(), backend=backend)
    with pytest.raises(PlantDivergedError, match="non-finite"):
        for _ in range(200):
            last = plant.q.copy(), plant.v.copy(), plant.t
            plant.step(np.full(6, 1e300), 0.01)
    np.testing.assert_array_equal(plant.q, last[0])
    np.testing.assert_array_equal(plant.v, last[1])
    assert plant.t == last[2]


def test_a_compile_error_names_the_compiler_message_and_leaves_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    bad = tmp_path / "bad.cpp"
    bad.write_text("int main( {\n")
    monkeypatch.setattr(compiled_stepper, "SOURCE", bad)
    monkeypatch.setenv("STEWART_CACHE_DIR", str(tmp_path / "cache"))  # nothing of this test reaches the user's cache
    with pytest.raises(CompiledStepperError, match=r"compiling .*bad\.cpp failed.*\n.*error"):
        compiled_stepper._compile(tmp_path / "build" / "stepper-x.so")
    assert list((tmp_path / "build").iterdir()) == []  # no library, no partial file


def test_a_missing_compiler_is_named(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CXX", "no-such-compiler-xyz")
    with pytest.raises(CompiledStepperError, match=r"no-such-compiler-xyz.*install g\+\+"):
        compiled_stepper._command(Path("out.so"))


def test_outputs_outlive_the_next_step_and_the_steppers_buffers_are_read_only(params: StewartParameters) -> None:
    """advance() hands out its own buffers (no copy a step): an outputs() read before a step keeps its values after it,
    the buffers cannot be written through what advance() returns, and the limit counts every stage but the reused one."""
    plant = MultibodyPlant(params, PaperWaves(sigma_p=params.sigma_p, ramp_time=0.2), t0=0.5, backend="compiled")
    forces = plant.holding_forces()
    plant.step(forces, 0.01)
    before = plant.outputs()
    kept = {name: np.array(getattr(before, name)) for name in ("top_p", "top_q", "deck_wrench", "leg_lengths", "base_omega")}
    plant.step(forces + 5.0, 0.01)
    after = plant.outputs()
    assert not np.array_equal(after.leg_lengths, kept["leg_lengths"])  # the step moved the legs
    for name, value in kept.items():
        assert np.array_equal(getattr(before, name), value), name
    stepper = plant.compiled_stepper
    assert stepper is not None
    rows = np.tile(plant.node().row, (stepper.stages + 1, 1))
    _, _, lengths, out, _ = stepper.advance(plant.q, plant.v, forces, 0.01, 1, rows)
    for view in (lengths, out):
        with pytest.raises(ValueError, match="read-only"):
            view[0] = 0.0
    assert stepper.limit({"derivative": 2.0, "evaluate": 5.0}, 1) == (stepper.stages - 1, 2.0 * (stepper.stages - 1) + 5.0)
    assert stepper.limit({"derivative": 2.0, "evaluate": 5.0}, 3)[0] == 3 * stepper.stages - 1
