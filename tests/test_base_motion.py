"""Base motion: eq. (25), its twist and acceleration against finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from model import kinematics as kin
from model.base_motion import BaseMotion, PaperWaves, StillBase, TabulatedBaseMotion, sample, smoothstep


def _world_omega_fd(motion: BaseMotion, t: float, h: float = 1e-5) -> np.ndarray:
    """World angular velocity from dR/dt R^T by central differences."""
    dR = (motion(t + h).R - motion(t - h).R) / (2 * h)
    W = dR @ motion(t).R.T
    return np.array([W[2, 1], W[0, 2], W[1, 0]])


_DRIFTING = PaperWaves(start=1.0, ramp_time=4.0, frequency_drift=(0.92, 1.08), drift_time=20.0, tones=((2, 0.005, 5.0), (3, 0.01, 3.0)))


@pytest.mark.parametrize(
    "motion", [PaperWaves(), PaperWaves(start=1.0, ramp_time=4.0), _DRIFTING], ids=["steady", "ramped", "drift-and-tones"]
)
def test_twist_and_acceleration_match_finite_differences(motion: PaperWaves) -> None:
    """v, omega, a, alpha are the exact derivatives of the pose (world frame)."""
    h = 1e-5
    for t in np.linspace(1.3, 23.0, 17):
        b = motion(t)
        assert np.allclose(b.v, (motion(t + h).p - motion(t - h).p) / (2 * h), atol=1e-8)
        assert np.allclose(b.a, (motion(t + h).v - motion(t - h).v) / (2 * h), atol=1e-7)
        assert np.allclose(b.omega, _world_omega_fd(motion, t), atol=1e-8)
        assert np.allclose(b.alpha, (motion(t + h).omega - motion(t - h).omega) / (2 * h), atol=1e-7)


def test_paper_disturbance_values_and_period() -> None:
    """eq. (25): 5 mm heave at sigma_p, Euler angles 0.125/0.25/0.1 rad at 0.5/1/0.2 sigma_p; period 50 s."""
    w = PaperWaves()
    t = 1.7
    wp = 0.4 * np.pi * t
    b = w(t)
    assert np.allclose(b.p, [0, 0, 0.005 * np.sin(wp)])
    assert np.allclose(kin.rot_to_euler(b.R), [0.125 * np.sin(0.5 * wp), 0.25 * np.sin(wp), 0.1 * np.sin(0.2 * wp)])
    later = w(t + 50.0)
    assert np.allclose(later.p, b.p, atol=1e-12) and np.allclose(later.q, b.q, atol=1e-12)
    assert not np.allclose(w(t + 25.0).q, b.q, atol=1e-3)


def test_ramp_starts_at_rest() -> None:
    """Before start the base is still; the C2 ramp starts with zero velocity and acceleration."""
    w = PaperWaves(start=2.0, ramp_time=3.0)
    for t in (0.0, 1.99, 2.0 + 1e-9):
        b = w(t)
        assert np.allclose(b.v, 0, atol=1e-6) and np.allclose(b.omega, 0, atol=1e-6)
        assert np.allclose(b.a, 0, atol=1e-3) and np.allclose(b.alpha, 0, atol=1e-3)


def test_tabulated_motion_reproduces_smooth_table(tmp_path) -> None:
    """A CSV of the paper's poses gives back the analytic pose and twist (spline accuracy)."""
    w = PaperWaves()
    ts = np.arange(0.0, 12.0, 0.02)
    rows = [[t, *w(t).p, *kin.rot_to_euler(w(t).R)] for t in ts]
    path = tmp_path / "base.csv"
    np.savetxt(path, rows, delimiter=",", header="t,x,y,z,alpha,beta,gamma", comments="")
    tab = TabulatedBaseMotion.from_csv(path)
    for t in (3.01, 6.5, 9.77):
        assert np.allclose(tab(t).p, w(t).p, atol=1e-9)
        assert np.allclose(tab(t).R, w(t).R, atol=1e-8)
        assert np.allclose(tab(t).omega, w(t).omega, atol=1e-5)


def test_tabulated_motion_bad_files(tmp_path) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y,z,alpha,beta\n0,0,0,0,0,0\n")
    with pytest.raises(ValueError, match=r"bad.csv: missing column\(s\) \['gamma'\]"):
        TabulatedBaseMotion.from_csv(bad)
    with pytest.raises(ValueError, match="cannot read base-motion CSV"):
        TabulatedBaseMotion.from_csv(tmp_path / "none.csv")
    with pytest.raises(ValueError, match="strictly increasing"):
        TabulatedBaseMotion(np.array([0, 1, 1, 2.0]), np.zeros((4, 6)))


