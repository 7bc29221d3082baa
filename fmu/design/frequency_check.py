"""The six-axis loop check over the deck-frequency estimator's range (fmu/CONTROLLER.md, step 12; fmu/DESIGN_NOTES.md).

The resonators follow ``sigma_hat`` in ``[min_ratio, max_ratio] sigma_r`` with the translation gain K unchanged and the
rotation resonators' gains from their schedule (:mod:`fmu.design.rotation_schedule`, interpolated at the ratio as the FMU
does; ``K_res`` throughout without one), so the loop of :mod:`fmu.design.loop_check` is checked twice over that range:

* frozen: at each ratio of a grid, every case of the uncertainty set with the resonators at ``ratio * sigma_r``
  (:func:`frozen_grid`): the worst spectral radius must stay below 1; the grid should be finer than the schedule's
  nodes, since between them the gains are interpolated, not designed;
* moving: a frozen-stable loop can still be destabilised by a fast enough variation. The estimator's rate bound
  ``max_rate`` caps it, and the check is the worst such variation it allows, repeated for ever: a triangle sweep
  ``min_ratio -> max_ratio -> min_ratio`` at exactly ``max_rate`` (quantised in steps of ``step`` with the matching
  dwell), a periodic system whose monodromy matrix (the product of the transitions over one sweep) must have a spectral
  radius below 1 (:func:`swept_radius`; per sample: that radius to the power 1 / samples per sweep).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fmu.design.loop_check import (
    PAPER_UNCERTAINTY,
    LoopCase,
    UncertaintySet,
    check_loop,
    extreme_base_poses,
    mean_growth,
    plant_model,
    sampled_loop,
    uncertainty_grid,
)
from fmu.design.rotation import RotationGains
from model.parameters import StewartParameters

__all__ = ["FrozenPoint", "frozen_grid", "swept_radius"]


@dataclass(frozen=True)
class FrozenPoint:
    """The worst case of the uncertainty set with the resonators frozen at ``ratio`` sigma_r."""

    ratio: float
    case: LoopCase
    radius: float


def _at(params: StewartParameters, ratio: float) -> StewartParameters:
    return params.with_updates({"controller": {"sigma_r": ratio * params.sigma_r}})


def frozen_grid(
    params: StewartParameters,
    K: np.ndarray,
    rot: RotationGains,
    ratios: list[float],
    cases: list[LoopCase] | None = None,
    uncertainty: UncertaintySet = PAPER_UNCERTAINTY,
) -> list[FrozenPoint]:
    """The worst spectral radius over ``cases`` (default the whole ``uncertainty`` set) at each frozen ratio."""
    cases = uncertainty_grid(params, uncertainty=uncertainty) if cases is None else cases
    out = []
    for r in ratios:
        case, radius = check_loop(_at(params, r), K, rot.at(r), cases, uncertainty).worst
        out.append(FrozenPoint(r, case, radius))
    return out


def swept_radius(
    params: StewartParameters,
    K: np.ndarray,
    rot: RotationGains,
    case: LoopCase,
    rate: float | None = None,
    step: float = 0.005,
    uncertainty: UncertaintySet = PAPER_UNCERTAINTY,
) -> float:
    """Per-sample spectral radius of the loop of ``case`` with the resonators swept over the estimator's range and back at
    ``rate`` [1/s] (default the estimator's ``max_rate``), periodically (module docstring)."""
    f = params.controller.frequency
    rate = f.max_rate if rate is None else rate
    T = params.controller.sample_period
    dwell = max(1, round(step / (rate * T)))
    levels = np.arange(f.min_ratio, f.max_ratio + 0.5 * step, step)
    plant = plant_model(params, case.mass, case.damping, case.leg_scale, extreme_base_poses(uncertainty)[case.pose])
    delay, lag = uncertainty.delay_and_lag(case.timing)
    lead = params.controller.active.jacobian_lead

    def held(r: float) -> tuple[np.ndarray, int]:
        return np.linalg.matrix_power(sampled_loop(_at(params, r), K, rot.at(r), plant, delay=delay, lag=lag, lead=lead), dwell), dwell

    return mean_growth(held(float(r)) for r in [*levels, *levels[::-1]])


def main(argv: list[str] | None = None) -> int:
    """``python -m fmu.design.frequency_check [--step S]``: the shipped design's frozen check on a grid of step ``S`` over
    the estimator's range (every case of the uncertainty set, the schedule's nodes and the points between them), then
    the swept check of the worst frozen case at the rate bound; exit 1 if either is not stable."""
    import argparse

    from fmu.design.gains import rotation_gains, translation_gain

    parser = argparse.ArgumentParser(prog="python -m fmu.design.frequency_check", description=main.__doc__)
    parser.add_argument("--step", type=float, default=0.025, help="grid step in multiples of sigma_r (default 0.025)")
    parser.add_argument("--ratios", type=str, default=None, help="comma-separated ratios to check instead of the grid")
    args = parser.parse_args(argv)
    if not 0.0 < args.step <= 1.0:
        parser.error(f"--step = {args.step}: must be in (0, 1]")
    try:
        chosen = None if args.ratios is None else [float(r) for r in args.ratios.split(",")]
    except ValueError:
        parser.error(f"--ratios = {args.ratios!r}: must be numbers separated by commas")
    if chosen is not None and not all(0.0 < r <= 10.0 for r in chosen):
        parser.error(f"--ratios = {args.ratios!r}: each must be in (0, 10]")
    params = StewartParameters()
    K, rot = translation_gain(params), rotation_gains(params, "mechanism")
    f = params.controller.frequency
    grid = np.linspace(f.min_ratio, f.max_ratio, 1 + math.ceil((f.max_ratio - f.min_ratio) / args.step))
    ratios = sorted({*(float(r) for r in grid if min(abs(r - x) for x in (*rot.schedule_ratios, 1e9)) > 1e-9), *rot.schedule_ratios})
    ratios = ratios if chosen is None else sorted(chosen)
    cases = uncertainty_grid(params)
    print(f"frozen: {len(ratios)} ratios of sigma_r x {len(cases)} cases; schedule nodes {[round(r, 4) for r in rot.schedule_ratios]}")
    points = []
    for r in ratios:
        points.extend(frozen_grid(params, K, rot, [float(r)], cases))
        print(f"  {r:.4f}: {points[-1].radius:.6f} at {points[-1].case.describe()}", flush=True)
    worst = max(points, key=lambda p: p.radius)
    swept = swept_radius(params, K, rot, worst.case)
    print(f"worst frozen {worst.radius:.6f} at {worst.ratio:.4f} sigma_r; swept at {f.max_rate} 1/s: {swept:.6f} per sample")
    return 0 if worst.radius < 1.0 and swept < 1.0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
