"""PNG figures in the layout of the paper's Fig. 3 (uncontrolled), Fig. 4 (controlled) and Fig. 5 (leg forces).

Fig. 3/4: position errors e1..e3 (``e = ref - p``, in m, mm or um by their size: ``cosim.report.units``) and the top's
Euler angles alpha, beta, gamma [rad] against time; Fig. 5: the six leg forces [N or kN]. :func:`plot_run` writes
a run folder's figures (fig3_uncontrolled.png, and for a controlled run fig4_controlled.png and
fig5_leg_forces.png, its fig3 then being the kinematic baseline); :func:`plot_comparison` the
runs of a ``compare`` scenario overlaid (comparison.png). Matplotlib with the Agg backend (no
display needed).

Long runs are decimated to ``MAX_PLOT_POINTS`` points per line by a min/max envelope (each
bucket of samples keeps its smallest and largest value, so peaks survive); a streamed run's
envelope is collected while it runs (``cosim.report.envelope``: no per-step series in memory). Every
PNG is written atomically (``cosim.report.atomic_file.atomic_path``).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from cosim.metrics.reference import Baseline
from cosim.recorder import RunRecord, RunSeries
from cosim.report.atomic_file import atomic_path
from cosim.report.envelope import MAX_PLOT_POINTS, PlotData, plot_data_of, series_plot_data
from cosim.report.units import FORCE, LENGTH, axis_unit
from model.kinematics import to_euler

matplotlib.rcParams["agg.path.chunksize"] = 1000  # Agg rasterises long jagged paths in pieces: its memory stays small

__all__ = ["MAX_PLOT_POINTS", "decimated_rows", "envelope", "plot_comparison", "plot_data", "plot_leg_forces", "plot_run", "plot_states"]


def envelope(t: np.ndarray, y: np.ndarray, cap: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(t, y) decimated to at most about ``cap`` points: per bucket its minimum and maximum, in time order."""
    n, cap = len(t), MAX_PLOT_POINTS if cap is None else cap
    if n <= cap:
        return t, y
    b = -(-2 * n // cap)
    nb = n // b
    blocks = y[: nb * b].reshape(nb, b)
    lo, hi = np.argmin(blocks, axis=1), np.argmax(blocks, axis=1)
    offsets = np.arange(nb) * b
    idx = np.column_stack([np.minimum(lo, hi), np.maximum(lo, hi)]) + offsets[:, None]
    idx = np.concatenate([idx.ravel(), np.arange(nb * b, n)])
    return t[idx], y[idx]


def _euler(q: np.ndarray, rows: int = 1 << 15) -> np.ndarray:
    """:func:`model.kinematics.to_euler` in blocks: bounded temporaries on long runs."""
    out = np.empty((len(q), 3))
    for a in range(0, len(q), rows):
        out[a : a + rows] = to_euler(q[a : a + rows])
    return out


def decimated_rows(n: int, columns: Callable[[int, int], np.ndarray], cap: int | None = None) -> np.ndarray:
    """Rows to plot of an n-row series: per bucket of rows, the rows of each column's minimum and maximum (all rows if n <= cap).

    ``columns(a, b)`` gives rows ``[a, b)`` of the plotted quantities (b - a, k); evaluated block by block (bounded memory).
    """
    cap = MAX_PLOT_POINTS if cap is None else cap
    if n <= cap:
        return np.arange(n)
    b = -(-2 * n // cap)
    step = b * max(1, (1 << 15) // b)
    keep = []
    for a in range(0, n, step):
        block = columns(a, min(a + step, n))
        m = block.shape[0] // b * b
        if m:
            r = block[:m].reshape(m // b, b, -1)
            off = a + (np.arange(m // b) * b)[:, None]
            keep += [(np.argmin(r, axis=1) + off).ravel(), (np.argmax(r, axis=1) + off).ravel()]
        keep.append(np.arange(a + m, a + block.shape[0]))
    return np.unique(np.concatenate(keep))


def _save(fig: plt.Figure, path: Path, dpi: int) -> Path:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    plt.close(fig)
    return path


_E_LABELS = ("$e_1$", "$e_2$", "$e_3$")
_ANGLE_LABELS = (r"$\alpha$", r"$\beta$", r"$\gamma$")


def plot_states(t: np.ndarray, e: np.ndarray, euler: np.ndarray, title: str, path: Path) -> Path:
    """Fig. 3 / Fig. 4 layout: e [m] plotted in the unit its size calls for (top), Euler angles [rad] (bottom)."""
    fig, (ax_e, ax_r) = plt.subplots(2, 1, sharex=True, figsize=(8, 6), constrained_layout=True)
    factor, unit = axis_unit(e, LENGTH)
    for k in range(3):
        ax_e.plot(*envelope(t, e[:, k] / factor), lw=0.9, label=_E_LABELS[k])
        ax_r.plot(*envelope(t, euler[:, k]), lw=0.9, label=_ANGLE_LABELS[k])
    ax_e.set_ylabel(f"position error [{unit}]")
    ax_r.set_ylabel("angle [rad]")
    ax_r.set_xlabel("t [s]")
    for ax in (ax_e, ax_r):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", ncol=3, fontsize=8)
    ax_e.set_title(title)
    return _save(fig, path, 120)


def plot_leg_forces(t: np.ndarray, f: np.ndarray, title: str, path: Path) -> Path:
    """Fig. 5 layout: the six leg forces [N or kN] (positive extends the leg)."""
    fig, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
    factor, unit = axis_unit(f, FORCE)
    for i in range(6):
        ax.plot(*envelope(t, f[:, i] / factor), lw=0.8, label=f"$f_{i + 1}$")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"leg force [{unit}]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", ncol=6, fontsize=8)
    return _save(fig, path, 120)


def plot_run(
    record: RunRecord | RunSeries, baseline: Baseline | None, ref_p: np.ndarray, title: str, controlled: bool, folder: Path
) -> list[Path]:
    """A run folder's figures: Fig. 3 of an uncontrolled run, or Fig. 3 (the kinematic baseline), 4 and 5 of a controlled one.

    The rows plotted are :func:`decimated_rows` of the record; a streamed run's (:class:`RunSeries`) were collected during
    the run (``cosim.report.envelope``), a record in memory's are selected here.
    """
    pd = plot_data(record)
    t, e, euler, f = pd.t, ref_p - pd.top_p, pd.euler, pd.f_cmd
    if not controlled:
        return [plot_states(t, e, euler, f"{title}, legs locked (uncontrolled)", folder / "fig3_uncontrolled.png")]
    files = []
    if baseline is not None:
        files.append(
            plot_states(
                baseline.t,
                ref_p - baseline.top_p,
                _euler(baseline.top_q),
                "legs locked at home length on the same base motion (kinematic baseline)",
                folder / "fig3_uncontrolled.png",
            )
        )
    files.append(plot_states(t, e, euler, f"{title}, controlled", folder / "fig4_controlled.png"))
    files.append(plot_leg_forces(t, f, f"{title}: leg forces", folder / "fig5_leg_forces.png"))
    return files


def plot_data(record: RunRecord | RunSeries) -> PlotData:
    """The rows a figure draws of ``record`` (``cosim.report.envelope.PlotData``)."""
    if isinstance(record, RunSeries):
        return series_plot_data(record)
    t = record.t
    H = float(t[1] - t[0]) if len(t) > 1 else 1.0
    return plot_data_of(float(t[0]) if len(t) else 0.0, H, record.top_p, record.top_q, record.f_cmd)


def plot_comparison(runs: dict[str, PlotData], ref_p: np.ndarray, path: Path) -> Path:
    """The same scenario on several plants: each run's e [m], Euler angles [rad] and leg forces [N] overlaid, one panel per
    quantity (each line the min/max envelope of the whole run, :meth:`cosim.report.envelope.PlotData.line`)."""
    fig, axes = plt.subplots(4, 3, sharex=True, figsize=(12, 9), constrained_layout=True)
    e_factor, e_unit = axis_unit(np.concatenate([(ref_p - pd.top_p).ravel() for pd in runs.values()]), LENGTH)
    f_factor, f_unit = axis_unit(np.concatenate([pd.f_cmd.ravel() for pd in runs.values()]), FORCE)
    for name, pd in runs.items():
        e = ref_p - pd.top_p
        for k in range(3):
            axes[0, k].plot(*pd.line(e[:, k] / e_factor), lw=0.8, label=name)
            axes[1, k].plot(*pd.line(pd.euler[:, k]), lw=0.8, label=name)
            axes[2, k].plot(*pd.line(pd.f_cmd[:, k] / f_factor), lw=0.8, label=name)
            axes[3, k].plot(*pd.line(pd.f_cmd[:, k + 3] / f_factor), lw=0.8, label=name)
    for k in range(3):
        axes[0, k].set_title(f"{_E_LABELS[k]} [{e_unit}]")
        axes[1, k].set_title(f"{_ANGLE_LABELS[k]} [rad]")
        axes[2, k].set_title(f"$f_{k + 1}$ [{f_unit}]")
        axes[3, k].set_title(f"$f_{k + 4}$ [{f_unit}]")
        axes[3, k].set_xlabel("t [s]")
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    return _save(fig, path, 110)
