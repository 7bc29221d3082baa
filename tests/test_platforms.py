"""The shipped platform files (cosim/platforms/): each validates, the examples are feasible across three orders of magnitude
of supported mass, and the one that cannot work is refused before synthesis naming legs.force_limit and the numbers.

The designs themselves (stewart-design on each example, minutes each) are not run here: their results and the commands
are in the README's "Your platform" section.
"""

from __future__ import annotations

import re
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from fmu.design.feasibility import FORCE_MARGIN, STROKE_USE_MAX, Feasibility, check_feasibility
from fmu.design.platform import Platform, load_platform
from fmu.design.platform_cli import main
from model.scale import jacobian_condition

PLATFORMS = Path(__file__).resolve().parent.parent / "cosim" / "platforms"
EXAMPLES = ("micro_hexapod", "antenna_stabiliser", "gangway")
INFEASIBLE = PLATFORMS / "infeasible_weak_actuators.yaml"


@cache
def _feasibility(name: str) -> tuple[Platform, Feasibility]:
    platform = load_platform(PLATFORMS / f"{name}.yaml")
    return platform, check_feasibility(platform)


@pytest.mark.parametrize("path", sorted(PLATFORMS.glob("*.yaml")), ids=lambda p: p.stem)
def test_every_shipped_platform_file_validates(path: Path) -> None:
    platform = load_platform(path)
    params = platform.parameters()
    assert params.home_leg_lengths.min() > 2 * params.legs.stroke
    assert path.read_text().startswith("#")  # each says where its numbers come from


def test_the_examples_span_three_orders_of_magnitude_of_supported_mass() -> None:
    supported = [load_platform(PLATFORMS / f"{n}.yaml") for n in EXAMPLES]
    masses = [p.mechanism.top.mass + p.design.payload_max for p in supported]
    assert max(masses) / min(masses) >= 1e3
    forces = [p.mechanism.legs.force_limit for p in supported]
    assert max(forces) / min(forces) >= 1e3


@pytest.mark.parametrize("name", EXAMPLES)
def test_each_example_is_feasible_with_room_to_spare(name: str) -> None:
    """Holding forces with the margin within the limit, the sea's leg excursions within the stroke's usable share, J_T
    well conditioned (dimensionless, as the FMU checks it) over the whole sea period."""
    f = _feasibility(name)[1]
    assert f.problems == []
    assert f.force_needed < f.force_limit and f.stroke_used < STROKE_USE_MAX
    assert 0.3 < f.stroke_used  # the sea does use the stroke: the platform is not trivially oversized
    assert float(np.max(f.cond)) < 0.1 * f.cond_max


def test_the_feasibility_condition_is_the_fmus_dimensionless_one() -> None:
    """The figure the feasibility check reports at home equals cond_1 of J_T with its rotation columns over the anchors'
    mean radius, the FMU's (and differs from the raw J_T's: the check would pass a micro-hexapod the FMU refuses)."""
    from model import kinematics as kin

    platform, f = _feasibility("micro_hexapod")
    params = platform.parameters()
    J = kin.top_jacobian(params, params.home_position, (1, 0, 0, 0), (0, 0, 0), (1, 0, 0, 0))
    home = int(np.argmin(np.abs(f.times)))
    assert f.cond[home] == pytest.approx(jacobian_condition(J, params, 1), rel=1e-3)
    assert abs(np.linalg.cond(J, 1) - f.cond[home]) > 0.5 * f.cond[home]


def test_the_infeasible_platform_exits_2_naming_the_force_limit_and_the_numbers(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "design"
    assert main([str(INFEASIBLE), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "platform.legs.force_limit = 30 N" in err
    needed = float(re.search(r"needs ([0-9.]+) N", err).group(1))
    # the top and the payload alone weigh (25 + 8) kg g: at least a sixth of that a leg, times the margin
    assert needed > FORCE_MARGIN * (25.0 + 8.0) * 9.81 / 6 > 30.0
    assert "(25 + 8 kg)" in err
    assert not out.exists()  # nothing written
