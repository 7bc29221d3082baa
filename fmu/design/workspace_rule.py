"""The workspace governor's settings for a platform (fmu/CONTROLLER.md, step 0; fmu/workspace.py; fmu/DESIGN_NOTES.md,
"Workspace management").

The usable leg ranges follow from each platform's home lengths and stroke already (:func:`fmu.workspace.start_values`);
what does not scale by itself is ``cond_limit``, the largest cond_1(J_T) the governor accepts at the reference pose it
moves to. It bounds the raw J_T = [n_i, a_T,i x n_i] (columns in metres beside dimensionless ones), whose condition at
home differs from platform to platform with the mechanism's size and proportions (a centimetre micro-hexapod's is about
three times the paper platform's, a metre gangway's a fifth). The shipped limit was checked on the paper platform (the
six-axis loop at the governed poses stays inside its bound up to it); a platform gets the same margin over its own home
condition: ``cond_limit = (shipped limit / the paper platform's home condition) x this platform's home condition``, so
the paper platform gets the shipped limit back. The loop at governed poses is checked on the paper platform only.
"""

from __future__ import annotations

import numpy as np

from model import kinematics as kin
from model.parameters import StewartParameters, WorkspaceManagement

__all__ = ["governor_cond_limit", "home_condition"]


def home_condition(params: StewartParameters) -> float:
    """cond_1 of the raw J_T (rows [n_i, a_T,i x n_i], as the governor computes it) with the top at home over a level deck."""
    level = np.array([1.0, 0.0, 0.0, 0.0])
    p = np.asarray(params.home_position, dtype=float)
    L = kin.leg_vectors(params, p, level, np.zeros(3), level)
    n = L / np.linalg.norm(L, axis=1)[:, None]
    J = np.column_stack([n, kin.cross(params.top_anchors, n)])
    return float(np.linalg.norm(J, 1) * np.linalg.norm(np.linalg.inv(J), 1))


def governor_cond_limit(params: StewartParameters) -> float:
    """The governor's cond_limit for this mechanism: the shipped limit's margin over the paper platform's home condition."""
    ratio = WorkspaceManagement().cond_limit / home_condition(StewartParameters())
    return ratio * home_condition(params)
