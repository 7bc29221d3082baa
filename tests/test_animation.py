"""The HTML animation: sized from the parameters, self-contained, and right when a real browser plays it.

The browser tests open the file in headless Chromium (Debian's /usr/bin/chromium and
/usr/bin/chromedriver, software WebGL), seek meshcat's animator (``viewer.animator``) to
two instants of a synthetic run (base on the paper's waves, top held at home) and check
the scene graph against the Python-side kinematics, the pixels, and the network log.
Without Chromium they are skipped locally and fail on CI (env ``CI`` set).
"""

from __future__ import annotations

import io
import json
import os
import re
from pathlib import Path

import numpy as np
import pytest

from cosim.report.animation import AnimationInputError, frame_samples, warn_if_legs_show_a_gap, write_animation
from model.base_motion import PaperWaves
from model.kinematics import leg_lengths, quat_to_rot
from model.parameters import StewartParameters
from model.visuals import leg_visual

CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path("/usr/bin/chromedriver")
FPS = 30
DURATION = 6.0
T1, T2 = 1.3, 3.7  # on clip frames 39 and 111, near the base's extreme pitches +-0.25 rad (eq. 25, w_p = pi/2, 3 pi/2)
VIEW = (800, 600)


def _synthetic_run(params: StewartParameters, duration: float = DURATION, dt: float = 0.01) -> dict[str, np.ndarray]:
    t = np.arange(0.0, duration + 0.5 * dt, dt)
    waves = PaperWaves(sigma_p=params.sigma_p)
    states = [waves(ti) for ti in t]
    return {
        "t": t,
        "base_p": np.array([s.p for s in states]),
        "base_q": np.array([s.q for s in states]),
        "top_p": np.tile(params.home_position, (t.size, 1)),
        "top_q": np.tile([1.0, 0.0, 0.0, 0.0], (t.size, 1)),
    }


@pytest.fixture(scope="module")
def params() -> StewartParameters:
    return StewartParameters()


@pytest.fixture(scope="module")
def run(params: StewartParameters) -> dict[str, np.ndarray]:
    return _synthetic_run(params)


@pytest.fixture(scope="module")
def animation_file(params: StewartParameters, run: dict[str, np.ndarray], tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_animation(params, path=tmp_path_factory.mktemp("anim") / "animation.html", fps=FPS, **run)


# ---- without a browser ------------------------------------------------------------------


def test_leg_visuals_overlap_over_the_whole_stroke_and_fit_the_shortest_leg(params: StewartParameters) -> None:
    visual = leg_visual(params)
    l0 = params.home_leg_lengths
    stroke = params.legs.stroke
    assert np.all(visual.overlap(l0 + stroke) > 0.0)
    assert visual.cylinder_length < np.min(l0 - stroke) and visual.piston_length < np.min(l0 - stroke)


def test_leg_visuals_warn_when_the_stroke_is_too_long_for_them(params: StewartParameters) -> None:
    long_stroke = params.with_updates({"legs": {"stroke": 0.09}})
    visual = leg_visual(long_stroke)
    assert visual.gap_above < np.max(long_stroke.home_leg_lengths + 0.09)
    with pytest.warns(UserWarning, match=r"legs\.stroke = 0\.09"):
        warn_if_legs_show_a_gap(long_stroke, visual)


def test_the_runs_legs_stay_within_the_visual_overlap(params: StewartParameters, run: dict[str, np.ndarray]) -> None:
    # The waves with the top held need legs from about 149 to 251 mm (DESIGN.md): the visuals must cover them.
    lengths = np.array(
        [
            leg_lengths(params, pt, qt, pb, qb)
            for pt, qt, pb, qb in zip(run["top_p"], run["top_q"], run["base_p"], run["base_q"], strict=True)
        ]
    )
    visual = leg_visual(params)
    assert np.all(visual.overlap(lengths) > 0.0)
    assert np.all(lengths > visual.cylinder_length) and np.all(lengths > visual.piston_length)


def test_frames_subsample_to_the_clip_rate() -> None:
    t = np.arange(0.0, 1.0 + 1e-9, 0.01) + 5.0  # 100 Hz samples starting at t0 = 5 s
    frames, idx = frame_samples(t, 30)
    assert frames[0] == 0 and frames[-1] == 30
    assert np.array_equal(frames, np.arange(31))  # every frame once, none skipped at 100 Hz > 30 fps
    # each frame takes the sample nearest its instant: within half a sample period (0.005 s) of k / 30
    assert np.all(np.abs((t[idx] - t[0]) - frames / 30) <= 0.005 + 1e-9)
    assert idx[3] == 10 and idx[30] == 100  # frames 3 and 30 fall exactly on samples 10 (t0 + 0.1 s) and 100
    sparse_frames, sparse_idx = frame_samples(np.array([0.0, 0.5, 2.0]), 30)  # sparser than fps: every sample kept
    assert sparse_frames.tolist() == [0, 15, 60] and sparse_idx.tolist() == [0, 1, 2]


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("t", np.array([0.0, 0.2, 0.1]), r"t must be non-decreasing, but t\[2\] = 0.1 < t\[1\] = 0.2"),
        ("base_p", np.zeros((3, 2)), r"base_p must have shape \(3, 3\)"),
        ("top_p", np.array([[0, 0, 0.18], [0, np.nan, 0.18], [0, 0, 0.18]]), r"top_p holds NaN"),
        (
            "top_q",
            np.array([[1.0, 0, 0, 0], [1.0, 0, 0, 0], [0.9, 0, 0, 0]]),
            r"top_q\[2\] = \[0.9, 0.0, 0.0, 0.0\] is not a unit quaternion",
        ),
        ("fps", 0, r"fps must be a positive finite number, got 0"),
    ],
)
def test_bad_input_names_the_argument(params: StewartParameters, tmp_path: Path, field: str, value: object, message: str) -> None:
    args = {k: v[:3] for k, v in _synthetic_run(params, duration=0.02).items()}
    args["fps"] = FPS
    args[field] = value
    with pytest.raises(AnimationInputError, match=message):
        write_animation(params, path=tmp_path / "bad.html", **args)
    assert not (tmp_path / "bad.html").exists()


