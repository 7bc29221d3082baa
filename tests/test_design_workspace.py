"""The workspace governor's condition limit for any platform: it bounds the dimensionless J_T (the FMU's own conditioning,
model/scale.py), which is the governor's own figure, nearly the same at home on every shipped platform from a centimetre
micro-hexapod to a metre gangway (where the raw cond_1(J_T) differs by more than ten times), and below the default limit
on each, so stewart-design gives every platform the default (a limit below a platform's home figure would govern every
sample, as a raw limit did on the micro-hexapod)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fmu import workspace
from fmu.design.platform import load_platform
from fmu.design.platform_design import design_parameters
from fmu.design.synthesis import DRegion
from model import kinematics as kin
from model.parameters import StewartParameters, WorkspaceManagement
from model.scale import jacobian_condition

PLATFORMS = sorted((Path(__file__).resolve().parents[1] / "cosim" / "platforms").glob("*.yaml"))
LEVEL = np.array([1.0, 0.0, 0.0, 0.0])


def _home_jacobian(params: StewartParameters) -> np.ndarray:
    return kin.top_jacobian(params, np.asarray(params.home_position, dtype=float), LEVEL, np.zeros(3), LEVEL)


def _raw_condition(J: np.ndarray) -> float:
    return float(np.linalg.norm(J, 1) * np.linalg.norm(np.linalg.inv(J), 1))


@pytest.mark.parametrize("path", PLATFORMS, ids=[p.stem for p in PLATFORMS])
def test_the_governor_bounds_the_dimensionless_condition(path: Path) -> None:
    """The governor (fmu/workspace.py) admits the home pose over a level, still deck with cond_limit just above the
    dimensionless J_T's cond_1 there and refuses it just below: it computes the FMU's own conditioning, not the raw one."""
    params = load_platform(path).parameters()
    still = workspace.deck(np.zeros(3), LEVEL, np.zeros(3), np.zeros(3), np.asarray(params.home_position, dtype=float))
    values = workspace.start_values(params, "mechanism")
    cond = jacobian_condition(_home_jacobian(params), params, 1)
    assert abs(cond - _raw_condition(_home_jacobian(params))) > 1.0  # the two differ on every shipped platform
    for factor, admitted in ((1 + 1e-9, True), (1 - 1e-9, False)):
        g = workspace.GovernorParameters.from_fmu({**values, "ws.cond_limit": factor * cond})
        assert workspace.admissible(params, g, still, (0.0, 0.0)) is admitted


def test_the_dimensionless_condition_does_not_depend_on_the_platforms_size() -> None:
    """Over the shipped platforms the raw home cond_1(J_T) spans more than ten times (its rotation columns are in metres),
    the dimensionless one stays within 15 %, and below the default limit with room (the governor engages only away from
    home)."""
    params = [load_platform(p).parameters() for p in PLATFORMS]
    raw = [_raw_condition(_home_jacobian(p)) for p in params]
    dimensionless = [jacobian_condition(_home_jacobian(p), p, 1) for p in params]
    assert max(raw) / min(raw) > 10.0
    assert max(dimensionless) / min(dimensionless) < 1.15
    assert max(dimensionless) * 1.3 < WorkspaceManagement().cond_limit


@pytest.mark.parametrize("path", PLATFORMS, ids=[p.stem for p in PLATFORMS])
def test_stewart_design_gives_every_platform_the_default_governor(path: Path) -> None:
    """No per-platform rescaling: the designed configuration's workspace settings are the defaults."""
    platform = load_platform(path)
    params = platform.parameters()
    spec = StewartParameters().controller.configurations["mechanism"].rotation
    designed = design_parameters(platform, DRegion.from_params(params), spec)  # type: ignore[arg-type]
    assert designed.controller.configurations["mechanism"].workspace == WorkspaceManagement()
