"""The signals between plant and controller, and the controller FMU's input/output layout, defined once.

:class:`PlantOutputs` is what a plant reports; :class:`ControllerInputs` is what a
controller is given at a sample instant. :data:`INPUTS` and :data:`OUTPUTS` are the FMU's
variable groups in value-reference order: FMI name (``top.p`` becomes ``top.p[1..3]``),
size, unit, description, start value, the ``ControllerInputs`` attribute (or output name)
and the C ``ModelData`` field. The variable table (:mod:`fmu.variables`, the model descriptions' source), the
C variable table (:mod:`fmu.build`), the reference controller, the master's FMU adapter
and the tests all read these tables, so adding an input is a change here (plus the C
struct member and the controller code that uses it).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Literal

import numpy as np

from model.parameters import StewartParameters

__all__ = [
    "INPUTS",
    "INPUT_SIZE",
    "OUTPUTS",
    "ControllerInputs",
    "PlantOutputs",
    "SignalGroup",
    "home_inputs",
]

StartSource = Literal["home", "zero", "identity"]
Source = Literal["plant", "reference"]


@dataclass(frozen=True)
class SignalGroup:
    """One vector-valued FMU variable group.

    ``attr`` is the :class:`ControllerInputs` attribute (inputs) or the output's name in
    ``fmu.reference.ControllerOutputs`` and ``cosim.master.Command`` (outputs); ``c_field``
    the member of the C ``ModelData`` struct. ``start`` says where an input's start value
    comes from: ``home`` = ``params.home_position``, ``zero``, ``identity`` = the unit
    quaternion. ``source`` says where the master takes an input from: the plant output of
    the same name, or the reference trajectory. ``quaternion`` marks unit quaternions
    (checked and renormalised by the controller).
    """

    name: str
    attr: str
    size: int
    unit: str | None
    description: str
    c_field: str
    start: StartSource | None = None
    source: Source | None = None
    quaternion: bool = False

    @property
    def names(self) -> list[str]:
        """The scalar FMI names, ``top.p[1]`` ... (1-based)."""
        return [f"{self.name}[{i}]" for i in range(1, self.size + 1)]

    def start_values(self, params: StewartParameters) -> np.ndarray:
        """The input's start value for ``params``."""
        if self.start == "home":
            return np.asarray(params.home_position, dtype=float).copy()
        if self.start == "identity":
            return np.array([1.0, 0.0, 0.0, 0.0])
        if self.start == "zero":
            return np.zeros(self.size)
        raise ValueError(f"{self.name}: an output has no start value")


def _input(
    name: str, size: int, unit: str | None, description: str, start: StartSource, source: Source = "plant", quaternion: bool = False
) -> SignalGroup:
    attr = name.replace(".", "_")
    return SignalGroup(name, attr, size, unit, description, f"inputs.{attr}", start, source, quaternion)


def _output(name: str, size: int, unit: str | None, description: str) -> SignalGroup:
    attr = name.replace(".", "_")
    return SignalGroup(name, attr, size, unit, description, f"outputs.{attr}")


INPUTS: tuple[SignalGroup, ...] = (
    _input("top.p", 3, "m", "top-platform centre, world frame", "home"),
    _input("top.q", 4, None, "top-platform attitude, unit quaternion, scalar first (q[1] = eta)", "identity", quaternion=True),
    _input("top.v", 3, "m/s", "top-platform velocity, world frame", "zero"),
    _input("top.omega", 3, "rad/s", "top-platform angular velocity, body frame", "zero"),
    _input("base.p", 3, "m", "base (deck) origin, world frame", "zero"),
    _input("base.q", 4, None, "base attitude, unit quaternion, scalar first", "identity", quaternion=True),
    _input("base.v", 3, "m/s", "base (deck) velocity, world frame (damping feed-forward, base_twist_source = 2)", "zero"),
    _input("base.omega", 3, "rad/s", "base angular velocity, base body frame (damping feed-forward, base_twist_source = 2)", "zero"),
    _input("base.a", 3, "m/s2", "base (deck) acceleration, world frame (legs' inertia feed-forward)", "zero"),
    _input("base.omega_dot", 3, "rad/s2", "base angular acceleration, base body frame (legs' inertia feed-forward)", "zero"),
    _input("ref.p", 3, "m", "reference position r of the top-platform centre, world frame", "home", source="reference"),
)
"""The FMU's inputs in value-reference order (= the order of :meth:`ControllerInputs.vector`)."""

