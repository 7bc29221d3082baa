"""A run's time series in memory, one row per communication point (:class:`RunRecord`), and the workspace governor's
summary figures (:func:`governor_figures`), read from a record or from a streamed run's running extremes
(``cosim.recorder``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["RunRecord", "governor_figures"]


@dataclass(frozen=True)
class RunRecord:
    """Time series of one run, one row per communication point ``t_k`` [s].

    Poses and velocities as in :class:`model.signals.PlantOutputs` (world frame, scalar-first
    quaternions, ``top_omega`` body frame). ``f_cmd`` is the controller's leg force [N],
    ``f_applied`` what the plant got over ``[t_k, t_k + H]`` (differs only with an actuator lag);
    ``u_F`` [N] (world) and ``u_tau`` [N m] (body) are NaN for a controller that does not report them.
    """

    t: np.ndarray
    base_p: np.ndarray
    base_q: np.ndarray
    top_p: np.ndarray
    top_q: np.ndarray
    top_v: np.ndarray
    top_omega: np.ndarray
    leg_lengths: np.ndarray
    leg_rates: np.ndarray
    f_cmd: np.ndarray
    f_applied: np.ndarray
    u_F: np.ndarray
    u_tau: np.ndarray
    closure_residual: np.ndarray
    jacobian_cond: np.ndarray
    end_stop_hits: np.ndarray
    deck_wrench: np.ndarray
    energy: np.ndarray
    ref_used_p: np.ndarray | None = None
    ref_used_q: np.ndarray | None = None
    ride: np.ndarray | None = None
    workspace: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def governor_extremes(self) -> tuple[int, np.ndarray, float]:
        """Rows with a riding fraction above 0, the peak riding fractions and the peak workspace used (NaN where the
        controller does not report them)."""
        if self.ride is None or self.workspace is None or not len(self):
            return 0, np.full(2, np.nan), np.nan
        governed = int(np.count_nonzero(np.any(self.ride > 0.0, axis=1)))
        ride_peak = np.nanmax(self.ride, axis=0) if np.any(np.isfinite(self.ride)) else np.full(2, np.nan)
        workspace_peak = float(np.nanmax(self.workspace)) if np.any(np.isfinite(self.workspace)) else np.nan
        return governed, ride_peak, workspace_peak

    def governor(self, H: float) -> dict[str, Any]:
        """The workspace governor over the whole run (:func:`governor_figures`)."""
        return governor_figures(*self.governor_extremes(), H)

    @property
    def max_jacobian_cond(self) -> float:
        return float(np.nanmax(self.jacobian_cond)) if len(self) else float("nan")

    @property
    def max_closure_residual(self) -> float:
        return float(np.nanmax(self.closure_residual)) if len(self) else float("nan")

    @property
    def final_end_stop_hits(self) -> int:
        return int(self.end_stop_hits[-1]) if len(self) else 0


def governor_figures(governed_rows: int, ride_peak: np.ndarray, workspace_peak: float, H: float) -> dict[str, Any]:
    """The summary's ``metrics.governor``: time governed [s] (communication points with a riding fraction above 0, times H),
    the peak riding fractions (translation, rotation) and the peak workspace used (max_i |l_i - mid_i| / half_i, 1 = an end
    stop); None where the controller does not report them."""

    def number(x: float) -> float | None:
        return float(x) if np.isfinite(x) else None

    reported = np.isfinite(workspace_peak)
    return {
        "time_governed_s": governed_rows * H if reported else None,
        "peak_ride": [number(float(v)) for v in ride_peak],
        "peak_workspace": number(workspace_peak),
    }
