"""One cache for everything the project builds (compiled libraries, FMUs), keyed by content, shared by processes.

:func:`cached_artefact` returns the path of an artefact, building it first if the cache has no entry for its key.
The key is a hash of what the caller says determines the artefact's bytes (``key_parts``): source bytes, compiler
identity (:func:`compiler_identity`), flags, package versions (:func:`package_versions`), the CPU where the build
is for it (:func:`cpu_identity`). It must never hold an absolute path, so a moved checkout, another clone or a
non-editable install finds the entries a first build left; :func:`artefact_key` refuses parts that look like one.

Folder: ``$STEWART_CACHE_DIR`` if set, else the user cache folder (``platformdirs.user_cache_dir("stewart-stabiliser")``,
``~/.cache/stewart-stabiliser`` on Linux), one sub-folder per kind: ``<cache>/<kind>/<kind>-<key><suffix>``.

Concurrency: a build runs under an exclusive ``flock`` on ``<cache>/<kind>/.lock``; a process that finds the
lock taken says it waits for another process's build, then takes the entry that build left (one build for
any number of processes). The build writes a temporary name in the same folder, moved into place with
``os.replace``, so a reader never sees half an artefact and a failed build leaves nothing.

Pruning: after a build, entries of the same kind not used for :data:`PRUNE_AFTER_DAYS` days are deleted (a use
touches the entry). Another process may hold such an entry open or loaded: on Linux an unlinked file stays readable
for whoever has it open (a loaded ``.so`` too), and a process that only looked its path up rebuilds it.
"""

from __future__ import annotations

import errno
import fcntl
import hashlib
import importlib.metadata
import os
import platform
import shutil
import subprocess
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from functools import cache
from pathlib import Path

__all__ = [
    "APP_NAME",
    "C_COMPILERS",
    "ENV_VAR",
    "PRUNE_AFTER_DAYS",
    "ArtefactError",
    "artefact_key",
    "c_library",
    "cache_dir",
    "cached_artefact",
    "compiler_identity",
    "cpu_identity",
    "find_compiler",
    "package_versions",
]

APP_NAME = "stewart-stabiliser"
ENV_VAR = "STEWART_CACHE_DIR"
PRUNE_AFTER_DAYS = 30
_KEY_LENGTH = 20


class ArtefactError(RuntimeError):
    """The cache cannot hold an artefact (unwritable folder) or its build failed."""


def cache_dir() -> Path:
    """The cache's root: ``$STEWART_CACHE_DIR``, else the user cache folder (nothing is created here)."""
    override = os.environ.get(ENV_VAR)
    if override:
        return Path(override).expanduser().absolute()
    from platformdirs import user_cache_dir

    return Path(user_cache_dir(APP_NAME, appauthor=False))


def _as_bytes(part: bytes | str) -> bytes:
    return part if isinstance(part, bytes) else str(part).encode()


def artefact_key(key_parts: Iterable[bytes | str]) -> str:
    """The hex digest of the parts (each length-prefixed, so parts never run into each other).

    Raises ValueError for a text part that holds an absolute path of this machine (the home folder, the
    cache folder, the interpreter's prefix): the key would then change with where a checkout or venv lives.
    """
    digest = hashlib.sha256()
    roots = {str(Path.home()), sys.prefix, str(cache_dir()), str(Path(__file__).resolve().parents[1])} - {"", "/"}
    for part in key_parts:
        data = _as_bytes(part)
        if not isinstance(part, bytes) and any(root in part for root in roots):
            raise ValueError(f"an artefact key part holds an absolute path (keys must not depend on where files live): {part!r}")
        digest.update(len(data).to_bytes(8, "little") + data)
    return digest.hexdigest()[:_KEY_LENGTH]


C_COMPILERS = ("cc", "gcc", "clang")
"""The C compilers looked for, in order, where ``$CC`` is not set."""


def find_compiler(variable: str, names: tuple[str, ...]) -> tuple[str | None, list[str]]:
    """(the compiler found, the names tried): ``$variable`` alone if it is set, else the first of ``names`` on PATH."""
    candidates = [os.environ[variable]] if os.environ.get(variable) else list(names)
    return next((found for name in candidates if (found := shutil.which(name))), None), candidates


