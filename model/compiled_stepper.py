"""The multibody plant's integration loop compiled: ``model/cpp/stepper.cpp`` (with the files it includes) against the
installed Pinocchio.

Why: a communication step of :class:`model.multibody.MultibodyPlant` is a few ``constraintDynamics`` solves (one per
Runge-Kutta stage) and, in the Python reference loop, many small numpy/Pinocchio calls around them that cost more than
their arithmetic. The C++ loop runs a whole communication step in one call (:meth:`CompiledStepper.advance`): the same
:class:`model.integrators.Tableau`, prescribed base (:mod:`model.mechanism`: the fixed model in the base frame and the
moving frame's generalised force from the full model), payload ramp and Baumgarte closures on the same two Pinocchio
models (serialised from Python, never rebuilt), then one evaluation at the step's end that gives what ``outputs()``
reports (pose and twist of the top, base pose, deck wrench, closure gap, energy, cond(J_T)) and is reused as the next
step's first stage. The base motion's rows come from Python (:class:`model.base_nodes.NodeGrid`, keyed by step) or, for
the paper's waves, from the C++ side (``stepper_base.hpp``, :mod:`model.compiled_run`).
``tests/test_compiled_stepper.py`` holds it to the Python loop step by step; the cost figures are
``python -m model.bench``'s.

Build: on first use, with the system C++ compiler (``$CXX``, else ``c++``/``g++``/``clang++``), the headers and libraries
of the ``pin`` wheel (``cmeel.prefix``) and Eigen's headers (``cmeel-eigen``); about 2.5 minutes and 4.2 GB of memory,
once per machine, into the project's artefact cache (:mod:`model.artefacts`: ``$STEWART_CACHE_DIR/stepper/``, else the
user cache folder) under a hash of the source, the compiler's ``--version``, the flags, the wheels' versions and the CPU
(``-march=native``), no paths; concurrent processes compile it once (the others wait), written atomically.
:func:`load_library` raises :class:`CompiledStepperError` (why, and the compiler's output) when it cannot be built; the
plant then falls back to its Python loop with a warning. :mod:`model.compiled_run` steps it with the state in place.
"""

from __future__ import annotations

import ctypes
import platform
import subprocess
import sys
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from model.artefacts import ArtefactError, cached_artefact, compiler_identity, cpu_identity, find_compiler, package_versions
from model.base_nodes import NODE_SIZE
from model.integrators import Tableau
from model.mechanism import Mechanism
from model.plant import PlantDivergedError

if TYPE_CHECKING:
    from _ctypes import CFuncPtr  # the type of a ctypes foreign function (ctypes' own alias is private)

__all__ = [
    "COND",
    "ENERGY",
    "GAP",
    "INCLUDED",
    "NODE_SIZE",
    "ON_STOP",
    "OUTPUT_SIZE",
    "PAST_STOP",
    "POSE",
    "SOURCE",
    "WRENCH",
    "CompiledStepper",
    "CompiledStepperError",
    "StepperLibrary",
    "load_library",
]

SOURCE = Path(__file__).with_name("cpp") / "stepper.cpp"
"""the library's one translation unit; it includes :data:`INCLUDED` (beside it) and nothing else of the project's."""
INCLUDED = ("stepper_loop.hpp", "stepper_base.hpp", "stepper_blocks.hpp", "stepper_cholesky.hpp", "stepper_rnea.hpp", "stepper_timing.hpp")
"""the files ``stepper.cpp`` includes: the loop, the waves' base motion, the mass matrix's blocks, the in-place Cholesky
solves, the deck wrench's second RNEA, the timing harness (their bytes key the library too)."""
OUTPUT_SIZE = 29
"""numbers of one evaluation (:meth:`CompiledStepper.evaluate`) before the actuators' lengths and rates."""
POSE = (slice(0, 3), slice(3, 7), slice(7, 10), slice(10, 13), slice(13, 16), slice(16, 20))
"""where an evaluation holds top p, top q, top v, top omega, base p, base q (:class:`model.signals.PlantOutputs`' order)."""
PAST_STOP, ON_STOP = 1, 2
"""flags of :meth:`CompiledStepper.advance`: an actuator passed its stop after some substep; one came within the tolerance."""
WRENCH, GAP, ENERGY, COND = slice(20, 26), 26, 27, 28
"""where it holds the deck wrench, the largest closure gap, the energy and cond(J_T); the actuators' lengths and rates follow."""
_DEFINES = (
    "-DBOOST_MPL_LIMIT_LIST_SIZE=30",
    "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
    "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
    "-DBOOST_FUSION_INVOKE_MAX_ARITY=12",
    "-DNDEBUG",
)
"""Pinocchio's interface definitions (its CMake config's INTERFACE_COMPILE_DEFINITIONS) and NDEBUG (asserts off).

Without ``PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION``: constraintDynamics and the rest are compiled here from the headers,
for this machine's CPU (``-O3 -march=native``), instead of linked from the wheel's generic x86-64 build; a 10 ms step costs
5-8 % less (``python -m model.bench``) for ~60 s more of the one-time compile and 4.2 GB instead of 2.5 GB of memory."""
_ERR_LEN = 1024


