"""What stewart-design sets in the controller for the platform's sea: the legs' feed-forwards on with the nominal legs'
estimates, and the deck-frequency estimator's range from ``sea.frequency_range`` (a point range: tracking off) with its
scale-dependent settings from the platform's own sea (:mod:`fmu.design.tracking_rule`)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from test_design_platform import ISSUE_EXAMPLE, _with

from fmu.design.feasibility import check_feasibility
from fmu.design.platform import Platform, load_platform
from fmu.design.platform_design import design_parameters
from fmu.design.synthesis import DRegion
from fmu.design.tracking_rule import MIN_AMPLITUDE_FRACTION, frequency_tracking, sea_leg_rate
from fmu.variables import fmu_variables
from model.parameters import RotationDesign

SIGMA_P = ISSUE_EXAMPLE["sea"]["sigma_p"]


def _platform(tmp_path: Path, change: dict[str, Any], name: str = "p.yaml") -> Platform:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(_with(change)))
    return load_platform(path)


def _designed(platform: Platform) -> Any:
    return design_parameters(platform, DRegion(0.5, 80.0, math.radians(70.0)), RotationDesign())


def test_a_point_range_gives_tracking_off_and_the_feed_forwards_on(tmp_path: Path) -> None:
    platform = _platform(tmp_path, {})  # no sea.frequency_range: [sigma_p, sigma_p]
    params = _designed(platform)
    f = params.controller.frequency
    assert not f.track and (f.min_ratio, f.max_ratio) == (1.0, 1.0)
    ff = params.controller.configurations["mechanism"].feed_forward
    legs = ISSUE_EXAMPLE["platform"]["legs"]
    assert (ff.damping, ff.cylinder_mass, ff.piston_mass) == (legs["damping"], legs["cylinder_mass"], legs["piston_mass"])
    assert ff.leg_inertia and ff.base_twist_source == "inputs"
    starts = {v.name: v.start for v in fmu_variables(params, K=np.zeros((3, 21)))}  # the FMU's start values
    assert starts["freq.track"] == 0.0 and starts["ff.leg_inertia"] == 1.0 and starts["base_twist_source"] == 2
    assert starts["ff.damping"] == legs["damping"] and starts["ff.cylinder_mass"] == legs["cylinder_mass"]
    assert starts["ff.cylinder_inertia"] > 0 and starts["ff.piston_inertia"] > 0


def test_a_range_sets_the_estimators_bounds_in_multiples_of_sigma_p(tmp_path: Path) -> None:
    platform = _platform(tmp_path, {"sea": {"frequency_range": [0.6 * SIGMA_P, 1.5 * SIGMA_P]}})
    f = _designed(platform).controller.frequency
    assert f.track
    assert (f.min_ratio, f.max_ratio) == pytest.approx((0.6, 1.5), rel=1e-12)


def test_the_estimators_rates_and_floor_follow_the_sea() -> None:
    """Time-scaling the sea (sigma_p doubled, same amplitudes: the same poses at half the times) doubles every leg rate,
    so the floor in m/s and the rates in 1/s double; the dimensionless settings stay."""
    paper = load_platform(Path(__file__).resolve().parents[1] / "cosim" / "platforms" / "paper.yaml")
    fast = Platform(
        paper.source,
        paper.mechanism,
        paper.sea.model_copy(update={"sigma_p": 2 * paper.sea.sigma_p, "frequency_range": tuple(2 * x for x in paper.sea.band)}),
        paper.design,
    )
    slow_f, fast_f = (frequency_tracking(p, check_feasibility(p)) for p in (paper, fast))
    assert fast_f.min_amplitude == pytest.approx(2 * slow_f.min_amplitude, rel=1e-9)
    assert fast_f.gain == pytest.approx(2 * slow_f.gain, rel=1e-12) and fast_f.max_rate == pytest.approx(2 * slow_f.max_rate, rel=1e-12)
    assert (fast_f.min_ratio, fast_f.max_ratio, fast_f.bandwidth) == pytest.approx((slow_f.min_ratio, slow_f.max_ratio, slow_f.bandwidth))
    # the paper platform gets the shipped estimator back (the constants are its settings on its sea)
    assert (slow_f.gain, slow_f.max_rate) == pytest.approx((0.2, 0.03), rel=1e-12)
    assert slow_f.min_amplitude == pytest.approx(2e-3, rel=0.01)
    assert slow_f.min_amplitude == MIN_AMPLITUDE_FRACTION * sea_leg_rate(check_feasibility(paper))
