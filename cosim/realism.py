"""What lies between the plant and the controller in the master's loop (:mod:`cosim.master`): the measurement channel
(a delay of whole steps, seeded Gaussian noise on the controller's inputs) and the actuators' first-order lag."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from cosim.input_noise import InputNoise
from model.signals import INPUTS, ControllerInputs

__all__ = ["ActuatorLag", "MeasurementChannel", "NoiseLevels"]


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

    @property
    def input_noise(self) -> InputNoise | None:
        """The noise a loop may add itself (:meth:`cosim.input_noise.InputNoise.ahead`) when that is all the channel does
        (no delay, some noise), else None."""
        return self._noise if self._noise.any and not self.delay_steps else None

    @property
    def passthrough(self) -> bool:
        """The channel hands the inputs on as they are (no delay, no noise)."""
        return self._passthrough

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
