"""The multibody plant's outputs vector (:data:`model.signals.PLANT_FIELDS`) filled from the compiled stepper's end
evaluation (:meth:`model.compiled_stepper.CompiledStepper.evaluate`'s order) by a few slice copies, no per-field objects.

The evaluation gives the top and base poses, then the deck wrench, closure gap, energy, cond(J_T) and the actuators'
lengths and rates, each run in the plant vector's own order (checked at import, so a reordered table fails here rather
than mislabels a column); the base's twist and acceleration come from the node grid, the time and the end-stop part
from the plant.
"""

from __future__ import annotations

import numpy as np

from model import compiled_stepper as cs
from model.signals import PLANT_FIELDS, PlantOutputs

__all__ = ["fill_outputs"]


def _run(first: str, last: str) -> slice:
    """The plant vector's part from field ``first`` to field ``last`` (both included)."""
    layout = PlantOutputs.LAYOUT
    return slice(layout[first].start, layout[last].stop)


POSES, EVAL_POSES = _run("top_p", "base_q"), slice(cs.POSE[0].start, cs.POSE[-1].stop)
REST, EVAL_REST = _run("deck_wrench", "leg_rates"), slice(cs.WRENCH.start, cs.OUTPUT_SIZE + 12)
REST_SCALARS, EVAL_REST_SCALARS = _run("deck_wrench", "jacobian_cond"), slice(cs.WRENCH.start, cs.COND + 1)
BASE, LEGS, RATES = _run("base_v", "base_omega_dot"), _run("leg_lengths", "leg_lengths"), _run("leg_rates", "leg_rates")
STOPS = _run("end_stop", "end_stop_hits")
_NAMES = [n for n, _ in PLANT_FIELDS]
if (
    [PlantOutputs.LAYOUT[n].stop - PlantOutputs.LAYOUT[n].start for n in _NAMES[1:7]] != [x.stop - x.start for x in cs.POSE]
    or _NAMES[1:7] != ["top_p", "top_q", "top_v", "top_omega", "base_p", "base_q"]
    or _NAMES[_NAMES.index("deck_wrench") : _NAMES.index("leg_rates") + 1]
    != ["deck_wrench", "closure_residual", "energy", "jacobian_cond", "leg_lengths", "leg_rates"]
    or (cs.WRENCH.stop, cs.GAP + 1, cs.ENERGY + 1, cs.COND + 1) != (cs.GAP, cs.ENERGY, cs.COND, cs.OUTPUT_SIZE)
):
    raise ImportError("model.compiled_outputs: the compiled evaluation's order differs from model.signals.PLANT_FIELDS")


def fill_outputs(
    t: float, evaluation: np.ndarray, base: np.ndarray, stops: np.ndarray, legs: tuple[np.ndarray, np.ndarray] | None = None
) -> PlantOutputs:
    """The outputs at time ``t`` from an ``evaluation`` (free legs: its actuator lengths and rates; locked legs: ``legs``,
    lengths and rates), the base's twist and acceleration (12 numbers, :func:`model.base_nodes.base_part`) and the
    end-stop flags and count (7 numbers): one new vector."""
    y = np.empty(PlantOutputs.SIZE)
    y[0] = t
    y[POSES] = evaluation[EVAL_POSES]
    y[BASE] = base
    if legs is None:
        y[REST] = evaluation[EVAL_REST]
    else:
        y[REST_SCALARS] = evaluation[EVAL_REST_SCALARS]
        y[LEGS], y[RATES] = legs
    y[STOPS] = stops
    return PlantOutputs.of_vector(y)
