"""The signals between plant and controller, and the controller FMU's input/output layout, defined once.

:class:`PlantOutputs` is what a plant reports; :class:`ControllerInputs` is what a
controller is given at a sample instant. :data:`INPUTS` and :data:`OUTPUTS` are the FMU's
variable groups in value-reference order: FMI name (``top.p`` becomes ``top.p[1..3]``),
size, unit, description, start value, the ``ControllerInputs`` attribute (or output name)
and the C ``ModelData`` field. The variable table (:mod:`fmu.variables`, the model descriptions' source), the
C variable table (:mod:`fmu.build`), the reference controller, the master's FMU adapter
and the tests all read these tables, so adding an input is a change here (plus the C
struct member and the controller code that uses it).

Each record is one float vector with named views (:class:`SignalRecord`; :data:`PLANT_FIELDS` for the plant's, the
tables' order for the inputs and ``cosim.master.Command``): the step path moves vectors (a plant fills one, the master
copies its input part in one slice, :data:`PLANT_TO_INPUTS`), no object per field.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal, TypeVar, overload

import numpy as np

from model.parameters import StewartParameters

__all__ = [
    "INPUTS",
    "INPUT_SIZE",
    "OUTPUTS",
    "OUTPUT_SIZE",
    "PLANT_FIELDS",
    "PLANT_TO_INPUTS",
    "ControllerInputs",
    "CountSegment",
    "FlagSegment",
    "FloatSegment",
    "InputMap",
    "PlantOutputs",
    "Segment",
    "SignalGroup",
    "SignalRecord",
    "home_inputs",
    "record_layout",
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
OUTPUT_SIZE = sum(g.size for g in OUTPUTS)


PLANT_FIELDS: tuple[tuple[str, int], ...] = (
    ("t", 1),
    ("top_p", 3),
    ("top_q", 4),
    ("top_v", 3),
    ("top_omega", 3),
    ("base_p", 3),
    ("base_q", 4),
    ("base_v", 3),
    ("base_omega", 3),
    ("base_a", 3),
    ("base_omega_dot", 3),
    ("deck_wrench", 6),
    ("closure_residual", 1),
    ("energy", 1),
    ("jacobian_cond", 1),
    ("leg_lengths", 6),
    ("leg_rates", 6),
    ("end_stop", 6),
    ("end_stop_hits", 1),
)
"""The plant's outputs as one vector: (name, size) in order. The plant-sourced controller inputs (top.p ... base.omega_dot)
are one contiguous run of it in :data:`INPUTS`' order, so the master copies them in one slice; the compiled plant's
evaluation (:mod:`model.compiled_stepper`) gives the top and base poses, then the wrench to the leg rates, in this order."""


def record_layout(names_sizes: tuple[tuple[str, int], ...]) -> dict[str, slice]:
    """Each name's slice of a vector holding the named parts (name, size) one after the other."""
    out, at = {}, 0
    for name, size in names_sizes:
        out[name] = slice(at, at + size)
        at += size
    return out


class SignalRecord:
    """Named parts of one float vector (:attr:`LAYOUT`: name -> slice), read through :class:`Segment` descriptors.

    ``Record(*values, **named)`` builds the vector from the parts in layout order (a copy); :meth:`of_vector` wraps an
    existing vector without copying (what the step path does: one array a step, no per-field objects).
    """

    __slots__ = ("_v",)
    LAYOUT: ClassVar[dict[str, slice]] = {}
    SIZE: ClassVar[int] = 0

    def __init__(self, *values: object, **named: object) -> None:
        names = list(self.LAYOUT)
        if len(values) > len(names):
            raise TypeError(f"{type(self).__name__}: {len(values)} values for {len(names)} fields")
        given = dict(zip(names, values, strict=False))
        for name, value in named.items():
            if name not in self.LAYOUT:
                raise TypeError(f"{type(self).__name__}: no field {name!r}")
            if name in given:
                raise TypeError(f"{type(self).__name__}: field {name!r} given twice")
            given[name] = value
        missing = [n for n in names if n not in given and n not in self._defaults()]
        if missing:
            raise TypeError(f"{type(self).__name__}: missing field(s) {missing}")
        v = np.empty(self.SIZE)
        for name, part in self.LAYOUT.items():
            value = given[name] if name in given else self._defaults()[name]
            x = np.asarray(value, dtype=float).reshape(-1)
            if x.size != part.stop - part.start:
                raise ValueError(f"{type(self).__name__}.{name}: expected {part.stop - part.start} values, got {x.size}: {x.tolist()}")
            v[part] = x
        self._v = v

    @classmethod
    def _defaults(cls) -> dict[str, object]:
        return {}

    @classmethod
    def of_vector(cls: type[RecordT], vector: np.ndarray) -> RecordT:
        """A record on ``vector`` (float, :attr:`SIZE` numbers), not copied: its fields are views of it."""
        out = cls.__new__(cls)
        out._v = vector
        return out

    def vector(self) -> np.ndarray:
        """The record's own vector in layout order (not a copy: do not write it)."""
        return self._v

    def replace(self: RecordT, **changes: object) -> RecordT:
        """A new record (a copy of the vector) with the named fields changed."""
        return type(self)(**{name: changes.get(name, self._v[part]) for name, part in self.LAYOUT.items()})

    def __repr__(self) -> str:
        return f"{type(self).__name__}({', '.join(f'{n}={getattr(self, n)!r}' for n in self.LAYOUT)})"


