"""A scenario file that extends another: ``extends: ../paper_controlled_multibody.yaml`` and the fields it changes.

The file named by ``extends`` (relative to the file that states it; it may extend another in turn) is read first, then
this file's fields are merged into it: mappings merge key by key, anything else (a list, a number, a string) replaces
the value it overrides. ``base_motion`` is a tagged union: a ``base_motion`` of another ``type`` replaces the whole
mapping (the fields of one motion type mean nothing to another). Relative file paths (``base_motion.path``,
``controller.fmu``) are resolved against the file that states them. A cycle of extends is refused, and so is a chain
of more than :data:`MAX_EXTENDS` files (each read within the bounds of ``cosim.scenario.yaml_input``: the whole chain
is bounded too); every error names the file that holds the bad field (:meth:`Extended.source_of`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cosim.scenario.schema import ScenarioError
from cosim.scenario.yaml_file import read_mapping

__all__ = ["FILE_FIELDS", "MAX_EXTENDS", "TAGGED", "Extended", "read_extended"]

MAX_EXTENDS = 16
"""most files in a chain of extends (the project's deepest is two)."""

FILE_FIELDS = (("base_motion", "path"), ("controller", "fmu"))
"""scenario fields that name a file, relative to the scenario file that states them."""
TAGGED = ("base_motion",)
"""top-level mappings whose ``type`` selects their fields: another type replaces the mapping instead of merging into it."""


@dataclass(frozen=True)
class Extended:
    """A scenario mapping with its extends applied, and the file each field came from (``origins``: field path -> file)."""

    data: dict[str, Any]
    origins: dict[tuple[Any, ...], Path]
    files: tuple[Path, ...]

    def source_of(self, loc: tuple[Any, ...]) -> Path:
        """The file that states the field at ``loc`` (or the nearest mapping above it); the extending file by default."""
        for n in range(len(loc), 0, -1):
            found = self.origins.get(tuple(loc[:n]))
            if found is not None:
                return found
        return self.files[0]


def read_extended(path: str | Path) -> Extended:
    """The mapping of the scenario file ``path`` with its chain of extends merged in (module docstring)."""
    return _read(Path(path), ())


def _read(path: Path, chain: tuple[Path, ...]) -> Extended:
    here = path.resolve()
    if here in chain:
        cycle = " -> ".join(str(p) for p in (*chain, here))
        raise ScenarioError(f"{chain[-1]}: extends = {str(here)!r}: a cycle of extends ({cycle})")
    if len(chain) >= MAX_EXTENDS:
        raise ScenarioError(f"{chain[0]}: a chain of more than {MAX_EXTENDS} extends (cosim.scenario.extends.MAX_EXTENDS), at {path}")
    own = read_mapping(path)
    parent_name = own.pop("extends", None)
    if parent_name is None:
        return Extended(own, _origins(own, (), path), (path,))
    if not isinstance(parent_name, str) or not parent_name:
        raise ScenarioError(f"{path}: extends = {parent_name!r}: must be the path of a scenario file (relative to this file)")
    parent_path = path.parent / parent_name
    if not parent_path.is_file():
        raise ScenarioError(f"{path}: extends = {parent_name!r}: file not found (looked for {parent_path.resolve()})")
    parent = _read(parent_path, (*chain, here))
    data = _absolute_files(parent.data, parent_path.parent)
    origins = dict(parent.origins)
    for key, value in own.items():
        replaced = key in TAGGED and isinstance(value, dict) and isinstance(data.get(key), dict)
        if replaced and value.get("type", data[key].get("type")) != data[key].get("type"):
            origins = {loc: f for loc, f in origins.items() if loc[:1] != (key,)}
            data[key] = value
        else:
            data[key] = _merge(data.get(key), value)
    origins.update(_origins(own, (), path))
    return Extended(data, origins, (path, *parent.files))


def _merge(old: Any, new: Any) -> Any:
    """``new`` over ``old``: mappings key by key, anything else replaced."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = dict(old)
        for k, v in new.items():
            out[k] = _merge(old.get(k), v)
        return out
    return new


def _origins(data: Any, prefix: tuple[Any, ...], path: Path) -> dict[tuple[Any, ...], Path]:
    """Every field path of ``data`` (mappings recursed) -> ``path``."""
    out: dict[tuple[Any, ...], Path] = {}
    if isinstance(data, dict):
        for k, v in data.items():
            out[(*prefix, k)] = path
            out.update(_origins(v, (*prefix, k), path))
    return out


def _absolute_files(data: dict[str, Any], here: Path) -> dict[str, Any]:
    """A copy of ``data`` with its file fields made absolute (relative to ``here``, the folder of the file that states them)."""
    out = dict(data)
    for section, key in FILE_FIELDS:
        node = out.get(section)
        if isinstance(node, dict) and isinstance(node.get(key), str):
            out[section] = {**node, key: str((here / node[key]).resolve())}
    return out
