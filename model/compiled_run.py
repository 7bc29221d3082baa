"""The compiled stepper driven with its state kept in place: what a free-legs plant's communication step costs in Python
reduced to handing over the held forces and one ctypes call of one argument (``stepper_run_at``: the step's index).

The stepper's state buffers are the step's input and its output (the state never leaves the C++ side between steps).
The base motion's node rows of the paper's waves (:class:`model.base_motion.PaperWaves`) are evaluated by the C++ side
(``model/cpp/stepper_base.hpp``: the numpy evaluation's bits, ``tests/test_compiled_base.py``); any other motion's are
handed over once per batch of :data:`model.base_nodes.BATCH_STEPS` steps (:meth:`model.base_nodes.NodeGrid.run_batch`),
with each step's end time and the base's twist and acceleration there. The C++ side checks the forces (finite) and
fills the plant's outputs vector (:data:`model.signals.PLANT_FIELDS`) at the step's end, all but its end stops' part,
which the plant's monitor owns. Every number is copied, never recomputed: the outputs are those of
:func:`model.compiled_outputs.fill_outputs` bit for bit (``tests/test_compiled_stepper.py``).
"""

from __future__ import annotations

import ctypes
from typing import Any

import numpy as np

from model.base_motion import PaperWaves
from model.base_nodes import BATCH_STEPS, NodeGrid, payload_law
from model.compiled_outputs import BASE, POSES, REST
from model.compiled_stepper import NODE_SIZE, POSE, CompiledStepper
from model.plant import PlantDivergedError, PlantInputError
from model.signals import PlantOutputs

__all__ = ["InPlaceStepper"]

_POSE_SIZE, _BASE_SIZE = POSE[-1].stop, BASE.stop - BASE.start


