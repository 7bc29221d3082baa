"""``python -m fmu.design.governed_study``: the figures of the six-axis loop at the workspace governor's poses
(fmu/DESIGN_NOTES.md, "Workspace management"; :mod:`fmu.design.governed_check`).

Without arguments: the paper platform's worst case per sea factor and timing, the largest supported mass each timing
keeps stable, and for the unstable ones the ablation of :func:`~fmu.design.governed_check.stiffness_ablation`. With
platform files: each designed as ``stewart-design`` does and checked over its own set. ``--redesign``: the heavy
undamped corners for other rotation designs. ``--leads L...``: the check at other leads of step 6's hold pose
(fmu/hold_pose.py). ``--priority rotation``: the default study and ``--leads`` with the attitude riding first.
``--trajectory RUN/timeseries.csv``: the heavy corners' growth along a run's governed trajectory
(:func:`~fmu.design.governed_check.trajectory_growth`). ``--replay RUN/timeseries.csv``: the attitude an admissible set
defined by the loop check would make the governor ride over a recorded run's deck, and the rotation attenuation it would
leave.
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
from pathlib import Path

import numpy as np

from fmu.design.effective_inertia import mass_range
from fmu.design.gains import rotation_gains, translation_gain
from fmu.design.governed_check import (
    FACTORS,
    governed_check,
    governed_poses,
    governed_radius,
    largest_stable_mass,
    least_riding,
    stiffness_ablation,
)
from fmu.design.governed_verification import with_priority
from fmu.design.loop_check import check_loop
from fmu.design.rotation import RotationGains
from fmu.workspace import deck, rotation_vector
from model import kinematics as kin
from model.parameters import StewartParameters

__all__ = ["main"]


def _read_run(path: Path) -> tuple[list[str], np.ndarray]:
    """A run's timeseries.csv: its header and its rows as numbers."""
    import csv

    with path.open() as f:
        rows = csv.reader(f)
        head = next(rows)
        return head, np.array([[float(x) for x in row] for row in rows])


def _replay(params: StewartParameters, K: np.ndarray, rot: RotationGains, path: Path, every: int) -> None:
    """:func:`least_riding` at every ``every``-th governed sample of a run's timeseries.csv (the deck from its base pose, the
    twist by central differences), and the rotation attenuation that riding would leave over the last 50 s at best."""
    head, data = _read_run(path)

    def cols(*names: str) -> np.ndarray:
        return data[:, [head.index(n) for n in names]]

    t, dt = data[:, 0], data[1, 0] - data[0, 0]
    p_B, q_B = cols("base_x_m", "base_y_m", "base_z_m"), cols("base_q_eta", "base_q_eps1", "base_q_eps2", "base_q_eps3")
    governed = (cols("ride_translation")[:, 0] > 0) | (cols("ride_rotation")[:, 0] > 0)
    hi = mass_range(params)[1]
    failing = [(hi, 0.0, 0.5, "delay"), (hi, 0.0, 1.5, "delay"), (hi, 0.0, 0.5, "fmu")]
    r = np.asarray(params.home_position, dtype=float)
    at, need = [], []
    for k in range(1, len(t) - 1, every):
        if governed[k]:
            dq = kin.quat_multiply(q_B[k] * np.array([1.0, -1.0, -1.0, -1.0]), q_B[k + 1])
            d = deck(p_B[k], q_B[k], (p_B[k + 1] - p_B[k - 1]) / (2 * dt), 2.0 * dq[1:] / dt, r)
            at.append(t[k])
            need.append(least_riding(params, K, rot, d, failing))
    if not at:
        print(f"{path}: never governed")
        return
    phi = np.array([rotation_vector(q) for q in q_B])
    top = np.array([rotation_vector(q) for q in cols("top_q_eta", "top_q_eps1", "top_q_eps2", "top_q_eps3")])
    s_r = np.where(governed, np.interp(t, at, need), 0.0)
    win = t >= t[-1] - 50.0

    def rms(x: np.ndarray) -> float:
        return float(np.sqrt(np.mean(np.sum(x[win] ** 2, axis=1))))

    ride = rms(s_r[:, None] * phi)
    print(
        f"{path}: {len(at)} governed samples; least s_r up to {max(need):.2f} (mean {np.mean(need):.3f}); last 50 s: deck "
        f"{rms(phi):.4g} rad, top {rms(top):.4g} rad ({rms(phi) / rms(top):.0f}x), the riding adds {ride:.4g} rad: at best "
        f"{rms(phi) / math.hypot(rms(top), ride):.1f}x"
    )


