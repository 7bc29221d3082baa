"""Where the multibody plant's integration loop runs: the compiled C++ loop or the Python reference loop."""

from __future__ import annotations

import warnings

from model.compiled_stepper import CompiledStepperError, load_library
from model.plant import PlantInputError

__all__ = ["BACKENDS", "choose_backend"]

BACKENDS = ("auto", "compiled", "python")
"""Where the integration loop runs: ``compiled`` (:mod:`model.compiled_stepper`), ``python`` (the reference loop), or
``auto``: compiled when it can be built (a warning and Python otherwise) and no ``leg_force_hook`` is set."""


def choose_backend(backend: str, has_leg_force_hook: bool) -> str:
    """The loop ``backend`` (one of :data:`BACKENDS`) resolves to: ``"compiled"`` or ``"python"``.

    A leg-force hook is a Python callable, so only the Python loop can call it; the compiled loop's library is built
    (or loaded from the cache) here, and ``auto`` falls back to Python with a warning when it cannot be.
    """
    if backend not in BACKENDS:
        raise PlantInputError(f"backend: expected one of {BACKENDS}, got {backend!r}")
    if backend == "python" or (backend == "auto" and has_leg_force_hook):
        return "python"
    if backend == "compiled" and has_leg_force_hook:
        raise PlantInputError("backend: 'compiled' cannot call a leg_force_hook (a Python callable); use 'python' or 'auto'")
    try:
        load_library()
    except CompiledStepperError as exc:
        if backend == "compiled":
            raise
        warnings.warn(f"the compiled multibody stepper is unavailable, integrating in Python (~4x slower): {exc}", stacklevel=3)
        return "python"
    return "compiled"
