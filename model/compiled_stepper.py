"""The multibody plant's integration loop compiled: ``model/cpp/stepper.cpp`` against the installed Pinocchio.

Why: a 10 ms step of :class:`model.multibody.MultibodyPlant` is four ``constraintDynamics`` solves
(~34 us each, in C++ as from Python) and, in Python, ~100 small numpy/Pinocchio calls around them
(~500 of the ~640 us a step costs there). The C++ loop runs the same stages, prescribed base,
payload ramp and Baumgarte closures on the same Pinocchio model (serialised from Python, never
rebuilt), and computes what ``outputs()`` needs from its solve (deck wrench, closure gap, energy,
cond(J_T)); the base motion stays in Python, evaluated in batches (:meth:`MultibodyPlant._prefetch`).
``tests/test_compiled_stepper.py`` holds it to the Python loop step by step.

Build: on first use, with the system C++ compiler (``$CXX``, else ``c++``/``g++``/``clang++``), the
headers and libraries of the ``pin`` wheel (``cmeel.prefix``) and Eigen's headers (``cmeel-eigen``);
about 1.5 minutes and 2.5 GB of memory, once. The library is cached in ``build/compiled/`` under a hash
of the source, the compile command and the Pinocchio version, written atomically.
:func:`load_library` raises :class:`CompiledStepperError` (why, and the compiler's output)
when it cannot be built; the plant then falls back to its Python loop with a warning.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
from functools import cache
from pathlib import Path

import numpy as np
import pinocchio as pin

from model.plant import PlantDivergedError

__all__ = ["BUILD_DIR", "NODE_SIZE", "SOURCE", "CompiledStepper", "CompiledStepperError", "load_library"]

SOURCE = Path(__file__).with_name("cpp") / "stepper.cpp"
BUILD_DIR = Path(__file__).resolve().parents[1] / "build" / "compiled"
NODE_SIZE = 20
"""numbers per base node row: p[3], q[4] (scalar first), v[3], omega[3], a[3], alpha[3] (world), payload share."""
_DEFINES = ("-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30", "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
            "-DBOOST_FUSION_INVOKE_MAX_ARITY=12", "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", "-DNDEBUG")
"""Pinocchio's interface definitions (its CMake config's INTERFACE_COMPILE_DEFINITIONS) and NDEBUG (asserts off)."""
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
    candidates = [os.environ["CXX"]] if os.environ.get("CXX") else ["c++", "g++", "clang++"]
    for name in candidates:
        if shutil.which(name):
            return name
    raise CompiledStepperError(f"no C++ compiler found (tried {', '.join(candidates)}): install g++, or set CXX")


def _command(output: Path) -> list[str]:
    prefix = _prefix()
    include, eigen, lib = prefix / "include", prefix / "include" / "eigen3", prefix / "lib"
    for path, what in ((include / "pinocchio", "Pinocchio's headers"), (eigen / "Eigen", "Eigen's headers (pip package cmeel-eigen)")):
        if not path.is_dir():
            raise CompiledStepperError(f"{what} not found at {path}")
    return [_compiler(), "-std=c++17", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-Wno-deprecated-declarations", *_DEFINES,
            f"-I{include}", f"-I{eigen}",
            str(SOURCE), "-o", str(output), f"-L{lib}", "-lpinocchio_default", "-lboost_serialization", f"-Wl,-rpath,{lib}"]


def load_library() -> ctypes.CDLL:
    """The compiled stepper, built on first use (cached by a hash of source, command and Pinocchio version).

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
    partial = library.with_name(f".{library.name}.{os.getpid()}.tmp")
    print(f"compiling the multibody stepper ({SOURCE.name} -> {library}; once, about 1.5 minutes)...", file=sys.stderr, flush=True)
    try:
        BUILD_DIR.mkdir(parents=True, exist_ok=True)
        result = subprocess.run(_command(partial), capture_output=True, text=True, check=False)
        if result.returncode == 0:
            os.replace(partial, library)  # atomic: a concurrent build or reader never sees half a library
            for stale in BUILD_DIR.glob("stepper-*.so"):  # builds of earlier sources (a loaded one survives its unlink)
                if stale != library:
                    stale.unlink(missing_ok=True)
    except OSError as exc:  # an unwritable build folder, a compiler that cannot run
        raise CompiledStepperError(f"building {library} failed: {exc}") from None
    if result.returncode != 0:
        partial.unlink(missing_ok=True)
        errors = [line for line in result.stderr.splitlines() if "error" in line][:20]
        detail = "\n".join(errors or [result.stderr[-4000:]])
        raise CompiledStepperError(f"compiling {SOURCE} failed ({' '.join(_command(partial))}):\n{detail}")


