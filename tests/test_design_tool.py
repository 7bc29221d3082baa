"""stewart-design end to end on the paper platform (reduced loop-check grid): the committed gains reproduced, DIR's
files, main.yaml's fields against the platform file, the refusals (foreign files in DIR, infeasible platform, a design
that fails its verification) with exit 2 and nothing written."""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml
from test_design_platform import PAPER, _with

from fmu.design import platform_design
from fmu.design.export import MANIFEST, OUTPUTS
from fmu.design.gains import load_gains_file
from fmu.design.platform import load_platform
from fmu.design.platform_cli import main
from fmu.design.platform_design import DesignError, design_platform
from fmu.design.scenarios import main_timeline


@pytest.fixture(scope="module")
def paper_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("design") / "paper"
    assert main([str(PAPER), "--out", str(out), "--grid", "2", "--quiet"]) == 0
    return out


def test_the_paper_platform_gives_the_committed_gains(paper_dir: Path) -> None:
    """To the LMI solver's tolerance for K (re-solved in scaled units: ~1e-3 of max |K|, mu to 1e-4); the rotation's
    pole placement does not involve the solver and agrees to rounding."""
    ours, committed = json.loads((paper_dir / "gains.json").read_text()), load_gains_file()
    K, Kc = np.asarray(ours["K"]), np.asarray(committed["K"])
    np.testing.assert_allclose(K, Kc, rtol=1e-4, atol=2e-3 * np.abs(Kc).max())
    assert ours["mu"] == pytest.approx(committed["mu"], rel=1e-3)
    assert ours["masses"] == pytest.approx(committed["masses"], rel=1e-12)
    assert ours["region"] == committed["region"] and ours["region_source"] == "file"
    mine, shipped = ours["configurations"]["mechanism"], committed["configurations"]["mechanism"]
    for key in ("k1", "k2", "K_res", "ratios"):
        np.testing.assert_allclose(mine[key], shipped[key], rtol=1e-8, err_msg=key)
    assert ours["feed_forward_estimates"] == {"cylinder_mass": 0.2, "piston_mass": 0.1, "damping": 2.0, "on": False}


def test_dir_holds_every_output_and_the_fmu_starts_from_this_design(paper_dir: Path) -> None:
    manifest = json.loads((paper_dir / MANIFEST).read_text())
    assert set(OUTPUTS) <= set(manifest["files"])
    for name in manifest["files"]:
        assert (paper_dir / name).stat().st_size > 0, name
    gains = json.loads((paper_dir / "gains.json").read_text())
    with zipfile.ZipFile(paper_dir / "StewartController.fmu") as zf:
        root = ET.fromstring(zf.read("modelDescription.xml"))
    starts = {
        v.get("name"): float(v[0].get("start", "nan"))
        for v in root.iter("ScalarVariable")
        if v.get("causality") == "parameter" and v[0].tag == "Real"
    }
    assert starts["K[1,1]"] == pytest.approx(gains["K"][0][0], rel=1e-12)
    assert starts["k1[3]"] == pytest.approx(gains["configurations"]["mechanism"]["k1"][2], rel=1e-12)
    assert starts["ff.cylinder_mass"] == 0.0  # the feed-forward estimates are written in gains.json but off
    report = (paper_dir / "report.md").read_text()
    assert "six-axis sampled loop" in report.lower() and (paper_dir / "plots" / "margins.png").is_file()