OUTPUTS: tuple[SignalGroup, ...] = (
    _output("f", 6, "N", "leg forces f = J_T^-T [u_F; R_T u_tau] (positive extends the leg)"),
    _output("u_F", 3, "N", "translation force on the top platform, world frame"),
    _output("u_tau", 3, "N.m", "torque on the top platform of eq. (22), body frame"),
    _output("ref_used.p", 3, "m", "reference position actually used (the workspace governor's), world frame"),
    _output("ref_used.q", 4, None, "reference attitude actually used, unit quaternion, scalar first (identity unless governed)"),
    _output("ride", 2, None, "the governor's riding fractions (translation, rotation): 0 = the set reference, 1 = riding with the deck"),
    _output("workspace", 1, None, "workspace used at the measured pose: max_i |l_i - mid_i| / half_i, usable leg range (1 = end stop)"),
)
"""The FMU's outputs in value-reference order; ``f`` is the one a controller must have."""

INPUT_SIZE = sum(g.size for g in INPUTS)


@dataclass(frozen=True)
class PlantOutputs:
    """What a plant reports at time t. Vectors in the world frame unless stated.

    top_q and base_q are scalar-first; top_omega is in the top's body frame, base_omega and base_omega_dot
    in the base's (base_v and base_a are world);
    deck_wrench is ``[F; tau]`` exerted by the mechanism on the deck, torque about the
    base origin; end_stop marks legs beyond +-stroke now; end_stop_hits counts entries
    into an end stop since the start; closure_residual [m] is the largest loop-closure
    gap (0 on the rigid plant, whose legs are ideal).
    """

    t: float
    top_p: np.ndarray
    top_q: np.ndarray
    top_v: np.ndarray
    top_omega: np.ndarray
    base_p: np.ndarray
    base_q: np.ndarray
    base_v: np.ndarray
    base_omega: np.ndarray
    base_a: np.ndarray
    base_omega_dot: np.ndarray
    leg_lengths: np.ndarray
    leg_rates: np.ndarray
    closure_residual: float
    deck_wrench: np.ndarray
    energy: float
    jacobian_cond: float  # 2-norm condition number of the dimensionless J_T (model.scale)
    end_stop: np.ndarray
    end_stop_hits: int


@dataclass(frozen=True)
class ControllerInputs:
    """What a controller is given at a sample instant: one attribute per group of :data:`INPUTS`, in its order.

    The plant's top and base pose (world, scalar-first q), the top's and the base's twist (v world,
    omega body), the base's acceleration (a world, omega_dot body) and the reference position: top_p [m], top_q, top_v [m/s],
    top_omega [rad/s], base_p [m], base_q, base_v [m/s], base_omega [rad/s], base_a [m/s^2], base_omega_dot [rad/s^2], ref_p [m].
    """

    top_p: np.ndarray
    top_q: np.ndarray
    top_v: np.ndarray
    top_omega: np.ndarray
    base_p: np.ndarray
    base_q: np.ndarray
    base_v: np.ndarray
    base_omega: np.ndarray
    base_a: np.ndarray
    base_omega_dot: np.ndarray
    ref_p: np.ndarray

    @classmethod
    def from_plant(cls, y: PlantOutputs, ref_p: np.ndarray) -> ControllerInputs:
        """The plant's outputs of the same names, and the reference."""
        return cls(*[ref_p if from_reference else getattr(y, attr) for attr, from_reference in _FROM_PLANT])

    @classmethod
    def from_groups(cls, values: dict[str, np.ndarray]) -> ControllerInputs:
        """From FMI group names (``{"top.p": ..., ...}``), every group given."""
        return cls(**{g.attr: np.asarray(values[g.name], dtype=float) for g in INPUTS})

    def groups(self) -> dict[str, np.ndarray]:
        """The values by FMI group name, in the FMU's order."""
        return {g.name: getattr(self, g.attr) for g in INPUTS}

    def vector(self) -> np.ndarray:
        """The inputs in the FMU's value-reference order (:data:`INPUTS`)."""
        return np.concatenate([getattr(self, attr) for attr in _ATTRS])


def home_inputs(params: StewartParameters) -> ControllerInputs:
    """The inputs' start values: top at home, base at the origin, reference = home."""
    return ControllerInputs(**{g.attr: g.start_values(params) for g in INPUTS})


_ATTRS = tuple(g.attr for g in INPUTS)
_FROM_PLANT = tuple((g.attr, g.source == "reference") for g in INPUTS)

# the dataclass and the table must name the same inputs in the same order (an import-time check, so a half-done edit fails at once)
if tuple(f.name for f in fields(ControllerInputs)) != _ATTRS:
    raise ImportError("model.signals: ControllerInputs' fields differ from INPUTS (same names, same order)")
