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
:class:`MasterSettings`. A controller or plant failure stops the run cleanly: the
:class:`RunResult` says why, and everything recorded so far is kept.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from cosim.input_noise import InputNoise
from model import kinematics as kin
from model.plant import Plant, PlantInputError
from model.signals import (
    INPUT_SIZE,
    INPUTS,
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
    "StepSample",
    "ZeroForces",
    "advance",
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
        if exc.status != FMI_DISCARD:
            raise
        head = str(exc).splitlines()[0]
        raise CommunicationStepError(
            f"master.communication_step = {H!r} s: the controller refused the step at t = {t:.16g} s ({head})", exc.status, exc.log
        ) from None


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


# ---- realism --------------------------------------------------------------------------
@dataclass(frozen=True)
class NoiseLevels:
    """Standard deviations of Gaussian noise on the controller's inputs (0 = none). Rotations are body-frame small angles."""

    top_position_m: float = 0.0
    top_rotation_rad: float = 0.0
    top_velocity_m_s: float = 0.0
    top_angular_velocity_rad_s: float = 0.0
    base_position_m: float = 0.0
    base_rotation_rad: float = 0.0
    base_velocity_m_s: float = 0.0
    base_angular_velocity_rad_s: float = 0.0
    base_acceleration_m_s2: float = 0.0
    base_angular_acceleration_rad_s2: float = 0.0

    @property
    def any(self) -> bool:
        return any(v > 0.0 for v in self.__dict__.values())


class MeasurementChannel:
    """The path from plant outputs to controller inputs: a delay of whole steps, then seeded Gaussian noise.

    Until ``delay_steps`` outputs have been seen, the first one is repeated (the controller
    sees the initial state, as a sensor pipeline filled at start-up would deliver).
    """

    def __init__(self, delay_steps: int = 0, noise: NoiseLevels | None = None, seed: int = 0) -> None:
        if delay_steps < 0:
            raise ValueError(f"delay_steps: must be >= 0, got {delay_steps}")
        self.delay_steps = int(delay_steps)
        self.noise = noise or NoiseLevels()
        self._rng = np.random.default_rng(seed)
        groups = [(ControllerInputs.LAYOUT[attr], getattr(self.noise, level), attr in _ROTATIONS) for attr, level in _NOISE_LEVELS]
        self._noise = InputNoise(groups, self._rng)
        self._buffer: deque[np.ndarray] = deque(maxlen=self.delay_steps + 1)
        self._passthrough = not self.delay_steps and not self.noise.any

    def __call__(self, m: ControllerInputs) -> ControllerInputs:
        if self._passthrough:
            return m
        if not self.delay_steps:  # noise only: the noise's copy is the only one needed
            return self._noisy(m.vector())
        v = m.vector().copy()  # the caller's vector is overwritten next step (the master's buffer)
        if not self._buffer:
            self._buffer.extend([v] * (self.delay_steps + 1))
        else:
            self._buffer.append(v)
        out = self._buffer[0]
        return self._noisy(out) if self._noise.any else ControllerInputs.of_vector(out)  # any: decided once, at construction

    def _noisy(self, v: np.ndarray) -> ControllerInputs:
        """The inputs with each noisy group's noise, group by group in table order (``cosim.input_noise``: the generator's
        draws in that order, a block of steps at a time)."""
        return ControllerInputs.of_vector(self._noise.apply(v))


_NOISE_LEVELS = (
    ("top_p", "top_position_m"),
    ("top_q", "top_rotation_rad"),
    ("top_v", "top_velocity_m_s"),
    ("top_omega", "top_angular_velocity_rad_s"),
    ("base_p", "base_position_m"),
    ("base_q", "base_rotation_rad"),
    ("base_v", "base_velocity_m_s"),
    ("base_omega", "base_angular_velocity_rad_s"),
    ("base_a", "base_acceleration_m_s2"),
    ("base_omega_dot", "base_angular_acceleration_rad_s2"),
)
"""(input, its NoiseLevels field), in the inputs' table order."""
_ROTATIONS = {g.attr for g in INPUTS if g.quaternion}


class ActuatorLag:
    """First-order lag ``tau df/dt = f_cmd - f`` between the controller's force and the plant's.

    Discretised exactly for a command held over the step (zero-order hold): the lag state
    goes ``f <- f_cmd + (f - f_cmd) exp(-H / tau)``, and the plant, which takes one force
    held over the step, gets the *mean* of the exact response over the step,
    ``f_cmd + (f - f_cmd) (tau / H) (1 - exp(-H / tau))``, so the impulse it receives is
    exact. ``tau = 0`` passes the command through. The lag starts at the first command.
    """

    def __init__(self, tau: float) -> None:
        if not (math.isfinite(tau) and tau >= 0):
            raise ValueError(f"tau: actuator time constant must be >= 0 s, got {tau}")
        self.tau = float(tau)
        self._f: np.ndarray | None = None

    def __call__(self, f_cmd: np.ndarray, H: float) -> np.ndarray:
        if self.tau == 0.0:
            return f_cmd
        if self._f is None:
            self._f = f_cmd.copy()
        decay = math.exp(-H / self.tau)
        mean = f_cmd + (self._f - f_cmd) * (self.tau / H) * (1.0 - decay)
        self._f = f_cmd + (self._f - f_cmd) * decay
        return mean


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
    ``ref_p`` [m] the reference position handed to the controller; realism as above.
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


# Failures that end a run cleanly (anything else is a bug and propagates)
RUN_STOPPING_ERRORS: tuple[type[BaseException], ...] = (ControllerError, PlantInputError, kin.KinematicsError, FloatingPointError)


def run_cosimulation(
    plant: Plant,
    controller: Controller,
    settings: MasterSettings,
    observer: Callable[[StepSample], None] | None = None,
    progress: Callable[[int, float], None] | None = None,
    should_stop: Callable[[], str | None] | None = None,
) -> RunResult:
    """Run ``settings.steps`` communication steps (ordering in the module docstring).

    ``observer`` is called at every ``t_k`` with the step's :class:`StepSample`;
    ``progress(k, t_k)`` after every step. Errors in :data:`RUN_STOPPING_ERRORS` (and
    Ctrl-C) stop the loop; the returned :class:`RunResult` says why. ``should_stop()`` is polled
    before every step: a string (e.g. ``"stopped by SIGTERM"``) stops the loop there with that reason.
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
        for k in range(settings.steps):
            t = t0 + k * H
            if should_stop is not None and (why := should_stop()):
                reason = f"{why} at t = {t:.4f} s"
                break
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
        else:
            k = settings.steps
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
    timings = {"plant": in_plant, "controller": in_controller, "recording": in_recording}
    timings["other"] = max(wall - sum(timings.values()), 0.0)
    return RunResult(reason == "completed", reason, k, t0 + k * H, wall, timings, log, k * H)
