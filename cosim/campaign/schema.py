"""The sweep file's schema (pydantic, unknown keys rejected): a base scenario and the axes a campaign varies.

A sweep file is YAML (unknown keys rejected, like a scenario; every error a :class:`SweepError` naming the file, the
field and the value)::

    name: damping_vs_payload          # default: the file name without .yaml
    base: ../scenarios/paper_controlled_multibody.yaml   # a scenario file (relative to this file), or a mapping inline
    set:                              # fixed changes to the base for every case
      - {path: [outputs, animation], value: false}
    axes:                             # blocks; the cases are the cartesian product of the blocks
      - grid:                         # cartesian product of its axes
          - {path: [plant, parameters, legs, damping], values: [0, 2, 8]}
          - {path: [controller, parameters, "k1[2]"], values: [1.0, 2.0]}
      - zip:                          # its axes paired element by element (same length)
          - {path: [base_motion, path], values: [a.csv, b.csv]}
          - {path: [metrics, settling_time], values: [40, 45]}
      - random: {seed: 1, count: 500, variables: [{path: [...], distribution: uniform, low: 0, high: 10}]}
      - cases:                        # named cases, each its own set of changes
          - {name: delay, labels: {varies: "1 step delay"}, set: [{path: [realism, measurement_delay_steps], value: 1}]}
          - {name: lag, scenario: ../scenarios/robustness/actuator_lag_5ms.yaml}   # extends the base: its fields
    metrics: [rotation_attenuation, leg_force]   # metric names or groups of summary.json's metrics; default all
    outputs: {keep: false, plots: false, animation: false}
    worst: {metric: rotation_attenuation, lowest_is_worst: true, count: 5}
    attempts: 3                       # a case whose worker dies is run at most this often (LocalCluster)

A path is a YAML list so that FMU variable names with dots and brackets stay whole. ``paths`` (with ``scale``, one factor
per path) sets several fields from one value (``name`` then required): e.g. both leg masses from one scale factor.
Random distributions: ``uniform`` (low, high), ``normal`` (mean, std; optional low / high truncate it: draws outside
are drawn again), ``log-uniform`` (0 < low < high). File paths given as axis values (``[base_motion, path]``,
``[controller, fmu]``) are relative to the sweep file; the base's own are relative to the base file.

``cosim.campaign.spec.load_sweep`` reads a file against this schema and expands it into cases.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, model_validator

from cosim.scenario.schema import folder_name_problem

__all__ = [
    "BLOCK_KINDS",
    "MAX_CASES",
    "METRIC_GROUPS",
    "PATH_FIELDS",
    "Axis",
    "CasesBlock",
    "GridBlock",
    "NamedCase",
    "RandomBlock",
    "RandomSpec",
    "Setting",
    "SweepError",
    "SweepFile",
    "Variable",
    "ZipBlock",
]

PathItem = str | int
Finite = Annotated[float, Field(allow_inf_nan=False)]
MAX_CASES = 1_000_000
"""most cases a sweep may have; the count (the product of the blocks' sizes) is checked before any case is built."""
METRIC_GROUPS = (
    "window",
    "translation_error",
    "rotation",
    "leg_force",
    "end_stop_hits",
    "max_jacobian_cond",
    "max_closure_residual_m",
    "uncontrolled_baseline",
    "translation_attenuation",
    "rotation_attenuation",
    "governor",
    "real_time_factor",
    "saturated_samples",
    "samples",
)
"""top-level names of ``summary.json``'s ``metrics`` (the evaluation of ``cosim.metrics``, and the real-time factor)."""
PATH_FIELDS = (("base_motion", "path"), ("controller", "fmu"))
"""scenario fields that name a file: made absolute when the sweep is loaded, hashed by content in a case's key."""


class SweepError(ValueError):
    """A sweep that cannot run; the message names the file, the field and the value."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Setting(_Strict):
    """One fixed change: a field of the scenario and its value."""

    path: list[PathItem] = Field(min_length=1)
    value: Any


class Axis(_Strict):
    """One varied quantity of a grid or zip block: a field (``path``) or several (``paths`` times ``scale``) and its values."""

    path: list[PathItem] | None = Field(None, min_length=1)
    paths: list[list[PathItem]] | None = Field(None, min_length=1)
    scale: list[float] | None = None
    name: str | None = None
    values: list[Any] = Field(min_length=1)

    @model_validator(mode="after")
    def _one_target(self) -> Axis:
        _check_target(self.path, self.paths, self.scale, self.name)
        return self


class Variable(_Strict):
    """One randomly drawn quantity of a random block."""

    path: list[PathItem] | None = Field(None, min_length=1)
    paths: list[list[PathItem]] | None = Field(None, min_length=1)
    scale: list[float] | None = None
    name: str | None = None
    distribution: Literal["uniform", "normal", "log-uniform"]
    low: Finite | None = None
    high: Finite | None = None
    mean: Finite | None = None
    std: Finite | None = Field(None, gt=0)

    @model_validator(mode="after")
    def _parameters(self) -> Variable:
        _check_target(self.path, self.paths, self.scale, self.name)
        lo, hi = self.low, self.high
        if self.distribution == "normal":
            if self.mean is None or self.std is None:
                raise ValueError("distribution 'normal' needs mean and std")
        elif lo is None or hi is None or self.mean is not None or self.std is not None:
            raise ValueError(f"distribution {self.distribution!r} needs low and high (and no mean / std)")
        if lo is not None and hi is not None and not lo < hi:
            raise ValueError(f"low = {lo!r} must be below high = {hi!r}")
        if self.distribution == "log-uniform" and not (lo or 0) > 0:
            raise ValueError(f"distribution 'log-uniform' needs low > 0, got {lo!r}")
        return self


class RandomSpec(_Strict):
    seed: int = Field(ge=0)
    count: int = Field(gt=0, le=MAX_CASES)
    variables: list[Variable] = Field(min_length=1)


class NamedCase(_Strict):
    name: str = Field(min_length=1)
    labels: dict[str, str] = Field(default_factory=dict, description="extra table columns, e.g. {varies: ...}")
    scenario: str | None = Field(
        None, description="a scenario file (relative to the sweep file) that extends the sweep's base: its fields are the case's changes"
    )
    set: list[Setting] = Field(default_factory=list)

    @model_validator(mode="after")
    def _folder_name(self) -> NamedCase:
        if (why := folder_name_problem(self.name)) is not None:
            raise ValueError(f"case name {self.name!r}: {why}")
        return self


class GridBlock(_Strict):
    grid: list[Axis] = Field(min_length=1)


class ZipBlock(_Strict):
    zip: list[Axis] = Field(min_length=1)

    @model_validator(mode="after")
    def _same_length(self) -> ZipBlock:
        lengths = {len(a.values) for a in self.zip}
        if len(lengths) > 1:
            raise ValueError(f"the axes of a zip block must have as many values each, got {[len(a.values) for a in self.zip]}")
        return self


class RandomBlock(_Strict):
    random: RandomSpec


class CasesBlock(_Strict):
    cases: list[NamedCase] = Field(min_length=1)

    @model_validator(mode="after")
    def _unique_names(self) -> CasesBlock:
        seen: set[str] = set()
        for c in self.cases:
            if c.name in seen:
                raise ValueError(f"case name {c.name!r} is given twice: each named case needs its own name")
            seen.add(c.name)
        return self


BLOCK_KINDS = ("grid", "zip", "random", "cases")


def _block_kind(value: Any) -> str | None:
    if isinstance(value, dict) and len(value) == 1 and next(iter(value)) in BLOCK_KINDS:
        return next(iter(value))
    if isinstance(value, BaseModel):
        return next(iter(type(value).model_fields))
    return None


Block = Annotated[
    Annotated[GridBlock, Tag("grid")]
    | Annotated[ZipBlock, Tag("zip")]
    | Annotated[RandomBlock, Tag("random")]
    | Annotated[CasesBlock, Tag("cases")],
    Discriminator(
        _block_kind,
        custom_error_type="block",
        custom_error_message="an axes block is a mapping with exactly one key: grid, zip, random or cases",
    ),
]


class SweepOutputs(_Strict):
    keep: bool = Field(False, description="write each case's run folder (timeseries.csv, summary.json; plots / animation if set)")
    plots: bool = False
    animation: bool = False


class WorstSpec(_Strict):
    metric: str = "rotation_attenuation"
    lowest_is_worst: bool = True
    count: int = Field(5, gt=0)


class SweepFile(_Strict):
    """The validated file (before expansion)."""

    name: str | None = None

    description: str = ""
    base: str | dict[str, Any]
    set: list[Setting] = Field(default_factory=list)
    axes: list[Block] = Field(min_length=1)
    metrics: list[str] | None = Field(None, min_length=1)
    plot_metrics: list[str] = Field(
        default_factory=lambda: ["rotation_attenuation", "translation_attenuation", "leg_force.peak_whole_run_N", "saturated_samples"]
    )
    outputs: SweepOutputs = SweepOutputs()
    worst: WorstSpec = WorstSpec()
    attempts: int = Field(3, ge=1, description="runs of a case whose worker dies before it is a row saying so")

    @model_validator(mode="after")
    def _name_is_a_folder_name(self) -> SweepFile:
        if self.name is not None and (why := folder_name_problem(self.name)) is not None:
            raise ValueError(f"name = {self.name!r}: {why} (the default results folder is runs/sweeps/<name>/)")
        return self


def _check_target(path: list | None, paths: list | None, scale: list | None, name: str | None) -> None:
    if (path is None) == (paths is None):
        raise ValueError("give either path or paths")
    if paths is not None:
        if name is None:
            raise ValueError("paths needs a name (the table column)")
        if scale is not None and len(scale) != len(paths):
            raise ValueError(f"scale has {len(scale)} factors for {len(paths)} paths")
    elif scale is not None:
        raise ValueError("scale goes with paths")