@cache
def _load() -> ctypes.CDLL:
    probe = _command(Path("OUT"))
    digest = hashlib.sha256(SOURCE.read_bytes() + " ".join(probe).encode() + pin.__version__.encode()).hexdigest()[:16]
    library = BUILD_DIR / f"stepper-{digest}.so"
    if not library.is_file():
        _compile(library)
    try:
        lib = ctypes.CDLL(str(library))
    except OSError as exc:
        raise CompiledStepperError(f"loading {library} failed: {exc}") from None
    dp, ip, vp, cp = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_long), ctypes.c_void_p, ctypes.c_char_p
    i, d = ctypes.c_int, ctypes.c_double
    lib.stepper_create.argtypes = [cp, i, ip, dp, d, d, ctypes.c_long, ctypes.c_long, dp, dp, cp, i]
    lib.stepper_create.restype = vp
    lib.stepper_destroy.argtypes = [vp]
    lib.stepper_destroy.restype = None
    lib.stepper_set_method.argtypes = [vp, i, dp, dp, i]
    lib.stepper_dimensions.argtypes = [vp, ctypes.POINTER(i), ctypes.POINTER(i), ctypes.POINTER(i)]
    # per-step calls take buffer addresses (plain ints): numpy's ctypes conversions cost ~3-5 us per array
    lib.stepper_evaluate.argtypes = [vp, vp, vp, vp, vp, vp, vp, vp, cp, i]
    lib.stepper_step.argtypes = [vp, vp, vp, vp, vp, d, vp, cp, i]
    return lib


def _ptr(a: np.ndarray) -> ctypes._Pointer:
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


