"""What ``stewart-design PLATFORM.yaml --out DIR`` writes into DIR, and the cache that makes a rerun cheap.

DIR receives ``StewartController.fmu`` (FMI 2.0, this design's start values), ``StewartController3.fmu`` (FMI 3.0),
``StewartController.ssp`` with the design's ``mechanism.ssv`` beside it, ``gains.json``, ``loop_check.csv``,
``stewart.urdf``, ``stewart.xml``, ``report.md`` with its plots (``plots/``), ``main.yaml`` and ``robustness.yaml``
(:mod:`fmu.design.scenarios`), and the manifest ``COMPLETE`` listing them. DIR is written as a run folder is
(:mod:`cosim.execution.folder`, :mod:`cosim.execution.ownership`): the files go into a staging folder beside DIR,
swapped in whole when complete, and only a previous output's own files are replaced. The design (the slow part) is
cached by content (:func:`cached_design`, ``model.artefacts``): the validated platform, the design's sources and the
solver's versions make its key.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cosim.execution.ownership import MANIFEST
from fmu.design.gains import json_default
from fmu.design.platform import Platform, PlatformError

if TYPE_CHECKING:
    from cosim.execution.folder import StagedRun

__all__ = ["MANIFEST", "OUTPUTS", "DirectoryError", "cached_design", "write_outputs"]

OUTPUTS = (
    "StewartController.fmu",
    "StewartController3.fmu",
    "StewartController.ssp",
    "mechanism.ssv",
    "gains.json",
    "loop_check.csv",
    "stewart.urdf",
    "stewart.xml",
    "report.md",
    "main.yaml",
    "robustness.yaml",
)
_SOURCES = (
    "fmu/design",
    "fmu/frequency.py",
    "fmu/leg_gravity.py",
    "fmu/variables.py",
    "fmu/workspace.py",
    "fmu/workspace_parameters.py",
    "model/base_motion.py",
    "model/kinematics.py",
    "model/parameters.py",
    "model/scale.py",
)
"""What the design's record depends on (fmu/design and the modules it imports from elsewhere): part of its cache key."""


class DirectoryError(PlatformError):
    """DIR's outputs could not be written (a full disk, a folder made read-only meanwhile)."""


def _source_digest() -> str:
    root = Path(__file__).resolve().parents[2]
    digest = hashlib.sha256()
    for name in _SOURCES:
        path = root / name
        for f in sorted(path.rglob("*.py")) if path.is_dir() else [path]:
            digest.update(f.relative_to(root).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    return digest.hexdigest()


def cached_design(platform: Platform, grid_points: int, progress: Callable[[str], None]) -> dict[str, Any]:
    """``{"gains": gains.json's content, "loop_cases": rows of loop_check.csv}``, designed once per content."""
    from fmu.design.platform_design import design_platform
    from model.artefacts import cached_artefact, package_versions

    spec = {"platform": platform.mechanism.model_dump(mode="json"), "sea": platform.sea.model_dump(mode="json")}
    spec["design"] = platform.design.model_dump(mode="json")
    key = [
        json.dumps(spec, sort_keys=True),
        f"grid {grid_points}",
        _source_digest(),
        package_versions("cvxpy", "clarabel", "numpy", "scipy"),
    ]

    def build(path: Path) -> None:
        design = design_platform(platform, grid_points, progress)
        gains = design.gains_data()
        gains["report"].pop("platform")  # the source path is not part of the content
        chk = design.rotation.check
        rows = [
            ["mechanism", c.timing, c.pose, f"{c.mass:.6g}", f"{c.damping:g}", f"{c.leg_scale:g}", f"{r:.6f}", f"{chk.bound - r:.6f}"]
            for c, r in zip(chk.cases, chk.radii, strict=True)
        ]
        path.write_text(json.dumps({"gains": gains, "loop_cases": rows}, default=json_default))

    return dict(json.loads(cached_artefact("platform-design", key, build, ".json").read_text()))


def _write_loop_csv(path: Path, rows: list[list[str]]) -> None:
    import csv

    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["configuration", "timing", "base_pose", "mass_kg", "damping_N_s_per_m", "leg_mass_factor", "spectral_radius", "margin"])
        w.writerows(rows)


def write_outputs(platform: Platform, record: dict[str, Any], run: StagedRun, progress: Callable[[str], None]) -> list[str]:
    """Write every output into ``run``'s staging folder; returns the files written (relative). The caller commits."""
    try:
        return _write_files(platform, record, run.staging, progress)
    except OSError as exc:  # a full disk, a folder made read-only meanwhile: the outputs could not be written
        raise DirectoryError(f"--out {run.target}: writing the outputs failed: {exc}") from None


def _write_files(platform: Platform, record: dict[str, Any], out: Path, progress: Callable[[str], None]) -> list[str]:
    """Build the FMUs (cached by content) and write every output into ``out``; returns the files written (relative)."""
    from fmu.build import build_fmu
    from fmu.design.platform_design import design_parameters
    from fmu.design.report import write_report
    from fmu.design.scenarios import main_scenario, robustness_sweep
    from fmu.design.synthesis import DRegion
    from fmu.ssp import build_ssp
    from model.mjcf import mjcf_string
    from model.parameters import RotationDesign
    from model.urdf import urdf_string

    gains = dict(record["gains"])
    gains["report"] = {"platform": str(platform.source), **gains["report"]}
    region = DRegion(gains["region"]["alpha"], gains["region"]["rho"], gains["region"]["theta"])
    params = design_parameters(platform, region, RotationDesign(**gains["rotation_design"]))
    K = np.asarray(gains["K"], dtype=float)
    written: list[str] = []

    def text(name: str, content: str) -> None:
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        (out / name).write_text(content)
        written.append(name)

    text("gains.json", json.dumps(gains, indent=1, default=json_default) + "\n")
    gains_file = out / "gains.json"
    _write_loop_csv(out / "loop_check.csv", record["loop_cases"])
    written.append("loop_check.csv")
    for version, name in ((2, "StewartController.fmu"), (3, "StewartController3.fmu")):
        progress(f"{platform.source}: FMI {version}.0 FMU (built once per design, then cached)")
        shutil.copyfile(build_fmu(params, None, K, version, gains_file), out / name)
        written.append(name)
    ssp = build_ssp(out / "StewartController.fmu", out / "StewartController.ssp", params, None, gains_file)
    written.append(ssp.name)
    with zipfile.ZipFile(ssp) as zf:
        for member in zf.namelist():
            if member.endswith(".ssv"):
                (out / Path(member).name).write_bytes(zf.read(member))
                written.append(Path(member).name)
    text("stewart.urdf", urdf_string(params))
    text("stewart.xml", mjcf_string(params))
    text("main.yaml", main_scenario(platform, params))
    text("robustness.yaml", robustness_sweep(platform, params))
    progress(f"{platform.source}: report and plots")
    written += write_report(platform, params, gains, record["loop_cases"], out)
    return sorted(written)