RecordT = TypeVar("RecordT", bound=SignalRecord)


class Segment:
    """A field of a :class:`SignalRecord`, named by the attribute it is bound to: a view of its part of the vector
    (subclasses: a float, an int, bool flags)."""

    def __init__(self) -> None:
        self.part = slice(0)
        self.index = 0

    def __set_name__(self, owner: type[SignalRecord], name: str) -> None:
        if name not in owner.LAYOUT:
            raise TypeError(f"{owner.__name__}.{name}: not in its layout")
        self.part = owner.LAYOUT[name]
        self.index = self.part.start

    @overload
    def __get__(self, obj: None, owner: type) -> Segment: ...
    @overload
    def __get__(self, obj: SignalRecord, owner: type) -> np.ndarray: ...
    def __get__(self, obj: SignalRecord | None, owner: type) -> Segment | np.ndarray:
        return self if obj is None else obj._v[self.part]


class FloatSegment(Segment):
    """A one-number field read as a float."""

    @overload  # type: ignore[override]
    def __get__(self, obj: None, owner: type) -> Segment: ...
    @overload
    def __get__(self, obj: SignalRecord, owner: type) -> float: ...
    def __get__(self, obj: SignalRecord | None, owner: type) -> Segment | float:
        return self if obj is None else float(obj._v[self.index])


class CountSegment(Segment):
    """A one-number field read as an int."""

    @overload  # type: ignore[override]
    def __get__(self, obj: None, owner: type) -> Segment: ...
    @overload
    def __get__(self, obj: SignalRecord, owner: type) -> int: ...
    def __get__(self, obj: SignalRecord | None, owner: type) -> Segment | int:
        return self if obj is None else int(obj._v[self.index])


class FlagSegment(Segment):
    """A field of flags (stored 0 or 1) read as a new bool array."""

    def __get__(self, obj: SignalRecord | None, owner: type) -> Segment | np.ndarray:  # type: ignore[override]
        return self if obj is None else obj._v[self.part] != 0.0


class PlantOutputs(SignalRecord):
    """What a plant reports at time t. Vectors in the world frame unless stated; one vector (:data:`PLANT_FIELDS`).

    top_q and base_q are scalar-first; top_omega is in the top's body frame, base_omega and base_omega_dot
    in the base's (base_v and base_a are world);
    deck_wrench is ``[F; tau]`` exerted by the mechanism on the deck, torque about the
    base origin; end_stop marks legs beyond +-stroke now; end_stop_hits counts entries
    into an end stop since the start; closure_residual [m] is the largest loop-closure
    gap (0 on the rigid plant, whose legs are ideal); jacobian_cond the 2-norm condition number of the dimensionless
    J_T (:mod:`model.scale`).
    """

    __slots__ = ()
    LAYOUT = record_layout(PLANT_FIELDS)
    SIZE = sum(size for _, size in PLANT_FIELDS)

    t = FloatSegment()
    top_p = Segment()
    top_q = Segment()
    top_v = Segment()
    top_omega = Segment()
    base_p = Segment()
    base_q = Segment()
    base_v = Segment()
    base_omega = Segment()
    base_a = Segment()
    base_omega_dot = Segment()
    deck_wrench = Segment()
    closure_residual = FloatSegment()
    energy = FloatSegment()
    jacobian_cond = FloatSegment()
    leg_lengths = Segment()
    leg_rates = Segment()
    end_stop = FlagSegment()
    end_stop_hits = CountSegment()


