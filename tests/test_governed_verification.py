"""stewart-design's verdict at the workspace governor's poses (fmu/design/governed_verification.py): what its summary
says for each kind of result. The check's own figures are tested in test_governed_check.py and, through the tool, in
test_design_tool.py."""

from __future__ import annotations

import math

from fmu.design.governed_verification import GovernedRow, GovernedVerdict

BOUND, HEAVY = 0.995, 10.0


def _row(factor: float, timing: str, worst: float, stable: float | None = None) -> GovernedRow:
    return GovernedRow(factor, timing, worst, f"case at x{factor:g}", stable)


def test_a_platform_whose_stroke_suffices_says_the_governor_never_engages() -> None:
    verdict = GovernedVerdict("translation", BOUND, HEAVY, ())
    assert verdict.passed and "never engages up to 2x" in verdict.summary()
    assert verdict.as_dict()["factors_engaged"] == [] and verdict.as_dict()["other_priority"] is None


def test_the_summary_names_only_the_factors_where_the_governor_engages() -> None:
    verdict = GovernedVerdict("translation", BOUND, HEAVY, (_row(1.5, "fmu", 0.99), _row(2.0, "fmu", 0.99)))
    assert verdict.summary() == "translation first: every corner within the bound at the governor's poses at 1.5x, 2x the sea's peaks"


def test_a_failing_timing_names_its_radius_and_the_mass_it_keeps_stable_and_the_other_priority() -> None:
    rows = (_row(1.5, "delay", 1.08, 6.5), _row(2.0, "delay", 1.5, math.nan), _row(2.0, "lag", 0.999, HEAVY), _row(2.0, "fmu", 0.99))
    other = GovernedVerdict("rotation", BOUND, HEAVY, (_row(2.0, "delay", 0.99),))
    verdict = GovernedVerdict("translation", BOUND, HEAVY, rows, other)
    assert not verdict.passed and [r.timing for r in verdict.failing()] == ["delay", "delay", "lag"]
    text = verdict.summary()
    assert "1.5x delay (1.08; stable up to 6.5 kg supported)" in text
    assert "2x delay (1.5; not stable even at the lightest)" in text
    assert "2x lag (0.999; stable over the whole mass range)" in text
    assert text.endswith(
        "with platform.controller.workspace_priority: rotation, every corner within the bound at the governor's poses at 2x the sea's peaks"
    )
    rows_out = verdict.as_dict()["rows"]
    assert [r["verdict"] for r in rows_out][-1] == "within the bound" and rows_out[1]["stable_up_to_kg"] is None
