"""The rigid-body reference plant, eq. (3)."""

from __future__ import annotations

import numpy as np
import pytest

from model import kinematics as kin
from model.base_motion import PaperWaves, StillBase
from model.parameters import StewartParameters
from model.payload import top_with_payload
from model.plant import PlantInputError
from model.rigid import RigidPlant

P = StewartParameters()


def _home_forces(params: StewartParameters) -> np.ndarray:
    return kin.home_weight_forces(params, top_with_payload(params, 0.0).mass)


def test_accelerations_match_newton_euler_about_the_com() -> None:
    """With an offset payload, the equations about the centre agree with Newton-Euler about the CoM."""
    payload = {"mass": 6.5, "offset": [0.01, -0.02, 0.03], "inertia": [1e-3, 2e-3, 2.5e-3]}
    params = P.with_updates({"payload": payload, "legs": {"damping": 0.0}})
    plant = RigidPlant(params, StillBase())
    rng = np.random.default_rng(0)
    for _ in range(20):
        p = np.asarray(params.home_position) + rng.uniform(-0.02, 0.02, 3)
        q = kin.rot_to_quat(kin.euler_to_rot(rng.uniform(-0.2, 0.2, 3)))
        v, w, f = rng.normal(size=3) * 0.1, rng.normal(size=3), rng.normal(size=6) * 10
        a_O, dw = plant.accelerations(0.0, p, q, v, w, f)
        # independent: total wrench about the CoM, Euler's equation there, then shift to the centre
        body = top_with_payload(params, 0.0)
        R = kin.quat_to_rot(q)
        L = kin.leg_vectors(params, p, q, [0, 0, 0], [1, 0, 0, 0])
        forces = f[:, None] * L / np.linalg.norm(L, axis=1)[:, None]
        c_w = R @ body.com
        F = forces.sum(0) + body.mass * np.array([0, 0, -params.gravity])
        tau_c = np.cross(params.top_anchors @ R.T - c_w, forces).sum(0)
        Sc = kin.skew(body.com)
        I_c = body.inertia + body.mass * Sc @ Sc  # I_O - M S(c)^T S(c)
        dw_ref = np.linalg.solve(I_c, R.T @ tau_c - np.cross(w, I_c @ w))
        a_c = F / body.mass
        w_w, dw_w = R @ w, R @ dw_ref
        a_O_ref = a_c - np.cross(dw_w, c_w) - np.cross(w_w, np.cross(w_w, c_w))
        assert np.allclose(dw, dw_ref, rtol=1e-10, atol=1e-10)
        assert np.allclose(a_O, a_O_ref, rtol=1e-10, atol=1e-12)


def test_static_forces_hold_home_and_weight_reaches_the_deck() -> None:
    """J_T^-T of the weight holds the top at home; the deck carries exactly that weight."""
    plant = RigidPlant(P, StillBase())
    f = _home_forces(P)
    a, dw = plant.accelerations(0.0, plant.p, plant.q, plant.v, plant.omega, f)
    assert np.max(np.abs(a)) < 1e-12 and np.max(np.abs(dw)) < 1e-9
    plant.step(f, 0.01)
    out = plant.outputs()
    assert np.allclose(out.deck_wrench[:3], [0, 0, -P.top.mass * P.gravity], atol=1e-9)
    assert np.allclose(out.deck_wrench[3:], 0, atol=1e-9)  # weight acts on the base axis


def test_rk4_conserves_energy_of_a_free_flight() -> None:
    """No forces, no damping: the top flies ballistically; mechanical energy is conserved by RK4."""
    params = P.with_updates({"legs": {"damping": 0.0}})
    plant = RigidPlant(params, StillBase(), substep=1e-3, end_stops=False)  # the flight passes every stop
    plant.v = np.array([0.1, -0.2, 0.5])
    plant.omega = np.array([3.0, -2.0, 5.0])  # asymmetric spin: gyroscopic term active
    e0 = plant.outputs().energy
    for _ in range(50):
        plant.step(np.zeros(6), 0.01)
    out = plant.outputs()
    assert abs(out.energy - e0) < 1e-9 * abs(e0) + 1e-12
    assert np.isclose(out.top_v[2], 0.5 - params.gravity * 0.5, rtol=1e-10)


def test_locked_legs_follow_the_base() -> None:
    """Locked legs: leg lengths stay put and the top rides the base (the paper's uncontrolled baseline)."""
    plant = RigidPlant(P, PaperWaves())
    plant.lock_legs(P.home_leg_lengths)
    for _ in range(120):
        plant.step(np.zeros(6), 0.01)
    out = plant.outputs()
    assert np.allclose(out.leg_lengths, P.home_leg_lengths, atol=1e-11)
    assert np.allclose(out.leg_rates, 0, atol=1e-10)
    assert np.linalg.norm(out.top_p - np.asarray(P.home_position)) > 1e-3  # the base carried it away


def test_end_stops_are_counted() -> None:
    """Pushing the top far up drives every leg into its end stop: six hits, reported."""
    plant = RigidPlant(P, StillBase())
    f = _home_forces(P) * 3
    for _ in range(60):
        plant.step(f, 0.01)
    out = plant.outputs()
    assert out.end_stop.all() and out.end_stop_hits == 6


@pytest.mark.parametrize(
    ("forces", "H", "match"),
    [
        (np.full(6, np.nan), 0.01, "forces: non-finite"),
        (np.zeros(5), 0.01, r"forces: expected shape \(6,\)"),
        (np.zeros(6), 0.0, "H: the step must be a positive"),
        (np.zeros(6), float("inf"), "H: the step must be a positive"),
    ],
)
def test_bad_inputs_name_the_argument(forces: np.ndarray, H: float, match: str) -> None:
    plant = RigidPlant(P, StillBase())
    with pytest.raises(PlantInputError, match=match):
        plant.step(forces, H)


def test_payload_ramp() -> None:
    params = P.with_updates({"payload": {"mass": 6.5, "ramp_time": 2.0}})
    assert np.isclose(top_with_payload(params, 1.0).mass, P.top.mass + 3.25)
    assert np.isclose(top_with_payload(params, 5.0).mass, P.top.mass + 6.5)
