"""Loading a sweep file (schema and format: :mod:`cosim.campaign.schema`) and expanding it into cases before any runs.

:func:`load_sweep` reads, validates and expands a file into :class:`Case` objects, each a complete scenario mapping
checked by the scenario schema and :func:`cosim.scenario.resolve.resolve`, so a bad value fails here, never on a worker. The
cases are the cartesian product of the axes blocks (a grid: the product of its axes; a zip: its axes element by
element; random: ``count`` draws; cases: the named cases in order), numbered in that order.
"""

from __future__ import annotations

import itertools
import math
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Union

import numpy as np
from pydantic import BaseModel, ValidationError

from cosim.campaign.case_checks import case_count, check_case_count, refuse_duplicates, scenario_identity
from cosim.campaign.schema import (
    BLOCK_KINDS,
    METRIC_GROUPS,
    PATH_FIELDS,
    Axis,
    CasesBlock,
    GridBlock,
    NamedCase,
    PathItem,
    RandomBlock,
    Setting,
    SweepError,
    SweepFile,
    Variable,
    ZipBlock,
)
from cosim.scenario.extends import TAGGED, read_extended
from cosim.scenario.loading import format_validation
from cosim.scenario.resolve import ResolvedScenario, resolve
from cosim.scenario.schema import Scenario, ScenarioError, folder_name_problem
from cosim.scenario.yaml_file import read_mapping
from cosim.scenario.yaml_input import read_yaml
from model.parameters import StewartParameters

__all__ = [
    "METRIC_GROUPS",
    "Case",
    "Sweep",
    "SweepError",
    "SweepFile",
    "case_count",
    "check_path",
    "load_sweep",
    "scenario_identity",
    "set_path",
]


@dataclass(frozen=True)
class Case:
    """One run of the sweep: its position, its columns (axis values), the complete scenario mapping, the resolved scenario."""

    index: int
    columns: dict[str, Any]
    data: dict[str, Any]
    spec: ResolvedScenario = field(repr=False)


@dataclass(frozen=True)
class Sweep:
    """A loaded sweep: the file's content, where it is, its cases and the column names of the axes."""

    source: Path
    file: SweepFile
    raw: dict[str, Any]
    name: str
    cases: list[Case]
    axis_columns: list[str]
    grid_shape: tuple[str, str] | None
    """the two axis columns of a sweep that is a single two-axis grid (gets heat maps), else None."""


# ---- paths ---------------------------------------------------------------------------------------
def _unwrap(tp: Any) -> list[Any]:
    """The concrete types an annotation allows (Optional, Annotated and unions opened)."""
    origin = typing.get_origin(tp)
    if origin is Annotated:
        return _unwrap(typing.get_args(tp)[0])
    if origin in (Union, types.UnionType):
        return [t for a in typing.get_args(tp) for t in _unwrap(a)]
    return [tp]


def _check_in(types_: list[Any], path: list[PathItem], done: list[PathItem]) -> str | None:
    """Why ``path`` does not name a field below a value of one of ``types_`` (None when it does)."""
    if not path:
        return None
    head, rest = path[0], path[1:]
    reasons = []
    for tp in types_:
        if tp is Any:
            return None
        if isinstance(tp, type) and issubclass(tp, BaseModel):
            fields = tp.model_fields
            if isinstance(head, str) and head in fields:
                if tp is Scenario and head == "name":
                    return "the scenario name is set per case by the sweep"
                sub = _unwrap(fields[head].annotation)
                if done == ["plant"] and head == "parameters":
                    sub = [StewartParameters]  # plant.parameters are overrides of the parameters' model
                reason = _check_in(sub, rest, [*done, head])
                if reason is None:
                    return None
                reasons.append(reason)
            else:
                reasons.append(f"{'.'.join(map(str, done)) or 'the scenario'} has no field {head!r} (fields: {', '.join(fields)})")
            continue
        origin = typing.get_origin(tp)
        if origin is dict and isinstance(head, str):
            return None if not rest or _unwrap(typing.get_args(tp)[1]) == [Any] else f"{head!r} holds a single value, not {rest!r}"
        if origin is tuple and isinstance(head, int):
            args = typing.get_args(tp)
            if 0 <= head < len(args):
                return _check_in(_unwrap(args[head]), rest, [*done, head])
            reasons.append(f"index {head} is outside {'.'.join(map(str, done))} (length {len(args)})")
            continue
        if origin is list and isinstance(head, int):
            return _check_in(_unwrap(typing.get_args(tp)[0]), rest, [*done, head])
    return reasons[0] if reasons else f"{'.'.join(map(str, done))} is a single value: nothing below it named {head!r}"


