"""The one-screen summary printed at the end of a run."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from cosim.report.units import FORCE, LENGTH, with_prefix

if TYPE_CHECKING:
    from cosim.execution.runner import RunOutcome

__all__ = ["summary_text"]


def _fmt(x: Any, unit: str = "", digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "n/a"
    return f"{x:.{digits}g}{unit}"


def _times(ratio: float | None) -> str:
    """An attenuation ratio as '135x', or 'n/a' when there was nothing to attenuate."""
    return "n/a" if ratio is None else f"{_fmt(ratio)}x"


def _governor_line(g: dict[str, Any] | None) -> str:
    """The workspace governor's line of the summary: time governed, peak riding fractions, peak workspace used."""
    if not g or g.get("peak_workspace") is None:
        return "  workspace: not reported by the controller"
    ride = g["peak_ride"]
    return (
        f"  workspace: peak {_fmt(100 * g['peak_workspace'], ' %', 3)} of the stroke; governed {g['time_governed_s']:.2f} s "
        f"(peak riding fractions: translation {_fmt(ride[0])}, rotation {_fmt(ride[1])})"
    )


def summary_text(outcome: RunOutcome) -> str:
    """The one-screen summary printed at the end of a run."""
    s, m = outcome.summary, outcome.metrics
    tm = s["timings_s"]
    loop = sum(v for k, v in tm.items() if k.startswith("loop_")) or 1.0
    w, tr, rot, lf = m["window"], m["translation_error"], m["rotation"], m["leg_force"]
    lines = [
        f"{s['scenario_name']}: {s['plant']} plant, controller {s['controller']}: "
        + ("completed" if s["completed"] else f"STOPPED EARLY ({s['stop_reason']})"),
        f"  simulated {s['t_end_s']:.2f} s in {s['wall_time_s']:.1f} s: {_fmt(s['real_time_factor'], digits=3)}x real time "
        f"(plant {100 * tm['loop_plant'] / loop:.0f}%, controller {100 * tm['loop_controller'] / loop:.0f}%, "
        f"recording {100 * tm['loop_recording'] / loop:.0f}%); end to end {s['real_time_factor_end_to_end']['rendering_excluded']:.1f}x, "
        f"{s['real_time_factor_end_to_end']['with_rendering']:.1f}x with plots and animation",
        (
            f"  metric window: {w['count']} x {w['period_s']:.4g} s from t = {w['start_s']:.2f} s"
            + ("" if s["completed"] else " (the run stopped: the whole periods it ran)")
            if w["count"]
            else f"  metric window not reached: {w['reason']}; no window figures"
            if w.get("reason")
            else f"  metric window: no whole {w['period_s']:.4g} s period after settling at {w['settled_at_s']:.1f} s: "
            "time-domain figures over what there is, no spectral split"
        ),
        f"  translation error: RMS {with_prefix(tr['rms_m'], LENGTH)}, peak {with_prefix(tr['peak_m'], LENGTH)}"
        + (
            f"; at 0 / sigma_p / 2 sigma_p: max {with_prefix(tr['internal_model_components_max_m'], LENGTH)}, "
            f"residual RMS {with_prefix(tr['residual_rms_m'], LENGTH)}"
            if "residual_rms_m" in tr
            else ""
        ),
        f"  rotation: RMS {_fmt(rot['rms_rad'], unit=' rad')}, peak {_fmt(rot['peak_rad'], unit=' rad')}; "
        f"attenuation vs legs locked: rotation {_times(m.get('rotation_attenuation'))}, "
        f"translation {_times(m.get('translation_attenuation'))}",
        (
            "  leg forces: none commanded (legs locked; their reaction forces are not recorded)"
            if s["controller"] == "uncontrolled"
            else f"  leg forces (window): peak {with_prefix(lf['peak_N'], FORCE)}, RMS {with_prefix(lf['rms_N'], FORCE)}; "
            f"whole run peak {with_prefix(lf['peak_whole_run_N'], FORCE)}"
        ),
        _governor_line(m.get("governor")),
        f"  end-stop hits {m['end_stop_hits']}; max cond(J_T), dimensionless {_fmt(m['max_jacobian_cond'])}; "
        f"max closure residual {with_prefix(m['max_closure_residual_m'], LENGTH)}",
        f"  outputs: {outcome.folder}",
    ]
    return "\n".join(lines)
