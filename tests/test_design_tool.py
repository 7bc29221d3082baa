"""stewart-design end to end on the paper platform (reduced loop-check grid): the committed gains reproduced, DIR's
files, main.yaml's fields against the platform file, the refusals (foreign files in DIR, infeasible platform, a design
that fails its verification) with exit 2 and nothing written."""

from __future__ import annotations

import json
import math
import shutil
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
from fmu.feedforward import leg_inertia_estimates

ROOT = Path(__file__).resolve().parents[1]
_TOOL_CACHES = {".git", ".mypy_cache", ".pytest_cache", ".ruff_cache", "__pycache__"}


def _source_tree() -> dict[str, int]:
    """Every file of the checkout with its modification time (the tools' own caches left out)."""
    return {
        str(p.relative_to(ROOT)): p.stat().st_mtime_ns
        for p in ROOT.rglob("*")
        if p.is_file() and not _TOOL_CACHES.intersection(p.relative_to(ROOT).parts)
    }


@pytest.fixture(scope="module")
def paper_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("design") / "paper"
    before = _source_tree()
    assert main([str(PAPER), "--out", str(out), "--grid", "2", "--quiet"]) == 0
    assert _source_tree() == before, "stewart-design wrote into the source tree"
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
    for key in ("k1", "k2", "K_res", "ratios", "schedule_ratios"):
        np.testing.assert_allclose(mine[key], shipped[key], rtol=1e-8, err_msg=key)
    np.testing.assert_allclose(mine["schedule_K"], shipped["schedule_K"], rtol=1e-8, atol=1e-8, err_msg="schedule_K")
    assert ours["feed_forward_estimates"] == {"cylinder_mass": 0.2, "piston_mass": 0.1, "damping": 2.0, "leg_inertia": True, "on": True}


def test_dir_holds_every_output_and_the_fmu_starts_from_this_design(paper_dir: Path) -> None:
    manifest = json.loads((paper_dir / MANIFEST).read_text())
    assert set(OUTPUTS) <= set(manifest["entries"])
    for name in manifest["entries"]:
        assert (paper_dir / name).is_dir() or (paper_dir / name).stat().st_size > 0, name
    gains = json.loads((paper_dir / "gains.json").read_text())
    with zipfile.ZipFile(paper_dir / "StewartController.fmu") as zf:
        root = ET.fromstring(zf.read("modelDescription.xml"))
    starts = {
        v.get("name"): float(v[0].get("start", "nan"))
        for v in root.iter("ScalarVariable")
        if v.get("causality") == "parameter" and v[0].tag in ("Real", "Integer")
    }
    flags = {v.get("name"): v[0].get("start") for v in root.iter("ScalarVariable") if v[0].tag == "Boolean"}
    assert starts["K[1,1]"] == pytest.approx(gains["K"][0][0], rel=1e-12)
    assert starts["k1[3]"] == pytest.approx(gains["configurations"]["mechanism"]["k1"][2], rel=1e-12)
    # the legs' feed-forwards on, with the nominal legs' estimates (the platform file's, not the parameter defaults')
    legs = load_platform(PAPER).mechanism.legs
    params = load_platform(PAPER).parameters()
    assert (starts["ff.damping"], starts["ff.cylinder_mass"], starts["ff.piston_mass"]) == (
        legs.damping,
        legs.cylinder_mass,
        legs.piston_mass,
    )
    assert starts["base_twist_source"] == 2 and flags["ff.leg_inertia"] == "true"
    inertias = leg_inertia_estimates(params, legs.cylinder_mass, legs.piston_mass)
    assert (starts["ff.cylinder_inertia"], starts["ff.piston_inertia"]) == pytest.approx(inertias, rel=1e-12)
    assert min(inertias) > 0
    # the estimator's range from sea.frequency_range (paper.yaml: the shipped 0.7 ... 1.4 sigma_p)
    lo, hi = load_platform(PAPER).sea.band
    assert flags["freq.track"] == "true"
    assert starts["freq.min_ratio"] == pytest.approx(lo / params.sigma_p, rel=1e-12) == 0.7
    assert starts["freq.max_ratio"] == pytest.approx(hi / params.sigma_p, rel=1e-12) == 1.4
    # the range's ends and half-way between the rotation schedule's nodes 0.7, 0.8, ..., 1.4
    frozen = [0.7, 0.75, 0.85, 0.95, 1.05, 1.15, 1.25, 1.35, 1.4]
    assert [p["ratio"] for p in gains["report"]["frozen_frequencies"]] == pytest.approx(frozen)
    assert starts["rot.schedule_nodes"] == 8
    assert all(p["worst_radius"] < 1.0 for p in gains["report"]["frozen_frequencies"])
    report = (paper_dir / "report.md").read_text()
    assert "six-axis sampled loop" in report.lower() and (paper_dir / "plots" / "margins.png").is_file()


