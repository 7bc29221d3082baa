"""Physics checks of the Pinocchio closed-chain plant (model/multibody.py, model/mechanism.py).

Each test compares against something computed another way: the rigid eq. (3) plant in the
massless-leg limit, virtual work through the kinematic Jacobian, conservation of energy,
Newton's law for the whole mechanism at rest, forward kinematics for locked legs.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from model import kinematics as kin
from model.base_motion import PaperWaves, StillBase
from model.multibody import MultibodyPlant
from model.parameters import StewartParameters
from model.plant import PlantInputError
from model.rigid import RigidPlant
from model.scale import anchor_lever

Q0 = np.array([1.0, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def params() -> StewartParameters:
    return StewartParameters()


def _exp_quat(phi: np.ndarray) -> np.ndarray:
    angle = np.linalg.norm(phi)
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * phi / angle]) if angle > 0 else Q0.copy()


def _random_top_state(rng: np.random.Generator, params: StewartParameters, base) -> tuple[np.ndarray, ...]:
    """A top pose near home carried by the base, and a random twist (world v, body omega)."""
    p = base.p + base.R @ np.asarray(params.home_position) + rng.uniform(-0.01, 0.01, 3)
    q = kin.quat_multiply(_exp_quat(rng.uniform(-0.05, 0.05, 3)), base.q)
    return p, q, rng.uniform(-0.05, 0.05, 3), rng.uniform(-0.3, 0.3, 3)


# ---- 3. massless-leg limit ----------------------------------------------------------
def test_massless_legs_match_the_rigid_plant(params: StewartParameters) -> None:
    light = params.with_updates({"legs": {"cylinder_mass": 0.2e-6, "piston_mass": 0.1e-6, "damping": 0.0}})
    waves = PaperWaves(sigma_p=light.sigma_p)
    rigid, multibody = RigidPlant(light, waves), MultibodyPlant(light, waves)
    rng = np.random.default_rng(3)
    for _ in range(8):
        t = rng.uniform(0.0, 50.0)
        p, q, v, omega = _random_top_state(rng, light, waves(t))
        forces = rng.uniform(-30.0, 30.0, 6) + 6.0  # around the static forces, both signs
        a_r, dw_r = rigid.accelerations(t, p, q, v, omega, forces)
        a_m, dw_m = multibody.accelerations(t, p, q, v, omega, forces)
        assert np.linalg.norm(a_m - a_r) <= 1e-4 * np.linalg.norm(a_r) + 1e-8
        assert np.linalg.norm(dw_m - dw_r) <= 1e-4 * np.linalg.norm(dw_r) + 1e-8
        assert np.linalg.norm(dw_r) > 1.0  # a state where the rotation matters


def test_leg_masses_change_the_accelerations(params: StewartParameters) -> None:
    """The same comparison with the real leg masses must fail by far: the test above is not vacuous."""
    rigid, multibody = RigidPlant(params, StillBase()), MultibodyPlant(params, StillBase())
    forces = np.full(6, 8.0)
    a_r, _ = rigid.accelerations(0.0, params.home_position, Q0, np.zeros(3), np.zeros(3), forces)
    a_m, _ = multibody.accelerations(0.0, params.home_position, Q0, np.zeros(3), np.zeros(3), forces)
    assert np.linalg.norm(a_m - a_r) > 0.1 * np.linalg.norm(a_r)


# ---- 4. static equilibrium ----------------------------------------------------------
def _virtual_work_forces(params: StewartParameters, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Leg forces holding top + legs at rest, by virtual work: J_T^T f = -sum_k J_k^T m_k g (base at the origin, still).

    J_k maps the top twist (world v, world w) to the CoM velocity of body k: the top centre, each cylinder's
    CoM at ``cf l0`` from B_i along the leg, each piston's CoM at ``(1 - pf) l0`` below the top anchor.
    """
    legs, g = params.legs, np.array([0.0, 0.0, -params.gravity])
    R = kin.quat_to_rot(q)
    rhs = np.zeros(6)
    rhs[:3] -= params.top.mass * g
    for i in range(6):
        a = R @ params.top_anchors[i]
        L = p + a - params.base_anchors[i]
        length = np.linalg.norm(L)
        n = L / length
        J_anchor = np.hstack([np.eye(3), -kin.skew(a)])  # velocity of the top anchor
        J_n = (np.eye(3) - np.outer(n, n)) @ J_anchor / length  # rate of the leg direction n
        l0 = params.home_leg_lengths[i]
        J_cyl = legs.cylinder_com_fraction * l0 * J_n
        J_pis = J_anchor - (1 - legs.piston_com_fraction) * l0 * J_n
        rhs -= J_cyl.T @ (legs.cylinder_mass * g) + J_pis.T @ (legs.piston_mass * g)
    J_T = kin.top_jacobian(params, p, q, np.zeros(3), Q0)
    return np.linalg.solve(J_T.T, rhs)


