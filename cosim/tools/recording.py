"""Record the controller FMU's inputs in a run of the main job: ``python -m cosim.tools.recording [--duration S] [--keep-from S]``.

The FMI 3.0 variant, the Windows binary and the SSP parameter sets are checked against the FMI 2.0 FMU by replaying
the same input sequence through both (tests/test_fmu_win64.py, tests/test_fmu3.py, tests/test_fmu_ssp.py). That
sequence is the one the FMU is given in a run of ``cosim/scenarios/paper_controlled_multibody.yaml``, shortened: a
proxy around the run's controller stores every ``fmi2SetReal`` of the inputs (the 35 values in value-reference order,
:data:`model.signals.INPUTS`) before it forwards the call. Only the part from ``--keep-from`` is kept (the payload
ramp before it is slow and smooth; the waves start at 40 s), so the replay starts its controller fresh on inputs
from the middle of a run, which is just as good a test of two implementations agreeing.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from cosim.master import Command, Controller
from model.signals import ControllerInputs

__all__ = ["DEFAULT_RECORDING", "MAIN_JOB", "load_recording", "main", "record_main_job"]

MAIN_JOB = Path(__file__).resolve().parents[1] / "scenarios" / "paper_controlled_multibody.yaml"
DEFAULT_RECORDING = Path(__file__).resolve().parents[2] / "tests" / "data" / "main_job_inputs.npz"


class _RecordingController:
    """The run's controller with every input vector it is given kept (the master's Controller interface)."""

    def __init__(self, inner: Controller) -> None:
        self.inner = inner
        self.inputs: list[np.ndarray] = []
        self.log = getattr(inner, "log", [])

    def start(self, t0: float) -> None:
        self.inner.start(t0)

    def outputs(self, measured: ControllerInputs) -> Command:
        self.inputs.append(np.array(measured.vector(), dtype=float))
        return self.inner.outputs(measured)

    def advance(self, t: float, H: float) -> None:
        self.inner.advance(t, H)

    def close(self) -> None:
        self.inner.close()


def record_main_job(duration: float, keep_from: float, scenario: Path = MAIN_JOB) -> dict[str, np.ndarray | str | float]:
    """The FMU inputs of ``scenario`` run for ``duration`` s, from ``keep_from`` s on: arrays ``t``, ``inputs`` (N x 35), and
    the configuration name and communication step the run used."""
    from cosim.execution.prepare import load, prepare
    from cosim.master import run_cosimulation

    if not 0.0 <= keep_from < duration:
        raise ValueError(f"keep_from = {keep_from} s must lie in [0, duration = {duration} s)")
    spec = load(scenario, duration=duration, animation=False)
    run = prepare(spec)
    proxy = _RecordingController(run.controller)
    result = run_cosimulation(run.plant, proxy, run.settings)
    if not result.completed:
        raise RuntimeError(f"the main job did not complete: {result.stop_reason}")
    H = run.settings.H
    t = run.settings.t0 + H * np.arange(len(proxy.inputs))
    keep = t >= keep_from - 0.5 * H
    return {
        "t": t[keep],
        "inputs": np.vstack(proxy.inputs)[keep],
        "configuration": spec.scenario.controller.configuration,
        "H": H,
        "scenario": scenario.name,
    }


def load_recording(path: Path = DEFAULT_RECORDING) -> dict[str, np.ndarray | str | float]:
    """A recording written by :func:`main`: ``t`` [s], ``inputs`` (N x 35), ``configuration``, ``H`` [s], ``scenario``."""
    with np.load(path, allow_pickle=False) as data:
        out = {name: data[name] for name in data.files}
    for name in ("configuration", "scenario"):
        out[name] = str(out[name])
    out["H"] = float(out["H"])
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: run the main job shortened and write its recorded FMU inputs."""
    parser = argparse.ArgumentParser(prog="python -m cosim.tools.recording", description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="simulated seconds of the main job (default 60)")
    parser.add_argument("--keep-from", type=float, default=38.0, help="first recorded instant kept [s] (default 38)")
    parser.add_argument("--out", type=Path, default=DEFAULT_RECORDING, help=f"the .npz to write (default {DEFAULT_RECORDING})")
    args = parser.parse_args(argv)
    rec = record_main_job(args.duration, args.keep_from)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(args.out, allow_pickle=False, **rec)
    t = np.asarray(rec["t"])
    print(f"wrote {args.out}: {t.size} steps of H = {rec['H']} s from t = {t[0]:.4f} s ({args.out.stat().st_size} bytes)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
