"""Can this platform hold its top still in its sea at all? Checked before any synthesis.

Over one whole period of the design sea (eq. 25 with the platform file's amplitudes, the deck moving, the top held at
home), from the inverse kinematics alone (:mod:`model.kinematics`):

* **stroke**: every leg's excursion ``|l_i(t) - l0_i|`` must stay within :data:`STROKE_USE_MAX` of ``legs.stroke``
  (the rest is left for the controller's transients: the payload's sag, the settling);
* **forces**: holding the top and ``payload_max`` (at its offset) and the legs' own weight at the heaviest leg-mass
  factor, statically ``f = J_T^-T ([0; 0; m g; c x m_p g] - W_legs)`` (eq. 10, :func:`fmu.leg_gravity.legs_gravity_wrench`),
  plus the actuators' damping at the sea's leg rates ``c_max |l_i'|``, times :data:`FORCE_MARGIN` (headroom for
  the controller's dynamic forces), must stay within ``legs.force_limit``;
* **J_T**: its dimensionless 1-norm condition number (the one the FMU computes at every sample) must stay within
  ``controller.jacobian_cond_max``, where the FMU would refuse the pose.

Each failure is a line naming the field and the numbers (:class:`InfeasiblePlatformError`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fmu.design.platform import Platform, PlatformError
from fmu.leg_gravity import leg_com_distances, legs_gravity_wrench
from model import kinematics as kin
from model.base_motion import PaperWaves
from model.parameters import StewartParameters
from model.scale import jacobian_condition

__all__ = ["FORCE_MARGIN", "STROKE_USE_MAX", "Feasibility", "InfeasiblePlatformError", "check_feasibility", "sea_motion"]

FORCE_MARGIN = 1.25
"""the holding and damping forces times this must fit ``legs.force_limit``."""
STROKE_USE_MAX = 0.9
"""largest fraction of ``legs.stroke`` the sea's leg excursions may use."""
SAMPLES_PER_PERIOD = 2000
_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


class InfeasiblePlatformError(PlatformError):
    """The platform cannot hold its top in its sea; the message has one line per failed requirement."""


@dataclass
class Feasibility:
    """Figures over the sea's period: ``times`` [s], per leg ``excursion`` [m] and ``force`` [N] (holding + damping)."""

    times: np.ndarray
    excursion: np.ndarray  # (n, 6) l_i - l0_i
    holding: np.ndarray  # (n, 6) static holding forces
    force: np.ndarray  # (n, 6) |holding| + damping at the leg rates
    cond: np.ndarray  # (n,) cond_1(J_T)
    stroke: float
    force_limit: float
    cond_max: float
    problems: list[str] = field(default_factory=list)

    @property
    def stroke_used(self) -> float:
        """Largest excursion as a fraction of the stroke."""
        return float(np.max(np.abs(self.excursion)) / self.stroke)

    @property
    def force_needed(self) -> float:
        """[N] largest force the sea needs, with the margin."""
        return float(FORCE_MARGIN * np.max(self.force))


def sea_motion(platform: Platform) -> PaperWaves:
    """The design sea as eq. (25)'s base motion (the paper's frequency ratios, no ramp)."""
    sea = platform.sea
    return PaperWaves(sigma_p=sea.sigma_p, translation_amplitude=sea.translation_amplitude_m, rotation_amplitude=sea.rotation_amplitude_rad)


def sea_period(motion: PaperWaves) -> float:
    """[s] one whole period of every component (the ratios 1, 0.5, 0.2 of sigma_p: ten fundamental periods)."""
    from fractions import Fraction
    from math import lcm

    ratios = [Fraction(r).limit_denominator(100) for r in (*motion.translation_ratio, *motion.rotation_ratio)]
    return 2 * np.pi / motion.sigma_p * lcm(*(f.denominator for f in ratios))


def _cond_1(J: np.ndarray, params: StewartParameters) -> float:
    """The FMU's figure: 1-norm condition number of the dimensionless J_T (:func:`model.scale.jacobian_condition`)."""
    return jacobian_condition(J, params, 1)


