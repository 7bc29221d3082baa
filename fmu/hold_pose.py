"""Step 6's poses (fmu/CONTROLLER.md; the C twin fmu/c/hold_pose.c): where J_T and the legs' geometry of steps 6-7d are
evaluated, the measured top and deck poses each advanced along its measured twist by ``jacobian_lead`` samples.

The leg forces are held over the next T while both bodies move on, and the wrench they make is ``J_T^T f`` at the poses
of the moment. The weight held through ``J_T`` at the sampled pose acts, through the held load's geometric stiffness
(:mod:`fmu.design.geometric_stiffness`), on the top's drift since that pose (fmu/DESIGN_NOTES.md, "The held load's
geometric stiffness and step 6's hold pose"): evaluated a fraction of a sample ahead, the drift the forces meet is
smaller. The loop check takes the same lead on the top (:func:`fmu.design.loop_check.sampled_loop`); the deck's is the
disturbance's, outside the loop.
"""

from __future__ import annotations

import numpy as np

from model import kinematics as kin

__all__ = ["hold_pose"]


def hold_pose(lead: float, T: float, p: np.ndarray, q: np.ndarray, v: np.ndarray, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(p + tau v, q exp(tau omega / 2))``, ``tau = lead T`` [s]: a body's position [m] advanced with its world velocity
    [m/s], its unit attitude with its body rates [rad/s] (the top's or the deck's); ``(p, q)`` themselves when ``lead`` is 0."""
    tau = lead * T
    if tau == 0.0:
        return p, q
    return p + tau * v, kin.quat_turned(q, tau * omega)
