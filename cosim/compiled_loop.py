"""The master's routine steps in blocks of a compiled loop (``cosim/c/block_loop.c``): no Python between steps.

:func:`compiled_blocks` gives the :class:`cosim.master.StepBlocks` of a run where they apply, else None (the master's
Python loop then takes every step, as before): a plant that steps in place through a C function
(:meth:`model.multibody.MultibodyPlant.in_place_block`: the compiled multibody plant on the C++-evaluated waves), an
:class:`cosim.fmu_controller.FMUController` (its FMU's own ``fmi2SetReal``/``fmi2GetReal``/``fmi2DoStep``), a recorder
whose rows the loop can write (:meth:`cosim.recorder.StreamingRecorder.rows_ahead`), no measurement delay and no
actuator lag (measurement noise is added in the loop: :meth:`cosim.input_noise.InputNoise.ahead`'s draws, ``apply``'s
operations). A block is each step of the master's order (:mod:`cosim.master`) in C: the same copies, the same calls
with the same arguments, ``t_k = t0 + k H``: the Python loop's results bit for bit (``tests/test_compiled_loop.py``).
It runs up to the recorder's next block boundary (a table block of 256 rows: ~20 ms; the progress bar and the stop
request polled between blocks) and hands back at the first step that is not routine: an FMI status above warning
(raised as the Python loop's error), a plant step with a nonzero status (an end stop reached, a failure: the plant's
Python finishes that step, then the FMU's doStep and the row are taken here), the first step of a grid.

Build: ``cc`` (or ``$CC``) on first use, without FMA contraction, into the artefact cache (:mod:`model.artefacts`,
``block_loop/``) under a hash of the source, the compiler's ``--version`` and the flags; without a compiler, no blocks.
"""

from __future__ import annotations

import ctypes
import sys
import time
from functools import cache
from pathlib import Path
from typing import Protocol

import numpy as np

from cosim.fmu_controller import FMUController
from cosim.master import Controller, MasterSettings, MeasurementChannel, advance, refused
from cosim.recorder import ROW_COLUMNS
from model.artefacts import ArtefactError, c_library
from model.signals import INPUT_SIZE, PLANT_TO_INPUTS, PlantOutputs

__all__ = ["BLOCK_STEPS", "SOURCE", "CompiledBlocks", "InPlacePlant", "RowWriter", "compiled_blocks", "load_library"]

SOURCE = Path(__file__).with_name("c") / "block_loop.c"
BLOCK_STEPS = 256
"""the most steps of a block (the recorder's room may end it earlier)."""
_FLAGS = ("-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-ffp-contract=off", "-fno-fast-math")
_LIBS = ("-lm",)
_CALLS = {1: "set", 2: "get", 4: "step"}
"""the block's phase of an FMI call that stopped it -> FMUController.call_error's name of it (3: the plant's step)."""


class InPlacePlant(Protocol):
    """A plant whose routine steps a compiled loop can take (:class:`model.multibody.MultibodyPlant`)."""

    @property
    def steps(self) -> int: ...

    def in_place_block(self, H: float) -> StepperCall | None: ...

    def stepped_in_place(self, n: int, status: int | None = None) -> None: ...


class StepperCall(Protocol):
    """The plant's C step (:class:`model.compiled_run.InPlaceStepper`): its function and handle, outputs vector, forces."""

    y: np.ndarray
    forces_in: np.ndarray

    def run_call(self) -> tuple[int, int]: ...


class RowWriter(Protocol):
    """A recorder whose rows a loop writes itself (:class:`cosim.recorder.StreamingRecorder`, :class:`cosim.recorder.Recorder`)."""

    def rows_ahead(self) -> tuple[np.ndarray, int]: ...

    def commit(self, n: int) -> None: ...