def main(argv: list[str] | None = None) -> int:
    """Print the governed-pose check of the shipped controller on the paper platform (figures of fmu/DESIGN_NOTES.md)."""

    parser = argparse.ArgumentParser(prog="python -m fmu.design.governed_study", description=main.__doc__)
    parser.add_argument("platforms", nargs="*", type=Path, help="platform files: designed as stewart-design does, then checked")
    parser.add_argument("--random", type=int, default=0, help="random decks within the peaks, besides the sign combinations")
    parser.add_argument(
        "--redesign", action="store_true", help="instead: the worst heavy undamped case per factor and timing for other rotation designs"
    )
    parser.add_argument("--replay", type=Path, nargs="+", help="instead: least_riding over these runs' timeseries.csv")
    parser.add_argument(
        "--trajectory", type=Path, nargs="+", help="instead: the heavy corners' growth along these runs' governed trajectories"
    )
    parser.add_argument("--window", type=float, nargs=2, default=(120.0, 140.0), help="with --trajectory: the time window [s]")
    parser.add_argument(
        "--leads", type=float, nargs="+", help="instead: the worst case per factor and timing, and at home, for each step-6 lead [samples]"
    )
    parser.add_argument("--every", type=int, default=100, help="with --replay: every n-th governed sample (default 100)")
    parser.add_argument(
        "--priority",
        choices=("translation", "rotation"),
        default="translation",
        help="the paper platform's governor priority for the default study and --leads (default translation, as shipped)",
    )
    args = parser.parse_args(argv)
    if args.trajectory:
        for path in args.trajectory:
            _trajectory(StewartParameters(), path, args.window)
        return 0
    if args.replay:
        K, rot = translation_gain(StewartParameters()), rotation_gains(StewartParameters(), "mechanism")
        for path in args.replay:
            _replay(StewartParameters(), K, rot, path, args.every)
        return 0
    if args.platforms:
        return _platforms(args.platforms, args.random)
    params = with_priority(StewartParameters(), args.priority)
    K, rot = translation_gain(params), rotation_gains(params, "mechanism")
    if args.redesign:
        _redesigns(params, K)
        return 0
    if args.leads:
        _leads(params, K, rot, args.leads)
        return 0
    check = governed_check(params, K, rot, random=args.random)
    print(f"bound {check.bound:.6f}; {len(check.cases)} cases at governed poses")
    for (factor, timing), (case, r) in sorted(check.worst_by("factor", "timing").items()):
        mass = largest_stable_mass(params, K, rot, float(factor), str(timing))  # type: ignore[arg-type]
        kept = "the whole range" if mass >= mass_range(params)[1] else ("none" if math.isnan(mass) else f"up to {mass:.3g} kg")
        print(f"x{factor:g} {timing:5s}: worst {r:.5f} at {case.describe()}; stable mass {kept}")
        if r >= 1.0:
            pose = governed_poses(params, case.factor)[case.pose]
            parts = stiffness_ablation(params, K, rot, pose, case)
            print("    " + ", ".join(f"{k} {v:.5f}" for k, v in parts.items()))
    return 0


def _platforms(paths: list[Path], random: int) -> int:
    """Each platform file designed (:func:`fmu.design.platform_design.design_platform`) and checked over its own set."""
    from fmu.design.platform import PlatformError, load_platform
    from fmu.design.platform_design import design_platform

    for path in paths:
        try:
            design = design_platform(load_platform(path), progress=lambda _: None)
        except PlatformError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        check = governed_check(design.params, design.synthesis.K, design.rotation.gains, uncertainty=design.uncertainty, random=random)
        verdict = "every case within the bound" if check.passed else ("stable, not within the bound" if check.stable else "unstable")
        print(f"{path}: bound {check.bound:.6f}; {len(check.cases)} cases at governed poses: {verdict}")
        for (factor, timing), (case, r) in sorted(check.worst_by("factor", "timing").items()):
            print(f"  x{factor:g} {timing:5s}: worst {r:.5f} at {case.describe()}")
    return 0


