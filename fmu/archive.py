"""Reproducible zip archives (the .fmu and the .ssp): the same members give the same bytes, whenever and wherever written.

Every entry gets a fixed timestamp (1980-01-01, the earliest zip can store), fixed permissions, a fixed "made by" system
and deflate at a fixed level, in the order given; nothing of the writing machine (clock, umask, file system order) enters.
The file is written beside ``out`` and renamed onto it, so a reader never sees a partial archive.
"""

from __future__ import annotations

import os
import zipfile
from collections.abc import Iterable
from pathlib import Path

__all__ = ["FIXED_DATE", "folder_members", "write_reproducible_zip"]

FIXED_DATE = (1980, 1, 1, 0, 0, 0)
_PERMISSIONS = 0o644 << 16  # rw-r--r-- in the entry's external attributes (Unix)
_UNIX = 3  # ZipInfo.create_system: the same on every writing platform


def write_reproducible_zip(out: Path, members: Iterable[tuple[str, bytes]]) -> Path:
    """Write ``members`` ((name in the archive, bytes) in the order given) to ``out`` atomically; returns ``out``."""
    out = Path(out)
    partial = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    with zipfile.ZipFile(partial, "w") as zf:
        for name, data in members:
            info = zipfile.ZipInfo(name, date_time=FIXED_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = _PERMISSIONS
            info.create_system = _UNIX
            zf.writestr(info, data, compresslevel=9)
    os.replace(partial, out)
    return out


def folder_members(root: Path) -> list[tuple[str, bytes]]:
    """Every file under ``root`` as (path relative to it, POSIX separators; bytes), sorted by that path."""
    files = sorted((p.relative_to(root).as_posix(), p) for p in Path(root).rglob("*") if p.is_file())
    return [(name, path.read_bytes()) for name, path in files]