def test_the_report_gives_the_loop_at_the_governors_poses_and_what_the_other_priority_holds(paper_dir: Path) -> None:
    """Beyond the design sea (fmu/design/governed_verification.py): on the paper platform the translation-first governor
    keeps every corner within the bound but the delay's at 1.5x and 2x, where it names the supported mass each keeps stable
    (less at 2x, where the legs shear more); the attitude riding first holds every corner, and the report says so."""
    governed = json.loads((paper_dir / "gains.json").read_text())["report"]["governed_poses"]
    assert governed["priority"] == "translation" and not governed["passed"]
    failing = {(r["factor"], r["timing"]): r for r in governed["rows"] if r["worst_radius"] > governed["bound"]}
    assert set(failing) == {(1.5, "delay"), (2.0, "delay")}
    lo, hi = (float(m) for m in json.loads((paper_dir / "gains.json").read_text())["report"]["mass_range_verified_kg"])
    light, heavy = failing[(2.0, "delay")]["stable_up_to_kg"], failing[(1.5, "delay")]["stable_up_to_kg"]
    assert lo < light < heavy < hi
    other = governed["other_priority"]
    assert other["priority"] == "rotation" and other["passed"] and other["other_priority"] is None
    assert {(r["factor"], r["timing"]) for r in other["rows"]} == {(f, t) for f in (1.2, 1.5, 2.0) for t in ("fmu", "delay", "lag")}
    report = (paper_dir / "report.md").read_text()
    assert "## Beyond the design sea" in report and "platform.controller.workspace_priority: rotation" in report
    assert f"stable up to {heavy:.3g} kg supported" in report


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
    tl = main_timeline(platform, platform.parameters())
    assert scenario.duration == pytest.approx(bm.start + bm.ramp_time + scenario.metrics.settling_time + 2 * spec.window_period)
    assert tl["period"] == pytest.approx(spec.window_period)
    assert scenario.duration == 170.0  # the paper platform's main job: 40 s + 5 s + 25 s + 2 x 50 s
    assert "controller" not in scenario.plant.parameters  # the FMU carries the design, T included


def test_a_named_fmus_own_sample_period_sets_the_communication_step(paper_dir: Path, tmp_path: Path) -> None:
    """T = 3 ms on stewart-design's FMU with H = 3 ms: the scenario's (default, 10 ms) T is not the FMU's and is not checked."""
    from cosim.scenario.loading import load_scenario
    from cosim.scenario.resolve import resolve

    data = yaml.safe_load((paper_dir / "main.yaml").read_text())
    data["controller"] = {"type": "fmu", "fmu": str(paper_dir / "StewartController.fmu"), "parameters": {"T": 0.003}}
    data["master"] = {"communication_step": 0.003}
    data["duration"] = 0.3
    path = tmp_path / "fast.yaml"
    path.write_text(yaml.safe_dump(data))
    spec = resolve(load_scenario(path), path)
    assert spec.steps == 100 and spec.params.controller.sample_period == 0.01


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


def test_a_previous_outputs_files_not_written_again_are_removed(paper_dir: Path, tmp_path: Path) -> None:
    """Only what the old manifest lists: a file an older version of the tool wrote goes, the manifest lists the new set."""
    out = tmp_path / "again"
    shutil.copytree(paper_dir, out)
    (out / "plots" / "old.png").write_bytes(b"old")
    manifest = json.loads((out / MANIFEST).read_text())
    (out / MANIFEST).write_text(json.dumps({**manifest, "entries": [*manifest["entries"], "plots/old.png"]}))
    assert main([str(PAPER), "--out", str(out), "--grid", "2", "--quiet"]) == 0
    assert not (out / "plots" / "old.png").exists()
    assert json.loads((out / MANIFEST).read_text())["entries"] == manifest["entries"]


