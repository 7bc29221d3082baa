"""What an output folder owns: the files its own run wrote, listed in its manifest; nothing else is ever deleted.

A folder written by a staged run (``cosim.execution.folder``) holds a manifest, ``COMPLETE``: a JSON object whose
``entries`` are the relative paths (files and folders) the run wrote. A run folder of an earlier version (``COMPLETE``
holding a process id) owns what its ``summary.json`` files list (and its ``compare`` sub-folders theirs).

The rules every command that writes an output folder follows (``stewart-run``, ``stewart-sweep``, ``stewart-design``:
the design tool writes its DIR as a staged run too, with this manifest; the older ``.stewart-design.json`` that
earlier versions of it wrote, listing ``files``, is read as a manifest):

- :func:`real_folder`: ``--out`` is followed through symbolic links (the link's target is the folder written; the link
  stays); a dangling link, a link loop or a file is refused.
- :func:`check_out_folder`: refused, before any work, when the folder holds a file that no earlier run of ours wrote
  (the message names one; ``force=True`` keeps such files, carried into the new folder), when an input of the run
  (the scenario file, its CSV, its FMU) is inside it (the swap would remove it), or when it lies inside another
  run's folder (that run's next swap would take it away).
- :func:`carry_over` and :func:`remove_owned`: at the swap, files the run does not own are moved into the new folder,
  and only the manifest's entries of the old folder are deleted.

Every refusal is an :class:`OwnershipError` whose message names the folder and the file.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
from collections.abc import Iterable
from pathlib import Path

__all__ = [
    "MANIFEST",
    "OwnershipError",
    "carry_over",
    "check_out_folder",
    "foreign_entries",
    "owned_entries",
    "real_folder",
    "remove_owned",
    "write_manifest",
]

MANIFEST = "COMPLETE"
_KIND = "stewart-stabiliser output folder"
_LEGACY_DESIGN = ".stewart-design.json"


class OwnershipError(ValueError):
    """An output folder that a run must not write (foreign files, an input inside, a dangling link, ...)."""


def real_folder(out: Path, option: str = "--out") -> Path:
    """``out`` absolute with every symbolic link followed (its target is written, never the link replaced)."""
    out = Path(out).absolute()
    if out.is_symlink() and not out.exists():
        try:
            real = out.resolve(strict=False)
        except (OSError, RuntimeError):
            raise OwnershipError(f"{option} {out}: a symbolic link loop") from None
        raise OwnershipError(f"{option} {out}: a symbolic link to {os.readlink(out)}, which does not exist ({real})")
    try:
        real = out.resolve(strict=False)
    except (OSError, RuntimeError):
        raise OwnershipError(f"{option} {out}: a symbolic link loop") from None
    if real.exists() and not real.is_dir():
        raise OwnershipError(f"{option} {out}: is a file, not a folder")
    return real


def _manifest(folder: Path) -> dict | None:
    try:
        doc = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) and isinstance(doc.get("entries"), list) else None


def _listed_in_summary(folder: Path, prefix: str) -> set[str]:
    try:
        files = json.loads((folder / "summary.json").read_text(encoding="utf-8")).get("files", [])
    except (OSError, ValueError, AttributeError):
        return set()
    return {prefix + f["name"] for f in files if isinstance(f, dict) and isinstance(f.get("name"), str)}


def _legacy_design_entries(folder: Path) -> set[str] | None:
    """What an earlier version of ``stewart-design`` wrote: its manifest's ``files`` and the folders holding them."""
    try:
        files = json.loads((folder / _LEGACY_DESIGN).read_text(encoding="utf-8"))["files"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if not isinstance(files, list):
        return None
    owned = {_LEGACY_DESIGN} | {f for f in files if isinstance(f, str)}
    return owned | {p.as_posix() for f in owned for p in Path(f).parents if p != Path(".")}


def owned_entries(folder: Path) -> set[str] | None:
    """The relative paths ``folder``'s own run wrote (its manifest), or None when it is not a run folder of ours."""
    folder = Path(folder)
    doc = _manifest(folder)
    if doc is not None:
        return {str(e) for e in doc["entries"]} | {MANIFEST}
    if not (folder / MANIFEST).is_file():
        return _legacy_design_entries(folder)
    owned = {MANIFEST} | _listed_in_summary(folder, "")  # a run folder of an earlier version: its summary's files
    with contextlib.suppress(OSError):
        for sub in folder.iterdir():
            if sub.is_dir() and not sub.is_symlink() and (sub / "summary.json").is_file():
                owned |= {sub.name} | _listed_in_summary(sub, f"{sub.name}/")
    if not (folder / "summary.json").is_file():
        owned |= {"comparison.json", "comparison.png"}
    return owned


def _walk(folder: Path) -> list[tuple[str, bool]]:
    """(relative path, is a folder) of everything below ``folder``, parents before children; links not followed."""
    out: list[tuple[str, bool]] = []
    for root, dirs, files in os.walk(folder):
        rel = Path(root).relative_to(folder)
        out += [((rel / d).as_posix(), not (Path(root) / d).is_symlink()) for d in sorted(dirs)]
        out += [((rel / f).as_posix(), False) for f in sorted(files)]
    return out


def foreign_entries(folder: Path) -> list[str]:
    """Relative paths below ``folder`` that its own run did not write (a foreign folder is named, not its content)."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    owned = owned_entries(folder) or set()
    foreign: list[str] = []
    for rel, _ in _walk(folder):
        if rel not in owned and not any(rel.startswith(f + "/") for f in foreign):
            foreign.append(rel)
    return foreign


def _inside(path: Path, folder: Path) -> bool:
    return path == folder or folder in path.parents


def check_out_folder(out: Path, inputs: Iterable[Path] = (), force: bool = False, option: str = "--out") -> Path:
    """The real output folder (:func:`real_folder`) after the module's checks (raises :class:`OwnershipError`)."""
    real = real_folder(out, option)
    for f in inputs:
        src = Path(f).absolute().resolve()
        if _inside(src, real):
            raise OwnershipError(
                f"{option} {out}: holds the run's input {src}; the new outputs replace the folder: choose a folder that does not contain it"
            )
    for parent in real.parents:
        if owned_entries(parent) is not None:
            raise OwnershipError(
                f"{option} {out}: inside the run folder {parent}, whose next run would replace it; choose a folder outside it"
            )
    foreign = foreign_entries(real)
    if foreign and not force:
        more = f" (and {len(foreign) - 1} more)" if len(foreign) > 1 else ""
        raise OwnershipError(
            f"{option} {out}: holds {real / foreign[0]}{more}, which no earlier run wrote; choose an empty or new folder, "
            "or give --force to write there (such files are kept, moved into the new run folder)"
        )
    return real


def write_manifest(folder: Path, pid: int) -> None:
    """``COMPLETE`` listing everything now in ``folder`` (call when the run has written all of it)."""
    entries = [rel for rel, _ in _walk(folder) if rel != MANIFEST]
    doc = {"kind": _KIND, "pid": pid, "entries": entries}
    tmp = folder / f".{MANIFEST}.tmp-{pid}"
    with tmp.open("w", encoding="utf-8") as fh:
        json.dump(doc, fh, indent=1)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, folder / MANIFEST)


