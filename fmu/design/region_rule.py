"""The D-region a platform's translation design gets when its file does not fix one (Theorem 1, eq. 20).

The rule, from the platform's sample period T, the delay it must tolerate (N samples) and its actuators' lag tau:

* disk ``rho = min(0.8 / (T max(N, 1)), 0.4 / tau)``: closed-loop poles with ``|s| (N T) <= 0.8`` keep the zero-order
  hold's and the delay's phase lag (about ``|s| T (N + 1/2)`` rad) well inside the loop's margin, and ``|s| tau <= 0.4``
  keeps the actuators' lag under 22 deg at the fastest pole; the disk bounds the stiffness through the light end of the
  mass range, i.e. the force the controller asks of the actuators;
* half-plane ``alpha = min(0.5 1/s, rho / 160)``: the slowest mode decays in ~2 s, well inside the payload's ramp and the
  sea's period, and the bound the six-axis loop check applies, ``exp(-alpha T)``, follows it;
* sector ``theta = 70 deg``: the widest damping sector the robust design kept feasible over a payload of several times
  the top's mass (fmu/DESIGN_NOTES.md, "Translation"; a 45 or 60 deg sector was infeasible there).

For the paper platform (T = 10 ms, one sample of delay, a 5 ms lag) the rule gives the shipped region, alpha 0.5 1/s,
rho 80 rad/s, theta 70 deg; the mass enters through the robust design's vertices, not through the region.
"""

from __future__ import annotations

import math

from fmu.design.synthesis import DRegion

__all__ = ["ALPHA_MAX", "SECTOR", "d_region_rule"]

ALPHA_MAX = 0.5
"""[1/s] the half-plane's largest alpha."""
SECTOR = math.radians(70.0)
"""[rad] the sector's half-angle."""


def d_region_rule(sample_period: float, delay_steps: int = 1, actuator_time_constant: float = 0.0) -> DRegion:
    """The rule's region (module docstring) for T [s], N samples of delay and an actuator lag tau [s] (0 = none)."""
    if not (math.isfinite(sample_period) and sample_period > 0):
        raise ValueError(f"sample_period must be positive and finite, got {sample_period!r} s")
    rho = 0.8 / (sample_period * max(delay_steps, 1))
    if actuator_time_constant > 0:
        rho = min(rho, 0.4 / actuator_time_constant)
    return DRegion(alpha=min(ALPHA_MAX, rho / 160.0), rho=rho, theta=SECTOR)
