"""Theorem 1 synthesis and its solver-independent verification (fmu.design: synthesis, verification, effective_inertia)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from fmu.design import effective_inertia as ei
from fmu.design import geometric_stiffness as gs
from fmu.design.gains import load_gains_file
from fmu.design.rotation_verification import (
    ROTATION_DAMPING_RATIO,
    ROTATION_RADIUS_MAX,
    base_rotation_coupling,
    rotation_attenuation,
    rotation_check,
    sampled_rotation_matrix,
)
from fmu.design.synthesis import (
    DRegion,
    SynthesisInfeasibleError,
    assemble_axis_gain,
    augmented_axis,
    augmented_system,
    axis_indices,
    synthesize,
)
from fmu.design.verification import (
    closed_loop,
    hinf_norm_hamiltonian,
    hinf_norm_sweep,
    lmi_max_eigenvalues,
    spectral_radius,
    translation_check,
)
from model import kinematics as kin
from model.parameters import StewartParameters

PAPER_REGION = DRegion(alpha=0.5, rho=30.0, theta=math.radians(45.0))


def _assert_same_spectrum(a: np.ndarray, b: np.ndarray, rtol: float) -> None:
    """Same multiset of eigenvalues (conjugate pairs and repeats make a plain sort unreliable)."""
    for part in (np.real, lambda z: np.abs(np.imag(z))):
        np.testing.assert_allclose(np.sort(part(a)), np.sort(part(b)), rtol=rtol, atol=rtol * np.abs(b).max())


@pytest.fixture(scope="module")
def params() -> StewartParameters:
    return StewartParameters()


@pytest.fixture(scope="module")
def paper_nominal(params):
    return synthesize(params, region=PAPER_REGION)


@pytest.fixture(scope="module")
def robust(params):
    return synthesize(params, masses=ei.mass_range(params))


def test_augmented_system_is_three_copies_of_the_axis_system(params):
    """The paper's 21-state form (written block by block) permutes into three decoupled 7-state axes."""
    A, Bu, Bphi, C = augmented_system(2.0, params.sigma_r)
    a, bu, bphi, c = augmented_axis(2.0, params.sigma_r)
    for j in range(3):
        idx = axis_indices(j)
        others = [i for i in range(21) if i not in idx]
        np.testing.assert_array_equal(A[np.ix_(idx, idx)], a)
        assert not np.any(A[np.ix_(idx, others)]) and not np.any(A[np.ix_(others, idx)])
        np.testing.assert_array_equal(Bu[idx, j], bu[:, 0])
        np.testing.assert_array_equal(Bphi[idx, j], bphi[:, 0])
        np.testing.assert_array_equal(C[np.ix_([j, 3 + j], idx)], c)
    # the open-loop resonant poles are the internal model: +-j sigma_r and +-j 2 sigma_r
    ev = np.linalg.eigvals(a[2:6, 2:6])
    np.testing.assert_allclose(np.sort(np.abs(ev.imag)), np.repeat([1, 2], 2) * params.sigma_r, rtol=1e-12)


def test_hinf_methods_agree_on_a_known_resonance():
    """Sweep and Hamiltonian bisection both give the peak 1/(2 zeta sqrt(1 - zeta^2)) of 1/(s^2 + 2 zeta s + 1)."""
    zeta = 0.05
    A = np.array([[0.0, 1.0], [-1.0, -2 * zeta]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[1.0, 0.0]])
    exact = 1 / (2 * zeta * math.sqrt(1 - zeta**2))
    assert hinf_norm_sweep(A, B, C) == pytest.approx(exact, rel=1e-6)
    assert hinf_norm_hamiltonian(A, B, C) == pytest.approx(exact, rel=1e-5)


def test_per_axis_lmi_reproduces_the_papers_mu(paper_nominal):
    """alpha = 0.5, rho = 30, theta = 45 deg at 1.36 kg gives mu = 0.0342 (DESIGN.md) in well under a second."""
    assert paper_nominal.mu == pytest.approx(0.0342, abs=2e-4)
    assert paper_nominal.status == "optimal"


