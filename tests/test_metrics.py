"""Metrics on synthetic signals with known content: exact DFT bins, windows, rotation angles, baseline."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cosim.metrics.reference import Baseline, compute_metrics, locked_leg_baseline, metric_window, spectral_components
from cosim.recorder import RunRecord
from model import kinematics as kin
from model.base_motion import PaperWaves, StillBase
from model.kinematics import rotation_angle, to_euler
from model.parameters import StewartParameters

SIGMA = 0.4 * math.pi
H = 0.01


def _signal(t: np.ndarray) -> tuple[np.ndarray, dict[str, float]]:
    """DC + sigma_p + 2 sigma_p (internal-model frequencies) + 0.5, 0.2, 3.3 sigma_p and a 0.31 Hz off-grid term."""
    parts = {"dc": 0.7e-3, "s1": 0.4e-3, "s2": 0.25e-3}
    x = parts["dc"] + parts["s1"] * np.sin(SIGMA * t + 0.3) + parts["s2"] * np.cos(2 * SIGMA * t - 1.1)
    broadband = 0.3e-3 * np.sin(0.5 * SIGMA * t) + 0.2e-3 * np.sin(0.2 * SIGMA * t + 0.5) + 0.1e-3 * np.sin(3.3 * SIGMA * t)
    return x + broadband, parts | {"residual": math.sqrt((0.3e-3**2 + 0.2e-3**2 + 0.1e-3**2) / 2)}


def test_spectral_components_recover_known_amplitudes_exactly() -> None:
    """Over whole 50 s windows the three internal-model components and the residual RMS come out exact."""
    t = np.arange(10000) * H + 40.0  # two 50 s windows
    x, parts = _signal(t)
    (dc, a1, a2), residual = spectral_components(x, H, [0.0, SIGMA, 2 * SIGMA])
    assert dc == pytest.approx(parts["dc"], abs=1e-15)
    assert a1 == pytest.approx(parts["s1"], rel=1e-10)
    assert a2 == pytest.approx(parts["s2"], rel=1e-10)
    assert residual == pytest.approx(parts["residual"], rel=1e-10)


def test_spectral_components_refuse_a_window_of_partial_periods() -> None:
    x = np.zeros(1234)
    with pytest.raises(ValueError, match="not on a DFT bin"):
        spectral_components(x, H, [SIGMA])


def test_metric_window_takes_the_last_whole_periods_after_settling() -> None:
    t = np.arange(14000) * H
    w = metric_window(t, H, 50.0, settled_at=40.0)
    assert (w.start, w.stop, w.count, w.complete) == (4000, 14000, 2, True)
    w = metric_window(t, H, 50.0, settled_at=45.0)  # only one whole window fits after 45 s
    assert (w.start, w.count) == (9000, 1)
    w = metric_window(t[:3000], H, 50.0, settled_at=10.0)  # none fits: everything after settling, flagged
    assert (w.start, w.stop, w.count, w.complete) == (1000, 3000, 0, False)


def test_to_euler_and_rotation_angle_match_the_kinematics_module() -> None:
    """The vectorised Euler angles equal rot_to_euler(quat_to_rot(q)); the angle is sign-invariant."""
    rng = np.random.default_rng(3)
    r = rng.uniform([-1, -1.2, -3], [1, 1.2, 3], size=(50, 3))
    q = np.array([kin.rot_to_quat(kin.euler_to_rot(ri)) for ri in r])
    np.testing.assert_allclose(to_euler(q), r, atol=1e-12)
    axis_angle = rng.uniform(0, 3.0, 50)
    q_axis = np.column_stack([np.cos(axis_angle / 2), np.sin(axis_angle / 2), np.zeros(50), np.zeros(50)])
    np.testing.assert_allclose(rotation_angle(q_axis), axis_angle, atol=1e-12)
    np.testing.assert_allclose(rotation_angle(-q_axis), axis_angle, atol=1e-12)


def _record(t: np.ndarray, top_p: np.ndarray, top_q: np.ndarray, f: np.ndarray) -> RunRecord:
    n = len(t)
    z3, z6 = np.zeros((n, 3)), np.zeros((n, 6))
    return RunRecord(
        t=t,
        base_p=z3,
        base_q=np.tile([1.0, 0, 0, 0], (n, 1)),
        top_p=top_p,
        top_q=top_q,
        top_v=z3,
        top_omega=z3,
        leg_lengths=z6,
        leg_rates=z6,
        f_cmd=f,
        f_applied=f,
        u_F=z3,
        u_tau=z3,
        closure_residual=np.full(n, 1e-9),
        jacobian_cond=np.linspace(10, 12, n),
        end_stop_hits=np.zeros(n),
        deck_wrench=z6,
        energy=np.zeros(n),
    )


def test_compute_metrics_on_a_synthetic_run() -> None:
    """Known error signal on z, known rotation about x, baseline with 100x the rotation and 10x the translation."""
    t = np.arange(14000) * H
    ref = np.array([0.0, 0.0, 0.18])
    x, parts = _signal(t)
    top_p = np.tile(ref, (len(t), 1))
    top_p[:, 2] -= x  # e = ref - p = x on z
    angle = 1e-3 * np.sin(0.5 * SIGMA * t)
    top_q = np.column_stack([np.cos(angle / 2), np.sin(angle / 2), np.zeros_like(t), np.zeros_like(t)])
    f = np.tile([10.0, 11, 12, 13, 14, 15], (len(t), 1))
    f[100, 0] = -40.0  # a transient before the window
    stride = 10
    bp = np.tile(ref, (len(t[::stride]), 1))
    bp[:, 2] -= 10 * x[::stride]
    ba = 100 * angle[::stride]
    bq = np.column_stack([np.cos(ba / 2), np.sin(ba / 2), np.zeros_like(ba), np.zeros_like(ba)])
    f[200, 3] = 60.0  # at the force limit below: one saturated sample
    m = compute_metrics(_record(t, top_p, top_q, f), H, ref, SIGMA, 50.0, 40.0, Baseline(t[::stride], bp, bq), force_limit=60.0)
    z = m["translation_error"]["axes"]["z"]
    assert z["dc_m"] == pytest.approx(parts["dc"], rel=1e-9)
    assert z["sigma_p_m"] == pytest.approx(parts["s1"], rel=1e-9)
    assert z["two_sigma_p_m"] == pytest.approx(parts["s2"], rel=1e-9)
    assert z["residual_rms_m"] == pytest.approx(parts["residual"], rel=1e-9)
    assert m["translation_error"]["axes"]["x"]["rms_m"] == 0.0
    assert m["rotation"]["rms_rad"] == pytest.approx(1e-3 / math.sqrt(2), rel=1e-9)
    assert m["rotation"]["euler_rms_rad"][0] == pytest.approx(1e-3 / math.sqrt(2), rel=1e-9)
    assert m["rotation_attenuation"] == pytest.approx(100.0, rel=1e-3)
    assert m["translation_attenuation"] == pytest.approx(10.0, rel=1e-3)
    assert m["leg_force"]["peak_N"] == 15.0 and m["leg_force"]["peak_whole_run_N"] == 60.0
    assert m["saturated_samples"] == 1 and m["samples"] == len(t)
    assert m["leg_force"]["rms_per_leg_N"] == pytest.approx([10, 11, 12, 13, 14, 15])
    assert m["max_jacobian_cond"] == pytest.approx(12.0)
    assert m["window"]["start_s"] == pytest.approx(40.0) and m["window"]["count"] == 2


def test_locked_leg_baseline_on_a_still_base_is_the_home_pose() -> None:
    params = StewartParameters()
    b = locked_leg_baseline(params, StillBase(), np.array([0.0, 1.0]))
    np.testing.assert_allclose(b.top_p, np.tile(params.home_position, (2, 1)), atol=1e-12)
    np.testing.assert_allclose(b.top_q, np.tile([1.0, 0, 0, 0], (2, 1)), atol=1e-12)


def test_locked_leg_baseline_is_the_forward_kinematics_of_the_home_lengths() -> None:
    """The closed form (top carried rigidly at its home pose) against Newton forward kinematics on the waving base."""
    params = StewartParameters()
    waves = PaperWaves(sigma_p=params.sigma_p, ramp_time=2.0)
    t = np.sort(np.random.default_rng(5).uniform(0.0, 60.0, 25))
    b = locked_leg_baseline(params, waves, t)
    moved = 0.0
    for ti, p, q in zip(t, b.top_p, b.top_q, strict=True):
        base = waves(float(ti))
        p_fk, q_fk = kin.forward_kinematics(params, params.home_leg_lengths, base.p, base.q)  # its own initial guess
        np.testing.assert_allclose(p, p_fk, rtol=0, atol=1e-10)
        assert abs(abs(float(np.dot(q, q_fk))) - 1.0) < 1e-12  # the same rotation (either sign)
        moved = max(moved, float(np.linalg.norm(p - params.home_position)))
    assert moved > 0.01  # the deck moved the top by centimetres


def test_locked_leg_baseline_keeps_the_legs_at_home_length() -> None:
    """Forward kinematics on the waving base: the legs' lengths equal the home lengths (two computations agree)."""
    params = StewartParameters()
    waves = PaperWaves(sigma_p=params.sigma_p)
    t = np.array([0.7, 3.1, 12.4])
    b = locked_leg_baseline(params, waves, t)
    for ti, p, q in zip(t, b.top_p, b.top_q, strict=True):
        base = waves(ti)
        np.testing.assert_allclose(kin.leg_lengths(params, p, q, base.p, base.q), params.home_leg_lengths, atol=1e-10)


