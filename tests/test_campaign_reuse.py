"""A sweep case on a reused FMU and plant equals a fresh run bit for bit (``cosim.execution.reuse``: what a worker keeps
between cases). Compared: every channel the master records (the in-memory ``Recorder``, float64 bytes), every metric of
the reference evaluation, and the sweep's own case path (``run_case``: its summary, streamed metrics included). One
``RunReuse`` runs a sequence that reuses the plant after a controller change, after an uncontrolled case (legs
locked), after a case the FMU stopped at its first step, after one stopped from outside part way and after one refused
while being prepared, and rebuilds it for other plant parameters; each run equals its fresh run."""

from __future__ import annotations

import dataclasses
import itertools
import json
from pathlib import Path
from typing import Any

import pytest
import yaml

from cosim.campaign.worker import CaseTask, run_case, source_hash, worker_reuse
from cosim.execution.execute import evaluate
from cosim.execution.prepare import PreparedRun, load, prepare
from cosim.execution.reuse import RunReuse, plant_key
from cosim.master import run_cosimulation
from cosim.recorder import Recorder, RunRecord
from cosim.report.tables import jsonable
from cosim.scenario.resolve import ResolvedScenario
from cosim.scenario.schema import ScenarioError

BASE: dict[str, Any] = {
    "duration": 1.2,
    "plant": {"type": "multibody", "parameters": {"payload": {"mass": 6.5, "ramp_time": 0.5}}},
    "base_motion": {"type": "paper", "start": 0.0, "ramp_time": 0.5},
    "controller": {"configuration": "mechanism"},
    "realism": {"noise": {"seed": 11, "top_position_m": 1e-5, "top_rotation_rad": 3e-5, "base_rotation_rad": 3e-4}},
    "metrics": {"settling_time": 0.2},
    "outputs": {"plots": False, "animation": False},
}
"""a 1.2 s case with the Monte Carlo's kind of variation (noise on, a payload): the waves at once."""

CASES: dict[str, dict[str, Any]] = {
    "base": {},
    "gain": {"controller": {"configuration": "mechanism", "parameters": {"k1[3]": 7.5}}},  # another controller, same plant
    "uncontrolled": {"controller": {"type": "uncontrolled"}, "realism": {}},  # the legs locked: reset must free them
    "fmu_stops": {"controller": {"configuration": "mechanism", "parameters": {"cond_max": 1.5}}},  # stopped at its first step
    "refused": {"controller": {"configuration": "mechanism", "parameters": {"T": 0.003}}},  # H = 0.01 s refused: no run
    "damping": {"plant": {"type": "multibody", "parameters": {"payload": {"mass": 6.5, "ramp_time": 0.5}, "legs": {"damping": 6.0}}}},
}


def _spec(tmp: Path, name: str) -> ResolvedScenario:
    path = tmp / f"{name}.yaml"
    if not path.exists():
        path.write_text(yaml.safe_dump({**BASE, **CASES[name]}, sort_keys=False))
    return load(path)


def _run(run: PreparedRun, stop_after: int | None = None) -> tuple[dict[str, bytes], str, Any]:
    """(every recorded channel's bytes, the metrics as JSON without the real-time factor, the RunResult)."""
    recorder = Recorder(run.settings.steps)
    polls = itertools.count()
    stop = None if stop_after is None else (lambda: "stopped by the test" if next(polls) >= stop_after else None)
    result = run_cosimulation(run.plant, run.controller, run.settings, observer=recorder, should_stop=stop)
    record = recorder.record()
    _, metrics = evaluate(run, record, result, {})
    metrics.pop("real_time_factor")
    series = {f.name: getattr(record, f.name).tobytes() for f in dataclasses.fields(RunRecord)}
    return series, json.dumps(jsonable(metrics), sort_keys=True), result


@pytest.fixture(scope="module")
def fresh(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[tuple[str, int | None], tuple[dict[str, bytes], str, Any]]]:
    """Each case run once on a newly built FMU and plant (no reuse): the references."""
    tmp = tmp_path_factory.mktemp("reuse")
    refs = {(name, None): _run(prepare(_spec(tmp, name))) for name in ("base", "gain", "uncontrolled", "fmu_stops", "damping")}
    refs["base", 37] = _run(prepare(_spec(tmp, "base")), stop_after=37)
    return tmp, refs


