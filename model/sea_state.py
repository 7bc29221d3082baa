"""An irregular sea on the deck: ``python -m model.sea_state [--seed N] [--out PATH] [...]``.

A record of base poses (the CSV that a scenario's ``base_motion: {type: csv}`` reads: columns
t, x, y, z, alpha, beta, gamma in s, m, rad) made of three parts:

1. **Wave elevation**: a JONSWAP spectrum (DNV-RP-C205, "Environmental conditions and
   environmental loads", sec. 3.5.5; Hasselmann et al. 1973, "Measurements of wind-wave growth
   and swell decay during the Joint North Sea Wave Project (JONSWAP)")::

       S(w) = A_g 5/16 Hs^2 wp^4 w^-5 exp(-5/4 (w/wp)^-4) g^exp(-(w - wp)^2 / (2 s^2 wp^2))

   with wp = 2 pi / Tp, peak enhancement g = 3.3 (the North Sea mean), s = 0.07 for w <= wp and
   0.09 above. DNV's A_g = 1 - 0.287 ln(g) is a closed-form approximation of the normalisation
   that makes the zeroth moment m0 = Hs^2 / 16; here the normalisation is computed exactly
   (numerical integral of the shape), so m0 = Hs^2 / 16 holds to quadrature accuracy
   (A_g is within ~1 % of it for g = 3.3). The elevation is a sum of ``components`` cosines on an
   even frequency grid over [0.4 wp, 5 wp] (amplitudes sqrt(2 S(w) dw), random phases from a
   ``numpy.random.Generator`` seeded with ``seed``; the grid spacing makes the sum repeat only
   after 2 pi / dw, far longer than a record).

2. **A ship-like response** (a model, not a real ship: zero forward speed, so the encounter
   frequency is the wave frequency; deep water, wave number k = w^2 / g; waves from
   ``heading_deg`` relative to the bow, 180 = head seas). Each degree of freedom is a
   second-order low-pass ``wn^2 / (wn^2 - w^2 + 2 i z wn w)`` of its excitation:

   =======  =====================================  ==========  =========
   DOF      excitation (complex, per unit elev.)    period Tn   damping z
   =======  =====================================  ==========  =========
   heave z  translation_scale                       6 s         0.25
   roll     i k sin(heading)     (wave slope)       10 s        0.05
   pitch    -0.3 i k cos(heading)                   6 s         0.25
   yaw      0.1 i k sin(2 heading)                  6 s         0.5
   =======  =====================================  ==========  =========

   Long waves are followed (the deck heaves with the surface and tilts with its slope); waves
   shorter than the natural periods are filtered out; roll, lightly damped, rings near its
   natural period, which is what a ship on a quartering sea (heading 135 deg) does. Pitch gets
   0.3 of the slope (a hull about as long as the waves averages the slope along it), yaw a small
   share. Heave keeps only ``translation_scale`` (default 0.002) of the ship's: a ship heaves
   metres, which no lab-scale stroke compensates; like eq. (25) (5 mm of heave beside 0.1-0.25 rad
   of tilt) the record is about attitude with a small heave (about 10 mm peak after the scaling
   below). Surge and sway are left at zero (the main job has no horizontal deck motion either).

3. **Envelope and scaling**: quiet for the first ``start`` seconds (the payload settles, as in
   the main job), ramped in over ``ramp_time`` with the quintic C2 smoothstep of
   :mod:`model.base_motion`, then the whole record is scaled by one factor so that, with the top
   held at its home pose (``params.home_position``, level), the largest leg excursion
   ``max_t max_i |l_i(t) - l0_i|`` over the record is ``max_excursion`` (45 mm by default, of the
   60 mm stroke). The scaling maps a full-size ship motion onto a lab-scale rig; after it, Hs only
   sets the spectrum the record was drawn from (the response is linear in it), Tp, gamma, the
   heading and the ship's responses set its shape.

Sampled every ``dt`` = 0.05 s: at the highest grid frequency (5 wp, about 4 rad/s at Tp = 8 s)
that is 30 samples a period, ample for the scenario's cubic spline.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from model.base_motion import TabulatedBaseMotion, smoothstep
from model.parameters import StewartParameters

__all__ = [
    "SHIP",
    "SeaRecord",
    "SeaStateError",
    "ShipDof",
    "irregular_sea",
    "jonswap",
    "leg_excursion",
    "main",
    "sea_state_motion",
    "write_csv",
]

GRAVITY = 9.81  # [m/s^2] sea water waves (deep-water dispersion w^2 = g k); the platform's own g is params.gravity


class SeaStateError(ValueError):
    """Arguments that cannot describe a sea state or a record (names the argument and the value)."""


@dataclass(frozen=True)
class ShipDof:
    """One deck degree of freedom: excitation ``gain * (i k)^slope * heading factor``, then a second-order low-pass."""

    column: str  # CSV column (z, alpha, beta, gamma)
    natural_period: float  # [s]
    damping_ratio: float
    slope: bool  # excited by the wave slope (i k eta) rather than the elevation
    gain: float
    heading: str  # "one", "sin", "-cos", "sin2"


SHIP: tuple[ShipDof, ...] = (
    ShipDof("z", 6.0, 0.25, slope=False, gain=1.0, heading="one"),
    ShipDof("alpha", 10.0, 0.05, slope=True, gain=1.0, heading="sin"),
    ShipDof("beta", 6.0, 0.25, slope=True, gain=0.3, heading="-cos"),
    ShipDof("gamma", 6.0, 0.5, slope=True, gain=0.1, heading="sin2"),
)
"""The ship-like response model (module docstring table)."""

COLUMNS = ("t", "x", "y", "z", "alpha", "beta", "gamma")


@dataclass(frozen=True)
class SeaRecord:
    """A generated record: times ``t`` [s], poses (n x 6: x y z [m], alpha beta gamma [rad]) and the factor applied."""

    t: np.ndarray
    poses: np.ndarray
    scale: float
    max_excursion: float  # [m] achieved, with the top held at home


# ---- the spectrum ------------------------------------------------------------------------------
def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise SeaStateError(f"{name} = {value!r}: must be a positive finite number")
    return value


def _shape(x: np.ndarray | float, gamma: float) -> np.ndarray:
    """JONSWAP shape at x = w / wp, without the constant factors."""
    x = np.asarray(x, dtype=float)
    out = np.zeros_like(x)
    pos = x > 0
    xp = x[pos]
    sigma = np.where(xp <= 1.0, 0.07, 0.09)
    out[pos] = xp**-5 * np.exp(-1.25 * xp**-4) * gamma ** np.exp(-((xp - 1.0) ** 2) / (2.0 * sigma**2))
    return out


@lru_cache(maxsize=16)
def _shape_integral(gamma: float) -> float:
    """The integral of :func:`_shape` over x in (0, inf) (split at the peak, where sigma changes)."""
    from scipy.integrate import quad

    f = lambda x: float(_shape(np.array([x]), gamma)[0])  # noqa: E731
    lo = quad(f, 0.0, 1.0, limit=200, epsabs=0.0, epsrel=1e-12)[0]
    hi = quad(f, 1.0, np.inf, limit=200, epsabs=0.0, epsrel=1e-12)[0]
    return lo + hi


def jonswap(omega: np.ndarray | float, hs: float, tp: float, gamma: float = 3.3) -> np.ndarray:
    """[m^2 s / rad] JONSWAP spectral density S(omega) at ``omega`` [rad/s]; m0 = Hs^2 / 16, peak at 2 pi / Tp."""
    hs, tp, gamma = _positive("hs", hs), _positive("tp", tp), _positive("gamma", gamma)
    if gamma < 1.0:
        raise SeaStateError(f"gamma = {gamma!r}: the peak enhancement factor must be >= 1 (1 = Pierson-Moskowitz)")
    wp = 2.0 * math.pi / tp
    # S(w) dw = Hs^2/16 shape(x) dx / integral(shape), x = w / wp
    return hs**2 / 16.0 * _shape(np.asarray(omega, dtype=float) / wp, gamma) / (_shape_integral(gamma) * wp)


# ---- the deck record ---------------------------------------------------------------------------
def _heading_factor(kind: str, mu: float) -> float:
    return {"one": 1.0, "sin": math.sin(mu), "-cos": -math.cos(mu), "sin2": math.sin(2.0 * mu)}[kind]


def _rotations(euler: np.ndarray) -> np.ndarray:
    """(n, 3, 3) R = Rz(gamma) Ry(beta) Rx(alpha) (``model.kinematics.euler_to_rot``, vectorised)."""
    a, b, c = euler.T
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    R = np.empty((euler.shape[0], 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 0, 2] = cc * cb, cc * sb * sa - sc * ca, cc * sb * ca + sc * sa
    R[:, 1, 0], R[:, 1, 1], R[:, 1, 2] = sc * cb, sc * sb * sa + cc * ca, sc * sb * ca - cc * sa
    R[:, 2, 0], R[:, 2, 1], R[:, 2, 2] = -sb, cb * sa, cb * ca
    return R


def leg_excursion(params: StewartParameters, poses: np.ndarray) -> float:
    """[m] ``max_t max_i |l_i - l0_i|`` with the top held at home (level) on the base poses (n x 6).

    The same leg lengths as ``model.kinematics.leg_lengths(params, home, identity, p_B, rot_to_quat(euler_to_rot(r_B)))``
    (eq. 5), vectorised over the samples (tests/test_sea_state.py checks the two agree).
    """
    poses = np.asarray(poses, dtype=float).reshape(-1, 6)
    top = params.top_anchors + np.asarray(params.home_position)  # (6, 3) world, top level at home
    base = np.einsum("nij,kj->nki", _rotations(poses[:, 3:]), params.base_anchors) + poses[:, None, :3]
    lengths = np.linalg.norm(top[None] - base, axis=2)
    return float(np.max(np.abs(lengths - params.home_leg_lengths[None]))) if len(poses) else 0.0


def _scale_to(params: StewartParameters, poses: np.ndarray, target: float) -> float:
    """The factor s with ``leg_excursion(s poses) = target`` (bracketed root; the excursion grows with s)."""
    from scipy.optimize import brentq

    base = leg_excursion(params, poses)
    if base <= 0.0:
        raise SeaStateError("the record has no motion to scale (all poses zero)")
    f = lambda s: leg_excursion(params, s * poses) - target  # noqa: E731
    lo = hi = target / base  # exact for a linear excursion; bracket around it
    while f(lo) > 0:
        lo /= 1.5
    while f(hi) < 0:
        hi *= 1.5
        if hi * base > 10.0:  # far past any reachable pose
            raise SeaStateError(f"max_excursion = {target!r} m: no scaling of the record reaches it")
    return float(brentq(f, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200))


def irregular_sea(
    seed: int = 1,
    *,
    hs: float = 2.5,
    tp: float = 8.0,
    gamma: float = 3.3,
    heading_deg: float = 135.0,
    duration: float = 170.0,
    dt: float = 0.05,
    start: float = 40.0,
    ramp_time: float = 5.0,
    max_excursion: float = 0.045,
    translation_scale: float = 0.002,
    components: int = 600,
    params: StewartParameters | None = None,
) -> SeaRecord:
    """A deck record on a JONSWAP sea through :data:`SHIP`, scaled to ``max_excursion`` [m] (module docstring)."""
    hs, tp, gamma = _positive("hs", hs), _positive("tp", tp), _positive("gamma", gamma)
    duration, dt, max_excursion = _positive("duration", duration), _positive("dt", dt), _positive("max_excursion", max_excursion)
    translation_scale = _positive("translation_scale", translation_scale)
    if gamma < 1.0:
        raise SeaStateError(f"gamma = {gamma!r}: the peak enhancement factor must be >= 1 (1 = Pierson-Moskowitz)")
    if not (math.isfinite(start) and start >= 0):
        raise SeaStateError(f"start = {start!r}: must be >= 0")
    if not (math.isfinite(ramp_time) and ramp_time >= 0):
        raise SeaStateError(f"ramp_time = {ramp_time!r}: must be >= 0")
    if start + ramp_time >= duration:
        raise SeaStateError(f"start + ramp_time = {start + ramp_time!r} s: must end before duration = {duration!r} s")
    if not math.isfinite(heading_deg):
        raise SeaStateError(f"heading_deg = {heading_deg!r}: must be finite")
    if isinstance(components, bool) or int(components) != components or components < 10:
        raise SeaStateError(f"components = {components!r}: must be an integer >= 10")
    n = duration / dt
    if abs(n - round(n)) > 1e-9 * n:
        raise SeaStateError(f"duration = {duration!r} s: must be a whole number of dt = {dt!r} s")
    if isinstance(seed, bool) or int(seed) != seed or seed < 0:
        raise SeaStateError(f"seed = {seed!r}: must be a non-negative integer")
    params = params or StewartParameters()

    wp = 2.0 * math.pi / tp
    edges = np.linspace(0.4 * wp, 5.0 * wp, int(components) + 1)
    omega = 0.5 * (edges[1:] + edges[:-1])
    amplitude = np.sqrt(2.0 * jonswap(omega, hs, tp, gamma) * np.diff(edges))
    phase = np.random.default_rng(int(seed)).uniform(0.0, 2.0 * math.pi, omega.size)

    t = np.arange(round(n) + 1) * dt
    mu = math.radians(heading_deg)
    k = omega**2 / GRAVITY
    carrier = np.exp(1j * (np.outer(t - start, omega) + phase[None, :]))  # (n_t, n_w): unit elevation components
    poses = np.zeros((t.size, 6))
    for dof in SHIP:
        wn = 2.0 * math.pi / dof.natural_period
        H = wn**2 / (wn**2 - omega**2 + 2j * dof.damping_ratio * wn * omega)
        excitation = dof.gain * _heading_factor(dof.heading, mu) * (1j * k if dof.slope else 1.0)
        share = translation_scale if dof.column in ("x", "y", "z") else 1.0
        poses[:, COLUMNS.index(dof.column) - 1] = share * np.real(carrier @ (amplitude * excitation * H))
    envelope = smoothstep(np.clip((t - start) / ramp_time, 0.0, 1.0))[0] if ramp_time > 0 else (t >= start).astype(float)
    poses *= envelope[:, None]
    scale = _scale_to(params, poses, max_excursion)
    poses *= scale
    return SeaRecord(t=t, poses=poses, scale=scale, max_excursion=leg_excursion(params, poses))


def sea_state_motion(seed: int = 1, *, duration: float = 170.0, dt: float = 0.05, **options: Any) -> TabulatedBaseMotion:
    """A scenario's ``base_motion: {type: sea_state}``: :func:`irregular_sea` over at least ``duration`` [s], splined.

    The record is made a whole number of ``dt`` long and one sample past ``duration``, so that the spline's last
    interval is no shorter than the others (``options`` are :func:`irregular_sea`'s keywords).
    """
    duration = _positive("duration", duration)
    record = irregular_sea(seed, duration=(math.ceil(duration / dt + 1e-9) + 1) * dt, dt=dt, **options)
    return TabulatedBaseMotion(record.t, record.poses)


def write_csv(record: SeaRecord, path: str | Path) -> Path:
    """The record as the CSV ``model.base_motion.TabulatedBaseMotion.from_csv`` reads (header t,x,y,z,alpha,beta,gamma)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = np.column_stack([record.t, record.poses]) + 0.0  # + 0.0: no "-0" in the quiet part
    np.savetxt(path, data, delimiter=",", header=",".join(COLUMNS), comments="", fmt="%.12g")
    return path


# ---- command line ------------------------------------------------------------------------------
def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m model.sea_state", description="Write an irregular-sea deck record (CSV) for a scenario.")
    p.add_argument("--seed", type=int, default=1, help="random phases (numpy Generator seed; default 1)")
    p.add_argument("--out", type=Path, default=Path("irregular_sea.csv"), help="CSV to write (default irregular_sea.csv)")
    p.add_argument("--hs", type=float, default=2.5, help="[m] significant wave height (default 2.5)")
    p.add_argument("--tp", type=float, default=8.0, help="[s] peak period (default 8)")
    p.add_argument("--gamma", type=float, default=3.3, help="JONSWAP peak enhancement factor (default 3.3)")
    p.add_argument("--heading", type=float, default=135.0, help="[deg] wave direction relative to the bow, 180 = head seas (default 135)")
    p.add_argument("--duration", type=float, default=170.0, help="[s] record length (default 170)")
    p.add_argument("--dt", type=float, default=0.05, help="[s] sample step (default 0.05)")
    p.add_argument("--start", type=float, default=40.0, help="[s] quiet until then (default 40)")
    p.add_argument("--ramp-time", type=float, default=5.0, help="[s] smooth ramp-in after start (default 5)")
    p.add_argument("--max-excursion", type=float, default=0.045, help="[m] largest leg excursion with the top at home (default 0.045)")
    p.add_argument(
        "--translation-scale", type=float, default=0.002, help="share of the ship's heave kept before the common scaling (default 0.002)"
    )
    p.add_argument("--components", type=int, default=600, help="number of wave components (default 600)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        record = irregular_sea(
            args.seed,
            hs=args.hs,
            tp=args.tp,
            gamma=args.gamma,
            heading_deg=args.heading,
            duration=args.duration,
            dt=args.dt,
            start=args.start,
            ramp_time=args.ramp_time,
            max_excursion=args.max_excursion,
            translation_scale=args.translation_scale,
            components=args.components,
        )
    except SeaStateError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    path = write_csv(record, args.out)
    peak = np.max(np.abs(record.poses), axis=0)
    print(
        f"{path}: {record.t.size} rows, {record.t[-1]:.2f} s; scale {record.scale:.6g}, largest leg excursion "
        f"{record.max_excursion * 1e3:.3f} mm; peak heave {peak[2] * 1e3:.2f} mm, roll {peak[3]:.4f} rad, "
        f"pitch {peak[4]:.4f} rad, yaw {peak[5]:.4f} rad"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
