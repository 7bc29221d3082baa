"""Where the synthesised translation gain lives: ``fmu/design/gains.json``.

``python -m fmu.synthesize`` writes the file from the default parameters; the FMU build,
the Python reference controller and the master read it through :func:`translation_gain`.
A gain given explicitly in ``params.controller.K`` takes precedence.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from model.parameters import StewartParameters

__all__ = ["GAINS_FILE", "GainsError", "load_gains_file", "translation_gain"]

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
