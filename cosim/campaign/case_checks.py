"""Checks on a sweep's cases: their count before any is built (at most ``MAX_CASES``, and no more than half the
available memory holds once resolved), and duplicates found by value (``2`` and ``2.0`` are one case).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cosim.campaign.schema import MAX_CASES, GridBlock, RandomBlock, SweepError, SweepFile, ZipBlock
from cosim.scenario.resolve import ResolvedScenario

if TYPE_CHECKING:
    from cosim.campaign.spec import Case

__all__ = ["CASE_MEMORY", "case_count", "check_case_count", "refuse_duplicates", "scenario_identity"]

CASE_MEMORY = 32 * 1024
"""[B] memory a resolved case holds (its scenario mapping, the validated scenario, its parameters), with a margin."""


def _block_size(block: Any) -> int:
    if isinstance(block, GridBlock):
        return math.prod(len(a.values) for a in block.grid)
    if isinstance(block, ZipBlock):
        return len(block.zip[0].values)
    if isinstance(block, RandomBlock):
        return block.random.count
    return len(block.cases)


def _check_memory(source: Path, count: int) -> None:
    """Every case is resolved up front (:data:`CASE_MEMORY` each): refuse a count whose cases would not fit in memory."""
    try:
        available = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError):
        return
    if count * CASE_MEMORY > available // 2:
        raise SweepError(
            f"{source}: axes: {count} cases; resolving them needs ~{count * CASE_MEMORY / 2**30:.1f} GiB "
            f"(cosim.campaign.case_checks.CASE_MEMORY = {CASE_MEMORY // 1024} KiB a case), more than half of the "
            f"{available / 2**30:.1f} GiB available: split the sweep"
        )


def check_case_count(source: Path, file: SweepFile) -> None:
    """Refuse, before any case is built, more than ``MAX_CASES`` cases or more than fit in half the available memory."""
    count = case_count(file)
    if count > MAX_CASES:
        sizes = " x ".join(
            " x ".join(str(len(a.values)) for a in b.grid) if isinstance(b, GridBlock) else str(_block_size(b)) for b in file.axes
        )
        raise SweepError(f"{source}: axes: {sizes} = {count} cases; at most {MAX_CASES} (cosim.campaign.schema.MAX_CASES)")
    _check_memory(source, count)


def case_count(file: SweepFile) -> int:
    """The number of cases the file expands to (the product of its blocks' sizes), without building any."""
    return math.prod(_block_size(b) for b in file.axes)


def _numbers_alike(value: Any) -> Any:
    """Every number a float (``2`` and ``2.0`` are one value; booleans stay booleans)."""
    if isinstance(value, dict):
        return {k: _numbers_alike(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_numbers_alike(v) for v in value]
    if isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def scenario_identity(spec: ResolvedScenario) -> Any:
    """What makes two cases the same run: the validated scenario without its name and description, the parameters in
    full (an override of 2 and one of 2.0 give equal parameters), numbers compared as numbers."""
    dump = spec.scenario.model_dump(mode="json", exclude={"name", "description"})
    dump["plant"]["parameters"] = spec.params.model_dump(mode="json")
    return _numbers_alike(dump)


def refuse_duplicates(source: Path, cases: list[Case]) -> None:
    seen: dict[str, int] = {}
    for c in cases:
        key = json.dumps(scenario_identity(c.spec), sort_keys=True)
        if key in seen:
            first = cases[seen[key]]
            raise SweepError(f"{source}: cases {first.index} ({first.columns}) and {c.index} ({c.columns}) are the same scenario")
        seen[key] = c.index
