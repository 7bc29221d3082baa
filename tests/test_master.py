"""The master loop: call ordering, integer-counter time, delay, noise, actuator lag, clean stops."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from cosim.master import (
    ActuatorLag,
    Command,
    CommunicationStepError,
    ControllerError,
    MasterSettings,
    MeasurementChannel,
    NoiseLevels,
    run_cosimulation,
)
from cosim.recorder import Recorder
from model.kinematics import quat_multiply
from model.plant import PlantDivergedError
from model.signals import ControllerInputs, PlantOutputs


class FakePlant:
    """Records calls; its top position's x is the time, so the controller's view of time can be checked."""

    def __init__(self, events: list, fail_at: float | None = None) -> None:
        self.events = events
        self.t = 0.0
        self.fail_at = fail_at

    def outputs(self) -> PlantOutputs:
        self.events.append(("outputs", self.t))
        z = np.zeros(3)
        return PlantOutputs(
            t=self.t,
            top_p=np.array([self.t, 0.0, 0.18]),
            top_q=np.array([1.0, 0, 0, 0]),
            top_v=z,
            top_omega=z,
            base_p=z,
            base_q=np.array([1.0, 0, 0, 0]),
            base_v=z,
            base_omega=z,
            base_a=z,
            base_omega_dot=z,
            leg_lengths=np.zeros(6),
            leg_rates=np.zeros(6),
            closure_residual=0.0,
            deck_wrench=np.zeros(6),
            energy=0.0,
            jacobian_cond=1.0,
            end_stop=np.zeros(6, bool),
            end_stop_hits=0,
        )

    def step(self, forces: np.ndarray, H: float) -> None:
        self.events.append(("step", self.t, forces.copy(), H))
        self.t += H  # deliberately accumulated: the master must not use this for its own time

    def lock_legs(self, lengths: np.ndarray | None) -> None:
        raise AssertionError("the master never locks the legs (the runner does)")


class FakeController:
    """Force = (the measured time, k); raises ControllerError at step ``fail_at``."""

    def __init__(self, events: list, fail_at: int | None = None) -> None:
        self.events = events
        self.fail_at = fail_at
        self.k = 0
        self.closed = False
        self.log = ["[ERROR] [logStatusError] top.p[1] = nan"]

    def start(self, t0: float) -> None:
        self.events.append(("start", t0))

    def outputs(self, measured: ControllerInputs) -> Command:
        if self.k == self.fail_at:
            raise ControllerError("fmi2GetReal failed with status 3 (error)", status=3, log=self.log)
        self.events.append(("controller_outputs", float(measured.top_p[0])))
        return Command(np.full(6, float(self.k)), np.zeros(3), np.zeros(3))

    def advance(self, t: float, H: float) -> None:
        self.events.append(("advance", t, H))
        self.k += 1

    def close(self) -> None:
        self.closed = True


def test_ordering_per_communication_point() -> None:
    """outputs(t_k) -> controller inputs/outputs -> plant.step(f_k, H) -> doStep(t_k, H), then t_{k+1}."""
    events: list = []
    settings = MasterSettings(H=0.01, steps=3, ref_p=(0.0, 0.0, 0.18))
    result = run_cosimulation(FakePlant(events), FakeController(events), settings)
    kinds = [e[0] for e in events]
    assert kinds == ["start"] + ["outputs", "controller_outputs", "step", "advance"] * 3
    steps = [e for e in events if e[0] == "step"]
    assert [float(s[2][0]) for s in steps] == [0.0, 1.0, 2.0], "the force from t_k is held over [t_k, t_k + H]"
    advances = [e for e in events if e[0] == "advance"]
    assert [a[1] for a in advances] == [0.0, 0.01, 0.02]
    assert result.completed and result.steps_done == 3 and result.t_end == pytest.approx(0.03)


def test_time_comes_from_an_integer_counter() -> None:
    """fmi2DoStep gets k * H exactly (an accumulated sum of 0.1 drifts off it)."""
    events: list = []
    H, n = 0.1, 1000
    run_cosimulation(FakePlant(events), FakeController(events), MasterSettings(H=H, steps=n, ref_p=(0, 0, 0.18)))
    times = [e[1] for e in events if e[0] == "advance"]
    assert times == [k * H for k in range(n)]
    accumulated = np.cumsum([0.0] + [H] * (n - 1))
    assert any(a != k * H for k, a in enumerate(accumulated)), "the check above would not catch drift"


def test_measurement_delay_in_whole_steps() -> None:
    """With a delay of d steps the controller sees the plant output of t_{k-d} (the first one repeated at start)."""
    events: list = []
    H, d = 0.01, 3
    run_cosimulation(FakePlant(events), FakeController(events), MasterSettings(H=H, steps=8, ref_p=(0, 0, 0.18), measurement_delay_steps=d))
    seen = [e[1] for e in events if e[0] == "controller_outputs"]
    expected = [max(k - d, 0) * H for k in range(8)]
    np.testing.assert_allclose(seen, expected, atol=1e-12)


def _measurement(rng: np.random.Generator) -> ControllerInputs:
    q = rng.normal(size=4)
    return ControllerInputs(
        rng.normal(size=3),
        q / np.linalg.norm(q),
        rng.normal(size=3),
        rng.normal(size=3),
        rng.normal(size=3),
        np.array([1.0, 0, 0, 0]),
        rng.normal(size=3),
        rng.normal(size=3),
        rng.normal(size=3),
        rng.normal(size=3),
        np.array([0, 0, 0.18]),
    )


def test_noise_is_seeded_and_has_the_requested_spread() -> None:
    noise = NoiseLevels(top_position_m=1e-4, top_rotation_rad=2e-3, top_velocity_m_s=3e-3)
    m = _measurement(np.random.default_rng(0))
    a = MeasurementChannel(0, noise, seed=7)(m)
    b = MeasurementChannel(0, noise, seed=7)(m)
    c = MeasurementChannel(0, noise, seed=8)(m)
    np.testing.assert_array_equal(a.top_p, b.top_p)
    assert not np.array_equal(a.top_p, c.top_p)
    channel = MeasurementChannel(0, noise, seed=1)
    samples = [channel(m) for _ in range(4000)]
    dp = np.array([s.top_p - m.top_p for s in samples])
    dv = np.array([s.top_v - m.top_v for s in samples])
    assert np.std(dp) == pytest.approx(1e-4, rel=0.05)
    assert np.std(dv) == pytest.approx(3e-3, rel=0.05)
    # rotation noise: small body-frame angles, unit quaternions; vector part of q^-1 q_noisy ~ dphi / 2
    q0 = m.top_q
    conj = np.array([q0[0], -q0[1], -q0[2], -q0[3]])
    rel = np.array([quat_multiply(conj, s.top_q) for s in samples])
    np.testing.assert_allclose(np.linalg.norm([s.top_q for s in samples], axis=1), 1.0, atol=1e-14)
    assert np.std(2 * rel[:, 1:]) == pytest.approx(2e-3, rel=0.05)
    np.testing.assert_array_equal(samples[0].base_p, m.base_p)  # no noise where none was asked for


def test_actuator_lag_gives_the_exact_step_mean_of_the_continuous_lag() -> None:
    """Per step, the plant gets the mean over [t_k, t_k + H] of tau f' = f_cmd - f (command held); checked by quadrature."""
    tau, H = 0.03, 0.01
    lag = ActuatorLag(tau)
    commands = [np.full(6, 2.0)] * 3 + [np.full(6, -1.0)] * 6 + [np.full(6, 5.0)] * 4
    applied = [lag(c, H)[0] for c in commands]

    f = commands[0][0]  # the lag starts at the first command
    for k, c in enumerate(commands):
        c0 = c[0]
        mean, _ = quad(lambda s, f=f, c0=c0: c0 + (f - c0) * math.exp(-s / tau), 0.0, H)
        assert applied[k] == pytest.approx(mean / H, rel=1e-12)
        f = c0 + (f - c0) * math.exp(-H / tau)
    np.testing.assert_array_equal(ActuatorLag(0.0)(np.full(6, 3.0), H), 3.0)  # tau = 0 passes the command through


