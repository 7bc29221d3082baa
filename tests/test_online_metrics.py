"""The metrics and figures a run accumulates while it goes equal the reference computations on its full record."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from cosim.execution.execute import BASELINE_SPACING
from cosim.execution.prepare import load, prepare
from cosim.execution.runner import run_prepared
from cosim.metrics.online import planned_window
from cosim.metrics.reference import compute_metrics, locked_leg_baseline, metric_window
from cosim.report import plots
from cosim.report.envelope import EnvelopeAccumulator

# waves from t = 0 with a 10 s period (ratios 1, 0.5, 1), settled at 3 s: two whole 10 s windows in 24 s
WAVES = (
    "base_motion: {type: paper, ramp_time: 2.0, rotation_ratio: [1.0, 0.5, 1.0]}\nmetrics: {settling_time: 1.0}\n"
    "plant: {type: rigid}\noutputs: {plots: false, animation: false}\n"
)
SPECTRAL = ("dc_m", "sigma_p_m", "two_sigma_p_m")


def _reference(series, **kw):
    """Today's compute_metrics on the run's full record (top pose float64, leg forces float32 as a run keeps them)."""
    p, q, f = series.arrays()
    record = SimpleNamespace(
        t=series.t,
        top_p=p,
        top_q=q,
        f_cmd=f,
        final_end_stop_hits=series.final_end_stop_hits,
        max_jacobian_cond=series.max_jacobian_cond,
        max_closure_residual=series.max_closure_residual,
        governor=lambda H: series.governor,  # not in the spill file: the streamed recorder's own figures
    )
    return compute_metrics(record, **kw)


def _assert_same(streamed, reference, path=""):
    """RMS and peaks to 1e-12 relative, the DFT components to 1e-15 m absolute; everything else equal."""
    if isinstance(reference, dict):
        assert streamed.keys() == reference.keys(), path
        for k in reference:
            _assert_same(streamed[k], reference[k], f"{path}/{k}")
    elif isinstance(reference, list):
        assert len(streamed) == len(reference), path
        for i, (a, b) in enumerate(zip(streamed, reference, strict=True)):
            _assert_same(a, b, f"{path}[{i}]")
    elif isinstance(reference, float) and not isinstance(reference, bool):
        if math.isnan(reference):
            assert math.isnan(streamed), path
        elif path.rsplit("/", 1)[-1] in SPECTRAL or path.endswith("internal_model_components_max_m"):
            assert streamed == pytest.approx(reference, rel=0, abs=1e-15), path
        else:
            assert streamed == pytest.approx(reference, rel=1e-12, abs=0), path
    else:
        assert streamed == reference, path


def _run(tmp_path: Path, text: str, stop_after: int | None = None):
    scenario = tmp_path / "s.yaml"
    scenario.write_text("duration: 24.0\n" + text)
    spec = load(scenario)
    run = prepare(spec)
    calls = iter(range(10**9))
    stop = (lambda: "test stop" if next(calls) >= stop_after else None) if stop_after is not None else None
    outcome = run_prepared(run, tmp_path / "out", progress=False, stop=stop)
    H = run.settings.H
    kw = {
        "H": H,
        "ref_p": np.asarray(run.settings.ref_p),
        "sigma_p": spec.sigma_p,
        "window_period": spec.window_period,
        "settled_at": spec.settled_at,
        "force_limit": float(spec.params.legs.force_limit),
    }
    stride = max(1, round(BASELINE_SPACING / H))
    kw["baseline"] = locked_leg_baseline(spec.params, spec.base_motion, outcome.record.t[::stride])
    return outcome, kw


@pytest.mark.parametrize("controller", ["controller: {configuration: paper}\n", "controller: {type: uncontrolled}\n"])
def test_streamed_metrics_equal_compute_metrics_on_the_full_record(tmp_path: Path, controller: str) -> None:
    """A real run, controlled (components near zero) and legs locked (residual far below the components)."""
    outcome, kw = _run(tmp_path, WAVES + controller)
    assert outcome.result.completed and outcome.metrics["window"]["complete"] and outcome.metrics["window"]["count"] == 2
    reference = _reference(outcome.record, **kw)
    assert "residual_rms_m" in reference["translation_error"] and reference["translation_attenuation"] is not None
    _assert_same({k: v for k, v in outcome.metrics.items() if k != "real_time_factor"}, reference)
    # the spill file the replays read is the run as timeseries.csv has it (10 significant digits; forces float32)
    p, q, f = outcome.record.arrays()
    csv = np.loadtxt(outcome.folder / "timeseries.csv", delimiter=",", skiprows=1, usecols=[*range(11, 18), *range(42, 48)])
    np.testing.assert_allclose(np.hstack([p, q]), csv[:, :7], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(f, csv[:, 7:], rtol=1e-7, atol=1e-12)  # float32
    # another window than the run was planned for: one pass over the spill file, the same numbers
    _assert_same(compute_metrics(outcome.record, **(kw | {"settled_at": 12.0})), _reference(outcome.record, **(kw | {"settled_at": 12.0})))


def test_a_run_stopped_early_gets_the_metrics_of_what_it_ran(tmp_path: Path) -> None:
    """Stopped at 17.3 s of 24 s: the window is the last whole period before the stop, as compute_metrics takes it."""
    outcome, kw = _run(tmp_path, WAVES + "controller: {type: uncontrolled}\n", stop_after=1730)
    assert not outcome.result.completed and len(outcome.record) == 1730
    assert outcome.metrics["window"]["count"] == 1 and outcome.metrics["window"]["end_s"] == pytest.approx(17.3)
    _assert_same({k: v for k, v in outcome.metrics.items() if k != "real_time_factor"}, _reference(outcome.record, **kw))


def test_planned_window_equals_metric_window_of_the_times() -> None:
    for n in (0, 1, 299, 300, 301, 1000, 2999, 3000, 5001):
        for t0, settled in ((0.0, 3.0), (0.0, 0.0), (1.5, 40.0), (0.0, 100.0)):
            t = t0 + np.arange(n) * 0.01
            assert planned_window(n, t0, 0.01, 10.0, settled) == metric_window(t, 0.01, 10.0, settled), (n, t0, settled)


def test_envelope_accumulated_in_blocks_equals_the_decimation_of_the_full_record() -> None:
    """Rows kept and per-line envelopes equal plots.decimated_rows / plots.envelope of the whole series, for blocks of any size."""
    rng = np.random.default_rng(7)
    for n, cap in ((1000, 64), (997, 50), (40, 50), (5999, 3000)):
        p = np.cumsum(rng.normal(size=(n, 3)), axis=0)
        q = rng.normal(size=(n, 4))
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        f = rng.normal(size=(n, 6)).astype(np.float32)
        f[n // 3 : n // 3 + 5, 2] = f[n // 3, 2]  # ties: the first of equal values
        acc, k = EnvelopeAccumulator(n, 0.0, 0.01, cap), 0
        for size in rng.integers(1, 300, size=10 * n):
            if k >= n:
                break
            acc.add(k, p[k : k + size], q[k : k + size], f[k : k + size])
            k += len(p[k : k + size])
        pd = acc.result()
        cols = np.hstack([p, plots.to_euler(q), f])
        np.testing.assert_array_equal(pd.rows, plots.decimated_rows(n, lambda a, b, c=cols: c[a:b], cap=cap))
        t = np.arange(n) * 0.01
        for y_full, y_kept in ((p[:, 1], pd.top_p[:, 1]), (f[:, 2], pd.f_cmd[:, 2]), (cols[:, 4], pd.euler[:, 1])):
            t_e, y_e = plots.envelope(t, y_full, cap=cap)
            t_l, y_l = pd.line(y_kept)
            np.testing.assert_array_equal(y_l, y_e)
            np.testing.assert_allclose(t_l, t_e, rtol=0, atol=1e-12)


def _synthetic_run(rng: np.random.Generator, n: int, H: float, sigma_p: float, force_limit: float):
    """A run's rows: top position near ``ref`` with components at 0, sigma_p, 2 sigma_p and noise, a tilting quaternion,
    leg forces whose largest values (and some saturated samples) fall before any window."""
    t = np.arange(n) * H
    ref = np.array([0.0, 0.0, 0.18])
    e = 1e-3 * rng.normal(size=(1, 3)) + 1e-3 * np.sin(sigma_p * t)[:, None] * rng.normal(size=3)
    e += 1e-4 * np.cos(2 * sigma_p * t)[:, None] * rng.normal(size=3) + 1e-5 * rng.normal(size=(n, 3))
    axis = rng.normal(size=3)
    angle = 1e-2 * np.sin(0.7 * sigma_p * t) + 1e-4 * rng.normal(size=n)
    q = np.column_stack([np.cos(angle / 2), np.outer(np.sin(angle / 2), axis / np.linalg.norm(axis))])
    f = rng.normal(0.0, 0.1 * force_limit, size=(n, 6)).astype(np.float32)
    early = rng.integers(0, n // 5, size=3)
    f[early[0], 2] = -1.1 * force_limit  # saturated, before the window: the whole run's peak
    f[early[1], 4] = 0.9 * force_limit
    f[rng.integers(n // 2, n), 1] = force_limit  # saturated inside the window (or near it)
    return t, ref, ref[None, :] - e, q, f


def test_streamed_metrics_equal_the_reference_for_every_key_over_random_chunks_and_windows() -> None:
    """The accumulator fed in random chunks gives compute_metrics' dict on the full record, every key, for windows that
    start after several chunks (whole-run figures such as the leg forces' peak and the saturation count included)."""
    from cosim.metrics.baseline import Baseline
    from cosim.metrics.online import MetricAccumulator, MetricPlan

    rng = np.random.default_rng(20260)
    H, period, force_limit = 0.01, 10.0, 50.0
    sigma_p = 2 * math.pi / period
    for trial in range(12):
        n = int(rng.integers(2500, 4500))
        settled_at = float(rng.uniform(2.0, n * H - 11.0)) if trial % 4 else float(n * H - 3.0)  # every 4th: no whole period
        t, ref, p, q, f = _synthetic_run(rng, n, H, sigma_p, force_limit)
        stride = int(rng.integers(1, 25))
        bt = t[::stride]
        bp = p[::stride] + 1e-2 * rng.normal(size=(len(bt), 3))
        bq = np.roll(q[::stride], 7, axis=0)
        baseline = Baseline(bt, bp, bq)
        plan = MetricPlan(n, 0.0, H, period, settled_at, tuple(float(v) for v in ref), sigma_p, stride, force_limit)  # type: ignore[arg-type]
        acc = MetricAccumulator(plan)
        assert acc.window.start > 0
        k = 0
        chunks = 0
        while k < n:
            L = int(rng.integers(1, 400))
            acc.add(k, p[k : k + L], q[k : k + L], f[k : k + L])
            k, chunks = k + L, chunks + 1
        governor = {"time_governed_s": 1.5, "peak_ride": [0.25, 0.0], "peak_workspace": 0.97}  # whole-run, passed through
        extras = {"end_stop_hits": 3, "max_jacobian_cond": 12.5, "max_closure_residual_m": 1e-9, "governor": governor}
        streamed = acc.result(baseline, extras)
        record = SimpleNamespace(
            t=t, top_p=p, top_q=q, f_cmd=f, final_end_stop_hits=3, max_jacobian_cond=12.5, max_closure_residual=1e-9,
            governor=lambda H, g=governor: g,
        )  # fmt: skip
        kw = {"H": H, "ref_p": ref, "sigma_p": sigma_p, "window_period": period, "settled_at": settled_at}
        reference = compute_metrics(record, **kw, baseline=baseline, force_limit=force_limit)
        assert chunks > 5 and streamed["saturated_samples"] >= 1, trial
        assert reference["leg_force"]["peak_whole_run_N"] > reference["leg_force"]["peak_N"], trial
        _assert_same(streamed, reference, f"trial {trial}")