class CompiledStepperError(RuntimeError):
    """The compiled stepper cannot be built or loaded here (no C++ compiler, headers missing, compile error)."""


def _prefix() -> Path:
    """The ``cmeel.prefix`` folder of the installed ``pin`` wheel (headers and libraries)."""
    for parent in Path(pin.__file__).resolve().parents:
        if parent.name == "cmeel.prefix":
            return parent
    raise CompiledStepperError(f"pinocchio at {pin.__file__} is not from the pin wheel (no cmeel.prefix above it)")


def _compiler() -> str:
    found, candidates = find_compiler("CXX", ("c++", "g++", "clang++"))
    if found is None:
        raise CompiledStepperError(f"no C++ compiler found (tried {', '.join(candidates)}): install g++, or set CXX")
    return found


_FLAGS = ("-std=c++17", "-O3", "-march=native", "-fPIC", "-shared", "-fvisibility=hidden", "-Wno-deprecated-declarations", *_DEFINES)
_LIBS = ("-lpinocchio_default", "-lboost_serialization")
_PACKAGES = ("pin", "cmeel-eigen", "cmeel-boost")
"""the wheels whose headers (``cmeel.prefix/include``) and libraries the library is compiled against: their versions key it."""


def _command(output: Path) -> list[str]:
    prefix = _prefix()
    include, eigen, lib = prefix / "include", prefix / "include" / "eigen3", prefix / "lib"
    for path, what in ((include / "pinocchio", "Pinocchio's headers"), (eigen / "Eigen", "Eigen's headers (pip package cmeel-eigen)")):
        if not path.is_dir():
            raise CompiledStepperError(f"{what} not found at {path}")
    # the rpath is a fallback only: ``import pinocchio`` has loaded these libraries (matched by soname) before the stepper
    return [_compiler(), *_FLAGS, f"-I{include}", f"-I{eigen}", str(SOURCE), "-o", str(output), f"-L{lib}", *_LIBS, f"-Wl,-rpath,{lib}"]


def _key_parts() -> list[bytes | str]:
    """What the library's bytes depend on, without a path: a moved checkout or another venv with the same wheels shares it."""
    return [
        SOURCE.read_bytes(),
        *(SOURCE.with_name(name).read_bytes() for name in INCLUDED),
        compiler_identity(_compiler()),
        " ".join(_FLAGS + _LIBS),
        package_versions(*_PACKAGES),
        pin.__version__,
        f"{sys.platform} {platform.machine()}",
        cpu_identity(),  # -march=native
    ]


class StepperLibrary(ctypes.CDLL):
    """The compiled stepper's shared library with its functions declared (argument types: :func:`load_library`); ctypes
    still looks each up on first use, so an instance attribute can stand in for one (``python -m model.bench`` times
    ``stepper_step`` that way)."""

    stepper_create: CFuncPtr
    stepper_destroy: CFuncPtr
    stepper_set_method: CFuncPtr
    stepper_dimensions: CFuncPtr
    stepper_set_actuators: CFuncPtr
    stepper_evaluate: CFuncPtr
    stepper_advance: CFuncPtr
    stepper_set_stops: CFuncPtr
    stepper_bind: CFuncPtr
    stepper_step: CFuncPtr
    stepper_eval: CFuncPtr
    stepper_time_parts: CFuncPtr
    stepper_mass_blocks: CFuncPtr


def load_library() -> StepperLibrary:
    """The compiled stepper, built on first use (in the artefact cache, keyed by source, compiler, flags, wheels and CPU).

    A failure is remembered for the process too: plants made after it fall back at once instead of compiling again.
    """
    global _FAILURE
    if _FAILURE is not None:
        raise _FAILURE
    try:
        return _load()
    except CompiledStepperError as exc:
        _FAILURE = exc
        raise


_FAILURE: CompiledStepperError | None = None


