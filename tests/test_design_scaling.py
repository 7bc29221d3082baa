"""The design from centimetres to metres: the LMIs in scaled units, the D-region rule, the paper platform's uncertainty set."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_design_platform import PAPER

from fmu.design.loop_check import PAPER_UNCERTAINTY
from fmu.design.platform import load_platform
from fmu.design.platform_design import uncertainty_set
from fmu.design.region_rule import d_region_rule
from fmu.design.synthesis import synthesize
from fmu.design.verification import lmi_max_eigenvalues
from model.parameters import StewartParameters


def test_the_lmis_give_the_same_design_per_kilogram_from_100_g_to_5_t() -> None:
    """The mass enters as 1/m only: K / m and mu m are the same for any scale of the mass range. Solved in raw units the
    5 t case lands on another point (mu about 60 times the optimum); in the scaled units every case reaches it, and the
    LMIs hold at the solver's point with their margin."""
    params = StewartParameters()
    results = {m: synthesize(params, masses=(m, 7.4 * m)) for m in (0.1, 5000.0)}
    light, heavy = results[0.1], results[5000.0]
    np.testing.assert_allclose(heavy.K / 5000.0, light.K / 0.1, rtol=1e-5, atol=1e-5 * np.abs(light.K / 0.1).max())
    assert heavy.mu * 5000.0 == pytest.approx(light.mu * 0.1, rel=1e-6)
    for res in results.values():
        assert res.status == "optimal"
        assert max(lmi_max_eigenvalues(res).values()) < 0


def test_the_d_region_rule_gives_the_paper_region_and_follows_period_delay_and_lag() -> None:
    paper = d_region_rule(0.01, 1, 0.005)
    assert (paper.alpha, paper.rho, paper.theta) == (0.5, 80.0, pytest.approx(math.radians(70.0)))
    assert d_region_rule(0.01, 2).rho == pytest.approx(40.0)  # twice the delay: half the disk
    slow = d_region_rule(0.01, 1, 0.02)  # a 20 ms actuator: |s| tau <= 0.4
    assert slow.rho == pytest.approx(20.0) and slow.alpha == pytest.approx(20.0 / 160.0)
    assert d_region_rule(0.001, 1).rho == pytest.approx(800.0)
    with pytest.raises(ValueError, match="sample_period"):
        d_region_rule(0.0)


def test_the_paper_platform_files_uncertainty_set_is_the_shipped_one() -> None:
    u = uncertainty_set(load_platform(PAPER))
    for field in ("damping", "leg_mass_factor", "translation_amplitude", "rotation_amplitude", "delay_steps", "lag"):
        assert getattr(u, field) == getattr(PAPER_UNCERTAINTY, field), field
    assert u.timings == ("fmu", "delay", "lag")
