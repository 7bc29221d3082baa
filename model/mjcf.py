"""MJCF (MuJoCo) model of the Stewart platform, generated from :class:`model.parameters.StewartParameters`.

``python -m model.mjcf [--out PATH]`` writes ``urdf/stewart.xml`` for the default parameters (committed;
``tests/test_mjcf.py`` keeps it equal to what :func:`mjcf_string` returns and checks it against the
Pinocchio plant). Same bodies, frames, inertias and visuals as :func:`model.urdf.urdf_string`, plus what
URDF cannot say:

* **Loop closures**: one ``connect`` equality per leg, ``leg{i}_closure``, between the sites
  ``leg{i}_tip`` (piston) and ``top_anchor_{i}`` (top): a spherical joint, the pairs of
  :func:`model.urdf.closure_frame_pairs`. MuJoCo's constraints are soft: ``solref`` = (:data:`CLOSURE_TIMECONST`, 1)
  (critically damped, twice the timestep, the stiffest MuJoCo recommends) and ``solimp`` width ~0 at
  impedance :data:`CLOSURE_IMPEDANCE` (MuJoCo's maximum): a closure gives way by ~1e-4 of what it carries.
* **Actuators**: ``leg{i}_motor``, a ``motor`` (force = ctrl [N], gear 1, ctrl limited to
  ``legs.force_limit``) on the slide joint ``leg{i}_prismatic``, whose ``damping`` is ``legs.damping``
  (the plant's viscous ``-c dl/dt``). Joint value = leg extension ``l - l0`` as in the URDF. Joint ranges
  (stroke, universal-joint limits) are not enforced, as in the plant (which only counts end-stop hits).
* **Universal joints**: the two hinges ``leg{i}_u1`` (x) then ``leg{i}_u2`` (y) sit in the body
  ``leg{i}_cylinder`` (MuJoCo composes a body's joints in order: R = R_frame Rx(u1) Ry(u2), the URDF's
  chain); the URDF's massless ``leg{i}_cross`` link is not needed (MuJoCo rejects massless moving bodies).
* **Base (prescribed motion)**: ``base`` has a free joint ``base_joint`` with armature :func:`base_armature`
  on its six dofs, :data:`BASE_ARMATURE_RATIO` times the mechanism's mass, so the mechanism cannot push it measurably
  at any scale (its weight over the armature: ~3e-7 m/s^2). Drive it with
  :func:`drive_base` before every ``mj_step``: it writes the deck pose and twist into qpos/qvel and
  ``qfrc_applied = armature * qacc_desired``, so within the step the base moves with the prescribed
  acceleration (free joint: world linear acceleration, body-frame angular acceleration ``R^T alpha``).
  Undriven (e.g. in the viewer), the base stays where it is but slowly sinks under the mechanism's weight
  (~3e-7 m/s^2). qpos0 is the assembled home pose (base at the origin, top at ``home_position``, legs at zero).
* **Options**: gravity (0, 0, -``params.gravity``); timestep :data:`TIMESTEP`; integrator
  :data:`INTEGRATOR` (MuJoCo's fourth-order Runge-Kutta: the agreement test's trajectory is smooth);
  Newton solver, tolerance 1e-12, up to 100 iterations; contacts off (the geoms are visual only:
  ``contype = conaffinity = 0``). Payload: added to the top body (its full share, ``ramp_time`` ignored).

Open it in MuJoCo's viewer with ``python -m mujoco.viewer --mjcf=urdf/stewart.xml`` (undriven base:
the motors' ctrl sliders push the legs; ctrl 0 and the top falls).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

import numpy as np

from model.base_motion import BaseKinematics
from model.kinematics import skew
from model.parameters import StewartParameters
from model.payload import top_with_payload
from model.scale import platform_scale
from model.urdf import BASE_MASS, base_plate_inertia, closure_frame_pairs, closure_names, leg_frame, leg_rod_inertia
from model.visuals import MATERIALS, leg_visual, plate_radius

__all__ = [
    "BASE_ARMATURE_RATIO",
    "CLOSURE_IMPEDANCE",
    "CLOSURE_TIMECONST",
    "DEFAULT_PATH",
    "INTEGRATOR",
    "TIMESTEP",
    "base_armature",
    "drive_base",
    "mjcf_string",
    "write_mjcf",
]

DEFAULT_PATH = Path(__file__).resolve().parent.parent / "urdf" / "stewart.xml"
TIMESTEP = 5e-4
"""[s] MuJoCo timestep."""
INTEGRATOR = "RK4"
CLOSURE_TIMECONST = 2 * TIMESTEP
"""[s] solref time constant of the closures (MuJoCo advises at least two timesteps)."""
CLOSURE_IMPEDANCE = 0.9999
"""solimp impedance of the closures, at any violation (MuJoCo's mjMAXIMP: the stiffest soft constraint)."""
BASE_ARMATURE_RATIO = 3e7
"""the armature on the base's six dofs [kg, kg m^2] per kilogram of the mechanism (top, payload, legs): the deck is
infinitely heavier than the mechanism, on a bench hexapod as on a gangway."""


def base_armature(params: StewartParameters) -> float:
    """[kg, kg m^2] the base joint's armature: :data:`BASE_ARMATURE_RATIO` times the mechanism's mass, rounded to one
    significant figure (a readable number in the file)."""
    value = BASE_ARMATURE_RATIO * platform_scale(params).mass
    return float(f"{value:.0e}")


def _f(x: float) -> str:
    return repr(float(x)) if x != 0 else "0"


def _vec(v: Any) -> str:
    return " ".join(_f(x) for x in v)


def _xyaxes(R: np.ndarray) -> str:
    return _vec(np.concatenate([R[:, 0], R[:, 1]]))


def _cylinder(radius: float, length: float, z_centre: float, material: str) -> str:
    return f'<geom type="cylinder" size="{_f(radius)} {_f(length / 2)}" pos="0 0 {_f(z_centre)}" material="{material}"/>'


def _leg(params: StewartParameters, leg: int, cylinder_length: float, piston_length: float, indent: str) -> str:
    i = leg + 1
    legs = params.legs
    l0 = float(params.home_leg_lengths[leg])
    rod = legs.rod_length_fraction * l0
    i_cyl, a_cyl = leg_rod_inertia(legs.cylinder_mass, rod, legs.cylinder_radius)
    i_pis, a_pis = leg_rod_inertia(legs.piston_mass, rod, legs.piston_radius)
    tip, _ = closure_frame_pairs()[leg]
    s = indent
    return (
        f'{s}<body name="leg{i}_cylinder" pos="{_vec(params.base_anchors[leg])}" xyaxes="{_xyaxes(leg_frame(params, leg))}">\n'
        f'{s}  <joint name="leg{i}_u1" type="hinge" axis="1 0 0"/>\n'
        f'{s}  <joint name="leg{i}_u2" type="hinge" axis="0 1 0"/>\n'
        f'{s}  <inertial pos="0 0 {_f(legs.cylinder_com_fraction * l0)}" mass="{_f(legs.cylinder_mass)}" '
        f'diaginertia="{_vec((i_cyl, i_cyl, a_cyl))}"/>\n'
        f"{s}  {_cylinder(legs.cylinder_radius, cylinder_length, cylinder_length / 2, 'cylinder')}\n"
        f'{s}  <body name="leg{i}_piston">\n'
        f'{s}    <joint name="leg{i}_prismatic" type="slide" axis="0 0 1" damping="{_f(legs.damping)}"/>\n'
        f'{s}    <inertial pos="0 0 {_f(legs.piston_com_fraction * l0)}" mass="{_f(legs.piston_mass)}" '
        f'diaginertia="{_vec((i_pis, i_pis, a_pis))}"/>\n'
        f"{s}    {_cylinder(legs.piston_radius, piston_length, l0 - piston_length / 2, 'piston')}\n"
        f'{s}    <site name="{tip}" pos="0 0 {_f(l0)}"/>\n'
        f"{s}  </body>\n"
        f"{s}</body>\n"
    )


def _top_inertial(params: StewartParameters) -> str:
    """The top with the payload's full share, about the combined CoM (MuJoCo's ``fullinertia``: xx yy zz xy xz yz)."""
    body = top_with_payload(params, math.inf)
    S = skew(body.com)
    i_com = body.inertia + body.mass * S @ S  # parallel axes: from the top centre to the CoM
    full = (i_com[0, 0], i_com[1, 1], i_com[2, 2], i_com[0, 1], i_com[0, 2], i_com[1, 2])
    return f'<inertial pos="{_vec(body.com)}" mass="{_f(body.mass)}" fullinertia="{_vec(full)}"/>'


def mjcf_string(params: StewartParameters) -> str:
    """The mechanism's MJCF (see the module docstring: closures, actuators, base drive, options)."""
    vis = leg_visual(params)
    top, base, legs = params.top, params.base, params.legs
    base_inertia, base_axial = base_plate_inertia(params)
    out = "<!-- generated by `python -m model.mjcf` from model.parameters defaults; do not edit -->\n"
    out += '<mujoco model="stewart_platform">\n'
    out += '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>\n'
    out += (
        f'  <option timestep="{_f(TIMESTEP)}" gravity="0 0 {_f(-params.gravity)}" integrator="{INTEGRATOR}" '
        'solver="Newton" tolerance="1e-12" iterations="100">\n'
        '    <flag contact="disable"/>\n  </option>\n'
    )
    out += '  <default>\n    <geom contype="0" conaffinity="0"/>\n    <site size="0.004" rgba="0.9 0.1 0.1 1"/>\n  </default>\n'
    out += "  <asset>\n"
    for name, rgba in MATERIALS:
        out += f'    <material name="{name}" rgba="{rgba}"/>\n'
    out += "  </asset>\n  <worldbody>\n"
    out += '    <light pos="0 0 1.5" dir="0 0 -1" directional="true"/>\n'
    out += "    <!-- the deck: prescribed motion, drive with model.mjcf.drive_base (qpos, qvel, qfrc_applied = armature * qacc) -->\n"
    out += '    <body name="base">\n'
    out += f'      <joint name="base_joint" type="free" armature="{_f(base_armature(params))}"/>\n'
    diag = _vec((base_inertia, base_inertia, base_axial))
    out += f'      <inertial pos="0 0 {_f(-base.thickness / 2)}" mass="{_f(BASE_MASS)}" diaginertia="{diag}"/>\n'
    out += f"      {_cylinder(plate_radius(base), base.thickness, -base.thickness / 2, 'deck')}\n"
    for leg in range(6):
        out += f'      <site name="base_anchor_{leg + 1}" pos="{_vec(params.base_anchors[leg])}"/>\n'
    for leg in range(6):
        out += _leg(params, leg, vis.cylinder_length, vis.piston_length, "      ")
    out += "    </body>\n"
    out += f'    <body name="top" pos="{_vec(params.home_position)}">\n'
    out += '      <freejoint name="top_joint"/>\n'
    out += f"      {_top_inertial(params)}\n"
    out += f"      {_cylinder(plate_radius(top), top.thickness, top.thickness / 2, 'top')}\n"
    for leg, (_, anchor) in enumerate(closure_frame_pairs()):
        out += f'      <site name="{anchor}" pos="{_vec(params.top_anchors[leg])}"/>\n'
    out += "    </body>\n  </worldbody>\n"
    out += "  <equality>\n"
    solref, solimp = f"{_f(CLOSURE_TIMECONST)} 1", f"{_f(CLOSURE_IMPEDANCE)} {_f(CLOSURE_IMPEDANCE)} 0.001 0.5 2"
    for name, (tip, anchor) in zip(closure_names(), closure_frame_pairs(), strict=True):
        out += f'    <connect name="{name}" site1="{tip}" site2="{anchor}" solref="{solref}" solimp="{solimp}"/>\n'
    out += "  </equality>\n  <actuator>\n"
    limit = f"{_f(-legs.force_limit)} {_f(legs.force_limit)}"
    for i in range(1, 7):
        out += f'    <motor name="leg{i}_motor" joint="leg{i}_prismatic" gear="1" ctrlrange="{limit}"/>\n'
    out += "  </actuator>\n"
    out += "</mujoco>\n"
    return out


def drive_base(model: Any, data: Any, base: BaseKinematics) -> None:
    """Impose the deck state ``base`` (:class:`model.base_motion.BaseKinematics`, world frame) on the MJCF's base for
    the next ``mj_step``: qpos = (p, q), qvel = (v, R^T omega), ``qfrc_applied = armature * (a, R^T alpha)``.

    ``model``, ``data``: a ``mujoco.MjModel`` of :func:`mjcf_string` and its ``mujoco.MjData``. The legs ride along
    with the base (its children); the top follows through the closures.
    """
    import mujoco

    j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "base_joint")
    qa, va = model.jnt_qposadr[j], model.jnt_dofadr[j]
    R = base.R
    data.qpos[qa : qa + 3] = base.p
    data.qpos[qa + 3 : qa + 7] = base.q
    data.qvel[va : va + 3] = base.v
    data.qvel[va + 3 : va + 6] = R.T @ base.omega
    qacc = np.concatenate([base.a, R.T @ base.alpha])
    data.qfrc_applied[va : va + 6] = model.dof_armature[va : va + 6] * qacc


def write_mjcf(params: StewartParameters | None = None, path: str | Path = DEFAULT_PATH) -> Path:
    """Write :func:`mjcf_string` of ``params`` (default parameters if None) to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(mjcf_string(params if params is not None else StewartParameters()))
    return path


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Write the Stewart platform MJCF (MuJoCo) for the default parameters.")
    parser.add_argument("--out", "-o", type=Path, default=DEFAULT_PATH, help=f"output file (default {DEFAULT_PATH})")
    args = parser.parse_args(argv)
    print(f"wrote {write_mjcf(path=args.out)}")


if __name__ == "__main__":
    main()
