"""Runs that never lose or mix results: every bad input exits 2 with one line and nothing written, signals stop
a run with its outputs, kill -9 keeps the previous results, a second run into a folder is refused, the swap is recovered."""

from __future__ import annotations

import errno
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import zipfile
from collections import namedtuple
from pathlib import Path

import pytest

from cosim.execution import folder as rundir
from cosim.execution.runner import run_scenario_file
from cosim.run import main

DiskUsage = namedtuple("DiskUsage", "total used free")  # what shutil.disk_usage returns

REPO = Path(__file__).resolve().parents[1]
RUN = [sys.executable, str(REPO / "cosim" / "run.py")]

# a fast run: rigid plant, still base, legs locked (no FMU, no compiled plant)
FAST = "plant: {type: rigid}\nbase_motion: {type: still}\ncontroller: {type: uncontrolled}\noutputs: {plots: false, animation: false}\n"
# the FMU on the rigid plant; runs use the configuration designed for that plant
RIGID_FMU = "plant: {type: rigid}\nbase_motion: {type: still}\noutputs: {plots: false, animation: false}\n"
RIGID_FMU_RUN = RIGID_FMU + "controller: {configuration: paper}\n"
UNC = "controller: {type: uncontrolled}\n"
PAY = "{type: rigid, parameters: {payload: "


def _scenario(tmp: Path, text: str, name: str = "s.yaml") -> Path:
    path = tmp / name
    path.write_text(text)
    return path


def _summary(folder: Path) -> dict:
    return json.loads((folder / "summary.json").read_text())


@pytest.fixture(scope="module")
def fmu_file() -> Path:
    from fmu.build import ensure_fmu
    from model.parameters import StewartParameters

    return Path(ensure_fmu(StewartParameters()))