def _redesigns(params: StewartParameters, K: np.ndarray) -> None:
    """The mechanism's rotation designed at other natural frequencies and damping ratios (fmu.design.rotation): the worst
    heaviest undamped case (legs x0.5 and x1.5) at the governed poses, per factor, with one sample of delay and in the FMU's
    timing."""
    from fmu.design.rotation import design_rotation
    from model.parameters import RotationDesign

    spec = params.controller.configurations["mechanism"].rotation
    assert isinstance(spec, RotationDesign)
    hi = mass_range(params)[1]
    poses = {f: [p for p in governed_poses(params, f) if p.governed] for f in FACTORS}
    for wn, zeta in ((12.0, 0.95), (15.0, 0.95), (20.0, 0.95), (20.0, 0.99), (25.0, 0.95), (30.0, 0.95), (30.0, 0.8)):
        rot = design_rotation(params, spec.model_copy(update={"natural_frequency": wn, "damping_ratio": zeta}))
        row = [
            max(governed_radius(params, K, rot, p, hi, 0.0, s, timing) for p in poses[f] for s in (0.5, 1.5))
            for f in FACTORS
            for timing in ("delay", "fmu")
        ]
        print(
            f"wn {wn:g} rad/s, zeta {zeta:g}: "
            + ", ".join(f"x{f:g} {t} {r:.4f}" for (f, t), r in zip(itertools.product(FACTORS, ("delay", "fmu")), row, strict=True))
        )


def _trajectory(params: StewartParameters, path: Path, window: tuple[float, float]) -> None:
    """:func:`trajectory_growth` over a recorded run's deck and governed reference in ``window`` for the heavy corners."""
    from fmu.design.governed_check import trajectory_growth

    K, rot = translation_gain(params), rotation_gains(params, "mechanism")
    head, data = _read_run(path)
    data = data[(data[:, 0] >= window[0]) & (data[:, 0] < window[1])]
    base = data[:, [head.index(n) for n in ("base_x_m", "base_y_m", "base_z_m", "base_q_eta", "base_q_eps1", "base_q_eps2", "base_q_eps3")]]
    names = ("ref_used_x_m", "ref_used_y_m", "ref_used_z_m", "ref_used_q_eta", "ref_used_q_eps1", "ref_used_q_eps2", "ref_used_q_eps3")
    top = data[:, [head.index(n) for n in names]]
    hi = mass_range(params)[1]
    print(f"{path}: {len(data)} samples from t = {window[0]:g} s")
    for case in ((hi, 0.0, 0.5, "delay"), (hi, 0.0, 1.5, "delay"), (hi, 0.0, 0.5, "fmu"), (hi, 0.0, 0.5, "lag")):
        g = trajectory_growth(params, K, rot, base, top, case)
        print(f"  mass {case[0]:.3g} kg, damping {case[1]:g} N s/m, legs x{case[2]:g}, {case[3]}: growth {g:.5f} a sample")


def _leads(params: StewartParameters, K: np.ndarray, rot: RotationGains, leads: list[float]) -> None:
    """The whole governed check and the loop check at home with the mechanism's ``jacobian_lead`` set to each of ``leads``
    (fmu/hold_pose.py): the worst radius per timing at home and per factor and timing at the governed poses."""
    for lead in leads:
        at = params.with_updates({"controller": {"configurations": {"mechanism": {"jacobian_lead": lead}}}})
        home = check_loop(at, K, rot).worst_by("timing")
        worst = governed_check(at, K, rot).worst_by("factor", "timing")
        cells = [f"home {t} {r:.5f}" for t, (_, r) in sorted(home.items())]
        cells += [f"x{f:g} {t} {r:.5f}" for (f, t), (_, r) in sorted(worst.items())]
        print(f"lead {lead:g}: " + ", ".join(cells))


if __name__ == "__main__":
    raise SystemExit(main())