def test_holding_forces_balance_the_mechanism(params: StewartParameters) -> None:
    plant = MultibodyPlant(params, StillBase())
    f = plant.holding_forces()
    a, dw = plant.accelerations(0.0, params.home_position, Q0, np.zeros(3), np.zeros(3), f)
    assert np.linalg.norm(a) < 1e-9 and np.linalg.norm(dw) < 1e-9
    f_vw = _virtual_work_forces(params, np.asarray(params.home_position), Q0)
    assert np.linalg.norm(f - f_vw) <= 1e-9 * np.linalg.norm(f_vw)
    # legs' weights matter: the top alone would need less
    top_only = kin.leg_forces(params, [0, 0, params.top.mass * params.gravity], [0, 0, 0], params.home_position, Q0, [0, 0, 0], Q0)
    assert np.all(f > top_only + 0.1)


def test_holding_forces_off_home_agree_with_virtual_work(params: StewartParameters) -> None:
    plant = MultibodyPlant(params, StillBase())
    rng = np.random.default_rng(4)
    p, q, _, _ = _random_top_state(rng, params, StillBase()(0.0))
    plant.set_top_state(p, q, np.zeros(3), np.zeros(3))
    f, f_vw = plant.holding_forces(), _virtual_work_forces(params, p, q)
    assert np.linalg.norm(f - f_vw) <= 1e-9 * np.linalg.norm(f_vw)


def test_equilibrium_is_unstable_under_constant_forces(params: StewartParameters) -> None:
    """Held at the static forces, a 1 um nudge grows to centimetres within about a second (no stiffness)."""
    plant = MultibodyPlant(params, StillBase())
    f = plant.holding_forces()
    p0 = np.asarray(params.home_position)
    plant.set_top_state(p0 + np.array([1e-6, 0.0, 0.0]), Q0, np.zeros(3), np.zeros(3))
    drift = []
    for _ in range(150):
        plant.step(f, 0.01)
        drift.append(np.linalg.norm(plant.outputs().top_p - p0))
    assert drift[9] < 1e-4  # still near home after 0.1 s ...
    assert drift[-1] > 1e-2  # ... gone after 1.5 s


# ---- deck wrench --------------------------------------------------------------------
def test_deck_wrench_at_rest_is_the_weight(params: StewartParameters) -> None:
    """At rest the deck carries the whole weight (top + legs + offset payload) at the mechanism's centre of mass."""
    loaded = params.with_updates({"payload": {"mass": 6.5, "offset": (0.02, -0.015, 0.03)}})
    plant = MultibodyPlant(loaded, StillBase())
    plant.step(plant.holding_forces(), 0.01)
    out = plant.outputs()
    legs = loaded.legs
    home = np.asarray(loaded.home_position)
    masses, centres = [loaded.top.mass, 6.5], [home, home + np.array([0.02, -0.015, 0.03])]
    for i in range(6):
        B, T = loaded.base_anchors[i], loaded.top_anchors[i] + loaded.home_position
        n, l0 = (T - B) / np.linalg.norm(T - B), loaded.home_leg_lengths[i]
        masses += [legs.cylinder_mass, legs.piston_mass]
        centres += [B + legs.cylinder_com_fraction * l0 * n, B + legs.piston_com_fraction * l0 * n]
    weight = sum(masses) * np.array([0.0, 0.0, -loaded.gravity])
    moment = sum(m * np.cross(c, [0.0, 0.0, -loaded.gravity]) for m, c in zip(masses, centres, strict=True))
    assert np.linalg.norm(out.top_v) < 1e-9  # still at rest after the step
    np.testing.assert_allclose(out.deck_wrench[:3], weight, rtol=0, atol=1e-9 * np.linalg.norm(weight))
    np.testing.assert_allclose(out.deck_wrench[3:], moment, rtol=0, atol=1e-9 * np.linalg.norm(weight))
    assert np.linalg.norm(moment) > 1.0