class CompiledStepper:
    """One Pinocchio model of the mechanism with its constraints, on the C++ side.

    ``closures``: per 3D closure, (joint 1, placement 1, joint 2, placement 2) as in ``pin.RigidConstraintModel``;
    the base's 6D constraint (to the world, LOCAL) comes first, as in :class:`model.multibody._Mechanism`.
    ``payload``: the top's dynamic parameters at payload share 0 and per unit share (``bare + k share``).
    ``anchors``: base anchors b_i (base frame) and top anchors a_i (top frame), 6 x 3 each, for cond(J_T).
    ``tableau``: (A, b) of an explicit Runge-Kutta method, or None for semi-implicit Euler.
    """

    def __init__(self, model: pin.Model, closures: list[tuple[int, pin.SE3, int, pin.SE3]], baumgarte: tuple[float, float],
                 base_joint: int, top_joint: int, payload: tuple[np.ndarray, np.ndarray], anchors: tuple[np.ndarray, np.ndarray],
                 tableau: tuple[np.ndarray, np.ndarray] | None) -> None:
        self._lib = load_library()
        joints = np.array([j for c in closures for j in (c[0], c[2])], dtype=np.int64)
        placements = np.array([x for c in closures for x in (*pin.SE3ToXYZQUAT(c[1]), *pin.SE3ToXYZQUAT(c[3]))], dtype=float)
        pay = np.ascontiguousarray(np.concatenate(payload), dtype=float)
        anchor_array = np.ascontiguousarray(np.concatenate([np.asarray(a, dtype=float).reshape(6, 3) for a in anchors]))
        err = ctypes.create_string_buffer(_ERR_LEN)
        joint_ptr = joints.ctypes.data_as(ctypes.POINTER(ctypes.c_long))
        handle = self._lib.stepper_create(model.saveToString().encode(), len(closures), joint_ptr,
                                          _ptr(placements), float(baumgarte[0]), float(baumgarte[1]), base_joint, top_joint, _ptr(pay),
                                          _ptr(anchor_array), err, _ERR_LEN)
        if not handle:
            raise CompiledStepperError(err.value.decode())
        self._handle = handle
        if tableau is None:
            self._lib.stepper_set_method(handle, 1, _ptr(np.zeros(1)), _ptr(np.ones(1)), 1)
            self.stages = 1
        else:
            A, b = (np.ascontiguousarray(x, dtype=float) for x in tableau)
            self._lib.stepper_set_method(handle, len(b), _ptr(A), _ptr(b), 0)
            self.stages = len(b)
        nq, nv, rows = ctypes.c_int(), ctypes.c_int(), ctypes.c_int()
        self._lib.stepper_dimensions(handle, ctypes.byref(nq), ctypes.byref(nv), ctypes.byref(rows))
        self.nq, self.nv, self.n_rows = nq.value, nv.value, rows.value
        self._err = err
        # persistent buffers at fixed addresses: inputs are copied in (~0.5 us each), results copied out
        self._q, self._v, self._embedded, self._damping, self._a = np.zeros(self.nq), *(np.zeros(self.nv) for _ in range(4))
        self._nodes = np.zeros((self.stages + 1) * NODE_SIZE)
        self._out = np.zeros(12)
        self._loaded: tuple[np.ndarray | None, np.ndarray | None] = (None, None)
        self._addr = {name: getattr(self, name).ctypes.data for name in ("_q", "_v", "_embedded", "_damping", "_a", "_nodes", "_out")}

    def __del__(self) -> None:
        handle = getattr(self, "_handle", None)
        if handle:
            self._lib.stepper_destroy(handle)
            self._handle = None

    def evaluate(self, q: np.ndarray, v: np.ndarray, embedded: np.ndarray, damping: np.ndarray, node: np.ndarray) -> np.ndarray:
        """What outputs() needs, from one solve at (node, q, v): ``[deck wrench (6, world: force, torque about the base origin),
        largest closure gap [m], energy [J], cond(J_T), world velocity of the top centre (3)]``; :attr:`accelerations` too."""
        a = self._addr
        self._load(q, v, embedded, damping)
        self._nodes[:NODE_SIZE] = node
        status = self._lib.stepper_evaluate(self._handle, a["_q"], a["_v"], a["_embedded"], a["_damping"], a["_nodes"], a["_a"], a["_out"],
                                            self._err, _ERR_LEN)
        if status != 0:
            raise RuntimeError(self._err.value.decode())
        return self._out.copy()

    @property
    def accelerations(self) -> np.ndarray:
        """Joint accelerations of the last :meth:`evaluate`."""
        return self._a.copy()

    def step(self, q: np.ndarray, v: np.ndarray, embedded: np.ndarray, damping: np.ndarray, h: float, nodes: np.ndarray) -> None:
        """One substep of length h from (q, v), in place; ``nodes``: the base rows of its stages, then the end row."""
        a = self._addr
        self._load(q, v, embedded, damping)
        self._nodes[:] = nodes
        status = self._lib.stepper_step(self._handle, a["_q"], a["_v"], a["_embedded"], a["_damping"], h, a["_nodes"], self._err, _ERR_LEN)
        if status == -2:
            raise PlantDivergedError(self._err.value.decode())
        if status != 0:
            raise RuntimeError(self._err.value.decode())
        q[:] = self._q
        v[:] = self._v

    def _load(self, q: np.ndarray, v: np.ndarray, embedded: np.ndarray, damping: np.ndarray) -> None:
        self._q[:] = q
        self._v[:] = v
        # the joint-force arrays are new objects when they change (never rewritten in place by the plant): copy only then
        if embedded is not self._loaded[0]:
            self._embedded[:] = embedded
        if damping is not self._loaded[1]:
            self._damping[:] = damping
        self._loaded = (embedded, damping)
