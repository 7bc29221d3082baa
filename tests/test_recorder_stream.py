"""The step path on preallocated vectors writes what the per-field path wrote: timeseries.csv's rows formatted in blocks
(and by a child process) are np.savetxt's bytes, a streamed run's file equals the in-memory record written by savetxt,
and the plant's outputs vector holds each field where the tables say."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest

from cosim.execution.execute import simulate
from cosim.execution.prepare import load, prepare
from cosim.master import Command, StepSample, run_cosimulation
from cosim.recorder import CHANNEL_WIDTHS, RunRecord
from cosim.report.csv_stream import RowFile, RowWriterProcess, write_csv_rows
from cosim.report.tables import timeseries_header, timeseries_table
from model.signals import PLANT_FIELDS, PLANT_TO_INPUTS, ControllerInputs, PlantOutputs

SCENARIO = Path(__file__).resolve().parents[1] / "cosim" / "scenarios" / "paper_controlled_multibody.yaml"


def _awkward(rows: int, cols: int) -> np.ndarray:
    """Numbers whose %.10g text is awkward: every magnitude, ties at the 11th digit, NaN, infinities, -0, subnormals."""
    rng = np.random.default_rng(7)
    data = rng.normal(size=(rows, cols)) * 10.0 ** rng.integers(-300, 300, size=(rows, cols))
    flat = data.reshape(-1)
    specials = [np.nan, np.inf, -np.inf, -0.0, 0.0, 5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, 12345678905.0, 0.5]
    flat[: len(specials)] = specials
    flat[len(specials) : len(specials) + 50] = rng.integers(0, 10**10, 50) * 10.0 + 5.0  # exact ties at the 11th digit
    return data


def test_block_formatting_is_savetxts_bytes() -> None:
    data = _awkward(2500, 80)
    expected, got = io.StringIO(), io.StringIO()
    np.savetxt(expected, data, delimiter=",", fmt="%.10g")
    write_csv_rows(got, data, rows=333)  # blocks that do not divide the rows
    assert got.getvalue() == expected.getvalue()
    assert "nan" in got.getvalue() and "-inf" in got.getvalue()


def test_the_writer_process_writes_the_same_file(tmp_path: Path) -> None:
    blocks = [_awkward(n, 80) for n in (2048, 1, 777)]
    here, there = RowFile(tmp_path / "here.csv", "a,b"), RowWriterProcess(tmp_path / "there.csv", "a,b")
    for block in blocks:
        here.write(block)
        there.write(block)
    here.finish()
    there.finish()
    expected = io.StringIO()
    np.savetxt(expected, np.vstack(blocks), delimiter=",", fmt="%.10g", header="a,b", comments="")
    assert (tmp_path / "there.csv").read_bytes() == (tmp_path / "here.csv").read_bytes() == expected.getvalue().encode()


def test_a_failing_writer_process_is_an_oserror_naming_the_file(tmp_path: Path) -> None:
    target = tmp_path / "missing-folder" / "timeseries.csv"
    writer = RowWriterProcess(target, "a,b")
    with pytest.raises(OSError, match=r"missing-folder.*(No such file|exited)"):
        for _ in range(200):  # the child fails at its start: a write or the finish meets it
            writer.write(np.zeros((2048, 80)))
        writer.finish()


def _per_field_record(samples: list[dict[str, np.ndarray]]) -> RunRecord:
    return RunRecord(**{name: np.array([s[name] for s in samples], dtype=float) for name in CHANNEL_WIDTHS})


def test_a_streamed_run_writes_the_per_field_records_savetxt_bytes(tmp_path: Path) -> None:
    """The run's streamed timeseries.csv (the recorder's preallocated rows, chunks, a child process) equals, byte for byte,
    a second run of the same scenario whose every channel is copied field by field by name at each step (as the recorder
    did before its rows were vectors) and written by np.savetxt: the columns, their order and their text are unchanged."""
    spec = load(SCENARIO, duration=21.0, animation=False)  # past a chunk of the sinks (2048 rows), in table blocks of 512
    result, _, rows = simulate(prepare(spec), tmp_path, progress=False, stop=None)
    assert result.completed
    run = prepare(spec)
    samples: list[dict[str, np.ndarray]] = []

    def observe(s: StepSample) -> None:
        y, c = s.plant, s.command
        fields = {"t": s.t, "f_cmd": c.f, "f_applied": s.applied, "workspace": c.workspace[0]}
        for name in CHANNEL_WIDTHS:
            if name not in fields:
                fields[name] = getattr(y, name) if hasattr(y, name) else getattr(c, name)
        samples.append({k: np.array(v, dtype=float) for k, v in fields.items()})

    assert run_cosimulation(run.plant, run.controller, run.settings, observer=observe).completed
    ref_p = np.asarray(run.settings.ref_p)
    expected = io.StringIO()
    table = timeseries_table(_per_field_record(samples), ref_p)[1]
    np.savetxt(expected, table, delimiter=",", fmt="%.10g", header=timeseries_header(), comments="")
    assert (tmp_path / "timeseries.csv").read_bytes() == expected.getvalue().encode()
    assert len(samples) == run.settings.steps == rows


def test_the_vectors_hold_each_field_where_the_tables_say() -> None:
    rng = np.random.default_rng(3)
    fields = {name: rng.normal(size=size) for name, size in PLANT_FIELDS}
    fields["end_stop"] = np.array([1.0, 0, 0, 1, 0, 0])
    fields["end_stop_hits"] = np.array([4.0])
    y = PlantOutputs(**{n: v if v.size > 1 or n in ("end_stop",) else float(v[0]) for n, v in fields.items()})
    at = 0
    for name, size in PLANT_FIELDS:
        assert y.vector()[at : at + size].tolist() == fields[name].tolist(), name
        at += size
    assert y.end_stop.tolist() == [True, False, False, True, False, False] and y.end_stop_hits == 4 and isinstance(y.t, float)
    assert PlantOutputs.of_vector(y.vector()).top_q.tolist() == fields["top_q"].tolist()
    ref = rng.normal(size=3)
    x = ControllerInputs.from_plant(y, ref)  # the master's one-slice copy, checked group by group
    inputs = np.empty(ControllerInputs.SIZE)
    PLANT_TO_INPUTS.copy(y.vector(), inputs)
    inputs[PLANT_TO_INPUTS.reference] = ref
    assert inputs.tolist() == x.vector().tolist()
    for name in ControllerInputs.LAYOUT:
        assert getattr(x, name).tolist() == (ref if name == "ref_p" else fields[name]).tolist(), name
    c = Command(np.arange(6.0))
    assert c.f.tolist() == list(range(6)) and np.isnan(c.u_F).all() and np.isnan(c.workspace).all()
    with pytest.raises(TypeError, match="no field"):
        Command(np.zeros(6), thrust=1.0)
    with pytest.raises(TypeError, match="missing"):
        PlantOutputs(t=0.0)


@pytest.mark.parametrize(("stride", "chunk", "steps"), [(3, 10, 47), (7, 2048, 2503), (1, 16, 33), (5, 5, 5)])
def test_the_animation_frames_are_every_stride_th_step_across_chunks(tmp_path: Path, stride: int, chunk: int, steps: int) -> None:
    """The frames are taken from each chunk as it is flushed: the same values as every ``stride``-th step's sample, whatever
    the chunk size and where its boundaries fall against the stride."""
    from cosim.recorder import StreamingRecorder

    rng = np.random.default_rng(stride * 1000 + chunk)
    recorder = StreamingRecorder(
        tmp_path / "t.csv", steps, 0.0, 0.01, lambda tmp: RowFile(tmp, "h"), None, frame_stride=stride, chunk_rows=chunk
    )
    expected: dict[str, list[np.ndarray]] = {k: [] for k in ("t", "base_p", "base_q", "top_p", "top_q")}
    for k in range(steps):
        y = PlantOutputs.of_vector(rng.normal(size=PlantOutputs.SIZE))
        sample = StepSample(
            k, 0.01 * k + rng.normal() * 1e-9, y, None, Command.of_vector(rng.normal(size=Command.SIZE)), rng.normal(size=6)
        )  # type: ignore[arg-type]
        recorder(sample)
        if k % stride == 0:
            expected["t"].append(np.array(sample.t))
            for name in ("base_p", "base_q", "top_p", "top_q"):
                expected[name].append(getattr(y, name).copy())
    frames = recorder.finish().frames
    for name, values in expected.items():
        assert frames[name].tobytes() == np.array(values).tobytes(), name
    assert len(frames["t"]) == (steps - 1) // stride + 1


def test_the_table_of_a_recorders_rows_is_the_table_of_their_record() -> None:
    """TimeseriesTable.of_rows (one gather from the recorder's rows, the Euler angles and the error beside it) gives
    timeseries_table's numbers of the same rows' record bit for bit, NaN, infinities and -0 included; the header is the
    record path's."""
    from cosim.recorder import Recorder
    from cosim.report.tables import TimeseriesTable

    recorder = Recorder(300)
    rows, room = recorder.rows_ahead()
    rows[:] = _awkward(room, rows.shape[1])
    rows[::3, 1 : 1 + PlantOutputs.SIZE] = np.random.default_rng(3).normal(size=(len(rows[::3]), PlantOutputs.SIZE))  # plain numbers too
    recorder.commit(room)
    ref_p = np.array([0.1, -0.2, 0.35])
    table = TimeseriesTable(ref_p)
    record = recorder.record(20, 277, copy=False)
    with np.errstate(all="ignore"):  # the Euler angles of quaternions with components of 1e300
        header, expected = timeseries_table(record, ref_p)
        got = table.of_rows(rows[20:277])
        again = table(record)
    assert got.shape == expected.shape == (257, len(header))
    assert np.array_equal(got.view(np.int64), expected.view(np.int64))  # the same bits (NaN payloads and -0 too)
    assert np.array_equal(again.view(np.int64), expected.view(np.int64))
    assert header == timeseries_header().split(",")


def test_a_writer_process_given_the_recorders_rows_writes_their_tables_bytes(tmp_path: Path) -> None:
    """With the table's plan (cosim.report.row_table, sent as JSON), the writer process computes the table of the
    recorder's rows itself: the same file as the in-process table written by savetxt, awkward numbers included; the rows
    are copied when queued, so the recorder may write its chunk again at once."""
    from cosim.recorder import Recorder
    from cosim.report.row_table import RowTable
    from cosim.report.tables import TimeseriesTable

    recorder = Recorder(700)
    rows, room = recorder.rows_ahead()
    rows[:] = _awkward(room, rows.shape[1])
    table = TimeseriesTable(np.array([0.1, -0.2, 0.35]))
    assert RowTable.from_json(table.rows.as_json()).as_json() == table.rows.as_json()
    there, here = RowWriterProcess(tmp_path / "there.csv", "h", table.rows), RowFile(tmp_path / "here.csv", "h", table=table.rows)
    assert there.takes_rows and here.takes_rows
    with np.errstate(all="ignore"):  # the Euler angles of quaternions with components of 1e300
        for a, b in ((0, 256), (256, 700)):
            there.write(rows[a:b])
            here.write(rows[a:b])
        expected = io.StringIO()
        np.savetxt(expected, table.of_rows(rows.copy()), delimiter=",", fmt="%.10g", header="h", comments="")
    rows[:] = 0.0  # the chunk written again: the queued rows were copies
    there.finish()
    here.finish()
    assert (tmp_path / "there.csv").read_bytes() == (tmp_path / "here.csv").read_bytes() == expected.getvalue().encode()


def test_a_table_with_an_unknown_computed_group_is_refused() -> None:
    from cosim.report.row_table import RowTable

    with pytest.raises(ValueError, match=r"unknown computed column group.*'spin'.*euler, error"):
        RowTable([0, 0, 0], [(0, 3, "spin", [1, 2, 3])], np.zeros(3))
