"""The run folder's data files: timeseries.csv, uncontrolled_baseline.csv, controller_log.txt, summary.json.

Every file is written atomically (``cosim.report.atomic_file.atomic_path``: a temporary name in the same
folder, fsync, rename); timeseries.csv of a run is streamed in chunks by
``cosim.recorder.StreamingRecorder`` through :func:`timeseries_header` and :func:`write_timeseries_rows`.

:func:`write_tables` writes a run's CSV files and controller log, :func:`write_summary` any JSON
(summary.json, comparison.json); the figures are ``cosim.report.plots``, animation.html ``cosim.report.animation``.

Column names carry their SI unit (``e_x_m``, ``f1_N``, ``top_wx_rad_s``); quaternions are
scalar first (``_q_eta``, ``_q_eps1..3``); Euler angles ``[alpha, beta, gamma]`` with
``R = Rz(gamma) Ry(beta) Rx(alpha)``; ``e = ref - p`` is the controller's translation error.
"""

from __future__ import annotations

import json
import math
import platform
import sys
from functools import cache
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from cosim.metrics.reference import Baseline
from cosim.recorder import CHANNEL_WIDTHS, RunRecord, row_columns
from cosim.report.atomic_file import atomic_path, write_text_atomic
from cosim.report.csv_stream import write_csv_rows
from cosim.report.row_table import RowTable, computed

__all__ = [
    "TimeseriesTable",
    "csv_rows",
    "distribution_version",
    "library_versions",
    "timeseries_header",
    "timeseries_table",
    "write_baseline_csv",
    "write_controller_log",
    "write_summary",
    "write_tables",
    "write_timeseries",
    "write_timeseries_rows",
]

_Q = ("q_eta", "q_eps1", "q_eps2", "q_eps3")
_EULER = ("alpha_rad", "beta_rad", "gamma_rad")


def _cols(prefix: str, names: tuple[str, ...] | list[str]) -> list[str]:
    return [f"{prefix}{n}" for n in names]


_SOURCES: tuple[tuple[tuple[str, ...], str | tuple[str, str]], ...] = (
    # timeseries.csv's column groups, in order: (names, the record's channel, or (a computed group's operation, the
    # channel it reads): cosim.report.row_table.computed)
    (("t_s",), "t"),
    (tuple(_cols("base_", ["x_m", "y_m", "z_m"])), "base_p"),
    (tuple(_cols("base_", _Q)), "base_q"),
    (tuple(_cols("base_", _EULER)), ("euler", "base_q")),
    (tuple(_cols("top_", ["x_m", "y_m", "z_m"])), "top_p"),
    (tuple(_cols("top_", _Q)), "top_q"),
    (("e_x_m", "e_y_m", "e_z_m"), ("error", "top_p")),
    (tuple(_cols("top_", _EULER)), ("euler", "top_q")),
    (tuple(_cols("top_", ["vx_m_s", "vy_m_s", "vz_m_s"])), "top_v"),
    (tuple(_cols("top_", ["wx_rad_s", "wy_rad_s", "wz_rad_s"])), "top_omega"),
    (tuple(f"leg{i}_length_m" for i in range(1, 7)), "leg_lengths"),
    (tuple(f"leg{i}_rate_m_s" for i in range(1, 7)), "leg_rates"),
    (tuple(f"f{i}_cmd_N" for i in range(1, 7)), "f_cmd"),
    (tuple(f"f{i}_N" for i in range(1, 7)), "f_applied"),
    (("u_F_x_N", "u_F_y_N", "u_F_z_N"), "u_F"),
    (("u_tau_x_Nm", "u_tau_y_Nm", "u_tau_z_Nm"), "u_tau"),
    (("closure_residual_m",), "closure_residual"),
    (("jacobian_cond",), "jacobian_cond"),
    (("end_stop_hits",), "end_stop_hits"),
    (("deck_Fx_N", "deck_Fy_N", "deck_Fz_N", "deck_tx_Nm", "deck_ty_Nm", "deck_tz_Nm"), "deck_wrench"),
    (("energy_J",), "energy"),
    (("ref_used_x_m", "ref_used_y_m", "ref_used_z_m"), "ref_used_p"),
    (tuple(_cols("ref_used_", _Q)), "ref_used_q"),
    (("ride_translation", "ride_rotation"), "ride"),
    (("workspace",), "workspace"),
)
_HEADER = [name for names, _ in _SOURCES for name in names]


def _or_nan(x: np.ndarray | None, n: int, width: int) -> np.ndarray:
    """A channel a record may lack (the workspace governor's): NaN rows in its place."""
    if x is not None:
        return x
    return np.full((n, width) if width else n, np.nan)


def timeseries_table(record: RunRecord, ref_p: np.ndarray) -> tuple[list[str], np.ndarray]:
    """Header and (N, columns) data of timeseries.csv."""
    n = len(record)
    data = np.empty((n, len(_HEADER)))
    at = 0
    ref = np.asarray(ref_p, dtype=float)
    for names, source in _SOURCES:  # each group copied into its columns (one array, no hstack of temporaries)
        if isinstance(source, tuple):
            a = computed(source[0], getattr(record, source[1]), ref)
        else:
            a = _or_nan(getattr(record, source), n, CHANNEL_WIDTHS[source])
        data[:, at : at + len(names)] = np.reshape(a, (n, len(names)))
        at += len(names)
    return list(_HEADER), data