def test_per_axis_solution_solves_the_full_21_state_lmis(paper_nominal, robust):
    """The per-axis (Q, Y), placed block-diagonally, makes every LMI of eq. (20) negative definite in the paper's form."""
    for res in (paper_nominal, robust):
        worst = lmi_max_eigenvalues(res)
        assert len(worst) == 1 + 4 * len(res.masses)
        assert max(worst.values()) < 0, worst


def test_nominal_verification_eigs_hinf(params, paper_nominal):
    """Eigenvalues of A_a + B_u K in D; H-inf F_ext -> z1 by two other methods <= mu; the 21-state eigenvalues are the axis ones x3."""
    A_cl, B, C = closed_loop(paper_nominal.K, params.top.mass, params.sigma_r)
    ev = np.linalg.eigvals(A_cl)
    assert PAPER_REGION.contains(ev).all()
    a, bu, _, _ = augmented_axis(params.top.mass, params.sigma_r)
    ev_axis = np.linalg.eigvals(a + bu @ paper_nominal.K[:1, axis_indices(0)])
    _assert_same_spectrum(ev, np.repeat(ev_axis, 3), rtol=1e-6)
    h_sweep, h_ham = hinf_norm_sweep(A_cl, B, C), hinf_norm_hamiltonian(A_cl, B, C)
    assert h_sweep == pytest.approx(h_ham, rel=1e-4)
    assert h_ham <= paper_nominal.mu * (1 + 1e-6)


def test_paper_nominal_design_fails_the_sampled_check_at_the_heavy_end(params, paper_nominal):
    """The check can fail: the nominal alpha=0.5/rho=30 design loses sampled stability near 9.5 kg, inside [1.36, 10.1] kg."""
    check = translation_check(params, paper_nominal.K, result=paper_nominal, n_masses=12)
    assert check.sampled_radius_max > 1.0
    assert 9.0 < check.largest_stable_mass < 10.0
    assert any("unstable" in p for p in check.problems)


def test_robust_default_design_passes_every_check(params, robust):
    """The shipped design (default region, polytopic over mass_range): D-region, H-inf <= mu, sampled stable with margin."""
    check = translation_check(params, robust.K, result=robust, n_masses=15)
    assert check.problems == []
    assert check.eig_in_region and check.eig_real_max < -params.controller.alpha
    assert check.sampled_radius_max < 1.0 and check.sampled_radius_max_damped < 1.0
    assert check.largest_stable_mass > 2 * check.masses[1]
    assert check.hinf_hamiltonian <= robust.mu


def test_committed_gains_match_a_fresh_robust_synthesis(params, robust):
    """fmu/design/gains.json holds the robust design for the current defaults (regenerate with python -m fmu.synthesize).

    To the solver's tolerance: re-solved with the LMIs' input scaled (fmu.design.synthesis), or with tight tolerances
    (the converged optimum), K moves by about 1.2e-3 of max |K| from the committed solve; the bound mu by 1e-4.
    """
    data = load_gains_file()
    np.testing.assert_allclose(np.asarray(data["K"]), robust.K, rtol=1e-4, atol=2e-3 * np.abs(robust.K).max())
    assert data["mu"] == pytest.approx(robust.mu, rel=1e-3)
    assert data["masses"] == pytest.approx(list(ei.mass_range(params)))
    assert data["region"]["alpha"] == params.controller.alpha and data["region"]["rho"] == params.controller.rho
    # the internal model K was designed around (its resonator at sigma_r, eq. 20) and the sample period it was checked at
    assert data["report"]["sigma_r"] == params.sigma_r and data["report"]["T"] == params.controller.sample_period


def test_infeasible_regions_are_named(params):
    """An empty intersection and a polytopic design that cannot keep a 45 deg sector both name the regions at fault."""
    with pytest.raises(SynthesisInfeasibleError, match=r"half-plane Re\(s\) < -60 lies outside the disk"):
        synthesize(params, region=DRegion(alpha=60.0, rho=50.0, theta=math.radians(45)))
    with pytest.raises(SynthesisInfeasibleError, match=r"conic sector half-angle 45 deg cannot be met"):
        synthesize(params, masses=(1.36, 10.1), region=DRegion(alpha=0.5, rho=50.0, theta=math.radians(45)))


