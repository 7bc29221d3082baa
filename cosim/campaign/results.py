"""A sweep's results folder: one JSON file per finished case, the table, sweep.json, the plots and the worst cases.

Layout of ``--out DIR``: ``cases/<key>.json`` (one per finished case: its row and its run's summary, written atomically
the moment it finishes: what a resumed sweep reads back), ``results.csv`` (one row per case: index, key, the axis
values, status, stop reason, wall time, worker, then every collected metric; ``results.parquet`` too when pyarrow is
installed), ``sweep.json`` (the sweep file, versions, hashes, timings, the worst cases), ``worst.md``, and
``plots/``: each plotted metric against each axis, and a heat map per metric for a sweep that is one two-axis grid.
A case's key is a hash of its resolved scenario (file fields by content), the FMU's hash and the plant's and the
evaluation's source hashes (``cosim.campaign.worker.source_hash``): a changed controller or plant never reuses a row.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
from pathlib import Path
from typing import Any

from cosim.campaign.case_checks import scenario_identity
from cosim.campaign.spec import PATH_FIELDS, Case, Sweep
from cosim.campaign.worker import flatten
from cosim.report.atomic_file import write_text_atomic
from cosim.report.tables import jsonable

__all__ = ["REUSED_STATUSES", "ResultStore", "case_key", "table_rows", "worst_cases", "write_plots"]

REUSED_STATUSES = ("completed", "stopped", "invalid")
"""rows a resumed sweep keeps (a simulation's result, or a scenario that will be refused again); an ``error``, ``killed``
or ``preflight`` row is run again."""
FIXED_COLUMNS = ("index", "key", "status", "stop_reason", "t_end_s", "wall_time_s", "worker", "host")


def _file_digest(path: str) -> str:
    try:
        return "sha256:" + hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return f"missing:{Path(path).name}"


def case_key(case: Case, fmu_sha256: str | None, plant_hash: str, evaluation_hash: str) -> str:
    """The case's identity: its validated scenario (name and description left out, file fields by content) and the hashes."""
    dump = scenario_identity(case.spec)
    for section, key in PATH_FIELDS:
        if dump.get(section, {}).get(key) is not None:
            dump[section][key] = _file_digest(str(case.spec.source.parent / dump[section][key]))
    blob = json.dumps([dump, fmu_sha256, plant_hash, evaluation_hash], sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:24]


class ResultStore:
    """The ``cases/`` folder: finished cases by key, each file written atomically."""

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)
        self.cases = self.folder / "cases"  # created with the first row (a sweep refused before it writes nothing)

    def load(self) -> dict[str, dict[str, Any]]:
        """The rows already written, by key (a file that does not parse is ignored: its case runs again)."""
        out = {}
        for f in self.cases.glob("*.json"):
            try:
                row = json.loads(f.read_text())
            except (OSError, ValueError):
                continue
            if isinstance(row, dict) and row.get("key") == f.stem:
                out[f.stem] = row
        return out

    def write(self, row: dict[str, Any]) -> None:
        self.cases.mkdir(parents=True, exist_ok=True)
        write_text_atomic(self.cases / f"{row['key']}.json", json.dumps(jsonable(row), allow_nan=False) + "\n")


def table_rows(sweep: Sweep, rows: list[dict[str, Any]], metrics: list[str] | None) -> tuple[list[str], list[dict[str, Any]]]:
    """(columns, flat rows) of the results table: fixed columns, the axis values, then the metrics (all, or those selected)."""
    flat_rows, metric_names = [], []
    for r in sorted(rows, key=lambda r: r["index"]):
        m = flatten((r.get("summary") or {}).get("metrics") or {})
        if metrics is not None:
            m = {k: v for k, v in m.items() if any(k == s or k.startswith((f"{s}.", f"{s}[")) for s in metrics)}
        metric_names += [k for k in m if k not in metric_names]
        case = sweep.cases[r["index"]]
        flat_rows.append({**{c: r.get(c) for c in FIXED_COLUMNS}, **case.columns, **m})
    return [*FIXED_COLUMNS, *sweep.axis_columns, *metric_names], flat_rows


