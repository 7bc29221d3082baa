"""``report.md`` and its plots: what the design is, how far inside its bounds it stays, what the sea asks of the legs.

Plots (``plots/``): the six-axis loop's margin to the bound over every case of the grid (``margins.png``); each axis'
attenuation of the deck's motion through the actuators' damping in the nominal case (``sensitivity.png``: the top's
displacement per unit base displacement, inverted; sampled loop of :mod:`fmu.design.loop_check`, top plus
``payload_max``, nominal damping and legs, at home); the sea's leg excursions against the stroke (``stroke.png``) and
the holding plus damping forces against the force limit (``forces.png``), both from :mod:`fmu.design.feasibility`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from fmu.design.feasibility import FORCE_MARGIN, STROKE_USE_MAX, Feasibility, check_feasibility
from fmu.design.loop_check import disturbance_response, extreme_base_poses, plant_model
from fmu.design.platform import Platform
from fmu.design.platform_design import uncertainty_set
from fmu.design.rotation import RotationGains
from model import kinematics as kin
from model.parameters import StewartParameters

__all__ = ["attenuation", "write_report"]

AXES = ("x", "y", "z", "roll", "pitch", "yaw")


def _rotation(gains: dict[str, Any]) -> RotationGains:
    g = gains["configurations"]["mechanism"]
    ratios = tuple(float(r) for r in g["ratios"])
    return RotationGains(np.asarray(g["k1"]), np.asarray(g["k2"]), np.asarray(g["K_res"]).reshape(3, 2 * len(ratios)), ratios)


def attenuation(platform: Platform, params: StewartParameters, gains: dict[str, Any], omegas: np.ndarray) -> np.ndarray:
    """(len(omegas), 6) ``|x_B / x_T|`` per axis: base motion dragging the top through the damping (module docstring)."""
    pose = (np.asarray(params.home_position, dtype=float), np.array([1.0, 0, 0, 0]), np.zeros(3), np.array([1.0, 0, 0, 0]))
    J = kin.jacobian(params, *pose)
    coupling = -params.legs.damping * J[:, :6].T @ J[:, 6:]  # wrench on the top per unit base twist
    mass = params.top.mass + platform.design.payload_max
    plant = plant_model(params, mass, params.legs.damping, 1.0, extreme_base_poses(uncertainty_set(platform))["home"])
    H = disturbance_response(params, np.asarray(gains["K"]), _rotation(gains), plant, omegas)
    drag = np.einsum("wij,jk->wik", H, coupling) * (1j * omegas)[:, None, None]
    return 1.0 / np.maximum(np.abs(np.diagonal(drag, axis1=1, axis2=2)), 1e-300)


def _plots(
    platform: Platform, params: StewartParameters, gains: dict[str, Any], rows: list[list[str]], f: Feasibility, out: Path
) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = out / "plots"
    folder.mkdir(exist_ok=True)
    written = []

    def save(fig: Any, name: str) -> None:
        fig.tight_layout()
        fig.savefig(folder / name, dpi=110, metadata={"Software": None})
        plt.close(fig)
        written.append(f"plots/{name}")

    fig, ax = plt.subplots(figsize=(8, 4))
    margins = np.array([float(r[7]) for r in rows])
    for timing in dict.fromkeys(r[1] for r in rows):
        idx = [i for i, r in enumerate(rows) if r[1] == timing]
        ax.plot(idx, margins[idx], ".", ms=3, label=timing)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set(xlabel="case of the uncertainty grid", ylabel="bound - spectral radius", title="Six-axis sampled loop: margin per case")
    ax.legend()
    save(fig, "margins.png")

    sigma = platform.sea.sigma_p
    omegas = np.geomspace(0.05 * sigma, min(20 * sigma, 0.9 * math.pi / params.controller.sample_period), 300)
    att = attenuation(platform, params, gains, omegas)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for j, name in enumerate(AXES):
        ax.loglog(omegas, att[:, j], label=name)
    for r in (0.2, 0.5, 1.0, 2.0):
        ax.axvline(r * sigma, color="grey", lw=0.6, ls=":")
    ax.set(xlabel="frequency [rad/s] (dotted: 0.2, 0.5, 1, 2 sigma_p)", ylabel="|base motion / top motion|")
    ax.set_title("Attenuation of the deck's drag through the actuators' damping, nominal case")
    ax.legend(ncol=3)
    save(fig, "sensitivity.png")

    unit, scale = ("mm", 1e3) if f.stroke < 0.2 else ("m", 1.0)
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(f.times, scale * f.excursion, lw=0.8)
    for s, style in ((1.0, "-"), (STROKE_USE_MAX, "--")):
        ax.axhline(scale * s * f.stroke, color="r", ls=style, lw=0.8)
        ax.axhline(-scale * s * f.stroke, color="r", ls=style, lw=0.8)
    ax.set(xlabel="time [s]", ylabel=f"leg excursion [{unit}]", title="The sea's leg excursions, top at home (red: stroke, dashed: 90 %)")
    save(fig, "stroke.png")

    unit, scale = ("kN", 1e-3) if f.force_limit >= 1e4 else ("N", 1.0)
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(f.times, scale * f.force, lw=0.8)
    ax.axhline(scale * f.force_limit, color="r", lw=0.8)
    ax.axhline(scale * f.force_limit / FORCE_MARGIN, color="r", ls="--", lw=0.8)
    ax.set(xlabel="time [s]", ylabel=f"|force| [{unit}]", title="Holding + damping forces per leg (red: limit, dashed: limit / margin)")
    save(fig, "forces.png")
    return written


def _worst_table(rows: list[list[str]]) -> list[str]:
    lines = ["| timing | base pose | worst spectral radius | margin | case (mass kg, damping N s/m, legs x) |", "|---|---|---|---|---|"]
    groups: dict[tuple[str, str], list[str]] = {}
    for r in rows:
        key = (r[1], r[2])
        if key not in groups or float(r[6]) > float(groups[key][6]):
            groups[key] = r
    for (timing, pose), r in groups.items():
        lines.append(f"| {timing} | {pose} | {float(r[6]):.6f} | {float(r[7]):+.6f} | {r[3]}, {r[4]}, {r[5]} |")
    return lines


def write_report(platform: Platform, params: StewartParameters, gains: dict[str, Any], rows: list[list[str]], out: Path) -> list[str]:
    """Write ``report.md`` and its plots into ``out``; returns the files written (relative to ``out``)."""
    from fmu.design.scenarios import main_timeline

    f = check_feasibility(platform, params)
    written = _plots(platform, params, gains, rows, f, out)
    rep, reg, rot = gains["report"], gains["region"], gains["configurations"]["mechanism"]
    loop, tl = rep["loop_check"], main_timeline(platform, params)
    band = np.geomspace(0.1, 3.0, 200) * platform.sea.sigma_p
    at_sea = attenuation(platform, params, gains, band).min(axis=0)  # the resonators make it unbounded at their own frequencies
    top, d = platform.mechanism.top, platform.design
    text = [
        f"# Controller design for `{platform.source.name}`",
        "",
        "Written by `stewart-design` (fmu/design); every figure below is computed from the platform file by the tool.",
        "",
        "## Platform and sea",
        "",
        f"- top {top.mass:g} kg, radius {top.radius:g} m; base radius {platform.mechanism.base.radius:g} m; "
        f"home height {params.home_position[2]:g} m; sample period T = {params.controller.sample_period:g} s",
        f"- legs: stroke +-{params.legs.stroke:g} m, force limit {params.legs.force_limit:g} N, damping {params.legs.damping:g} N s/m",
        f"- sea: sigma_p = {platform.sea.sigma_p:g} rad/s, translation {list(platform.sea.translation_amplitude_m)} m, "
        f"rotation {list(platform.sea.rotation_amplitude_rad)} rad",
        f"- uncertainty: payload 0-{d.payload_max:g} kg, damping {list(d.damping_range)} N s/m, leg masses x{list(d.leg_mass_factor)}, "
        f"{d.delay_steps} sample(s) of delay, actuator lag {d.actuator_time_constant:g} s",
        "",
        "## Feasibility (the sea's period, top held at home)",
        "",
        f"- stroke used: {100 * f.stroke_used:.1f} % (at most {100 * STROKE_USE_MAX:.0f} %) — `plots/stroke.png`",
        f"- force needed: {f.force_needed:.4g} N with the margin x{FORCE_MARGIN} against the limit {f.force_limit:g} N "
        f"({100 * f.force_needed / f.force_limit:.1f} %) — `plots/forces.png`",
        f"- J_T's condition number cond_1 up to {float(np.max(f.cond)):.4g} (FMU limit {f.cond_max:g})",
        "",
        "## Design",
        "",
        f"- translation: robust Theorem 1 over {rep['mass_range_verified_kg'][0]:.4g}-{rep['mass_range_verified_kg'][1]:.4g} kg, "
        f"D-region alpha = {reg['alpha']:.4g} 1/s, rho = {reg['rho']:.4g} rad/s, theta = {reg['theta_deg']:.4g} deg "
        f"(from the {gains['region_source']}); H-inf bound mu = {gains['mu']:.4g}; max |K| = {np.abs(np.asarray(gains['K'])).max():.4g}",
        f"- rotation (`mechanism`): k1 = {[round(x, 6) for x in rot['k1']]} N m, k2 = {[round(x, 6) for x in rot['k2']]} N m s, "
        f"resonators at {rot['ratios']} x sigma_p; natural frequency {gains['rotation_design']['natural_frequency']:.4g} rad/s",
        f"- the legs' damping, weight and inertia fed forward (on in the FMU), nominal legs' estimates: {gains['feed_forward_estimates']}",
        _tracking_line(rep),
        "- lowest attenuation of the deck's drag between 0.1 and 3 sigma_p, nominal case (x, y, z, roll, pitch, yaw): "
        + ", ".join(f"{a:.3g}" for a in at_sea)
        + " — `plots/sensitivity.png`",
        "",
        "## Verification: six-axis sampled loop over the uncertainty set",
        "",
        f"{loop['cases']} cases, bound exp(-alpha T) = {loop['bound']:.6f}; worst {loop['worst_radius']:.6f} "
        f"(margin {loop['margin']:+.6f}) at {loop['worst_case']}. Every case: `loop_check.csv`; `plots/margins.png`.",
        "",
        *_worst_table(rows),
        "",
        *_governed_section(rep["governed_poses"]),
        "## Files",
        "",
        "- `StewartController.fmu` (FMI 2.0; start values = this design), `StewartController3.fmu` (FMI 3.0)",
        "- `StewartController.ssp` with `mechanism.ssv`; `gains.json`; `loop_check.csv`; `stewart.urdf`, `stewart.xml`",
        f"- `main.yaml`: {tl['duration']:g} s on the multibody plant with +{d.payload_max:g} kg: "
        "`python cosim/run.py main.yaml` (from any directory)",
        "- `robustness.yaml`: the uncertainty set's corners one at a time: `python cosim/sweep.py robustness.yaml`",
        "",
    ]
    (out / "report.md").write_text("\n".join(text))
    return [*written, "report.md"]


def _governed_section(governed: dict[str, Any]) -> list[str]:
    """The loop at the workspace governor's poses (:mod:`fmu.design.governed_verification`), per priority checked."""
    lines = [
        "## Beyond the design sea: the same loop at the workspace governor's poses",
        "",
        "When the sea asks for more stroke than the legs have, the governor moves the reference (part of the top rides with "
        "the deck; `platform.controller.workspace_priority` says which part first). The loop is then linearised at its poses, "
        "the deck at rest at every sign combination of the sea's peaks times the factor, every corner of the uncertainty set "
        "(supported mass: the top, the payload and the legs' share). Within the bound, every mode decays as fast as the "
        "translation's D-region asks; above 1, that corner is unstable at that pose (held there).",
        "",
        f"Verdict: {governed['summary']}.",
        "",
    ]
    verdict: dict[str, Any] | None = governed
    while verdict is not None and verdict["rows"]:
        lines += [
            f"`{verdict['priority']}` first (bound {verdict['bound']:.6f}):",
            "",
            "| sea | timing | worst spectral radius | case | verdict |",
            "|---|---|---|---|---|",
        ]
        for r in verdict["rows"]:
            lines.append(f"| x{r['factor']:g} | {r['timing']} | {r['worst_radius']:.6f} | {r['worst_case']} | {r['verdict']} |")
        lines.append("")
        verdict = verdict["other_priority"]
    return lines


def _tracking_line(rep: dict[str, Any]) -> str:
    """The deck-frequency estimator's settings and, with tracking on, the loop frozen over its range."""
    f = rep["frequency_tracking"]
    if not f["track"]:
        return "- deck-frequency tracking off (sea.frequency_range is the point sigma_p): the resonators stay at sigma_p"
    frozen = ", ".join(f"{p['ratio']:.3g}: {p['worst_radius']:.6f}" for p in rep["frozen_frequencies"])
    return (
        f"- deck-frequency tracking on over {f['min_ratio']:.4g}-{f['max_ratio']:.4g} x sigma_p (sea.frequency_range), "
        f"gain {f['gain']:.4g} 1/s, rate bound {f['max_rate']:.4g} 1/s, floor {f['min_amplitude']:.4g} m/s; "
        f"the six-axis loop frozen at each ratio, worst spectral radius (must be < 1): {frozen}"
    )
