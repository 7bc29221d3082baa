"""The workspace governor's condition limit for any platform (fmu/design/workspace_rule.py): the paper platform gets the
shipped limit back, every platform the same margin over its own home condition, and a mechanism's home pose is always
admissible (a limit below it would govern every sample, as a raw limit did on a centimetre platform)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fmu import workspace
from fmu.design.platform import load_platform
from fmu.design.workspace_rule import governor_cond_limit, home_condition
from model.parameters import StewartParameters, WorkspaceManagement

PLATFORMS = sorted((Path(__file__).resolve().parents[1] / "cosim" / "platforms").glob("*.yaml"))


def test_the_paper_platform_gets_the_shipped_limit() -> None:
    assert governor_cond_limit(StewartParameters()) == pytest.approx(WorkspaceManagement().cond_limit, rel=1e-12)


@pytest.mark.parametrize("path", PLATFORMS, ids=[p.stem for p in PLATFORMS])
def test_home_condition_is_the_governors_own_figure(path: Path) -> None:
    """The governor (fmu/workspace.py) admits the home pose over a level, still deck with cond_limit just above
    home_condition and refuses it just below: the two compute the same cond_1(J_T)."""
    params = load_platform(path).parameters()
    level = np.array([1.0, 0.0, 0.0, 0.0])
    still = workspace.deck(np.zeros(3), level, np.zeros(3), np.zeros(3), np.asarray(params.home_position, dtype=float))
    values = workspace.start_values(params, "mechanism")
    cond = home_condition(params)
    for factor, admitted in ((1 + 1e-9, True), (1 - 1e-9, False)):
        g = workspace.GovernorParameters.from_fmu({**values, "ws.cond_limit": factor * cond})
        assert workspace.admissible(params, g, still, (0.0, 0.0)) is admitted


@pytest.mark.parametrize("path", PLATFORMS, ids=[p.stem for p in PLATFORMS])
def test_every_platform_keeps_the_same_margin_over_its_home_condition(path: Path) -> None:
    params = load_platform(path).parameters()
    margin = WorkspaceManagement().cond_limit / home_condition(StewartParameters())
    assert margin > 1.0
    assert governor_cond_limit(params) / home_condition(params) == pytest.approx(margin, rel=1e-12)