def test_bad_synthesis_arguments(params):
    with pytest.raises(ValueError, match="masses"):
        synthesize(params, masses=(1.36, -2.0))
    with pytest.raises(ValueError, match=r"region\.theta"):
        synthesize(params, region=DRegion(theta=2.0))


def test_assembled_gain_applies_the_axis_gain_to_each_axis():
    k = np.arange(1.0, 8.0)
    K = assemble_axis_gain(k)
    x = np.random.default_rng(0).normal(size=21)
    np.testing.assert_allclose(K @ x, [k @ x[axis_indices(j)] for j in range(3)])


# ---- rotation -----------------------------------------------------------------------------
def test_rotation_gains_hold_the_rigid_plant_with_the_held_load(params):
    """Default k1, k2: the rigid plant's loop (bare top, no damping, 1.36-7.86 kg held) and the damped range pass."""
    check = rotation_check(params)
    assert check.problems == []
    assert check.masses[1] - check.masses[0] == pytest.approx(6.5)
    assert check.inertias[1] / check.inertias[0] > 20
    assert check.radius_rigid <= ROTATION_RADIUS_MAX
    assert check.radius_max_damped < 0.99
    assert check.gain_margin_rigid > 1.0


def test_held_load_destabilises_the_previous_rotation_gains(params):
    """The check can fail: B2's 1.6 / 0.022 is stable without the held-load term but not with it (yaw, bare top + payload)."""
    old = rotation_check(params.with_updates({"controller": {"configurations": {"paper": {"rotation": {"k1": 1.6, "k2": 0.022}}}}}))
    assert old.radius_rigid_no_load < 0.7
    assert old.radius_rigid > 1.0 and old.problems
    I_z, kappa_z = params.top.inertia[2], old.held_load_stiffness[2]
    assert spectral_radius(sampled_rotation_matrix(I_z, 1.6, 0.022, 0.01, kappa=kappa_z)) > 1.0
    assert spectral_radius(sampled_rotation_matrix(I_z, 1.6, 0.022, 0.01, kappa=0.0)) < 0.7


def test_too_much_rate_gain_destabilises_the_bare_top(params):
    """The check can fail: k2 = 0.05 N m s is unstable at I_m with T = 10 ms (k2 T / I ~ 3)."""
    assert (
        spectral_radius(sampled_rotation_matrix(params.top.inertia[0], params.controller.configurations["paper"].rotation.k1, 0.05, 0.01))
        > 1.0
    )
    bad = params.with_updates({"controller": {"configurations": {"paper": {"rotation": {"k2": 0.05}}}}})
    assert rotation_check(bad).problems


def test_rotation_design_meets_its_stated_margins(params):
    """The defaults' figures (fmu/DESIGN_NOTES.md): held load, damping at the heavy end, the attenuation."""
    check = rotation_check(params)
    assert check.held_load_stiffness[2] == pytest.approx(6.9, rel=0.02)  # N m/rad about z at 7.86 kg
    assert check.radius_rigid <= ROTATION_RADIUS_MAX
    assert check.damping_ratio_heavy >= ROTATION_DAMPING_RATIO
    assert check.damping_ratio_heavy > 0.2
    assert check.static_stiffness >= 0.55
    assert min(check.attenuation_at_sigma_p) > 4.5  # roll/pitch; 2.4 with k1 = 0.5


def test_rotation_gains_sit_at_the_sampled_limits(params):
    """The design is the stiffest the bound allows at its k2, and k2 sits inside a narrow window on both sides."""
    c = params.controller.configurations["paper"].rotation
    stiffer = rotation_check(params.with_updates({"controller": {"configurations": {"paper": {"rotation": {"k1": 1.1 * c.k1}}}}}))
    assert stiffer.radius_rigid > ROTATION_RADIUS_MAX and stiffer.problems
    slower = rotation_check(
        params.with_updates({"controller": {"configurations": {"paper": {"rotation": {"k2": 0.94 * c.k2}}}}})
    )  # z cannot beat the held load
    assert slower.radius_rigid > 1.0
    faster = rotation_check(
        params.with_updates({"controller": {"configurations": {"paper": {"rotation": {"k2": 1.06 * c.k2}}}}})
    )  # x/y bare top: b = k2 T / I > 2
    assert faster.radius_rigid > 1.0


