"""The artefact cache (model/artefacts.py): its folder, path-free keys, one build for concurrent processes, clear errors.

Fake builds only (a few bytes written, a sleep): no compiler runs here except the FMU's C build, which takes a second.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fmu import build
from model import artefacts, compiled_stepper
from model.artefacts import ENV_VAR, ArtefactError, artefact_key, cache_dir, cached_artefact
from model.compiled_stepper import CompiledStepperError
from model.parameters import StewartParameters

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    folder = tmp_path / "cache"
    monkeypatch.setenv(ENV_VAR, str(folder))
    return folder


def _writer(text: str, calls: list[Path]):
    def write(path: Path) -> None:
        calls.append(path)
        path.write_text(text)

    return write


def test_the_environment_variable_sets_the_folder_and_an_entry_is_built_once(cache: Path) -> None:
    assert cache_dir() == cache
    calls: list[Path] = []
    path = cached_artefact("thing", ["source", b"\x00bytes"], _writer("built", calls), ".txt")
    assert path.parent == cache / "thing" and path.name.startswith("thing-") and path.suffix == ".txt"
    assert path.read_text() == "built"
    assert cached_artefact("thing", ["source", b"\x00bytes"], _writer("again", calls), ".txt") == path
    assert len(calls) == 1 and calls[0].parent == path.parent and calls[0] != path  # built under a temporary name, moved
    other = cached_artefact("thing", ["other source", b"\x00bytes"], _writer("other", calls), ".txt")
    assert other != path and other.read_text() == "other" and len(calls) == 2
    assert sorted(p.name for p in (cache / "thing").iterdir()) == sorted([".lock", path.name, other.name])  # no temporaries left


def test_without_the_variable_the_folder_is_the_user_cache(monkeypatch: pytest.MonkeyPatch) -> None:
    from platformdirs import user_cache_dir

    monkeypatch.delenv(ENV_VAR, raising=False)
    assert cache_dir() == Path(user_cache_dir("stewart-stabiliser", appauthor=False))


def test_the_key_separates_parts_and_refuses_absolute_paths(cache: Path) -> None:
    assert artefact_key(["ab", "c"]) != artefact_key(["a", "bc"])
    assert artefact_key(["ab", "c"]) == artefact_key([b"ab", b"c"])
    for path in (Path.home() / "src", Path(sys.prefix) / "include", REPO / "model"):
        with pytest.raises(ValueError, match="absolute path"):
            artefact_key(["-O3", f"-I{path}"])


def _tree_copy(root: Path) -> Path:
    for folder in ("model/cpp", "fmu/c"):
        shutil.copytree(REPO / folder, root / folder)
    return root


def test_a_checkout_elsewhere_has_the_same_keys(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The compiled plant's and the FMU's keys from two copies of the sources at other paths: equal, and path-free."""
    params = StewartParameters()
    K = build.translation_gain(params)
    keys = []
    for root in (_tree_copy(tmp_path / "one"), _tree_copy(tmp_path / "two" / "deeper")):
        monkeypatch.setattr(compiled_stepper, "SOURCE", root / "model" / "cpp" / "stepper.cpp")
        monkeypatch.setattr(build, "C_SOURCE_DIR", root / "fmu" / "c")
        plant_parts = compiled_stepper._key_parts()
        fmu_parts = build._cache_key(build._generated(params, K)[0])
        text = "".join(p if isinstance(p, str) else p.decode(errors="replace") for p in plant_parts + fmu_parts)
        for path in (str(root), str(REPO), sys.prefix, str(Path.home())):
            assert path not in text
        keys.append((artefact_key(plant_parts), artefact_key(fmu_parts)))
    assert keys[0] == keys[1]
    monkeypatch.setattr(compiled_stepper, "SOURCE", REPO / "model" / "cpp" / "stepper.cpp")
    assert artefact_key(compiled_stepper._key_parts()) == keys[0][0]


_CHILD = """
import sys, time
from pathlib import Path
from model.artefacts import cached_artefact

counter, release = Path(sys.argv[1]), Path(sys.argv[2])

def slow_build(path):
    with counter.open("a") as f:
        f.write("built\\n")
    deadline = time.monotonic() + 30
    while not release.exists() and time.monotonic() < deadline:  # hold the lock until the test saw the others wait
        time.sleep(0.02)
    path.write_text("artefact")

print(cached_artefact("fake", ["shared key"], slow_build, ".txt"))
"""