class ControllerInputs(SignalRecord):
    """What a controller is given at a sample instant: one attribute per group of :data:`INPUTS`, in its order (one vector,
    the FMU's value-reference order).

    The plant's top and base pose (world, scalar-first q), the top's and the base's twist (v world,
    omega body), the base's acceleration (a world, omega_dot body) and the reference position: top_p [m], top_q, top_v [m/s],
    top_omega [rad/s], base_p [m], base_q, base_v [m/s], base_omega [rad/s], base_a [m/s^2], base_omega_dot [rad/s^2], ref_p [m].
    """

    __slots__ = ()
    LAYOUT = record_layout(tuple((g.attr, g.size) for g in INPUTS))
    SIZE = INPUT_SIZE

    top_p = Segment()
    top_q = Segment()
    top_v = Segment()
    top_omega = Segment()
    base_p = Segment()
    base_q = Segment()
    base_v = Segment()
    base_omega = Segment()
    base_a = Segment()
    base_omega_dot = Segment()
    ref_p = Segment()

    @classmethod
    def from_plant(cls, y: PlantOutputs, ref_p: np.ndarray) -> ControllerInputs:
        """The plant's outputs of the same names, and the reference."""
        v = np.empty(INPUT_SIZE)
        PLANT_TO_INPUTS.copy(y.vector(), v)
        v[PLANT_TO_INPUTS.reference] = ref_p
        return cls.of_vector(v)

    @classmethod
    def from_groups(cls, values: dict[str, np.ndarray]) -> ControllerInputs:
        """From FMI group names (``{"top.p": ..., ...}``), every group given."""
        return cls(**{g.attr: values[g.name] for g in INPUTS})

    def groups(self) -> dict[str, np.ndarray]:
        """The values by FMI group name, in the FMU's order."""
        return {g.name: getattr(self, g.attr) for g in INPUTS}


class InputMap:
    """Where the plant-sourced inputs sit in the plant's vector: one slice when they are one run in the same order
    (:data:`PLANT_FIELDS`), else an index array; ``reference`` the inputs' reference part."""

    def __init__(self) -> None:
        plant, inputs = PlantOutputs.LAYOUT, ControllerInputs.LAYOUT
        src = [i for g in INPUTS if g.source == "plant" for i in range(plant[g.attr].start, plant[g.attr].stop)]
        dst = [i for g in INPUTS if g.source == "plant" for i in range(inputs[g.attr].start, inputs[g.attr].stop)]
        ref = [i for g in INPUTS if g.source == "reference" for i in range(inputs[g.attr].start, inputs[g.attr].stop)]
        self.reference: slice | np.ndarray = _as_slice(ref)
        self.source: slice | np.ndarray = _as_slice(src)
        self.target: slice | np.ndarray = _as_slice(dst)

    def copy(self, plant_vector: np.ndarray, inputs_vector: np.ndarray) -> None:
        """Write the plant-sourced inputs of ``plant_vector`` into ``inputs_vector``."""
        inputs_vector[self.target] = plant_vector[self.source]


def _as_slice(indices: list[int]) -> slice | np.ndarray:
    if indices and indices == list(range(indices[0], indices[0] + len(indices))):
        return slice(indices[0], indices[0] + len(indices))
    return np.array(indices, dtype=np.intp)


PLANT_TO_INPUTS = InputMap()
"""The plant-sourced inputs' place in the plant's vector and in the inputs' (:class:`InputMap`)."""


def home_inputs(params: StewartParameters) -> ControllerInputs:
    """The inputs' start values: top at home, base at the origin, reference = home."""
    return ControllerInputs(**{g.attr: g.start_values(params) for g in INPUTS})


# the records and their tables must name the same fields (an import-time check, so a half-done edit fails at once)
for _record in (PlantOutputs, ControllerInputs):
    if sorted(n for n, x in vars(_record).items() if isinstance(x, Segment)) != sorted(_record.LAYOUT):
        raise ImportError(f"model.signals: {_record.__name__}'s fields differ from its table (same names)")