def check_path(path: list[PathItem]) -> str | None:
    """Why ``path`` names no scenario field (None when it does), e.g. ``plant.parameters.legs has no field 'dampng'``."""
    return _check_in([Scenario], list(path), [])


def set_path(data: dict[str, Any], path: list[PathItem], value: Any) -> None:
    """Set ``data[path[0]][path[1]]... = value`` in place, making the mappings on the way (lists and tuples copied as lists)."""
    node: Any = data
    for i, key in enumerate(path[:-1]):
        nxt = node[key] if (isinstance(node, list) and isinstance(key, int)) else (node.get(key) if isinstance(node, dict) else None)
        if nxt is None:
            nxt = [] if isinstance(path[i + 1], int) else {}
        elif isinstance(nxt, tuple | list):
            nxt = list(nxt)
        elif isinstance(nxt, dict):
            nxt = dict(nxt)
        node[key] = nxt
        node = nxt
    last = path[-1]
    if isinstance(node, list) and isinstance(last, int):
        while len(node) <= last:
            node.append(None)
    node[last] = value


def _column(path: list[PathItem] | None, name: str | None) -> str:
    return name if name is not None else ".".join(str(p) for p in path or [])


# ---- expansion ------------------------------------------------------------------------------------
Point = tuple[list[tuple[list[PathItem], Any]], dict[str, Any]]
"""(changes, columns) of one point of a block."""


def _targets(item: Axis | Variable, value: Any) -> list[tuple[list[PathItem], Any]]:
    if item.path is not None:
        return [(item.path, value)]
    scale = item.scale or [1.0] * len(item.paths or [])
    return [(p, value * s) for p, s in zip(item.paths or [], scale, strict=True)]


def _given(x: float | None, what: str, v: Variable) -> float:
    if x is None:  # the schema's validator requires it for this distribution: reaching here is a bug
        raise ValueError(f"{v.distribution} variable {v.name or v.path}: {what} is not set")
    return x


def _draw(v: Variable, rng: np.random.Generator, count: int) -> list[float]:
    if v.distribution == "uniform":
        return [float(x) for x in rng.uniform(_given(v.low, "low", v), _given(v.high, "high", v), count)]
    if v.distribution == "log-uniform":
        return [float(x) for x in np.exp(rng.uniform(math.log(v.low or 1.0), math.log(v.high or 1.0), count))]
    out: list[float] = []
    lo, hi = -math.inf if v.low is None else v.low, math.inf if v.high is None else v.high
    for _ in range(1000 * count):
        x = float(rng.normal(_given(v.mean, "mean", v), _given(v.std, "std", v)))
        if lo <= x <= hi:
            out.append(x)
            if len(out) == count:
                return out
    raise ValueError(f"normal({v.mean}, {v.std}) truncated to [{lo}, {hi}]: almost no draws fall inside")


def _points(block: Any) -> list[Point]:
    if isinstance(block, GridBlock):
        pts = []
        for combo in itertools.product(*[a.values for a in block.grid]):
            changes = [t for a, v in zip(block.grid, combo, strict=True) for t in _targets(a, v)]
            pts.append((changes, {_column(a.path, a.name): v for a, v in zip(block.grid, combo, strict=True)}))
        return pts
    if isinstance(block, ZipBlock):
        pts = []
        for i in range(len(block.zip[0].values)):
            pts.append(
                ([t for a in block.zip for t in _targets(a, a.values[i])], {_column(a.path, a.name): a.values[i] for a in block.zip})
            )
        return pts
    if isinstance(block, RandomBlock):
        r = block.random
        rng = np.random.default_rng(r.seed)
        draws = [_draw(v, rng, r.count) for v in r.variables]
        return [
            (
                [t for v, d in zip(r.variables, draws, strict=True) for t in _targets(v, d[i])],
                {_column(v.path, v.name): d[i] for v, d in zip(r.variables, draws, strict=True)},
            )
            for i in range(r.count)
        ]
    return [([(s.path, s.value) for s in c.set], {"case": c.name, **c.labels}) for c in block.cases]


