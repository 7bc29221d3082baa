"""End stops enforced (model/end_stops.py) on both plants.

Checks: a leg driven past its stroke ends on it (to forward kinematics' tolerance) and stays there; the impact
is inelastic (the stopped leg's rate is zero after it, kinetic energy does not grow, the closures hold); the
multibody plant in the massless-leg limit and the rigid plant give the same post-impact twist (two independent
computations: Pinocchio's mass matrix and constraint Jacobians against eq. 3's top inertia and J_T); the compiled
and the Python loops agree through contacts; the 200 kg case of the main job keeps every leg within its stroke.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from model import kinematics as kin
from model.base_motion import PaperWaves, StillBase
from model.multibody import MultibodyPlant
from model.parameters import StewartParameters
from model.rigid import RigidPlant

SCENARIOS = Path(__file__).resolve().parents[1] / "cosim" / "scenarios"
Q0 = np.array([1.0, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def params() -> StewartParameters:
    return StewartParameters()


def _penetration(params: StewartParameters, lengths: np.ndarray) -> float:
    return float(np.max(np.abs(lengths - params.home_leg_lengths)) - params.legs.stroke)


@pytest.mark.parametrize("plant_type", ["rigid", "multibody"])
def test_legs_pushed_out_rest_on_their_stops(params: StewartParameters, plant_type: str) -> None:
    """Three times the forces that hold the top at home push every leg onto its upper stop: it stays there, at rest."""
    if plant_type == "rigid":
        plant = RigidPlant(params, StillBase())
        f = 3.0 * kin.home_weight_forces(params, params.top.mass)
    else:
        plant = MultibodyPlant(params, StillBase())
        f = 3.0 * plant.holding_forces()
    worst = -np.inf
    for _ in range(150):
        plant.step(f, 0.01)
        out = plant.outputs()
        worst = max(worst, _penetration(params, out.leg_lengths))
    assert worst < 1e-9  # never past a stop at a step's end
    np.testing.assert_allclose(out.leg_lengths, params.home_leg_lengths + params.legs.stroke, rtol=0, atol=1e-9)
    assert out.end_stop.all() and out.end_stop_hits == 6  # each leg entered its stop once and stayed
    assert np.abs(out.leg_rates).max() < 1e-9 and np.linalg.norm(out.top_v) < 1e-9
    assert out.closure_residual < 1e-9


def test_unenforced_stops_are_passed(params: StewartParameters) -> None:
    """The same push with the stops only counted drives the legs far past them (the test above is not vacuous)."""
    plant = RigidPlant(params, StillBase(), end_stops=False)
    f = 3.0 * kin.home_weight_forces(params, params.top.mass)
    for _ in range(60):
        plant.step(f, 0.01)
    assert _penetration(params, plant.outputs().leg_lengths) > 0.05


def _past_the_stop(params: StewartParameters) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A top pose with leg 1 just past its upper stop (others within), and a twist that lengthens leg 1 fast."""
    lengths = params.home_leg_lengths + np.array([params.legs.stroke + 2e-4, 0.01, -0.01, 0.02, 0.0, -0.02])
    p, q = kin.forward_kinematics(params, lengths)
    J = kin.top_jacobian(params, p, q, np.zeros(3), Q0)
    twist = np.linalg.solve(J, np.array([0.4, 0.1, -0.2, 0.05, 0.1, -0.1]))  # leg rates [m/s], leg 1 outward
    return p, q, twist[:3], kin.quat_to_rot(q).T @ twist[3:]


def test_the_impact_is_inelastic_and_agrees_between_the_plants(params: StewartParameters) -> None:
    """Leg 1 hits its stop at 0.4 m/s: afterwards its rate is zero, the other legs move on, no kinetic energy is gained.

    Rigid plant and the multibody plant with nearly massless legs: same impulse (a 1 us step, so the integrators play no part).
    """
    light = params.with_updates({"legs": {"cylinder_mass": 0.2e-6, "piston_mass": 0.1e-6, "damping": 0.0}})
    p, q, v, omega = _past_the_stop(light)
    rigid = RigidPlant(light, StillBase())
    rigid.p, rigid.q, rigid.v, rigid.omega = p, q, v, omega
    multibody = MultibodyPlant(light, StillBase())
    multibody.set_top_state(p, q, v, omega)
    e_before = rigid.outputs().energy
    f = kin.home_weight_forces(light, light.top.mass)
    for plant in (rigid, multibody):
        plant.step(f, 1e-6)
    out_r, out_m = rigid.outputs(), multibody.outputs()
    for out in (out_r, out_m):
        assert out.leg_lengths[0] == pytest.approx(light.home_leg_lengths[0] + light.legs.stroke, abs=1e-9)
        assert abs(out.leg_rates[0]) < 1e-9
        assert np.abs(out.leg_rates[1:]).max() > 0.01  # the others are free
        assert out.end_stop.tolist() == [True, False, False, False, False, False]
    assert out_r.energy < e_before - 1e-4  # inelastic: kinetic energy lost (gravity's work over 1 us is ~1e-5 J)
    scale = np.linalg.norm(out_r.top_v) + np.linalg.norm(out_r.top_omega)
    assert np.linalg.norm(out_m.top_v - out_r.top_v) < 1e-4 * scale
    assert np.linalg.norm(out_m.top_omega - out_r.top_omega) < 1e-4 * scale
    np.testing.assert_allclose(out_m.leg_rates, out_r.leg_rates, rtol=0, atol=1e-4 * scale)
    assert out_m.closure_residual < 1e-9


