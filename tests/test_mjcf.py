"""The MJCF export (model/mjcf.py): committed file up to date, and MuJoCo agrees with the Pinocchio plant.

MuJoCo's closures are soft constraints (``connect`` equalities with solref/solimp); the plant's are exact (KKT with
Baumgarte). Both read the same parameters, so their kinematics, inertias and damping are the same numbers; the
comparisons below bound what MuJoCo's softness and its base drive add.
"""

from __future__ import annotations

import numpy as np
import pytest
from generated_files import assert_committed_is_generated

from model import kinematics as kin
from model.base_motion import PaperWaves, StillBase
from model.multibody import MultibodyPlant
from model.parameters import StewartParameters
from model.urdf import BASE_MASS, closure_frame_pairs

mujoco = pytest.importorskip("mujoco", reason="mujoco is not importable: pip install -e '.[mujoco]' (it is in the test extra)")

from model.mjcf import CLOSURE_IMPEDANCE, DEFAULT_PATH, drive_base, mjcf_string  # noqa: E402


@pytest.fixture(scope="module")
def params() -> StewartParameters:
    return StewartParameters()


@pytest.fixture(scope="module")
def model(params: StewartParameters):
    return mujoco.MjModel.from_xml_string(mjcf_string(params))


def _joint(m, name: str) -> tuple[int, int]:
    j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
    assert j >= 0, name
    return int(m.jnt_qposadr[j]), int(m.jnt_dofadr[j])


def _prismatic(m) -> tuple[np.ndarray, np.ndarray]:
    adr = np.array([_joint(m, f"leg{i}_prismatic") for i in range(1, 7)])
    return adr[:, 0], adr[:, 1]


def test_committed_file_is_what_the_generator_writes(params: StewartParameters) -> None:
    assert_committed_is_generated(DEFAULT_PATH, mjcf_string(params), "python -m model.mjcf")


def test_committed_file_loads_with_closures_motors_and_damping(params: StewartParameters) -> None:
    m = mujoco.MjModel.from_xml_path(str(DEFAULT_PATH))
    assert (m.nq, m.nv, m.neq, m.nu) == (7 + 18 + 7, 6 + 18 + 6, 6, 6)
    np.testing.assert_array_equal(m.opt.gravity, [0.0, 0.0, -params.gravity])
    assert all(m.eq_type[k] == mujoco.mjtEq.mjEQ_CONNECT for k in range(6))
    _, dofs = _prismatic(m)
    np.testing.assert_array_equal(m.dof_damping[dofs], params.legs.damping)
    assert m.dof_damping.sum() == pytest.approx(6 * params.legs.damping)  # on the actuators only
    np.testing.assert_array_equal(
        m.actuator_trnid[:, 0], [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"leg{i}_prismatic") for i in range(1, 7)]
    )
    np.testing.assert_array_equal(m.actuator_gear[:, 0], 1.0)
    legs = params.legs  # the URDF's masses, base stand-in included; no massless body
    assert m.body_mass.sum() == pytest.approx(BASE_MASS + params.top.mass + 6 * (legs.cylinder_mass + legs.piston_mass), rel=1e-12)
    assert np.all(m.body_mass[1:] > 0) and np.all(m.body_inertia[1:] > 0)


def test_home_closes_and_kinematics_match_the_urdf(params: StewartParameters, model) -> None:
    """qpos0 is the assembled home; random leg joint values put the tips where Pinocchio's URDF model puts them."""
    import pinocchio as pin

    from model.urdf import urdf_string

    d = mujoco.MjData(model)
    mujoco.mj_forward(model, d)
    for tip, anchor in closure_frame_pairs():
        assert np.linalg.norm(d.site(tip).xpos - d.site(anchor).xpos) < 1e-14
    pm = pin.buildModelFromXML(urdf_string(params))
    pd = pm.createData()
    q = pin.neutral(pm)
    rng = np.random.default_rng(1)
    for i in range(1, 7):
        for name in (f"leg{i}_u1", f"leg{i}_u2", f"leg{i}_prismatic"):
            value = rng.uniform(-0.3, 0.3)
            q[pm.idx_qs[pm.getJointId(name)]] = value
            d.qpos[_joint(model, name)[0]] = value
    pin.framesForwardKinematics(pm, pd, q)
    mujoco.mj_forward(model, d)
    for tip, _ in closure_frame_pairs():
        np.testing.assert_allclose(d.site(tip).xpos, pd.oMf[pm.getFrameId(tip)].translation, rtol=0, atol=1e-14)
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, tip.replace("tip", "piston"))
        np.testing.assert_allclose(d.xmat[body].reshape(3, 3), pd.oMf[pm.getFrameId(tip)].rotation, rtol=0, atol=1e-14)