def test_controller_error_stops_cleanly_and_keeps_what_was_recorded() -> None:
    events: list = []
    controller = FakeController(events, fail_at=5)
    recorder = Recorder(10)
    result = run_cosimulation(FakePlant(events), controller, MasterSettings(H=0.01, steps=10, ref_p=(0, 0, 0.18)), observer=recorder)
    assert not result.completed
    assert result.steps_done == 5
    assert "t = 0.0500 s" in result.stop_reason and "ControllerError" in result.stop_reason
    assert "top.p[1] = nan" in result.stop_reason, "the FMU's log travels with the error"
    assert len(recorder.record()) == 5
    assert controller.closed


def test_a_refused_step_is_named_as_the_communication_step() -> None:
    """A controller's fmi2Discard of a step is its refusal of H: the master names master.communication_step; any other
    failure stays a ControllerError."""

    class Refusing(FakeController):
        def advance(self, t: float, H: float) -> None:
            raise ControllerError("c.fmu: fmi2DoStep failed with status 2 (discard).", status=2, log=["[DISCARD] off the grid"])

    events: list = []
    result = run_cosimulation(FakePlant(events), Refusing(events), MasterSettings(H=0.015, steps=3, ref_p=(0, 0, 0.18)))
    assert not result.completed and result.steps_done == 0
    assert "CommunicationStepError" in result.stop_reason and "master.communication_step = 0.015 s" in result.stop_reason
    assert "off the grid" in result.stop_reason, "the controller's log travels with the error"
    assert issubclass(CommunicationStepError, ControllerError)


def test_a_diverging_plant_stops_the_run_cleanly() -> None:
    """PlantDivergedError (non-finite plant state) ends the run with a reason, keeping what was recorded."""

    class Diverging(FakePlant):
        def step(self, forces: np.ndarray, H: float) -> None:
            if self.t >= 0.03 - 1e-12:
                raise PlantDivergedError("the integration produced a non-finite state")
            super().step(forces, H)

    events: list = []
    controller = FakeController(events)
    recorder = Recorder(10)
    result = run_cosimulation(Diverging(events), controller, MasterSettings(H=0.01, steps=10, ref_p=(0, 0, 0.18)), observer=recorder)
    assert not result.completed and result.steps_done == 3
    assert "PlantDivergedError" in result.stop_reason and "non-finite" in result.stop_reason
    assert len(recorder.record()) >= 3 and controller.closed


def test_settings_reject_bad_step() -> None:
    with pytest.raises(ValueError, match="H: the communication step"):
        MasterSettings(H=0.0, steps=1, ref_p=(0, 0, 0))