def write_table(folder: Path, columns: list[str], rows: list[dict[str, Any]]) -> list[Path]:
    """results.csv (and results.parquet when pyarrow is installed), atomically."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if v is None else v) for k, v in r.items()})
    written = [write_text_atomic(folder / "results.csv", buf.getvalue())]
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return written
    from cosim.report.atomic_file import atomic_path

    table = pa.Table.from_pylist([{c: _scalar(r.get(c)) for c in columns} for r in rows])
    with atomic_path(folder / "results.parquet") as tmp:
        pq.write_table(table, tmp)
    return [*written, folder / "results.parquet"]


def _scalar(v: Any) -> Any:
    return v if v is None or isinstance(v, bool | int | float) else str(v)


def _number(v: Any) -> float | None:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        return None
    return float(v)


def worst_cases(rows: list[dict[str, Any]], metric: str, lowest_is_worst: bool, count: int) -> list[dict[str, Any]]:
    """Every case that did not complete, then the ``count`` completed cases with the worst ``metric`` (a missing value first)."""
    failed = [r for r in rows if r.get("status") != "completed"]
    done = [r for r in rows if r.get("status") == "completed"]
    sign = 1.0 if lowest_is_worst else -1.0
    done.sort(key=lambda r: (_number(r.get(metric)) is not None, sign * (_number(r.get(metric)) or 0.0)))
    return failed + done[:count]


def worst_markdown(sweep: Sweep, worst: list[dict[str, Any]], metric: str) -> str:
    cols = ["index", *sweep.axis_columns, "status", metric]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in worst:
        cells = []
        for c in cols:
            v = r.get(c)
            cells.append(f"{v:.4g}" if isinstance(v, float) else " ".join(str(v).split())[:120].replace("|", "/"))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_plots(folder: Path, sweep: Sweep, rows: list[dict[str, Any]], metrics: list[str]) -> list[Path]:
    """plots/<metric>_vs_<axis>.png (completed cases; a stopped case as a red cross at its value) and, for a two-axis
    grid, plots/heatmap_<metric>.png."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = folder / "plots"
    out.mkdir(exist_ok=True)
    files = []
    for m in metrics:
        if not any(_number(r.get(m)) is not None for r in rows):
            continue
        for axis in sweep.axis_columns:
            xs = [r.get(axis) for r in rows]
            numeric = all(_number(x) is not None for x in xs)
            labels = sorted({str(x) for x in xs}) if not numeric else []
            fig, ax = plt.subplots(figsize=(6, 4))
            styles = ((True, {"marker": "o", "color": "C0", "ls": "", "ms": 4}), (False, {"marker": "x", "color": "red", "ls": ""}))
            for ok, style in styles:
                sel = [r for r in rows if (r.get("status") == "completed") == ok and _number(r.get(m)) is not None]
                x = [float(r[axis]) if numeric else float(labels.index(str(r.get(axis)))) for r in sel]
                ax.plot(x, [r[m] for r in sel], alpha=0.7, label="completed" if ok else "stopped early", **style)
            if labels:
                ax.set_xticks(range(len(labels)), labels, rotation=30, ha="right")
            ax.set_xlabel(axis)
            ax.set_ylabel(m)
            ax.set_title(f"{sweep.name}: {m}")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
            fig.tight_layout()
            path = out / f"{_safe(m)}_vs_{_safe(axis)}.png"
            fig.savefig(path, dpi=110)
            plt.close(fig)
            files.append(path)
        if sweep.grid_shape is not None:
            files.append(_heatmap(out, sweep, rows, m, plt))
    return files


def _heatmap(out: Path, sweep: Sweep, rows: list[dict[str, Any]], m: str, plt: Any) -> Path:
    import numpy as np

    a, b = sweep.grid_shape or ("", "")
    xs = list(dict.fromkeys(c.columns[a] for c in sweep.cases))
    ys = list(dict.fromkeys(c.columns[b] for c in sweep.cases))
    grid = np.full((len(ys), len(xs)), np.nan)
    for r in rows:
        v = _number(r.get(m))
        if v is not None and r.get("status") == "completed":
            grid[ys.index(r[b]), xs.index(r[a])] = v
    fig, ax = plt.subplots(figsize=(6, 4.5))
    im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
    ax.set_xticks(range(len(xs)), [str(x) for x in xs], rotation=30, ha="right")
    ax.set_yticks(range(len(ys)), [str(y) for y in ys])
    finite = grid[np.isfinite(grid)]
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    for (i, j), v in np.ndenumerate(grid):
        light = not np.isnan(v) and hi > lo and (v - lo) / (hi - lo) > 0.6  # viridis is light at its top: dark text there
        ax.text(j, i, "n/a" if np.isnan(v) else f"{v:.3g}", ha="center", va="center", color="k" if light else "w", fontsize=8)
    ax.set_xlabel(a)
    ax.set_ylabel(b)
    fig.colorbar(im, ax=ax, label=m)
    ax.set_title(f"{sweep.name}: {m}")
    fig.tight_layout()
    path = out / f"heatmap_{_safe(m)}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name).strip("_")
