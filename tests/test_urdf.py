"""The generated URDF: committed file up to date, parses in Pinocchio, urdfdom, yourdfpy and MuJoCo, closures and visuals consistent."""

from __future__ import annotations

import os
import shutil
import subprocess
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
from generated_files import assert_committed_is_generated

from model.parameters import StewartParameters
from model.urdf import (
    BASE_MASS,
    DEFAULT_PATH,
    MUJOCO_BOUND_MASS,
    closure_frame_pairs,
    closure_names,
    leg_rod_inertia,
    urdf_string,
)
from model.visuals import leg_visual


@pytest.fixture(scope="module")
def params() -> StewartParameters:
    return StewartParameters()


@pytest.fixture(scope="module")
def model(params: StewartParameters) -> pin.Model:
    return pin.buildModelFromXML(urdf_string(params))


def test_committed_file_is_what_the_generator_writes(params: StewartParameters) -> None:
    assert_committed_is_generated(DEFAULT_PATH, urdf_string(params), "python -m model.urdf")


def test_parses_with_expected_joints_and_frames(model: pin.Model) -> None:
    # universe + 2 free-flyers + 6 legs x (2 revolutes of the universal joint + 1 prismatic)
    assert model.njoints == 1 + 2 + 18
    assert model.nv == 6 + 6 + 18
    assert model.nq == 7 + 7 + 18
    kinds = {model.names[j]: model.joints[j].shortname() for j in range(model.njoints)}
    assert kinds["base_joint"] == kinds["top_joint"] == "JointModelFreeFlyer"
    for i in range(1, 7):
        assert (kinds[f"leg{i}_u1"], kinds[f"leg{i}_u2"], kinds[f"leg{i}_prismatic"]) == ("JointModelRX", "JointModelRY", "JointModelPZ")
    for tip, anchor in closure_frame_pairs():
        assert model.existFrame(tip) and model.existFrame(anchor)
        leg = tip.split("_")[0]
        assert model.names[model.frames[model.getFrameId(tip)].parentJoint] == f"{leg}_prismatic"
        assert model.names[model.frames[model.getFrameId(anchor)].parentJoint] == "top_joint"
    assert all(model.existFrame(f"base_anchor_{i}") for i in range(1, 7))


def test_inertials(model: pin.Model, params: StewartParameters) -> None:
    legs = params.legs
    total = sum(model.inertias[j].mass for j in range(model.njoints))
    assert total == pytest.approx(BASE_MASS + params.top.mass + 6 * (legs.cylinder_mass + legs.piston_mass), rel=1e-12)
    l0 = params.home_leg_lengths[0]
    cyl = model.inertias[model.getJointId("leg1_u2")]
    assert cyl.lever[2] == pytest.approx(legs.cylinder_com_fraction * l0, rel=1e-12)
    rod = legs.rod_length_fraction * l0
    axial = legs.cylinder_mass * legs.cylinder_radius**2 / 2  # a solid rod of the visual radius (MuJoCo needs > 0)
    assert np.diag(cyl.inertia) == pytest.approx([legs.cylinder_mass * rod**2 / 12] * 2 + [axial], rel=1e-12)
    pis = model.inertias[model.getJointId("leg1_prismatic")]
    assert pis.inertia[2, 2] == pytest.approx(legs.piston_mass * legs.piston_radius**2 / 2, rel=1e-12)
    assert model.inertias[model.getJointId("leg1_prismatic")].lever[2] == pytest.approx(legs.piston_com_fraction * l0, rel=1e-12)


def test_legs_close_at_home_in_the_neutral_leg_configuration(model: pin.Model, params: StewartParameters) -> None:
    """With the top at home and every leg joint at zero, each tip sits on its top anchor: the URDF geometry closes."""
    data = model.createData()
    q = pin.neutral(model)
    top = model.getJointId("top_joint")
    q[model.idx_qs[top] : model.idx_qs[top] + 3] = params.home_position
    pin.framesForwardKinematics(model, data, q)
    for k, (tip, anchor) in enumerate(closure_frame_pairs()):
        p_tip = data.oMf[model.getFrameId(tip)].translation
        assert np.linalg.norm(p_tip - data.oMf[model.getFrameId(anchor)].translation) < 1e-14
        assert np.linalg.norm(p_tip - (params.top_anchors[k] + params.home_position)) < 1e-14


def _visual_extent(root: ET.Element, link: str) -> tuple[float, float, float]:
    """(z_low, z_high, radius) of a link's cylinder visual, from the XML alone."""
    visual = root.find(f"./link[@name='{link}']/visual")
    z = float(visual.find("origin").get("xyz").split()[2])
    cyl = visual.find("geometry/cylinder")
    half = float(cyl.get("length")) / 2
    return z - half, z + half, float(cyl.get("radius"))


