"""The design tool's verdict at the workspace governor's poses: what the six-axis loop holds beyond the design sea.

``stewart-design``'s gate is the loop over the uncertainty set at home and at the sea's peaks
(:mod:`fmu.design.platform_design`, step 4). When the sea asks for more stroke than the legs have, the governor moves the
reference (fmu/CONTROLLER.md, step 0) and the loop is the same loop linearised at the governor's poses
(:mod:`fmu.design.governed_check`). :func:`verify_governed` sums that check up for a designed platform: per sea factor
(:data:`~fmu.design.governed_check.FACTORS`) and timing, the worst spectral radius over every corner of the set and, where
a timing leaves the bound, the largest supported mass it keeps stable. Where the configured priority leaves a case outside
the bound, the other priority is checked too, so the report says what choosing it would hold
(``platform.controller.workspace_priority``). It informs, it does not gate: beyond the design sea the governor trades
compensation for stroke, and which part to give up first is the user's choice (fmu/DESIGN_NOTES.md, "Workspace
management").
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from fmu.design.effective_inertia import mass_range
from fmu.design.governed_check import FACTORS, governed_check, largest_stable_mass
from fmu.design.loop_check import UncertaintySet
from fmu.design.rotation import RotationGains
from model.parameters import StewartParameters

__all__ = ["GovernedRow", "GovernedVerdict", "verify_governed", "with_priority"]


@dataclass(frozen=True)
class GovernedRow:
    """One sea factor and timing: the worst radius, its case, and (outside the bound) the largest supported mass [kg] that
    every damping and leg-mass corner keeps stable (``nan``: not even the lightest; ``None``: within the bound)."""

    factor: float
    timing: str
    worst: float
    case: str
    stable_mass: float | None

    def as_dict(self) -> dict[str, Any]:
        mass = None if self.stable_mass is None or math.isnan(self.stable_mass) else self.stable_mass
        return {"factor": self.factor, "timing": self.timing, "worst_radius": self.worst, "worst_case": self.case, "stable_up_to_kg": mass}


@dataclass(frozen=True)
class GovernedVerdict:
    """The check for one priority, and for the other one when this one leaves a case outside the bound."""

    priority: str
    bound: float
    mass_max: float
    rows: tuple[GovernedRow, ...]  # none for a sea factor where the governor never engages (the stroke suffices)
    other: GovernedVerdict | None = None

    @property
    def passed(self) -> bool:
        return all(r.worst <= self.bound for r in self.rows)

    def failing(self) -> list[GovernedRow]:
        return [r for r in self.rows if r.worst > self.bound]

    @property
    def factors_engaged(self) -> list[float]:
        """The sea factors at which the governor engages (those with rows), in order."""
        return sorted({r.factor for r in self.rows})

    def _verdict(self, row: GovernedRow) -> str:
        return "within the bound" if row.worst <= self.bound else _kept(row.stable_mass, self.mass_max)

    def summary(self) -> str:
        """One sentence: what this priority holds, and what the other would."""
        text = f"{self.priority} first: {self._holds()}"
        if self.other is not None:
            text += f"; with platform.controller.workspace_priority: {self.other.priority}, {self.other._holds()}"
        return text

    def _holds(self) -> str:
        engaged = self.factors_engaged
        if not engaged:
            return f"the governor never engages up to {max(FACTORS):g}x the sea's peaks (the stroke suffices)"
        if self.passed:
            return f"every corner within the bound at the governor's poses at {', '.join(f'{f:g}x' for f in engaged)} the sea's peaks"
        return "outside the bound at " + ", ".join(f"{r.factor:g}x {r.timing} ({r.worst:.4g}; {self._verdict(r)})" for r in self.failing())

    def as_dict(self) -> dict[str, Any]:
        return {
            "priority": self.priority,
            "bound": self.bound,
            "passed": self.passed,
            "factors_engaged": self.factors_engaged,
            "rows": [r.as_dict() | {"verdict": self._verdict(r)} for r in self.rows],
            "other_priority": None if self.other is None else self.other.as_dict(),
        }


def _kept(mass: float | None, mass_max: float) -> str:
    if mass is None or mass >= mass_max:
        return "stable over the whole mass range"
    return "not stable even at the lightest" if math.isnan(mass) else f"stable up to {mass:.3g} kg supported"


def with_priority(params: StewartParameters, priority: str) -> StewartParameters:
    """A copy of ``params`` whose active configuration's governor lets ``priority`` ride first."""
    name = params.controller.configuration
    return params.with_updates({"controller": {"configurations": {name: {"workspace": {"priority": priority}}}}})


def verify_governed(
    params: StewartParameters,
    K: np.ndarray,
    rot: RotationGains,
    uncertainty: UncertaintySet,
    progress: Callable[[str], None] = lambda _: None,
    other: bool = True,
) -> GovernedVerdict:
    """The governed check of ``params``' priority (module docstring); with ``other``, the other priority's too where it fails."""
    priority = params.controller.active.workspace.priority
    progress(f"the six-axis loop at the governor's poses ({priority} first), the sea x{', x'.join(f'{f:g}' for f in FACTORS)}")
    check = governed_check(params, K, rot, uncertainty=uncertainty)
    rows = []
    for (factor, timing), (case, radius) in sorted(check.worst_by("factor", "timing").items()):  # by factor, then timing
        stable = None
        if radius > check.bound:
            stable = largest_stable_mass(params, K, rot, float(factor), str(timing), uncertainty)  # type: ignore[arg-type]
        rows.append(GovernedRow(float(factor), str(timing), radius, case.describe(), stable))  # type: ignore[arg-type]
    verdict = GovernedVerdict(priority, check.bound, float(mass_range(params)[1]), tuple(rows))
    if verdict.passed or not other:
        return verdict
    swapped = "rotation" if priority == "translation" else "translation"
    alternative = verify_governed(with_priority(params, swapped), K, rot, uncertainty, progress, other=False)
    return GovernedVerdict(verdict.priority, verdict.bound, verdict.mass_max, verdict.rows, alternative)
