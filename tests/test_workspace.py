"""The workspace governor (fmu/workspace.py, fmu/c/workspace.c): its projection against a brute-force search, the limiter's
rate and acceleration bounds, its prediction on a short wave and the bound that lets it skip the prediction, no engagement
where the stroke suffices (bit-equal FMU outputs with it on and off), and the FMU and the reference agreeing while it
governs."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from controller_fmu import OUTPUT_GROUPS, ControllerFmu

from fmu.configuration_values import configuration_start_values
from fmu.reference import ReferenceController
from fmu.workspace import (
    BISECTION_STEPS,
    SCAN_STEPS,
    Deck,
    GovernorParameters,
    admissible,
    governed_pose,
    horizon,
    limit_step,
    rotation_vector,
    search_target,
    start_values,
    steady,
)
from model import kinematics as kin
from model.base_motion import PaperWaves
from model.parameters import StewartParameters
from model.signals import ControllerInputs

PARAMS = StewartParameters()
GOVERNOR = GovernorParameters.from_fmu(start_values(PARAMS))
HOME = np.asarray(PARAMS.home_position)


def _waves(scale: float, translation: bool = True) -> PaperWaves:
    """The main job's deck motion (eq. 25 at the paper's amplitudes) times ``scale``."""
    heave = 0.005 * scale if translation else 0.0
    return PaperWaves(translation_amplitude=(0.0, 0.0, heave), rotation_amplitude=(0.125 * scale, 0.25 * scale, 0.1 * scale))


def _deck(b, r: np.ndarray = HOME, accelerated: bool = True) -> Deck:
    """The governor's deck at the base state ``b`` (with its acceleration, or not: the straight-line prediction)."""
    if not accelerated:
        return Deck(b.p, b.R, b.q, b.v, b.omega, rotation_vector(b.q), r)
    return Deck(b.p, b.R, b.q, b.v, b.omega, rotation_vector(b.q), r, b.a, b.alpha)


def _inputs(b, top_p: np.ndarray, top_q: np.ndarray, ref_p: np.ndarray = HOME) -> ControllerInputs:
    """The controller's inputs with the deck at ``b`` (base.omega in the base frame) and the top still at (top_p, top_q)."""
    return ControllerInputs(top_p, top_q, np.zeros(3), np.zeros(3), b.p, b.q, b.v, b.R.T @ b.omega, b.a, b.R.T @ b.alpha, ref_p)


def _in_range(s: tuple[float, float], d: Deck, g: GovernorParameters = GOVERNOR) -> bool:
    """Brute force, independent of the governor's own leg code: the legs of the pose at ``s`` (kinematics.leg_lengths) within
    the usable range less the margin."""
    p, q = governed_pose(PARAMS, g, d, s)
    length = kin.leg_lengths(PARAMS, p, q, d.p, d.q)
    return bool(np.all(length >= g.length_min + g.margin) and np.all(length <= g.length_max - g.margin))


def _no_wide_admissible_set_below(target: float, at, d: Deck) -> bool:
    """Brute force on a 1/400 grid: below the target, no run of admissible fractions as wide as the search's step (the search
    walks in steps of 1 / SCAN_STEPS from the current fraction and may pass over narrower ones only)."""
    grid = np.linspace(0.0, 1.0, 401)
    ok = np.array([x < target and admissible(PARAMS, GOVERNOR, d, at(x)) for x in grid])
    width = int(np.ceil(400 / SCAN_STEPS)) + 1
    return not any(ok[k : k + width].all() for k in range(401 - width))


@pytest.mark.parametrize("scale", [1.5, 2.0, 2.5])
def test_projection_is_the_least_riding_admissible_pose(scale):
    """From the set reference (the state at zero), at decks of eq. (25) beyond the stroke: the target is admissible, its legs
    (computed independently) in range, just below it is not, and a brute-force grid finds no wider admissible set below it
    (admissibility need not be monotone along the path); with the default priority the rotation rides only when the
    translation alone (s_t = 1) cannot keep the legs in range."""
    motion = _waves(scale)
    governed = rode_rotation = 0
    for t in np.linspace(0.3, 40.0, 60):
        d = _deck(motion(t))
        target = search_target(PARAMS, GOVERNOR, d)
        if target == (0.0, 0.0):
            assert admissible(PARAMS, GOVERNOR, d, (0.0, 0.0))
            continue
        governed += 1
        assert admissible(PARAMS, GOVERNOR, d, target)
        assert _in_range(target, d)
        step = 1.0 / SCAN_STEPS / 2**BISECTION_STEPS  # the search's resolution: just below the target is not admissible
        just_below = (target[0] - step, 0.0) if target[1] == 0.0 else (1.0, target[1] - step)
        assert not admissible(PARAMS, GOVERNOR, d, just_below)
        if target[1] == 0.0:
            assert _no_wide_admissible_set_below(target[0], lambda x, d=d: (x, 0.0), d)
        else:
            rode_rotation += 1
            assert target[0] == 1.0 and not admissible(PARAMS, GOVERNOR, d, (1.0, 0.0))
            assert _no_wide_admissible_set_below(target[1], lambda x: (1.0, x), d)
    assert governed > 10
    if scale <= 1.5:
        assert rode_rotation == 0  # the translation alone covers 1.5x