def _items(block: Any) -> list[tuple[str, list[PathItem]]]:
    """(where in the file, path) of every path a block sets."""
    if isinstance(block, GridBlock | ZipBlock):
        kind, axes = ("grid", block.grid) if isinstance(block, GridBlock) else ("zip", block.zip)
        return [(f"{kind}[{i}]", p) for i, a in enumerate(axes) for p in ([a.path] if a.path else a.paths or [])]
    if isinstance(block, RandomBlock):
        return [
            (f"random.variables[{i}]", p) for i, v in enumerate(block.random.variables) for p in ([v.path] if v.path else v.paths or [])
        ]
    return [(f"cases[{i}].set[{j}]", s.path) for i, c in enumerate(block.cases) for j, s in enumerate(c.set)]


def _sweep_field(loc: tuple[Any, ...]) -> str:
    """``axes[0].grid[1].values`` from pydantic's location (a block's tag is not repeated)."""
    kept = [x for i, x in enumerate(loc) if not (i > 0 and x == loc[i - 1] and x in BLOCK_KINDS)]
    return "".join(f"[{x}]" if isinstance(x, int) else (f".{x}" if i else str(x)) for i, x in enumerate(kept)) or "(root)"


def _format_errors(source: Path, exc: ValidationError) -> str:
    """One line per error: ``file: axes[0].grid[1].values = value: message``."""
    return format_validation(source, exc, schema="sweep", field_path=_sweep_field)


# ---- loading --------------------------------------------------------------------------------------
def _read_yaml(path: Path, what: str) -> Any:
    return read_yaml(path, what, SweepError)  # bounded: size, nodes with aliases expanded, depth


def _absolute_files(data: dict[str, Any], here: Path) -> None:
    """Make the file fields of a scenario mapping absolute (relative to ``here``)."""
    for section, key in PATH_FIELDS:
        value = data.get(section, {}).get(key) if isinstance(data.get(section), dict) else None
        if isinstance(value, str):
            data[section] = {**data[section], key: str((here / value).resolve())}


def _base(file: SweepFile, source: Path) -> tuple[dict[str, Any], Path]:
    """(base scenario mapping with absolute file paths, the path scenario errors are reported against)."""
    if isinstance(file.base, dict):
        data, where = dict(file.base), source
    else:
        where = (source.parent / file.base).resolve()
        if not where.is_file():
            raise SweepError(f"{source}: base = {file.base!r}: file not found (looked for {where})")
        try:
            data = read_extended(where).data
        except ScenarioError as exc:
            raise SweepError(f"{source}: base = {file.base!r}: {exc}") from None
    _absolute_files(data, where.parent)
    return data, where


def _case_scenario(case: NamedCase, source: Path, base: dict[str, Any], where: Path) -> NamedCase:
    """A case that names a scenario file extending the sweep's base: that file's fields as the case's first changes."""
    path = source.parent / str(case.scenario)
    try:
        own = read_mapping(path)
    except ScenarioError as exc:
        raise SweepError(f"{source}: case {case.name!r}: {exc}") from None
    parent = own.pop("extends", None)
    if not isinstance(parent, str) or (path.parent / parent).resolve() != where:
        raise SweepError(f"{path}: extends = {parent!r}: the scenario of sweep case {case.name!r} must extend the sweep's base ({where})")
    _absolute_files(own, path.parent)
    changes: list[Setting] = []
    for p, value in _leaves(own, base, []):
        if (why := check_path(p)) is not None:
            raise SweepError(f"{path}: {'.'.join(map(str, p))}: {why}")
        changes.append(Setting(path=p, value=value))
    return case.model_copy(update={"set": [*changes, *case.set]})


def _leaves(own: dict[str, Any], base: dict[str, Any], prefix: list[PathItem]) -> list[tuple[list[PathItem], Any]]:
    """The (path, value) changes that merge the mapping ``own`` into ``base`` as extends does (cosim.scenario.extends)."""
    out: list[tuple[list[PathItem], Any]] = []
    for key, value in own.items():
        old = base.get(key)
        old = old if isinstance(old, dict) else {}
        retyped = not prefix and key in TAGGED and isinstance(value, dict) and value.get("type", old.get("type")) != old.get("type")
        if isinstance(value, dict) and not retyped:
            out.extend(_leaves(value, old, [*prefix, key]))
        else:
            out.append(([*prefix, key], value))
    return out