def test_visual_cylinder_and_piston_overlap_over_the_stroke(params: StewartParameters) -> None:
    root = ET.fromstring(urdf_string(params))
    s = params.legs.stroke
    for k, l0 in enumerate(params.home_leg_lengths):
        c_lo, c_hi, c_r = _visual_extent(root, f"leg{k + 1}_cylinder")
        p_lo, p_hi, p_r = _visual_extent(root, f"leg{k + 1}_piston")
        assert c_r == params.legs.cylinder_radius and p_r == params.legs.piston_radius
        assert c_lo == pytest.approx(0.0, abs=1e-15) and p_hi == pytest.approx(l0, rel=1e-14)
        for d in np.linspace(-s, s, 9):  # prismatic extension over the whole stroke
            overlap = min(c_hi, p_hi + d) - max(c_lo, p_lo + d)
            assert overlap > 1e-3, f"leg {k + 1}: cylinder and piston overlap only {overlap:.4f} m at extension {d:+.3f} m"
            assert p_lo + d >= 0.0, "the piston pokes out of the cylinder's base end"
            assert c_hi <= l0 + d, "the cylinder pokes past the piston tip"


def test_a_stroke_too_long_for_the_visuals_is_drawn_with_a_gap_not_rejected(params: StewartParameters) -> None:
    """The drawing never rejects what the dynamics accept: the URDF builds, with the animation's leg lengths."""
    long_stroke = params.with_updates({"legs": {"stroke": 0.07}})
    root = ET.fromstring(urdf_string(long_stroke))
    visual = leg_visual(long_stroke)
    c_lo, c_hi, _ = _visual_extent(root, "leg1_cylinder")
    p_lo, p_hi, _ = _visual_extent(root, "leg1_piston")
    assert c_hi - c_lo == pytest.approx(visual.cylinder_length) and p_hi - p_lo == pytest.approx(visual.piston_length)
    assert c_hi <= np.min(long_stroke.home_leg_lengths) - 0.07, "the cylinder must still fit the shortest leg"
    assert visual.gap_above < np.max(long_stroke.home_leg_lengths) + 0.07, "at this stroke the bodies cannot span the longest leg"


def test_closures_are_listed_in_the_urdf(params: StewartParameters) -> None:
    root = ET.fromstring(urdf_string(params))
    listed = [(e.get("name"), e.get("type"), e.get("frame1"), e.get("frame2")) for e in root.findall("loop_closure")]
    assert listed == [(n, "spherical", a, b) for n, (a, b) in zip(closure_names(), closure_frame_pairs(), strict=True)]
    links = {e.get("name") for e in root.findall("link")}
    assert all(a in links and b in links for _, _, a, b in listed)


def test_leg_inertias_are_strictly_positive_and_physical(params: StewartParameters) -> None:
    """Every inertial has positive principal moments satisfying the triangle inequality (what MuJoCo demands)."""
    root = ET.fromstring(urdf_string(params))
    for inertial in root.iter("inertial"):
        d = np.array([float(inertial.find("inertia").get(k)) for k in ("ixx", "iyy", "izz")])
        assert np.all(d > 0) and 2 * d.max() <= d.sum() * (1 + 1e-12)
    with pytest.raises(ValueError, match="axial inertia"):
        leg_rod_inertia(1.0, 0.01, 0.01)  # a rod wider than it is long


# ---- other URDF tools ----------------------------------------------------------------
def test_check_urdf_accepts_the_file() -> None:
    """urdfdom's ``check_urdf`` (Debian liburdfdom-tools); skipped locally without it, required on CI (CI set)."""
    exe = shutil.which("check_urdf")
    if exe is None:
        if os.environ.get("CI") is None:
            pytest.skip("check_urdf not installed (apt-get install liburdfdom-tools); required when CI is set")
        pytest.fail("CI is set but check_urdf is missing: .ci/run installs liburdfdom-tools")
    result = subprocess.run([exe, str(DEFAULT_PATH)], capture_output=True, text=True, timeout=60, check=False)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "Successfully Parsed XML" in result.stdout and "root Link: world" in result.stdout


def test_yourdfpy_loads_the_file() -> None:
    yourdfpy = pytest.importorskip("yourdfpy", reason="yourdfpy is in the test extra: pip install -e '.[test]'")
    robot = yourdfpy.URDF.load(str(DEFAULT_PATH), load_meshes=False, build_scene_graph=True)
    assert len(robot.robot.links) == 39 and len(robot.robot.joints) == 38
    assert robot.get_transform("leg1_tip", "world").shape == (4, 4)


def test_mujoco_loads_the_file(params: StewartParameters) -> None:
    """MuJoCo reads the open tree (no closures: model/mjcf.py exports those); frames kept as bodies, same masses."""
    mujoco = pytest.importorskip("mujoco", reason="mujoco is in the test extra: pip install -e '.[test]'")
    m = mujoco.MjModel.from_xml_path(str(DEFAULT_PATH))
    assert (m.nq, m.nv, m.neq) == (32, 30, 0)
    for tip, anchor in closure_frame_pairs():
        assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, tip) >= 0 and mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, anchor) >= 0
    legs = params.legs
    # massless links (crosses, frames: 6 + 6 + 12 + the world, which keeps 0) carry MuJoCo's stand-in mass only
    expected = BASE_MASS + params.top.mass + 6 * (legs.cylinder_mass + legs.piston_mass) + 24 * MUJOCO_BOUND_MASS
    assert m.body_mass.sum() == pytest.approx(expected, rel=1e-12)
    cyl = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "leg1_cylinder")
    rod = legs.rod_length_fraction * params.home_leg_lengths[0]
    transverse, axial = leg_rod_inertia(legs.cylinder_mass, rod, legs.cylinder_radius)
    assert sorted(m.body_inertia[cyl]) == pytest.approx(sorted([transverse, transverse, axial]), rel=1e-9)