def _heave_waves() -> PaperWaves:
    """Eq. (25) plus a 1 s, 5 mm heave (5 sigma_p): the legs at 95 % of the stroke, past the margin by 0.1 mm only."""
    return PaperWaves(tones=((2, 0.005, 5.0),))


def test_a_short_wave_is_not_taken_for_a_large_one():
    """Eq. (25) plus a 1 s heave, two periods of the heave around each of eq. (25)'s 16 largest leg excursions: the
    second-order prediction (the deck's acceleration) rides at most half as far as the straight line from the twist alone,
    which runs on past the heave's turning points; at a whole ride both predictions are the straight line's."""
    motion = _heave_waves()
    t = np.arange(0.0, 50.0, 0.05)
    level = np.array([1.0, 0.0, 0.0, 0.0])
    excursion = [float(np.max(np.abs(kin.leg_lengths(PARAMS, HOME, level, b.p, b.q) - PARAMS.home_leg_lengths))) for b in map(motion, t)]
    peaks = t[np.argsort(excursion)[-16:]]
    second = straight = 0.0
    for t0 in peaks:
        for tk in t0 + np.arange(-1.0, 1.0, 0.02):
            b = motion(float(tk))
            second = max(second, search_target(PARAMS, GOVERNOR, _deck(b))[0])
            straight = max(straight, search_target(PARAMS, GOVERNOR, _deck(b, accelerated=False))[0])
    assert straight > 0.0
    assert second <= 0.5 * straight, (second, straight)
    b = motion(float(peaks[-1]))
    for whole in [(1.0, 0.0), (1.0, 0.3)]:
        for ahead, line in zip(horizon(GOVERNOR, _deck(b), whole), horizon(GOVERNOR, _deck(b, accelerated=False), whole), strict=True):
            assert np.array_equal(ahead.p, line.p) and np.array_equal(ahead.q, line.q)


@pytest.mark.parametrize("scale", [1.0, 1.5, 2.0])
def test_steady_bound_holds(scale):
    """Wherever :func:`steady` says the set reference's legs stay inside over the look-ahead (and admissible() therefore skips
    the prediction at s = 0), the legs computed independently (kinematics.leg_lengths) on every predicted deck are inside
    the range less the margin: the bound is safe; and it is not empty: on the main job's deck it holds most of the time."""
    amplitudes = {"translation_amplitude": (0.0, 0.0, 0.005 * scale), "rotation_amplitude": (0.125 * scale, 0.25 * scale, 0.1 * scale)}
    motion = PaperWaves(**amplitudes, tones=((2, 0.005, 5.0),))
    held = 0
    times = np.arange(0.0, 50.0, 0.1)
    for t in times:
        d = _deck(motion(float(t)))
        if not steady(PARAMS, GOVERNOR, d):
            continue
        held += 1
        for ahead in horizon(GOVERNOR, d, (0.0, 0.0)):
            length = kin.leg_lengths(PARAMS, HOME, [1.0, 0.0, 0.0, 0.0], ahead.p, ahead.q)
            assert np.all(length >= GOVERNOR.length_min + GOVERNOR.margin) and np.all(length <= GOVERNOR.length_max - GOVERNOR.margin)
    if scale == 1.0:
        assert held > 0.5 * len(times)


def test_rotation_priority_rides_the_attitude_first():
    """The other priority: the attitude rides first, the position stays at the set reference while that suffices."""
    g = GovernorParameters.from_fmu({**start_values(PARAMS), "ws.priority": 1})
    decks = [_deck(_waves(1.5)(t)) for t in np.linspace(0.3, 20.0, 40)]
    decks = [d for d in decks if not admissible(PARAMS, g, d, (0.0, 0.0))]
    assert decks
    for d in decks:
        target = search_target(PARAMS, g, d)
        assert target[0] == 0.0 and 0.0 < target[1] < 1.0
        assert admissible(PARAMS, g, d, target) and _in_range(target, d, g)


