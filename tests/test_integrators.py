"""One integrator description (model/integrators.py) and the plant's integer time grid (model/base_nodes.py)."""

from __future__ import annotations

import numpy as np
import pytest

from model.base_motion import PaperWaves
from model.integrators import TABLEAUX, Tableau
from model.multibody import MultibodyPlant
from model.parameters import StewartParameters
from model.plant import PlantInputError

HEUN = Tableau([[0, 0], [1, 0]], [0.5, 0.5], [0, 1])
"""Heun's method: not one of the named methods, so it can only reach either loop as a tableau."""


@pytest.fixture(scope="module")
def params() -> StewartParameters:
    return StewartParameters()


def test_bad_tableaux_are_refused() -> None:
    with pytest.raises(ValueError, match="s x s"):
        Tableau([[0, 0]], [1], [0])
    with pytest.raises(ValueError, match="strictly lower triangular"):
        Tableau([[0.5, 0], [0.5, 0]], [0.5, 0.5], [0.5, 0.5])
    with pytest.raises(ValueError, match="inconsistent"):
        Tableau([[0, 0], [0.5, 0]], [0.5, 0.6], [0, 0.5])
    for method in TABLEAUX.values():  # the named ones pass the same checks
        assert method.A.shape == (method.stages, method.stages)


def test_bad_integrator_is_named(params: StewartParameters) -> None:
    with pytest.raises(PlantInputError, match="integrator"):
        MultibodyPlant(params, integrator="rk45")


def test_a_tableau_given_directly_runs_the_same_in_both_loops(params: StewartParameters) -> None:
    waves = PaperWaves(sigma_p=params.sigma_p, ramp_time=0.2)
    fast, slow = (MultibodyPlant(params, waves, t0=0.1, integrator=HEUN, substep=5e-3, backend=b) for b in ("compiled", "python"))
    f0 = slow.holding_forces()
    for k in range(20):
        out = slow.outputs()
        forces = f0 - 300.0 * (out.leg_lengths - params.home_leg_lengths) - 5.0 * out.leg_rates + np.sin(np.arange(6) + k)
        fast.step(forces, 0.01)
        slow.step(forces, 0.01)
    assert np.abs(slow.v).max() > 1e-3
    np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.v, slow.v, rtol=0, atol=1e-10)


@pytest.mark.parametrize(("name", "order"), [("rk2", 2), ("rk3", 3), ("rk4", 4)])
def test_each_tableau_converges_at_its_order(params: StewartParameters, name: str, order: int) -> None:
    """Free legs (held forces plus a push) over the waves for 0.2 s: halving the substep divides the error by ~2^order.

    The Baumgarte rate is held fixed (it scales with the substep by default, which would change the equations)."""
    waves = PaperWaves(sigma_p=params.sigma_p)

    def end(method: str, substep: float) -> np.ndarray:
        plant = MultibodyPlant(params, waves, t0=1.0, integrator=method, substep=substep, baumgarte_rate=20.0, end_stops=False)
        f = plant.holding_forces() + np.array([3.0, -2.0, 1.0, 0.5, -1.0, 2.0])
        for _ in range(20):
            plant.step(f, 0.01)
        return plant.outputs().top_p

    reference = end("rk4", 1e-2 / 32)
    errors = [np.linalg.norm(end(name, 1e-2 / m) - reference) for m in (2, 4)]
    assert errors[0] / errors[1] > 2 ** (order - 0.5)


def test_time_is_counted_not_accumulated(params: StewartParameters) -> None:
    """t = t0 + k H exactly after k steps (a float sum drifts from it), re-based when H changes; the base at t is the base
    motion's at that t."""
    waves = PaperWaves(sigma_p=params.sigma_p, ramp_time=0.5)
    plant = MultibodyPlant(params, waves, t0=0.1)
    H, k = 0.01, 1000
    accumulated = 0.1
    forces = plant.holding_forces()
    for _ in range(k):
        plant.step(forces, H)
        accumulated += H
    assert plant.t == 0.1 + k * H and plant.steps == k
    assert accumulated != plant.t  # what a float sum would have given
    out = plant.outputs()
    np.testing.assert_allclose(out.base_p, waves(plant.t).p, rtol=0, atol=1e-15)  # vectorised vs scalar evaluation
    plant.step(forces, 0.005)
    plant.step(forces, 0.005)
    assert plant.t == (0.1 + k * H) + 2 * 0.005 and plant.steps == 2
    np.testing.assert_allclose(plant.outputs().base_q, waves(plant.t).q, rtol=0, atol=1e-15)


def test_the_grids_base_twists_are_the_rows_own_bit_for_bit(params: StewartParameters) -> None:
    """The outputs' base twist and acceleration, evaluated for a batch of steps at once, equal the per-row formula bit for
    bit (across a batch boundary, on a rolling, heaving base), and a rotation into the base frame within rounding."""
    from model.base_nodes import BATCH_STEPS, NodeGrid, base_part, body_vector
    from model.integrators import tableau
    from model.kinematics import quat_to_rot

    grid = NodeGrid(PaperWaves(sigma_p=params.sigma_p), params, tableau("rk3"), 0.37, 0.01, 2)
    for k in (0, 1, BATCH_STEPS - 1, BATCH_STEPS, 3 * BATCH_STEPS + 17):
        row, base = grid.start(k), grid.start_base(k)
        assert base.tobytes() == base_part(row).tobytes()
        twist = base[:6]
        assert twist[:3].tobytes() == row[7:10].tobytes()
        assert twist[3:].tobytes() == body_vector(row[3:7], row[10:13]).tobytes()
        assert base[6:9].tobytes() == row[13:16].tobytes()
        assert base[9:].tobytes() == body_vector(row[3:7], row[16:19]).tobytes()
        assert np.allclose(twist[3:], quat_to_rot(row[3:7]).T @ row[10:13], rtol=0, atol=1e-15)
        assert np.allclose(base[9:], quat_to_rot(row[3:7]).T @ row[16:19], rtol=0, atol=1e-15)
        assert np.linalg.norm(row[10:13]) > 1e-4 or k == 0  # a base that turns: the rotation is not the identity


def test_the_grids_rows_are_each_instants_own_bit_for_bit(params: StewartParameters) -> None:
    """The grid evaluates each distinct instant of a batch once (a substep's end is the next one's start; RK3's last stage
    is at the end): every row equals the base motion evaluated at its own instant alone, across batch boundaries, for a
    method whose stages fall inside the substep (RK4) too."""
    from model.base_nodes import BATCH_STEPS, NodeGrid, node_row
    from model.integrators import tableau

    motion = PaperWaves(sigma_p=params.sigma_p)
    for method, n in (("rk3", 2), ("rk4", 1)):
        grid = NodeGrid(motion, params, tableau(method), 0.37, 0.01, n)
        for k in (0, 1, BATCH_STEPS - 1, BATCH_STEPS, 3 * BATCH_STEPS + 17):
            instants = grid.t0 + (k + grid.fractions) * grid.H
            for row, t in zip(grid.block(k), instants.tolist(), strict=True):
                assert row.tobytes() == node_row(motion, params, t).tobytes(), (method, k, t)
