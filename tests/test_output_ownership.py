"""A run folder owns only what its run wrote: a user's files are never deleted (foreign files refused or kept with
--force, inputs inside --out refused, a symlinked --out followed, nested folders refused), the lock is taken before the
validation (of two runs started together one wins, the other exits 2), a stop before the first step leaves the previous
results alone, and signals during start-up give the documented exit codes without a traceback."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from stop_handlers import wait_for_stop_handlers

from cosim.execution import folder as rundir
from cosim.execution.failures import StoppedBeforeFirstStepError
from cosim.execution.ownership import OwnershipError, check_out_folder, foreign_entries, owned_entries, remove_owned
from cosim.execution.runner import run_scenario_file
from cosim.execution.stop import StopSignals
from cosim.run import main

REPO = Path(__file__).resolve().parents[1]
RUN = [sys.executable, str(REPO / "cosim" / "run.py")]
FAST = "plant: {type: rigid}\nbase_motion: {type: still}\ncontroller: {type: uncontrolled}\noutputs: {plots: false, animation: false}\n"
CSV_RUN = "plant: {type: rigid}\nbase_motion: {type: csv, path: base.csv}\ncontroller: {type: uncontrolled}\n"
CSV_RUN += "outputs: {plots: false, animation: false}\n"


def _scenario(folder: Path, text: str, name: str = "s.yaml") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(text)
    return path


def _csv(folder: Path, rows: int = 50) -> Path:
    lines = ["t,x,y,z,alpha,beta,gamma"] + [f"{0.1 * i:.1f},0,0,{0.001 * (i % 7)},0,0,0" for i in range(rows)]
    path = folder / "base.csv"
    path.write_text("\n".join(lines) + "\n")
    return path


def _plant(*folders: Path) -> dict[Path, str]:
    """A user's file in each folder (and one more beside them): what must survive every run, failure and signal."""
    planted = {}
    for f in folders:
        f.mkdir(parents=True, exist_ok=True)
        p = f / "notes.txt"
        p.write_text(f"a user's notes in {f.name}\n")
        planted[p] = p.read_text()
    return planted


def _intact(planted: dict[Path, str]) -> None:
    for p, text in planted.items():
        assert p.read_text() == text, f"{p} changed or lost"


def _run(*argv: str | Path, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*RUN, *map(str, argv), "--no-progress"],
        capture_output=True,
        text=True,
        cwd=cwd,
        env={**os.environ, "PYTHONPATH": str(REPO)},
        check=False,
        timeout=300,
    )


