"""The plants from a bench micro-hexapod to a ship's gangway (model/scale.py and the tolerances relative to it).

Physics checks at each scale of the shipped example platforms (cosim/platforms/) and at the ends of the supported range
(0.1 kg, 1 N, 5 mm; 5 t, 100 kN, 1 m): static equilibrium, energy balance, locked legs riding the platform's own sea,
end stops that stop; and dynamic similarity: a platform scaled in length and mass by Froude's law (time by the square root
of the length) runs the scaled trajectory, end-stop hits included, which holds only if no tolerance is in absolute units.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from model import end_stops
from model import kinematics as kin
from model.base_motion import PaperWaves, StillBase
from model.multibody import MultibodyPlant
from model.parameters import StewartParameters
from model.rigid import RigidPlant
from model.scale import jacobian_condition, platform_scale

PLATFORMS = Path(__file__).resolve().parent.parent / "cosim" / "platforms"
Q0 = np.array([1.0, 0.0, 0.0, 0.0])

SMALLEST = {  # 0.1 kg on 5 mm of stroke with 1 N actuators
    "gravity": 9.81,
    "home_position": [0.0, 0.0, 0.04],
    "top": {"mass": 0.1, "inertia": [2.5e-5, 2.5e-5, 5.0e-5], "radius": 0.025, "thickness": 0.003},
    "base": {"radius": 0.035, "thickness": 0.003},
    "legs": {"cylinder_mass": 0.005, "piston_mass": 0.003, "damping": 0.3, "stroke": 0.005, "force_limit": 1.0, "cylinder_radius": 0.003},
}
LARGEST = {  # 5 t on 1 m of stroke with 100 kN actuators
    "gravity": 9.81,
    "home_position": [0.0, 0.0, 2.6],
    "top": {"mass": 5000.0, "inertia": [4500.0, 4500.0, 8500.0], "radius": 1.9, "thickness": 0.2},
    "base": {"radius": 2.9, "thickness": 0.25},
    "legs": {"cylinder_mass": 300.0, "piston_mass": 150.0, "damping": 4000.0, "stroke": 1.0, "force_limit": 1.0e5, "cylinder_radius": 0.15},
}


def _platform_file(name: str) -> tuple[StewartParameters, dict[str, Any]]:
    """The parameter object of a shipped platform file's ``platform:`` section with its ``design.payload_max`` on the top, and
    the file's ``sea:``."""
    data = yaml.safe_load((PLATFORMS / f"{name}.yaml").read_text())
    updates = dict(data["platform"])
    updates["sigma_p"] = data["sea"]["sigma_p"]
    updates["payload"] = {"mass": data["design"]["payload_max"]}
    return StewartParameters().with_updates(updates), data["sea"]


def _sea(params: StewartParameters, sea: dict[str, Any], ramp_time: float) -> PaperWaves:
    return PaperWaves(
        sigma_p=sea["sigma_p"],
        translation_amplitude=tuple(sea["translation_amplitude_m"]),
        rotation_amplitude=tuple(sea["rotation_amplitude_rad"]),
        ramp_time=ramp_time,
    )


EXAMPLES = ["micro_hexapod", "antenna_stabiliser", "gangway"]
SCALES = {"smallest": StewartParameters().with_updates(SMALLEST), "largest": StewartParameters().with_updates(LARGEST)} | {
    name: _platform_file(name)[0] for name in EXAMPLES
}


def test_the_examples_span_three_orders_of_magnitude() -> None:
    masses = [SCALES[name].top.mass + SCALES[name].payload.mass for name in EXAMPLES]
    assert max(masses) / min(masses) >= 1e3
    assert SCALES["smallest"].top.mass == 0.1 and SCALES["largest"].top.mass == 5000.0


@pytest.mark.parametrize("name", list(SCALES))
def test_tolerances_follow_the_platform(name: str) -> None:
    """The end stops' contact tolerance sits far above the rounding of a leg's length and far below its stroke, and the
    dimensionless J_T's condition at home is that of a well-shaped hexapod (tens at most), at every scale."""
    params = SCALES[name]
    s = platform_scale(params)
    tolerance = end_stops.contact_tolerance(params)
    assert 1e3 * np.finfo(float).eps * s.length < tolerance < 1e-6 * params.legs.stroke
    J = kin.top_jacobian(params, params.home_position, Q0, np.zeros(3), Q0)
    assert 1.0 < jacobian_condition(J, params, 1) < 50.0 < params.controller.jacobian_cond_max
    assert s.force == pytest.approx(s.mass * params.gravity)


