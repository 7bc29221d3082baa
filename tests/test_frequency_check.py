"""The loop check over the deck-frequency estimator's range (fmu/design/frequency_check.py) on a sample of the uncertainty
set: frozen at the range's ends and the design frequency, and swept over the range at the estimator's rate bound."""

from __future__ import annotations

import pytest

from fmu.design.frequency_check import frozen_grid, swept_radius
from fmu.design.gains import rotation_gains, translation_gain
from fmu.design.loop_check import uncertainty_grid
from model.parameters import StewartParameters


@pytest.fixture(scope="module")
def design():
    params = StewartParameters()
    cases = uncertainty_grid(params)[::135]  # ten cases spread over masses, damping, leg scales, poses and timing
    return params, translation_gain(params), rotation_gains(params, "mechanism"), cases


def test_frozen_frequency_is_stable_over_the_range(design) -> None:
    """Every sampled case stable (spectral radius < 1) with the resonators frozen at min_ratio, 1 and max_ratio."""
    params, K, rot, cases = design
    f = params.controller.frequency
    points = frozen_grid(params, K, rot, [f.min_ratio, 1.0, f.max_ratio], cases)
    assert [p.ratio for p in points] == [f.min_ratio, 1.0, f.max_ratio]
    assert all(p.radius < 1.0 for p in points), [(p.ratio, p.radius) for p in points]


def test_sweep_at_the_rate_bound_is_stable(design) -> None:
    """The worst frozen case, its resonators swept min_ratio -> max_ratio -> min_ratio at max_rate for ever: the periodic
    loop's per-sample spectral radius < 1."""
    params, K, rot, cases = design
    f = params.controller.frequency
    worst = max(frozen_grid(params, K, rot, [f.min_ratio, 1.0, f.max_ratio], cases), key=lambda p: p.radius)
    assert swept_radius(params, K, rot, worst.case, step=0.05) < 1.0
