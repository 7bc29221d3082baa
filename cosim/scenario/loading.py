"""Reading a scenario file: UTF-8 YAML without duplicate keys, validated against the schema (``cosim.scenario.schema``).

Nothing is written before validation passes; every error is a ``ScenarioError`` naming the file, the field and the value.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from cosim.scenario.schema import Scenario, ScenarioError
from cosim.scenario.yaml_input import UniqueKeyLoader, read_yaml

__all__ = ["UniqueKeyLoader", "format_validation", "load_scenario"]


MAX_SHOWN = 200
"""characters of a refused value shown in a message (a huge list where a number goes is cut, not printed whole)."""
MAX_ERRORS = 20
"""errors listed in a message; the rest are counted."""


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= MAX_SHOWN else f"{text[:MAX_SHOWN]}... ({len(text)} characters)"


def _field_path(loc: tuple[Any, ...]) -> str:
    parts: list[str] = []
    for i, item in enumerate(loc):
        # pydantic puts the discriminator tag of a tagged union into the location: drop it
        if i > 0 and loc[i - 1] == "base_motion" and item in ("paper", "csv", "still"):
            continue
        parts.append(f"[{item}]" if isinstance(item, int) else ("." if parts else "") + str(item))
    return "".join(parts) or "(root)"


def format_validation(
    source: Path, exc: ValidationError, schema: str = "scenario", field_path: Callable[[tuple[Any, ...]], str] = _field_path
) -> str:
    """One line per error, naming the file, the field (``field_path`` of pydantic's location) and the value."""
    lines = []
    for err in exc.errors()[:MAX_ERRORS]:
        field = field_path(err["loc"])
        if err["type"] == "missing":
            lines.append(f"{source}: {field}: required field is missing")
        elif err["type"] == "extra_forbidden":
            lines.append(f"{source}: {field} = {_shown(err.get('input'))}: unknown key (not part of the {schema} schema)")
        else:
            lines.append(f"{source}: {field} = {_shown(err.get('input'))}: {err['msg']}")
    if exc.error_count() > MAX_ERRORS:
        lines.append(f"{source}: ... and {exc.error_count() - MAX_ERRORS} more errors")
    return "\n".join(lines)


def load_scenario(path: str | Path, overrides: dict[str, Any] | None = None) -> Scenario:
    """Read and validate a scenario file; ``overrides`` replace top-level keys (e.g. ``{"duration": 2.0}``).

    The file must be UTF-8 YAML without duplicate keys, within the limits of ``cosim.scenario.yaml_input``.
    """
    path = Path(path)
    data = read_yaml(path, "scenario file", ScenarioError)
    if not isinstance(data, dict):
        raise ScenarioError(f"{path}: expected a mapping of scenario fields, got {type(data).__name__}")
    data = {**data, **(overrides or {})}
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(format_validation(path, exc)) from None