def test_the_window_starts_after_a_payload_ramp_longer_than_the_waves_start(tmp_path: Path) -> None:
    """A 60 s payload ramp, waves from 40 s ramped in over 5 s, 25 s settling: the window starts at 60 + 25 s, not 45 + 25."""
    from cosim.execution.runner import load
    from cosim.metrics.window import planned_window

    scenario = tmp_path / "slow_payload.yaml"
    scenario.write_text(
        "duration: 170.0\nplant: {type: rigid, parameters: {payload: {mass: 6.5, ramp_time: 60.0}}}\n"
        "base_motion: {type: paper, start: 40.0, ramp_time: 5.0}\nmetrics: {settling_time: 25.0}\n"
        "controller: {configuration: paper}\noutputs: {plots: false, animation: false}\n"
    )
    spec = load(scenario)
    assert spec.settled_at == pytest.approx(85.0)
    H = spec.scenario.master.communication_step
    window = planned_window(spec.steps, 0.0, H, spec.window_period, spec.settled_at)
    assert window.count == 1 and window.start * H == pytest.approx(120.0)  # one whole 50 s period fits after 85 s
    short = tmp_path / "quick_payload.yaml"
    short.write_text(scenario.read_text().replace("ramp_time: 60.0", "ramp_time: 30.0"))
    assert load(short).settled_at == pytest.approx(70.0)  # the waves' start and ramp then set it
