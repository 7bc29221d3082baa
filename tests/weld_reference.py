"""The reference trajectories of the old formulation (base held by a 6-row weld), and the run that makes them.

``tests/data/weld_reference.npz`` was recorded by :func:`record` with the plant of commit 3287d01 (the base a free-flyer
held to the deck by a 6D constraint, nv = 30, 24 constraint rows); ``tests/test_prescribed_base.py`` runs the same
closed loop on today's plant (prescribed base without constraint rows) and compares. Rerun with
``python tests/weld_reference.py`` only to record a new reference on purpose (it overwrites the file).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from model.base_motion import PaperWaves
from model.multibody import MultibodyPlant
from model.parameters import StewartParameters

PATH = Path(__file__).with_name("data") / "weld_reference.npz"
SECONDS, H, T0 = 5.0, 0.01, 1.0
CASES = {"rk4_1ms": {"integrator": "rk4", "substep": 1e-3}, "defaults": {}}
"""the runs recorded: RK4 at 1 ms substeps, and the plant's default integrator and substep."""
QUANTITIES = ("top_p", "top_q", "leg_lengths", "deck_wrench", "energy")


def parameters() -> StewartParameters:
    """The default mechanism with a 6.5 kg offset payload ramped over 2 s (the top's inertia changes during the run)."""
    return StewartParameters().with_updates({"payload": {"mass": 6.5, "ramp_time": 2.0, "offset": (0.01, -0.02, 0.03)}})


def run(plant: MultibodyPlant, params: StewartParameters) -> dict[str, np.ndarray]:
    """5 s of 10 ms steps of legs servoed to their home lengths over the paper's waves, plus a force that changes every step;
    the outputs after every step."""
    f0 = plant.holding_forces()
    series: dict[str, list] = {name: [] for name in QUANTITIES}
    for k in range(round(SECONDS / H)):
        out = plant.outputs()
        forces = f0 - 2000.0 * (out.leg_lengths - params.home_leg_lengths) - 15.0 * out.leg_rates + 2.0 * np.sin(np.arange(6) + 0.1 * k)
        plant.step(forces, H)
        out = plant.outputs()
        for name in QUANTITIES:
            series[name].append(getattr(out, name))
    return {name: np.array(values) for name, values in series.items()}


def plant_for(case: str, params: StewartParameters, **kw) -> MultibodyPlant:
    return MultibodyPlant(params, PaperWaves(sigma_p=params.sigma_p, ramp_time=0.5), t0=T0, **CASES[case], **kw)


def record() -> None:
    params = parameters()
    arrays = {f"{case}/{name}": x for case in CASES for name, x in run(plant_for(case, params), params).items()}
    np.savez_compressed(PATH, **arrays)


if __name__ == "__main__":
    record()
