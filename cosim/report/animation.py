"""Self-contained Meshcat HTML animation of a run: moving base, six legs, top platform.

:func:`write_animation` builds the scene from meshcat primitives sized from the
parameters, records one :class:`meshcat.animation.Animation` from the run's time series
and writes ``Visualizer.static_html()`` (three.js inlined, all scene data in ``data:``
URLs): the file plays offline in any browser. Making it needs meshcat's local zmq server
process (started and stopped here), not a browser.

Scene (viewer paths under ``/meshcat/stewart``)::

    base                 base plate, pose (p_B, q_B)          animated
    top                  top platform, pose (p_T, q_T)        animated
    legs/leg<i>/cylinder cylinder on the universal joint at B_i, along n_i      animated
    legs/leg<i>/piston   piston ending at the spherical joint T_i, along n_i    animated

Leg placement uses the leg vectors of eq. (5) (``L_i = R_T T_i + p_T - R_B B_i - p_B``).
The ``stewart`` node is shifted down by half the home height so that the viewer's orbit
centre (the origin, which three.js's OrbitControls always looks at) is the middle of the
mechanism; world coordinates inside it are the run's own.
"""

from __future__ import annotations

import contextlib
import io
import math
import numbers
import warnings
from pathlib import Path

import meshcat
import meshcat.geometry as g
import numpy as np
from meshcat.animation import Animation, AnimationClip, AnimationTrack

from model.kinematics import UNIT_QUATERNION_TOLERANCE, cross, quat_to_rot
from model.parameters import StewartParameters
from model.visuals import PLATE_MARGIN, LegVisual, leg_visual, plate_radius

__all__ = ["AnimationInputError", "frame_samples", "leg_poses", "warn_if_legs_show_a_gap", "write_animation"]

ROOT = "stewart"
_CAMERA = "/Cameras/default/rotated/<object>"
_CAMERA_ELEVATION = math.radians(22.0)
_CAMERA_AZIMUTH = math.radians(-40.0)
_CAMERA_FOV = 40.0  # [deg] vertical; meshcat's 75 deg distorts at the short distance a 0.4 m mechanism needs
_CAMERA_SPAN = 1.7  # vertical view span in mechanism diameters (0.6 m for the default 0.35 m base)
_QUAT_TOL = UNIT_QUATERNION_TOLERANCE

_COLOURS = {"base": 0x4A5A6A, "top": 0xD08030, "cylinder": 0x3070B0, "piston": 0xC8C8C8, "joint": 0x202020}


class AnimationInputError(ValueError):
    """Time series that cannot be animated (names the argument and the value)."""


def warn_if_legs_show_a_gap(params: StewartParameters, visual: LegVisual) -> None:
    """A UserWarning when the stroke is too long for the leg bodies to overlap at full extension (drawn with a gap)."""
    longest = float(np.max(params.home_leg_lengths + params.legs.stroke))
    if visual.overlap(longest) <= 0.0:
        warnings.warn(
            f"legs.stroke = {params.legs.stroke} m is too long for the leg visuals: cylinder and piston ({visual.cylinder_length:.4f} m "
            f"each) leave a gap above a leg length of {visual.gap_above:.4f} m (longest leg {longest:.4f} m)",
            stacklevel=3,
        )