def _compile(library: Path) -> None:
    """Compile :data:`SOURCE` to ``library`` (the artefact cache's temporary name); a failure leaves no file."""
    message = f"compiling the multibody stepper ({SOURCE.name} into the artefact cache {library.parent}; once, about 2.5 minutes)..."
    print(message, file=sys.stderr, flush=True)
    command = _command(library)
    try:
        library.parent.mkdir(parents=True, exist_ok=True)
        result = subprocess.run(command, capture_output=True, text=True, check=False)
    except OSError as exc:  # an unwritable folder, a compiler that cannot run
        library.unlink(missing_ok=True)
        raise CompiledStepperError(f"building {library} failed: {exc}") from None
    if result.returncode != 0:
        library.unlink(missing_ok=True)
        errors = [line for line in result.stderr.splitlines() if "error" in line][:20]
        detail = "\n".join(errors or [result.stderr[-4000:]])
        raise CompiledStepperError(f"compiling {SOURCE} failed ({' '.join(command)}):\n{detail}")


@cache
def _load() -> StepperLibrary:
    try:
        library = cached_artefact("stepper", _key_parts(), _compile, ".so")
    except ArtefactError as exc:  # an unwritable cache folder: the plant falls back to its Python loop
        raise CompiledStepperError(str(exc)) from None
    try:
        lib = StepperLibrary(str(library))
    except OSError as exc:
        raise CompiledStepperError(f"loading {library} failed: {exc}") from None
    dp, ip, vp, cp = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_long), ctypes.c_void_p, ctypes.c_char_p
    i, d = ctypes.c_int, ctypes.c_double
    lib.stepper_create.argtypes, lib.stepper_create.restype = [cp, cp, i, ip, dp, d, d, ctypes.c_long, d, dp, dp, cp, i], vp
    lib.stepper_destroy.argtypes, lib.stepper_destroy.restype = [vp], None
    lib.stepper_set_method.argtypes = [vp, i, dp, dp]
    lib.stepper_dimensions.argtypes = [vp, *[ctypes.POINTER(i)] * 4]
    # per-step calls take buffer addresses (plain ints): numpy's ctypes conversions cost ~3-5 us per array
    lib.stepper_set_actuators.argtypes = [vp, i, ip, ip, dp, dp]
    lib.stepper_evaluate.argtypes = [vp, vp, vp, vp, vp, vp, cp, i]
    lib.stepper_advance.argtypes = [vp, vp, vp, vp, d, i, vp, vp, vp, vp, vp, vp, cp, i]
    lib.stepper_set_stops.argtypes = [vp, i, dp, d, d]
    lib.stepper_bind.argtypes = [vp, *[vp] * 9]
    lib.stepper_step.argtypes = [vp, d, i, cp, i]
    lib.stepper_eval.argtypes = [vp, cp, i]
    lib.stepper_time_parts.argtypes = [vp, i, dp, cp, i]
    # model.compiled_run's in-place step (declared here, before anything wraps them): one argument a step besides the handle
    lib.stepper_bind_run.argtypes, lib.stepper_bind_batch.argtypes = [vp, vp, vp, vp, i, i, i, vp, cp, i], [vp, vp, vp, vp, d, i]
    lib.stepper_run.argtypes, lib.stepper_run_at.argtypes = [vp, i], [vp, ctypes.c_long]
    lib.stepper_bind_waves.argtypes = [vp, vp, i, i, d, d, d, i, vp, i, cp, i]
    lib.stepper_wave_rows.argtypes, lib.stepper_wave_rows.restype = [vp, ctypes.c_long, vp, vp], d
    lib.stepper_mass_blocks.argtypes = [i, vp, vp, vp, i, vp, vp, i]  # model.mass_blocks
    return lib


def _ptr(a: np.ndarray) -> ctypes._Pointer:
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def _long_ptr(a: np.ndarray) -> ctypes._Pointer:
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_long))