def test_file_is_self_contained_and_the_meshcat_server_is_stopped(animation_file: Path) -> None:
    html = animation_file.read_text()
    assert not re.search(r"<script[^>]*\bsrc\s*=", html), "the page loads an external script"
    assert not re.findall(r"https?://(?!www\.w3\.org/)[^\s\"')]+", html), "the page names a remote URL"
    assert html.count('fetch("data:application/octet-binary;base64,') > 14
    children = _child_commands(os.getpid())
    assert not [c for c in children if "meshcat" in c], f"meshcat server still running: {children}"


def _child_commands(pid: int) -> list[str]:
    out = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append((entry / "cmdline").read_bytes().replace(b"\0", b" ").decode())
        except (OSError, IndexError, ValueError):
            continue
    return out


# ---- in headless Chromium ---------------------------------------------------------------


@pytest.fixture(scope="module")
def browser(tmp_path_factory: pytest.TempPathFactory):
    missing = [str(p) for p in (CHROMIUM, CHROMEDRIVER) if not p.exists()]
    if missing:
        reason = f"headless-browser test needs {' and '.join(missing)} (Debian packages chromium, chromium-driver)"
        if os.environ.get("CI"):
            pytest.fail(f"{reason}; on CI they must be installed")
        pytest.skip(reason)
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        if os.environ.get("CI"):
            raise
        pytest.skip("headless-browser test needs selenium (pip install -e .[test])")

    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    profile = tmp_path_factory.mktemp("chromium-profile")
    for flag in (
        "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync", f"--user-data-dir={profile}",
        "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--mute-audio",
    ):  # fmt: skip
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"performance": "ALL"})
    driver = webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=options)
    try:
        driver.execute_cdp_cmd(
            "Emulation.setDeviceMetricsOverride", {"width": VIEW[0], "height": VIEW[1], "deviceScaleFactor": 1, "mobile": False}
        )
        yield driver
    finally:
        driver.quit()


@pytest.fixture(scope="module")
def page(browser, animation_file: Path):
    """The animation loaded and paused, plus the URLs of every request the page made."""
    browser.get("about:blank")
    browser.get_log("performance")  # drain: the start page's own requests are not the animation's
    browser.get(animation_file.resolve().as_uri())
    clips = browser.execute_async_script(
        """const done = arguments[arguments.length - 1], t0 = Date.now();
        (function poll() {
            const n = (typeof viewer !== "undefined" && viewer.animator) ? viewer.animator.actions.length : 0;
            if (n >= 14 || Date.now() - t0 > 20000) { done(n); } else { setTimeout(poll, 50); }
        })();"""
    )
    assert clips == 14, f"the page loaded {clips} animation clips, expected 14 (2 plates + 6 x 2 leg bodies)"
    browser.execute_script("viewer.animator.pause();")
    urls = []
    for entry in browser.get_log("performance"):
        message = json.loads(entry["message"])["message"]
        if message["method"] == "Network.requestWillBeSent":
            urls.append(message["params"]["request"]["url"])
    return browser, urls


