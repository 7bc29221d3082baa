"""The rotation gains of each named controller configuration, and their check over the uncertainty set.

``paper`` keeps eq. (22)'s fixed gains (the paper's bare-top design, :class:`model.parameters.PaperRotation`);
``mechanism`` is designed by :func:`fmu.design.rotation.design_rotation`. Both are checked on the six-axis
sampled loop (:func:`fmu.design.loop_check.check_loop`) with the shipped translation gain; a configuration
whose rotation is *designed* ships only if every case is within the bound. The paper's is the reference
and is reported whatever its margin (it is known to fail on the mechanism without actuator damping).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fmu.design.loop_check import LoopCheck, check_loop, radius_bound
from fmu.design.rotation import RotationGains, design_rotation
from fmu.design.rotation_schedule import design_schedule
from model.parameters import PaperRotation, RotationDesign, StewartParameters

__all__ = [
    "MECHANISM_CANDIDATES",
    "ConfigurationDesign",
    "configuration_gains",
    "design_configurations",
    "print_configurations",
    "print_mechanism_table",
    "write_loop_cases",
]


@dataclass
class ConfigurationDesign:
    """One configuration's rotation gains and the check of the whole loop with them."""

    name: str
    gains: RotationGains
    check: LoopCheck
    designed: bool  # False: fixed gains (paper), reported but not gated

    @property
    def ships(self) -> bool:
        return self.check.passed or not self.designed


def configuration_gains(params: StewartParameters, name: str) -> RotationGains:
    """The rotation gains of configuration ``name``: fixed (eq. 22) or designed on the mechanism."""
    rotation = params.controller.configurations[name].rotation
    if isinstance(rotation, PaperRotation):
        return RotationGains(np.full(3, rotation.k1), np.full(3, rotation.k2), np.zeros((3, 0)), ())
    return design_schedule(params, rotation, design_rotation(params, rotation))


def design_configurations(params: StewartParameters, K: np.ndarray) -> dict[str, ConfigurationDesign]:
    """Gains and loop check of every configuration in ``params.controller.configurations``."""
    out = {}
    for name, config in params.controller.configurations.items():
        gains = configuration_gains(params, name)
        check = check_loop(params, K, gains, lead=config.jacobian_lead)
        out[name] = ConfigurationDesign(name, gains, check, not isinstance(config.rotation, PaperRotation))
    return out


def print_configurations(designs: dict[str, ConfigurationDesign]) -> None:
    """The report: gains, then the worst spectral radius per timing and base pose, its case and the margin to the bound."""
    for d in designs.values():
        g, chk = d.gains, d.check
        over = int(np.sum(chk.radii > chk.bound))
        if d.designed:
            verdict = "ships" if chk.passed else f"REJECTED ({over} cases over the bound)"
        else:
            verdict = f"fixed gains, reported, not gated ({over} cases over the bound)"
        print(f"Configuration {d.name}: {verdict}; {len(chk.cases)} cases, spectral radius bound {chk.bound:.5f}")
        print(f"  k1 = {_vec(g.k1)} N m, k2 = {_vec(g.k2)} N m s, resonators at {list(g.ratios) or 'none'} x sigma_r")
        for timing in ("fmu", "delay", "lag"):
            for pose in ("home", "eq25+", "eq25-"):
                rows = [(c, r) for c, r in zip(chk.cases, chk.radii, strict=True) if c.timing == timing and c.pose == pose]
                case, radius = max(rows, key=lambda cr: cr[1])
                flag = "" if radius <= chk.bound else "  <- over the bound"
                print(f"  {timing:5s} {pose:5s}: worst {radius:.5f} (margin {chk.bound - radius:+.5f}) at {case.describe()}{flag}")
        print(f"  rigid plant of eq. (3) (bare top, massless undamped legs): spectral radius {chk.rigid_radius:.4f}")


def _vec(x: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:.4g}" for v in x) + "]"


def write_loop_cases(path: Path, designs: dict[str, ConfigurationDesign]) -> None:
    """Every case of every configuration with its spectral radius and margin (CSV)."""
    with Path(path).open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["configuration", "timing", "base_pose", "mass_kg", "damping_N_s_per_m", "leg_mass_factor", "spectral_radius", "margin"])
        for d in designs.values():
            for c, r in zip(d.check.cases, d.check.radii, strict=True):
                w.writerow(
                    [
                        d.name,
                        c.timing,
                        c.pose,
                        f"{c.mass:.6g}",
                        f"{c.damping:g}",
                        f"{c.leg_scale:g}",
                        f"{r:.6f}",
                        f"{d.check.bound - r:.6f}",
                    ]
                )


MECHANISM_CANDIDATES: list[tuple[float, float, float]] = [
    (40.0, 0.7, 2.5),
    (30.0, 0.9, 1.0),
    (25.0, 0.9, 1.0),
    (25.0, 0.9, 0.7),
    (20.0, 0.95, 1.0),
    (20.0, 0.9, 1.0),
    (20.0, 0.8, 1.0),
    (16.0, 0.95, 1.0),
]
"""(natural frequency [rad/s], damping ratio, resonator decay [1/s]) around the shipped mechanism design."""


def print_mechanism_table(
    params: StewartParameters, K: np.ndarray, candidates: list[tuple[float, float, float]] = MECHANISM_CANDIDATES
) -> None:
    """Worst spectral radius per timing over the whole uncertainty set for each candidate design (the notes' table)."""
    spec = params.controller.configurations["mechanism"].rotation
    if not isinstance(spec, RotationDesign):
        raise ValueError(f"the mechanism configuration's rotation must be a design on the mechanism, got {spec!r}")
    bound = radius_bound(params)
    print(f"mechanism designs, resonators at {list(spec.ratios)} x sigma_r; worst spectral radius over the grid (bound {bound:.5f})")
    print("    wn   zeta  decay    k1 x/y, z     fmu      delay    lag      worst case")
    for wn, zeta, decay in candidates:
        design = RotationDesign(natural_frequency=wn, damping_ratio=zeta, resonator_decay=decay, ratios=spec.ratios)
        gains = design_rotation(params, design)
        chk = check_loop(params, K, gains)
        worst = chk.worst_by("timing")
        case = chk.worst[0]
        cols = "  ".join(f"{worst[t][1]:.5f}" for t in ("fmu", "delay", "lag"))
        print(f"  {wn:5.1f}  {zeta:4.2f}  {decay:4.2f}  {gains.k1[0]:5.2f}, {gains.k1[2]:5.2f}  {cols}  {case.describe()}")
