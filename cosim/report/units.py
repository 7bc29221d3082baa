"""SI prefixes chosen by magnitude, for the summary text and the plots' axes.

The same report serves a bench hexapod (micrometres, newtons) and a ship's gangway (metres, tens of kilonewtons): a fixed
unit (mm, N) reads well at one scale only. Each quantity has the prefixes that suit it (lengths m, mm, um, nm; forces N,
kN, MN) and a value is shown with the largest prefix that leaves it at least 1 (the smallest prefix below that). The
files (summary.json, the CSVs) stay in plain SI units.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["FORCE", "LENGTH", "axis_unit", "with_prefix"]

LENGTH: tuple[tuple[float, str], ...] = ((1.0, "m"), (1e-3, "mm"), (1e-6, "um"), (1e-9, "nm"))
"""(factor, unit) of the lengths, largest first."""
FORCE: tuple[tuple[float, str], ...] = ((1e6, "MN"), (1e3, "kN"), (1.0, "N"))
"""(factor, unit) of the forces, largest first."""


def _choose(magnitude: float, units: tuple[tuple[float, str], ...]) -> tuple[float, str]:
    """The largest (factor, unit) with ``magnitude / factor >= 1``; the SI unit itself for zero, the smallest prefix for a
    value below all of them."""
    if magnitude == 0.0:
        return next(((f, u) for f, u in units if f == 1.0), units[-1])
    for factor, unit in units:
        if magnitude >= factor:
            return factor, unit
    return units[-1]


def with_prefix(x: float | None, units: tuple[tuple[float, str], ...], digits: int = 3) -> str:
    """``x`` (in the units' SI base) as e.g. ``'69 um'`` or ``'19.6 kN'``; ``'n/a'`` for None or a non-finite value."""
    if x is None or not math.isfinite(x):
        return "n/a"
    factor, unit = _choose(abs(x), units)
    return f"{x / factor:.{digits}g} {unit}"


def axis_unit(values: ArrayLike, units: tuple[tuple[float, str], ...]) -> tuple[float, str]:
    """(factor, unit) for an axis that plots ``values``: chosen by their largest finite magnitude (divide by the factor)."""
    finite = np.abs(np.asarray(values, dtype=float))
    finite = finite[np.isfinite(finite)]
    return _choose(float(finite.max()) if finite.size else 0.0, units)