def carry_over(old: Path, new: Path) -> list[str]:
    """Move what ``old``'s run did not write into ``new`` (a name ``new`` has already gets ``.kept-<n>``); the names moved."""
    moved: list[str] = []
    if not old.is_dir():
        return moved
    for rel in foreign_entries(old):
        dst = new / rel
        n = 1
        while dst.exists() or dst.is_symlink():
            dst = new / f"{rel}.kept-{n}"
            n += 1
        dst.parent.mkdir(parents=True, exist_ok=True)
        os.rename(old / rel, dst)
        moved.append(rel)
    return moved


def remove_owned(folder: Path) -> list[str]:
    """Delete the entries ``folder``'s run wrote, and ``folder`` when nothing else is left; what is left (relative paths).

    A folder without a manifest keeps all it holds (its content is not known to be ours).
    """
    owned = owned_entries(folder) or set()  # without a manifest nothing is known to be ours: only an empty folder goes
    for rel, is_dir in reversed(_walk(folder)):  # children before parents
        if rel in owned:
            p = folder / rel
            with contextlib.suppress(OSError):
                p.rmdir() if is_dir else p.unlink()
    left = [rel for rel, _ in _walk(folder)]
    if not left:
        with contextlib.suppress(OSError):
            folder.rmdir()
    return left


def remove_tree(folder: Path) -> None:
    """Delete a folder that only this process wrote (a staging folder before its manifest)."""
    shutil.rmtree(folder, ignore_errors=True)