@cache
def compiler_identity(compiler: str) -> str:
    """What ``<compiler> --version`` prints (names the compiler and its version), or the name if it cannot run.

    Lines naming where it is installed (clang's ``InstalledDir:``) are left out: they are paths, not identity.
    """
    try:
        result = subprocess.run([compiler, "--version"], capture_output=True, text=True, check=False, timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        return Path(compiler).name
    lines = [line for line in result.stdout.strip().splitlines() if not line.startswith("InstalledDir:")]
    return "\n".join(lines) or Path(compiler).name


def package_versions(*names: str) -> str:
    """``name==version`` of installed distributions (``missing`` for one not installed), one per line."""
    lines = []
    for name in names:
        try:
            version = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            version = "missing"
        lines.append(f"{name}=={version}")
    return "\n".join(lines)


@cache
def cpu_identity() -> str:
    """The CPU's model and feature flags (what ``-march=native`` compiles for), else the machine name."""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return f"{platform.machine()} {platform.processor()}"
    return "\n".join(sorted({" ".join(line.split()) for line in lines if line.startswith(("model name", "flags"))}))


def _unwritable(folder: Path, exc: OSError) -> ArtefactError:
    return ArtefactError(
        f"the artefact cache folder {folder} is not writable ({exc.strerror or exc}): make it writable, "
        f"or point {ENV_VAR} at a writable folder"
    )


@contextmanager
def _locked(folder: Path, what: str) -> Iterator[None]:
    lock_path = folder / ".lock"  # never deleted: a process waiting on it must lock the file the builder holds
    try:
        fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError as exc:
        raise _unwritable(folder, exc) from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            if exc.errno not in (errno.EAGAIN, errno.EACCES):
                raise
            print(f"waiting for another process's build of {what} (lock {lock_path})...", file=sys.stderr, flush=True)
            fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock


def _touch(path: Path) -> bool:
    """Mark the entry as used now; False if it is not there (never built, or pruned meanwhile)."""
    try:
        os.utime(path)
    except FileNotFoundError:
        return False
    except OSError:
        return path.is_file()  # a read-only cache still serves its entries
    return path.is_file()


def _prune(folder: Path, kind: str, suffix: str, keep: Path) -> None:
    limit = time.time() - PRUNE_AFTER_DAYS * 86400
    for entry in folder.glob(f"{kind}-*{suffix}"):
        try:
            if entry != keep and entry.stat().st_mtime < limit:
                entry.unlink()
        except OSError:
            pass  # pruning is best effort


def cached_artefact(kind: str, key_parts: Iterable[bytes | str], build: Callable[[Path], object], suffix: str = "") -> Path:
    """The path of the artefact ``kind`` for ``key_parts``, built with ``build(path)`` if the cache has none.

    ``build`` writes the artefact to the path it is given (a temporary name in the cache folder, moved into place
    when it returns; what it returns is ignored); its exceptions propagate unchanged (nothing is left behind). Raises :class:`ArtefactError`
    when the cache folder cannot be written or ``build`` returns without writing the file.
    """
    if not kind or "/" in kind or kind.startswith("."):
        raise ValueError(f"kind must be a plain folder name, got {kind!r}")
    folder = cache_dir() / kind
    path = folder / f"{kind}-{artefact_key(key_parts)}{suffix}"
    if _touch(path):
        return path
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _unwritable(folder, exc) from None
    with _locked(folder, path.name):
        if _touch(path):  # another process built it while this one waited
            return path
        partial = folder / f".{path.name}.{os.getpid()}.tmp"
        try:
            build(partial)
            if not partial.is_file():
                raise ArtefactError(f"building {path.name} in {folder} wrote nothing (the build function did not create {partial.name})")
            os.replace(partial, path)  # atomic: a reader sees the whole artefact or none
        except OSError as exc:
            if exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS, errno.ENOSPC):
                raise _unwritable(folder, exc) from None
            raise
        finally:
            try:
                partial.unlink(missing_ok=True)
            except OSError:
                pass
        _prune(folder, kind, suffix, path)
    return path


def c_library(kind: str, source: Path, flags: tuple[str, ...], libs: tuple[str, ...] = ()) -> Path | None:
    """A shared library built from one C file by ``$CC`` (or the first of :data:`C_COMPILERS` on PATH) on first use,
    cached as ``kind`` under a hash of the source, the compiler's identity, the flags and the platform; None without a
    compiler. Raises :class:`ArtefactError` when the cache cannot be written or the compiler fails (its message)."""
    compiler = find_compiler("CC", C_COMPILERS)[0]
    if compiler is None:
        return None
    parts: list[bytes | str] = [source.read_bytes(), compiler_identity(compiler), " ".join(flags + libs)]
    parts.append(f"{sys.platform} {platform.machine()}")

    def build(output: Path) -> None:
        result = subprocess.run([compiler, *flags, str(source), "-o", str(output), *libs], capture_output=True, text=True, check=False)
        if result.returncode != 0:
            output.unlink(missing_ok=True)
            raise ArtefactError(f"compiling {source.name} failed:\n{result.stderr[-2000:]}")

    return cached_artefact(kind, parts, build, ".so")
