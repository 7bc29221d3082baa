"""The co-simulation master: a plant and a controller exchanging values every H seconds.

At each communication point ``t_k = k H`` (an integer counter, no accumulated sum):

1. read the plant's outputs at ``t_k``;
2. hand them (through the optional measurement delay and noise) to the controller as inputs;
3. get the leg forces (through the optional actuator lag);
4. the plant integrates ``[t_k, t_k + H]`` with those forces held;
5. the controller advances: ``fmi2DoStep(t_k, H)``.

The loop is thin: the controller is any object with the :class:`Controller` interface
(:class:`cosim.fmu_controller.FMUController` talks to an FMI 2.0 co-simulation FMU known
only through its modelDescription variable names; :class:`ZeroForces` stands in for it in the
uncontrolled baseline, whose locked legs are a plant mode the runner sets: ``Plant.lock_legs``),
recording is an observer called once per step, and every setting is in one
:class:`MasterSettings`. Where a run's parts allow it, its routine steps run in blocks of a compiled loop
(:class:`StepBlocks`, ``cosim.compiled_loop``): this order in C, the same results bit for bit, the observer's rows
written by it, ``progress`` and ``should_stop`` between blocks; any other step is this loop's. A controller or plant
failure stops the run cleanly: the :class:`RunResult` says why, and everything recorded so far is kept.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from cosim.realism import ActuatorLag, MeasurementChannel, NoiseLevels
from model import kinematics as kin
from model.plant import Plant, PlantInputError
from model.signals import (
    INPUT_SIZE,
    OUTPUT_SIZE,
    OUTPUTS,
    PLANT_TO_INPUTS,
    ControllerInputs,
    PlantOutputs,
    Segment,
    SignalRecord,
    record_layout,
)

__all__ = [
    "RUN_STOPPING_ERRORS",
    "ActuatorLag",
    "Command",
    "CommunicationStepError",
    "Controller",
    "ControllerError",
    "MasterSettings",
    "MeasurementChannel",
    "NoiseLevels",
    "RunResult",
    "StepBlocks",
    "StepSample",
    "ZeroForces",
    "advance",
    "refused",
    "run_cosimulation",
]


class ControllerError(RuntimeError):
    """The controller refused a step (FMI status discard/error/fatal); ``log`` holds the FMU's last messages."""

    def __init__(self, message: str, status: int | None = None, log: list[str] | None = None) -> None:
        self.status = status
        self.log = list(log or [])
        tail = "\n".join(f"  | {line}" for line in self.log[-10:])
        super().__init__(message + (f"\nFMU log (last {min(len(self.log), 10)} messages):\n{tail}" if self.log else ""))


FMI_DISCARD = 2
"""fmi2Discard: what an FMU returns for a step it will not take (the controller FMU: a step off its sample grid)."""


class CommunicationStepError(ControllerError):
    """The controller refused the master's communication step H (fmi2Discard): the time grid is the controller's own rule
    (the project's FMU takes H = N T or T / N for its sample period T and says which in its log)."""


def advance(controller: Controller, t: float, H: float) -> None:
    """``controller.advance(t, H)``, its refusal of the step as a :class:`CommunicationStepError` naming
    ``master.communication_step``."""
    try:
        controller.advance(t, H)
    except ControllerError as exc:
        raise refused(exc, t, H) from None


def refused(exc: ControllerError, t: float, H: float) -> ControllerError:
    """A controller's error of its step at t: ``exc``, or for a refusal (fmi2Discard) the :class:`CommunicationStepError`."""
    if exc.status != FMI_DISCARD:
        return exc
    head = str(exc).splitlines()[0]
    message = f"master.communication_step = {H!r} s: the controller refused the step at t = {t:.16g} s ({head})"
    return CommunicationStepError(message, exc.status, exc.log)


