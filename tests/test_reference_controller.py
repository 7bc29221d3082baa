"""The Python reference controller (fmu.reference): CONTROLLER.md's algorithm in closed loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fmu.design.gains import rotation_gains
from fmu.design.rotation import RotationGains
from fmu.design.rotation_verification import sampled_rotation_matrix
from fmu.design.verification import sampled_translation_matrix
from fmu.hold_pose import hold_pose
from fmu.reference import ControllerInputError, ReferenceController
from model import kinematics as kin
from model.base_motion import StillBase
from model.parameters import StewartParameters
from model.rigid import RigidPlant
from model.signals import ControllerInputs

UNIT_Q = np.array([1.0, 0.0, 0.0, 0.0])
PAPER = StewartParameters().controller.configurations["paper"].rotation  # eq. (22)'s k1, k2 on the bare top

NO_FF = {"ff_damping": 0.0, "ff_cylinder_mass": 0.0, "ff_piston_mass": 0.0}
PAPER_LAW = {"jacobian_lead": 0.0}  # eq. (10) at the measured pose, as the paper configuration (fmu/hold_pose.py)
"""the legs' feed-forwards off: the rigid plant's legs are massless, and these checks are of the feedback laws"""


def _paper_gains(k1: float = PAPER.k1, k2: float = PAPER.k2) -> RotationGains:
    """Eq. (22) alone with the same k1, k2 on every axis (the ``paper`` configuration's form)."""
    return RotationGains(np.full(3, k1), np.full(3, k2), np.zeros((3, 0)), ())


@pytest.fixture(scope="module")
def params() -> StewartParameters:
    return StewartParameters()


def _inputs(params: StewartParameters, dp=(0.0, 0.0, 0.0), v=(0.0, 0.0, 0.0), q=UNIT_Q, omega=(0.0, 0.0, 0.0), **over) -> ControllerInputs:
    home = np.asarray(params.home_position)
    fields = dict(
        top_p=home + np.asarray(dp),
        top_q=np.asarray(q, dtype=float),
        top_v=np.asarray(v, dtype=float),
        top_omega=np.asarray(omega, dtype=float),
        base_p=np.zeros(3),
        base_q=UNIT_Q.copy(),
        base_v=np.zeros(3),
        base_omega=np.zeros(3),
        base_a=np.zeros(3),
        base_omega_dot=np.zeros(3),
        ref_p=home.copy(),
    )
    fields.update(over)
    return ControllerInputs(**fields)


class PointMass:
    """Translation-only test plant: m x'' = u_F + F_ext(t) - m g e_z, RK4 with u_F held over T.

    Rotation stays at identity (the reference's u_tau is zero then); good for the disturbance
    cases, where the rigid plant's rotation would only add a decoupled, decaying transient.
    """

    def __init__(self, mass: float, gravity: float, force=lambda t: np.zeros(3), substeps: int = 2) -> None:
        self.m, self.g, self.force, self.n = mass, gravity, force, substeps
        self.t, self.x, self.v = 0.0, np.zeros(3), np.zeros(3)

    def step(self, u: np.ndarray, T: float) -> None:
        h = T / self.n
        grav = np.array([0.0, 0.0, -self.m * self.g])

        def acc(t: float) -> np.ndarray:
            return (u + self.force(t) + grav) / self.m

        for _ in range(self.n):
            t, x, v = self.t, self.x, self.v
            k1x, k1v = v, acc(t)
            k2x, k2v = v + h / 2 * k1v, acc(t + h / 2)
            k3x, k3v = v + h / 2 * k2v, acc(t + h / 2)
            k4x, k4v = v + h * k3v, acc(t + h)
            self.x = x + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
            self.v = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
            self.t += h


def _run_point_mass(params, ctrl, plant, duration: float, ref=(0.0, 0.0, 0.0)):
    T = params.controller.sample_period
    n = round(duration / T)
    err = np.empty((n, 3))
    states = np.empty((n, 15))
    saturated = np.zeros(n, dtype=bool)
    ref_p = np.asarray(params.home_position) + np.asarray(ref)
    for k in range(n):
        out = ctrl.sample(_inputs(params, dp=plant.x, v=plant.v, ref_p=ref_p))
        err[k] = ref_p - (np.asarray(params.home_position) + plant.x)
        states[k] = ctrl.state
        saturated[k] = out.saturated
        plant.step(out.u_F, T)
        ctrl.advance()
    return err, states, saturated


# ---- the reference implements the loop that fmu.design.verification analyses -------------------
def test_reference_loop_equals_the_verified_sampled_matrix(params):
    """States of controller + ZOH double integrator (no gravity) follow the 21 x 21 expm-built transition exactly."""
    p = params.with_updates({"controller": {"gravity_feedforward": False}})
    ctrl = ReferenceController(p, **NO_FF)
    m = 4.0
    Phi = sampled_translation_matrix(ctrl.K, m, p)
    plant = PointMass(m, 0.0)
    plant.x, plant.v = np.array([0.01, -0.02, 0.005]), np.array([0.0, 0.1, -0.05])
    x_a = np.concatenate([plant.x, plant.v, np.zeros(15)])
    for _ in range(200):
        u = ctrl.sample(_inputs(p, dp=plant.x, v=plant.v)).u_F
        plant.step(u, p.controller.sample_period)
        ctrl.advance()
        x_a = Phi @ x_a
    np.testing.assert_allclose(np.concatenate([plant.x, plant.v, ctrl.state]), x_a, rtol=1e-9, atol=1e-12)


# ---- disturbance rejection (internal model) --------------------------------------------------------
def _rejection(params, force, plant_mass: float, periods: int, gravity: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Per axis: (peak error over the first sigma_p period, peak error over the last one) of ``periods``."""
    p = params if gravity else params.with_updates({"controller": {"gravity_feedforward": False}})
    plant = PointMass(plant_mass, p.gravity if gravity else 0.0, force)
    period = 2 * math.pi / p.sigma_p
    err, _, _ = _run_point_mass(p, ReferenceController(p, **NO_FF), plant, periods * period)
    n_period = round(period / p.controller.sample_period)
    return np.abs(err[:n_period]).max(axis=0), np.abs(err[-n_period:]).max(axis=0)


def test_translation_rejects_constant_and_resonant_disturbances(params):
    """x: constant force, y: sinusoid at sigma_p, z: at 2 sigma_p, with the unknown 6.5 kg on (the axes are decoupled):
    error after 10 periods < 1e-3 of its initial peak on every axis."""
    w = params.sigma_p

    def force(t: float) -> np.ndarray:
        return np.array([2.0, 1.5 * math.sin(w * t + 0.3), 3.0 * math.sin(2 * w * t - 0.7)])  # [N]

    peak, residual = _rejection(params, force, params.top.mass + 6.5, periods=11)
    assert np.all(peak > 1e-4)  # the disturbance did push the platform
    assert np.all(residual < 1e-3 * peak), (residual, peak)


def test_ramped_payload_under_gravity_is_rejected(params):
    """The 6.5 kg payload ramped in over 10 s against gravity (feed-forward for 1.36 kg only): the integrators take it."""
    g, m_pl = params.gravity, 6.5

    def force(t: float) -> np.ndarray:  # the plant has the full mass; this lifts the part of its weight not yet "on"
        return np.array([0.0, 0.0, m_pl * g * (1.0 - min(t / 10.0, 1.0))])

    peak, residual = _rejection(params, force, params.top.mass + m_pl, periods=8, gravity=True)
    assert peak[2] < params.legs.stroke  # stays inside the actuators' stroke
    assert residual[2] < 1e-3 * peak[2]


def test_a_frequency_outside_the_internal_model_is_not_rejected(params):
    """The check can fail: a sinusoid at 1.5 sigma_p leaves a steady residual well above 1e-3 of the peak."""
    w = 1.5 * params.sigma_p
    peak, residual = _rejection(params, lambda t: np.array([2.0 * math.sin(w * t), 0.0, 0.0]), params.top.mass + 6.5, periods=6)
    assert residual[0] > 1e-2 * peak[0]


# ---- rotation through the real Jacobian path -------------------------------------------------------
def test_quaternion_law_brings_a_30_degree_tilt_to_rest_on_the_rigid_plant(params):
    """RigidPlant (f = J_T^-T [u_F; R u_tau], undamped legs, gravity), still base: 30 deg tilt -> rest at home."""
    T = params.controller.sample_period
    plant = RigidPlant(params, base_motion=StillBase(), substep=T / 2)
    axis = np.array([1.0, 1.0, 0.0]) / math.sqrt(2)
    half = math.radians(30.0) / 2
    plant.q = np.concatenate([[math.cos(half)], math.sin(half) * axis])
    ctrl = ReferenceController(params, **NO_FF, **PAPER_LAW, rotation=rotation_gains(params, "paper"))
    tilt = []
    for _ in range(round(6.0 / T)):
        tilt.append(2 * math.asin(min(1.0, np.linalg.norm(plant.q[1:]))))
        o = plant.outputs()
        out = ctrl.sample(ControllerInputs.from_plant(o, np.asarray(params.home_position)))
        plant.step(out.f, T)
        ctrl.advance()
    o = plant.outputs()
    assert max(tilt[:10]) > math.radians(25)
    assert tilt[-1] < 1e-3 and np.linalg.norm(o.top_omega) < 1e-2
    assert np.linalg.norm(o.top_p - params.home_position) < 2e-3


def _small_roll_error(params: StewartParameters, theta0: float = 0.01, steps: int = 30) -> tuple[float, float]:
    """RigidPlant + ReferenceController from a ``theta0`` roll vs the 2 x 2 sampled model: (largest gap, model's last theta)."""
    T = params.controller.sample_period
    plant = RigidPlant(params, base_motion=StillBase(), substep=T / 4)
    plant.q = np.array([math.cos(theta0 / 2), math.sin(theta0 / 2), 0.0, 0.0])
    ctrl = ReferenceController(params, **NO_FF, **PAPER_LAW, rotation=_paper_gains())
    M = sampled_rotation_matrix(params.top.inertia[0], PAPER.k1, PAPER.k2, T)
    x = np.array([theta0, 0.0])
    worst = 0.0
    for _ in range(steps):
        o = plant.outputs()
        worst = max(worst, abs(2 * math.asin(o.top_q[1] * np.sign(o.top_q[0])) - x[0]))
        out = ctrl.sample(ControllerInputs.from_plant(o, np.asarray(params.home_position)))
        plant.step(out.f, T)
        ctrl.advance()
        x = M @ x
    return worst, float(x[0])


def test_small_tilt_on_the_bare_top_follows_the_sampled_rotation_model(params):
    """RigidPlant (bare top I_m, no leg damping) + eq. (22) at T: a 0.01 rad roll follows the verification's 2 x 2 sampled loop.

    Two independent computations of the loop the rotation gains were chosen on (fmu/design/verification.py):
    the Jacobian path (u_tau -> leg forces -> wrench -> Euler's equations, RK4) and the linearised ZOH matrix.
    Without weight they agree to round-off; with it the leg forces carrying the weight, held over T while
    the top turns, add a tilt-dependent torque the 2 x 2 model leaves out (a few % here, no payload).
    """
    weightless, last = _small_roll_error(params.with_updates({"gravity": 1e-3}))
    assert weightless < 1e-4 * 0.01
    assert abs(last) < 0.01 * 0.01  # and it has settled: the bare top is well damped (spectral radius ~0.57)
    weighted, _ = _small_roll_error(params)
    assert weighted < 0.04 * 0.01


def _small_yaw_run(params: StewartParameters, theta0: float = 0.005, steps: int = 150, rotation: RotationGains | None = None) -> np.ndarray:
    """Yaw angle [rad] of RigidPlant + ReferenceController (default: the paper's eq. 22) from a ``theta0`` yaw, one value per sample."""
    T = params.controller.sample_period
    # the loop's own dynamics, unbounded: a diverging yaw would otherwise end on the end stops (model.end_stops)
    plant = RigidPlant(params, base_motion=StillBase(), substep=T / 4, end_stops=False)
    plant.q = np.array([math.cos(theta0 / 2), 0.0, 0.0, math.sin(theta0 / 2)])
    ctrl = ReferenceController(params, **NO_FF, **PAPER_LAW, rotation=_paper_gains() if rotation is None else rotation)
    yaw = np.empty(steps)
    for k in range(steps):
        o = plant.outputs()
        yaw[k] = 2 * math.asin(o.top_q[3] * np.sign(o.top_q[0]))
        out = ctrl.sample(ControllerInputs.from_plant(o, np.asarray(params.home_position)))
        plant.step(out.f, T)
        ctrl.advance()
    return yaw


def test_held_load_yaw_on_the_rigid_plant_follows_the_sampled_model_with_kappa(params):
    """Bare top carrying 7.86 kg (all known to the feed-forward, so translation stays put): yaw from the Jacobian path vs
    the 2 x 2 ZOH model with the geometric stiffness kappa (fmu.design.geometric_stiffness), and that model's verdicts.

    With kappa the model tracks the plant; without it the model misses the loop entirely. B2's 1.6 / 0.022
    diverges on the plant as the kappa model predicts; the defaults decay.
    """
    from fmu.design.geometric_stiffness import holding_stiffness_per_weight

    T, mass = params.controller.sample_period, params.top.mass + 6.5
    heavy = params.with_updates({"top": {"mass": mass}})
    kappa = holding_stiffness_per_weight(heavy)[2] * mass * params.gravity
    I_z = params.top.inertia[2]

    def model(k1: float, k2: float, kap: float, steps: int) -> np.ndarray:
        M, x, out = sampled_rotation_matrix(I_z, k1, k2, T, kappa=kap), np.array([0.005, 0.0]), []
        for _ in range(steps):
            out.append(x[0])
            x = M @ x
        return np.array(out)

    c = PAPER
    yaw = _small_yaw_run(heavy)
    with_kappa, without = model(c.k1, c.k2, kappa, yaw.size), model(c.k1, c.k2, 0.0, yaw.size)
    assert np.max(np.abs(yaw - with_kappa)) < 0.05 * 0.005
    assert np.max(np.abs(yaw - without)) > 0.2 * 0.005
    assert abs(yaw[-1]) < 0.1 * 0.005  # the chosen gains hold the loaded yaw

    yaw_old = _small_yaw_run(heavy, steps=60, rotation=_paper_gains(1.6, 0.022))
    assert abs(yaw_old[-1]) > 5 * 0.005  # diverges, as the kappa model says
    small = np.flatnonzero(np.abs(yaw_old) > 0.1)[0]  # the linear model holds while the yaw is small
    assert small > 10
    np.testing.assert_allclose(yaw_old[:small], model(1.6, 0.022, kappa, small), atol=0.05 * np.abs(yaw_old[:small]).max())


def test_quaternion_sign_ambiguity_gives_the_same_torque(params):
    """Eq. (22) with sgn(eta): q and -q (the same rotation) command the same u_tau and leg forces."""
    ctrl = ReferenceController(params, **NO_FF, **PAPER_LAW, rotation=_paper_gains())
    q = np.array([math.cos(0.2), math.sin(0.2), 0.0, 0.0])
    a = ctrl.sample(_inputs(params, q=q, omega=(0.1, -0.2, 0.3)))
    b = ctrl.sample(_inputs(params, q=-q, omega=(0.1, -0.2, 0.3)))
    np.testing.assert_allclose(a.u_tau, b.u_tau, atol=1e-15)
    np.testing.assert_allclose(a.f, b.f, rtol=1e-12)
    np.testing.assert_allclose(a.u_tau, -PAPER.k1 * q[1:] - PAPER.k2 * np.array([0.1, -0.2, 0.3]))


@pytest.mark.parametrize("lead", [0.0, 0.75])
def test_leg_forces_produce_the_commanded_wrench(params, lead):
    """J_T^T f reproduces [u_F; R u_tau] at a tilted, displaced pose with a moved base (the Jacobian path), at step 6's hold
    poses: the measured ones (lead 0) or those advanced along the top's and the deck's twists (fmu/hold_pose.py), where
    the measured poses' J_T no longer does."""
    ctrl = ReferenceController(params, **NO_FF, jacobian_lead=lead)
    q = kin.rot_to_quat(kin.euler_to_rot([0.1, -0.05, 0.2]))
    q_B = kin.rot_to_quat(kin.euler_to_rot([0.05, 0.1, 0.0]))
    deck = {
        "base_p": np.array([0.0, 0.0, 0.004]),
        "base_q": q_B,
        "base_v": np.array([0.02, -0.01, 0.03]),
        "base_omega": np.array([0.3, -0.2, 0.1]),
    }
    inp = _inputs(params, dp=(0.01, -0.005, 0.003), q=q, omega=(0.2, 0.0, -0.1), **deck)
    out = ctrl.sample(inp)
    T = params.controller.sample_period
    p_s, q_s = hold_pose(lead, T, inp.top_p, q, inp.top_v, inp.top_omega)
    J = kin.top_jacobian(params, p_s, q_s, *hold_pose(lead, T, inp.base_p, q_B, inp.base_v, inp.base_omega))
    wrench = np.concatenate([out.u_F, kin.quat_to_rot(q_s) @ out.u_tau])
    np.testing.assert_allclose(J.T @ out.f, wrench, rtol=1e-10, atol=1e-10)
    if lead:
        measured = kin.top_jacobian(params, inp.top_p, q, inp.base_p, q_B)
        assert np.max(np.abs(measured.T @ out.f - wrench)) > 1e-6


# ---- anti-windup ------------------------------------------------------------------------------
class _NoAntiWindup(ReferenceController):
    """The same controller integrating through saturation (what conditional integration prevents)."""

    def advance(self) -> None:
        self._saturated = False
        super().advance()


def _resonant_energy(params, states: np.ndarray) -> np.ndarray:
    """w^2 x1^2 + x2^2 of each resonant pair: invariant while a pair rotates freely."""
    w = np.tile(np.repeat([1.0, 2.0], 2) * params.sigma_r, 3)
    e = (np.where(np.arange(12) % 2 == 0, w, 1.0) * states[:, :12]) ** 2
    return e[:, 0::2] + e[:, 1::2]


def test_anti_windup_holds_integrators_and_resonators_during_saturation(params):
    """Force limit 0.5 N, 40 mm step: saturated samples leave xi exactly held and the resonant energy unchanged;
    without the scheme the integrators wind up, saturation lasts far longer and the overshoot grows."""
    p = params.with_updates({"legs": {"force_limit": 0.5}, "controller": {"gravity_feedforward": False}})
    step = (0.04, 0.0, 0.0)
    runs = {}
    for name, cls in (("aw", ReferenceController), ("none", _NoAntiWindup)):
        runs[name] = _run_point_mass(p, cls(p, **NO_FF), PointMass(p.top.mass, 0.0), 15.0, ref=step)
    err, states, sat = runs["aw"]
    assert sat[:40].all() and 40 < sat.sum() < 0.5 * sat.size  # saturated at first, not for ever
    held = np.flatnonzero(sat[:-1])
    np.testing.assert_array_equal(states[held + 1, 12:], states[held, 12:])
    E = _resonant_energy(p, states)
    np.testing.assert_allclose(E[held + 1], E[held], rtol=1e-9, atol=1e-18)
    err_n, states_n, sat_n = runs["none"]
    assert sat_n.sum() > 3 * sat.sum()
    assert np.abs(states_n[:, 12]).max() > 10 * np.abs(states[:, 12]).max()
    assert -err_n[:, 0].min() > 10 * -err[:, 0].min()  # overshoot beyond the reference
    assert np.abs(err[-100:, 0]).max() < 1e-3 * step[0]  # the scheme still converges


# ---- bad inputs -------------------------------------------------------------------------------
def test_bad_inputs_name_the_variable(params):
    """NaN, a far-from-unit quaternion and a singular J_T raise ControllerInputError naming the FMU variable."""
    ctrl = ReferenceController(params, **NO_FF)
    with pytest.raises(ControllerInputError, match=r"top\.v\[2\] = nan"):
        ctrl.sample(_inputs(params, v=(0.0, math.nan, 0.0)))
    with pytest.raises(ControllerInputError, match=r"base\.q = .*norm 1\.01"):
        ctrl.sample(_inputs(params, base_q=np.array([1.01, 0.0, 0.0, 0.0])))
    with pytest.raises(ValueError, match=r"ref_p: expected 3 values"):  # the inputs' vector has each group's size
        _inputs(params, ref_p=np.zeros(2))
    with pytest.raises(ControllerInputError, match=r"J_T is singular or ill-conditioned at top\.p"):
        ctrl.sample(_inputs(params, top_p=np.zeros(3)))  # top in the base plane: no leg can push vertically
    with pytest.raises(ControllerInputError, match="K: expected"):
        ReferenceController(params, K=np.zeros((3, 20)))


def test_nearly_unit_quaternion_is_renormalised(params):
    """|q| within 1e-3 of one is accepted and gives exactly the outputs of the normalised quaternion."""
    ctrl = ReferenceController(params, **NO_FF)
    q = np.array([math.cos(0.1), 0.0, math.sin(0.1), 0.0])
    a = ctrl.sample(_inputs(params, q=q * 1.0009))
    b = ctrl.sample(_inputs(params, q=q))
    np.testing.assert_allclose(a.f, b.f, rtol=1e-13)


def test_advance_before_sample_is_an_error(params):
    ctrl = ReferenceController(params, **NO_FF)
    with pytest.raises(RuntimeError, match="sample"):
        ctrl.advance()
    ctrl.sample(_inputs(params, dp=(0.001, 0, 0)))
    ctrl.advance()
    assert np.any(ctrl.state)
    ctrl.reset()
    assert not np.any(ctrl.state)
