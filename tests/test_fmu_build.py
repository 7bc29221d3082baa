"""The packaged FMU: validation, standalone simulation, portable sources, XML <-> C agreement, rebuilds."""

from __future__ import annotations

import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from controller_fmu import ControllerFmu
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from fmu import build
from fmu.variables import fmu_variables
from model.kinematics import leg_forces


def test_validate_fmu_finds_no_problems(built_fmu):
    """fmpy's validation (schema, names, ModelStructure, start values, units) passes."""
    assert validate_fmu(str(built_fmu.path)) == []


def test_model_structure_declares_every_input_for_every_output(built_fmu):
    """Outputs depend on all inputs (f through J_T, u_F and u_tau through the saturation scale)."""
    md = built_fmu.model_description
    inputs = {v for v in md.modelVariables if v.causality == "input"}
    outputs = {v for v in md.modelVariables if v.causality == "output"}
    assert len(inputs) == 35 and len(outputs) == 22
    assert {u.variable for u in md.outputs} == outputs
    for unknown in md.outputs:
        assert set(unknown.dependencies) == inputs
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert md.coSimulation.canHandleVariableCommunicationStepSize


def test_simulate_fmu_standalone_with_an_input_table(built_fmu):
    """simulate_fmu drives the FMU from a table; the forces follow eq. (20) and the exact state update of eq. (14-15).

    fmpy records the outputs at t_(k+1) before applying the inputs of t_(k+1), so the first
    recorded step response has the reference r_new, one period of states driven by
    e = r_new - p0, and u_F = K x_a + m g e_z.
    """
    params, K, T = built_fmu.params, built_fmu.K, built_fmu.params.controller.sample_period
    home = np.array(params.home_position)
    names = ["top.p[1]", "top.p[2]", "top.p[3]", "ref.p[1]", "ref.p[2]", "ref.p[3]"]
    t_step, r_new = 0.5, home + np.array([0.004, -0.003, 0.002])
    rows = [(0.0, *home, *home), (t_step - 1e-6, *home, *home), (t_step, *home, *r_new), (1.0, *home, *r_new)]
    signals = np.array(rows, dtype=[("time", np.float64)] + [(n, np.float64) for n in names])
    outputs = [f"f[{i}]" for i in range(1, 7)] + [f"u_F[{i}]" for i in range(1, 4)] + ["ref.p[1]"]
    legs_off = {"ff.cylinder_mass": 0.0, "ff.piston_mass": 0.0}  # the legs' weight feed-forward (on by default) aside
    result = simulate_fmu(str(built_fmu.path), stop_time=1.0, output_interval=T, input=signals, output=outputs, start_values=legs_off)
    assert len(result) == round(1.0 / T) + 1
    first = int(np.argmax(np.abs(result["ref.p[1]"] - home[0]) > 1e-9))
    assert abs(result["time"][first] - (t_step + T)) < 1e-9
    # before the step the controller holds the platform at home with the feedforward alone
    mg = params.top.mass * params.gravity
    f_home = leg_forces(params, [0, 0, mg], [0, 0, 0], home, [1, 0, 0, 0], [0, 0, 0], [1, 0, 0, 0])
    for i in range(6):
        np.testing.assert_allclose(result[f"f[{i + 1}]"][:first], f_home[i], rtol=1e-12, atol=1e-12)
    e = r_new - home
    x_a = np.concatenate([home - r_new, np.zeros(3), np.zeros(15)])
    for j in range(3):
        for h in (1, 2):
            w = h * params.sigma_r
            x_a[6 + 4 * j + 2 * (h - 1) : 8 + 4 * j + 2 * (h - 1)] = [(1 - np.cos(w * T)) / w**2 * e[j], np.sin(w * T) / w * e[j]]
        x_a[18 + j] = T * e[j]
    u_F = K @ x_a + np.array([0, 0, mg])
    got = np.array([result[f"u_F[{i + 1}]"][first] for i in range(3)])
    np.testing.assert_allclose(got, u_F, rtol=1e-12, atol=1e-9)
    f_expected = leg_forces(params, u_F, [0, 0, 0], home, [1, 0, 0, 0], [0, 0, 0], [1, 0, 0, 0])
    np.testing.assert_allclose([result[f"f[{i + 1}]"][first] for i in range(6)], f_expected, rtol=1e-10, atol=1e-9)


