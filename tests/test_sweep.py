"""Sweeps on Dask (cosim/sweep.py): one 2-worker LocalCluster sweep of short cases agrees with cosim/run.py case by
case; a failing case is a row; a case whose worker dies is run again, one that kills it every time becomes a row;
an interrupted sweep resumes without running its finished cases again; bad sweep files give their messages (exit 2)."""

from __future__ import annotations

import csv
import json
import os
import re
from pathlib import Path
from typing import Any

import cloudpickle
import pytest
import yaml

from cosim.campaign import cli as sweep_cli
from cosim.campaign.results import ResultStore
from cosim.campaign.spec import SweepError, load_sweep
from cosim.campaign.worker import run_case
from cosim.run import main as run_main

REPO = Path(__file__).resolve().parents[1]
SHORT = {
    "duration": 1.5,
    "plant": {"type": "multibody", "parameters": {"payload": {"mass": 6.5, "ramp_time": 0.5}}},
    "base_motion": {"type": "paper", "start": 0.0, "ramp_time": 0.5},
    "metrics": {"settling_time": 0.5},
    "outputs": {"plots": False, "animation": False},
}
"""a 1.5 s case (~0.5 s of compute): the waves at once, a metric window from 1 s."""


def _write(tmp: Path, name: str, data: dict[str, Any]) -> Path:
    path = tmp / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _sweep_file(tmp: Path, axes: list[dict[str, Any]], **extra: Any) -> Path:
    _write(tmp, "base.yaml", SHORT)
    return _write(tmp, "sweep.yaml", {"base": "base.yaml", "axes": axes, **extra})


GRID = [{"grid": [{"path": ["plant", "parameters", "legs", "damping"], "values": [0.5, 8.0]}]}]
FAILING = {
    "cases": [
        {"name": "ok"},
        # the FMU stops the run when cond(J_T) exceeds cond_max: at 1.5, at its first step (a row, not the end of the sweep)
        {"name": "stops", "set": [{"path": ["controller", "parameters", "cond_max"], "value": 1.5}]},
    ]
}


@pytest.fixture(scope="module")
def cluster():
    """One 2-worker LocalCluster for the module (starting one costs seconds on this machine); its scheduler address."""
    import dask
    from distributed import LocalCluster

    from cosim.campaign.cluster import local_cluster_config

    with (
        dask.config.set(local_cluster_config(3)),
        LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0", env=sweep_cli.WORKER_ENV) as c,
    ):
        yield c.scheduler_address


def test_sweep_agrees_with_run_py_case_by_case(tmp_path: Path, cluster: str) -> None:
    path = _sweep_file(tmp_path, [*GRID, FAILING])
    sweep = load_sweep(path)
    assert len(sweep.cases) == 4
    outcome = sweep_cli.run_sweep(sweep, tmp_path / "out", scheduler=cluster, progress=False)
    rows = {(r["columns"]["plant.parameters.legs.damping"], r["columns"]["case"]): r for r in outcome.rows}
    assert {r["worker"] for r in outcome.rows} <= set(_workers(cluster))
    for case in sweep.cases:
        row = rows[(case.columns["plant.parameters.legs.damping"], case.columns["case"])]
        single = _write(tmp_path, f"single{case.index}.yaml", {k: v for k, v in case.data.items() if k != "name"})
        code = run_main([str(single), "--out", str(tmp_path / f"run{case.index}"), "--no-animation", "--no-progress"])
        summary = json.loads((tmp_path / f"run{case.index}" / "summary.json").read_text())
        assert code == (0 if summary["completed"] else 1)
        assert row["status"] == ("completed" if summary["completed"] else "stopped")
        assert _no_fmu_path(row["stop_reason"]) == _no_fmu_path(summary["stop_reason"])
        ran = row["summary"]["metrics"]
        for k, v in summary["metrics"].items():
            if k != "real_time_factor":  # wall-clock, not a result
                assert ran[k] == v, f"case {case.index}: metric {k}"
    assert any(r["status"] == "stopped" for r in outcome.rows), "the diverging case is a row, not the end of the sweep"
    assert not outcome.all_completed
    with (tmp_path / "out" / "results.csv").open() as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == 4 and {r["status"] for r in table} == {"completed", "stopped"}
    assert {float(r["plant.parameters.legs.damping"]) for r in table} == {0.5, 8.0} and "rotation_attenuation" in table[0]
    doc = json.loads((tmp_path / "out" / "sweep.json").read_text())
    assert doc["statuses"] == {"completed": 2, "stopped": 2} and doc["versions"]["distributed"]
    assert (tmp_path / "out" / "plots" / "rotation_attenuation_vs_plant_parameters_legs_damping.png").is_file()