def test_main_yaml_is_the_platform_file_as_a_scenario(paper_dir: Path) -> None:
    """Fields of main.yaml against paper.yaml, through the project's own scenario loader."""
    from cosim.scenario.loading import load_scenario
    from cosim.scenario.resolve import resolve

    platform = load_platform(PAPER)
    scenario = load_scenario(paper_dir / "main.yaml")
    spec = resolve(scenario, paper_dir / "main.yaml")
    assert scenario.plant.type == "multibody" and scenario.controller.type == "fmu"
    assert spec.fmu_path is not None and spec.fmu_path.resolve() == (paper_dir / "StewartController.fmu").resolve()
    p = spec.params
    assert p.top == platform.mechanism.top and p.legs == platform.mechanism.legs and p.base == platform.mechanism.base
    assert p.sigma_p == platform.sea.sigma_p and scenario.master.communication_step == platform.mechanism.controller.sample_period
    assert (p.payload.mass, p.payload.ramp_time) == (platform.design.payload_max, platform.design.payload_ramp_time)
    bm = scenario.base_motion
    assert bm.sigma_p == platform.sea.sigma_p
    assert bm.translation_amplitude_mm == pytest.approx([1000 * a for a in platform.sea.translation_amplitude_m])
    assert bm.rotation_amplitude_rad == platform.sea.rotation_amplitude_rad
    tl = main_timeline(platform, p)
    assert scenario.duration == pytest.approx(bm.start + bm.ramp_time + scenario.metrics.settling_time + 2 * spec.window_period)
    assert tl["period"] == pytest.approx(spec.window_period)
    assert scenario.duration == 170.0  # the paper platform's main job: 40 s + 5 s + 25 s + 2 x 50 s


def test_robustness_yaml_is_a_sweep_over_the_uncertainty_set(paper_dir: Path) -> None:
    from cosim.campaign.spec import load_sweep

    sweep = load_sweep(paper_dir / "robustness.yaml", duration=1.0)
    names = [c.columns["case"] for c in sweep.cases]
    assert names == ["main", "damping_low", "damping_high", "leg_mass_low", "leg_mass_high", "payload_0", "delay", "actuator_lag"]
    data = yaml.safe_load((paper_dir / "robustness.yaml").read_text())
    high = next(c for c in data["axes"][0]["cases"] if c["name"] == "leg_mass_high")
    assert [s["value"] for s in high["set"]] == pytest.approx([1.5 * 0.2, 1.5 * 0.1])
    delay = next(c for c in sweep.cases if c.columns["case"] == "delay")
    assert delay.spec.scenario.realism.measurement_delay_steps == 1
    assert all(c.spec.fmu_path == sweep.cases[0].spec.fmu_path for c in sweep.cases)


def test_a_rerun_into_its_own_output_is_allowed_and_gives_the_same_files(paper_dir: Path) -> None:
    before = {n: (paper_dir / n).read_bytes() for n in ("gains.json", "loop_check.csv", "main.yaml", "report.md")}
    assert main([str(PAPER), "--out", str(paper_dir), "--grid", "2", "--quiet"]) == 0
    assert {n: (paper_dir / n).read_bytes() for n in before} == before


def test_a_dir_holding_other_files_is_refused_and_left_alone(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "busy"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert main([str(PAPER), "--out", str(out), "--grid", "2", "--quiet"]) == 2
    assert "notes.txt" in capsys.readouterr().err and sorted(p.name for p in out.iterdir()) == ["notes.txt"]


def test_an_infeasible_platform_exits_2_naming_the_force_limit(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "weak.yaml"
    path.write_text(yaml.safe_dump(_with({"platform": {"legs": {"force_limit": 5000.0}}})))
    out = tmp_path / "out"
    assert main([str(path), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "platform.legs.force_limit = 5000 N" in err and " N (leg " in err
    assert not out.exists()


def test_an_invalid_platform_file_exits_2_with_the_field(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(_with({"platform": {"legs": {"stroke": "long"}}})))
    assert main([str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    assert "platform.legs.stroke = 'long'" in capsys.readouterr().err


def test_a_design_outside_the_bound_names_the_worst_case_and_its_margin(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """Four samples of delay against the paper's D-region: the six-axis loop goes unstable, no FMU."""
    text = PAPER.read_text().replace("delay_steps: 1", "delay_steps: 4")
    path = tmp_path / "slow.yaml"
    path.write_text(text)
    monkeypatch.setattr(platform_design, "ROTATION_SLOWDOWNS", (1.0,))
    with pytest.raises(DesignError) as err:
        design_platform(load_platform(path), grid_points=2, progress=lambda _: None)
    msg = str(err.value)
    assert "verification: no rotation design keeps the six-axis loop within the bound" in msg
    margin = float(msg.rsplit("margin ", 1)[1])
    assert margin < 0 and "delay" in msg.rsplit("worst case of the last:", 1)[1]
    assert math.isfinite(margin)