def _rotation_y_to(n: np.ndarray) -> np.ndarray:
    """Scalar-first quaternions (N, 4) of the shortest rotations taking e_y (meshcat's cylinder axis) to unit vectors n (N, 3)."""
    e_y = np.array([0.0, 1.0, 0.0])
    w = 1.0 + n[:, 1]
    q = np.column_stack([w, cross(np.broadcast_to(e_y, n.shape), n)])
    flipped = w < 1e-9  # n = -e_y: any half turn about an axis normal to e_y
    q[flipped] = [0.0, 0.0, 0.0, 1.0]
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def leg_poses(
    params: StewartParameters, base_p: np.ndarray, base_q: np.ndarray, top_p: np.ndarray, top_q: np.ndarray, visual: LegVisual
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World poses of the leg bodies over a run of N frames.

    Returns ``(cylinder_centre, piston_centre, quat)`` of shapes (N, 6, 3), (N, 6, 3),
    (N, 6, 4) [m, scalar-first]: the cylinder's centre sits ``cylinder_length / 2`` from
    B_i along n_i, the piston's ``piston_length / 2`` before T_i; ``quat`` turns e_y onto n_i.
    """
    R_B = np.stack([quat_to_rot(q) for q in base_q])
    R_T = np.stack([quat_to_rot(q) for q in top_q])
    b = np.einsum("nij,kj->nki", R_B, params.base_anchors) + base_p[:, None, :]
    a = np.einsum("nij,kj->nki", R_T, params.top_anchors) + top_p[:, None, :]
    L = a - b  # eq. (5)
    n = L / np.linalg.norm(L, axis=2, keepdims=True)
    cylinder = b + 0.5 * visual.cylinder_length * n
    piston = a - 0.5 * visual.piston_length * n
    quat = _rotation_y_to(n.reshape(-1, 3)).reshape(n.shape[0], 6, 4)
    return cylinder, piston, quat


def _check_series(t: np.ndarray, **series: np.ndarray) -> dict[str, np.ndarray]:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 1:
        raise AnimationInputError(f"t must be a 1-D array of at least one time, got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        raise AnimationInputError(f"t holds NaN or infinite values (first at index {int(np.argmin(np.isfinite(t)))})")
    if np.any(np.diff(t) < 0):
        i = int(np.argmax(np.diff(t) < 0))
        raise AnimationInputError(f"t must be non-decreasing, but t[{i + 1}] = {t[i + 1]} < t[{i}] = {t[i]}")
    out = {}
    for name, value in series.items():
        width = 4 if name.endswith("_q") else 3
        arr = np.asarray(value, dtype=float)
        if arr.shape != (t.size, width):
            raise AnimationInputError(f"{name} must have shape ({t.size}, {width}) to match t, got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise AnimationInputError(f"{name} holds NaN or infinite values (first in row {int(np.argmin(np.isfinite(arr).all(axis=1)))})")
        if width == 4:
            norm = np.linalg.norm(arr, axis=1)
            bad = np.abs(norm - 1.0) > _QUAT_TOL
            if np.any(bad):
                i = int(np.argmax(bad))
                raise AnimationInputError(f"{name}[{i}] = {arr[i].tolist()} is not a unit quaternion (norm {norm[i]:.6g})")
            arr = arr / norm[:, None]
        out[name] = arr
    return out


def frame_samples(t: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """Integer clip frames ``round((t - t0) fps)`` and, per frame, the index of the sample nearest its time (subsampling to fps)."""
    x = (t - t[0]) * fps
    frames = np.rint(x).astype(np.int64)
    order = np.lexsort((np.abs(x - frames), frames))  # by frame, then by distance from the frame's instant
    first = np.concatenate([[True], np.diff(frames[order]) > 0])
    idx = order[first]
    return frames[idx], idx


def _js_quat(q: np.ndarray) -> np.ndarray:
    """three.js order [x, y, z, w] of scalar-first quaternions, sign-continuous so slerp between frames takes the short way."""
    q = q.copy()
    for k in range(1, q.shape[0]):
        if q[k] @ q[k - 1] < 0.0:
            q[k] = -q[k]
    return q[:, [1, 2, 3, 0]]


def _clip(frames: np.ndarray, position: np.ndarray, quat: np.ndarray, fps: float) -> AnimationClip:
    keys = frames.tolist()
    tracks = {
        "position": AnimationTrack("position", "vector3", list(keys), position.tolist()),
        "quaternion": AnimationTrack("quaternion", "quaternion", list(keys), _js_quat(quat).tolist()),
    }
    return AnimationClip(tracks=tracks, fps=fps)


def _build_scene(vis: meshcat.Visualizer, params: StewartParameters, visual: LegVisual) -> None:
    """Static geometry: plates (disks in their xy-plane), joint markers at the anchors, leg bodies along their y-axis."""
    root = vis[ROOT]
    z_mid = 0.5 * params.home_position[2]
    root.set_transform(_translation([0.0, 0.0, -z_mid]))
    to_xy = _rotation_x(math.pi / 2)  # meshcat's cylinder axis is y; a plate's is z
    # Joint balls: inside the plate on the far side (they must not poke through it nor past its rim), visible at the piston tips.
    r_joint = min(1.3 * params.legs.cylinder_radius, 0.9 * min(params.base.thickness, params.top.thickness), PLATE_MARGIN)
    for name, plate, anchors, side in (("base", params.base, params.base_anchors, -1.0), ("top", params.top, params.top_anchors, 1.0)):
        # The plates lie on the anchors' side away from the legs (base below its anchors, top above).
        node = root[name]
        node["plate"].set_object(g.Cylinder(plate.thickness, plate_radius(plate)), g.MeshLambertMaterial(color=_COLOURS[name]))
        node["plate"].set_transform(_translation([0.0, 0.0, side * 0.5 * plate.thickness]) @ to_xy)
        for i, anchor in enumerate(anchors):
            node[f"joint{i + 1}"].set_object(g.Sphere(r_joint), g.MeshLambertMaterial(color=_COLOURS["joint"]))
            node[f"joint{i + 1}"].set_transform(_translation(anchor))
    for i in range(6):
        leg = root["legs"][f"leg{i + 1}"]
        leg["cylinder"].set_object(
            g.Cylinder(visual.cylinder_length, params.legs.cylinder_radius), g.MeshLambertMaterial(color=_COLOURS["cylinder"])
        )
        leg["piston"].set_object(
            g.Cylinder(visual.piston_length, params.legs.piston_radius), g.MeshLambertMaterial(color=_COLOURS["piston"])
        )
    # meshcat's 0.5 m grid and axes dwarf a 0.4 m mechanism (a single grid line crosses the view): hide them.
    for hidden in ("/Axes", "/Grid"):
        vis[hidden].set_property("visible", False)


def _set_camera(vis: meshcat.Visualizer, params: StewartParameters) -> None:
    """Camera at a fixed elevation/azimuth looking at the orbit centre; the view spans ``_CAMERA_SPAN`` diameters vertically."""
    diameter = 2.0 * max(params.base.radius, params.top.radius, 0.5 * params.home_position[2])
    d = 0.5 * _CAMERA_SPAN * diameter / math.tan(math.radians(0.5 * _CAMERA_FOV))
    x = d * math.cos(_CAMERA_ELEVATION) * math.cos(_CAMERA_AZIMUTH)
    y = d * math.cos(_CAMERA_ELEVATION) * math.sin(_CAMERA_AZIMUTH)
    z = d * math.sin(_CAMERA_ELEVATION)
    # The camera node is rotated +90 deg about x (three.js is y-up): world (x, y, z) is local (x, z, -y).
    vis[_CAMERA].set_property("position", [x, z, -y])
    vis[_CAMERA].set_property("fov", _CAMERA_FOV)


def _translation(p: np.ndarray | list[float]) -> np.ndarray:
    M = np.eye(4)
    M[:3, 3] = p
    return M


def _rotation_x(angle: float) -> np.ndarray:
    M = np.eye(4)
    c, s = math.cos(angle), math.sin(angle)
    M[1:3, 1:3] = [[c, -s], [s, c]]
    return M


def write_animation(
    params: StewartParameters,
    t: np.ndarray,
    base_p: np.ndarray,
    base_q: np.ndarray,
    top_p: np.ndarray,
    top_q: np.ndarray,
    path: str | Path,
    fps: float = 30,
) -> Path:
    """Write a self-contained HTML animation of a run and return its path.

    t (N,) [s] non-decreasing; base_p, top_p (N, 3) [m] world positions; base_q, top_q
    (N, 4) scalar-first unit quaternions (renormalised within 1e-3 of unit norm). The
    clip time is ``t - t[0]``; samples are subsampled to ``fps`` frames per second (frame
    ``k`` takes the sample nearest ``t0 + k / fps``; sparser samples keep their own
    frames), three.js interpolates between frames. The file grows linearly with ``duration * fps`` (14 objects x 7 floats
    per frame, on top of meshcat's viewer code; sizes in cosim/RESULTS.md, "Speed"): pass a lower fps where size matters.
    """
    if not (isinstance(fps, numbers.Real) and math.isfinite(fps) and fps > 0):
        raise AnimationInputError(f"fps must be a positive finite number, got {fps!r}")
    series = _check_series(t, base_p=base_p, base_q=base_q, top_p=top_p, top_q=top_q)
    t = np.asarray(t, dtype=float)
    frames, idx = frame_samples(t, fps)
    s = {k: v[idx] for k, v in series.items()}
    visual = leg_visual(params)
    warn_if_legs_show_a_gap(params, visual)
    cylinder, piston, leg_q = leg_poses(params, s["base_p"], s["base_q"], s["top_p"], s["top_q"], visual)

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its (unused) web URL
        vis = meshcat.Visualizer()
    try:
        _build_scene(vis, params, visual)
        _set_camera(vis, params)
        anim = Animation(default_framerate=fps)
        root = vis[ROOT]
        anim.clips[root["base"].path] = _clip(frames, s["base_p"], s["base_q"], fps)
        anim.clips[root["top"].path] = _clip(frames, s["top_p"], s["top_q"], fps)
        for i in range(6):
            leg = root["legs"][f"leg{i + 1}"]
            anim.clips[leg["cylinder"].path] = _clip(frames, cylinder[:, i], leg_q[:, i], fps)
            anim.clips[leg["piston"].path] = _clip(frames, piston[:, i], leg_q[:, i], fps)
        # three.js loops LoopRepeat `repetitions` times; a large count plays "forever" (msgpack has no Infinity guarantee).
        vis.set_animation(anim, play=True, repetitions=10_000)
        path.write_text(vis.static_html(), encoding="utf-8")
    finally:
        _close(vis)
    return path


def _close(vis: meshcat.Visualizer) -> None:
    """Stop meshcat's zmq server process (``Visualizer.close`` in meshcat 0.3.2 calls a method that does not exist)."""
    window = vis.window
    window.zmq_socket.close(linger=0)
    proc = getattr(window, "server_proc", None)
    if proc is not None:
        proc.kill()
        proc.wait()
        for stream in (proc.stdout, proc.stderr):
            if stream is not None:
                stream.close()