def test_deck_wrench_follows_newton_for_the_whole_mechanism(params: StewartParameters) -> None:
    """Moving base, free legs: deck force = total weight - rate of the mechanism's momentum (finite difference)."""
    waves = PaperWaves(sigma_p=params.sigma_p)
    plant = MultibodyPlant(params, waves, substep=1e-3, t0=3.0)
    f = plant.holding_forces() + np.array([3.0, -2.0, 1.0, 0.5, -1.0, 2.0])
    total = sum(inertia.mass for inertia in plant.free.full.inertias)  # the base body is massless in the full model

    def momentum() -> np.ndarray:
        """Linear momentum of everything but the base (Pinocchio's CoM velocity of the full model, world frame)."""
        return plant.momentum()

    h = 1e-3
    plant.step(f, h)
    P0 = momentum()
    plant.step(f, h)
    F = plant.outputs().deck_wrench[:3]
    plant.step(f, h)
    dP = (momentum() - P0) / (2 * h)
    expected = total * np.array([0.0, 0.0, -params.gravity]) - dP
    assert np.linalg.norm(F - expected) < 1e-4 * np.linalg.norm(expected)


# ---- 5. energy ----------------------------------------------------------------------
def test_energy_is_conserved_with_conservative_leg_springs(params: StewartParameters) -> None:
    """No damping, leg springs f = -k (l - l0) applied at every dynamics evaluation, gravity on, base still.

    RK4 at 0.5 ms over 5 s: the drift is RK4's h^5 truncation error on the fastest spring mode (~29 Hz; measured
    4.7e-6 J at 1 ms, 1.5e-7 J at 0.5 ms over 2 s). The lowest natural frequency (leg masses included) is checked >= 5 Hz.
    """
    free = params.with_updates({"legs": {"damping": 0.0}})
    l0 = free.home_leg_lengths
    k = 4000.0

    def spring(t: float, lengths: np.ndarray, rates: np.ndarray) -> np.ndarray:
        return -k * (lengths - l0)

    plant = MultibodyPlant(free, StillBase(), substep=5e-4, integrator="rk4", leg_force_hook=spring)
    # lowest natural frequency about home: K = k J^T J against the mechanism's mass matrix in top coordinates
    G = np.column_stack([plant.assemble(plant.node(), free.home_position, Q0, e[:3], e[3:])[1] for e in np.eye(6)])
    M = G.T @ plant.free.mass_matrix(plant.q) @ G
    J = kin.top_jacobian(free, free.home_position, Q0, np.zeros(3), Q0)
    w_min = np.sqrt(np.min(np.linalg.eigvals(np.linalg.solve(M, k * J.T @ J)).real))
    assert w_min / (2 * np.pi) >= 5.0

    rng = np.random.default_rng(5)
    plant.set_top_state(np.asarray(free.home_position), Q0, rng.uniform(-0.15, 0.15, 3), rng.uniform(-1.5, 1.5, 3))
    full = plant.free
    kinetic0 = pin.computeKineticEnergy(full.full, full.full_data, *plant.world_state())  # the base is still: all of it is the mechanism's
    spring_energy, energy = [], []
    for _ in range(500):
        out = plant.outputs()
        es = 0.5 * k * np.sum((out.leg_lengths - l0) ** 2)
        spring_energy.append(es)
        energy.append(out.energy + es)
        plant.step(np.zeros(6), 0.01)
    energy, spring_energy = np.array(energy), np.array(spring_energy)
    scale = kinetic0 + np.ptp(spring_energy)
    assert kinetic0 >= 0.1 * np.ptp(spring_energy)
    assert np.ptp(spring_energy) > 0.1 * kinetic0  # the springs did work: energy moved between forms
    assert np.max(np.abs(energy - energy[0])) < 1e-4 * scale