def test_an_output_of_the_earlier_manifest_format_is_still_ours(paper_dir: Path, tmp_path: Path) -> None:
    """A DIR that an earlier version wrote (``.stewart-design.json`` listing its files) is replaced, not refused."""
    out = tmp_path / "older"
    shutil.copytree(paper_dir, out)
    files = [e for e in json.loads((out / MANIFEST).read_text())["entries"] if (out / e).is_file()]
    (out / MANIFEST).unlink()
    (out / ".stewart-design.json").write_text(json.dumps({"tool": "stewart-design", "files": files}))
    assert main([str(PAPER), "--out", str(out), "--grid", "2", "--quiet"]) == 0
    assert (out / MANIFEST).is_file() and not (out / ".stewart-design.json").exists()


def _tree(folder: Path) -> dict[str, bytes | None]:
    return {p.relative_to(folder).as_posix(): None if p.is_dir() else p.read_bytes() for p in sorted(folder.rglob("*"))}


def test_a_rerun_swaps_the_new_outputs_in_whole(paper_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """While the new outputs are written DIR is still the previous output, byte for byte (they go into a staging folder
    beside it); then DIR is the new output, the previous one's files gone, nothing left beside it."""
    from fmu.design import report

    out = tmp_path / "swapped"
    shutil.copytree(paper_dir, out)
    (out / "report.md").write_text("the previous report")
    before = _tree(out)
    seen: list[dict[str, bytes | None]] = []
    original = report.write_report

    def watching(*args: object) -> list[str]:
        seen.append(_tree(out))
        return original(*args)  # type: ignore[arg-type]

    monkeypatch.setattr(report, "write_report", watching)
    assert main([str(PAPER), "--out", str(out), "--grid", "2", "--quiet"]) == 0
    assert seen == [before], "DIR changed while the new outputs were written"
    assert (out / "report.md").read_text() == (paper_dir / "report.md").read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["swapped"]


def test_a_dir_holding_a_users_file_beside_a_previous_output_is_refused_and_left_alone(
    paper_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "mixed"
    shutil.copytree(paper_dir, out)
    (out / "plots" / "my_notes.txt").write_text("mine")
    before = _tree(out)
    assert main([str(PAPER), "--out", str(out), "--grid", "2", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert str(out / "plots" / "my_notes.txt") in err and "Traceback" not in err
    assert _tree(out) == before and sorted(p.name for p in tmp_path.iterdir()) == ["mixed"]
    assert main([str(PAPER), "--out", str(out), "--grid", "2", "--quiet", "--force"]) == 0
    assert (out / "plots" / "my_notes.txt").read_text() == "mine", "--force keeps the user's file"
    assert "plots/my_notes.txt" not in json.loads((out / MANIFEST).read_text())["entries"], "and it is still not ours"


@pytest.mark.parametrize("where", ["its folder", "above it"])
def test_a_dir_holding_the_platform_file_is_refused(tmp_path: Path, where: str, capsys: pytest.CaptureFixture[str]) -> None:
    project = tmp_path / "project"
    project.mkdir()
    platform = project / "platform.yaml"
    shutil.copyfile(PAPER, platform)
    out = project if where == "its folder" else tmp_path
    assert main([str(platform), "--out", str(out), "--grid", "2", "--quiet"]) == 2
    assert f"holds the run's input {platform}" in capsys.readouterr().err
    assert sorted(p.name for p in project.iterdir()) == ["platform.yaml"] and platform.read_bytes() == PAPER.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["project"]


def test_a_write_that_fails_leaves_the_previous_output_and_no_staging(
    paper_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "kept"
    shutil.copytree(paper_dir, out)
    (out / "report.md").write_text("the previous report")

    def broken(*_: object) -> list[str]:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("fmu.design.report.write_report", broken)
    assert main([str(PAPER), "--out", str(out), "--grid", "2", "--quiet"]) == 2
    assert f"--out {out}: writing the outputs failed: [Errno 28] No space left on device" in capsys.readouterr().err
    assert (out / "report.md").read_text() == "the previous report"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept"]


def test_a_dir_holding_other_files_is_refused_and_left_alone(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "busy"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert main([str(PAPER), "--out", str(out), "--grid", "2", "--quiet"]) == 2
    assert "notes.txt" in capsys.readouterr().err and sorted(p.name for p in out.iterdir()) == ["notes.txt"]


def test_out_follows_the_run_folders_rules_a_link_and_the_lock(paper_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The run folders' rules (cosim.execution.ownership, .folder): a symbolic link as --out is followed (the target is
    written, the link stays a link, no link.lock left), a dangling one refused, a folder being written refused at once."""
    from cosim.execution.folder import FolderLock

    real = tmp_path / "real"
    shutil.copytree(paper_dir, real)
    link = tmp_path / "link"
    link.symlink_to(real)
    assert main([str(PAPER), "--out", str(link), "--grid", "2", "--quiet"]) == 0
    assert link.is_symlink() and (real / MANIFEST).exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "real"], "no lock or staging left"
    dangling = tmp_path / "dangling"
    dangling.symlink_to(tmp_path / "nowhere")
    assert main([str(PAPER), "--out", str(dangling), "--grid", "2", "--quiet"]) == 2
    assert "does not exist" in capsys.readouterr().err and not (tmp_path / "nowhere").exists()
    with FolderLock(real):
        assert main([str(PAPER), "--out", str(real), "--grid", "2", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "being written by process" in err and "Traceback" not in err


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


def test_a_scenario_naming_an_fmu_runs_its_start_values_and_explicit_values_still_win(paper_dir: Path, tmp_path: Path) -> None:
    """A named configuration (here ``paper``, eq. 22's k1 = 1.1 N m) goes only into the project's own FMU: DIR's FMU keeps
    its designed start values; ``controller.parameters`` set it explicitly."""
    from cosim.execution.prepare import prepare
    from cosim.scenario.loading import load_scenario
    from cosim.scenario.resolve import resolve

    data = yaml.safe_load((paper_dir / "main.yaml").read_text())
    data["controller"] = {"type": "fmu", "fmu": str(paper_dir / "StewartController.fmu")}
    named = tmp_path / "named.yaml"
    named.write_text(yaml.safe_dump(data))
    own = tmp_path / "own.yaml"
    own.write_text(yaml.safe_dump({**data, "controller": {"type": "fmu", "configuration": "paper"}}))
    explicit = tmp_path / "explicit.yaml"
    explicit.write_text(yaml.safe_dump({**data, "controller": {**data["controller"], "parameters": {"k1[1]": 2.5}}}))

    def parameters(path: Path) -> dict[str, float | bool]:
        run = prepare(resolve(load_scenario(path), path))
        try:
            return dict(run.controller.parameters)  # type: ignore[attr-defined]
        finally:
            run.controller.close()

    assert parameters(named) == {}  # DIR's FMU: its own start values, nothing set over them
    assert parameters(own)["k1[1]"] == pytest.approx(1.1)  # the project's FMU: the named configuration's
    assert parameters(explicit) == {"k1[1]": 2.5}


@pytest.mark.slow
def test_the_paper_platform_through_stewart_design_runs_the_main_jobs_figures(tmp_path: Path) -> None:
    """The full loop-check grid, then DIR/main.yaml against the shipped main job (the project's FMU and gains): two runs of
    the same physics with gains re-solved by the tool, so their metrics agree to the LMI solver's noise."""
    from cosim.execution.runner import run_in_memory
    from cosim.scenario.loading import load_scenario
    from cosim.scenario.resolve import resolve

    out = tmp_path / "paper"
    assert main([str(PAPER), "--out", str(out), "--quiet"]) == 0
    loop = json.loads((out / "gains.json").read_text())["report"]["loop_check"]
    assert loop["cases"] == 1125 and loop["margin"] > 0
    shipped = ROOT / "cosim" / "scenarios" / "paper_controlled_multibody.yaml"
    ours, theirs = (run_in_memory(resolve(load_scenario(p), p))[0]["metrics"] for p in (out / "main.yaml", shipped))
    assert ours["end_stop_hits"] == theirs["end_stop_hits"] == 0
    for key in ("rotation_attenuation", "translation_attenuation"):
        assert ours[key] == pytest.approx(theirs[key], rel=0.02), key
    assert ours["leg_force"]["peak_N"] == pytest.approx(theirs["leg_force"]["peak_N"], rel=0.01)