def test_shipped_sources_compile_alone_and_behave_like_the_binary(built_fmu, tmp_path):
    """sources/ of the .fmu compile outside the repo with only the FMI headers, and the result gives the same outputs."""
    with zipfile.ZipFile(built_fmu.path) as zf:
        members = [n for n in zf.namelist() if n.startswith("sources/")]
        zf.extractall(tmp_path, members)
    sources = tmp_path / "sources"
    md = built_fmu.model_description
    c_files = [str(sources / f) for f in md.buildConfigurations[0].sourceFileSets[0].sourceFiles]
    assert sorted(Path(f).name for f in c_files) == sorted(p.name for p in sources.glob("*.c"))
    library = tmp_path / "rebuilt.so"
    includes = [f"-I{sources}", f"-I{build.fmi_headers_dir()}"]
    cmd = [build.find_c_compiler(), *build.CFLAGS, "-shared", *includes, *c_files, "-o", str(library), "-lm"]
    result = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, check=False)
    assert result.returncode == 0, result.stderr
    shipped, rebuilt = ControllerFmu(built_fmu, "shipped").start(), ControllerFmu(built_fmu, "rebuilt", library=library).start()
    for fmu in (shipped, rebuilt):
        fmu.set({"ref.p": np.asarray(built_fmu.params.home_position) + np.array([0.01, 0.0, -0.005]), "top.omega": [0.1, -0.2, 0.3]})
    np.testing.assert_array_equal(shipped.all_outputs(), rebuilt.all_outputs())
    shipped.free()
    rebuilt.free()


def _c_table(built_fmu, tmp_path) -> tuple[str, list[list[str]]]:
    """GUID and (vr, name, type, causality, start) as the compiled C variable table holds them."""
    with zipfile.ZipFile(built_fmu.path) as zf:
        zf.extractall(tmp_path, [n for n in zf.namelist() if n.startswith("sources/")])
    sources = tmp_path / "sources"
    (tmp_path / "dump.c").write_text(
        '#include <stdio.h>\n#include "fmu_model.h"\n'
        'int main(void) {\n    size_t i;\n    printf("%s\\n", MODEL_GUID);\n'
        "    for (i = 0; i < MODEL_NUMBER_OF_VARIABLES; i++) {\n"
        "        const ModelVariable *v = &MODEL_VARIABLES[i];\n"
        '        printf("%u\\t%s\\t%d\\t%d\\t%.17g\\n", (unsigned)i, v->name, (int)v->type, (int)v->causality, v->start);\n'
        "    }\n    return 0;\n}\n"
    )
    exe = tmp_path / "dump"
    cmd = [
        build.find_c_compiler(),
        "-std=c99",
        f"-I{sources}",
        f"-I{build.fmi_headers_dir()}",
        str(tmp_path / "dump.c"),
        str(sources / "model_variables.c"),
        "-o",
        str(exe),
    ]
    subprocess.run(cmd, check=True, capture_output=True)
    lines = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.splitlines()
    return lines[0], [line.split("\t") for line in lines[1:]]


def test_value_references_and_guid_agree_between_xml_and_c(built_fmu, tmp_path):
    """The C table (compiled from sources/) and modelDescription.xml name the same variable for each value reference."""
    md = built_fmu.model_description
    guid, rows = _c_table(built_fmu, tmp_path)
    assert guid == md.guid
    assert len(rows) == len(md.modelVariables)
    types, causalities = {"0": "Real", "1": "Boolean", "2": "Integer"}, {"0": "parameter", "1": "input", "2": "output"}
    for v in md.modelVariables:
        vr, name, kind, causality, start = rows[v.valueReference]
        assert (int(vr), name, types[kind], causalities[causality]) == (v.valueReference, v.name, v.type, v.causality)
        if v.start is not None:
            expected = (1.0 if v.start == "true" else 0.0) if v.type == "Boolean" else float(v.start)  # Integer: "0" -> 0.0
            assert float(start) == expected, v.name


