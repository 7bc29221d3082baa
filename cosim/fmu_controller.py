"""The controller as an FMI 2.0 co-simulation FMU, driven through fmpy's ``FMU2Slave``.

:class:`FMUController` implements the master's :class:`cosim.master.Controller` interface
for any FMU with the controller's variable names (DESIGN.md "Conventions"), so another
controller FMU with the same interface drops in. FMI status codes above warning become
:class:`cosim.master.ControllerError` with the FMU's last log messages attached.
"""

from __future__ import annotations

import ctypes
import functools
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple, NoReturn, cast

import numpy as np

from cosim.fmu_check import FmuFileError
from cosim.fmu_log import LOG_ROUTER, formatted
from cosim.fmu_unpacked import UnpackedFMU
from cosim.master import Command, CommunicationStepError, ControllerError, advance
from model.signals import INPUTS, OUTPUTS, ControllerInputs

if TYPE_CHECKING:  # fmpy is imported where it is used (a module that only names FMUController needs no fmpy)
    from fmpy.fmi2 import FMU2Slave

__all__ = ["INPUT_LAYOUT", "FMUController", "FmiStepCalls"]


# FMU variable groups (model.signals, DESIGN.md "Conventions"): base name -> number of elements; inputs in the order of
# ControllerInputs.vector(); of the outputs the leg forces are required, the others used if present
INPUT_LAYOUT: tuple[tuple[str, int], ...] = tuple((g.name, g.size) for g in INPUTS)
_STEP_FUNCTIONS = ("fmi2SetReal", "fmi2GetReal", "fmi2DoStep")


class FmiStepCalls(NamedTuple):
    """A live FMU instance's per-step calls for a compiled loop: the instance, the addresses of its ``fmi2SetReal``,
    ``fmi2GetReal`` and ``fmi2DoStep``, the inputs' and outputs' value references and value arrays (ctypes arrays the
    controller owns), where each output goes in the command's vector, and that vector before they are placed (NaN)."""

    component: int
    set_real: int
    get_real: int
    do_step: int
    in_vr: ctypes.Array
    in_values: ctypes.Array
    out_vr: ctypes.Array
    out_values: ctypes.Array
    out_places: np.ndarray
    command_fill: np.ndarray


