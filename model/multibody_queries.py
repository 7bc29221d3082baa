"""The physics queries of the multibody plant at its current state, on the free mechanism (mixed into
:class:`model.multibody.MultibodyPlant`): they need only its mechanism, its parameters, its base node and its state."""

from __future__ import annotations

import numpy as np

from model.base_nodes import BaseNode
from model.mechanism import Mechanism
from model.parameters import StewartParameters
from model.plant_state import assemble, holding_forces

__all__ = ["FreeMechanismQueries"]


class FreeMechanismQueries:
    """Queries on :attr:`free` at :meth:`node` and (:attr:`q`, :attr:`v`), which the plant provides."""

    free: Mechanism
    params: StewartParameters

    def node(self) -> BaseNode:
        raise NotImplementedError

    @property
    def q(self) -> np.ndarray:
        raise NotImplementedError

    @property
    def v(self) -> np.ndarray:
        raise NotImplementedError

    def world_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) of the free mechanism's full model (base free-flyer first, world frame) at the current state."""
        return self.free.world_state(self.node(), self.q, self.v)

    def top_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Top centre position [m] and scalar-first quaternion (world)."""
        return self.free.top_world(self.node(), self.q, self.v)[:2]

    def assemble(
        self, node: BaseNode, p_T: np.ndarray, q_T: np.ndarray, v_T: np.ndarray, omega_T: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) of the free mechanism with the base at ``node`` and the top at the given world pose and twist, closures
        satisfied (:func:`model.plant_state.assemble`)."""
        return assemble(self.free, self.params, node, p_T, q_T, v_T, omega_T)

    def closure_residual(self) -> float:
        """[m] largest distance between a piston tip and its top anchor."""
        return self.free.closure_residual(self.q)

    def energy(self) -> float:
        """[J] kinetic + gravity potential energy of top, legs and payload (the base excluded)."""
        return self.free.energy(self.node(), self.q, self.v)

    def momentum(self) -> np.ndarray:
        """[kg m/s] world linear momentum of top, legs and payload."""
        return self.free.momentum(self.node(), self.q, self.v)

    def holding_forces(self) -> np.ndarray:
        """[N] leg forces that hold the current configuration at rest (zero velocities, base still): g(q) = S f + J_c^T lambda."""
        return holding_forces(self.free, self.node(), self.q)