def check_feasibility(platform: Platform, params: StewartParameters | None = None) -> Feasibility:
    """The three requirements over the sea's period (module docstring); ``problems`` lists the failures."""
    params = platform.parameters() if params is None else params
    d, legs = platform.design, params.legs
    motion = sea_motion(platform)
    times = np.linspace(0.0, sea_period(motion), SAMPLES_PER_PERIOD, endpoint=False)
    rows = motion.sample(times)
    home = np.asarray(params.home_position, dtype=float)
    l0 = params.home_leg_lengths
    factor = d.leg_mass_factor[1]
    d_c, e_p = leg_com_distances(params)
    weight = np.zeros(6)
    weight[2] = (params.top.mass + d.payload_max) * params.gravity
    weight[3:] = np.cross(np.asarray(d.payload_offset), [0.0, 0.0, d.payload_max * params.gravity])
    lengths, holding, cond = np.empty((times.size, 6)), np.empty((times.size, 6)), np.empty(times.size)
    for k, row in enumerate(rows):
        p_B, q_B = row[:3], row[3:7]
        J = kin.top_jacobian(params, home, _IDENTITY, p_B, q_B)
        lengths[k] = kin.leg_lengths(params, home, _IDENTITY, p_B, q_B)
        w_legs = legs_gravity_wrench(params, home, _IDENTITY, p_B, q_B, factor * legs.cylinder_mass, factor * legs.piston_mass, d_c, e_p)
        cond[k] = _cond_1(J, params)
        holding[k] = np.linalg.solve(J.T, weight - w_legs) if np.isfinite(cond[k]) else np.nan  # singular: named below
    rates = np.gradient(lengths, times, axis=0)
    force = np.abs(holding) + d.damping_range[1] * np.abs(rates)
    out = Feasibility(times, lengths - l0, holding, force, cond, legs.stroke, legs.force_limit, params.controller.jacobian_cond_max)
    out.problems = _problems(out, platform)
    return out


def _problems(f: Feasibility, platform: Platform) -> list[str]:
    problems = []
    src = platform.source
    k, leg = (int(i) for i in np.unravel_index(int(np.argmax(f.force)), f.force.shape))
    if f.force_needed > f.force_limit:
        problems.append(
            f"{src}: platform.legs.force_limit = {f.force_limit:.6g} N: holding the top and design.payload_max "
            f"({platform.mechanism.top.mass:.6g} + {platform.design.payload_max:.6g} kg) in the sea needs {f.force_needed:.6g} N "
            f"(leg {leg + 1} at t = {f.times[k]:.2f} s: {np.abs(f.holding[k, leg]):.6g} N holding + "
            f"{f.force[k, leg] - np.abs(f.holding[k, leg]):.6g} N damping, times the margin {FORCE_MARGIN})"
        )
    if f.stroke_used > STROKE_USE_MAX:
        k, leg = (int(i) for i in np.unravel_index(int(np.argmax(np.abs(f.excursion))), f.excursion.shape))
        problems.append(
            f"{src}: platform.legs.stroke = {f.stroke:.6g} m: the sea moves leg {leg + 1} by {f.excursion[k, leg]:+.6g} m "
            f"at t = {f.times[k]:.2f} s with the top held at home, {100 * f.stroke_used:.1f} % of the stroke "
            f"(at most {100 * STROKE_USE_MAX:.0f} %: the rest is the controller's)"
        )
    worst = float(np.max(f.cond))
    if not np.isfinite(worst) or worst > f.cond_max:
        k = int(np.nanargmax(np.where(np.isfinite(f.cond), f.cond, np.inf)))
        problems.append(
            f"{src}: sea: J_T's condition number cond_1 = {worst:.4g} at t = {f.times[k]:.2f} s exceeds "
            f"controller.jacobian_cond_max = {f.cond_max:.4g}: the FMU would refuse that pose (check platform.top, "
            "platform.base, home_position and the sea's amplitudes)"
        )
    return problems
