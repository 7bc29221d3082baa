"""What stewart-design sets for the feed-forward estimates' adaptation (:mod:`fmu.design.adaptation_rule`): the paper
platform gets the shipped settings back, the rates follow the sea's sigma_p and the floor the legs' weight."""

from __future__ import annotations

from pathlib import Path

import pytest

from fmu.design.adaptation_rule import feed_forward_adaptation
from fmu.design.platform import Platform, load_platform
from model.parameters import FeedForwardAdaptation

PAPER = Path(__file__).resolve().parents[1] / "cosim" / "platforms" / "paper.yaml"


def test_the_paper_platform_gets_the_shipped_settings():
    got, shipped = feed_forward_adaptation(load_platform(PAPER)).model_dump(), FeedForwardAdaptation().model_dump()
    assert got == pytest.approx(shipped, rel=1e-12)


def test_rates_follow_the_sea_and_the_floor_the_legs_weight():
    """sigma_p doubled: gain and corner double; the legs' masses doubled: the floor doubles; the bounds stay."""
    paper = load_platform(PAPER)
    base = feed_forward_adaptation(paper)
    fast = feed_forward_adaptation(
        Platform(
            paper.source,
            paper.mechanism,
            paper.sea.model_copy(update={"sigma_p": 2 * paper.sea.sigma_p, "frequency_range": None}),
            paper.design,
        )
    )
    assert (fast.gain, fast.cutoff) == pytest.approx((2 * base.gain, 2 * base.cutoff), rel=1e-12)
    assert fast.min_excitation == pytest.approx(base.min_excitation, rel=1e-12)
    legs = paper.mechanism.legs.model_copy(update={"cylinder_mass": 0.4, "piston_mass": 0.2})
    heavy = feed_forward_adaptation(Platform(paper.source, paper.mechanism.model_copy(update={"legs": legs}), paper.sea, paper.design))
    assert heavy.min_excitation == pytest.approx(2 * base.min_excitation, rel=1e-12)
    assert (heavy.min_ratio, heavy.max_ratio, heavy.gain) == pytest.approx((base.min_ratio, base.max_ratio, base.gain), rel=1e-12)