def test_sampled_rotation_stability_matches_the_jury_conditions():
    """expm-sampled PD loop vs the closed form: stable iff a > 0, b < 2, a/2 < b < a/2 + 2 (a = Kp T^2/I, b = Kd T/I)."""
    rng = np.random.default_rng(7)
    inertia, T = 1.705e-4, 0.01
    disagree = []
    for a, b in rng.uniform([0.0, 0.0], [5.0, 2.5], size=(400, 2)):
        k1, k2 = 2 * a * inertia / T**2, b * inertia / T
        jury = a > 0 and b < 2 and a / 2 < b < a / 2 + 2
        rho = spectral_radius(sampled_rotation_matrix(inertia, k1, k2, T))
        if abs(rho - 1.0) > 1e-6 and (rho < 1.0) != jury:
            disagree.append((a, b, rho))
    assert disagree == []


def test_held_load_matrix_matches_a_time_run_of_the_continuous_hold():
    """The ZOH matrix with kappa vs integrating I theta'' = kappa (theta - theta_k) + u_k over T with fine RK4 steps."""
    inertia, T, k1, k2, kappa = 3.408e-4, 0.01, 1.1, 0.0335, 6.9
    M = sampled_rotation_matrix(inertia, k1, k2, T, damping=0.01, kappa=kappa)
    for x0 in ([1.0, 0.0], [0.0, 1.0]):
        x = np.array(x0)

        def f(y: np.ndarray, x0: list[float] = x0) -> np.ndarray:
            return np.array([y[1], (kappa * (y[0] - x0[0]) - 0.5 * k1 * x0[0] - k2 * x0[1] - 0.01 * y[1]) / inertia])

        h = T / 2000
        for _ in range(2000):
            s1 = f(x)
            s2 = f(x + h / 2 * s1)
            s3 = f(x + h / 2 * s2)
            s4 = f(x + h * s3)
            x = x + h / 6 * (s1 + 2 * s2 + 2 * s3 + s4)
        np.testing.assert_allclose(x, M @ np.array(x0), rtol=1e-8, atol=1e-10)


# ---- geometric stiffness of the held load ---------------------------------------------------
def test_geometric_stiffness_matches_the_analytic_rotation_block(params):
    """d(sum f_i r_i x n_i)/dphi = sum f_i [skew(n) skew(r) - skew(r) (1 - n n^T) skew(r) / L] vs the finite differences."""
    m = params.top.mass + 6.5
    f = kin.home_weight_forces(params, m)
    home = np.asarray(params.home_position)
    L = kin.leg_vectors(params, home, [1, 0, 0, 0], np.zeros(3), [1, 0, 0, 0])
    analytic = np.zeros((3, 3))
    for fi, Li, r in zip(f, L, params.top_anchors, strict=True):
        length = np.linalg.norm(Li)
        n = Li / length
        analytic += fi * (kin.skew(n) @ kin.skew(r) - kin.skew(r) @ (np.eye(3) - np.outer(n, n)) @ kin.skew(r) / length)
    K = gs.geometric_stiffness(params, f)
    np.testing.assert_allclose(K[3:, 3:], analytic, atol=1e-6 * np.abs(analytic).max())
    np.testing.assert_allclose(gs.geometric_stiffness(params, f, step=1e-3), K, atol=1e-4 * np.abs(K).max())
    assert K[5, 5] > 5.0 and K[3, 3] > 0.5  # yaw into the turn: a negative stiffness, ~6.9 and ~1.4 N m/rad
    np.testing.assert_allclose(K, K.T, atol=1e-6 * np.abs(K).max())  # no net torque at home: a conservative field