def test_limiter_respects_rate_and_acceleration():
    """Random targets: ds/dt <= rate rising, -ds/dt <= release_rate falling (the slower limit reached, so the two are told
    apart), |d2s/dt2| <= acceleration inside (0, 1) (at the ends of [0, 1] the fraction stops), and it settles exactly on a
    held target."""
    rng = np.random.default_rng(7)
    T = PARAMS.controller.sample_period
    worst_rate = worst_acc = worst_fall = 0.0
    for _ in range(100):
        s, rate, target = 0.0, 0.0, 0.0
        for k in range(300):
            if k % 37 == 0:
                target = float(rng.uniform(0.0, 1.0)) if rng.uniform() < 0.7 else 0.0
            s_new, rate_new = limit_step(s, rate, target, GOVERNOR, T)
            worst_rate = max(worst_rate, rate_new)
            worst_fall = max(worst_fall, -rate_new)
            if 0.0 < s_new < 1.0:
                worst_acc = max(worst_acc, abs(rate_new - rate) / T)
            s, rate = s_new, rate_new
        for _ in range(200):
            s, rate = limit_step(s, rate, target, GOVERNOR, T)
        assert (s, rate) == (target, 0.0)
    assert GOVERNOR.release_rate < GOVERNOR.rate
    assert worst_rate <= GOVERNOR.rate * (1 + 1e-9) and worst_rate > GOVERNOR.release_rate * 1.5
    assert worst_fall <= GOVERNOR.release_rate * (1 + 1e-9) and worst_fall > GOVERNOR.release_rate * 0.99
    assert worst_acc <= GOVERNOR.acceleration * (1 + 1e-9)


@pytest.mark.parametrize("priority", [0, 1], ids=["translation-first", "rotation-first"])
def test_governed_reference_is_smooth_and_keeps_the_legs_in_range(built_fmu, priority):
    """Eq. (25) at 2x ramped in, through the FMU's governor (either priority) with the top on the reference it outputs: the
    riding fractions'
    rates and accelerations within the limits, the reference's speed bounded (no jumps), the legs at the reference never at
    the stops; the deck back at rest, the reference returns exactly to the set one."""
    motion = PaperWaves(translation_amplitude=(0, 0, 0.01), rotation_amplitude=(0.25, 0.5, 0.2), start=0.5, ramp_time=3.0)
    T = PARAMS.controller.sample_period
    values = {**configuration_start_values(built_fmu.params), "ws.priority": priority}
    fmu = ControllerFmu(built_fmu, f"ws-smooth-{priority}").start(parameters=values)
    top_p, top_q = HOME, np.array([1.0, 0.0, 0.0, 0.0])
    rows = []
    for k in range(2500):
        b = motion(k * T) if k < 2000 else motion(0.0)  # 20 s of waves, then the deck at rest
        fmu.set(_inputs(b, top_p, top_q).groups())
        ref_p, ref_q, ride = fmu.get("ref_used.p"), fmu.get("ref_used.q"), fmu.get("ride")
        length = kin.leg_lengths(PARAMS, ref_p, ref_q, b.p, b.q)
        rows.append([*ride, *ref_p, float(np.max(np.abs(length - PARAMS.home_leg_lengths)))])
        top_p, top_q = ref_p, ref_q
        fmu.step(k * T, T)
    fmu.free()
    a = np.array(rows)
    rate = np.diff(a[:, :2], axis=0) / T
    inside = (a[2:, :2] > 0.0) & (a[2:, :2] < 1.0)  # the limiter stops the fraction at the ends of [0, 1]
    acc = np.diff(rate, axis=0) / T
    assert np.count_nonzero(a[:, priority]) > 300  # it rode, the first priority's fraction
    assert np.max(rate) <= GOVERNOR.rate * (1 + 1e-6) and np.max(-rate) <= GOVERNOR.release_rate * (1 + 1e-6)
    assert np.max(np.abs(acc[inside])) <= GOVERNOR.acceleration * (1 + 1e-6)
    # m/s, over the waves (the deck's jump to rest moves a riding reference with it); the deck's own speeds at 2x are ~0.1 m/s
    assert np.max(np.linalg.norm(np.diff(a[:2000, 2:5], axis=0), axis=1)) / T < 0.5
    assert np.max(a[:, 5]) < PARAMS.legs.stroke
    assert np.array_equal(a[-1, :2], [0.0, 0.0]) and np.array_equal(a[-1, 2:5], HOME)


