"""The generated URDF: committed file up to date, parses in Pinocchio, closures and visuals consistent."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from model.parameters import StewartParameters
from model.urdf import BASE_MASS, DEFAULT_PATH, closure_frame_pairs, urdf_string, visual_lengths


@pytest.fixture(scope="module")
def params() -> StewartParameters:
    return StewartParameters()


@pytest.fixture(scope="module")
def model(params: StewartParameters) -> pin.Model:
    return pin.buildModelFromXML(urdf_string(params))


_NUMBER = re.compile(r"-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?")


def test_committed_file_is_what_the_generator_writes(params: StewartParameters) -> None:
    """Same text around the numbers, and the same numbers to 1e-12 (their last digits follow the machine's libm)."""
    committed, generated = DEFAULT_PATH.read_text(), urdf_string(params)
    stale = "urdf/stewart.urdf is stale: run `python -m model.urdf`"
    assert _NUMBER.sub("#", committed) == _NUMBER.sub("#", generated), stale
    a = np.array([float(x) for x in _NUMBER.findall(committed)])
    b = np.array([float(x) for x in _NUMBER.findall(generated)])
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15, err_msg=stale)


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
    assert np.diag(cyl.inertia) == pytest.approx([legs.cylinder_mass * rod**2 / 12] * 2 + [0.0], abs=1e-15)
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


def test_stroke_too_long_for_overlap_is_rejected(params: StewartParameters) -> None:
    long_stroke = params.with_updates({"legs": {"stroke": 0.07}})
    with pytest.raises(ValueError, match=r"legs\.stroke = 0\.07"):
        visual_lengths(long_stroke)