def test_geometric_stiffness_scales_with_the_weight_held(params):
    per_weight = gs.holding_stiffness_per_weight(params)
    m = params.top.mass + 6.5
    kappa = np.diag(gs.geometric_stiffness(params, kin.home_weight_forces(params, m)))[3:]
    np.testing.assert_allclose(kappa, per_weight * m * params.gravity, rtol=1e-6)
    assert per_weight[2] == pytest.approx(0.089, abs=0.002) and per_weight[0] == pytest.approx(0.018, abs=0.001)


def test_geometric_stiffness_rejects_bad_input(params):
    with pytest.raises(ValueError, match="mass"):
        kin.home_weight_forces(params, -1.0)
    with pytest.raises(ValueError, match="forces"):
        gs.geometric_stiffness(params, np.ones(5))


def test_base_rotation_coupling_matches_finite_differences_of_the_leg_lengths(params):
    """-c J_T^T dl/dt with dl/dt from leg_lengths under a small base rotation (top held), vs the Jacobian figure."""
    home, h = np.asarray(params.home_position), 1e-6
    C = np.zeros(3)
    for j in range(3):

        def lengths(s: float, j: int = j) -> np.ndarray:
            axis = np.eye(3)[j]
            q_B = np.concatenate([[math.cos(s / 2)], math.sin(s / 2) * axis])
            return kin.leg_lengths(params, home, [1, 0, 0, 0], np.zeros(3), q_B)

        l_dot = (lengths(h) - lengths(-h)) / (2 * h)
        J_T = kin.top_jacobian(params, home, [1, 0, 0, 0], np.zeros(3), [1, 0, 0, 0])
        C[j] = (-params.legs.damping * J_T.T @ l_dot)[3 + j]
    np.testing.assert_allclose(base_rotation_coupling(params), C, rtol=1e-6)
    assert np.all(C > 0)  # the base drags the top along


def _sampled_attenuation(params: StewartParameters, inertia: float, damping: float, coupling: float, w: float) -> float:
    """|theta_B / theta_T| from a 40 s time run: PD torque held over T, base rate sin(w t) dragging the top through c_TB."""
    c, T = params.controller.configurations["paper"].rotation, params.controller.sample_period
    # state (theta, theta', cos wt, sin wt): the base rate is an oscillator, so one expm covers a sample period exactly
    A = np.array([[0, 1, 0, 0], [0, -damping / inertia, 0, coupling / inertia], [0, 0, 0, -w], [0, 0, w, 0]])
    E = expm(np.block([[A, np.array([[0], [1 / inertia], [0], [0]])], [np.zeros((1, 5))]]) * T)
    Phi, Gam = E[:4, :4], E[:4, 4]
    x = np.array([0.0, 0.0, 1.0, 0.0])
    n = round(40.0 / T)
    theta = np.empty(n)
    for k in range(n):
        theta[k] = x[0]
        x = Phi @ x + Gam * (-0.5 * c.k1 * x[0] - c.k2 * x[1])
    t = np.arange(n) * T
    last = t >= 30.0  # transient gone (decay ~ (k2 + d) / 2 I ~ 10 1/s)
    X = np.column_stack([np.sin(w * t[last]), np.cos(w * t[last]), np.ones(last.sum())])
    fit = np.linalg.lstsq(X, theta[last], rcond=None)[0]
    return (1.0 / w) / math.hypot(fit[0], fit[1])  # the base angle's amplitude is 1/w


def test_rotation_attenuation_matches_a_sampled_time_simulation(params):
    """The one-axis formula vs a time run of the sampled loop, for pitch at sigma_p and roll at sigma_p / 2 (eq. 25)."""
    c = params.controller.configurations["paper"].rotation
    inertia = rotation_check(params).mechanism_inertia[1]
    d = ei.leg_damping_matrix(params)[4, 4]
    coupling = base_rotation_coupling(params)[1]
    found = []
    for w in (params.sigma_p, 0.5 * params.sigma_p):
        measured = _sampled_attenuation(params, inertia, d, coupling, w)
        assert measured == pytest.approx(rotation_attenuation(inertia, c.k1, c.k2, d, coupling, w), rel=0.02)
        found.append(measured)
    assert found[1] > 1.8 * found[0]  # the comparison sees the frequency: ~ k1 / (2 c_TB w)