class _Block(ctypes.Structure):
    """``Block`` of block_loop.c, field for field."""

    _fields_ = [
        *[(n, ctypes.c_void_p) for n in ("step", "plant", "y")],
        ("y_size", ctypes.c_long),
        ("forces", ctypes.c_void_p),
        ("n_forces", ctypes.c_long),
        ("plant_k", ctypes.c_long),
        *[(n, ctypes.c_void_p) for n in ("inputs", "source", "target")],
        ("n_map", ctypes.c_long),
        *[(n, ctypes.c_void_p) for n in ("noise_adds", "turns", "rot_at")],
        *[(n, ctypes.c_long) for n in ("n_rot", "turn_row", "turn_stride")],
        *[(n, ctypes.c_void_p) for n in ("set_real", "get_real", "do_step", "component", "in_vr", "in_values")],
        ("n_in", ctypes.c_long),
        *[(n, ctypes.c_void_p) for n in ("out_vr", "out_values")],
        ("n_out", ctypes.c_long),
        *[(n, ctypes.c_void_p) for n in ("out_places", "command_fill")],
        ("command_size", ctypes.c_long),
        ("rows", ctypes.c_void_p),
        *[(n, ctypes.c_long) for n in ("row_size", "plant_at", "command_at", "applied_at")],
        ("t0", ctypes.c_double),
        ("H", ctypes.c_double),
        ("done", ctypes.c_long),
        ("plant_done", ctypes.c_long),
        ("phase", ctypes.c_int),
        ("status", ctypes.c_int),
        ("in_plant", ctypes.c_double),
        ("in_controller", ctypes.c_double),
    ]


@cache
def load_library() -> ctypes.CDLL | None:
    """The compiled block loop (built on first use into the artefact cache), or None where it cannot be built or loaded."""
    try:
        path = c_library("block_loop", SOURCE, _FLAGS, _LIBS)
        lib = ctypes.CDLL(str(path)) if path is not None else None
    except (ArtefactError, OSError) as exc:
        print(f"warning: the compiled master loop is not available ({exc}); the Python loop takes every step", file=sys.stderr)
        return None
    if lib is not None:
        lib.block_run.argtypes, lib.block_run.restype = [ctypes.c_void_p, ctypes.c_long, ctypes.c_long], None
    return lib


def compiled_blocks(plant: object, controller: Controller, recorder: object, settings: MasterSettings) -> CompiledBlocks | None:
    """The run's :class:`CompiledBlocks` if its parts allow them (the module docstring), else None."""
    plain = settings.measurement_delay_steps == 0 and settings.actuator_time_constant == 0.0  # noise: added in the loop
    fits = all(hasattr(plant, n) for n in ("in_place_block", "stepped_in_place", "steps"))
    if not (plain and fits and isinstance(controller, FMUController) and hasattr(recorder, "rows_ahead")):
        return None
    lib = load_library()
    if lib is None:
        return None
    return CompiledBlocks(lib, plant, controller, recorder, settings)  # type: ignore[arg-type]