def _rewrite_fmu(src: Path, dst: Path, edit) -> Path:
    """Copy an FMU, passing each member's (name, bytes) through ``edit`` (None drops the member)."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for info in zin.infolist():
            out = edit(info.filename, zin.read(info.filename))
            if out is not None:
                zout.writestr(out[0], out[1])
    return dst


def _so_name(name: str) -> bool:
    return name.startswith("binaries/") and name.endswith(".so")


BROKEN_FMUS = {
    "not a zip": (lambda src, dst: dst.write_bytes(b"not a zip at all") or dst, "not a zip archive"),
    "no modelDescription": (
        lambda src, dst: _rewrite_fmu(src, dst, lambda n, b: None if n == "modelDescription.xml" else (n, b)),
        "no modelDescription.xml",
    ),
    "XML not well-formed": (
        lambda src, dst: _rewrite_fmu(src, dst, lambda n, b: (n, b[:-40]) if n == "modelDescription.xml" else (n, b)),
        "not well-formed",
    ),
    "FMI 1.0": (
        lambda src, dst: _rewrite_fmu(
            src, dst, lambda n, b: (n, b.replace(b'fmiVersion="2.0"', b'fmiVersion="1.0"')) if n == "modelDescription.xml" else (n, b)
        ),
        "fmiVersion = '1.0'",
    ),
    "no binary for this platform": (
        lambda src, dst: _rewrite_fmu(src, dst, lambda n, b: (n.replace("linux64", "darwin64"), b) if _so_name(n) else (n, b)),
        "no binary for this platform",
    ),
    "unloadable .so": (
        lambda src, dst: _rewrite_fmu(src, dst, lambda n, b: (n, b"\x7fELF garbage") if _so_name(n) else (n, b)),
        "cannot be loaded",
    ),
    "changed GUID": (
        lambda src, dst: _rewrite_fmu(
            src,
            dst,
            lambda n, b: (
                (n, __import__("re").sub(rb'guid="\{[^}]*\}"', b'guid="{00000000-0000-0000-0000-000000000000}"', b))
                if n == "modelDescription.xml"
                else (n, b)
            ),
        ),
        "is not the GUID compiled into",
    ),
}


@pytest.mark.parametrize("case", list(BROKEN_FMUS))
def test_broken_fmu_file_is_named_with_its_defect(tmp_path: Path, fmu_file: Path, case: str, capsys: pytest.CaptureFixture[str]) -> None:
    make, message = BROKEN_FMUS[case]
    make(fmu_file, tmp_path / "broken.fmu")
    scenario = _scenario(tmp_path, f"duration: 0.1\ncontroller: {{fmu: broken.fmu}}\n{RIGID_FMU}")
    out = tmp_path / "out"
    assert main([str(scenario), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and message in err and "broken.fmu" in err, err
    assert not out.exists() and not list(tmp_path.glob("out.*"))


def test_fmu_check_lists_every_problem_of_the_parameter_overrides(fmu_file: Path) -> None:
    from cosim.fmu_check import fmu_check

    assert fmu_check(fmu_file) == [] and fmu_check(fmu_file, {"k1[1]": 2.0, "rot.internal_model": True}) == []
    problems = fmu_check(fmu_file, {"k_1": 1.0, "T": True, "f[1]": 2.0, "base_twist_source": 1.5})
    assert len(problems) == 4, problems
    assert "controller.parameters.k_1 = 1.0: the FMU has no such variable (did you mean k1[...]" in problems[0]
    assert "controller.parameters.T = True" in problems[1] and "not a boolean" in problems[1]
    assert "'f[1]' is an output, not a parameter" in problems[2]
    assert "base_twist_source = 1.5: the variable is an Integer" in problems[3]


def test_a_step_off_the_fmus_sample_grid_is_the_fmus_refusal_named_as_the_scenario_field(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The time grid is the FMU's own rule: H = 15 ms against T = 10 ms is refused by its fmi2DoStep (fmi2Discard) while the
    run is prepared, and the master names master.communication_step, with the FMU's reason, before any output is made."""
    scenario = _scenario(tmp_path, "duration: 0.3\nmaster: {communication_step: 0.015}\n" + RIGID_FMU_RUN)
    out = tmp_path / "out"
    assert main([str(scenario), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "master.communication_step = 0.015" in err, err
    assert "CommunicationStepError" in err or "refused the step" in err, err
    assert "is off the sample grid" in err, "the FMU's own reason travels with the error"
    assert not out.exists()


# (scenario text, extra command-line arguments, words the message must contain)
BAD_INPUTS = {
    "inf duration": ("duration: .inf\n" + FAST, [], "duration = inf"),
    "duration string inf": ("duration: inf\n" + FAST, [], "duration = 'inf'"),
    "inf communication_step": ("duration: 1.0\nmaster: {communication_step: .inf}\n" + FAST, [], "master.communication_step"),
    "--duration inf": ("duration: 1.0\n" + FAST, ["--duration", "inf"], "duration = inf"),
    "inf frequency ratio": (
        "duration: 1.0\nplant: {type: rigid}\nbase_motion: {type: paper, translation_ratio: [1, 1, .inf]}\n" + UNC,
        [],
        "translation_ratio",
    ),
    "huge duration": ("duration: 1.0e+12\n" + FAST, [], "MAX_STEPS"),
    "huge delay": ("duration: 1.0\nrealism: {measurement_delay_steps: 1000000000000}\n" + FAST, [], "measurement_delay_steps"),
    "tiny step": ("duration: 1.0\nmaster: {communication_step: 1.0e-10}\n" + FAST, [], "MAX_STEPS"),
    "inf payload mass": ("duration: 1.0\n" + FAST.replace("{type: rigid}", PAY + "{mass: .inf}}}"), [], "mass"),
    "inf payload ramp": (
        "duration: 1.0\n" + FAST.replace("{type: rigid}", PAY + "{ramp_time: .inf}}}"),
        [],
        "ramp_time",
    ),
    "inf rotation noise": ("duration: 1.0\nrealism: {noise: {top_rotation_rad: .inf}}\n" + FAST, [], "top_rotation_rad"),
    "negative seed": ("duration: 1.0\nrealism: {noise: {seed: -1}}\n" + FAST, [], "seed"),
    "inf actuator lag": ("duration: 1.0\nrealism: {actuator_time_constant: .inf}\n" + FAST, [], "actuator_time_constant"),
    "nan amplitude": (
        "duration: 1.0\nplant: {type: rigid}\nbase_motion: {type: paper, rotation_amplitude_rad: [.nan, 0, 0]}\n" + UNC,
        [],
        "rotation_amplitude_rad",
    ),
    "inf start": (
        "duration: 1.0\nplant: {type: rigid}\nbase_motion: {type: paper, start: .inf}\n" + UNC,
        [],
        "start",
    ),
    "nan sigma_p": (
        "duration: 1.0\nplant: {type: rigid}\nbase_motion: {type: paper, sigma_p: .nan}\n" + UNC,
        [],
        "sigma_p",
    ),
    "duration true": ("duration: true\n" + FAST, [], "duration = True"),
    "duplicate key": ("duration: 1.0\nduration: 2.0\n" + FAST, [], "duplicate key 'duration'"),
    "T below H": (
        "duration: 0.1\ncontroller: {parameters: {T: 0.003}}\n" + RIGID_FMU,
        [],
        "off the sample grid: expected N T (N <= 1000000) or T / N (N <= 1000000) with T = 0.003",
    ),
    "T true": ("duration: 0.1\ncontroller: {parameters: {T: true}}\n" + RIGID_FMU, [], "controller.parameters.T = True"),
}


@pytest.mark.parametrize("case", list(BAD_INPUTS))
def test_bad_input_exits_2_with_one_message_and_writes_nothing(tmp_path: Path, case: str, capsys: pytest.CaptureFixture[str]) -> None:
    text, extra, words = BAD_INPUTS[case]
    scenario = _scenario(tmp_path, text)
    out = tmp_path / "out"
    assert main([str(scenario), "--out", str(out), "--no-progress", *extra]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and words in err, err
    assert not out.exists() and not list(tmp_path.glob("out.*"))


def test_scenario_not_utf8_and_csv_with_only_a_header(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    latin = tmp_path / "latin.yaml"
    latin.write_bytes(("description: 'caf\xe9'\nduration: 1.0\n" + FAST).encode("latin-1"))
    assert main([str(latin), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    assert "not a UTF-8 text file" in capsys.readouterr().err
    (tmp_path / "deck.csv").write_text("t,x,y,z,alpha,beta,gamma\n")
    csv_case = _scenario(tmp_path, "duration: 1.0\nplant: {type: rigid}\nbase_motion: {type: csv, path: deck.csv}\n" + UNC)
    assert main([str(csv_case), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "0 data row(s)" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_out_that_is_a_file_read_only_or_on_a_full_disk(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = _scenario(tmp_path, "duration: 0.1\n" + FAST)
    (tmp_path / "file").write_text("x")
    assert main([str(scenario), "--out", str(tmp_path / "file"), "--no-progress"]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err

    def no_write(*args, **kwargs):
        raise PermissionError(errno.EACCES, "Permission denied")

    with monkeypatch.context() as m:
        m.setattr(rundir.tempfile, "mkstemp", no_write)
        assert main([str(scenario), "--out", str(tmp_path / "ro" / "out"), "--no-progress"]) == 2
    assert "cannot write in" in capsys.readouterr().err

    with monkeypatch.context() as m:
        m.setattr(rundir.shutil, "disk_usage", lambda p: DiskUsage(10**9, 10**9 - 10**6, 10**6))
        assert main([str(scenario), "--out", str(tmp_path / "full"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "MiB free on the disk" in err and "Traceback" not in err
    assert not (tmp_path / "full").exists() and not (tmp_path / "ro").exists()


def _nobody() -> list[str] | None:
    for cmd in (["setpriv", "--reuid=nobody", "--regid=nogroup", "--clear-groups"], ["runuser", "-u", "nobody", "--"]):
        if shutil.which(cmd[0]) and os.geteuid() == 0:
            probe = subprocess.run(
                [*cmd, sys.executable, "-c", "import cosim.execution.folder"], capture_output=True, cwd=REPO, check=False
            )
            if probe.returncode == 0:
                return cmd
    return None


def test_read_only_folder_as_an_unprivileged_user(tmp_path: Path) -> None:
    """A real read-only folder (root writes everywhere, so the run is made as nobody): exit 2, one line."""
    cmd = _nobody()
    if cmd is None:
        pytest.skip("needs root and setpriv/runuser with the repository readable by nobody (the mocked case above covers it)")
    base = Path(tempfile.mkdtemp(prefix="stewart-ro-"))
    try:
        base.chmod(0o755)
        scenario = _scenario(base, "duration: 0.1\n" + FAST)
        scenario.chmod(0o644)
        proc = subprocess.run(
            [*cmd, *RUN, str(scenario), "--out", str(base / "out"), "--no-progress"],
            capture_output=True,
            text=True,
            cwd=base,
            env={**os.environ, "PYTHONPATH": str(REPO), "HOME": str(base)},
            check=False,
        )
        assert proc.returncode == 2, proc.stderr
        assert "cannot write in" in proc.stderr and "Traceback" not in proc.stderr
        assert not (base / "out").exists()
    finally:
        shutil.rmtree(base, ignore_errors=True)


def test_disk_full_while_writing_keeps_the_previous_results(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = _scenario(tmp_path, "duration: 0.1\n" + FAST)
    out = tmp_path / "out"
    run_scenario_file(scenario, out, progress=False)
    before = (out / "summary.json").read_bytes()
    import cosim.execution.runner

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device", str(out) + ".staging/summary.json")

    monkeypatch.setattr(cosim.execution.runner, "write_summary", full)
    assert main([str(scenario), "--out", str(out), "--no-progress", "--duration", "0.2"]) == 2
    err = capsys.readouterr().err
    assert "No space left on device" in err and "previous results" in err and "Traceback" not in err
    assert (out / "summary.json").read_bytes() == before
    assert not list(tmp_path.glob("out.staging-*")) and not list(tmp_path.glob("out.old-*"))


def test_internal_error_exits_3_and_keeps_the_crash_log(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = _scenario(tmp_path, "duration: 0.1\n" + FAST)
    import cosim.execution.execute

    def bug(*args, **kwargs):
        raise ZeroDivisionError("a bug in the metrics")

    with monkeypatch.context() as m:
        m.setattr(cosim.execution.execute, "compute_metrics", bug)
        assert main([str(scenario), "--out", str(tmp_path / "out"), "--no-progress"]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "ZeroDivisionError: a bug in the metrics" in err and "crash.log" in err
    (staging,) = tmp_path.glob("out.staging-*")
    assert "Traceback" in (staging / "crash.log").read_text() and not (tmp_path / "out").exists()
    assert main([str(scenario), "--out", str(tmp_path / "out"), "--no-progress"]) == 0
    assert (staging / "crash.log").exists(), "the next run keeps the crash log"


def test_summary_lists_files_with_rows_and_the_fmu_hash(tmp_path: Path, fmu_file: Path) -> None:
    import hashlib

    scenario = _scenario(tmp_path, "duration: 0.2\n" + RIGID_FMU_RUN)
    run_scenario_file(scenario, tmp_path / "out", progress=False)
    s = _summary(tmp_path / "out")
    files = {f["name"]: f for f in s["files"]}
    assert files["timeseries.csv"]["rows"] == 20 and files["uncontrolled_baseline.csv"]["rows"] == 2
    assert files["timeseries.csv"]["bytes"] == (tmp_path / "out" / "timeseries.csv").stat().st_size
    assert s["fmu_sha256"] == hashlib.sha256(Path(s["fmu"]).read_bytes()).hexdigest()
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == sorted([*files, "COMPLETE"])


def test_interrupted_swap_is_finished_before_stale_staging_is_removed(tmp_path: Path) -> None:
    target = tmp_path / "out"
    done = tmp_path / "out.staging-999991"
    done.mkdir()
    (done / "summary.json").write_text("{}")
    (done / rundir.COMPLETE).write_text("999991\n")
    partial = tmp_path / "out.staging-999992"
    partial.mkdir()
    (partial / ".timeseries.tmp-999992.csv").write_text("t_s\n")
    crashed = tmp_path / "out.staging-999993"
    crashed.mkdir()
    (crashed / rundir.CRASH_LOG).write_text("Traceback ...")
    (tmp_path / "out.old-999991").mkdir()
    log = rundir.recover(target)
    assert (target / "summary.json").exists() and log[0].startswith("finished an interrupted swap")
    assert not done.exists() and not partial.exists() and crashed.exists() and not (tmp_path / "out.old-999991").exists()


def test_next_run_finishes_an_interrupted_swap(tmp_path: Path) -> None:
    """A run that died between its two renames left out.old-<pid> and out.staging-<pid> (COMPLETE): the next run cleans up."""
    scenario = _scenario(tmp_path, "duration: 0.1\n" + FAST)
    out = tmp_path / "out"
    run_scenario_file(scenario, out, progress=False)
    os.rename(out, tmp_path / "out.old-999990")
    shutil.copytree(tmp_path / "out.old-999990", tmp_path / "out.staging-999990")
    (tmp_path / "out.staging-999990" / rundir.COMPLETE).write_text("999990\n")
    run_scenario_file(scenario, out, duration=0.2, progress=False)
    assert _summary(out)["steps_done"] == 20
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith("out")) == ["out"]  # the lock file removed too


# ---- through subprocesses --------------------------------------------------------------------------------
def _start(scenario: Path, out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [*RUN, str(scenario), "--out", str(out), "--no-progress", *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=scenario.parent,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )


def _wait_running(out: Path, proc: subprocess.Popen, pattern: str = ".timeseries.tmp-*.csv", timeout: float = 60.0) -> Path:
    """Wait until the child's loop runs (its timeseries.csv is being streamed into the staging folder, a step done)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        hits = [p for p in out.parent.glob(f"{out.name}.staging-{proc.pid}/**/{pattern}") if _has_rows(p)]
        if hits:
            return hits[0]
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    proc.kill()
    raise AssertionError("the run did not start")


def _has_rows(path: Path) -> bool:
    """A streamed CSV with its header and at least one data row (the recorder writes rows in blocks)."""
    try:
        return path.read_bytes().count(b"\n") >= 2
    except OSError:
        return False


def _extracted(pid: int) -> list[Path]:
    return list(Path(tempfile.gettempdir()).glob(f"stewart-fmu-{pid}-*"))


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT, signal.SIGHUP])
def test_signal_stops_the_run_with_its_outputs(tmp_path: Path, sig: signal.Signals) -> None:
    scenario = _scenario(tmp_path, "duration: 600.0\n" + RIGID_FMU_RUN)
    out = tmp_path / "out"
    proc = _start(scenario, out)
    _wait_running(out, proc)
    time.sleep(0.2)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 1, stderr
    assert "Traceback" not in stderr and "STOPPED EARLY" in stdout
    s = _summary(out)
    assert not s["completed"] and s["stop_reason"].startswith(f"stopped by {sig.name} at t = ")
    rows = {f["name"]: f.get("rows") for f in s["files"]}
    assert rows["timeseries.csv"] == s["steps_done"] > 0
    assert len((out / "timeseries.csv").read_text().splitlines()) == s["steps_done"] + 1
    assert not _extracted(proc.pid), "the extracted FMU is removed"
    assert not list(tmp_path.glob("out.staging-*"))


def test_ctrl_c_to_the_terminals_process_group_stops_the_run_with_every_row(tmp_path: Path) -> None:
    """A Ctrl-C reaches every process of the terminal's group: the run's rows, formatted by a writer process of its own
    (cosim.report.csv_stream), are all written all the same (the writer is in a session of its own)."""
    scenario = _scenario(tmp_path, "duration: 600.0\n" + RIGID_FMU_RUN)
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [*RUN, str(scenario), "--out", str(out), "--no-progress"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=scenario.parent,
        env={**os.environ, "PYTHONPATH": str(REPO)},
        start_new_session=True,  # the run leads its own group, as a shell's foreground job does
    )
    _wait_running(out, proc)
    time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 1, stderr
    assert "Traceback" not in stderr and "STOPPED EARLY" in stdout
    s = _summary(out)
    assert s["stop_reason"].startswith("stopped by SIGINT at t = ")
    assert len((out / "timeseries.csv").read_text().splitlines()) == s["steps_done"] + 1 > 1


def test_second_signal_while_stopping_does_not_corrupt(tmp_path: Path) -> None:
    scenario = _scenario(tmp_path, "duration: 600.0\n" + FAST)
    out = tmp_path / "out"
    proc = _start(scenario, out)
    _wait_running(out, proc)
    proc.send_signal(signal.SIGTERM)
    time.sleep(0.02)
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 1 and "Traceback" not in stderr
    s = _summary(out)
    assert s["stop_reason"].startswith("stopped by SIGTERM") and (out / rundir.COMPLETE).exists()


def test_kill_9_keeps_the_previous_results_and_a_second_run_is_refused(tmp_path: Path) -> None:
    scenario = _scenario(tmp_path, "duration: 600.0\n" + RIGID_FMU_RUN)
    out = tmp_path / "out"
    run_scenario_file(scenario, out, duration=0.1, progress=False)
    before = (out / "summary.json").read_bytes()
    proc = _start(scenario, out)
    _wait_running(out, proc)
    # a second run into the same folder: refused at once, naming the process
    a = time.monotonic()
    second = subprocess.run(
        [*RUN, str(scenario), "--out", str(out), "--no-progress", "--duration", "0.1"],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(REPO)},
        check=False,
    )
    assert second.returncode == 2 and f"being written by process {proc.pid}" in second.stderr, second.stderr
    assert time.monotonic() - a < 30
    proc.kill()
    proc.communicate()
    assert (out / "summary.json").read_bytes() == before, "the previous results are intact"
    assert list(tmp_path.glob(f"out.staging-{proc.pid}")) and _extracted(proc.pid)
    # the next run removes the dead run's staging folder and extracted FMU
    run_scenario_file(scenario, out, duration=0.2, progress=False)
    assert _summary(out)["steps_done"] == 20
    assert not list(tmp_path.glob("out.staging-*")) and not _extracted(proc.pid)


def test_ctrl_c_stops_a_compare_run_as_a_whole(tmp_path: Path) -> None:
    scenario = _scenario(
        tmp_path,
        "duration: 600.0\ncompare: [rigid, multibody]\nbase_motion: {type: still}\ncontroller: {type: uncontrolled}\n"
        "outputs: {plots: false, animation: false}\n",
    )
    out = tmp_path / "out"
    proc = _start(scenario, out)
    _wait_running(out, proc)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 1, stderr
    assert "multibody: not run" in stdout and "Traceback" not in stderr
    assert _summary(out / "rigid")["stop_reason"].startswith("stopped by SIGINT")
    assert not (out / "multibody").exists() and (out / rundir.COMPLETE).exists()
