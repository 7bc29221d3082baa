"""A thin fmpy wrapper around one instance of the controller FMU, shared by the FMU tests (tests/test_fmu_*.py).

The built FMU itself is the session fixture ``built_fmu`` of ``tests/conftest.py``.
"""

from __future__ import annotations

import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

from cosim.fmu_log import LOG_ROUTER
from fmu.build import build_fmu
from fmu.design.gains import translation_gain
from model.parameters import StewartParameters
from model.signals import OUTPUTS

OUTPUT_GROUPS = {g.name: g.size for g in OUTPUTS}


@dataclass(frozen=True)
class BuiltFmu:
    """A built controller FMU: the .fmu, where it is extracted, and the parameters and gain it was built with."""

    path: Path
    unzipdir: Path
    params: StewartParameters
    K: np.ndarray

    @property
    def model_description(self):  # fmpy's ModelDescription
        return read_model_description(str(self.path))


def build_test_fmu(root: Path) -> BuiltFmu:
    """The FMU for the default parameters and the committed gain, built and extracted under ``root``."""
    params = StewartParameters()
    K = translation_gain(params)
    path = build_fmu(params, root / "StewartController.fmu", K=K)
    unzipdir = root / "extracted"
    with zipfile.ZipFile(path) as zf:
        zf.extractall(unzipdir)
    return BuiltFmu(path, unzipdir, params, K)


@dataclass
class LogCapture:
    """The (status, category, message) records the FMU logged for one instance name."""

    name: str
    records: list[tuple[int, str, str]] = field(default_factory=list)

    def __post_init__(self) -> None:
        # the production router (fmpy's logger proxy is process-wide: one router for the adapter and these tests alike)
        records = self.records
        self.callbacks = LOG_ROUTER.callbacks(self.name, lambda *record: records.append(record))

    def messages(self, category: str | None = None) -> list[str]:
        return [m for _, c, m in self.records if category is None or c == category]


class ControllerFmu:
    """One instance of the controller FMU through fmpy, with its log captured."""

    def __init__(
        self, fmu: BuiltFmu, name: str = "controller", logging_on: bool = False, guid: str | None = None, library: Path | None = None
    ) -> None:
        md = fmu.model_description
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.types = {v.name: v.type for v in md.modelVariables}
        self.log = LogCapture(name)
        self.slave = FMU2Slave(
            guid=guid or md.guid,
            unzipDirectory=str(fmu.unzipdir),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
            libraryPath=None if library is None else str(library),
        )
        self.slave.instantiate(callbacks=self.log.callbacks, loggingOn=logging_on)
        self.T = fmu.params.controller.sample_period

    def start(self, parameters: Mapping[str, float | bool | int] | None = None, start_time: float = 0.0) -> ControllerFmu:
        self.slave.setupExperiment(startTime=start_time)
        self.set_parameters(parameters or {})
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()
        return self

    def set_parameters(self, values: Mapping[str, float | bool | int]) -> None:
        """Set scalar variables by name through the setter of their type (Real, Boolean, Integer)."""
        for name, value in values.items():
            kind = self.types.get(name, "Real")
            if kind == "Boolean":
                self.slave.setBoolean([self.vr[name]], [bool(value)])
            elif kind == "Integer":
                self.slave.setInteger([self.vr[name]], [int(value)])
            else:
                self.set({name: value})

    def set(self, values: Mapping[str, float | Sequence[float]]) -> None:
        """Set scalars (``"T"``) or groups (``"top.q": [1, 0, 0, 0]``)."""
        vrs, vals = [], []
        for name, value in values.items():
            arr = np.atleast_1d(np.asarray(value, dtype=float))
            names = [name] if name in self.vr else [f"{name}[{i + 1}]" for i in range(arr.size)]
            vrs += [self.vr[n] for n in names]
            vals += [float(x) for x in arr]
        self.slave.setReal(vrs, vals)

    def get(self, name: str, n: int | None = None) -> np.ndarray:
        names = [name] if name in self.vr else [f"{name}[{i + 1}]" for i in range(n or OUTPUT_GROUPS[name])]
        return np.array(self.slave.getReal([self.vr[x] for x in names]))

    def outputs(self) -> dict[str, np.ndarray]:
        return {name: self.get(name) for name in OUTPUT_GROUPS}

    def all_outputs(self) -> np.ndarray:
        """f, u_F, u_tau in one fmi2GetReal call."""
        vrs = [self.vr[f"{g}[{i + 1}]"] for g, n in OUTPUT_GROUPS.items() for i in range(n)]
        return np.array(self.slave.getReal(vrs))

    def step(self, t: float, H: float) -> None:
        self.slave.doStep(currentCommunicationPoint=t, communicationStepSize=H)

    def serialized_state(self) -> bytes:
        """The instance's FMU state now, serialised (fmi2GetFMUstate, fmi2SerializeFMUstate; the state freed after)."""
        state = self.slave.getFMUstate()
        blob = bytes(self.slave.serializeFMUstate(state))
        self.slave.freeFMUstate(state)
        return blob

    def restore_state(self, blob: bytes) -> None:
        """Set the instance to a state :meth:`serialized_state` gave (fmi2DeSerializeFMUstate, fmi2SetFMUstate; freed after)."""
        restored = self.slave.deSerializeFMUstate(blob)
        self.slave.setFMUstate(restored)
        self.slave.freeFMUstate(restored)

    def free(self) -> None:
        self.slave.freeInstance()


def run_sequence(built_fmu: BuiltFmu, values: Mapping[str, float | bool | int], inputs: Sequence, name: str, T: float) -> np.ndarray:
    """Every output at each sample of ``inputs`` (ControllerInputs, one a step of ``T``) on a fresh instance started with
    ``values``: one row a sample."""
    fmu = ControllerFmu(built_fmu, name).start(parameters=values)
    rows = []
    for k, x in enumerate(inputs):
        fmu.set(x.groups())
        rows.append(fmu.all_outputs())
        fmu.step(k * T, T)
    fmu.free()
    return np.array(rows)
