"""PNG figures in the layout of the paper's Fig. 3 (uncontrolled), Fig. 4 (controlled) and Fig. 5 (leg forces).

Fig. 3/4: position errors e1..e3 (``e = ref - p``, shown in mm) and the top's Euler angles
alpha, beta, gamma [rad] against time; Fig. 5: the six leg forces [N]. :func:`plot_run` writes
a run folder's figures (fig3_uncontrolled.png, and for a controlled run fig4_controlled.png and
fig5_leg_forces.png, its fig3 then being the kinematic baseline); :func:`plot_comparison` the
runs of a ``compare`` scenario overlaid (comparison.png). Matplotlib with the Agg backend (no
display needed).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from cosim.metrics import Baseline
from cosim.recorder import RunRecord, to_euler

__all__ = ["plot_comparison", "plot_leg_forces", "plot_run", "plot_states"]

_E_LABELS = ("$e_1$", "$e_2$", "$e_3$")
_ANGLE_LABELS = (r"$\alpha$", r"$\beta$", r"$\gamma$")


def plot_states(t: np.ndarray, e: np.ndarray, euler: np.ndarray, title: str, path: Path) -> Path:
    """Fig. 3 / Fig. 4 layout: e [m] plotted in mm (top), Euler angles [rad] (bottom)."""
    fig, (ax_e, ax_r) = plt.subplots(2, 1, sharex=True, figsize=(8, 6), constrained_layout=True)
    for k in range(3):
        ax_e.plot(t, 1e3 * e[:, k], lw=0.9, label=_E_LABELS[k])
        ax_r.plot(t, euler[:, k], lw=0.9, label=_ANGLE_LABELS[k])
    ax_e.set_ylabel("position error [mm]")
    ax_r.set_ylabel("angle [rad]")
    ax_r.set_xlabel("t [s]")
    for ax in (ax_e, ax_r):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", ncol=3, fontsize=8)
    ax_e.set_title(title)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_leg_forces(t: np.ndarray, f: np.ndarray, title: str, path: Path) -> Path:
    """Fig. 5 layout: the six leg forces [N] (positive extends the leg)."""
    fig, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
    for i in range(6):
        ax.plot(t, f[:, i], lw=0.8, label=f"$f_{i + 1}$")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("leg force [N]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", ncol=6, fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_run(record: RunRecord, baseline: Baseline | None, ref_p: np.ndarray, title: str, controlled: bool, folder: Path) -> list[Path]:
    """A run folder's figures: Fig. 3 of an uncontrolled run, or Fig. 3 (the kinematic baseline), 4 and 5 of a controlled one."""
    e, euler = ref_p - record.top_p, to_euler(record.top_q)
    if not controlled:
        return [plot_states(record.t, e, euler, f"{title}, legs locked (uncontrolled)", folder / "fig3_uncontrolled.png")]
    files = []
    if baseline is not None:
        files.append(
            plot_states(
                baseline.t,
                ref_p - baseline.top_p,
                to_euler(baseline.top_q),
                "legs locked at home length on the same base motion (kinematic baseline)",
                folder / "fig3_uncontrolled.png",
            )
        )
    files.append(plot_states(record.t, e, euler, f"{title}, controlled", folder / "fig4_controlled.png"))
    files.append(plot_leg_forces(record.t, record.f_cmd, f"{title}: leg forces", folder / "fig5_leg_forces.png"))
    return files


def plot_comparison(runs: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]], path: Path) -> Path:
    """The same scenario on several plants: each run's (t, e [m], euler [rad], f [N]) overlaid, one panel per quantity."""
    fig, axes = plt.subplots(4, 3, sharex=True, figsize=(12, 9), constrained_layout=True)
    for name, (t, e, euler, f) in runs.items():
        for k in range(3):
            axes[0, k].plot(t, 1e3 * e[:, k], lw=0.8, label=name)
            axes[1, k].plot(t, euler[:, k], lw=0.8, label=name)
            axes[2, k].plot(t, f[:, k], lw=0.8, label=name)
            axes[3, k].plot(t, f[:, k + 3], lw=0.8, label=name)
    for k in range(3):
        axes[0, k].set_title(f"{_E_LABELS[k]} [mm]")
        axes[1, k].set_title(f"{_ANGLE_LABELS[k]} [rad]")
        axes[2, k].set_title(f"$f_{k + 1}$ [N]")
        axes[3, k].set_title(f"$f_{k + 4}$ [N]")
        axes[3, k].set_xlabel("t [s]")
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