class FMUController:
    """An FMI 2.0 co-simulation FMU driven through fmpy's ``FMU2Slave``.

    Known only by variable names: the inputs of :data:`model.signals.INPUTS` (``top.p[1..3]``,
    ...); output ``f[1..6]`` and, if present, ``u_F[1..3]``, ``u_tau[1..3]``. ``parameters`` sets
    parameter start values by name before initialisation. Each step's values go through preallocated
    ctypes arrays on the FMU's own ``fmi2SetReal``/``fmi2GetReal``/``fmi2DoStep`` (found by fmpy's
    loader, called without fmpy's wrapper; the status checked here).
    Any status above warning becomes a :class:`ControllerError` carrying the FMU's log.
    """

    def __init__(
        self,
        path: str | Path,
        parameters: dict[str, float | bool] | None = None,
        instance_name: str = "controller",
        unpacked: UnpackedFMU | None = None,
    ) -> None:
        self.path = Path(path)
        self.parameters = dict(parameters or {})
        # an UnpackedFMU handed in is shared (its owner closes it); otherwise this controller unpacks the FMU for itself
        self._own = unpacked is None
        self._unpacked = unpacked = UnpackedFMU(self.path) if unpacked is None else unpacked
        problems = unpacked.check(self.parameters)
        if problems:
            if self._own:
                unpacked.close()
            raise FmuFileError(problems)
        self.model_description = unpacked.model_description
        self._variables = unpacked.variables
        self._model_identifier = unpacked.model_identifier
        self._unzipdir = unpacked.unzipdir
        self._instance_name = LOG_ROUTER.unique_name(instance_name)
        self._fmu: FMU2Slave | None = None  # the live instance, between start() and close()
        # the FMU's library loaded without an instance (after probe()): start() instantiates on it, not loading it again
        # (fmpy's loader binds every FMI function in Python: tens of milliseconds a run); close() unloads it
        self._loaded: FMU2Slave | None = None
        self.log: deque[str] = deque(maxlen=500)
        self._in_vr = self._vrs([f"{base}[{i}]" for base, n in INPUT_LAYOUT for i in range(1, n + 1)])
        # the outputs the FMU has (the leg forces, then whichever of the optional groups it declares), read into one
        # ctypes array and copied to their places in the command's vector (model.signals.OUTPUTS' order, NaN where absent)
        present = [g for g in OUTPUTS[1:] if f"{g.name}[1]" in self._variables]
        outs = [OUTPUTS[0], *present]
        self._out_vr = self._vrs([n for g in outs for n in g.names])
        layout = Command.LAYOUT
        places = [i for g in outs for i in range(layout[g.attr].start, layout[g.attr].stop)]
        self._out_places: slice | np.ndarray = (
            slice(0, len(places)) if places == list(range(len(places))) else np.array(places, dtype=np.intp)
        )
        self._in_values = (ctypes.c_double * len(self._in_vr))()
        self._out_values = (ctypes.c_double * len(self._out_vr))()
        self._in_view = np.ctypeslib.as_array(self._in_values)
        self._out_view = np.ctypeslib.as_array(self._out_values)
        self._command = np.full(Command.SIZE, np.nan)
        self._out_whole = places == list(range(Command.SIZE))  # the FMU has every output: its array is the command
        # the per-step calls, bound to the live instance by start() (:meth:`_unbind`: without one)
        self._set_inputs: Callable[[], int]
        self._get_outputs: Callable[[], int]
        self._do_step: Callable[[float, float, int], int]
        self._unbind()

    def _vrs(self, names: list[str]) -> ctypes.Array:
        return (ctypes.c_uint * len(names))(*[self._variables[n].valueReference for n in names])

    def _call(self, what: str, fn: Callable[[], object]) -> object:
        from fmpy.fmi1 import FMICallException

        try:
            return fn()
        except FMICallException as exc:
            raise ControllerError(f"{self.path.name}: {what}: {exc}", status=exc.status, log=list(self.log)) from None

    def start(self, t0: float) -> None:
        from fmpy.fmi2 import FMU2Slave

        md = self.model_description
        log = self.log  # the router keeps the sink, not the controller
        self._callbacks = LOG_ROUTER.callbacks(self._instance_name, lambda *record: log.append(formatted(*record)))
        fmu = self._fmu = self._loaded or FMU2Slave(
            guid=md.guid,
            unzipDirectory=self._unzipdir,
            modelIdentifier=self._model_identifier,
            instanceName=self._instance_name,
        )
        self._loaded = None
        # logging off except the error, warning and saturation categories: per-call logging would cost a Python callback per call
        self._call("fmi2Instantiate", lambda: fmu.instantiate(callbacks=self._callbacks, loggingOn=False))
        categories = [c.name for c in md.logCategories if any(k in c.name.lower() for k in ("error", "warning", "saturation"))]
        if categories:
            self._call("fmi2SetDebugLogging", lambda: fmu.setDebugLogging(True, categories))
        self._call("fmi2SetupExperiment", lambda: fmu.setupExperiment(startTime=t0))
        self._set_parameters(fmu)
        self._call("fmi2EnterInitializationMode", fmu.enterInitializationMode)
        self._call("fmi2ExitInitializationMode", fmu.exitInitializationMode)
        # the per-step calls on the FMU's own functions (fmpy's loader found them), without fmpy's Python wrapper around
        # each, on function objects of their own (``dll[name]``: fmpy's, from ``dll.name``, keep their prototypes) with
        # their arguments converted once: the instance, the value references, their count, the values' arrays (the
        # status is checked here, :meth:`call_error`)
        dll, component = fmu.dll, ctypes.c_void_p(cast(int, fmu.component))  # an int at run time (a c_void_p restype)
        set_real, get_real, do_step = (dll[name] for name in _STEP_FUNCTIONS)
        for fn in (set_real, get_real, do_step):
            fn.restype = ctypes.c_int
        do_step.argtypes = (ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)
        self._set_inputs = functools.partial(set_real, component, self._in_vr, ctypes.c_size_t(len(self._in_vr)), self._in_values)
        self._get_outputs = functools.partial(get_real, component, self._out_vr, ctypes.c_size_t(len(self._out_vr)), self._out_values)
        self._do_step = functools.partial(do_step, component)

    def _set_parameters(self, fmu: FMU2Slave) -> None:
        """The parameters' values in their order, one ``fmi2Set<Type>`` call for each run of parameters of one type (the
        FMU sets a call's values in order, checking each as it comes, as it would one call a value; fmpy's wrapper costs
        tens of microseconds a call). A refusal names the call's parameters; the FMU's log, in the error, names the value."""
        runs: list[tuple[str, list[str]]] = []
        for name in self.parameters:
            kind: str = self._variables[name].type
            if runs and runs[-1][0] == kind:
                runs[-1][1].append(name)
            else:
                runs.append((kind, [name]))
        setters: dict[str, tuple[Callable[[list[int], list], object], type]] = {
            "Boolean": (fmu.setBoolean, bool),
            "Integer": (fmu.setInteger, int),
        }
        for type_name, names in runs:
            setter, convert = setters.get(type_name, (fmu.setReal, float))
            vrs = [self._variables[n].valueReference for n in names]
            values = [convert(self.parameters[n]) for n in names]
            shown = ", ".join(f"{n} = {self.parameters[n]!r}" for n in names[:3])
            shown += f" and {len(names) - 3} more" if len(names) > 3 else ""
            self._call(f"set parameter(s) {shown}", functools.partial(setter, vrs, values))

    def outputs(self, measured: ControllerInputs) -> Command:
        """Set the inputs and read the outputs (``fmi2SetReal``, ``fmi2GetReal`` on preallocated arrays); the command is a
        new vector (the NaN of the outputs the FMU lacks kept)."""
        self._in_view[:] = measured.vector()
        status = self._set_inputs()
        if status > 1:
            raise self.call_error("set", status)
        status = self._get_outputs()
        if status > 1:
            raise self.call_error("get", status)
        if self._out_whole:
            return Command.of_vector(self._out_view.copy())
        command = self._command.copy()
        command[self._out_places] = self._out_view
        return Command.of_vector(command)

    def read_reals(self, names: list[str]) -> np.ndarray:
        """The live instance's values of the Real variables ``names``, through its ``fmi2GetReal``."""
        fmu = self._instance("read_reals")
        unknown = [n for n in names if n not in self._variables]
        if unknown:
            raise ValueError(f"{self.path.name}: no variable(s) {unknown}")
        values = self._call(f"read {names[:3]}...", lambda: fmu.getReal([self._variables[n].valueReference for n in names]))
        return np.asarray(values, dtype=float)

    def held_inputs(self) -> ControllerInputs:
        """The inputs the FMU holds now, read back by name through its ``fmi2GetReal`` (what the last outputs() set)."""
        flat = self.read_reals([n for g in INPUTS for n in g.names])
        groups, at = {}, 0
        for g in INPUTS:
            groups[g.name] = flat[at : at + g.size]
            at += g.size
        return ControllerInputs.from_groups(groups)

    def advance(self, t: float, H: float) -> None:
        status = self._do_step(t, H, 1)
        if status > 1:
            raise self.call_error("step", status, t, H)

    def step_calls(self) -> FmiStepCalls:
        """The live instance's per-step calls for a compiled master loop (the same functions, value references and value
        arrays as :meth:`outputs` and :meth:`advance`; a status above warning turned into their error by :meth:`call_error`)."""
        fmu = self._instance("step_calls")
        dll = fmu.dll
        set_real, get_real, do_step = (cast(int, ctypes.cast(dll[name], ctypes.c_void_p).value) for name in _STEP_FUNCTIONS)
        places = np.arange(Command.SIZE, dtype=np.int64)[self._out_places]
        calls = (set_real, get_real, do_step, self._in_vr, self._in_values, self._out_vr, self._out_values)
        return FmiStepCalls(cast(int, fmu.component), *calls, places, self._command)  # _command: NaN, never written

    def call_error(self, call: str, status: int, t: float = 0.0, H: float = 0.0) -> ControllerError:
        """The error of a per-step call (``call``: ``"set"`` the inputs, ``"get"`` the outputs, ``"step"`` of H at t) that
        returned ``status`` above warning: fmpy's wording, the FMU's log attached."""
        what = {"set": "fmi2SetReal(inputs)", "get": "fmi2GetReal(outputs)", "step": f"fmi2DoStep(t = {t:.16g}, H = {H:.16g})"}[call]
        function = what.split("(", 1)[0]
        label = ["OK", "warning", "discard", "error", "fatal", "pending"][status] if 0 <= status <= 5 else str(status)
        return ControllerError(
            f"{self.path.name}: {what}: {function} failed with status {status} ({label}).", status=status, log=list(self.log)
        )

    def _instance(self, what: str) -> FMU2Slave:
        """The live FMU instance; a RuntimeError if there is none (``what`` called before start() or after close())."""
        fmu = self._fmu
        if fmu is None:
            self._not_started(what)
        return fmu

    def _not_started(self, what: str) -> NoReturn:
        raise RuntimeError(f"{self.path.name}: {what}() needs a started instance: call start() first (and not after close())")

    def probe(self, t0: float = 0.0, H: float | None = None) -> None:
        """Instantiate, set the parameter overrides, initialise, take one step of ``H`` (if given), and free again: bad values
        and a step the FMU refuses (:class:`cosim.master.CommunicationStepError`) fail here, before a run."""
        try:
            self.start(t0)
            if H is not None:
                try:
                    advance(self, t0, H)
                except CommunicationStepError:
                    raise
                except ControllerError:
                    pass  # a refusal of the inputs, not of the step: the run meets it again and reports it with what it recorded
        finally:
            self._free_instance(keep_library=True)

    def _free_instance(self, keep_library: bool = False) -> None:
        """Terminate and free the live instance (best effort); ``keep_library``: the library stays loaded for the next
        start() (an FMI 2.0 library may instantiate again after fmi2FreeInstance), else it is unloaded too."""
        from fmpy.fmi1 import FMICallException

        fmu = self._fmu
        if fmu is not None:
            free = (lambda: fmu.fmi2FreeInstance(fmu.component)) if keep_library else fmu.freeInstance
            for fn in (fmu.terminate, free):
                try:
                    fn()
                except (FMICallException, OSError):
                    pass
            self._fmu = None
            if keep_library:
                self._loaded = fmu
        if not keep_library and self._loaded is not None:
            self._loaded.freeLibrary()
            self._loaded = None
        self._unbind()

    def _unbind(self) -> None:
        """The per-step calls without a live instance: each a RuntimeError saying so (:meth:`_instance`)."""
        self._set_inputs = self._get_outputs = lambda: self._not_started("outputs")
        self._do_step = lambda t, H, last: self._not_started("advance")

    def close(self) -> None:
        """Terminate and free the instance (best effort after an error); remove the extracted FMU unless it is shared."""
        self._free_instance()
        LOG_ROUTER.forget(self._instance_name)
        if self._own:
            self._unpacked.close()
