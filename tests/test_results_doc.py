"""The results document's generator (cosim/tools/results.py) on rows made here: the tables it writes are the figures
it is given, every table has its markers in cosim/RESULTS.md, and a missing marker is an error naming it."""

from __future__ import annotations

from typing import Any

import pytest

from cosim.tools.results import RESULTS_DOC, TABLE_NAMES, monte_carlo_table, replace_between_markers


def _row(rotation: float, status: str = "completed") -> dict[str, Any]:
    metrics = {
        "rotation_attenuation": rotation,
        "translation_attenuation": 2 * rotation,
        "rotation": {"rms_rad": 1e-4},
        "translation_error": {"rms_m": 1e-4},
        "leg_force": {"peak_whole_run_N": rotation / 10},
        "saturated_samples": 0,
        "end_stop_hits": 0,
        "samples": 17000,
    }
    return {"status": status, "summary": {"metrics": metrics}}


def test_monte_carlo_table_is_the_percentiles_of_the_completed_cases() -> None:
    rows = [_row(r) for r in (100.0, 200.0, 300.0, 400.0, 500.0)] + [_row(1.0, status="stopped")]
    table = monte_carlo_table(rows).splitlines()
    assert table[0] == "5 of 6 cases completed; saturated samples of 17000 communication points."
    (rotation,) = [line for line in table if line.startswith("| rotation attenuation")]
    assert rotation == "| rotation attenuation [x] | 100 | 120 | 300 | 480 | 500 |"  # linear percentiles, stopped case left out
    (force,) = [line for line in table if line.startswith("| peak leg force")]
    assert force == "| peak leg force, whole run [N] | 10 | 12 | 30 | 48 | 50 |"


def test_monte_carlo_rank_correlations_follow_the_draws() -> None:
    """Rotation attenuation rising with the first draw and falling with the second: +1 and -1."""
    rows = [_row(r) for r in (100.0, 200.0, 300.0, 400.0)] + [_row(1.0, status="stopped")]
    draws = [{"payload_kg": p, "damping_N_s_m": d} for p, d in ((1, 8), (2, 6), (3, 4), (4, 2), (0, 0))]
    table = monte_carlo_table(rows, draws).splitlines()
    assert "| metric | payload_kg | damping_N_s_m |" in table
    assert "| rotation attenuation [x] | +1.00 | -1.00 |" in table


def test_every_table_has_its_markers_in_the_results_document() -> None:
    text = RESULTS_DOC.read_text()
    for name in (*TABLE_NAMES, "monte-carlo"):
        replaced = replace_between_markers(text, name, "TABLE")
        assert f"<!-- results:{name} -->\nTABLE\n<!-- /results:{name} -->" in replaced
        assert replaced.count("TABLE") == 1


def test_a_missing_marker_is_named() -> None:
    with pytest.raises(ValueError, match="results:robustness"):
        replace_between_markers("no markers here", "robustness", "TABLE")