def _no_fmu_path(text: str) -> str:
    """A stop reason without the FMU's file name (the worker's copy is named by its hash, run.py's by the cache key)."""
    return re.sub(r"\S+\.fmu\b", "X.fmu", text)


def _results(row: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in row["summary"]["metrics"].items() if k != "real_time_factor"}  # wall-clock, not a result


def _workers(address: str) -> list[str]:
    from distributed import Client

    with Client(address) as c:
        return list(c.scheduler_info(n_workers=-1)["workers"])


def die_first_time(task: Any, fmu: Any = None) -> dict[str, Any]:
    """Kill this worker process the first time case 0 runs (a marker file says it happened), then run the case."""
    marker = Path(os.environ["SWEEP_TEST_MARKERS"]) / f"died-{task.index}"
    if task.index == 0 and not marker.exists():
        marker.write_text(str(os.getpid()))
        os._exit(1)
    return run_case(task, fmu)


def die_always(task: Any, fmu: Any = None) -> dict[str, Any]:
    """Kill this worker process whenever case 1 runs, once case 0's row is written (in the sweep's folder ``b``).

    A worker's tasks all count as running on it when it dies, and the scheduler may hand the worker case 1 before case 0
    (each becomes ready when the FMU's payload does; the worker starts whichever arrives first), which took case 0 down
    with it on every attempt in a fresh-clone CI run. So case 1 first leaves the worker's one thread to case 0
    (``secede``) and waits for its row: the sweep has then received case 0's result."""
    if task.index == 1:
        import time

        from distributed import secede

        secede()
        rows = Path(os.environ["SWEEP_TEST_MARKERS"]) / "b"
        deadline = time.monotonic() + 120.0  # case 0 failing is the test's failure, not a hang
        while not any(rows.glob("**/cases/*.json")) and time.monotonic() < deadline:
            time.sleep(0.05)
        os._exit(1)
    return run_case(task, fmu)