def _froude(params: StewartParameters, lam: float, mu: float) -> StewartParameters:
    """The platform scaled by lam in length and mu in mass, gravity unchanged: time scales by sqrt(lam), force by mu."""
    tau = math.sqrt(lam)
    top, base, legs, pay = params.top, params.base, params.legs, params.payload
    return params.with_updates(
        {
            "sigma_p": params.sigma_p / tau,
            "home_position": [lam * x for x in params.home_position],
            "top": {"mass": mu * top.mass, "inertia": [mu * lam**2 * x for x in top.inertia], "radius": lam * top.radius},
            "base": {"radius": lam * base.radius},
            "legs": {
                "cylinder_mass": mu * legs.cylinder_mass,
                "piston_mass": mu * legs.piston_mass,
                "damping": mu * legs.damping / tau,
                "stroke": lam * legs.stroke,
                "force_limit": mu * legs.force_limit,
                "cylinder_radius": lam * legs.cylinder_radius,
                "piston_radius": lam * legs.piston_radius,
            },
            "payload": {"mass": mu * pay.mass},
        }
    )


def _run_into_the_stops(params: StewartParameters, sea: PaperWaves, H: float, steps: int) -> tuple[np.ndarray, int]:
    """Under the platform's sea, the holding forces plus a push that drives some legs onto their stops: the top's path
    relative to home and the end-stop hits."""
    plant = MultibodyPlant(params, sea, substep=H)
    hold = plant.holding_forces()
    push = 0.6 * platform_scale(params).force / 6.0 * np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
    path = []
    for _ in range(steps):
        plant.step(hold + push, H)
        path.append(plant.outputs().top_p - np.asarray(params.home_position))
    return np.array(path), plant.outputs().end_stop_hits


@pytest.mark.parametrize("lam, mu", [(1.0 / 16.0, 1.0 / 400.0), (16.0, 1500.0)])
def test_a_froude_scaled_platform_runs_the_scaled_trajectory(lam: float, mu: float) -> None:
    """Dynamic similarity through the end stops: the antenna stabiliser scaled to a micro-hexapod and to a gangway, stepped
    at H sqrt(lam), moves lam times as far at every step and hits its stops as often."""
    params, sea = _platform_file("antenna_stabiliser")
    H, steps, tau = 0.01, 150, math.sqrt(lam)
    waves = _sea(params, sea, ramp_time=0.5)
    path, hits = _run_into_the_stops(params, waves, H, steps)
    scaled = _froude(params, lam, mu)
    scaled_waves = PaperWaves(
        sigma_p=waves.sigma_p / tau,
        translation_amplitude=tuple(lam * a for a in waves.translation_amplitude),
        rotation_amplitude=waves.rotation_amplitude,
        ramp_time=waves.ramp_time * tau,
    )
    scaled_path, scaled_hits = _run_into_the_stops(scaled, scaled_waves, H * tau, steps)
    assert hits >= 3  # the push did drive legs onto their stops (and they left them again)
    assert scaled_hits == hits
    size = float(np.max(np.abs(path)))
    assert np.max(np.abs(scaled_path / lam - path)) < 1e-7 * size


@pytest.mark.parametrize("name", list(SCALES))
def test_holding_forces_balance_the_weight_and_hold_home(name: str) -> None:
    """At rest, the multibody plant's holding forces give zero accelerations, the deck carries exactly the weight, and the top
    stays at home for 0.5 s (an unstable equilibrium: rounding grows fastest on the smallest platform)."""
    params = SCALES[name]
    s = platform_scale(params)
    plant = MultibodyPlant(params, StillBase())
    f = plant.holding_forces()
    assert np.all(np.abs(f) < params.legs.force_limit)
    a, dw = plant.accelerations(0.0, np.asarray(params.home_position), Q0, np.zeros(3), np.zeros(3), f)
    assert np.linalg.norm(a) < 1e-10 * params.gravity and np.linalg.norm(dw) * s.lever < 1e-10 * params.gravity
    for _ in range(50):
        plant.step(f, 0.01)
    out = plant.outputs()
    assert out.deck_wrench[2] == pytest.approx(-s.force, rel=1e-9)
    assert np.linalg.norm(out.top_p - params.home_position) < 1e-10 * s.length
    assert out.closure_residual < 1e-12 * s.length and out.end_stop_hits == 0