# ---- what flows between controller and plant (the inputs, ControllerInputs, and PlantOutputs live in model.signals) ----
class Command(SignalRecord):
    """Controller outputs, one vector in :data:`model.signals.OUTPUTS`' order: leg forces ``f`` [N]; ``u_F`` [N] (world) and
    ``u_tau`` [N m] (body) when the controller reports them (else NaN); the workspace governor's outputs (model.signals:
    ``ref_used_p`` [m], ``ref_used_q``, ``ride``, ``workspace``) when it has one (else NaN). ``Command(f, u_F, u_tau, ...)``
    builds one (the fields after ``f`` default to NaN); :meth:`of_vector` wraps a controller's own vector."""

    __slots__ = ()
    LAYOUT = record_layout(tuple((g.attr, g.size) for g in OUTPUTS))
    SIZE = OUTPUT_SIZE

    f = Segment()
    u_F = Segment()
    u_tau = Segment()
    ref_used_p = Segment()
    ref_used_q = Segment()
    ride = Segment()
    workspace = Segment()

    @classmethod
    def _defaults(cls) -> dict[str, object]:
        return {name: np.full(part.stop - part.start, np.nan) for name, part in cls.LAYOUT.items() if name != "f"}


class StepSample:
    """What the observer sees at ``t_k``: plant outputs, the measured inputs, the command, the force applied over the step.

    Valid during the observer's call only: the master refills the one sample each step, and the measured inputs are
    views of a buffer the next step overwrites (an observer keeps copies of what it needs)."""

    __slots__ = ("applied", "command", "k", "measured", "plant", "t")

    def __init__(self, k: int, t: float, plant: PlantOutputs, measured: ControllerInputs, command: Command, applied: np.ndarray) -> None:
        self.k, self.t, self.plant, self.measured, self.command, self.applied = k, t, plant, measured, command, applied


class Controller(Protocol):
    """What the master needs from a controller."""

    def start(self, t0: float) -> None: ...

    def outputs(self, measured: ControllerInputs) -> Command: ...

    def advance(self, t: float, H: float) -> None: ...

    def close(self) -> None: ...


# ---- controllers ----------------------------------------------------------------------
class ZeroForces:
    """No controller: zero leg forces. The uncontrolled run's legs are locked by the plant (the runner calls
    ``plant.lock_legs``; a locked plant ignores the forces), so this only keeps the loop's shape."""

    def __init__(self) -> None:
        self._command = Command(np.zeros(6))

    def start(self, t0: float) -> None:
        pass

    def outputs(self, measured: ControllerInputs) -> Command:
        return self._command

    def advance(self, t: float, H: float) -> None:
        pass

    def close(self) -> None:
        pass


# ---- the loop -------------------------------------------------------------------------
@dataclass(frozen=True)
class MasterSettings:
    """Everything the loop needs besides the plant and the controller.

    ``H`` [s] communication step; ``steps`` number of steps (the run covers ``[t0, t0 + steps H]``);
    ``ref_p`` [m] the reference position handed to the controller; realism: :mod:`cosim.realism`.
    """

    H: float
    steps: int
    ref_p: tuple[float, float, float]
    t0: float = 0.0
    measurement_delay_steps: int = 0
    noise: NoiseLevels = field(default_factory=NoiseLevels)
    noise_seed: int = 0
    actuator_time_constant: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.H) and self.H > 0):
            raise ValueError(f"H: the communication step must be a positive number of seconds, got {self.H!r}")
        if self.steps < 0:
            raise ValueError(f"steps: must be >= 0, got {self.steps!r}")


