"""The prescribed base without weld rows (model/mechanism.py) against the old formulation, the base held by a 6-row weld.

The reference trajectories (tests/data/weld_reference.npz, recorded by tests/weld_reference.py with the plant of commit
3287d01: nv = 30, 24 constraint rows) and today's plant (nv = 24, 18 closure rows, the moving frame as a generalised
force) run the same closed loop over the paper's waves with a payload ramp: the same trajectory to 1e-9 m over 5 s at
RK4 with 1 ms substeps, and to 2e-7 m at the defaults (there the two differ by their Runge-Kutta truncation errors: the
top's free-flyer is integrated in the world in one and relative to the base in the other).
"""

from __future__ import annotations

import numpy as np
import pytest
import weld_reference as ref

TOLERANCES = {"rk4_1ms": 1e-9, "defaults": 2e-7}
"""[m] on the top's position and the leg lengths, per case."""


@pytest.fixture(scope="module")
def reference() -> dict[str, np.ndarray]:
    with np.load(ref.PATH) as data:
        return dict(data)


@pytest.mark.parametrize("case", list(ref.CASES))
def test_same_trajectory_as_the_weld_formulation(case: str, reference: dict[str, np.ndarray]) -> None:
    params = ref.parameters()
    plant = ref.plant_for(case, params, backend="compiled")
    assert plant.mechanism.fixed.nv == 24 and plant.mechanism.n_rows == 18
    got = ref.run(plant, params)
    tol = TOLERANCES[case]
    moved = np.abs(reference[f"{case}/top_p"] - reference[f"{case}/top_p"][0]).max()
    assert moved > 0.05  # the base carried the top far: the moving frame's terms matter
    np.testing.assert_allclose(got["top_p"], reference[f"{case}/top_p"], rtol=0, atol=tol)
    np.testing.assert_allclose(got["leg_lengths"], reference[f"{case}/leg_lengths"], rtol=0, atol=tol)
    np.testing.assert_allclose(got["top_q"], reference[f"{case}/top_q"], rtol=0, atol=10 * tol)  # [1] ~ rad / 2 over a 0.2 m top
    wrench = reference[f"{case}/deck_wrench"]
    np.testing.assert_allclose(got["deck_wrench"], wrench, rtol=0, atol=1e3 * tol * np.abs(wrench).max())
    energy = reference[f"{case}/energy"]
    np.testing.assert_allclose(got["energy"], energy, rtol=0, atol=1e3 * tol * np.abs(energy).max())


def test_the_python_loop_gives_the_same_trajectory(reference: dict[str, np.ndarray]) -> None:
    """The plain Python reference loop, same formulation, at the defaults."""
    params = ref.parameters()
    got = ref.run(ref.plant_for("defaults", params, backend="python"), params)
    np.testing.assert_allclose(got["top_p"], reference["defaults/top_p"], rtol=0, atol=TOLERANCES["defaults"])