def test_processes_started_together_build_once(cache: Path, tmp_path: Path) -> None:
    counter, release = tmp_path / "counter", tmp_path / "release"
    env = {**os.environ, ENV_VAR: str(cache), "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    errs = [tmp_path / f"err{i}" for i in range(3)]
    with contextlib.ExitStack() as files:
        procs = [
            subprocess.Popen(
                [sys.executable, "-c", _CHILD, str(counter), str(release)],
                env=env,
                stdout=subprocess.PIPE,
                stderr=files.enter_context(err.open("w")),
                text=True,
            )
            for err in errs
        ]
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            waiting = [e for e in errs if "waiting for another process's build" in e.read_text()]
            if len(waiting) == 2:
                break
            time.sleep(0.02)
        release.touch()
        outs = [p.communicate(timeout=30)[0].strip() for p in procs]
    finally:
        for p in procs:
            p.kill()
    assert [p.returncode for p in procs] == [0, 0, 0], [e.read_text() for e in errs]
    assert len(waiting) == 2, [e.read_text() for e in errs]
    assert counter.read_text() == "built\n"  # one build for the three
    assert len(set(outs)) == 1 and Path(outs[0]).read_text() == "artefact"


def test_a_failing_build_propagates_and_leaves_nothing(cache: Path) -> None:
    def failing(path: Path) -> None:
        path.write_text("half")
        raise RuntimeError("compiler said no")

    with pytest.raises(RuntimeError, match="compiler said no"):
        cached_artefact("thing", ["k"], failing)
    with pytest.raises(ArtefactError, match=r"wrote nothing"):
        cached_artefact("thing", ["k"], lambda path: None)
    assert [p.name for p in (cache / "thing").iterdir()] == [".lock"]
    assert cached_artefact("thing", ["k"], _writer("fine", [])).read_text() == "fine"  # the next attempt builds


def test_an_unwritable_cache_folder_is_named(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    monkeypatch.setenv(ENV_VAR, str(blocker / "cache"))  # below a file: no user (root neither) can create it
    with pytest.raises(ArtefactError, match=rf"{blocker / 'cache' / 'thing'} is not writable.*{ENV_VAR}"):
        cached_artefact("thing", ["k"], _writer("x", []))
    # the compiled plant turns it into its own error, on which the plant falls back to the Python loop
    with pytest.raises(CompiledStepperError, match=rf"{blocker / 'cache' / 'stepper'} is not writable"):
        compiled_stepper._load.__wrapped__()


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_cache_folder_is_named(cache: Path) -> None:
    cache.mkdir()
    cache.chmod(0o500)
    try:
        with pytest.raises(ArtefactError, match=rf"{cache / 'thing'} is not writable"):
            cached_artefact("thing", ["k"], _writer("x", []))
    finally:
        cache.chmod(0o700)


def test_entries_unused_for_a_month_are_pruned_after_a_build(cache: Path) -> None:
    old = cached_artefact("thing", ["old"], _writer("old", []), ".so")
    recent = cached_artefact("thing", ["recent"], _writer("recent", []), ".so")
    other_kind = cached_artefact("other", ["old"], _writer("other", []), ".so")
    month_ago = time.time() - (artefacts.PRUNE_AFTER_DAYS + 1) * 86400
    for path in (old, other_kind):
        os.utime(path, (month_ago, month_ago))
    cached_artefact("thing", ["new"], _writer("new", []), ".so")
    assert not old.exists() and recent.exists() and other_kind.exists()
    os.utime(recent, (month_ago, month_ago))
    assert cached_artefact("thing", ["recent"], _writer("rebuilt", []), ".so").read_text() == "recent"  # a use touches it
    cached_artefact("thing", ["newer"], _writer("newer", []), ".so")
    assert recent.exists()


def test_the_fmu_without_out_comes_from_the_cache(cache: Path) -> None:
    """ensure_fmu() builds into the cache once; build_fmu() without out is the same entry."""
    from fmpy import read_model_description

    params = StewartParameters()
    path = build.ensure_fmu(params)
    assert path.parent == cache / build.MODEL_IDENTIFIER and path.suffix == ".fmu"
    stamp = path.stat().st_mtime_ns
    assert build.ensure_fmu(params) == path and build.build_fmu(params) == path
    assert path.stat().st_mtime_ns >= stamp and [p.name for p in path.parent.glob("*.fmu")] == [path.name]
    assert read_model_description(str(path)).guid == build._generated(params, build.translation_gain(params))[0]
