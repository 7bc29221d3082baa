"""Replay a recorded input sequence through the controller FMU (FMI 2.0 or the FMI 3.0 variant) and collect its outputs.

The recording is the FMU's inputs in a run of the main job (``tests/data/main_job_inputs.npz``, written by
``python -m cosim.tools.recording``). Every replay makes the calls a master makes at each communication point t_k: set the 35
inputs, get the 12 outputs (f, u_F, u_tau), ``doStep(t_k, H)``, so two replays that agree bit for bit agree on
everything the importer sees.
"""

from __future__ import annotations

import zipfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from fmpy import read_model_description
from fmpy.fmi3 import FMU3Slave

from cosim.tools.recording import load_recording
from model.signals import INPUTS, OUTPUTS

INPUT_NAMES = [f"{g.name}[{i + 1}]" for g in INPUTS for i in range(g.size)]
OUTPUT_NAMES = [f"{g.name}[{i + 1}]" for g in OUTPUTS for i in range(g.size)]
Parameters = Mapping[str, float | bool | int]


def recording() -> dict:
    """The main job's recorded FMU inputs (``t``, ``inputs`` N x 35, ``configuration``, ``H``)."""
    return load_recording()


def replay_fmi2(fmu, parameters: Parameters, rec: dict, name: str = "replay2", library: Path | None = None) -> np.ndarray:
    """(N, number of outputs) outputs of the FMI 2.0 FMU (a ``BuiltFmu``) with these parameter values on the recorded inputs."""
    from controller_fmu import ControllerFmu

    c = ControllerFmu(fmu, name, library=library).start(parameters, start_time=float(rec["t"][0]))
    in_vr = [c.vr[n] for n in INPUT_NAMES]
    out_vr = [c.vr[n] for n in OUTPUT_NAMES]
    out = np.empty((len(rec["t"]), len(out_vr)))
    try:
        for k, (t, u) in enumerate(zip(rec["t"], rec["inputs"], strict=True)):
            c.slave.setReal(in_vr, list(u))
            out[k] = c.slave.getReal(out_vr)
            c.step(float(t), rec["H"])
    finally:
        c.free()
    return out


class Fmu3:
    """One instance of the FMI 3.0 variant through fmpy's ``FMU3Slave``, parameters set by their FMI 2 scalar names."""

    def __init__(self, path: Path, unzipdir: Path, name: str = "fmu3", logging_on: bool = False) -> None:
        self.md = read_model_description(str(path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.messages: list[tuple[int, str, str]] = []
        self.slave = FMU3Slave(
            guid=self.md.guid, unzipDirectory=str(unzipdir), modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name
        )
        self.slave.instantiate(loggingOn=logging_on, logMessage=self._log)

    def _log(self, env, status, category, message) -> None:  # ctypes callback
        self.messages.append((int(status), category.decode(), message.decode()))

    def logged(self, category: str) -> list[str]:
        """The messages logged in this category, oldest first."""
        return [m for _, c, m in self.messages if c == category]

    def size(self, name: str) -> int:
        return int(np.prod([d.start for d in self.vars[name].dimensions])) if self.vars[name].dimensions else 1

    def start_value(self, name: str) -> list:
        v = self.vars[name]
        words = str(v.start).split()
        if v.type == "Boolean":
            return [w == "true" for w in words]
        return [int(w) for w in words] if v.type == "Int32" else [float(w) for w in words]

    def arrays_for(self, values: Parameters) -> dict[str, list]:
        """Parameters given by FMI 2 scalar name (``k1[2]``, ``rot.K[1,3]``) as whole FMI 3 arrays, other elements at start."""
        arrays: dict[str, list] = {}
        for scalar, value in values.items():
            base, _, index = scalar.partition("[")
            current = arrays.setdefault(base, self.start_value(base))
            flat = 0
            if index:
                dims = [d.start for d in self.vars[base].dimensions]
                flat = int(np.ravel_multi_index([int(i) - 1 for i in index.rstrip("]").split(",")], dims))
            current[flat] = value
        return arrays

    def set_parameters(self, values: Parameters) -> None:
        """Set parameters given by FMI 2 scalar name, each FMI 3 array whole (:meth:`arrays_for`)."""
        for base, vals in self.arrays_for(values).items():
            v = self.vars[base]
            if v.type == "Boolean":
                self.slave.setBoolean([v.valueReference], [bool(x) for x in vals])
            elif v.type == "Int32":
                self.slave.setInt32([v.valueReference], [int(x) for x in vals])
            else:
                self.slave.setFloat64([v.valueReference], [float(x) for x in vals])

    def start(self, parameters: Parameters, start_time: float = 0.0) -> Fmu3:
        self.set_parameters(parameters)
        self.slave.enterInitializationMode(startTime=start_time)
        self.slave.exitInitializationMode()
        return self

    def free(self) -> None:
        self.slave.freeInstance()


def extract(path: Path, folder: Path) -> Path:
    with zipfile.ZipFile(path) as zf:
        zf.extractall(folder)
    return folder


def replay_fmi3(fmu3: Fmu3, parameters: Parameters, rec: dict) -> np.ndarray:
    """(N, number of outputs) outputs of the FMI 3.0 variant with these parameter values on the recorded inputs (arrays set whole)."""
    c = fmu3.start(parameters, start_time=float(rec["t"][0]))
    in_vr = [c.vars[g.name].valueReference for g in INPUTS]
    out_vr = [c.vars[g.name].valueReference for g in OUTPUTS]
    n_out = sum(g.size for g in OUTPUTS)
    out = np.empty((len(rec["t"]), n_out))
    try:
        for k, (t, u) in enumerate(zip(rec["t"], rec["inputs"], strict=True)):
            c.slave.setFloat64(in_vr, list(u))
            out[k] = c.slave.getFloat64(out_vr, n_out)
            c.slave.doStep(float(t), rec["H"])
    finally:
        c.free()
    return out