def test_a_case_on_a_reused_fmu_and_plant_equals_a_fresh_run_bit_for_bit(fresh: tuple[Path, dict]) -> None:
    tmp, refs = fresh
    assert refs["fmu_stops", None][2].steps_done == 0 and not refs["fmu_stops", None][2].completed
    assert refs["base", 37][2].steps_done == 37 and refs["base", None][2].completed
    assert refs["gain", None][0] != refs["base", None][0] != refs["damping", None][0]  # the cases differ: the test can fail
    reuse = RunReuse()
    sequence: list[tuple[str, int | None]] = [
        ("base", None),
        ("gain", None),  # the controller changed: the plant reset
        ("uncontrolled", None),  # the legs locked on the reset plant
        ("base", None),  # after locked legs
        ("fmu_stops", None),  # the FMU stops the run at its first step
        ("base", None),
        ("base", 37),  # stopped part way (as a stop signal does)
        ("base", None),
        ("refused", None),  # refused while being prepared (after the plant was taken)
        ("base", None),
        ("damping", None),  # other plant parameters: a new plant
        ("base", None),  # and back: a new plant again
    ]
    plants = []
    try:
        for i, (name, stop_after) in enumerate(sequence):
            spec = _spec(tmp, name)
            if name == "refused":
                with pytest.raises(ScenarioError, match="T"):
                    prepare(spec, reuse)
                continue
            run = prepare(spec, reuse)
            plants.append(run.plant)
            series, metrics, result = _run(run, stop_after)
            ref_series, ref_metrics, ref_result = refs[name, stop_after]
            differing = [k for k in series if series[k] != ref_series[k]]
            assert not differing, f"step {i} ({name}): recorded channels differ from the fresh run: {differing}"
            assert metrics == ref_metrics, f"step {i} ({name}): metrics differ from the fresh run"
            assert (result.stop_reason, result.steps_done) == (ref_result.stop_reason, ref_result.steps_done)
        # the plant was reset while its key held and rebuilt for the damping case and after it; one FMU unpacked
        assert len(plants) == 11 and all(p is plants[0] for p in plants[:9])
        assert plants[9] is not plants[8] and plants[10] is not plants[9]
        assert reuse.counts["plants_built"] == 3 and reuse.counts["fmus_unpacked"] == 1
    finally:
        reuse.close()


def test_the_plant_key_follows_what_the_plant_is_built_from(fresh: tuple[Path, dict]) -> None:
    tmp, _ = fresh
    key = {name: plant_key(_spec(tmp, name)) for name in CASES}
    assert key["gain"] == key["uncontrolled"] == key["fmu_stops"] == key["base"]  # controller and realism only
    assert key["damping"] != key["base"]
    longer = dataclasses.replace(_spec(tmp, "base"))
    longer = dataclasses.replace(longer, scenario=longer.scenario.model_copy(update={"duration": 2.0}))
    assert plant_key(longer) != key["base"]  # the waves' drift and a CSV's rows depend on the duration


def test_the_sweeps_case_path_on_the_workers_reuse_equals_a_fresh_case(fresh: tuple[Path, dict]) -> None:
    """``run_case`` as a worker runs it (its process's reuse) after a stopped case, against ``run_case(reuse=False)``."""
    tmp, _ = fresh
    hashes = source_hash("project")

    def task(name: str, index: int) -> CaseTask:
        data = {**BASE, **CASES[name], "name": f"reuse-{name}"}
        return CaseTask(index, f"key-{name}", data, str(tmp / "sweep.yaml"), None, None, hashes, True)

    def comparable(row: dict[str, Any]) -> str:
        s = dict(row["summary"])
        for k in ("wall_time_s", "real_time_factor", "real_time_factor_end_to_end", "timings_s"):
            s.pop(k)
        s["metrics"] = {k: v for k, v in s["metrics"].items() if k != "real_time_factor"}
        return json.dumps(jsonable({**s, "status": row["status"], "stop_reason": row["stop_reason"]}), sort_keys=True)

    reference = run_case(task("base", 0), reuse=False)
    reuse = worker_reuse()
    before = dict(reuse.counts)
    assert run_case(task("fmu_stops", 1))["status"] == "stopped"
    row = run_case(task("base", 2))
    assert reuse.counts["plants_reset"] >= before["plants_reset"] + 1  # the stopped case's plant, reset
    assert row["status"] == reference["status"] == "completed"
    assert comparable(row) == comparable(reference)


def test_each_thread_has_its_own_reuse() -> None:
    """A worker running several cases at once (a cluster's multi-threaded worker) gives each its own plant."""
    import threading

    here = worker_reuse()
    assert worker_reuse() is here
    other: list[RunReuse] = []
    t = threading.Thread(target=lambda: other.append(worker_reuse()))
    t.start()
    t.join()
    assert other and other[0] is not here
