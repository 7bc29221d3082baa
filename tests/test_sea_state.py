"""The irregular-sea generator (model/sea_state.py): spectrum, reproducibility, scaling, the shipped CSV, bad arguments."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

from model import kinematics as kin
from model import sea_state
from model.base_motion import TabulatedBaseMotion
from model.parameters import StewartParameters
from model.sea_state import SeaStateError, irregular_sea, jonswap, leg_excursion

REPO = Path(__file__).resolve().parents[1]
ROBUSTNESS = REPO / "cosim" / "scenarios" / "robustness"

# short records keep the tests fast; the shipped one is regenerated in full once
SHORT = {"duration": 60.0, "start": 10.0, "ramp_time": 5.0, "components": 200}


@pytest.fixture(scope="module")
def shipped_record() -> sea_state.SeaRecord:
    """What the command documented in irregular_sea.yaml writes (seed 1, every other option at its default)."""
    return irregular_sea(1)


@pytest.mark.parametrize(("hs", "tp", "gamma"), [(2.5, 8.0, 3.3), (1.0, 5.0, 3.3), (4.0, 12.0, 1.0), (0.5, 6.0, 7.0)])
def test_spectrum_m0_and_peak(hs: float, tp: float, gamma: float) -> None:
    """m0 = integral of S(omega) = Hs^2 / 16; S peaks at omega = 2 pi / Tp (frequency 1 / Tp)."""
    wp = 2 * math.pi / tp
    f = lambda w: float(jonswap(w, hs, tp, gamma))  # noqa: E731
    m0 = quad(f, 0.0, wp, limit=200)[0] + quad(f, wp, np.inf, limit=200)[0]
    assert m0 == pytest.approx(hs**2 / 16, rel=1e-8)
    w = np.linspace(0.5 * wp, 2 * wp, 300001)
    assert w[np.argmax(jonswap(w, hs, tp, gamma))] / (2 * math.pi) == pytest.approx(1 / tp, rel=1e-5)
    if gamma == 3.3:  # DNV-RP-C205's closed-form normalisation A_g = 1 - 0.287 ln(g) is within ~1 % of the exact one
        wp4 = wp**4
        dnv = lambda w: (  # noqa: E731
            (1 - 0.287 * math.log(gamma))
            * 5
            / 16
            * hs**2
            * wp4
            * w**-5
            * math.exp(-1.25 * (w / wp) ** -4)
            * gamma ** math.exp(-((w - wp) ** 2) / (2 * (0.07 if w <= wp else 0.09) ** 2 * wp**2))
        )
        assert float(jonswap(1.3 * wp, hs, tp, gamma)) == pytest.approx(dnv(1.3 * wp), rel=0.02)


def test_record_is_reproducible_for_a_seed_and_differs_for_another() -> None:
    a, b, c = irregular_sea(3, **SHORT), irregular_sea(3, **SHORT), irregular_sea(4, **SHORT)
    np.testing.assert_array_equal(a.poses, b.poses)
    assert a.scale == b.scale
    moving = a.t > 20.0
    assert np.max(np.abs(a.poses[moving] - c.poses[moving])) > 1e-3


def test_quiet_start_smooth_ramp_and_columns() -> None:
    r = irregular_sea(3, **SHORT)
    assert r.poses.shape == (r.t.size, 6) and r.t[0] == 0.0 and r.t[-1] == pytest.approx(60.0)
    assert np.all(r.poses[r.t <= 10.0] == 0.0), "quiet until start"
    assert np.all(r.poses[:, :2] == 0.0), "no surge or sway"
    assert np.all(np.max(np.abs(r.poses[r.t > 15.0, 2:]), axis=0) > 0), "heave, roll, pitch and yaw all move"
    # C2 ramp: no jump in the second difference at the start of the ramp
    d2 = np.diff(r.poses[:, 3], 2) / np.diff(r.t)[0] ** 2
    assert np.max(np.abs(d2[(r.t[1:-1] > 9.0) & (r.t[1:-1] < 10.3)])) < 0.05 * np.max(np.abs(d2))


def test_scaling_gives_45_mm_of_leg_excursion_with_the_library_kinematics() -> None:
    """With the top held at home, max |l_i - l0_i| over the record is 45 mm, by model.kinematics.leg_lengths itself."""
    params = StewartParameters()
    r = irregular_sea(5, **SHORT)
    q_T = np.array([1.0, 0.0, 0.0, 0.0])
    worst = 0.0
    for pose in r.poses:
        q_B = kin.rot_to_quat(kin.euler_to_rot(pose[3:]))
        lengths = kin.leg_lengths(params, params.home_position, q_T, pose[:3], q_B)
        worst = max(worst, float(np.max(np.abs(lengths - params.home_leg_lengths))))
    assert worst == pytest.approx(0.045, rel=1e-6)
    assert r.max_excursion == pytest.approx(worst, rel=1e-9)
    assert leg_excursion(params, r.poses) == pytest.approx(0.045, rel=1e-9)
    other = irregular_sea(5, **SHORT, max_excursion=0.02)
    assert other.max_excursion == pytest.approx(0.02, rel=1e-9)


def test_shipped_csv_equals_the_documented_command(shipped_record: sea_state.SeaRecord, tmp_path: Path) -> None:
    """irregular_sea.csv is what the command in irregular_sea.yaml's comments writes (numbers, rtol 1e-9)."""
    text = (ROBUSTNESS / "irregular_sea.yaml").read_text()
    match = re.search(r"python -m model\.sea_state (.+)$", text, flags=re.MULTILINE)
    assert match, "irregular_sea.yaml must give the command that regenerates the CSV"
    argv = match.group(1).split()
    assert argv[argv.index("--out") + 1] == "cosim/scenarios/robustness/irregular_sea.csv"
    argv[argv.index("--out") + 1] = str(tmp_path / "regenerated.csv")
    assert sea_state.main(argv) == 0
    shipped = np.loadtxt(ROBUSTNESS / "irregular_sea.csv", delimiter=",", skiprows=1)
    regenerated = np.loadtxt(tmp_path / "regenerated.csv", delimiter=",", skiprows=1)
    assert shipped.shape == regenerated.shape == (3401, 7)
    np.testing.assert_allclose(shipped, regenerated, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(shipped[:, 1:], shipped_record.poses, rtol=1e-9, atol=1e-12)
    assert shipped[-1, 0] == pytest.approx(170.0)
    TabulatedBaseMotion.from_csv(ROBUSTNESS / "irregular_sea.csv")  # the scenario schema's reader takes it


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"hs": 0.0}, "hs = 0.0: must be a positive"),
        ({"hs": -1.0}, "hs = -1.0"),
        ({"tp": 0.0}, "tp = 0.0"),
        ({"tp": float("nan")}, "tp = nan"),
        ({"gamma": 0.5}, "gamma = 0.5"),
        ({"dt": -0.05}, "dt = -0.05"),
        ({"duration": 0.0}, "duration = 0.0"),
        ({"duration": 60.01}, "whole number of dt"),
        ({"max_excursion": 0.0}, "max_excursion = 0.0"),
        ({"max_excursion": 5.0}, "no scaling of the record reaches it"),
        ({"start": -1.0}, "start = -1.0"),
        ({"ramp_time": -1.0}, "ramp_time = -1.0"),
        ({"start": 50.0, "duration": 50.0}, "must end before duration"),
        ({"components": 3}, "components = 3"),
        ({"translation_scale": 0.0}, "translation_scale = 0.0"),
        ({"seed": -2}, "seed = -2"),
    ],
)
def test_bad_arguments_raise(kwargs: dict, match: str) -> None:
    args = {**SHORT, **kwargs}
    seed = args.pop("seed", 1)
    with pytest.raises(SeaStateError, match=re.escape(match)):
        irregular_sea(seed, **args)


def test_bad_spectrum_arguments_raise() -> None:
    with pytest.raises(SeaStateError, match=re.escape("hs = -2.0")):
        jonswap(1.0, -2.0, 8.0)
    with pytest.raises(SeaStateError, match=re.escape("tp = 0.0")):
        jonswap(1.0, 2.0, 0.0)


def test_command_line_reports_bad_arguments(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "x.csv"
    assert sea_state.main(["--hs", "-1", "--out", str(out)]) == 2
    assert "hs = -1.0: must be a positive" in capsys.readouterr().err
    assert not out.exists()
