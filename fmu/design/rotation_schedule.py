"""The rotation resonators' gains scheduled over the deck-frequency estimator's range (fmu/CONTROLLER.md, steps 5 and 12).

:func:`fmu.design.rotation.design_rotation` places each axis' sampled closed-loop poles with the resonators at
``r_h sigma_r``. When the resonators follow the deck to ``sigma_hat = x sigma_r`` the same gains no longer place them
there: towards the top of the range the six-axis loop loses its margin (fmu/DESIGN_NOTES.md, "Verification over the
frequency range"). So the same pole placement is repeated on a grid of nodes over ``[min_ratio, max_ratio]``, each with
the resonators at ``r_h x sigma_r`` (the PD pair, the decay rate and the axis model unchanged), and the FMU interpolates
the resonator gains linearly between the nodes at its current estimate ``x = 1 + dk``, held at the end nodes: continuous
in ``x``, so a change of the estimate never steps the torque. The node at ``x = 1`` carries the design's own gains, so
where the estimate sits at ``sigma_r`` the controller is bit for bit the unscheduled one. ``k1`` and ``k2`` stay the
design's: the placement at another frequency moves them by less than a part in a thousand (the PD pair is placed at 20
rad/s, far above the resonators) and one set of PD gains keeps the rate-bound argument about the resonators alone.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from fmu.design.rotation import SCHEDULE_NODES, RotationGains, design_rotation
from model.parameters import RotationDesign, StewartParameters

__all__ = ["design_schedule", "schedule_ratios"]


def schedule_ratios(min_ratio: float, max_ratio: float, nodes: int = SCHEDULE_NODES) -> tuple[float, ...]:
    """``nodes`` ratios from ``min_ratio`` to ``max_ratio`` with 1 among them: the intervals split between the two sides in
    proportion to their widths, evenly spaced on each side (at least one on a side of non-zero width); () for the point 1."""
    below, above = 1.0 - min_ratio, max_ratio - 1.0
    if below <= 0.0 and above <= 0.0:
        return ()
    intervals = nodes - 1
    if below <= 0.0 or above <= 0.0:
        n_lo = intervals if above <= 0.0 else 0
    else:
        n_lo = min(max(1, round(intervals * below / (below + above))), intervals - 1)
    n_hi = intervals - n_lo
    lo = [min_ratio + below * k / n_lo for k in range(n_lo)]
    hi = [1.0 + above * k / n_hi for k in range(1, n_hi)] + ([max_ratio] if n_hi else [])
    return (*lo, 1.0, *hi)


def design_schedule(params: StewartParameters, spec: RotationDesign, gains: RotationGains) -> RotationGains:
    """``gains`` (the design at sigma_r) with the resonator gains' schedule over the estimator's range (module docstring);
    ``gains`` unchanged without tracking, a range or resonators."""
    f = params.controller.frequency
    ratios = schedule_ratios(f.min_ratio, f.max_ratio) if f.track and gains.ratios else ()
    if not ratios:
        return gains
    nodes = [
        gains.K_res if x == 1.0 else design_rotation(params.with_updates({"controller": {"sigma_r": x * params.sigma_r}}), spec).K_res
        for x in ratios
    ]
    return replace(gains, schedule_ratios=ratios, schedule_K=np.array(nodes))