def _seek(driver, t: float) -> None:
    driver.execute_async_script(
        """const done = arguments[arguments.length - 1];
        viewer.animator.seek(arguments[0]);
        requestAnimationFrame(() => requestAnimationFrame(() => done()));""",
        t,
    )


def _show(driver, name: str, visible: bool) -> None:
    driver.execute_script(
        "viewer.scene_tree.find(['meshcat', 'stewart'].concat(arguments[0])).set_property('visible', arguments[1]); viewer.set_dirty();",
        [p for p in name.split("/") if p],
        visible,
    )


def _screenshot(driver, t: float) -> np.ndarray:
    from PIL import Image

    _seek(driver, t)
    image = np.asarray(Image.open(io.BytesIO(driver.get_screenshot_as_png())).convert("RGB"), dtype=np.int16)
    assert image.shape[:2] == (VIEW[1], VIEW[0])
    return image


def _changed(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a - b).sum(axis=2) > 30


def test_page_makes_no_network_request(page) -> None:
    _, urls = page
    assert urls, "no request logged at all: the performance log is not working"
    remote = [u for u in urls if not u.startswith(("file://", "data:"))]
    assert not remote, f"the page requested {remote[:5]}"


def test_scene_graph_puts_leg_ends_on_the_anchors(page, params: StewartParameters, run: dict[str, np.ndarray]) -> None:
    driver, _ = page
    visual = leg_visual(params)
    for t in (T1, T2):
        _seek(driver, t)
        got = driver.execute_script(
            """const root = viewer.scene_tree.find(['meshcat', 'stewart']).object, lc = arguments[0], lp = arguments[1];
            root.updateMatrixWorld(true);
            // three.js is bundled, not global: take Vector3 from an existing vector.
            const end = (path, y) => {
                const p = viewer.scene_tree.find(path).object.localToWorld(new root.position.constructor(0, y, 0));
                return root.worldToLocal(p).toArray();
            };
            const out = {base: [], top: []};
            for (let i = 1; i <= 6; i++) {
                out.base.push(end(['meshcat', 'stewart', 'legs', 'leg' + i, 'cylinder'], -lc / 2));
                out.top.push(end(['meshcat', 'stewart', 'legs', 'leg' + i, 'piston'], lp / 2));
            }
            return out;""",
            visual.cylinder_length,
            visual.piston_length,
        )
        k = round(t / 0.01)  # the run's sample at t (T1, T2 fall on clip frames)
        base_anchors = params.base_anchors @ quat_to_rot(run["base_q"][k]).T + run["base_p"][k]
        top_anchors = params.top_anchors @ quat_to_rot(run["top_q"][k]).T + run["top_p"][k]
        # On a frame the only error is three.js's float32 (between frames, interpolating position and rotation
        # separately moves the ends off the anchors by ~0.1 mm at 30 fps).
        np.testing.assert_allclose(np.array(got["base"]), base_anchors, atol=1e-5)
        np.testing.assert_allclose(np.array(got["top"]), top_anchors, atol=1e-5)


def test_mechanism_fills_a_sensible_centred_part_of_the_view(page) -> None:
    driver, _ = page
    with_mechanism = _screenshot(driver, T1)
    _show(driver, "", False)
    background = _screenshot(driver, T1)
    _show(driver, "", True)
    mask = _changed(with_mechanism, background)
    fraction = mask.mean()
    assert 0.05 < fraction < 0.8, f"mechanism covers {fraction:.1%} of the view"
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    h, w = mask.shape
    centre = np.array([(rows[0] + rows[-1]) / 2 / h, (cols[0] + cols[-1]) / 2 / w])
    assert np.all(np.abs(centre - 0.5) < 0.15), f"mechanism bounding-box centre at {centre} of the view (rows, cols)"
    assert rows[0] > 0 and cols[0] > 0 and rows[-1] < h - 1 and cols[-1] < w - 1, "mechanism clipped by the view's edge"


@pytest.mark.parametrize(("part", "moves"), [("base", True), ("legs", True), ("top", False)])
def test_base_and_legs_move_and_the_held_top_does_not(page, part: str, moves: bool) -> None:
    driver, _ = page
    others = [p for p in ("base", "legs", "top") if p != part]
    for p in others:
        _show(driver, p, False)
    try:
        a, b = _screenshot(driver, T1), _screenshot(driver, T2)
    finally:
        for p in others:
            _show(driver, p, True)
    changed = _changed(a, b).mean()
    if moves:
        assert changed > 0.01, f"{part}: only {changed:.2%} of the pixels changed between t = {T1} s and {T2} s"
    else:
        assert changed < 1e-3, f"{part} is held but {changed:.2%} of its pixels changed between t = {T1} s and {T2} s"
