"""Reading a scenario file: UTF-8 YAML without duplicate keys, validated against the schema (``cosim.scenario.schema``).

Nothing is written before validation passes; every error is a ``ScenarioError`` naming the file, the field and the value.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from cosim.scenario.schema import Scenario, ScenarioError

__all__ = ["UniqueKeyLoader", "format_validation", "load_scenario"]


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
    for err in exc.errors():
        field = field_path(err["loc"])
        if err["type"] == "missing":
            lines.append(f"{source}: {field}: required field is missing")
        elif err["type"] == "extra_forbidden":
            lines.append(f"{source}: {field} = {err.get('input')!r}: unknown key (not part of the {schema} schema)")
        else:
            lines.append(f"{source}: {field} = {err.get('input')!r}: {err['msg']}")
    return "\n".join(lines)


class UniqueKeyLoader(yaml.SafeLoader):
    """yaml.SafeLoader that refuses a mapping with the same key twice (PyYAML keeps the last one silently)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: dict[Any, Any] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            try:
                duplicate = key in seen
            except TypeError:
                continue  # unhashable key: the base constructor reports it
            if duplicate:
                raise yaml.constructor.ConstructorError(
                    "while constructing a mapping", node.start_mark, f"found duplicate key {key!r}", key_node.start_mark
                )
            seen[key] = key_node
        return super().construct_mapping(node, deep=deep)


def load_scenario(path: str | Path, overrides: dict[str, Any] | None = None) -> Scenario:
    """Read and validate a scenario file; ``overrides`` replace top-level keys (e.g. ``{"duration": 2.0}``).

    The file must be UTF-8 YAML without duplicate keys.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read the scenario file: {exc.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not a UTF-8 text file (byte {exc.start}: {raw[exc.start : exc.start + 1]!r})") from None
    try:
        data = yaml.load(text, Loader=UniqueKeyLoader)  # a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{path}: not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ScenarioError(f"{path}: expected a mapping of scenario fields, got {type(data).__name__}")
    data = {**data, **(overrides or {})}
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(format_validation(path, exc)) from None