# ---- 6. loop closure over the paper's waves with locked legs ---------------------------
def test_closure_stays_closed_with_locked_legs(params: StewartParameters) -> None:
    """60 s at the default substep and drift control (~8 s of test time, so not marked slow).

    The waves ramp in over 1 s: a velocity jump of the deck would be an impulse on the locked mechanism.
    """
    seconds = 60.0
    waves = PaperWaves(sigma_p=params.sigma_p, ramp_time=1.0)
    plant = MultibodyPlant(params, waves)
    plant.lock_legs(params.home_leg_lengths)
    worst = 0.0
    for k in range(round(seconds / 0.01)):
        plant.step(np.zeros(6), 0.01)
        if k % 10 == 0:
            worst = max(worst, plant.closure_residual())
    out = plant.outputs()
    assert worst < 1e-6 and out.closure_residual < 1e-6
    np.testing.assert_allclose(out.leg_lengths, params.home_leg_lengths, rtol=0, atol=1e-12)
    # the top is where forward kinematics puts it for those legs on this deck pose
    p_fk, q_fk = kin.forward_kinematics(params, params.home_leg_lengths, out.base_p, out.base_q, guess=(out.top_p, out.top_q))
    assert np.linalg.norm(out.top_p - p_fk) < 2e-6 and np.linalg.norm(out.top_q - q_fk) < 2e-5


def test_lock_at_other_lengths_moves_the_legs_and_release_frees_them(params: StewartParameters) -> None:
    plant = MultibodyPlant(params, StillBase())
    target = params.home_leg_lengths + np.array([0.01, 0.0, -0.005, 0.0, 0.008, 0.0])
    plant.lock_legs(target)
    out = plant.outputs()
    np.testing.assert_allclose(out.leg_lengths, target, rtol=0, atol=1e-12)
    assert out.closure_residual < 1e-12 and np.linalg.norm(out.top_p - params.home_position) > 1e-3
    plant.step(np.zeros(6), 0.5)
    np.testing.assert_allclose(plant.outputs().leg_lengths, target, rtol=0, atol=1e-12)
    plant.lock_legs(None)
    plant.step(np.zeros(6), 0.2)  # no forces: the platform sinks
    assert plant.outputs().leg_lengths.mean() < target.mean() - 0.01


def test_payload_ramp_updates_the_top_inertia(params: StewartParameters) -> None:
    loaded = params.with_updates({"payload": {"mass": 6.5, "ramp_time": 1.0}})
    plant = MultibodyPlant(loaded, StillBase())
    plant.lock_legs(loaded.home_leg_lengths)
    e0 = plant.outputs().energy
    plant.step(np.zeros(6), 0.5)
    half = plant.outputs()
    plant.step(np.zeros(6), 0.6)
    full = plant.outputs()
    z = loaded.home_position[2]
    assert full.energy - e0 == pytest.approx(6.5 * loaded.gravity * z, rel=1e-9)
    assert half.energy - e0 == pytest.approx(0.5 * 6.5 * loaded.gravity * z, rel=1e-9)
    m_mech = loaded.top.mass + 6.5 + 6 * (loaded.legs.cylinder_mass + loaded.legs.piston_mass)
    assert full.deck_wrench[2] == pytest.approx(-m_mech * loaded.gravity, rel=1e-9)


def test_outputs_are_consistent(params: StewartParameters) -> None:
    waves = PaperWaves(sigma_p=params.sigma_p)
    plant = MultibodyPlant(params, waves, t0=2.0)
    plant.step(plant.holding_forces(), 0.05)
    out = plant.outputs()
    base = waves(out.t)
    np.testing.assert_allclose(out.base_p, base.p, atol=1e-15)
    np.testing.assert_allclose(out.leg_lengths, kin.leg_lengths(params, out.top_p, out.top_q, base.p, base.q), atol=1e-9)
    J = kin.jacobian(params, out.top_p, out.top_q, base.p, base.q)
    twist = np.concatenate([out.top_v, kin.quat_to_rot(out.top_q) @ out.top_omega, base.v, base.omega])
    # leg rates are the prismatic joint velocities: they differ from J twist only by the velocity-level closure drift
    np.testing.assert_allclose(out.leg_rates, J @ twist, rtol=0, atol=1e-6)
    assert out.closure_residual == pytest.approx(plant.closure_residual(), abs=1e-15)
    # the dimensionless J_T's (rotation columns over the anchors' lever: model.scale), not the raw one of m and rad columns
    lever = anchor_lever(params.top_anchors, params.base_anchors)
    assert out.jacobian_cond == pytest.approx(np.linalg.cond(J[:, :6] @ np.diag([1, 1, 1, 1 / lever, 1 / lever, 1 / lever])))
    assert abs(np.linalg.norm(out.top_q) - 1) < 1e-12 and out.end_stop_hits == 0