@pytest.mark.parametrize("name", list(SCALES))
def test_energy_balance_under_constant_forces(name: str) -> None:
    """No damping, constant leg forces (conservative: potential -sum f_i l_i), gravity, base still, a small push: the
    mechanical energy minus the forces' work is conserved to RK4's truncation error, relative to the platform's m g l."""
    params = SCALES[name].with_updates({"legs": {"damping": 0.0}})
    s = platform_scale(params)
    # the platform's own time scale sqrt(l / g): 1.5 of it in 30 steps of 10 RK4 substeps (the equilibrium at home is
    # unstable at the rate ~sqrt(g / l): a run of a fixed length would leave the stroke on the smallest platforms)
    duration = 1.5 * math.sqrt(s.length / params.gravity)
    H = duration / 30
    plant = MultibodyPlant(params, StillBase(), substep=H / 10, integrator="rk4")
    # a little more than the weight: the top rises by about a fifth of the stroke, energy moves between forms
    f = plant.holding_forces() * (1.0 + 0.4 * params.legs.stroke / (params.gravity * duration**2))
    rate = 1.0 / duration
    plant.set_top_state(np.asarray(params.home_position), Q0, 0.01 * s.length * rate * np.array([0.3, -0.2, 0.5]), 0.01 * rate * np.ones(3))

    def balance() -> tuple[float, float]:
        out = plant.outputs()
        return out.energy - float(f @ out.leg_lengths), out.energy

    e0, _ = balance()
    energies, totals = [], []
    for _ in range(30):
        plant.step(f, H)
        total, energy = balance()
        energies.append(energy)
        totals.append(total)
    assert plant.outputs().end_stop_hits == 0
    mgl = s.force * s.length
    assert np.ptp(energies) > 1e-6 * mgl  # energy did move
    assert np.max(np.abs(np.array(totals) - e0)) < 1e-10 * mgl


@pytest.mark.parametrize("name", EXAMPLES)
def test_locked_legs_ride_the_platforms_sea(name: str) -> None:
    """The paper's uncontrolled baseline at each scale: legs locked at home over 20 s of the platform's own sea; the closures
    stay closed relative to the size, no stop is hit, and the top is where forward kinematics puts it."""
    params, sea = _platform_file(name)
    s = platform_scale(params)
    plant = MultibodyPlant(params, _sea(params, sea, ramp_time=1.0))
    plant.lock_legs(params.home_leg_lengths)
    worst = 0.0
    for k in range(2000):
        plant.step(np.zeros(6), 0.01)
        if k % 10 == 0:
            worst = max(worst, plant.closure_residual())
    out = plant.outputs()
    assert worst < 1e-8 * s.length and out.end_stop_hits == 0
    p_fk, q_fk = kin.forward_kinematics(params, params.home_leg_lengths, out.base_p, out.base_q, guess=(out.top_p, out.top_q))
    assert np.linalg.norm(out.top_p - p_fk) < 1e-7 * s.length and np.linalg.norm(out.top_q - q_fk) < 1e-6


@pytest.mark.parametrize("name", list(SCALES))
def test_the_rigid_plant_holds_home_under_gravity_compensation(name: str) -> None:
    """Eq. (3): J_T^-T of the top's and payload's weight holds home at any scale; the deck carries that weight."""
    params = SCALES[name]
    weight = (params.top.mass + params.payload.mass) * params.gravity
    plant = RigidPlant(params, StillBase())
    f = kin.home_weight_forces(params, params.top.mass + params.payload.mass)
    for _ in range(100):
        plant.step(f, 0.01)
    out = plant.outputs()
    assert np.linalg.norm(out.top_p - params.home_position) < 1e-9 * platform_scale(params).length  # rounding, grown: unstable
    assert out.deck_wrench[2] == pytest.approx(-weight, rel=1e-12) and out.end_stop_hits == 0


def test_report_units_follow_the_magnitude() -> None:
    """The summary's and plots' units: a bench hexapod's micrometres and newtons, a gangway's millimetres and kilonewtons."""
    from cosim.report.units import FORCE, LENGTH, axis_unit, with_prefix

    assert with_prefix(6.9e-5, LENGTH) == "69 um" and with_prefix(0.0048, LENGTH) == "4.8 mm" and with_prefix(0.5, LENGTH) == "500 mm"
    assert with_prefix(1.2, LENGTH) == "1.2 m" and with_prefix(1.6e-8, LENGTH) == "16 nm" and with_prefix(-2e-3, LENGTH) == "-2 mm"
    assert with_prefix(19635.7, FORCE) == "19.6 kN" and with_prefix(0.862, FORCE) == "0.862 N"
    assert with_prefix(None, FORCE) == "n/a" and with_prefix(float("nan"), LENGTH) == "n/a" and with_prefix(0.0, LENGTH) == "0 m"
    assert axis_unit([0.0, -0.45, 0.2], LENGTH) == (1e-3, "mm") and axis_unit([3e-5, float("nan")], LENGTH) == (1e-6, "um")
    assert (
        axis_unit(np.array([[1.2e4, -4.5e4]]), FORCE) == (1e3, "kN")
        and axis_unit([], FORCE) == (1.0, "N")
        and axis_unit([0.0], LENGTH) == (1.0, "m")
    )
