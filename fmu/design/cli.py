"""``python -m fmu.synthesize [--robust | --nominal] [--full] [--rotation-table]``: design K, verify it, write fmu/design/gains.json.

Both the nominal design (at the top's mass) and the robust one (polytopic, at the vertices of
``fmu.design.effective_inertia.mass_range``) are solved per axis and compared; the selected one
(robust by default) is verified (fmu.design.verification) and written in the format of
:mod:`fmu.design.gains`: ``K`` (3 x 21), ``mu``, ``region``, ``masses``, ``solver`` and the report.
``--full`` also solves the paper's 21-state LMI (much slower than the per-axis form) and reports its agreement.
Then every named controller configuration's rotation gains are designed (or, for ``paper``,
taken as fixed) and the whole six-axis sampled loop is checked over the uncertainty set
(:mod:`fmu.design.configurations`, :mod:`fmu.design.loop_check`); the file is written only if
every designed configuration is within the bound, with every case and its margin in
``loop_check.csv`` beside it. ``--rotation-only`` keeps the file's translation gain and redoes
only that. ``--rotation-table`` prints the eq. (22) figures of candidate (k1, k2) pairs around
the paper configuration's (the table in fmu/DESIGN_NOTES.md) and writes nothing.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from fmu.design.configurations import design_configurations, print_configurations, print_mechanism_table, write_loop_cases
from fmu.design.effective_inertia import inertia_range, legs_effective_inertia, mass_range
from fmu.design.gains import GAINS_FILE, GainsError, json_default, load_gains_file, rotation_gains_to_json
from fmu.design.rotation_verification import ROTATION_DAMPING_RATIO, ROTATION_RADIUS_MAX, RotationCheck, rotation_check, rotation_table
from fmu.design.synthesis import DRegion, SynthesisInfeasibleError, SynthesisResult, synthesize
from fmu.design.verification import TranslationCheck, closed_loop, largest_stable, translation_check
from model.parameters import StewartParameters

__all__ = ["ROTATION_CANDIDATES", "design_report", "main", "print_rotation_table"]


def _largest_mass_in_region(K: np.ndarray, params: StewartParameters, region: DRegion, start: float) -> float:
    """Largest mass up to which every closed-loop eigenvalue stays in the D-region (bisection)."""

    def worst(m: float) -> float:
        inside = region.contains(np.linalg.eigvals(closed_loop(K, m, params.sigma_r)[0]), tol=1e-6)
        return 0.0 if inside.all() else 2.0  # "radius" < 1 means inside

    return largest_stable(worst, start, 100 * start)


def _summary(name: str, res: SynthesisResult, check: TranslationCheck, params: StewartParameters) -> dict:
    d_hold = _largest_mass_in_region(res.K, params, res.region, max(res.masses))
    return {
        "design": name,
        "form": res.form,
        "masses": list(res.masses),
        "mu": res.mu,
        "solve_time_s": res.solve_time,
        "status": res.status,
        "K_max_abs": float(np.abs(res.K).max()),
        "K_norm2": float(np.linalg.norm(res.K, 2)),
        "eig_real_min": check.eig_real_min,
        "eig_real_max": check.eig_real_max,
        "eig_radius_max": check.eig_radius_max,
        "hinf_at_m_sweep": check.hinf_sweep,
        "hinf_at_m_hamiltonian": check.hinf_hamiltonian,
        "sampled_radius_max": check.sampled_radius_max,
        "sampled_radius_max_with_leg_damping": check.sampled_radius_max_damped,
        "slowest_sampled_decay_per_s": check.slowest_decay,
        "D_region_held_up_to_kg": d_hold,
        "sampled_stable_up_to_kg": check.largest_stable_mass,
        "sampled_stable_up_to_kg_with_leg_damping": check.largest_stable_mass_damped,
        "problems": check.problems,
    }


def _print_design(s: dict, m_range: tuple[float, float]) -> None:
    pad = " " * 11
    masses = ", ".join(f"{m:.3f}" for m in s["masses"])
    solve = f"solve {s['solve_time_s'] * 1e3:.0f} ms ({s['status']})"
    print(f"  {s['design']:>8} ({s['form']}, masses {masses} kg): mu = {s['mu']:.4f}, {solve}")
    print(
        f"{pad}|K|max = {s['K_max_abs']:.1f}, ||K||2 = {s['K_norm2']:.1f}; "
        f"eigenvalues Re in [{s['eig_real_min']:.3f}, {s['eig_real_max']:.3f}], |s| <= {s['eig_radius_max']:.2f}"
    )
    print(f"{pad}H-inf F_ext -> z1 at the top's mass: {s['hinf_at_m_sweep']:.4f} (sweep) / {s['hinf_at_m_hamiltonian']:.4f} (Hamiltonian)")
    print(
        f"{pad}sampled (T, ZOH) over {m_range[0]:.2f}-{m_range[1]:.2f} kg: spectral radius <= {s['sampled_radius_max']:.5f} "
        f"({s['sampled_radius_max_with_leg_damping']:.5f} with leg damping), slowest decay {s['slowest_sampled_decay_per_s']:.3f} 1/s"
    )
    print(
        f"{pad}holds: D-region up to {s['D_region_held_up_to_kg']:.2f} kg, sampled stability up to "
        f"{s['sampled_stable_up_to_kg']:.2f} kg ({s['sampled_stable_up_to_kg_with_leg_damping']:.2f} kg with leg damping)"
    )
    for p in s["problems"]:
        print(f"{pad}PROBLEM: {p}")


def _print_rotation(r: dict) -> None:
    kap = ", ".join(f"{x:.2f}" for x in r["held_load_stiffness"])
    print(
        f"Rotation k1 = {r['k1']:g} N m, k2 = {r['k2']:g} N m s (static stiffness {r['static_stiffness']:g} N m/rad), "
        f"held load kappa x, y, z = {kap} N m/rad at {r['masses'][1]:.2f} kg:"
    )
    print(
        f"  rigid plant (bare top, no damping, {r['masses'][0]:.2f}-{r['masses'][1]:.2f} kg): spectral radius <= {r['radius_rigid']:.4f} "
        f"(required {ROTATION_RADIUS_MAX}; {r['radius_rigid_no_load']:.4f} without the held load), "
        f"gain margin x{r['gain_margin_rigid']:.3f}"
    )
    print(
        f"  I = {r['inertias'][0]:.3e}-{r['inertias'][1]:.3e} kg m^2 with leg damping: spectral radius <= {r['radius_max_damped']:.5f}, "
        f"damping ratio at the heavy end {r['damping_ratio_heavy']:.3f} (required {ROTATION_DAMPING_RATIO}), "
        f"slowest decay {r['slowest_decay']:.3f} 1/s"
    )
    print(
        f"  without leg damping: spectral radius <= {r['radius_max']:.5f}, "
        f"damping ratio at the heavy end {r['damping_ratio_heavy_undamped']:.3f}"
    )
    att = ", ".join(f"{a:.1f}" for a in r["attenuation_at_sigma_p"])
    inertia = ", ".join(f"{x:.3e}" for x in r["mechanism_inertia"])
    coupling = ", ".join(f"{x:.4f}" for x in r["base_coupling"])
    print(f"  base drag at sigma_p (I_eff = {inertia} kg m^2, c_TB = {coupling} N m s): attenuation x, y, z = {att}")
    for p in r["problems"]:
        print(f"  PROBLEM: {p}")


# [(k1 N m, k2 N m s)]: B2's pair, the previous 0.5 / 0.02, the chosen one and its neighbours
ROTATION_CANDIDATES = [
    (0.5, 0.02),
    (1.6, 0.022),
    (0.3, 0.033),
    (0.5, 0.033),
    (0.8, 0.033),
    (0.9, 0.033),
    (1.0, 0.033),
    (1.0, 0.034),
    (1.2, 0.034),
    (1.4, 0.034),
    (0.8, 0.031),
    (0.8, 0.034),
]


def print_rotation_table(params: StewartParameters, candidates: list[tuple[float, float]] = ROTATION_CANDIDATES) -> None:
    """One line of :func:`fmu.design.rotation_verification.rotation_check` figures per candidate (k1 [N m], k2 [N m s])."""
    print(
        f"Rotation candidates (required: rigid plant's spectral radius <= {ROTATION_RADIUS_MAX} with the held load, "
        f"damping ratio >= {ROTATION_DAMPING_RATIO} at the heavy end with leg damping):"
    )
    print("    k1      k2   rho rigid (no load)  margin  rho range damped  zeta heavy (damped / undamped)  attenuation x/y, z  ok")
    for r in rotation_table(params, candidates):
        ok = "yes" if not r.problems else "no"
        print(
            f"  {r.k1:4.2f}  {r.k2:.4f}   {r.radius_rigid:.4f} ({r.radius_rigid_no_load:.4f})   {r.gain_margin_rigid:5.3f}   "
            f"{r.radius_max_damped:.4f}            {r.damping_ratio_heavy:.3f} / {r.damping_ratio_heavy_undamped:6.3f}"
            f"                {r.attenuation_at_sigma_p[1]:5.1f}, {r.attenuation_at_sigma_p[2]:5.1f}   {ok}"
        )


def design_report(params: StewartParameters, robust: bool = True, full: bool = False) -> tuple[SynthesisResult, dict]:
    """Solve nominal and robust designs, verify, and return (the selected result, the report dict)."""
    m_range = mass_range(params)
    region = DRegion.from_params(params)
    designs: dict[str, tuple[SynthesisResult, TranslationCheck]] = {}
    for name, masses in (("nominal", (params.top.mass,)), ("robust", m_range)):
        try:
            res = synthesize(params, masses=masses, region=region)
        except SynthesisInfeasibleError as exc:
            print(f"  {name}: {exc}")
            continue
        designs[name] = (res, translation_check(params, res.K, result=res, masses=m_range))
    chosen = "robust" if robust else "nominal"
    if chosen not in designs:
        raise SynthesisInfeasibleError(f"the {chosen} design is infeasible with the {region.describe()}")
    summaries = {name: _summary(name, r, c, params) for name, (r, c) in designs.items()}
    report: dict = {
        "selected": chosen,
        "region": region.as_dict(),
        "sigma_r": params.sigma_r,
        "T": params.controller.sample_period,
        "mass_range_verified_kg": list(m_range),
        "legs_effective_mass_kg": legs_effective_inertia(params).mass,
        "designs": summaries,
    }
    if full:
        res_f = synthesize(params, masses=designs[chosen][0].masses, region=region, form="full")
        report["full_form"] = {
            "mu": res_f.mu,
            "solve_time_s": res_f.solve_time,
            "status": res_f.status,
            "mu_relative_difference": abs(res_f.mu - designs[chosen][0].mu) / designs[chosen][0].mu,
        }
    rot: RotationCheck = rotation_check(params)
    report["rotation"] = asdict(rot) | {"inertia_range_verified_kg_m2": list(inertia_range(params))}
    return designs[chosen][0], report


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fmu.synthesize", description=__doc__.splitlines()[0])
    group = ap.add_mutually_exclusive_group()
    group.add_argument("--robust", dest="robust", action="store_true", default=True, help="polytopic design over the mass range (default)")
    group.add_argument("--nominal", dest="robust", action="store_false", help="design at the top's mass only")
    ap.add_argument("--full", action="store_true", help="also solve the paper's 21-state LMI and compare")
    ap.add_argument("--output", type=Path, default=GAINS_FILE, help=f"where to write the gains (default {GAINS_FILE})")
    ap.add_argument("--rotation-table", action="store_true", help="print the rotation figures of candidate (k1, k2) and exit")
    ap.add_argument("--mechanism-table", action="store_true", help="print the loop check of candidate mechanism designs and exit")
    ap.add_argument(
        "--rotation-only",
        action="store_true",
        help="keep the translation gain of --output, redesign and check only the rotation configurations",
    )
    args = ap.parse_args(argv)

    params = StewartParameters()
    if args.rotation_table:
        print_rotation_table(params)
        return 0
    try:
        if args.rotation_only:
            return _rotation_only(params, args.output)
        if args.mechanism_table:
            print_mechanism_table(params, np.asarray(load_gains_file(args.output)["K"], dtype=float))
            return 0
    except GainsError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    m_range = mass_range(params)
    print(
        f"Theorem 1 LMIs, {DRegion.from_params(params).describe()}, "
        f"sigma_r = {params.sigma_r:.4f} rad/s, T = {params.controller.sample_period} s"
    )
    try:
        res, report = design_report(params, robust=args.robust, full=args.full)
    except SynthesisInfeasibleError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    for s in report["designs"].values():
        _print_design(s, m_range)
    if "full_form" in report:
        f = report["full_form"]
        print(
            f"  full 21-state form: mu = {f['mu']:.4f} (relative difference {f['mu_relative_difference']:.1e}), "
            f"solve {f['solve_time_s']:.2f} s"
        )
    _print_rotation(report["rotation"])
    problems = report["designs"][report["selected"]]["problems"] + report["rotation"]["problems"]
    configurations = _configurations(params, res.K, args.output)
    if configurations is None:
        return 1
    data = {
        "K": res.K.tolist(),
        "mu": res.mu,
        "region": res.region.as_dict(),
        "masses": list(res.masses),
        "form": res.form,
        "solver": res.solver,
        "configurations": configurations,
        "report": report,
    }
    args.output.write_text(json.dumps(data, indent=1, default=json_default) + "\n")
    print(f"wrote {args.output} ({report['selected']} design) in {time.perf_counter() - t0:.1f} s")
    return 1 if problems else 0


def _configurations(params: StewartParameters, K: np.ndarray, output: Path) -> dict | None:
    """Design and check every configuration; their gains for gains.json, or None (nothing written) if a designed one fails."""
    a = time.perf_counter()
    designs = design_configurations(params, K)
    print_configurations(designs)
    cases = output.with_name("loop_check.csv")
    write_loop_cases(cases, designs)
    print(f"  every case with its margin: {cases} ({time.perf_counter() - a:.1f} s)")
    rejected = [d.name for d in designs.values() if not d.ships]
    if rejected:
        print(f"error: configuration(s) {', '.join(rejected)} exceed the spectral radius bound: {output} not written", file=sys.stderr)
        return None
    return {name: rotation_gains_to_json(d.gains) for name, d in designs.items()}


def _rotation_only(params: StewartParameters, output: Path) -> int:
    """Redesign the rotation configurations on the committed translation gain and update ``output`` in place."""
    data = load_gains_file(output)
    configurations = _configurations(params, np.asarray(data["K"], dtype=float), output)
    if configurations is None:
        return 1
    data["configurations"] = configurations
    output.write_text(json.dumps(data, indent=1, default=json_default) + "\n")
    print(f"wrote the rotation configurations into {output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
