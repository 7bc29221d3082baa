"""Where the designed gains live: ``fmu/design/gains.json``.

``python -m fmu.synthesize`` writes the file from the default parameters: the translation gain
``K`` (Theorem 1) and, under ``configurations``, the rotation gains of each named controller
configuration (:data:`model.parameters.CONFIGURATIONS`). The FMU build, the Python reference
controller and the master read them through :func:`translation_gain` and :func:`rotation_gains`.
A translation gain given explicitly in ``params.controller.K`` takes precedence.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from fmu.design.rotation import SCHEDULE_NODES, RotationGains
from model.parameters import RESONATORS, StewartParameters

__all__ = ["GAINS_FILE", "GainsError", "load_gains_file", "rotation_gains", "rotation_gains_to_json", "translation_gain"]

GAINS_FILE = Path(__file__).with_name("gains.json")


class GainsError(RuntimeError):
    """The synthesis result is missing or malformed."""


def load_gains_file(path: Path = GAINS_FILE) -> dict[str, Any]:
    """The JSON written by ``python -m fmu.synthesize`` (``K`` is 3 x 21)."""
    try:
        data = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise GainsError(f"{path} is missing: run `python -m fmu.synthesize` to design the translation gain") from None
    except json.JSONDecodeError as exc:
        raise GainsError(f"{path} is not valid JSON: {exc}") from None
    K = np.asarray(data.get("K"), dtype=float)
    if K.shape != (3, 21) or not np.all(np.isfinite(K)):
        raise GainsError(f"{path}: field K must be a finite 3 x 21 matrix, got shape {K.shape}")
    return data


def translation_gain(params: StewartParameters, path: Path = GAINS_FILE) -> np.ndarray:
    """The 3 x 21 gain K of eq. (20): ``params.controller.K`` if set, else the committed synthesis."""
    if params.controller.K is not None:
        return np.asarray(params.controller.K, dtype=float)
    return np.asarray(load_gains_file(path)["K"], dtype=float)


def rotation_gains_to_json(gains: RotationGains) -> dict[str, Any]:
    """The ``configurations`` entry of one configuration in gains.json."""
    entry = {"k1": gains.k1.tolist(), "k2": gains.k2.tolist(), "K_res": gains.K_res.tolist(), "ratios": list(gains.ratios)}
    if gains.schedule_K is not None:
        entry.update(schedule_ratios=list(gains.schedule_ratios), schedule_K=gains.schedule_K.tolist())
    return entry


def rotation_gains(params: StewartParameters, configuration: str | None = None, path: Path = GAINS_FILE) -> RotationGains:
    """The rotation gains of ``configuration`` (default ``params.controller.configuration``) as designed in gains.json."""
    name = params.controller.configuration if configuration is None else configuration
    if name not in params.controller.configurations:
        raise GainsError(f"unknown controller configuration {name!r}: one of {sorted(params.controller.configurations)}")
    entry = load_gains_file(path).get("configurations", {}).get(name)
    if entry is None:
        raise GainsError(f"{path} has no gains for configuration {name!r}: run `python -m fmu.synthesize`")
    k1, k2 = np.asarray(entry["k1"], dtype=float), np.asarray(entry["k2"], dtype=float)
    ratios = tuple(float(r) for r in entry["ratios"])
    K_res = np.asarray(entry["K_res"], dtype=float).reshape(3, 2 * len(ratios))
    if (
        k1.shape != (3,)
        or k2.shape != (3,)
        or len(ratios) not in (0, RESONATORS)
        or not all(np.all(np.isfinite(x)) for x in (k1, k2, K_res))
    ):
        raise GainsError(f"{path}: configuration {name!r} has malformed rotation gains")
    if "schedule_K" not in entry:
        return RotationGains(k1, k2, K_res, ratios)
    nodes = tuple(float(x) for x in entry["schedule_ratios"])
    K_nodes = np.asarray(entry["schedule_K"], dtype=float)
    if not 1 <= len(nodes) <= SCHEDULE_NODES or K_nodes.shape != (len(nodes), *K_res.shape) or not np.all(np.isfinite(K_nodes)):
        raise GainsError(f"{path}: configuration {name!r} has a malformed schedule (schedule_ratios, schedule_K)")
    return RotationGains(k1, k2, K_res, ratios, nodes, K_nodes)


def json_default(x: object) -> object:
    """json.dumps' default for the design's files: arrays as lists, a non-finite float as its name."""
    if isinstance(x, np.ndarray | np.generic):
        return x.tolist()
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")