def load_sweep(path: str | Path, duration: float | None = None) -> Sweep:
    """Read, validate and expand a sweep file; every case resolved (raises :class:`SweepError`, nothing run or written).

    ``duration`` [s] replaces the base scenario's (``--duration``: a shorter campaign with the same axes).
    """
    source = Path(path)
    raw = _read_yaml(source, "sweep file")
    if not isinstance(raw, dict):
        raise SweepError(f"{source}: expected a mapping of sweep fields, got {type(raw).__name__}")
    if not raw.get("axes"):
        raise SweepError(f"{source}: axes = {raw.get('axes')!r}: the sweep is empty (give at least one grid, zip, random or cases block)")
    try:
        file = SweepFile.model_validate(raw)
    except ValidationError as exc:
        raise SweepError(_format_errors(source, exc)) from None
    for i, s in enumerate(file.set):
        if (why := check_path(s.path)) is not None:
            raise SweepError(f"{source}: set[{i}].path = {s.path!r}: {why}")
    for b, block in enumerate(file.axes):
        for place, p in _items(block):
            if (why := check_path(p)) is not None:
                raise SweepError(f"{source}: axes[{b}].{place}.path = {p!r}: {why}")
    for m in [*(file.metrics or []), file.worst.metric, *file.plot_metrics]:
        if m.split(".")[0] not in METRIC_GROUPS:
            raise SweepError(f"{source}: metric {m!r}: unknown (metric names start with one of {', '.join(METRIC_GROUPS)})")
    base, where = _base(file, source)
    file = _with_case_scenarios(file, source, base, where)
    for s in file.set:
        set_path(base, s.path, s.value)
    if duration is not None:
        base["duration"] = duration
    name = file.name or source.stem
    if (why := folder_name_problem(name)) is not None:
        raise SweepError(f"{source}: the sweep's name {name!r} (the file name without .yaml): {why}; give it a name")
    check_case_count(source, file)  # before any case is built
    try:
        per_block = [_points(b) for b in file.axes]
    except ValueError as exc:
        raise SweepError(f"{source}: axes: {exc}") from None
    axis_columns = list(dict.fromkeys(c for pts in per_block for c in pts[0][1]))
    cases = []
    for index, combo in enumerate(itertools.product(*per_block)):
        data = _copy(base)
        columns: dict[str, Any] = {}
        for changes, cols in combo:
            for p, v in changes:
                set_path(data, p, v)
            columns.update(cols)
        _absolute_files(data, source.parent)  # the axes' file values (the base's are absolute already)
        data["name"] = f"{name}-{index:04d}"
        data.setdefault("outputs", {})
        data["outputs"] = {**data["outputs"], "plots": file.outputs.plots, "animation": file.outputs.animation}
        cases.append(Case(index, columns, data, _resolve(data, where, source, index, columns)))
    refuse_duplicates(source, cases)
    if not cases:  # pragma: no cover (every block has at least one point)
        raise SweepError(f"{source}: the sweep has no cases")
    grids = [b for b in file.axes if isinstance(b, GridBlock)]
    two = len(file.axes) == 1 and len(grids) == 1 and len(grids[0].grid) == 2
    shape = (axis_columns[0], axis_columns[1]) if two else None
    return Sweep(source, file, raw, name, cases, axis_columns, shape)


def _with_case_scenarios(file: SweepFile, source: Path, base: dict[str, Any], where: Path) -> SweepFile:
    """The sweep file with each case that names a scenario file turned into that file's changes."""
    axes = []
    for block in file.axes:
        if isinstance(block, CasesBlock) and any(c.scenario for c in block.cases):
            block = block.model_copy(update={"cases": [_case_scenario(c, source, base, where) if c.scenario else c for c in block.cases]})
        axes.append(block)
    return file.model_copy(update={"axes": axes})


def _copy(data: Any) -> Any:
    if isinstance(data, dict):
        return {k: _copy(v) for k, v in data.items()}
    if isinstance(data, list | tuple):
        return [_copy(v) for v in data]
    return data


def _resolve(data: dict[str, Any], where: Path, source: Path, index: int, columns: dict[str, Any]) -> ResolvedScenario:
    label = ", ".join(f"{k} = {v!r}" for k, v in columns.items())
    try:
        scenario = Scenario.model_validate(data)
        return resolve(scenario, where)
    except ValidationError as exc:
        detail = format_validation(where, exc)
    except ScenarioError as exc:
        detail = str(exc)
    raise SweepError(f"{source}: case {index} ({label}): the scenario schema refuses it:\n  " + detail.replace("\n", "\n  "))