def _local_with(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Test case functions pickled by value (the workers cannot import this module); markers in tmp_path."""
    import sys

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    monkeypatch.setenv("SWEEP_TEST_MARKERS", str(tmp_path))


def test_a_lost_worker_case_is_run_again_and_a_killer_case_becomes_a_row(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    _local_with(tmp_path, monkeypatch)
    # three attempts for the case killed once: on 2 busy cores (the test run's other worker beside the two Dask workers) Dask
    # once counted a second death of case 0's worker (KilledWorker "on 2 different workers"), cause not found
    first_sweep = load_sweep(_sweep_file(tmp_path, GRID, attempts=3))
    first = sweep_cli.run_sweep(first_sweep, tmp_path / "a", workers=2, progress=False, case_function=die_first_time)
    assert (tmp_path / "died-0").is_file(), "case 0 killed its worker once"
    assert [r["status"] for r in first.rows] == ["completed", "completed"], "and ran again on a live worker"
    # one worker, and the killer dies only once case 0's row is written (die_always), so case 0 is never on the worker
    # the killer takes down (with two workers the scheduler may place both on one, and a killer takes the case running
    # beside it); three attempts, each of which the killer's row counts ("3 in all")
    sweep = load_sweep(_sweep_file(tmp_path, GRID, attempts=3))
    second = sweep_cli.run_sweep(sweep, tmp_path / "b", workers=1, progress=False, case_function=die_always, fresh=True)
    assert second.rows[0]["status"] == "completed", second.rows[0]["stop_reason"]
    assert second.rows[1]["status"] == "killed" and "3 in all" in second.rows[1]["stop_reason"]
    # the same case's metrics whichever worker ran it
    assert _results(first.rows[0]) == _results(second.rows[0])


def test_an_interrupted_sweep_resumes_without_rerunning_finished_cases(tmp_path: Path, cluster: str) -> None:
    sweep = load_sweep(_sweep_file(tmp_path, GRID))
    out = tmp_path / "out"
    full = sweep_cli.run_sweep(sweep, out, scheduler=cluster, progress=False)
    assert full.ran == 2 and full.reused == 0
    store = ResultStore(out)
    kept = full.rows[0]
    (store.cases / f"{full.rows[1]['key']}.json").unlink()  # as if the sweep had been stopped after its first case
    (store.cases / f"{kept['key']}.json").write_text(json.dumps({**kept, "wall_time_s": -1.0}))  # a mark: reused, not rerun
    resumed = sweep_cli.run_sweep(sweep, out, scheduler=cluster, progress=False)
    assert resumed.ran == 1 and resumed.reused == 1
    assert resumed.rows[0]["wall_time_s"] == -1.0
    assert _results(resumed.rows[1]) == _results(full.rows[1]), "the rerun case: the same figures"
    # another controller (an FMU parameter) is another key: nothing reused
    other = load_sweep(_sweep_file(tmp_path, GRID, set=[{"path": ["controller", "parameters", "k1[2]"], "value": 1.5}]))
    assert {c.index for c in other.cases} == {0, 1}
    again = sweep_cli.run_sweep(other, out, scheduler=cluster, progress=False)
    assert again.ran == 2 and again.reused == 0


@pytest.mark.parametrize(
    ("sweep", "message"),
    [
        ({"axes": [{"grid": [{"path": ["plant", "parameters", "legs", "dampng"], "values": [1]}]}]}, "legs has no field 'dampng'"),
        ({"axes": [{"grid": [{"path": ["plant", "typ"], "values": ["rigid"]}]}]}, "plant has no field 'typ'"),
        ({"axes": [{"grid": [{"path": ["plant", "parameters", "legs", "damping"], "values": [-1]}]}]}, "greater than or equal to 0"),
        ({"axes": [{"grid": [{"path": ["controller", "configuration"], "values": ["nope"]}]}]}, "unknown configuration"),
        ({"axes": []}, "the sweep is empty"),
        ({"axes": [{"grid": [{"path": ["duration"], "values": []}]}]}, "at least 1 item"),
        ({"axes": [{"grd": []}]}, "exactly one key: grid, zip, random or cases"),
        (
            {"axes": [{"zip": [{"path": ["duration"], "values": [1, 2]}, {"path": ["master", "communication_step"], "values": [0.01]}]}]},
            "as many",
        ),
        ({"axes": GRID, "metrics": ["rotaton_attenuation"]}, "unknown"),
    ],
)
def test_bad_sweep_files_give_their_messages(tmp_path: Path, sweep: dict[str, Any], message: str) -> None:
    path = _sweep_file(tmp_path, **sweep)
    with pytest.raises(SweepError, match=message.replace("[", r"\[")):
        load_sweep(path)
    assert sweep_cli.main([str(path), "--out", str(tmp_path / "out")]) == 2
    assert not (tmp_path / "out").exists(), "nothing written"


def test_an_unknown_fmu_variable_and_an_unreachable_scheduler_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _sweep_file(tmp_path, [{"grid": [{"path": ["controller", "parameters", "k9[9]"], "values": [1.0]}]}])
    assert sweep_cli.main([str(path), "--out", str(tmp_path / "a")]) == 2
    assert "k9[9]" in capsys.readouterr().err
    path = _sweep_file(tmp_path, GRID)
    assert sweep_cli.main([str(path), "--out", str(tmp_path / "b"), "--scheduler", "tcp://127.0.0.1:9"]) == 2
    assert "cannot connect to a Dask scheduler" in capsys.readouterr().err