class CompiledStepper:
    """One :class:`model.mechanism.Mechanism` (its fixed and full models, its closures) on the C++ side.

    ``method``: the explicit Runge-Kutta tableau (:class:`model.integrators.Tableau`) of every substep.
    ``anchors``: base anchors b_i (base frame) and top anchors a_i (top frame), 6 x 3 each, for cond(J_T).
    ``actuators``: the actuated joints (configuration indices, velocity indices, length offsets [m], viscous damping
    [N s/m]): each takes the force f_i - c_i dq_i/dt and has the length offset_i + q_i; none (legs locked) when None.
    ``stops``: (home lengths [m], stroke [m], contact tolerance [m]) of the actuators, for :meth:`advance`'s flags.
    """

    def __init__(
        self,
        mechanism: Mechanism,
        baumgarte: tuple[float, float],
        method: Tableau,
        anchors: tuple[np.ndarray, np.ndarray],
        actuators: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | float] | None = None,
        stops: tuple[np.ndarray, float, float] | None = None,
    ) -> None:
        self._lib = load_library()
        closures = mechanism.closures
        joints = np.array([j for c in closures for j in (c[0], c[2])], dtype=np.int64)
        placements = np.array([x for c in closures for x in (*pin.SE3ToXYZQUAT(c[1]), *pin.SE3ToXYZQUAT(c[3]))], dtype=float)
        pay = np.ascontiguousarray(np.concatenate(mechanism.payload), dtype=float)
        anchor_array = np.ascontiguousarray(np.concatenate([np.asarray(a, dtype=float).reshape(6, 3) for a in anchors]))
        err = ctypes.create_string_buffer(_ERR_LEN)
        handle = self._lib.stepper_create(
            mechanism.fixed.saveToString().encode(),
            mechanism.full.saveToString().encode(),
            len(closures),
            _long_ptr(joints),
            _ptr(placements),
            float(baumgarte[0]),
            float(baumgarte[1]),
            mechanism.top_joint,
            float(mechanism.gravity),
            _ptr(pay),
            _ptr(anchor_array),
            err,
            _ERR_LEN,
        )
        if not handle:
            raise CompiledStepperError(err.value.decode())
        self._handle = handle
        A, b = (np.ascontiguousarray(x, dtype=float) for x in (method.A, method.b))
        self._lib.stepper_set_method(handle, method.stages, _ptr(A), _ptr(b))
        self.stages = method.stages
        q_idx, v_idx, offsets, damping = actuators if actuators is not None else (np.zeros(0, dtype=np.int64),) * 2 + (np.zeros(0),) * 2
        q_idx, v_idx = (np.ascontiguousarray(x, dtype=np.int64) for x in (q_idx, v_idx))
        offsets, damping = (np.ascontiguousarray(np.broadcast_to(x, q_idx.shape), dtype=float) for x in (offsets, damping))
        self._lib.stepper_set_actuators(handle, q_idx.size, _long_ptr(q_idx), _long_ptr(v_idx), _ptr(offsets), _ptr(damping))
        self.n_actuators = q_idx.size
        nq, nv, rows, n_out = (ctypes.c_int() for _ in range(4))
        self._lib.stepper_dimensions(handle, ctypes.byref(nq), ctypes.byref(nv), ctypes.byref(rows), ctypes.byref(n_out))
        if n_out.value != OUTPUT_SIZE + 2 * self.n_actuators:  # a library of another source: refuse rather than misread it
            raise CompiledStepperError(
                f"the compiled stepper gives {n_out.value} outputs, this module reads {OUTPUT_SIZE + 2 * self.n_actuators}: rebuild it"
            )
        self.nq, self.nv, self.n_rows = nq.value, nv.value, rows.value
        self._err = err
        # persistent buffers at fixed addresses, bound once (stepper_bind); the state's are its input and its output
        # (stepper_advance reads them before it writes them), so the state stays in place between run() calls
        self._q, self._v = self._q_end, self._v_end = np.zeros(self.nq), np.zeros(self.nv)
        self._forces, self._out = np.zeros(self.n_actuators), np.zeros(n_out.value)
        self._flags = np.zeros(1, dtype=np.int32)
        self._loaded_forces: np.ndarray | None = None
        self._resize(1)
        if stops is not None:
            home, stroke, tolerance = stops
            home = np.ascontiguousarray(home, dtype=float)
            self._lib.stepper_set_stops(handle, home.size, _ptr(home), float(stroke), float(tolerance))

    def _resize(self, n: int) -> None:
        """Node and length buffers for steps of n substeps, bound with the others."""
        self._n = n
        self._nodes = np.zeros(n * (self.stages + 1) * NODE_SIZE)
        self._lengths = np.zeros((n, self.n_actuators))
        buffers = (self._q, self._v, self._forces, self._nodes, self._q_end, self._v_end, self._lengths, self._out, self._flags)
        self._lib.stepper_bind(self._handle, *(x.ctypes.data for x in buffers))
        self._node_rows = self._nodes.reshape(n * (self.stages + 1), NODE_SIZE)
        self._lengths_view, self._out_view = self._lengths.view(), self._out.view()  # what advance() hands out, read-only
        for x in (self._lengths_view, self._out_view):
            x.setflags(write=False)

    def __del__(self) -> None:
        handle = getattr(self, "_handle", None)
        if handle:
            self._lib.stepper_destroy(handle)
            self._handle = None

    def evaluate(self, q: np.ndarray, v: np.ndarray, forces: np.ndarray, node: np.ndarray) -> np.ndarray:
        """What outputs() needs, from one solve at (node, q, v) with the actuator forces: :data:`OUTPUT_SIZE` numbers, world
        frame unless stated, top centre p (3), top q (4, scalar first), top centre velocity (3), top omega (3, body), base
        p (3), base q (4, scalar first), deck wrench (6: force, torque about the base origin), largest closure gap [m],
        energy [J], cond(J_T); then the actuator lengths [m] and rates [m/s]. A new array."""
        self._load(q, v, forces)
        self._nodes[:NODE_SIZE] = node
        if self._lib.stepper_eval(self._handle, self._err, _ERR_LEN) != 0:
            raise RuntimeError(self._err.value.decode())
        return self._out.copy()

    def advance(
        self, q: np.ndarray, v: np.ndarray, forces: np.ndarray, h: float, n: int, nodes: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
        """One communication step with the actuator forces held: n substeps of length h from (q, v), then :meth:`evaluate`
        at its end (one call).

        ``nodes``: per substep, the base rows of its stages then its end row. Returns (the inputs are not written) the end
        configuration and velocity (new arrays), the actuator lengths after each substep (n x actuators) and the end's
        outputs as :meth:`evaluate` gives them (the next step's first stage reuses that solve) -- these two are the
        stepper's own buffers, read-only views valid until its next call (no copy a step) -- and the stop flags: 1 when
        an actuator passed its stop after some substep, 2 when one came within the tolerance of it. Raises
        :class:`model.plant.PlantDivergedError` when the state becomes non-finite.
        """
        if n != self._n:
            self._resize(n)
        rows = self._node_rows
        if nodes.shape != rows.shape:  # the C++ side reads exactly n (stages + 1) rows
            if nodes.size != rows.size:
                raise ValueError(f"nodes: expected {n} x {self.stages + 1} rows of {NODE_SIZE} numbers, got {nodes.size} numbers")
            nodes = nodes.reshape(rows.shape)
        self._q[:] = q
        self._v[:] = v
        if forces is not self._loaded_forces:  # the plant's force array is a new object when it changes (never rewritten in place)
            self._forces[:] = forces
            self._loaded_forces = forces
        rows[:] = nodes
        status = self._lib.stepper_step(self._handle, h, n, self._err, _ERR_LEN)
        if status:
            if status == -2:
                raise PlantDivergedError(self._err.value.decode())
            raise RuntimeError(self._err.value.decode())
        return self._q_end.copy(), self._v_end.copy(), self._lengths_view, self._out_view, self._flags.item()

    def time_parts(self, q: np.ndarray, v: np.ndarray, forces: np.ndarray, nodes: np.ndarray, repeat: int = 2000) -> dict[str, float]:
        """[us] per call, measured inside the library at (q, v, forces) and the first node of ``nodes`` (one substep's rows):
        the pieces of a dynamics evaluation, the Python reference's route (rnea_fixed and constraintDynamics) and the one
        this loop takes (the reduced system by hand), an evaluation and a substep (``stepper_time_parts``)."""
        self._load(q, v, forces)
        self._nodes[: nodes.size] = nodes.reshape(-1)
        ns = np.zeros(6)
        if self._lib.stepper_time_parts(self._handle, repeat, _ptr(ns), self._err, _ERR_LEN) != 0:
            raise RuntimeError(self._err.value.decode())
        names = ("constraintDynamics", "frame force", "reference derivative", "derivative", "evaluate", "substep")
        return dict(zip(names, (ns / 1e3).tolist(), strict=True))

    def limit(self, parts: dict[str, float], substeps: int) -> tuple[int, float]:
        """(derivatives, [us]) the least a communication step of ``substeps`` substeps costs in this formulation, from
        :meth:`time_parts`' figures: its dynamics solves (every stage of every substep, less the first, which reuses the
        last evaluation) and its end evaluation, nothing else (no integration, no Python, no call overhead)."""
        derivatives = self.stages * substeps - 1
        return derivatives, derivatives * parts["derivative"] + parts["evaluate"]

    def _load(self, q: np.ndarray, v: np.ndarray, forces: np.ndarray) -> None:
        self._q[:] = q
        self._v[:] = v
        if forces is not self._loaded_forces:  # the plant's force array is a new object when it changes (never rewritten in place)
            self._forces[:] = forces
            self._loaded_forces = forces