class InPlaceStepper(CompiledStepper):
    """A :class:`model.compiled_stepper.CompiledStepper` that also steps in place (:meth:`step`), its outputs vector
    :attr:`y` filled by the C++ side. :meth:`advance` and :meth:`evaluate` still work (they use the same state buffers)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._q_start, self._v_start = np.zeros(self.nq), np.zeros(self.nv)
        self.state = (self._q.view(), self._v.view())
        """the state :meth:`step` advances in place (q, v: read-only views of the stepper's buffers)."""
        for x in self.state:
            x.setflags(write=False)
        self.y = np.zeros(PlantOutputs.SIZE)
        """the plant's outputs at the last :meth:`step`'s end (the stepper's buffer: copy it; its end stops' part is not written)."""
        self.y_stops: np.ndarray | None = None
        """the caller's: what it last wrote into the end stops' part of :attr:`y` (the C++ side leaves that part alone)."""
        self.forces_in = np.zeros(self.n_actuators)
        """:meth:`run_at`'s staging buffer of the forces: the C++ side checks them and copies them to :attr:`held_forces`."""
        self.held_forces = self._forces.view()
        """the forces held over the last step (read-only: the stepper's buffer, rewritten by the next step)."""
        self.held_forces.setflags(write=False)
        self._runs = self._out.size - _POSE_SIZE == REST.stop - REST.start  # the free legs' stepper: the legs' lengths and rates too
        if self._runs:
            args_run = (self._q_start.ctypes.data, self._v_start.ctypes.data, self.y.ctypes.data, POSES.start, BASE.start, REST.start)
            self._lib.stepper_bind_run(self._handle, *args_run, self.forces_in.ctypes.data, self._err, len(self._err))
        self._batch: tuple[np.ndarray, ...] = ()
        self._grid: NodeGrid | None = None
        self.waves: NodeGrid | None = None
        """the grid whose base motion (the paper's waves) the C++ side evaluates (:meth:`run_at`), if any."""
        self._batch_no = -1
        self.in_place = False
        """True while :attr:`state` is what the last :meth:`step` left (no :meth:`advance` or :meth:`evaluate` since)."""

    def evaluate(self, q: np.ndarray, v: np.ndarray, forces: np.ndarray, node: np.ndarray) -> np.ndarray:
        self.in_place = False  # it loads (q, v) into the state buffers
        return super().evaluate(q, v, forces, node)

    def advance(
        self, q: np.ndarray, v: np.ndarray, forces: np.ndarray, h: float, n: int, nodes: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
        self.in_place = False  # it advances the state buffers from (q, v)
        return super().advance(q, v, forces, h, n, nodes)

    @property
    def evaluation(self) -> np.ndarray:
        """The last end evaluation (:meth:`evaluate`'s order; read-only, the stepper's buffer, valid until its next call)."""
        return self._out_view

    @property
    def lengths(self) -> np.ndarray:
        """The actuators' lengths after each substep of the last step (read-only, valid until the next call)."""
        return self._lengths_view

    def load_state(self, q: np.ndarray, v: np.ndarray) -> None:
        """Put (q, v) into :attr:`state` (the next :meth:`step` starts from it)."""
        self._q[:] = q
        self._v[:] = v
        self.in_place = True

    def state_copy(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) of :attr:`state` as new read-only arrays."""
        q, v = self._q.copy(), self._v.copy()
        q.setflags(write=False)
        v.setflags(write=False)
        return q, v

    def start_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) the last :meth:`step` started from (new arrays)."""
        return self._q_start.copy(), self._v_start.copy()

    def step(self, grid: NodeGrid, k: int, forces: np.ndarray) -> int:
        """Step k of ``grid`` from :attr:`state` (advanced in place) with the actuator ``forces`` held; fills :attr:`y`.

        Returns :meth:`advance`'s stop flags (the lengths after each substep: :attr:`lengths`). On an error the state is
        put back to the start state and :class:`model.plant.PlantDivergedError` (a non-finite state) or RuntimeError raised.
        """
        if not self._runs:
            raise RuntimeError("InPlaceStepper.step: only a stepper with an actuator per leg fills the plant's outputs")
        if grid is not self._grid:
            self.bind(grid)
        if grid.n != self._n:  # advance() of another n (a step redone substep by substep) resized the lengths' buffer
            self._resize(grid.n)
        if self.waves is grid:
            status = self.run_at(k, forces)
        else:
            batch, i = divmod(k, BATCH_STEPS)
            if batch != self._batch_no:
                self._bind_batch(grid, k)
            if forces is not self._loaded_forces:  # the plant's force array is a new object when it changes (never rewritten in place)
                self._forces[:] = forces
                self._loaded_forces = forces
            status = self._lib.stepper_run(self._handle, i)
            if status < 0:
                self._q[:], self._v[:] = self._q_start, self._v_start
        if status < 0:
            raise self.failure(status)
        return status

    def run_at(self, k: int, forces: object) -> int:
        """Step k of the bound :attr:`waves` grid as :meth:`step`, the ``forces`` checked here (shape) and by the C++ side
        (finite: else :class:`model.plant.PlantInputError`, nothing changed) and then held (:attr:`held_forces`).

        Returns the stop flags (>= 0) or, after a failed step (the state put back to the start state; the new forces
        held), the error status (< 0, :meth:`failure`)."""
        f = np.asarray(forces, dtype=float)
        if f.shape != self.forces_in.shape:
            raise PlantInputError(f"forces: expected shape {self.forces_in.shape}, got {f.shape}")
        self.forces_in[:] = f
        return self.ran(self._lib.stepper_run_at(self._handle, k))

    def run_call(self) -> tuple[int, int]:
        """(address of ``int stepper_run_at(void* handle, long k)``, the handle): :meth:`run_at`'s C++ call for a compiled
        caller's loop, which stages the forces in :attr:`forces_in` and then hands each status to :meth:`ran`."""
        address = ctypes.cast(self._lib.stepper_run_at, ctypes.c_void_p).value
        assert address is not None and self._handle is not None
        return address, self._handle

    def ran(self, status: int) -> int:
        """After ``stepper_run_at`` with :attr:`forces_in` staged (:meth:`run_at`, or a compiled caller's, :meth:`run_call`):
        the status, a non-finite force's :class:`model.plant.PlantInputError` raised, a failed step's state put back."""
        self._loaded_forces = None  # the C++ side wrote the held forces' buffer
        if status < 0:
            if status == -3:
                raise PlantInputError(f"forces: non-finite leg force(s) {self.forces_in.tolist()}")
            self._q[:], self._v[:] = self._q_start, self._v_start
        return status

    def failure(self, status: int) -> Exception:
        """The error of a failed step's status: :class:`model.plant.PlantDivergedError` (-2, a non-finite state) or
        RuntimeError, with the C++ side's message."""
        return (PlantDivergedError if status == -2 else RuntimeError)(self._err.value.decode())

    def bind(self, grid: NodeGrid) -> None:
        """A new grid: its waves evaluated by the C++ side when it can (the paper's waves), else batches of rows."""
        self._grid, self._batch_no, self.waves = grid, -1, None
        motion = grid.motion
        if type(motion) is PaperWaves:  # exactly: a subclass may change sample()
            waves, fractions = motion.compiled_parameters(), np.ascontiguousarray(grid.fractions, dtype=float)
            mode, ramp = payload_law(grid.params)
            args = (waves.ctypes.data, waves.size, mode, ramp, grid.t0, grid.H, grid.n, fractions.ctypes.data, fractions.size)
            if self._lib.stepper_bind_waves(self._handle, *args, self._err, len(self._err)) != 0:
                raise RuntimeError(self._err.value.decode())
            self.waves = grid
        else:
            self._lib.stepper_bind_waves(self._handle, None, 0, 0, 0.0, 0.0, 0.0, 1, None, 0, self._err, len(self._err))

    def wave_rows(self, k: int) -> tuple[np.ndarray, np.ndarray, float]:
        """The C++ side's node rows of step k of the bound :attr:`waves` grid, the base's twist and acceleration at the
        step's end (:func:`model.base_nodes.base_part`) and the end's time (to check them against the numpy evaluation)."""
        if self.waves is None:
            raise RuntimeError("InPlaceStepper.wave_rows: no waves bound")
        rows, base = np.zeros((self.waves.fractions.size, NODE_SIZE)), np.zeros(12)
        t_end = self._lib.stepper_wave_rows(self._handle, k, rows.ctypes.data, base.ctypes.data)
        return rows, base, float(t_end)

    def _bind_batch(self, grid: NodeGrid, k: int) -> None:
        nodes, times, bases = grid.run_batch(k)
        steps, rows = times.size, grid.n * (self.stages + 1)
        for x, size in ((nodes, steps * rows * NODE_SIZE), (bases, steps * _BASE_SIZE), (times, steps)):
            if x.dtype != np.float64 or not x.flags.c_contiguous or x.size != size:  # what the C++ side reads, exactly
                raise ValueError(f"the node grid's batch: expected {size} contiguous floats, got {x.dtype} of {x.size}")
        self._batch = (nodes, times, bases)  # kept alive while the C++ side holds their addresses
        self._lib.stepper_bind_batch(self._handle, *(x.ctypes.data for x in self._batch), grid.H / grid.n, grid.n)
        self._batch_no = k // BATCH_STEPS