def test_leg_masses_change_the_impulse(params: StewartParameters) -> None:
    """With the real leg masses the post-impact twist differs from the rigid plant's: the comparison above is not vacuous."""
    free = params.with_updates({"legs": {"damping": 0.0}})
    p, q, v, omega = _past_the_stop(free)
    rigid, multibody = RigidPlant(free, StillBase()), MultibodyPlant(free, StillBase())
    rigid.p, rigid.q, rigid.v, rigid.omega = p, q, v, omega
    multibody.set_top_state(p, q, v, omega)
    f = kin.home_weight_forces(free, free.top.mass)
    for plant in (rigid, multibody):
        plant.step(f, 1e-6)
    out_r, out_m = rigid.outputs(), multibody.outputs()
    assert abs(out_m.leg_rates[0]) < 1e-9
    assert np.linalg.norm(out_m.leg_rates - out_r.leg_rates) > 1e-2


@pytest.mark.parametrize("substep", [1e-2, 2.5e-3])
def test_compiled_and_python_loops_agree_through_contacts(params: StewartParameters, substep: float) -> None:
    """A strong push and release over the waves: legs enter and leave their stops; both loops give the same states."""
    waves = PaperWaves(sigma_p=params.sigma_p, ramp_time=0.2)
    fast = MultibodyPlant(params, waves, substep=substep, backend="compiled")
    slow = MultibodyPlant(params, waves, substep=substep, backend="python")
    f0 = slow.holding_forces()
    for k in range(60):
        f = f0 * (3.0 if (k // 15) % 2 == 0 else -1.0) + 3.0 * np.sin(np.arange(6) + k)
        fast.step(f, 0.01)
        slow.step(f, 0.01)
        np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=1e-10)
        np.testing.assert_allclose(fast.v, slow.v, rtol=0, atol=1e-8)
    of, os_ = fast.outputs(), slow.outputs()
    assert of.end_stop_hits == os_.end_stop_hits >= 12  # both stops reached, by every leg
    assert _penetration(params, os_.leg_lengths) < 1e-9


def test_heavy_payload_stays_within_the_stroke(tmp_path: Path) -> None:
    """The main job with 200 kg ramped in over 30 s (the legs cannot hold it): the top sinks onto the lower stops and rests
    there, the run completes, no leg leaves its stroke. 40 s: the ramp and 10 s fully loaded, until the waves start (once
    they move the base, the saturated legs tip the loaded top over, through the deck's plane: the model has no top-deck
    contact, so that part is not a test of the stops)."""
    from cosim.execution.runner import run_scenario_file

    text = (SCENARIOS / "paper_controlled_multibody.yaml").read_text()
    for old, new in (("mass: 6.5", "mass: 200.0"), ("duration: 170.0", "duration: 40.0"), ("plots: true", "plots: false")):
        assert old in text
        text = text.replace(old, new)
    scenario = tmp_path / "heavy.yaml"
    scenario.write_text(text)
    (outcome,) = run_scenario_file(scenario, tmp_path / "out", animation=False, progress=False)
    assert outcome.result.completed, outcome.result.stop_reason
    series = np.genfromtxt(tmp_path / "out" / "timeseries.csv", delimiter=",", names=True)
    params = StewartParameters()
    lengths = np.column_stack([series[f"leg{i}_length_m"] for i in range(1, 7)])
    assert np.max(np.abs(lengths - params.home_leg_lengths)) - params.legs.stroke < 1e-3
    assert outcome.metrics["end_stop_hits"] >= 6
    np.testing.assert_allclose(lengths[-1], params.home_leg_lengths - params.legs.stroke, rtol=0, atol=1e-9)  # on the lower stops