def test_holding_forces_agree_with_the_plant(params: StewartParameters, model) -> None:
    """Leg forces that hold the top at home, base still: MuJoCo against ``MultibodyPlant.holding_forces()``.

    Rigid: mj_inverse at qacc = 0 gives the generalised gravity forces (the soft closures carry nothing at zero violation
    and velocity), solved for motor forces and closure forces with the closures' Jacobian (mj_jacSite): the same
    statics, to rounding (measured 7e-16 relative; tolerance 1e-12).
    Soft: the motor controls for which MuJoCo's forward dynamics gives the top zero acceleration. A soft constraint
    delivers only the impedance d of the acceleration it should, so ~(1 - d)/d = 1e-4 of the load leaks (measured
    6.4e-5 relative); tolerance 3e-4 relative.
    """
    f_pin = MultibodyPlant(params, StillBase()).holding_forces()
    m, d = model, mujoco.MjData(model)
    mujoco.mj_forward(m, d)
    J = []
    for tip, anchor in closure_frame_pairs():
        jt, ja = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jt, None, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, tip))
        mujoco.mj_jacSite(m, d, ja, None, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, anchor))
        J.append(jt - ja)
    _, prismatic = _prismatic(m)
    B = np.zeros((m.nv, 6))
    B[prismatic, np.arange(6)] = 1.0
    mechanism = np.arange(6, m.nv)  # all but the base's dofs
    d.qacc[:] = 0.0
    mujoco.mj_inverse(m, d)
    assert np.abs(d.efc_force).max() < 1e-6 * np.abs(f_pin).max()
    f_rigid = np.linalg.solve(np.hstack([B, np.vstack(J).T])[mechanism], d.qfrc_inverse[mechanism])[:6]
    np.testing.assert_allclose(f_rigid, f_pin, rtol=1e-12)

    top = slice(_joint(m, "top_joint")[1], _joint(m, "top_joint")[1] + 6)

    def top_acceleration(u: np.ndarray) -> np.ndarray:
        d.qpos[:], d.qvel[:], d.ctrl[:] = m.qpos0, 0.0, u
        mujoco.mj_forward(m, d)
        return d.qacc[top].copy()

    a0 = top_acceleration(np.zeros(6))  # the dynamics are affine in the controls (equality constraints only)
    G = np.column_stack([top_acceleration(e) - a0 for e in np.eye(6)])
    f_soft = np.linalg.solve(G, -a0)
    leak = (1 - CLOSURE_IMPEDANCE) / CLOSURE_IMPEDANCE
    assert np.abs(f_soft - f_pin).max() <= 3 * leak * np.abs(f_pin).max()


def test_stabilised_trajectory_agrees_with_the_plant(params: StewartParameters, model) -> None:
    """1.5 s of the paper's eq. (25) waves (ramped in over 0.5 s), both plants under the same leg-length PD
    ``f = f_hold + kp (l0 - l) - kd dl/dt`` computed every 1 ms from each plant's own legs and held over the step.

    The top moves ~5 cm with the deck; the two top poses stay within 8e-7 m and 9e-7 rad (measured, MuJoCo RK4 at
    0.5 ms, plant RK3 at 1 ms). That difference is first order in MuJoCo's timestep (4e-7 at 0.25 ms, 1.7e-6 at
    1 ms): :func:`model.mjcf.drive_base` holds the base's acceleration over each MuJoCo step, where the plant
    imposes it at every Runge-Kutta node. The closures' softness adds less (their residual stays ~1e-8 m, the soft
    holding forces differ by 1e-4 relative from a PD whose stiffness keeps that small), as does the base armature
    (1e6 instead of 9e7: same result). Tolerance 5e-6 m and 5e-6 rad: ~6x the measured difference.
    """
    waves = PaperWaves(sigma_p=params.sigma_p, ramp_time=0.5)
    H, seconds, kp, kd = 1e-3, 1.5, 2000.0, 40.0
    l0 = params.home_leg_lengths
    plant = MultibodyPlant(params, waves)
    f_hold = plant.holding_forces()
    m, d = model, mujoco.MjData(model)
    pq, pv = _prismatic(m)
    tq = _joint(m, "top_joint")[0]
    substeps = round(H / m.opt.timestep)
    assert substeps * m.opt.timestep == pytest.approx(H, rel=1e-12)
    worst_p = worst_r = travel = 0.0
    for _ in range(round(seconds / H)):
        out = plant.outputs()
        plant.step(f_hold + kp * (l0 - out.leg_lengths) - kd * out.leg_rates, H)
        d.ctrl[:] = f_hold + kp * (l0 - (l0 + d.qpos[pq])) - kd * d.qvel[pv]
        for _ in range(substeps):
            drive_base(m, d, waves(d.time))
            mujoco.mj_step(m, d)
        out = plant.outputs()
        assert d.time == pytest.approx(plant.t, abs=1e-9)
        dq = kin.quat_multiply(np.array([out.top_q[0], *-out.top_q[1:]]), d.qpos[tq + 3 : tq + 7])
        worst_p = max(worst_p, float(np.linalg.norm(out.top_p - d.qpos[tq : tq + 3])))
        worst_r = max(worst_r, 2 * float(np.linalg.norm(dq[1:])))
        travel = max(travel, float(np.linalg.norm(out.top_p - params.home_position)))
    assert travel > 0.02  # the deck carried the top a few centimetres: the comparison is not vacuous
    assert np.abs(d.efc_pos).max() < 1e-6  # MuJoCo's closures held
    assert worst_p < 5e-6 and worst_r < 5e-6, f"top pose differs by {worst_p:.3g} m, {worst_r:.3g} rad"