class CompiledBlocks:
    """The :class:`cosim.master.StepBlocks` of one run (plant, FMU controller, recorder and settings as
    :func:`compiled_blocks` checked them); the FMU's calls are taken when its instance is live (the first block)."""

    def __init__(
        self, lib: ctypes.CDLL, plant: InPlacePlant, controller: FMUController, recorder: RowWriter, settings: MasterSettings
    ) -> None:
        self._lib, self._plant, self._controller, self._recorder = lib, plant, controller, recorder
        self._H, self._t0 = settings.H, settings.t0
        self.timings = (0.0, 0.0, 0.0)
        self._inputs = np.empty(INPUT_SIZE)  # the controller's inputs: the reference once, the plant's part each step
        self._inputs[PLANT_TO_INPUTS.reference] = np.asarray(settings.ref_p, dtype=float)
        index = np.arange(PlantOutputs.SIZE)
        self._source = np.ascontiguousarray(index[PLANT_TO_INPUTS.source], dtype=np.int64)
        self._target = np.ascontiguousarray(np.arange(INPUT_SIZE)[PLANT_TO_INPUTS.target], dtype=np.int64)
        self._block: _Block | None = None
        self._stepper: StepperCall | None = None
        self._keep: tuple[object, ...] = ()  # what the block's addresses point into
        self._noise_keep: tuple[object, ...] = ()

    def _bind(self, stepper: StepperCall) -> _Block:
        """The block's fields for this stepper and the controller's live instance."""
        fmi = self._controller.step_calls()
        step, handle = stepper.run_call()
        b = _Block()
        b.step, b.plant, b.y, b.y_size = step, handle, stepper.y.ctypes.data, stepper.y.size
        b.forces, b.n_forces = stepper.forces_in.ctypes.data, stepper.forces_in.size
        b.inputs, b.source, b.target, b.n_map = (
            self._inputs.ctypes.data,
            self._source.ctypes.data,
            self._target.ctypes.data,
            self._source.size,
        )
        b.set_real, b.get_real, b.do_step, b.component = fmi.set_real, fmi.get_real, fmi.do_step, fmi.component
        b.in_vr, b.in_values, b.n_in = ctypes.addressof(fmi.in_vr), ctypes.addressof(fmi.in_values), len(fmi.in_vr)
        b.out_vr, b.out_values, b.n_out = ctypes.addressof(fmi.out_vr), ctypes.addressof(fmi.out_values), len(fmi.out_vr)
        places, fill = np.ascontiguousarray(fmi.out_places, dtype=np.int64), np.ascontiguousarray(fmi.command_fill, dtype=float)
        b.out_places, b.command_fill, b.command_size = places.ctypes.data, fill.ctypes.data, fill.size
        b.plant_at, b.command_at, b.applied_at = (ROW_COLUMNS[n].start for n in ("plant", "command", "applied"))
        b.t0, b.H = self._t0, self._H
        if len(fmi.in_vr) != INPUT_SIZE or fill.size != ROW_COLUMNS["command"].stop - ROW_COLUMNS["command"].start:
            raise ValueError("the compiled master loop: the FMU's inputs or the command's size differ from the recorder's")
        self._keep, self._stepper = (fmi, places, fill, stepper), stepper
        return b

    def run(self, k: int, stop: int, channel: MeasurementChannel) -> tuple[int, Exception | None]:
        """Steps k ... (< stop) up to the recorder's room, the noise's drawn steps and :data:`BLOCK_STEPS`
        (:class:`cosim.master.StepBlocks`)."""
        plant = self._plant
        noise = channel.input_noise
        stepper = plant.in_place_block(self._H) if noise is not None or channel.passthrough else None
        if stepper is None:
            return k, None
        rows, room = self._recorder.rows_ahead()
        n = min(room, stop - k, BLOCK_STEPS)
        if n <= 0:
            return k, None
        b = self._block if self._block is not None and stepper is self._stepper else self._bind(stepper)
        self._block = b
        b.rows, b.row_size, b.plant_k = rows.ctypes.data, rows.shape[1], plant.steps
        b.noise_adds = None
        if noise is not None:
            adds, places, turns, row, drawn = noise.ahead(INPUT_SIZE)
            n = min(n, drawn)
            b.noise_adds, b.turns, b.rot_at = adds.ctypes.data, turns.ctypes.data, places.ctypes.data
            b.n_rot, b.turn_row, b.turn_stride = places.size, row, turns.shape[1] if turns.ndim == 3 else 0
            self._noise_keep = (adds, places, turns)
        before = (b.in_plant, b.in_controller)
        self._lib.block_run(ctypes.byref(b), k, n)
        clock = time.perf_counter
        a = clock()
        done, in_plant, in_controller = b.done, 0.0, 0.0
        error: Exception | None = None
        t = self._t0 + (k + done) * self._H
        try:
            plant.stepped_in_place(b.plant_done)
            if b.phase in _CALLS:
                error = self._controller.call_error(_CALLS[b.phase], b.status, t, self._H)
                error = refused(error, t, self._H) if b.phase == 4 else error
            elif b.phase == 3:  # the plant's part of the step in Python, then the step's doStep and its row here
                plant.stepped_in_place(0, b.status)
                c = clock()
                in_plant = c - a
                advance(self._controller, t, self._H)
                in_controller = clock() - c
                done += 1
        except Exception as exc:  # the step's error: the master raises it as its own, as in the Python loop
            error = exc
        if noise is not None:  # the steps that took their noise: those done and the one that stopped the block
            noise.advance(b.done + (b.phase != 0))
        c = clock()
        self._recorder.commit(done)
        in_recording = clock() - c
        p, q, r = self.timings
        self.timings = (p + b.in_plant - before[0] + in_plant, q + b.in_controller - before[1] + in_controller, r + in_recording)
        return k + done, error