@dataclass
class RunResult:
    """How the loop ended: ``completed`` or why not, how far it got, and where the wall time went [s]."""

    completed: bool
    stop_reason: str
    steps_done: int
    t_end: float
    wall_time: float
    timings: dict[str, float]
    controller_log: list[str]

    simulated: float

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second of the loop."""
        return self.simulated / self.wall_time if self.wall_time > 0 else math.inf


class StepBlocks(Protocol):
    """Blocks of steps run elsewhere (compiled: ``cosim.compiled_loop``) in the order above, with the same results.

    ``run(k, stop, channel)`` runs steps k, k + 1, ... (< stop; the inputs through the master's ``channel``) while it can
    and returns the next step's index and the error that ended it (raised by the master, as the step's own); no step (the
    same k, no error): the master takes the step itself. ``timings``: seconds spent (plant, controller, recording)."""

    timings: tuple[float, float, float]

    def run(self, k: int, stop: int, channel: MeasurementChannel) -> tuple[int, Exception | None]: ...


# Failures that end a run cleanly (anything else is a bug and propagates)
RUN_STOPPING_ERRORS: tuple[type[BaseException], ...] = (ControllerError, PlantInputError, kin.KinematicsError, FloatingPointError)


def run_cosimulation(
    plant: Plant,
    controller: Controller,
    settings: MasterSettings,
    observer: Callable[[StepSample], None] | None = None,
    progress: Callable[[int, float], None] | None = None,
    should_stop: Callable[[], str | None] | None = None,
    blocks: StepBlocks | None = None,
) -> RunResult:
    """Run ``settings.steps`` communication steps (ordering in the module docstring).

    ``observer`` is called at every ``t_k`` with the step's :class:`StepSample`;
    ``progress(k, t_k)`` after every step. Errors in :data:`RUN_STOPPING_ERRORS` (and
    Ctrl-C) stop the loop; the returned :class:`RunResult` says why. ``should_stop()`` is polled
    before every step: a string (e.g. ``"stopped by SIGTERM"``) stops the loop there with that reason. ``blocks`` runs what
    steps it can (:class:`StepBlocks`; observer, progress and should_stop then see its block at once).
    """
    H, t0 = settings.H, settings.t0
    # the controller's inputs in one preallocated vector: the plant's part copied in each step (one slice), the reference once
    inputs = np.empty(INPUT_SIZE)
    inputs[PLANT_TO_INPUTS.reference] = np.asarray(settings.ref_p, dtype=float)
    source, target = PLANT_TO_INPUTS.source, PLANT_TO_INPUTS.target
    sensed = ControllerInputs.of_vector(inputs)
    sample = StepSample(0, t0, PlantOutputs.of_vector(np.full(PlantOutputs.SIZE, np.nan)), sensed, Command(np.zeros(6)), np.zeros(6))
    channel = MeasurementChannel(settings.measurement_delay_steps, settings.noise, settings.noise_seed)
    lag = ActuatorLag(settings.actuator_time_constant)
    held = lag.tau == 0.0  # the command passes through (the lag's call skipped)
    in_plant = in_controller = in_recording = 0.0  # [s] local sums: a dict update a step costs more
    clock = time.perf_counter
    wall0 = clock()
    k = 0
    reason = "completed"
    try:
        controller.start(t0)
        while k < settings.steps:
            t = t0 + k * H
            if should_stop is not None and (why := should_stop()):
                reason = f"{why} at t = {t:.4f} s"
                break
            if blocks is not None:
                k_next, error = blocks.run(k, settings.steps, channel)
                k, ran = k_next, k_next > k
                if error is not None:
                    raise error
                if ran:
                    if progress is not None:
                        progress(k - 1, t0 + (k - 1) * H)
                    continue
            a = clock()
            y = plant.outputs()
            b = clock()
            inputs[target] = y.vector()[source]
            measured = channel(sensed)
            command = controller.outputs(measured)
            applied = command.f if held else lag(command.f, H)
            c = clock()
            plant.step(applied, H)
            d = clock()
            advance(controller, t, H)
            e = clock()
            if observer is not None:  # one sample object, refilled each step (valid during the call, as its views)
                sample.k, sample.t, sample.plant, sample.measured, sample.command, sample.applied = k, t, y, measured, command, applied
                observer(sample)
            in_plant += (b - a) + (d - c)
            in_controller += (c - b) + (e - d)
            in_recording += clock() - e
            if progress is not None:
                progress(k, t)
            k += 1
        if should_stop is not None and reason == "completed" and settings.steps == 0 and (why := should_stop()):
            reason = f"{why} at t = {t0:.4f} s"
    except RUN_STOPPING_ERRORS as exc:
        reason = f"stopped at t = {t0 + k * H:.4f} s: {type(exc).__name__}: {exc}"
    except KeyboardInterrupt:
        reason = f"interrupted by the user at t = {t0 + k * H:.4f} s"
    finally:
        log = list(getattr(controller, "log", []))
        controller.close()
    wall = clock() - wall0
    if blocks is not None:
        in_plant, in_controller, in_recording = (
            x + y for x, y in zip((in_plant, in_controller, in_recording), blocks.timings, strict=True)
        )
    timings = {"plant": in_plant, "controller": in_controller, "recording": in_recording}
    timings["other"] = max(wall - sum(timings.values()), 0.0)
    return RunResult(reason == "completed", reason, k, t0 + k * H, wall, timings, log, k * H)