def test_main_job_never_engages():
    """The main job's deck (eq. 25 at the paper's amplitudes, 52.8 of 60 mm) over 2 whole periods of eq. (25): the target stays
    at the set reference, margin and look-ahead included."""
    motion = _waves(1.0)
    for t in np.arange(0.0, 100.0, 0.01):
        assert search_target(PARAMS, GOVERNOR, _deck(motion(t))) == (0.0, 0.0)


def _run(fmu: ControllerFmu, sequence: list[ControllerInputs], T: float) -> np.ndarray:
    rows = []
    for k, inputs in enumerate(sequence):
        fmu.set(inputs.groups())
        rows.append(fmu.all_outputs())
        fmu.step(k * T, T)
    return np.array(rows)


def _sequence(scale: float, n: int, rng: np.random.Generator, start: float = 0.0) -> list[ControllerInputs]:
    """The deck of eq. (25) times ``scale``; the top near the ride pose (a few mm and mrad off)."""
    motion = _waves(scale)
    T = PARAMS.controller.sample_period
    out = []
    for k in range(n):
        b = motion(start + k * T)
        top_q = kin.quat_multiply(b.q, np.array([1.0, *rng.uniform(-0.004, 0.004, 3)]))
        top_q /= np.linalg.norm(top_q)
        out.append(_inputs(b, b.p + b.R @ HOME + rng.uniform(-0.003, 0.003, 3), top_q))
    return out


def test_fmu_outputs_bit_equal_with_the_governor_on_and_off_where_the_stroke_suffices(built_fmu):
    """The main job's deck, the top near home: every output of the FMU with the governor on equals, bit for bit, the FMU's
    with it off (the governor never engages: ride = 0, ref_used = ref.p, level)."""
    rng = np.random.default_rng(3)
    motion = _waves(1.0)
    T = PARAMS.controller.sample_period
    sequence = []
    for k in range(2000):
        b = motion(8.0 + 0.05 * k)  # 100 s of deck at 0.05 s: every phase of eq. (25)'s components
        sequence.append(_inputs(b, HOME + rng.uniform(-0.001, 0.001, 3), np.array([1.0, 0.0, 0.0, 0.0])))
    values = configuration_start_values(built_fmu.params)
    on = _run(ControllerFmu(built_fmu, "ws-on").start(parameters=values), sequence, T)
    off = _run(ControllerFmu(built_fmu, "ws-off").start(parameters={**values, "ws.enabled": False}), sequence, T)
    assert np.array_equal(on, off)
    names = [f"{g}[{i + 1}]" for g, n in OUTPUT_GROUPS.items() for i in range(n)]
    ride = on[:, names.index("ride[1]") : names.index("ride[2]") + 1]
    assert not np.any(ride)


def test_fmu_agrees_with_reference_while_governed(built_fmu):
    """Eq. (25) at 2x, the top near the ride pose: the FMU's outputs (the reference used, the riding fractions, the workspace
    used, the forces) within 1e-9 of the Python reference while the governor rides, and again after a serialised state is
    restored mid-run."""
    rng = np.random.default_rng(11)
    T = PARAMS.controller.sample_period
    sequence = _sequence(2.0, 500, rng, start=3.0)
    values = configuration_start_values(built_fmu.params)
    fmu = ControllerFmu(built_fmu, "ws-agree").start(parameters=values)
    reference = ReferenceController(built_fmu.params, built_fmu.K)
    worst, governed, saved, blob = 0.0, 0, None, None
    for k, inputs in enumerate(sequence):
        if k == 250:
            blob = fmu.serialized_state()
            saved = copy.deepcopy(reference)
        fmu.set(inputs.groups())
        out = reference.sample(inputs)
        governed += bool(np.any(out.ride))
        expected = out.vector()
        worst = max(worst, float(np.max(np.abs(fmu.all_outputs() - expected) / (np.abs(expected) + 1.0))))
        fmu.step(k * T, T)
        reference.advance()
    fmu.restore_state(blob)
    for k, inputs in enumerate(sequence[250:], start=250):
        fmu.set(inputs.groups())
        expected = saved.sample(inputs).vector()
        worst = max(worst, float(np.max(np.abs(fmu.all_outputs() - expected) / (np.abs(expected) + 1.0))))
        fmu.step(k * T, T)
        saved.advance()
    fmu.free()
    assert governed > 100
    assert worst <= 1e-9, f"largest relative difference {worst:.3g}"
