"""The co-simulation files a design writes beside its FMU: ``main.yaml`` (one run) and ``robustness.yaml`` (a sweep).

``main.yaml`` (the scenario schema of ``cosim/run.py``): the multibody plant with the platform's parameters and the
design payload (``payload_max`` with its offset, inertia and ramp), eq. (25) on the base at the sea's ``sigma_p`` and
amplitudes (mm), the controller the FMU beside it (``fmu: StewartController.fmu``, relative to the scenario file, so
``python cosim/run.py DIR/main.yaml`` runs from any working directory), the communication step T. Its timeline, as the
paper platform's main job: the payload ramps in, the waves start :data:`WAVES_AFTER_PAYLOAD` later and ramp in over
:data:`WAVE_RAMP`, the metrics start :func:`settling_time` after that, and two whole periods of the sea follow.

``robustness.yaml`` (the sweep schema of ``cosim/sweep.py``): ``main.yaml`` and the uncertainty set's corners one at a
time: each end of the damping range, each end of the leg-mass factor, no payload, the delay and the actuator lag the
design tolerates.
"""

from __future__ import annotations

import math
from typing import Any

import yaml

from fmu.design.feasibility import sea_motion, sea_period
from fmu.design.platform import Platform
from model.parameters import StewartParameters

__all__ = ["WAVES_AFTER_PAYLOAD", "WAVE_RAMP", "main_scenario", "main_timeline", "robustness_sweep", "settling_time"]

WAVES_AFTER_PAYLOAD = 10.0
"""[s] between the end of the payload's ramp and the start of the waves (the transient of the payload settles)."""
WAVE_RAMP = 5.0
"""[s] ramp-in of the waves."""
SETTLING_DECAYS = 12.5
"""time constants ``1 / alpha`` of the slowest designed mode left to settle before the metrics (25 s at 0.5 1/s)."""


def settling_time(params: StewartParameters) -> float:
    """[s] after the waves are ramped in, before the metric windows: 12.5 slowest decay times, at least 25 s."""
    return max(25.0, SETTLING_DECAYS / params.controller.alpha)


def main_timeline(platform: Platform, params: StewartParameters) -> dict[str, float]:
    """[s] waves start, their ramp, the settling time, one sea period and the duration (settling + two whole periods)."""
    T = params.controller.sample_period
    start = platform.design.payload_ramp_time + WAVES_AFTER_PAYLOAD
    period = sea_period(sea_motion(platform))
    settle = settling_time(params)
    duration = math.ceil((start + WAVE_RAMP + settle + 2 * period) / T - 1e-9) * T
    return {"start": start, "ramp_time": WAVE_RAMP, "settling_time": settle, "period": period, "duration": round(duration, 9)}


def _plant_parameters(platform: Platform) -> dict[str, Any]:
    """The plant's side of the platform: the sample period is the FMU's own (its ``T`` start value) and the run's
    ``master.communication_step``; a scenario naming an FMU may not set design fields under ``plant.parameters``."""
    updates = {key: value for key, value in platform.parameter_updates().items() if key != "controller"}
    return {**updates, "payload": platform.payload()}


def main_scenario(platform: Platform, params: StewartParameters) -> str:
    """The text of ``main.yaml`` (module docstring)."""
    sea, tl = platform.sea, main_timeline(platform, params)
    scenario = {
        "description": f"stewart-design's main job for {platform.source.name}: +{platform.design.payload_max:g} kg unknown to the "
        f"controller, eq. (25) at sigma_p = {sea.sigma_p:g} rad/s, the designed FMU, multibody plant",
        "duration": tl["duration"],
        "plant": {"type": "multibody", "parameters": _plant_parameters(platform)},
        "base_motion": {
            "type": "paper",
            "sigma_p": sea.sigma_p,
            "translation_amplitude_mm": [1000.0 * a for a in sea.translation_amplitude_m],
            "rotation_amplitude_rad": list(sea.rotation_amplitude_rad),
            "start": tl["start"],
            "ramp_time": tl["ramp_time"],
        },
        "controller": {"type": "fmu", "fmu": "StewartController.fmu"},
        "master": {"communication_step": params.controller.sample_period},
        "metrics": {"settling_time": tl["settling_time"]},
        "outputs": {"plots": True, "animation": False},
    }
    header = (
        f"# Written by stewart-design from {platform.source} (do not edit: rerun the tool).\n"
        f"# Payload ramped in over {platform.design.payload_ramp_time:g} s, waves from t = {tl['start']:g} s ramped in over "
        f"{tl['ramp_time']:g} s, {tl['settling_time']:g} s of settling, then two whole {tl['period']:.6g} s periods of the sea.\n"
        "#   python cosim/run.py <this file>      (the FMU path is relative to this file)\n"
    )
    return header + yaml.safe_dump(scenario, sort_keys=False, width=140)


def _case(name: str, varies: str, settings: list[dict[str, Any]]) -> dict[str, Any]:
    return {"name": name, "labels": {"set": "checked", "varies": varies}, "set": settings}


def robustness_sweep(platform: Platform, params: StewartParameters) -> str:
    """The text of ``robustness.yaml`` (module docstring)."""
    d, legs = platform.design, params.legs
    legs_path = ["plant", "parameters", "legs"]
    cases: list[dict[str, Any]] = [{"name": "main", "labels": {"set": "checked", "varies": "main job"}}]
    for end, value in zip(("low", "high"), d.damping_range, strict=True):
        cases.append(_case(f"damping_{end}", f"actuator damping {value:g} N s/m", [{"path": [*legs_path, "damping"], "value": value}]))
    for end, f in zip(("low", "high"), d.leg_mass_factor, strict=True):
        settings = [
            {"path": [*legs_path, "cylinder_mass"], "value": f * legs.cylinder_mass},
            {"path": [*legs_path, "piston_mass"], "value": f * legs.piston_mass},
        ]
        cases.append(_case(f"leg_mass_{end}", f"leg masses x{f:g}", settings))
    cases.append(_case("payload_0", "payload 0 kg", [{"path": ["plant", "parameters", "payload", "mass"], "value": 0.0}]))
    if d.delay_steps:
        T = params.controller.sample_period
        path = ["realism", "measurement_delay_steps"]
        cases.append(
            _case("delay", f"{d.delay_steps} step(s) ({d.delay_steps * T:g} s) measurement delay", [{"path": path, "value": d.delay_steps}])
        )
    if d.actuator_time_constant > 0:
        tau = d.actuator_time_constant
        cases.append(_case("actuator_lag", f"{tau:g} s actuator lag", [{"path": ["realism", "actuator_time_constant"], "value": tau}]))
    sweep = {
        "name": f"robustness-{platform.source.stem}",
        "description": f"main.yaml and each corner of {platform.source.name}'s uncertainty set, one change each",
        "base": "main.yaml",
        "metrics": [
            "rotation_attenuation",
            "translation_attenuation",
            "leg_force",
            "end_stop_hits",
            "saturated_samples",
            "samples",
            "window",
        ],
        "plot_metrics": ["rotation_attenuation", "translation_attenuation", "leg_force.peak_whole_run_N", "saturated_samples"],
        "worst": {"metric": "rotation_attenuation", "lowest_is_worst": True, "count": 5},
        "axes": [{"cases": cases}],
    }
    header = f"# Written by stewart-design from {platform.source}: python cosim/sweep.py <this file>\n"
    return header + yaml.safe_dump(sweep, sort_keys=False, width=140)
