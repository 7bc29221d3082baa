"""The shipped documents: README is a newcomer's path (at most 200 lines, the two commands first), its Python examples
run as written, every markdown file renders (code fences balanced), the files and figures they cite exist, and no
document or source cites an issue number a reader cannot look up."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"
MAIN_COMMAND = (
    "python3 -m venv .venv && . .venv/bin/activate && pip install -e . && "
    "python cosim/run.py cosim/scenarios/paper_controlled_multibody.yaml"
)
CI_RUN = REPO / ".ci" / "run"
SKIPPED_DIRS = {".venv", "runs", "build", ".git", "node_modules"}


def _shipped(suffixes: tuple[str, ...]) -> list[Path]:
    """Files of the checkout with these suffixes (git's list when there is one), outside build and run folders."""
    try:
        listed = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"], cwd=REPO, capture_output=True, text=True)
        names = [REPO / n for n in listed.stdout.splitlines()] if listed.returncode == 0 else []
    except OSError:
        names = []
    if not names:
        names = list(REPO.rglob("*"))
    return sorted(p for p in names if p.suffix in suffixes and p.is_file() and not SKIPPED_DIRS & set(p.relative_to(REPO).parts))


MARKDOWN = _shipped((".md",))


def _fences(text: str) -> list[tuple[str, str]]:
    """(info string, body) of each fenced block; AssertionError naming the line of a fence that is never closed."""
    blocks, info, body, opened = [], None, [], 0
    for number, line in enumerate(text.splitlines(), 1):
        stripped = line.strip()
        if stripped.startswith("```"):
            if info is None:
                info, body, opened = stripped[3:].strip(), [], number
            else:
                assert stripped == "```", f"line {number}: a closing fence carries text: {line!r}"
                blocks.append((info, "\n".join(body)))
                info = None
        elif info is not None:
            body.append(line)
    assert info is None, f"the code fence opened at line {opened} is never closed"
    return blocks


def test_readme_is_short_and_starts_with_the_two_commands() -> None:
    text = README.read_text()
    assert len(text.splitlines()) <= 200
    headings = [line for line in text.splitlines() if line.startswith("## ")]
    assert headings[0] == "## The two commands"
    shell = [body for info, body in _fences(text) if info == "sh"]
    ci = CI_RUN.read_text()
    test_command = ci[ci.index("python3 -m venv .venv && ") :].strip()
    assert shell[:2] == [MAIN_COMMAND, test_command], "the main job and the test command, first, the latter exactly as .ci/run runs it"


@pytest.mark.parametrize("path", MARKDOWN, ids=lambda p: str(p.relative_to(REPO)))
def test_markdown_renders_with_balanced_fences(path: Path) -> None:
    _fences(path.read_text())


def test_the_documents_cite_files_that_exist() -> None:
    """Repository paths in backticks and images in README.md and cosim/RESULTS.md exist (no test or figure that is not there)."""
    missing = []
    for doc in (README, REPO / "cosim" / "RESULTS.md"):
        text = doc.read_text()
        for target in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text):
            if not (doc.parent / target).is_file():
                missing.append(f"{doc.name}: image {target}")
        for name in re.findall(r"`((?:tests|model|fmu|cosim|urdf)/[\w./-]+\.(?:py|md|yaml|json|csv|c|h|cpp|urdf|xml|png))`", text):
            if not (REPO / name).is_file():
                missing.append(f"{doc.name}: {name}")
    assert not missing, missing


def test_every_figure_in_results_is_written_by_the_results_command() -> None:
    """The figures in cosim/results/ are exactly those `python -m cosim.tools.results` (and its --monte-carlo) copies
    there, and RESULTS.md shows each."""
    from cosim.tools.results import FIGURES, MONTE_CARLO_FIGURES

    written = set(FIGURES) | {f"sweep_monte_carlo/{name}" for name in MONTE_CARLO_FIGURES}
    folder = REPO / "cosim" / "results"
    shipped = {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()}
    assert shipped == written, "a figure no command writes, or one the command writes that is not shipped"
    cited = set(re.findall(r"\(results/([^)]+\.png)\)", (REPO / "cosim" / "RESULTS.md").read_text()))
    assert cited == written


@pytest.mark.parametrize("path", MARKDOWN, ids=lambda p: str(p.relative_to(REPO)))
def test_relative_links_resolve(path: Path) -> None:
    """Every relative link and image of a markdown file names a file or folder that exists, and a heading of a markdown
    file where it names one (`file.md#anchor`, GitHub's anchors: the heading in lower case, punctuation dropped,
    spaces as hyphens)."""
    text = re.sub(r"```.*?```", "", path.read_text(), flags=re.S)  # code blocks hold no links
    broken = []
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"[a-z]+:", target):
            continue
        name, _, anchor = target.partition("#")
        file = path.parent / name if name else path
        if not file.exists():
            broken.append(target)
        elif anchor and file.suffix == ".md":
            headings = re.findall(r"^#+ (.+)$", re.sub(r"```.*?```", "", file.read_text(), flags=re.S), flags=re.M)
            if anchor not in {re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-") for h in headings}:
                broken.append(target)
    assert not broken, f"{path.relative_to(REPO)}: links to nothing: {broken}"


def test_no_issue_numbers_in_code_docs_scenarios_or_tests() -> None:
    pattern = re.compile(r"\bissue'?s?\s+#?\d|#\d+\b", re.I)
    hits = []
    for path in _shipped((".py", ".md", ".yaml", ".c", ".h", ".cpp", ".toml")):
        for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if pattern.search(line):
                hits.append(f"{path.relative_to(REPO)}:{number}: {line.strip()}")
    assert not hits, "say what, not which ticket:\n" + "\n".join(hits)


def test_the_readme_python_examples_run(tmp_path: Path, built_fmu, monkeypatch: pytest.MonkeyPatch) -> None:
    """Each fenced python block of README.md, from a folder where `python -m fmu.build` and `python -m fmu.ssp` wrote
    build/ (the FMU built for the tests, the .ssp from it)."""
    from fmu.ssp import build_ssp

    blocks = [body for info, body in _fences(README.read_text()) if info == "python"]
    assert len(blocks) == 3, "the fmpy, libcosim and SSP examples"
    build = tmp_path / "build"
    build.mkdir()
    shutil.copy(built_fmu.path, build / "StewartController.fmu")
    build_ssp(build / "StewartController.fmu", build / "StewartController.ssp")
    monkeypatch.chdir(tmp_path)
    import numpy as np

    for body in blocks:
        if "libcosimpy" in body:
            pytest.importorskip("libcosimpy")
        ns: dict[str, Any] = {"__name__": "readme_example"}
        exec(compile(body, f"README.md example {body.splitlines()[0]}", "exec"), ns)
        if "simulate_fmu" in body:  # one second at 10 ms, finite forces
            assert len(ns["result"]) == 101 and np.all(np.isfinite(ns["result"]["f[1]"]))
        elif "libcosimpy" in body:  # the reference above home: an upward force
            (u_F_z,) = ns["observer"].last_real_values(ns["controller"], [ns["vr"]["u_F[3]"]])
            assert np.isfinite(u_F_z) and u_F_z > 0
        else:  # the bound parameter set was applied
            assert len(ns["values"].parameters) > 10