def test_a_folder_with_a_users_file_is_refused_or_kept_with_force(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scenario = _scenario(tmp_path / "in", "duration: 0.1\n" + FAST)
    out = tmp_path / "out"
    planted = _plant(out, tmp_path)
    assert main([str(scenario), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "notes.txt" in err and "--force" in err and "Traceback" not in err
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"] and not list(tmp_path.glob("out.*")), "nothing written, no lock"
    assert main([str(scenario), "--out", str(out), "--no-progress", "--force"]) == 0
    _intact(planted)
    assert (out / "summary.json").exists() and "notes.txt" not in owned_entries(out)
    # the kept file is still not the run's: the next run without --force is refused again, with --force it keeps it again
    assert main([str(scenario), "--out", str(out), "--no-progress"]) == 2
    assert main([str(scenario), "--out", str(out), "--no-progress", "--force", "--duration", "0.2"]) == 0
    _intact(planted)
    assert json.loads((out / "summary.json").read_text())["steps_done"] == 20


def test_a_run_into_its_previous_folder_needs_no_force_and_deletes_only_its_files(tmp_path: Path) -> None:
    scenario = _scenario(tmp_path / "in", "duration: 0.1\n" + FAST)
    out = tmp_path / "out"
    run_scenario_file(scenario, out, progress=False)
    first = owned_entries(out)
    assert first is not None and {"summary.json", "timeseries.csv", "COMPLETE"} <= first
    assert foreign_entries(out) == []
    run_scenario_file(scenario, out, duration=0.2, progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in", "out"], "no lock, staging or old folder left"


@pytest.mark.parametrize("where", ["the scenario's folder", "above the scenario's folder", "the CSV's folder"])
def test_out_holding_the_runs_inputs_is_refused(tmp_path: Path, where: str, capsys: pytest.CaptureFixture[str]) -> None:
    here = tmp_path / "project" / "scenarios"
    if where == "the CSV's folder":
        data = tmp_path / "data"
        data.mkdir()
        _csv(data)
        scenario = _scenario(here, "duration: 1.0\n" + CSV_RUN.replace("base.csv", str(data / "base.csv")))
        out = data
    else:
        scenario = _scenario(here, "duration: 1.0\n" + CSV_RUN)
        _csv(here)
        out = here if where == "the scenario's folder" else tmp_path / "project"
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    for force in ([], ["--force"]):
        assert main([str(scenario), "--out", str(out), "--no-progress", *force]) == 2
        err = capsys.readouterr().err
        assert "holds the run's input" in err and "Traceback" not in err
    assert {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()} == before, "every file as it was, nothing added"


def test_dot_beside_the_scenario_is_refused_through_a_subprocess(tmp_path: Path) -> None:
    scenario = _scenario(tmp_path, "duration: 1.0\n" + CSV_RUN, "scenario.yaml")
    _csv(tmp_path)
    proc = _run(scenario.name, "--out", ".", cwd=tmp_path)
    assert proc.returncode == 2 and "holds the run's input" in proc.stderr and "Traceback" not in proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["base.csv", "scenario.yaml"]


def test_a_run_folder_holding_another_runs_inputs_and_nested_out(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    a_scenario = _scenario(tmp_path / "in", "duration: 0.1\n" + FAST, "a.yaml")
    a = tmp_path / "A"
    run_scenario_file(a_scenario, a, progress=False)
    b_scenario = _scenario(a, "duration: 1.0\n" + CSV_RUN, "b.yaml")  # run B's inputs inside A's folder
    _csv(a)
    assert main([str(b_scenario), "--out", str(a / "sub"), "--no-progress"]) == 2
    assert "inside the run folder" in capsys.readouterr().err
    assert main([str(a_scenario), "--out", str(a), "--no-progress"]) == 2  # A's next run: B's files are not A's
    assert "b.yaml" in capsys.readouterr().err or "base.csv" in capsys.readouterr().err
    assert main([str(a_scenario), "--out", str(a), "--no-progress", "--force"]) == 0
    assert (a / "b.yaml").exists() and (a / "base.csv").exists(), "B's inputs kept"
    assert not (a / "sub").exists() and not (a / "sub.lock").exists()


def test_a_symlinked_out_is_followed_and_stays_a_link(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scenario = _scenario(tmp_path / "in", "duration: 0.1\n" + FAST)
    real = tmp_path / "real"
    run_scenario_file(scenario, real, progress=False)
    link = tmp_path / "link"
    link.symlink_to(real)
    assert main([str(scenario), "--out", str(link), "--no-progress", "--duration", "0.2"]) == 0
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert json.loads((real / "summary.json").read_text())["steps_done"] == 20
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in", "link", "real"], "no link.lock, link.old-*, real.lock"
    dangling = tmp_path / "dangling"
    dangling.symlink_to(tmp_path / "nowhere")
    assert main([str(scenario), "--out", str(dangling), "--no-progress"]) == 2
    assert "does not exist" in capsys.readouterr().err and not (tmp_path / "nowhere").exists()
    loop = tmp_path / "loop"
    loop.symlink_to(loop)
    assert main([str(scenario), "--out", str(loop), "--no-progress"]) == 2
    assert "loop" in capsys.readouterr().err


def test_compare_with_the_same_plant_twice_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scenario = _scenario(tmp_path, "duration: 0.1\ncompare: [rigid, rigid]\n" + FAST.replace("plant: {type: rigid}\n", ""))
    assert main([str(scenario), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    assert "each plant at most once" in capsys.readouterr().err and not (tmp_path / "out").exists()


@pytest.mark.parametrize("name", ["../x", "a/b", "..", ""])
def test_a_scenario_name_that_is_not_a_folder_name_is_refused(tmp_path: Path, name: str, capsys: pytest.CaptureFixture[str]) -> None:
    scenario = _scenario(tmp_path, f"name: {json.dumps(name)}\nduration: 0.1\n" + FAST)
    assert main([str(scenario), "--no-progress"]) == 2
    assert "name = " in capsys.readouterr().err


def test_a_stop_request_before_the_first_step_leaves_the_previous_results(tmp_path: Path) -> None:
    scenario = _scenario(tmp_path / "in", "duration: 0.1\n" + FAST)
    out = tmp_path / "out"
    run_scenario_file(scenario, out, progress=False)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    with StopSignals() as outer:
        outer.reason = "stopped by SIGTERM"  # as if the signal came while validating
        with pytest.raises(StoppedBeforeFirstStepError, match="before the first step"):
            run_scenario_file(scenario, out, duration=0.2, progress=False)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in", "out"]


def test_ownership_rules_on_their_own(tmp_path: Path) -> None:
    """The functions a design tool calls for its --out: foreign entries named, inputs refused, only owned files removed."""
    out = tmp_path / "o"
    (out / "sub").mkdir(parents=True)
    (out / "a.txt").write_text("mine")
    (out / "sub" / "b.txt").write_text("mine too")
    assert foreign_entries(out) == ["sub", "a.txt"]
    with pytest.raises(OwnershipError, match="which no earlier run wrote"):
        check_out_folder(out)
    with pytest.raises(OwnershipError, match="holds the run's input"):
        check_out_folder(out, [out / "a.txt"], force=True)
    assert check_out_folder(out, force=True) == out.resolve()
    assert sorted(remove_owned(out)) == ["a.txt", "sub", "sub/b.txt"], "nothing of a folder without a manifest is removed"
    (out / "run.csv").write_text("ours")
    (out / rundir.COMPLETE).write_text(json.dumps({"entries": ["run.csv"]}))
    assert sorted(remove_owned(out)) == ["a.txt", "sub", "sub/b.txt"] and not (out / "run.csv").exists()


# ---- through subprocesses: signals and start times -----------------------------------------------------------------
def _previous_and_planted(tmp_path: Path) -> tuple[Path, Path, dict[Path, str], bytes]:
    scenario = _scenario(tmp_path / "in", "duration: 600.0\n" + CSV_RUN)
    _csv(tmp_path / "in", 200)
    out = tmp_path / "runs" / "out"
    run_scenario_file(scenario, out, duration=0.5, progress=False)
    planted = _plant(tmp_path / "in", tmp_path / "runs", tmp_path)
    return scenario, out, planted, (out / "summary.json").read_bytes()


def _signal_at(scenario: Path, out: Path, sig: signal.Signals, delay: float) -> subprocess.CompletedProcess:
    """``sig`` to a run ``delay`` seconds after its stop handlers are in place (the script's first statement)."""
    proc = subprocess.Popen(
        [*RUN, str(scenario), "--out", str(out), "--no-progress"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )
    wait_for_stop_handlers(proc)  # after the interpreter's own start-up: from here on the command's handlers apply
    time.sleep(delay)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=120)
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)


def _check_after_signal(done: subprocess.CompletedProcess, out: Path, before: bytes, planted: dict[Path, str]) -> bool:
    """Exit 1 without a traceback; either the previous results untouched (stopped before the first step) or a complete
    stopped run with steps; the user's files intact. True when the previous results were kept."""
    assert done.returncode == 1, (done.returncode, done.stderr)
    assert "Traceback" not in done.stderr and "Error" not in done.stderr.replace("StoppedBeforeFirstStep", ""), done.stderr
    _intact(planted)
    summary = (out / "summary.json").read_bytes()
    if summary == before:
        assert "before the first step" in done.stderr, done.stderr
        return True
    s = json.loads(summary)
    assert s["steps_done"] > 0 and not s["completed"] and (out / rundir.COMPLETE).exists()
    return False


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT, signal.SIGHUP])
def test_a_signal_during_start_up_exits_1_and_keeps_the_previous_results(tmp_path: Path, sig: signal.Signals) -> None:
    scenario, out, planted, before = _previous_and_planted(tmp_path)
    for delay in (0.0, 0.3, 1.2):  # while Python imports, while validating, while preparing (machine-dependent)
        done = _signal_at(scenario, out, sig, delay)
        _check_after_signal(done, out, before, planted)
        before = (out / "summary.json").read_bytes()


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT, signal.SIGHUP])
def test_signals_at_many_start_up_instants(tmp_path: Path, sig: signal.Signals) -> None:
    scenario, out, planted, before = _previous_and_planted(tmp_path)
    kept = 0
    for i in range(20):
        done = _signal_at(scenario, out, sig, 0.2 * i)
        kept += _check_after_signal(done, out, before, planted)
        before = (out / "summary.json").read_bytes()
    assert kept > 0, "some signals came before the first step"


def _race(scenario: Path, out: Path, offset: float) -> list[subprocess.CompletedProcess]:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    args = [*RUN, str(scenario), "--out", str(out), "--no-progress"]
    first = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    time.sleep(offset)
    second = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    done = []
    for p in (first, second):
        stdout, stderr = p.communicate(timeout=300)
        done.append(subprocess.CompletedProcess(p.args, p.returncode, stdout, stderr))
    return done


def _check_race(done: list[subprocess.CompletedProcess], out: Path) -> None:
    codes = sorted(d.returncode for d in done)
    assert codes == [0, 2], [(d.returncode, d.stderr[-300:]) for d in done]
    loser = next(d for d in done if d.returncode == 2)
    assert "being written by process" in loser.stderr and "Traceback" not in loser.stderr
    assert json.loads((out / "summary.json").read_text())["completed"]
    assert sorted(p.name for p in out.parent.iterdir() if p.name.startswith("out")) == ["out"]


@pytest.mark.parametrize("offset", [0.0, 0.005])
def test_two_runs_started_together_one_wins_the_other_exits_2(tmp_path: Path, offset: float) -> None:
    scenario = _scenario(tmp_path / "in", "duration: 20.0\n" + FAST)  # holds the lock for seconds
    _check_race(_race(scenario, tmp_path / "out", offset), tmp_path / "out")


@pytest.mark.slow
def test_two_runs_at_many_start_offsets(tmp_path: Path) -> None:
    scenario = _scenario(tmp_path / "in", "duration: 20.0\n" + FAST)
    for i in range(12):
        out = tmp_path / f"r{i}" / "out"
        out.parent.mkdir()
        _check_race(_race(scenario, out, 0.001 * i), out)


def test_a_users_files_in_every_folder_a_run_touches_survive_runs_failures_and_signals(tmp_path: Path) -> None:
    """notes.txt in the scenario's folder, the CSV's folder, --out's parent, --out itself and a folder inside it, the
    working directory: after a completed run (--force), a run refused for its input, an invalid scenario, a run the
    FMU stops, a signal before the first step and one during the run, each file is as it was and where it was."""
    scenarios, data, parent = tmp_path / "scenarios", tmp_path / "data", tmp_path / "runs"
    out = parent / "out"
    data.mkdir()
    csv = _csv(data, 200)
    good = _scenario(scenarios, "duration: 600.0\n" + CSV_RUN.replace("base.csv", str(csv)))
    planted = _plant(scenarios, data, parent, out, out / "mine", tmp_path)
    codes = []
    codes.append(main([str(good), "--out", str(out), "--no-progress", "--force", "--duration", "0.3"]))  # completed
    codes.append(main([str(good), "--out", str(data), "--no-progress", "--force"]))  # --out holds the CSV
    bad = _scenario(scenarios, "duration: -1.0\n" + FAST, "bad.yaml")
    codes.append(main([str(bad), "--out", str(out), "--no-progress", "--force"]))  # invalid scenario
    stops = _scenario(
        scenarios,
        "duration: 1.0\nplant: {type: rigid}\nbase_motion: {type: still}\noutputs: {plots: false, animation: false}\n"
        "controller: {configuration: paper, parameters: {cond_max: 1.5}}\n",
        "stops.yaml",
    )
    codes.append(main([str(stops), "--out", str(out), "--no-progress", "--force"]))  # the FMU stops the run
    assert codes == [0, 2, 2, 1]
    _intact(planted)
    for delay in (0.2, 4.0):  # before the first step, during the run (machine-dependent: either is checked)
        proc = subprocess.Popen(
            [*RUN, str(good), "--out", str(out), "--no-progress", "--force"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            cwd=tmp_path,
            env={**os.environ, "PYTHONPATH": str(REPO)},
        )
        wait_for_stop_handlers(proc)
        time.sleep(delay)
        proc.send_signal(signal.SIGTERM)
        _, stderr = proc.communicate(timeout=120)
        assert proc.returncode == 1 and "Traceback" not in stderr, stderr
        _intact(planted)
    kept = owned_entries(out)
    assert kept is not None and "notes.txt" not in kept and "mine" not in kept, "the user's files are never the run's"
    assert sorted(p.name for p in parent.iterdir()) == ["notes.txt", "out"], "no lock, staging or old folder left"
