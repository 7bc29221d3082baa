"""The compiled stepper solves the reduced system block by block (model/cpp/stepper_blocks.hpp): the mass matrix of the
fixed model, every branch hung off the base, has no entry between two branches. Checked here on Pinocchio's own crba at
random configurations, with free and with locked legs, and on the layout of the blocks the stepper takes."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from model.base_motion import StillBase
from model.mass_blocks import mass_blocks
from model.mechanism import Mechanism
from model.multibody import MultibodyPlant
from model.parameters import StewartParameters


def _blocks(mech: Mechanism) -> list[tuple[int, int, tuple[int, ...]]]:
    model = mech.fixed
    closures = [(int(c.joint1_id), int(c.joint2_id)) for c in mech.constraints]
    return mass_blocks(list(model.parents), list(model.idx_vs), list(model.nvs), closures)


@pytest.mark.parametrize("locked", [False, True])
def test_the_mass_matrix_has_no_entry_between_branches(locked: bool) -> None:
    """Six leg blocks (3 velocities free, 2 locked) and the top's free-flyer (6), each leg's block with its closure's three
    rows of J, the top's with all of them; crba's M at random configurations is zero outside those blocks (and J too)."""
    params = StewartParameters()
    plant = MultibodyPlant(params, StillBase(), backend="python")
    if locked:
        plant.lock_legs(params.home_leg_lengths)
    mech = plant.mechanism
    blocks = _blocks(mech)
    leg = 2 if locked else 3
    assert [(start, size) for start, size, _ in blocks] == [(leg * i, leg) for i in range(6)] + [(6 * leg, 6)]
    assert [rows for _, _, rows in blocks] == [tuple(range(3 * i, 3 * i + 3)) for i in range(6)] + [tuple(range(18))]
    inside = np.zeros((mech.fixed.nv, mech.fixed.nv), dtype=bool)
    for start, size, _ in blocks:
        inside[start : start + size, start : start + size] = True
    rng = np.random.default_rng(7)
    for _ in range(5):
        v = rng.normal(scale=0.3, size=mech.fixed.nv)
        q = pin.integrate(mech.fixed, pin.neutral(mech.fixed), v)
        M = pin.crba(mech.fixed, mech.data, q)
        assert np.abs(M[inside]).max() > 0.1  # the branches' own inertia
        assert np.all(M[~inside] == 0.0)
        pin.computeJointJacobians(mech.fixed, mech.data, q)
        for k, c in enumerate(mech.constraints):  # a closure's rows touch its leg's block and the top's only
            J1 = pin.getFrameJacobian(mech.fixed, mech.data, c.joint1_id, c.joint1_placement, pin.LOCAL_WORLD_ALIGNED)
            J2 = pin.getFrameJacobian(mech.fixed, mech.data, c.joint2_id, c.joint2_placement, pin.LOCAL_WORLD_ALIGNED)
            touched = np.flatnonzero(np.abs(J1[:3] - J2[:3]).max(axis=0))
            allowed = [i for start, size, rows in blocks if 3 * k in rows for i in range(start, start + size)]
            assert set(touched) <= set(allowed)


def test_a_tree_whose_branch_velocities_interleave_is_one_block() -> None:
    """Branch 1 (joints 1 and 3) holds velocities 0 and 2, branch 2 (joint 2) velocity 1: not contiguous, so the whole of M
    is one block (the dense solve) with every closure's rows; contiguous branches are one block each."""
    closures = [(3, 2)]
    assert mass_blocks([0, 0, 0, 1], [0, 0, 1, 2], [0, 1, 1, 1], closures) == [(0, 3, (0, 1, 2))]
    assert mass_blocks([0, 0, 1, 0], [0, 0, 1, 2], [0, 1, 1, 1], [(2, 0)]) == [(0, 2, (0, 1, 2)), (2, 1, ())]