def test_closed_form_quaternion_matches_the_rotation() -> None:
    """The plain-float quaternion (qz qy qx) agrees with the Euler rotation matrix converted by rot_to_quat."""
    w = PaperWaves(rotation_amplitude=(1.0, 1.2, 3.0), ramp_time=2.0)
    for t in np.linspace(0.1, 60.0, 97):
        # eq. (25)'s Euler angles, ramped in: A_k smoothstep(t / ramp_time) sin(c_k sigma_p t)
        envelope = smoothstep(min(t / w.ramp_time, 1.0))[0]
        r = np.asarray(w.rotation_amplitude) * envelope * np.sin(np.asarray(w.rotation_ratio) * w.sigma_p * t)
        q = w(t).q
        assert q[0] >= 0.0 and abs(np.linalg.norm(q) - 1.0) < 1e-15
        np.testing.assert_allclose(q, kin.rot_to_quat(kin.euler_to_rot(r)), rtol=0, atol=1e-14)


def _rows(motion: BaseMotion, times: np.ndarray) -> np.ndarray:
    return np.array([np.concatenate((b.p, b.q, b.v, b.omega, b.a, b.alpha)) for b in map(motion, times.tolist())])


@pytest.mark.parametrize(
    "motion",
    [
        PaperWaves(),
        PaperWaves(start=1.0, ramp_time=4.0, position_offset=(0.01, -0.02, 0.03)),
        PaperWaves(translation_amplitude=(0.004, 0.003, 0.005), rotation_ratio=(2.0, 1.0, 0.5)),
        _DRIFTING,
        StillBase(),
        TabulatedBaseMotion(np.linspace(0.0, 30.0, 40), 0.01 * np.sin(np.linspace(0.0, 30.0, 40)[:, None] * np.arange(1, 7) / 5)),
    ],
    ids=["paper", "ramped-offset", "other-amplitudes", "drift-and-tones", "still", "table"],
)
def test_vectorised_sample_equals_single_calls(motion: BaseMotion) -> None:
    """The plants batch their nodes through sample(); it must give exactly what one call per instant gives.

    Instants before the start, inside the ramp, on its ends, after it, and outside the table.
    """
    times = np.concatenate(([-1.0, 0.0, 1.0, 5.0], np.random.default_rng(3).uniform(-2.0, 40.0, 300)))
    np.testing.assert_allclose(sample(motion, times), _rows(motion, times), rtol=0, atol=1e-15)


def test_sample_falls_back_to_single_calls() -> None:
    """A base motion without its own sample() (any callable of the protocol) is sampled one instant at a time."""
    waves = PaperWaves(ramp_time=1.0)

    def motion(t: float):
        return waves(t)

    times = np.linspace(0.0, 3.0, 7)
    np.testing.assert_array_equal(sample(motion, times), _rows(waves, times))


def test_frequency_drift_integrates_the_phase() -> None:
    """With a drift (k0, k1) over D seconds the heave's instantaneous frequency (its zero crossings) goes from k0 sigma_p
    to k1 sigma_p linearly; (1, 1) is eq. (25) bit for bit; a tone's frequency and amplitude are what it says."""
    times = np.linspace(0.0, 120.0, 1201)
    plain, same = PaperWaves(start=2.0, ramp_time=3.0), PaperWaves(start=2.0, ramp_time=3.0, frequency_drift=(1.0, 1.0), drift_time=7.0)
    np.testing.assert_array_equal(sample(plain, times), sample(same, times))
    sigma, D = 0.4 * np.pi, 100.0
    waves = PaperWaves(sigma_p=sigma, rotation_amplitude=(0.0, 0.0, 0.0), frequency_drift=(0.9, 1.2), drift_time=D)
    t = np.linspace(0.0, D, 200001)
    z = sample(waves, t)[:, 2]
    crossings = t[1:][np.diff(np.sign(z)) != 0]
    mid, half_period = 0.5 * (crossings[1:] + crossings[:-1]), np.diff(crossings)
    measured = np.pi / half_period
    np.testing.assert_allclose(measured, sigma * (0.9 + 0.3 * mid / D), rtol=2e-3)
    tone = PaperWaves(translation_amplitude=(0.0, 0.0, 0.0), rotation_amplitude=(0.0, 0.0, 0.0), tones=((2, 0.005, 5.0),))
    z = sample(tone, t)[:, 2]
    assert np.isclose(z.max(), 0.005, rtol=1e-6) and np.isclose(z[np.searchsorted(t, 0.25)], 0.005, rtol=1e-6)  # 1 s period


@pytest.mark.parametrize(
    "kwargs", [{"frequency_drift": (0.0, 1.0)}, {"frequency_drift": (1.0, 1.1), "drift_time": 0.0}, {"tones": ((6, 0.1, 1.0),)}]
)
def test_bad_drift_or_tone(kwargs) -> None:
    with pytest.raises(ValueError):
        PaperWaves(**kwargs)
