"""The diagonal blocks of the mass matrix by which the compiled stepper solves a tree's reduced system
(``model/cpp/stepper_blocks.hpp``), read from the library for a check of their layout (``tests/test_mass_blocks.py``)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from model.compiled_stepper import CompiledStepperError, load_library

__all__ = ["mass_blocks"]


def mass_blocks(
    parents: Sequence[int], idx_v: Sequence[int], nv: Sequence[int], closures: Sequence[tuple[int, int]]
) -> list[tuple[int, int, tuple[int, ...]]]:
    """The diagonal blocks of the mass matrix that the compiled stepper solves a tree's reduced system by
    (``model/cpp/stepper_blocks.hpp``), per block (first velocity, velocities, the closures' rows of J that touch it): one
    per subtree of the universe when each subtree's velocities are contiguous, else one of them all. The tree as
    Pinocchio's ``model.parents``, ``model.idx_vs``, ``model.nvs`` (joint 0 the universe); ``closures``: each closure's two
    joints (its three rows follow the closures' order)."""
    lib = load_library()
    tree = [np.asarray(x, dtype=np.int64) for x in (parents, idx_v, nv)]
    joints = np.asarray(closures, dtype=np.int64).reshape(-1)
    out = np.zeros(max(len(tree[0]), 1) * (3 + 3 * len(closures)), dtype=np.int64)  # at most a block a joint
    n = lib.stepper_mass_blocks(len(tree[0]), *(a.ctypes.data for a in tree), len(closures), joints.ctypes.data, out.ctypes.data, out.size)
    if n < 0:
        raise CompiledStepperError(f"stepper_mass_blocks: {out.size} numbers are too few for the blocks of {len(tree[0])} joints")
    blocks, at = [], 0
    while at < n:
        start, size, rows = (int(x) for x in out[at : at + 3])
        blocks.append((start, size, tuple(int(r) for r in out[at + 3 : at + 3 + rows])))
        at += 3 + rows
    return blocks
