"""The uncontrolled baseline a run's attenuation is measured against: the legs locked at home length.

The baseline is pure kinematics (DESIGN.md): the top carried rigidly by the deck at its home pose, which is the forward
kinematics of the home leg lengths on the same base motion (:func:`locked_leg_baseline`); rotation and translation
attenuation are the baseline's RMS over the run's RMS at the same instants of the metric window (:func:`baseline_figures`,
used by the reference and the streamed evaluation alike).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from cosim.metrics.statistics import peak_of, rms
from model.base_motion import BaseMotion, sample
from model.kinematics import rotation_angle
from model.parameters import StewartParameters

__all__ = ["NO_DISTURBANCE", "Baseline", "baseline_figures", "locked_leg_baseline"]


@dataclass(frozen=True)
class Baseline:
    """Locked-leg top pose at times ``t`` [s] (a subset of the record's times): position [m], scalar-first quaternion."""

    t: np.ndarray
    top_p: np.ndarray
    top_q: np.ndarray


def locked_leg_baseline(params: StewartParameters, base_motion: BaseMotion, t: np.ndarray) -> Baseline:
    """Top pose with the legs locked at home length at the times ``t``.

    Constant leg lengths fix the top's pose relative to the base (forward kinematics in the base frame gets the same
    input at every instant), and at the home lengths that pose is the home pose (p0, level): the top moves rigidly with
    the deck, ``p = p_B + R_B p0``, ``q = q_B``. That is what forward kinematics of the home lengths on the moving base
    gives (``tests/test_metrics.py`` compares the two), without a Newton solve per sample.
    """
    t = np.array(t, dtype=float)  # a copy: a strided view of the run's times would keep all of them alive
    rows = sample(base_motion, t)
    p_B, q_B = rows[:, 0:3], rows[:, 3:7]
    w, u = q_B[:, :1], q_B[:, 1:]
    p0 = np.broadcast_to(np.asarray(params.home_position, dtype=float), p_B.shape)
    u_p0 = np.cross(u, p0)  # R_B p0 = p0 + 2 w (u x p0) + 2 u x (u x p0) for the unit quaternion (w, u)
    return Baseline(t, p_B + p0 + 2.0 * (w * u_p0 + np.cross(u, u_p0)), q_B.copy())


NO_DISTURBANCE = 1e-9
"""[m] or [rad]: a baseline RMS below this means there was nothing to attenuate."""


def baseline_figures(
    baseline: Baseline, inside: np.ndarray, ref_p: np.ndarray, run_translation_rms: float, run_rotation_rms: float
) -> dict[str, Any]:
    """The baseline's RMS and peaks on its samples ``inside`` the window; the attenuations against the run's RMS there."""
    e_b = np.asarray(ref_p)[None, :] - baseline.top_p[inside]
    theta_b = rotation_angle(baseline.top_q[inside])
    tr_b, rot_b = rms(np.linalg.norm(e_b, axis=1)), rms(theta_b)
    return {
        "uncontrolled_baseline": {
            "translation_rms_m": tr_b,
            "translation_peak_m": peak_of(np.linalg.norm(e_b, axis=1)),
            "rotation_rms_rad": rot_b,
            "rotation_peak_rad": peak_of(theta_b),
            "samples": int(inside.sum()),
        },
        "translation_attenuation": _ratio(tr_b, run_translation_rms),
        "rotation_attenuation": _ratio(rot_b, run_rotation_rms),
    }


def _ratio(baseline_rms: float, run_rms: float) -> float | None:
    """Attenuation baseline / run; None when the baseline saw no disturbance (before the waves start)."""
    if baseline_rms <= NO_DISTURBANCE:
        return None
    return baseline_rms / run_rms if run_rms > 0 else math.inf
