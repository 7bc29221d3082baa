"""Feasibility before synthesis (fmu.design.feasibility): each requirement can fail, with its field and its numbers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from test_design_platform import PAPER, _with

from fmu.design.feasibility import FORCE_MARGIN, STROKE_USE_MAX, check_feasibility, sea_motion, sea_period
from fmu.design.platform import load_platform
from fmu.leg_gravity import leg_com_distances, legs_gravity_wrench
from model import kinematics as kin


def _platform(tmp_path: Path, change: dict):
    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump(_with(change)))
    return load_platform(path)


def test_the_holding_force_at_rest_is_the_weight_shared_by_the_legs() -> None:
    """With the sea at a zero crossing of every component (t = 0) the static forces carry the top, the payload and the
    legs: their vertical resultant through J_T equals the total weight carried (independent computation via eq. 10)."""
    p = load_platform(PAPER)
    params = p.parameters()
    f = check_feasibility(p)
    J = kin.top_jacobian(params, params.home_position, (1.0, 0, 0, 0), (0, 0, 0), (1.0, 0, 0, 0))
    wrench = J.T @ f.holding[0]
    factor = p.design.leg_mass_factor[1]
    d_c, e_p = leg_com_distances(params)
    home = np.asarray(params.home_position)
    one = np.array([1.0, 0, 0, 0])
    w_legs = legs_gravity_wrench(params, home, one, np.zeros(3), one, factor * 0.2, factor * 0.1, d_c, e_p)
    assert wrench[2] + w_legs[2] == pytest.approx((1.36 + 6.5) * 9.85, rel=1e-9)
    assert np.allclose(wrench[[0, 1, 3, 4, 5]] + w_legs[[0, 1, 3, 4, 5]], 0.0, atol=1e-9)
    assert f.problems == []


def test_the_stroke_used_is_the_largest_leg_excursion_of_the_sea() -> None:
    """A pure heave sea of amplitude A moves every leg by about A (cos of the leg's tilt) either way."""
    p = load_platform(PAPER)
    f = check_feasibility(p)
    assert sea_period(sea_motion(p)) == pytest.approx(10 * 2 * np.pi / p.sea.sigma_p)
    assert 0.5 < f.stroke_used <= STROKE_USE_MAX  # the paper's 0.25 rad pitch uses most of the 60 mm
    assert f.excursion.max() > 0 > f.excursion.min()


def test_actuators_too_weak_for_the_weight_are_named_with_the_force_needed(tmp_path: Path) -> None:
    p = _platform(tmp_path, {"platform": {"legs": {"force_limit": 5000.0}}})
    f = check_feasibility(p)
    assert len(f.problems) == 1
    msg = f.problems[0]
    assert msg.startswith(f"{p.source}: platform.legs.force_limit = 5000 N: holding the top and design.payload_max")
    assert f"needs {f.force_needed:.6g} N" in msg and f"margin {FORCE_MARGIN}" in msg
    assert np.max(np.abs(f.holding)) > (3000.0 + 1500.0) * 9.81 / 6 > 5000.0  # 4.5 t on six legs: more than 5 kN each


def test_a_sea_beyond_the_stroke_is_named_with_the_percentage_used(tmp_path: Path) -> None:
    p = _platform(tmp_path, {"sea": {"translation_amplitude_m": [0.0, 0.0, 1.2]}})
    f = check_feasibility(p)
    assert [m for m in f.problems if "platform.legs.stroke = 0.9 m" in m]
    assert f"{100 * f.stroke_used:.1f} % of the stroke" in f.problems[-1]
    assert f.stroke_used > 1.2  # 1.2 m of heave against 0.9 m


def test_an_ill_conditioned_jacobian_is_named_with_the_fmus_limit(tmp_path: Path) -> None:
    """The FMU refuses a pose whose cond_1 of the dimensionless J_T exceeds controller.jacobian_cond_max: the check uses
    the same figure (the paper platform's is 12.6 .. 14.1 over its sea)."""
    p = load_platform(PAPER)
    tight = p.parameters({"jacobian_cond_max": 13.0})
    f = check_feasibility(p, tight)
    assert f.cond.max() > 13.0
    assert any("controller.jacobian_cond_max = 13" in m and "cond_1 = " in m for m in f.problems)
