"""The compiled master loop (``cosim.compiled_loop``) against the master's Python loop: the same recorded rows, table
blocks, chunks and frames bit for bit and the same RunResult (completed, stop reason, steps, end time, the FMU's log), on a
normal run, on runs whose FMU fails mid-run in each of its three per-step calls (a status stubbed into the FMU's own
functions, as the loop calls them), on a run whose legs reach their end stops (the plant's hand-back to Python), and on
a run with measurement noise (added by the loop)."""

from __future__ import annotations

import ctypes
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from cosim.compiled_loop import compiled_blocks
from cosim.execution.prepare import PreparedRun, load, prepare
from cosim.master import RunResult, run_cosimulation
from cosim.recorder import StreamingRecorder

SCENARIO = Path(__file__).resolve().parents[1] / "cosim" / "scenarios" / "paper_controlled_multibody.yaml"
STOPS: dict[str, Any] = {
    "duration": 1.5,
    "plant": {"type": "multibody", "parameters": {"payload": {"mass": 6.5, "ramp_time": 0.5}}},
    "base_motion": {"type": "paper", "start": 0.0, "ramp_time": 0.5},
    "controller": {"configuration": "mechanism"},
    "metrics": {"settling_time": 0.2},
    "outputs": {"plots": False, "animation": False},
}
"""the waves and the payload at once: the legs reach their end stops (three hits) in the first half second."""


class _Table:
    """A RowSink keeping each block it is handed (its file only created, as the recorder renames it)."""

    def __init__(self) -> None:
        self.blocks: list[np.ndarray] = []

    def open(self, path: Path) -> _Table:
        path.touch()
        return self

    def write(self, data: np.ndarray) -> None:
        self.blocks.append(np.array(data))

    def end(self) -> None:
        pass

    def finish(self) -> None:
        pass

    def abort(self) -> None:
        pass


class _Chunks:
    """A ChunkSink keeping each chunk."""

    def __init__(self) -> None:
        self.chunks: list[tuple[int, bytes]] = []

    def add(self, k0: int, top_p: np.ndarray, top_q: np.ndarray, f_cmd: np.ndarray) -> None:
        self.chunks.append((k0, top_p.tobytes() + top_q.tobytes() + f_cmd.tobytes()))


def _run(run: PreparedRun, tmp: Path, compiled: bool, stub: Any = None) -> tuple[RunResult, dict[str, Any], int]:
    """The run streamed with small chunks and table blocks (their boundaries fall inside and at the ends of blocks):
    (result, what was recorded, steps taken by blocks)."""
    table, chunks = _Table(), _Chunks()
    recorder = StreamingRecorder(
        tmp / f"t{compiled}.csv",
        run.settings.steps,
        run.settings.t0,
        run.settings.H,
        table.open,
        lambda rec: np.column_stack([rec.t, rec.top_p, rec.top_q, rec.f_cmd, rec.f_applied, rec.end_stop_hits, rec.energy, rec.u_F]),
        frame_stride=7,
        chunk_rows=300,
        sinks=(chunks,),
        table_rows=70,
    )
    blocks = compiled_blocks(run.plant, run.controller, recorder, run.settings) if compiled else None
    assert (blocks is not None) == compiled
    taken = [0]
    if blocks is not None:
        if stub is not None:
            stub(run.controller)
        run_block = blocks.run

        def counted(k: int, stop: int, channel: Any) -> tuple[int, Exception | None]:
            k_next, error = run_block(k, stop, channel)
            taken[0] += k_next - k
            return k_next, error

        blocks.run = counted  # type: ignore[method-assign]
    result = run_cosimulation(run.plant, run.controller, run.settings, recorder, None, None, blocks)
    series = recorder.finish()
    recorded = {
        "table": [b.tobytes() for b in table.blocks],
        "shapes": [b.shape for b in table.blocks],
        "chunks": chunks.chunks,
        "frames": {k: v.tobytes() for k, v in series.frames.items()},
        "spill": [a.tobytes() for a in series.arrays()],
        "hits": series.final_end_stop_hits,
    }
    series.close()
    return result, recorded, taken[0]


def _same(a: RunResult, b: RunResult) -> None:
    for name in ("completed", "stop_reason", "steps_done", "t_end", "simulated", "controller_log"):
        assert getattr(a, name) == getattr(b, name), name


def _scenario(tmp: Path, name: str, spec: dict[str, Any]) -> Path:
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def test_a_normal_run_is_the_python_loops_bit_for_bit(tmp_path: Path) -> None:
    """The main job's first 4 s: every step after the first in blocks, the same bytes everywhere."""
    python, rec_p, _ = _run(prepare(load(SCENARIO, duration=4.0)), tmp_path, False)
    compiled, rec_c, taken = _run(prepare(load(SCENARIO, duration=4.0)), tmp_path, True)
    assert python.completed and python.steps_done == 400
    _same(python, compiled)
    assert rec_p == rec_c
    assert taken == 399  # the first step binds the plant's grid (the Python loop's), the rest are the blocks'
    assert len(rec_c["table"]) > 5 and len(rec_c["chunks"]) == 2
    assert all(v >= 0.0 for v in compiled.timings.values()) and compiled.timings["plant"] > 0.0


