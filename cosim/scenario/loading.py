"""Reading a scenario file: UTF-8 YAML without duplicate keys, validated against the schema (``cosim.scenario.schema``).

Nothing is written before validation passes; every error is a ``ScenarioError`` naming the file, the field and the value.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from cosim.scenario.extends import read_extended
from cosim.scenario.schema import Scenario, ScenarioError
from cosim.scenario.yaml_file import UniqueKeyLoader

__all__ = ["UniqueKeyLoader", "format_validation", "load_scenario"]


MAX_SHOWN = 200
"""characters of a refused value shown in a message (a huge list where a number goes is cut, not printed whole)."""
MAX_ERRORS = 20
"""errors listed in a message; the rest are counted."""


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= MAX_SHOWN else f"{text[:MAX_SHOWN]}... ({len(text)} characters)"


def _without_tags(loc: tuple[Any, ...]) -> tuple[Any, ...]:
    """pydantic puts the discriminator tag of a tagged union into the location: drop it."""
    return tuple(
        item for i, item in enumerate(loc) if not (i > 0 and loc[i - 1] == "base_motion" and item in ("paper", "sea_state", "csv", "still"))
    )


def _field_path(loc: tuple[Any, ...]) -> str:
    parts: list[str] = []
    for item in _without_tags(loc):
        parts.append(f"[{item}]" if isinstance(item, int) else ("." if parts else "") + str(item))
    return "".join(parts) or "(root)"


def format_validation(
    source: Path | Callable[[tuple[Any, ...]], Path],
    exc: ValidationError,
    schema: str = "scenario",
    field_path: Callable[[tuple[Any, ...]], str] = _field_path,
) -> str:
    """One line per error, naming the file (``source``, or ``source(location)`` for the file that states the field), the
    field (``field_path`` of pydantic's location) and the value."""
    lines = []
    for err in exc.errors()[:MAX_ERRORS]:
        field = field_path(err["loc"])
        source_file = source(_without_tags(err["loc"])) if callable(source) else source
        if err["type"] == "missing":
            lines.append(f"{source_file}: {field}: required field is missing")
        elif err["type"] == "extra_forbidden":
            lines.append(f"{source_file}: {field} = {_shown(err.get('input'))}: unknown key (not part of the {schema} schema)")
        else:
            lines.append(f"{source_file}: {field} = {_shown(err.get('input'))}: {err['msg']}")
    if exc.error_count() > MAX_ERRORS:
        where = source(()) if callable(source) else source
        lines.append(f"{where}: ... and {exc.error_count() - MAX_ERRORS} more errors")
    return "\n".join(lines)


def load_scenario(path: str | Path, overrides: dict[str, Any] | None = None) -> Scenario:
    """Read and validate a scenario file; ``overrides`` replace top-level keys (e.g. ``{"duration": 2.0}``).

    The file must be UTF-8 YAML without duplicate keys, within the limits of
    ``cosim.scenario.yaml_input``; it may extend another (``cosim.scenario.extends``), and an error
    names the file that states the bad field.
    """
    extended = read_extended(path)
    data = {**extended.data, **(overrides or {})}
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(format_validation(extended.source_of, exc)) from None