# ---- bad input ----------------------------------------------------------------------
def test_bad_inputs_are_named(params: StewartParameters) -> None:
    plant = MultibodyPlant(params, StillBase())
    with pytest.raises(PlantInputError, match="forces"):
        plant.step(np.array([0, 0, np.nan, 0, 0, 0]), 0.01)
    with pytest.raises(PlantInputError, match="forces"):
        plant.step(np.zeros(5), 0.01)
    for H in (0.0, -0.01, float("nan")):
        with pytest.raises(PlantInputError, match="H"):
            plant.step(np.zeros(6), H)
    with pytest.raises(PlantInputError, match="lengths"):
        plant.lock_legs(np.ones(3))
    with pytest.raises(PlantInputError, match="lengths"):
        plant.lock_legs(params.home_leg_lengths + np.array([0.15, -0.15, 0.15, -0.15, 0.15, -0.15]))  # out of reach
    with pytest.raises(PlantInputError, match="integrator"):
        MultibodyPlant(params, StillBase(), integrator="rk45")
    with pytest.raises(PlantInputError, match="H"):
        MultibodyPlant(params, StillBase(), substep=0.0)


def test_reusing_the_outputs_solve_changes_nothing(params: StewartParameters) -> None:
    """step() reuses the constraint solve of outputs() at the same state (other forces: one back-substitution).

    Two plants, same forces; one reads outputs() before every step, the other never: the states must agree to round-off.
    """
    waves = PaperWaves(sigma_p=params.sigma_p, ramp_time=1.0)
    read, unread = MultibodyPlant(params, waves, t0=0.5), MultibodyPlant(params, waves, t0=0.5)
    f0 = read.holding_forces()
    for k in range(20):
        forces = f0 + np.sin(np.arange(6) + k)  # a new force every step: the reused solve must be corrected
        read.outputs()
        read.step(forces, 0.01)
        unread.step(forces, 0.01)
    assert np.linalg.norm(read.v) > 1e-3  # it moved
    np.testing.assert_allclose(read.q, unread.q, rtol=0, atol=1e-13)
    np.testing.assert_allclose(read.v, unread.v, rtol=0, atol=1e-11)


def test_payload_inertia_matches_the_payload_module(params: StewartParameters) -> None:
    """The plant's top inertia (interpolated in dynamic parameters) is model.payload's body at every share, ramped or not."""
    from model.base_nodes import payload_shares
    from model.payload import payload_fraction, top_with_payload

    for ramp in (2.0, 0.0):
        loaded = params.with_updates({"payload": {"mass": 6.5, "offset": (0.02, -0.015, 0.03), "ramp_time": ramp}})
        plant = MultibodyPlant(loaded, StillBase())
        mech = plant.free
        for t in (0.0, 0.3, 1.0, 1.7, 2.0, 5.0):
            assert payload_shares(loaded, np.array([t]))[0] == payload_fraction(loaded, t)
            mech.set_payload(payload_fraction(loaded, t))
            body = top_with_payload(loaded, t)
            S = kin.skew(body.com)
            expected = pin.Inertia(body.mass, body.com, body.inertia + body.mass * S @ S).matrix()
            got = mech.top_inertia().matrix()
            np.testing.assert_allclose(got, expected, rtol=0, atol=1e-13 * np.abs(expected).max())
        assert body.mass > loaded.top.mass + 6.0  # the payload is in


def test_forces_changed_in_place_are_seen(params: StewartParameters) -> None:
    """A caller that reuses one force array (writing new forces into it) gets the same motion as one passing fresh arrays."""
    waves = PaperWaves(sigma_p=params.sigma_p, ramp_time=1.0)
    reused, fresh = MultibodyPlant(params, waves, t0=0.5), MultibodyPlant(params, waves, t0=0.5)
    f0 = reused.holding_forces()
    buffer = f0.copy()
    for k in range(10):
        buffer[:] = f0 + np.cos(np.arange(6) * k)
        reused.outputs()
        fresh.outputs()
        reused.step(buffer, 0.01)
        fresh.step(buffer.copy(), 0.01)
    np.testing.assert_array_equal(reused.q, fresh.q)
    np.testing.assert_array_equal(reused.v, fresh.v)