def _failing(name: str, at: int) -> Any:
    """A stub for a controller: its FMU's ``name`` call (as the compiled loop makes it) returns fmi2Error at its ``at``-th
    call, after the real call."""
    argtypes = {
        "set_real": (ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p),
        "get_real": (ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p),
        "do_step": (ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int),
    }[name]
    prototype = ctypes.CFUNCTYPE(ctypes.c_int, *argtypes)

    def stub(controller: Any) -> None:
        step_calls = controller.step_calls

        def stubbed() -> Any:
            calls = step_calls()
            real, count = prototype(getattr(calls, name)), [0]

            def call(*args: Any) -> int:
                status = real(*args)
                count[0] += 1
                return 3 if count[0] == at else status

            stub.keep = prototype(call)  # type: ignore[attr-defined]  # alive while the loop holds its address
            return calls._replace(**{name: ctypes.cast(stub.keep, ctypes.c_void_p).value})  # type: ignore[attr-defined]

        controller.step_calls = stubbed

    return stub


@pytest.mark.parametrize(("name", "call"), [("set_real", "set"), ("get_real", "get"), ("do_step", "step")])
def test_an_fmu_failing_mid_run_stops_both_loops_at_the_same_step(tmp_path: Path, name: str, call: str) -> None:
    """The FMU's call fails at step 120 (its 120th call in blocks, which take steps 1, 2, ...): the compiled run stops
    there with the Python loop's error for that call (steps done, reason, log) and everything recorded before it."""
    at = 120
    compiled, rec_c, taken = _run(prepare(load(SCENARIO, duration=2.0)), tmp_path, True, _failing(name, at))
    python, rec_p, _ = _run(prepare(load(SCENARIO, duration=at * 0.01)), tmp_path, False)  # the same steps, then the stop
    assert python.completed and not compiled.completed and compiled.steps_done == at == taken + 1
    t = f"{at * 0.01:.4f}"
    function = {"set": "fmi2SetReal", "get": "fmi2GetReal", "step": "fmi2DoStep"}[call]
    assert compiled.stop_reason.startswith(f"stopped at t = {t} s: ControllerError: "), compiled.stop_reason
    assert f"{function} failed with status 3 (error)" in compiled.stop_reason
    assert (compiled.steps_done, compiled.t_end) == (python.steps_done, python.t_end)
    assert {k: v for k, v in rec_c.items() if k != "shapes"} == {k: v for k, v in rec_p.items() if k != "shapes"}


def test_a_run_reaching_the_end_stops_hands_those_steps_back_and_is_the_python_loops(tmp_path: Path) -> None:
    """The legs reach their stops: those steps are the Python plant's (monitor, redo), the others the blocks'; the same
    bytes, the same hits."""
    path = _scenario(tmp_path, "stops", STOPS)
    python, rec_p, _ = _run(prepare(load(path)), tmp_path, False)
    compiled, rec_c, taken = _run(prepare(load(path)), tmp_path, True)
    _same(python, compiled)
    assert rec_p == rec_c
    assert rec_c["hits"] >= 1
    assert 0 < taken < compiled.steps_done - 10  # some steps handed back


def test_a_run_with_measurement_noise_adds_the_python_loops_noise_bit_for_bit(tmp_path: Path) -> None:
    """Noise on positions, a velocity and both attitudes (the Monte Carlo's kind): the loop adds the channel's draws and
    turns the quaternions as ``cosim.input_noise`` does, block by block of the noise's draws; the same bytes (the main
    job's first 6 s)."""
    levels = {"top_position_m": 1e-5, "top_rotation_rad": 3e-5, "base_rotation_rad": 3e-4, "top_velocity_m_s": 1e-4}
    spec = {"extends": str(SCENARIO), "duration": 6.0, "outputs": {"plots": False, "animation": False}}
    path = _scenario(tmp_path, "noise", {**spec, "realism": {"noise": {"seed": 11, **levels}}})
    python, rec_p, _ = _run(prepare(load(path)), tmp_path, False)
    compiled, rec_c, taken = _run(prepare(load(path)), tmp_path, True)
    _, rec_q, _ = _run(prepare(load(_scenario(tmp_path, "quiet", spec))), tmp_path, False)
    _same(python, compiled)
    assert rec_p == rec_c
    assert rec_c["spill"] != rec_q["spill"], "the noise changed the run"
    assert taken == 599  # every step but the first in blocks, across the noise's blocks of 256 draws