def test_binary_keeps_every_variable_in_its_own_field(built_fmu):
    """Start values read from the binary equal the XML's; distinct values set on all parameters and inputs read back (no aliasing)."""
    md = built_fmu.model_description
    fmu = ControllerFmu(built_fmu, "fields")
    fmu.slave.setupExperiment(startTime=0.0)
    fmu.slave.enterInitializationMode()
    reals = [v for v in md.modelVariables if v.type == "Real" and v.causality != "output"]
    got = fmu.slave.getReal([v.valueReference for v in reals])
    assert got == [float(v.start) for v in reals]
    assert fmu.slave.getBoolean([fmu.vr["gravity_feedforward"]]) == [True]
    integers = [v for v in md.modelVariables if v.type == "Integer"]
    assert [v.name for v in integers] == ["rot.schedule_nodes", "base_twist_source", "ws.priority"]
    assert fmu.slave.getInteger([v.valueReference for v in integers]) == [int(v.start) for v in integers]
    cycle = {"base_twist_source": 3, "rot.schedule_nodes": 9}  # their ranges 0..2, 0..8; ws.priority 0..1
    other = [(int(v.start) + 1) % cycle.get(v.name, 2) for v in integers]  # not the starts
    fmu.slave.setInteger([v.valueReference for v in integers], other)
    assert fmu.slave.getInteger([v.valueReference for v in integers]) == other
    values = [1.0 + 0.001 * i for i in range(len(reals))]  # valid for most ranges (cond_max >= 1, ...) and distinct
    # T and the estimator's lower bound below 1, still distinct: freq.min_ratio <= 1, and with T = 1 s the tracked range's
    # 2 freq.max_ratio sigma_r (about 2.2 rad/s here) would pass pi / T (the FMU's rules across parameters); the
    # adapted estimates' lower bound adapt.min_ratio <= 1 too.
    special = {"T": 0.25, "freq.min_ratio": 0.5, "adapt.min_ratio": 0.75}
    values = [special.get(v.name, x) for v, x in zip(reals, values, strict=True)]
    fmu.slave.setReal([v.valueReference for v in reals], values)
    assert fmu.slave.getReal([v.valueReference for v in reals]) == values
    fmu.free()


def test_wrong_guid_is_refused_with_a_message(built_fmu):
    """A binary never runs against another build's modelDescription (GUID checked at fmi2Instantiate)."""
    with pytest.raises(Exception, match="Failed to instantiate"):
        ControllerFmu(built_fmu, "stranger", guid="{00000000-0000-0000-0000-000000000000}")


def test_ensure_fmu_rebuilds_only_when_stale(built_fmu, tmp_path):
    """Same parameters and sources: the file is reused; a changed start value gives a new build with a new GUID."""
    params = built_fmu.params.with_updates({"controller": {"K": built_fmu.K.tolist()}})
    out = tmp_path / "S.fmu"
    first = build.ensure_fmu(params, out)
    stamp = first.stat().st_mtime_ns
    assert build.ensure_fmu(params, out).stat().st_mtime_ns == stamp
    changed = params.with_updates({"controller": {"configuration": "paper"}})  # other rotation start values
    build.ensure_fmu(changed, out)
    assert first.stat().st_mtime_ns != stamp
    md_session, md_new = read_model_description(str(built_fmu.path)), read_model_description(str(out))
    assert md_new.guid != md_session.guid
    paper = changed.controller.configurations["paper"].rotation
    assert float(next(v.start for v in md_new.modelVariables if v.name == "k1[1]")) == paper.k1
    assert float(next(v.start for v in md_session.modelVariables if v.name == "k1[1]")) != paper.k1
    assert len(fmu_variables(changed)) == len(md_new.modelVariables)


def test_guid_is_reproducible(built_fmu, tmp_path):
    """The same sources and start values give the same GUID (the GUID is a content hash)."""
    params = built_fmu.params.with_updates({"controller": {"K": built_fmu.K.tolist()}})
    again = build.ensure_fmu(params, tmp_path / "again.fmu")
    assert read_model_description(str(again)).guid == built_fmu.model_description.guid


def test_missing_compiler_is_a_clear_error(monkeypatch, tmp_path):
    """No C compiler: FmuBuildError says so and how to fix it."""
    monkeypatch.setenv("CC", "no-such-compiler-xyz")
    with pytest.raises(build.FmuBuildError, match=r"no C compiler found.*set CC"):
        build.find_c_compiler()


def test_c_quaternion_tolerance_is_the_python_one():
    """The C sources stand alone, so their unit-quaternion tolerance is a literal: it must equal DESIGN.md's (Python) value."""
    import re

    from model.kinematics import UNIT_QUATERNION_TOLERANCE

    header = (Path(build.__file__).parent / "c" / "controller.h").read_text()
    match = re.search(r"#define CONTROLLER_QUAT_TOL\s+([0-9.eE+-]+)", header)
    assert match is not None
    assert float(match.group(1)) == UNIT_QUATERNION_TOLERANCE