# ---- effective inertia -----------------------------------------------------------------
def _leg_kinetic_energy_fd(params: StewartParameters, twist: np.ndarray, h: float = 1e-6) -> float:
    """Kinetic energy of the six legs from finite differences of the cylinder/piston CoM and leg direction."""
    p0 = np.asarray(params.home_position)
    l0 = params.home_leg_lengths
    lg = params.legs
    rod = lg.rod_length_fraction * l0

    def state(s: float):
        p = p0 + s * twist[:3]
        phi = s * twist[3:]
        ang = np.linalg.norm(phi)
        q = np.array([1.0, 0, 0, 0]) if ang == 0 else np.concatenate([[math.cos(ang / 2)], math.sin(ang / 2) * phi / ang])
        L = kin.leg_vectors(params, p, q, np.zeros(3), [1, 0, 0, 0])
        lengths = np.linalg.norm(L, axis=1)
        n = L / lengths[:, None]
        B = params.base_anchors
        c_cyl = B + (lg.cylinder_com_fraction * l0)[:, None] * n
        c_pis = B + (lengths - (1 - lg.piston_com_fraction) * l0)[:, None] * n
        return n, c_cyl, c_pis

    (n_m, cc_m, cp_m), (n_p, cc_p, cp_p) = state(-h), state(h)
    dn = (n_p - n_m) / (2 * h)  # |dn/dt| is the leg's swing rate
    vc, vp = (cc_p - cc_m) / (2 * h), (cp_p - cp_m) / (2 * h)
    I_rod = rod**2 / 12
    swing2 = np.sum(dn**2, axis=1)
    return float(
        0.5
        * np.sum(lg.cylinder_mass * (np.sum(vc**2, axis=1) + I_rod * swing2) + lg.piston_mass * (np.sum(vp**2, axis=1) + I_rod * swing2))
    )


def test_legs_effective_inertia_matches_finite_difference_kinetic_energy(params):
    """1/2 x'^T M_legs x' equals the legs' kinetic energy computed from finite differences of their motion."""
    M = ei.legs_effective_inertia(params).matrix
    rng = np.random.default_rng(1)
    for _ in range(3):
        twist = rng.normal(size=6) * np.array([0.1, 0.1, 0.1, 1.0, 1.0, 1.0])
        assert 0.5 * twist @ M @ twist == pytest.approx(_leg_kinetic_energy_fd(params, twist), rel=1e-6)
    np.testing.assert_allclose(M, M.T, atol=1e-15)


def test_ranges_follow_the_parameters(params):
    """Mass range [m, 1.2 (m + 6.5 + legs)]; legs add 20-35x I_m; heavier legs widen both ranges."""
    legs = ei.legs_effective_inertia(params)
    lo, hi = ei.mass_range(params)
    assert lo == params.top.mass and hi == pytest.approx(1.2 * (1.36 + 6.5 + legs.mass))
    assert 20 < legs.inertia[0] / params.top.inertia[0] < 35
    heavy = params.with_updates({"legs": {"piston_mass": 0.2}})
    assert ei.mass_range(heavy)[1] > hi and ei.inertia_range(heavy)[1] > ei.inertia_range(params)[1]


# ---- the paper's full form ----------------------------------------------------------------
@pytest.mark.slow
def test_full_21_state_solve_agrees_with_per_axis(params, paper_nominal):
    """The paper's 21-state LMI (slow) gives the same mu and closed-loop eigenvalues."""
    full = synthesize(params, region=PAPER_REGION, form="full")
    assert full.mu == pytest.approx(paper_nominal.mu, rel=1e-3)
    ev_full = np.linalg.eigvals(closed_loop(full.K, params.top.mass, params.sigma_r)[0])
    ev_axis = np.linalg.eigvals(closed_loop(paper_nominal.K, params.top.mass, params.sigma_r)[0])
    _assert_same_spectrum(ev_full, ev_axis, rtol=2e-2)
