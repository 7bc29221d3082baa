"""URDF of the Stewart platform, generated from :class:`model.parameters.StewartParameters`.

``python -m model.urdf`` writes ``urdf/stewart.urdf`` for the default parameters (committed;
``tests/test_urdf.py`` keeps it equal to what :func:`urdf_string` returns).
:class:`model.multibody.MultibodyPlant` builds its Pinocchio model from :func:`urdf_string`
of its own parameters, so plant and drawing share one description.

Tree (URDF is a tree, the mechanism is not)::

    world --floating base_joint--> base --revolute leg{i}_u1 (x)--> leg{i}_cross
          --revolute leg{i}_u2 (y)--> leg{i}_cylinder --prismatic leg{i}_prismatic (z)--> leg{i}_piston
          --fixed--> leg{i}_tip
    world --floating top_joint--> top --fixed--> top_anchor_{i}
    base --fixed--> base_anchor_{i}                                   (i = 1..6)

Both floating joints have an identity origin, so their configuration is the world pose of
the base and of the top centre (the neutral configuration therefore draws the top inside
the base: use a plant's configuration to draw the mechanism). Each leg starts at a frame
in the base at B_i whose z axis is the home leg direction and whose x axis is horizontal
(:func:`leg_frame`); the universal joint is two revolute joints (x, then the cross's y; limits +-pi/2, informative) through
a massless ``leg{i}_cross`` link, so any URDF tool can read it; the prismatic joint slides
along z, its value is the leg extension ``l_i - l0_i`` and ``leg{i}_tip`` sits at ``z = l0_i``.

Loop closures (URDF cannot express them; this is the one place they are declared): for
every leg i, the origin of frame ``leg{i}_tip`` coincides with the origin of frame
``top_anchor_{i}`` (a spherical joint: 3 position rows, orientation free). Six closures,
18 rows; with the base's motion prescribed the mechanism keeps mobility 6 (the plant, :mod:`model.mechanism`,
hangs the top's floating joint off the base and solves in the base frame).
:func:`closure_frame_pairs` returns these names; the plant builds its constraints from it. The URDF
lists them at its end as ``<loop_closure name type="spherical" frame1 frame2/>`` elements of
this project's own (URDF tools ignore unknown elements), with a comment saying what they mean.

MuJoCo: the URDF carries MuJoCo's ``<mujoco><compiler .../></mujoco>`` extension so that
``mujoco.MjModel.from_xml_path`` loads it: MuJoCo rejects a body with joints but no mass (the
massless crosses), so it gives every massless link :data:`MUJOCO_BOUND_MASS`; fixed frames stay
bodies. That open tree has no closures: :mod:`model.mjcf` writes the full mechanism for MuJoCo.

Inertials: top = the paper's m and I_m about the centre; cylinder and piston = thin rods of
``rod_length_fraction * l0`` across (``m L^2 / 12``) with CoMs at ``cylinder_com_fraction * l0`` and
``piston_com_fraction * l0`` from B_i (piston at home), and along the leg the axial inertia
``m r^2 / 2`` of a solid rod of the visual radius (``cylinder_radius``, ``piston_radius``;
:func:`leg_rod_inertia`). The axial value exists only because other tools (MuJoCo) reject a zero
principal inertia; physically it hardly matters: the closure at the top is a point (spherical)
constraint, so the top cannot spin a leg about its axis, and the universal joint lets the leg turn
about its axis only through the cross: with u1, u2 the joint angles, the leg's axial angular
velocity is ``u1' sin(u2)``, zero in the home configuration (u2 = 0) and second order near it,
so the axial inertia adds nothing to the mass matrix at home and ~``I_axial sin^2(u2)`` off it
(``tests/test_effective_inertia.py`` checks this on the plant). The plant reads this URDF, so it
carries the same values. The base is the deck, whose motion is prescribed; it carries the stand-in
mass :data:`BASE_MASS` that the plant removes from the deck wrench and the energy.

Visuals: the plate discs and the leg bodies' lengths come from :mod:`model.visuals` (shared with the MJCF
and the animation), the cylinder from B_i up, the piston from the tip down; a stroke too long for them to
overlap is drawn with a gap, never rejected.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from model.kinematics import rot_to_euler
from model.parameters import StewartParameters
from model.visuals import MATERIALS, leg_visual, plate_radius

__all__ = [
    "BASE_MASS",
    "DEFAULT_PATH",
    "MUJOCO_BOUND_INERTIA",
    "MUJOCO_BOUND_MASS",
    "base_plate_inertia",
    "closure_frame_pairs",
    "closure_names",
    "leg_frame",
    "leg_rod_inertia",
    "urdf_string",
    "write_urdf",
]

DEFAULT_PATH = Path(__file__).resolve().parent.parent / "urdf" / "stewart.urdf"
BASE_MASS = 1.0
"""[kg] stand-in mass of the deck link (prescribed motion: it never acts on the mechanism)."""
PRISMATIC_VELOCITY_LIMIT = 1.0
"""[m/s] URDF needs a velocity limit on the prismatic joint; informative only (not enforced)."""

_LEGS = range(1, 7)
MUJOCO_BOUND_MASS = 1e-9
"""[kg] stand-in mass MuJoCo gives the massless links when it loads the URDF (it rejects a massless body with joints, the
universal joint's ``leg{i}_cross``); its ``<compiler boundmass>``, read only by MuJoCo."""
MUJOCO_BOUND_INERTIA = 1e-12
"""[kg m^2] the matching stand-in principal inertia (``boundinertia``; MuJoCo needs more than its mjMINVAL = 1e-15)."""
_MUJOCO_EXTENSION = (
    "  <!-- MuJoCo's URDF extension (other tools ignore it): the massless universal-joint crosses get a stand-in mass\n"
    "       (MuJoCo rejects a massless body with joints), the fixed frames stay bodies (closures name them), visuals kept -->\n"
    f'  <mujoco><compiler boundmass="{MUJOCO_BOUND_MASS!r}" boundinertia="{MUJOCO_BOUND_INERTIA!r}" fusestatic="false" '
    'discardvisual="false"/></mujoco>\n'
)
_CLOSURE_COMMENT = (
    "  <!-- Loop closures: URDF is a tree and cannot express them; <loop_closure> is this project's own element (URDF tools\n"
    "       ignore it). Each holds the origins of frame1 (piston tip) and frame2 (top anchor) together: a spherical joint,\n"
    "       3 position constraints, orientation free. The Pinocchio plant (model/multibody.py) and the MJCF export\n"
    "       (model/mjcf.py, connect equalities) build their constraints from model.urdf.closure_frame_pairs(). -->\n"
)
# a universal joint's cross turns less than a quarter turn; passive (no effort), limits informative only
_UJOINT_LIMIT = f'    <limit lower="{-math.pi / 2!r}" upper="{math.pi / 2!r}" effort="0" velocity="{PRISMATIC_VELOCITY_LIMIT!r}"/>\n'


def closure_frame_pairs() -> list[tuple[str, str]]:
    """The six loop closures as (piston-tip frame, top-anchor frame) names, legs 1..6."""
    return [(f"leg{i}_tip", f"top_anchor_{i}") for i in _LEGS]


def closure_names() -> list[str]:
    """Names of the six loop closures (the URDF's ``<loop_closure>`` elements, the MJCF's ``connect`` equalities), legs 1..6."""
    return [f"leg{i}_closure" for i in _LEGS]


def leg_rod_inertia(mass: float, rod: float, radius: float) -> tuple[float, float]:
    """[kg m^2] (transverse, axial) inertia of a leg body about its CoM: thin rod ``m rod^2 / 12`` across, and along
    its axis ``m r^2 / 2``, a solid rod of the visual radius r (tools such as MuJoCo reject a zero principal inertia).

    Raises ValueError when the axial value breaks the triangle inequality (``axial <= 2 transverse``, i.e.
    ``r <= rod / sqrt(3)``), which no rigid body can have and MuJoCo rejects too.
    """
    transverse, axial = mass * rod**2 / 12, mass * radius**2 / 2
    if axial > 2 * transverse:
        raise ValueError(f"leg rod of radius {radius} m, length {rod:.4f} m: axial inertia m r^2/2 exceeds twice the thin-rod m L^2/12")
    return transverse, axial


def base_plate_inertia(params: StewartParameters) -> tuple[float, float]:
    """[kg m^2] (transverse, axial) inertia of the deck link about its CoM: a solid disc of :data:`BASE_MASS` with the
    drawn plate's radius and the base's thickness (a stand-in: the base's motion is prescribed)."""
    r, h = plate_radius(params.base), params.base.thickness
    return BASE_MASS * (3 * r**2 + h**2) / 12, BASE_MASS * r**2 / 2


def leg_frame(params: StewartParameters, leg: int) -> np.ndarray:
    """Rotation (base frame) of leg ``leg``'s (0-based) joint frame: z = home leg direction, x horizontal."""
    L = params.top_anchors[leg] + np.asarray(params.home_position) - params.base_anchors[leg]
    z = L / np.linalg.norm(L)
    x = np.cross([0.0, 0.0, 1.0], z)
    if np.linalg.norm(x) < 1e-9:  # a vertical leg: any horizontal x will do
        x = np.array([1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _f(x: float) -> str:
    return repr(float(x)) if x != 0 else "0"


def _vec(v: np.ndarray | tuple[float, ...]) -> str:
    return " ".join(_f(x) for x in v)


def _origin(xyz: np.ndarray | tuple[float, ...] = (0, 0, 0), R: np.ndarray | None = None) -> str:
    rpy = (0.0, 0.0, 0.0) if R is None else rot_to_euler(R)  # URDF rpy: R = Rz(y) Ry(p) Rx(r), as rot_to_euler
    return f'<origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/>'


def _inertial(mass: float, com: tuple[float, ...], diag: tuple[float, float, float]) -> str:
    ixx, iyy, izz = diag
    return (
        f'    <inertial>\n      {_origin(com)}\n      <mass value="{_f(mass)}"/>\n'
        f'      <inertia ixx="{_f(ixx)}" ixy="0" ixz="0" iyy="{_f(iyy)}" iyz="0" izz="{_f(izz)}"/>\n    </inertial>\n'
    )


def _cylinder_visual(radius: float, length: float, z_centre: float, material: str) -> str:
    return (
        f"    <visual>\n      {_origin((0, 0, z_centre))}\n"
        f'      <geometry><cylinder radius="{_f(radius)}" length="{_f(length)}"/></geometry>\n'
        f'      <material name="{material}"/>\n    </visual>\n'
    )


def _link(name: str, body: str = "") -> str:
    return f'  <link name="{name}">\n{body}  </link>\n' if body else f'  <link name="{name}"/>\n'


def _joint(name: str, kind: str, parent: str, child: str, origin: str, extra: str = "") -> str:
    return (
        f'  <joint name="{name}" type="{kind}">\n    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
        f"    {origin}\n{extra}  </joint>\n"
    )


def _leg(params: StewartParameters, leg: int, cylinder_length: float, piston_length: float) -> str:
    i = leg + 1
    l0 = float(params.home_leg_lengths[leg])
    legs = params.legs
    rod = legs.rod_length_fraction * l0
    out = _joint(
        f"leg{i}_u1",
        "revolute",
        "base",
        f"leg{i}_cross",
        _origin(params.base_anchors[leg], leg_frame(params, leg)),
        '    <axis xyz="1 0 0"/>\n' + _UJOINT_LIMIT,
    )
    out += _link(f"leg{i}_cross")
    out += _joint(f"leg{i}_u2", "revolute", f"leg{i}_cross", f"leg{i}_cylinder", _origin(), '    <axis xyz="0 1 0"/>\n' + _UJOINT_LIMIT)
    i_cyl, a_cyl = leg_rod_inertia(legs.cylinder_mass, rod, legs.cylinder_radius)
    out += _link(
        f"leg{i}_cylinder",
        _inertial(legs.cylinder_mass, (0, 0, legs.cylinder_com_fraction * l0), (i_cyl, i_cyl, a_cyl))
        + _cylinder_visual(legs.cylinder_radius, cylinder_length, cylinder_length / 2, "cylinder"),
    )
    limit = (
        f'    <axis xyz="0 0 1"/>\n    <limit lower="{_f(-legs.stroke)}" upper="{_f(legs.stroke)}" effort="{_f(legs.force_limit)}" '
        f'velocity="{_f(PRISMATIC_VELOCITY_LIMIT)}"/>\n    <dynamics damping="{_f(legs.damping)}"/>\n'
    )
    out += _joint(f"leg{i}_prismatic", "prismatic", f"leg{i}_cylinder", f"leg{i}_piston", _origin(), limit)
    i_pis, a_pis = leg_rod_inertia(legs.piston_mass, rod, legs.piston_radius)
    out += _link(
        f"leg{i}_piston",
        _inertial(legs.piston_mass, (0, 0, legs.piston_com_fraction * l0), (i_pis, i_pis, a_pis))
        + _cylinder_visual(legs.piston_radius, piston_length, l0 - piston_length / 2, "piston"),
    )
    out += _joint(f"leg{i}_tip_joint", "fixed", f"leg{i}_piston", f"leg{i}_tip", _origin((0, 0, l0)))
    out += _link(f"leg{i}_tip")
    return out


def urdf_string(params: StewartParameters) -> str:
    """The mechanism's URDF (see the module docstring for the tree, the closures and the visuals)."""
    vis = leg_visual(params)
    top, base = params.top, params.base
    floating = "    <!-- floating: configuration = world pose -->\n"
    out = '<?xml version="1.0"?>\n<!-- generated by `python -m model.urdf` from model.parameters defaults; do not edit -->\n'
    out += '<robot name="stewart_platform">\n'
    out += _MUJOCO_EXTENSION
    out += "".join(f'  <material name="{name}"><color rgba="{rgba}"/></material>\n' for name, rgba in MATERIALS)
    out += _link("world")
    out += _joint("base_joint", "floating", "world", "base", _origin(), floating)
    base_inertia, base_axial = base_plate_inertia(params)
    out += _link(
        "base",
        _inertial(BASE_MASS, (0, 0, -base.thickness / 2), (base_inertia, base_inertia, base_axial))
        + _cylinder_visual(plate_radius(base), base.thickness, -base.thickness / 2, "deck"),
    )
    for leg in range(6):
        out += _joint(f"base_anchor_{leg + 1}_joint", "fixed", "base", f"base_anchor_{leg + 1}", _origin(params.base_anchors[leg]))
        out += _link(f"base_anchor_{leg + 1}")
    for leg in range(6):
        out += _leg(params, leg, vis.cylinder_length, vis.piston_length)
    out += _joint("top_joint", "floating", "world", "top", _origin(), floating)
    out += _link(
        "top",
        _inertial(top.mass, (0, 0, 0), top.inertia) + _cylinder_visual(plate_radius(top), top.thickness, top.thickness / 2, "top"),
    )
    for leg in range(6):
        out += _joint(f"top_anchor_{leg + 1}_joint", "fixed", "top", f"top_anchor_{leg + 1}", _origin(params.top_anchors[leg]))
        out += _link(f"top_anchor_{leg + 1}")
    out += _CLOSURE_COMMENT
    for name, (tip, anchor) in zip(closure_names(), closure_frame_pairs(), strict=True):
        out += f'  <loop_closure name="{name}" type="spherical" frame1="{tip}" frame2="{anchor}"/>\n'
    out += "</robot>\n"
    return out


def write_urdf(params: StewartParameters | None = None, path: str | Path = DEFAULT_PATH) -> Path:
    """Write :func:`urdf_string` of ``params`` (default parameters if None) to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(urdf_string(params if params is not None else StewartParameters()))
    return path


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Write the Stewart platform URDF for the default parameters.")
    parser.add_argument("--output", "-o", type=Path, default=DEFAULT_PATH, help=f"output file (default {DEFAULT_PATH})")
    args = parser.parse_args(argv)
    print(f"wrote {write_urdf(path=args.output)}")


if __name__ == "__main__":
    main()
