"""What a process keeps between the runs it prepares one after another (a sweep's worker, ``cosim.campaign.worker``):
each controller FMU unpacked once, and the last plant, reset for the next run that needs the same plant.

The FMU: one :class:`cosim.fmu_unpacked.UnpackedFMU` per file content (SHA-256), its library held loaded; every run
still gets its own instance with its own parameter values (``cosim.fmu_controller.FMUController``: instantiated,
parameters set, initialised, freed at the end of the run, as FMI 2.0 has it).

The plant: reused when the run's :func:`plant_key` equals the last run's, then :meth:`model.plant.Plant.reset` puts it
back in its constructed state; any other key builds a new plant (which replaces the kept one). The key is everything a
plant is built from: the scenario's ``plant`` section (type, backend, integrator, substep and the parameter overrides),
every resolved parameter but the controller's design (``StewartParameters`` without ``controller``: geometry, masses,
damping, payload, gravity, ...), the base motion (its section, the duration, which the waves' drift and a CSV's rows
depend on, and a CSV file's absolute path and content hash). So a sweep over the controller, the realism (noise, delay,
actuator lag) or the metrics runs every case on one plant; a Monte Carlo of payload, damping or leg masses builds one
per case. The reuse test (``tests/test_campaign_reuse.py``) compares reused runs with fresh ones bit for bit.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from cosim.fmu_unpacked import UnpackedFMU
from cosim.scenario.resolve import ResolvedScenario
from cosim.scenario.schema import CsvBaseConfig
from model.plant import Plant

__all__ = ["RunReuse", "plant_key"]


def plant_key(spec: ResolvedScenario) -> str:
    """SHA-256 of what the run's plant is built from (see the module's docstring)."""
    sc = spec.scenario
    parts: dict[str, Any] = {
        "plant": sc.plant.model_dump(mode="json"),
        "parameters": spec.params.model_dump(mode="json", exclude={"controller"}),
        "base_motion": sc.base_motion.model_dump(mode="json"),
        "duration": sc.duration,
    }
    if isinstance(sc.base_motion, CsvBaseConfig):
        csv = (spec.source.parent / sc.base_motion.path).resolve()
        parts["csv"] = [str(csv), hashlib.sha256(csv.read_bytes()).hexdigest()]
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()


class RunReuse:
    """The FMUs and the last plant kept between runs; ``counts`` says how often each was built or reused."""

    def __init__(self) -> None:
        self._fmus: dict[str, UnpackedFMU] = {}
        self._plant: tuple[str, Plant] | None = None
        self.counts = {"plants_built": 0, "plants_reset": 0, "fmus_unpacked": 0, "fmus_reused": 0}

    def unpacked(self, path: Path, sha: str) -> UnpackedFMU:
        """The FMU ``path`` (content ``sha``) unpacked, its library held loaded: once per content."""
        fmu = self._fmus.get(sha)
        if fmu is None:
            fmu = self._fmus[sha] = UnpackedFMU(path)
            fmu.keep_loaded()
            self.counts["fmus_unpacked"] += 1
        else:
            self.counts["fmus_reused"] += 1
        return fmu

    def plant(self, spec: ResolvedScenario, build: Callable[[ResolvedScenario], Plant]) -> Plant:
        """The kept plant reset when ``spec``'s :func:`plant_key` is the kept one's, else ``build(spec)`` (then kept)."""
        key = plant_key(spec)
        if self._plant is not None and self._plant[0] == key:
            plant = self._plant[1]
            plant.reset()
            self.counts["plants_reset"] += 1
            return plant
        self._plant = None  # the old plant is released before the new one is built (a failed build keeps none)
        plant = build(spec)
        self._plant = (key, plant)
        self.counts["plants_built"] += 1
        return plant

    def close(self) -> None:
        """Release the plant and remove the FMUs' extractions."""
        self._plant = None
        for fmu in self._fmus.values():
            fmu.close()
        self._fmus.clear()