def row_table(ref_p: np.ndarray) -> RowTable:
    """timeseries.csv's table of a :class:`cosim.recorder.Recorder`'s rows (:data:`cosim.recorder.ROW_COLUMNS`): each
    column gathered from its channel's, the computed groups' written over (their columns gather column 0 first)."""
    columns: list[int] = []
    groups: list[tuple[int, int, str, list[int]]] = []
    for names, source in _SOURCES:
        if isinstance(source, tuple):
            groups.append((len(columns), len(columns) + len(names), source[0], row_columns(source[1])))
            columns += [0] * len(names)
        else:
            columns += row_columns(source)
    return RowTable(columns, groups, ref_p)


class TimeseriesTable:
    """timeseries.csv's rows, the table a :class:`cosim.recorder.StreamingRecorder` streams: of a record
    (:func:`timeseries_table`), or of a recorder's rows themselves (:attr:`rows`, a :func:`row_table`: one gather of the
    channels' columns and the computed groups beside it, the same numbers without a record's views; a CSV writer process
    applies it itself; ``tests/test_recorder_stream.py``)."""

    def __init__(self, ref_p: np.ndarray) -> None:
        self.ref_p = np.asarray(ref_p, dtype=float)
        self.rows = row_table(self.ref_p)

    def __call__(self, record: RunRecord) -> np.ndarray:
        return timeseries_table(record, self.ref_p)[1]

    def of_rows(self, rows: np.ndarray) -> np.ndarray:
        """The table of a recorder's rows (N x its row size)."""
        return self.rows(rows)


def timeseries_header() -> str:
    """timeseries.csv's header line (no newline)."""
    return ",".join(_HEADER)


def write_timeseries_rows(fh: Any, record: RunRecord, ref_p: np.ndarray) -> None:
    """Append ``record``'s rows to an open timeseries.csv (the header already written)."""
    write_csv_rows(fh, timeseries_table(record, ref_p)[1])


def write_timeseries(path: Path, record: RunRecord, ref_p: np.ndarray) -> Path:
    """timeseries.csv: one header row, one row per communication point (world frame unless the name says body)."""
    header, data = timeseries_table(record, ref_p)
    return write_csv(path, header, data)


def write_csv(path: Path, header: list[str], data: np.ndarray) -> Path:
    """A CSV file written atomically: the header line, then the rows as ``np.savetxt(fmt="%.10g", delimiter=",")``
    writes them (the same bytes, formatted in blocks: :func:`cosim.report.csv_stream.write_csv_rows`)."""
    with atomic_path(path) as tmp, tmp.open("w", encoding="utf-8", newline="\n") as fh:
        fh.write(",".join(header) + "\n")
        write_csv_rows(fh, data)
    return path


def csv_rows(path: Path) -> int:
    """Data rows of a CSV file with one header line."""
    with Path(path).open("rb") as fh:
        return max(sum(block.count(b"\n") for block in iter(lambda: fh.read(1 << 20), b"")) - 1, 0)


def write_baseline_csv(path: Path, baseline: Baseline, ref_p: np.ndarray) -> Path:
    """uncontrolled_baseline.csv: forward kinematics of the home leg lengths (legs locked) on the same base motion."""
    header = ["t_s", "e_x_m", "e_y_m", "e_z_m", *_cols("top_", _EULER)]
    ref = np.asarray(ref_p, dtype=float)
    data = np.hstack([baseline.t[:, None], computed("error", baseline.top_p, ref), computed("euler", baseline.top_q, ref)])
    return write_csv(path, header, data)


def write_controller_log(path: Path, lines: list[str]) -> Path | None:
    """controller_log.txt with the FMU's messages (only written when there are any)."""
    if not lines:
        return None
    return write_text_atomic(path, "\n".join(lines) + "\n")


def write_tables(
    folder: Path, record: RunRecord | None, baseline: Baseline | None, ref_p: np.ndarray, controller_log: list[str]
) -> list[Path]:
    """A run folder's text files: timeseries.csv (unless ``record`` is None: streamed already), uncontrolled_baseline.csv
    (with a baseline), controller_log.txt (with messages)."""
    files = [] if record is None else [write_timeseries(folder / "timeseries.csv", record, ref_p)]
    if baseline is not None:
        files.append(write_baseline_csv(folder / "uncontrolled_baseline.csv", baseline, ref_p))
    log = write_controller_log(folder / "controller_log.txt", controller_log)
    return files + ([log] if log else [])


def library_versions() -> dict[str, str]:
    """Versions of python and the libraries a result depends on (looked up once a process: the metadata search costs
    tens of milliseconds of a run; each caller gets its own dict)."""
    return dict(_versions())


@cache
def _versions() -> dict[str, str]:
    out = {"python": platform.python_version(), "platform": sys.platform}
    for dist in ("numpy", "scipy", "pin", "fmpy", "pydantic", "matplotlib", "meshcat", "stewart-stabiliser"):
        try:
            out[dist] = distribution_version(metadata.distribution(dist))
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def distribution_version(dist: metadata.Distribution) -> str:
    """``dist.version``, read from the metadata's ``Version:`` header line instead of parsing the whole file with the email
    parser (which ``metadata.version`` does: most of the lookup's time, for a long description); the parser's answer
    where no such line heads the file."""
    text = dist.read_text("METADATA") or dist.read_text("PKG-INFO") or ""
    for line in text.splitlines():
        if not line.strip():  # the end of the headers
            break
        if line.startswith("Version:"):
            return line[len("Version:") :].strip()
    return dist.version


def jsonable(x: Any) -> Any:
    """NaN and infinities become null (JSON has neither); numpy scalars and arrays become Python values."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, np.generic):
        return jsonable(x.item())
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, Path):
        return str(x)
    return x


def write_summary(path: Path, summary: dict[str, Any]) -> Path:
    """summary.json (NaN written as null)."""
    return write_text_atomic(path, json.dumps(jsonable(summary), indent=2, allow_nan=False) + "\n")
