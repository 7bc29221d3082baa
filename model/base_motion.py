"""Prescribed motion of the base (the ship deck): pose, twist and acceleration at time t.

The default is the paper's eq. (25), with ``w_p = sigma_p (t - start)``::

    p_d = [0, 0, 5 sin(w_p)] mm
    r_d = [0.125 sin(0.5 w_p), 0.25 sin(w_p), 0.1 sin(0.2 w_p)] rad   (Euler, R = Rz Ry Rx)

Its components have periods 5, 10 and 25 s at sigma_p = 0.4 pi: the motion repeats every
50 s. An optional C2 smoothstep envelope over ``ramp_time`` starts the waves without a
velocity jump (the constrained multibody base would otherwise see an impulse).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from model.kinematics import cross, euler_to_rot, rot_to_quat

__all__ = ["BaseKinematics", "BaseMotion", "PaperWaves", "StillBase", "TabulatedBaseMotion", "euler_rates_to_world"]

_EX, _EY, _EZ = np.eye(3)


@dataclass(frozen=True)
class BaseKinematics:
    """Base state at one instant; every vector in the world frame.

    p [m], q (scalar-first), v [m/s], omega [rad/s], a [m/s^2], alpha [rad/s^2].
    """

    p: np.ndarray
    q: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    a: np.ndarray
    alpha: np.ndarray

    @property
    def R(self) -> np.ndarray:
        from model.kinematics import quat_to_rot

        return quat_to_rot(self.q)


class BaseMotion(Protocol):
    """Anything that gives the base kinematics at time t [s]."""

    def __call__(self, t: float) -> BaseKinematics: ...


def euler_rates_to_world(r: np.ndarray, dr: np.ndarray, ddr: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rotation, world angular velocity and acceleration of ``R = Rz(g) Ry(b) Rx(a)``.

    omega = dg e_z + db Rz e_y + da Rz Ry e_x; alpha is its exact time derivative.
    """
    _, b, g = r
    da, db, dg = dr
    dda, ddb, ddg = ddr
    cg, sg, cb, sb = math.cos(g), math.sin(g), math.cos(b), math.sin(b)
    ey1 = np.array([-sg, cg, 0.0])  # Rz e_y
    ex2 = np.array([cg * cb, sg * cb, -sb])  # Rz Ry e_x
    w_z = dg * _EZ
    w_zy = w_z + db * ey1
    omega = w_zy + da * ex2
    alpha = ddg * _EZ + ddb * ey1 + db * cross(w_z, ey1) + dda * ex2 + da * cross(w_zy, ex2)
    return euler_to_rot(r), omega, alpha


def _smoothstep(x: float) -> tuple[float, float, float]:
    """C2 quintic 0 -> 1 on [0, 1] with its first two derivatives (w.r.t. x)."""
    if x <= 0.0:
        return 0.0, 0.0, 0.0
    if x >= 1.0:
        return 1.0, 0.0, 0.0
    s = x * x * x * (10 - 15 * x + 6 * x * x)
    ds = 30 * x * x * (1 - x) ** 2
    dds = 60 * x * (1 - x) * (1 - 2 * x)
    return s, ds, dds


@dataclass(frozen=True)
class PaperWaves:
    """Eq. (25) on the base, starting at ``start`` [s], optionally ramped in over ``ramp_time`` [s].

    Each of the six components is ``A_k env(t) sin(c_k sigma_p (t - start))``.
    ``translation_amplitude`` [m] and ``rotation_amplitude`` [rad] are (x, y, z) and
    (alpha, beta, gamma); ``*_ratio`` are the frequency multiples c_k of sigma_p.
    """

    sigma_p: float = 0.4 * math.pi
    translation_amplitude: tuple[float, float, float] = (0.0, 0.0, 0.005)
    translation_ratio: tuple[float, float, float] = (1.0, 1.0, 1.0)
    rotation_amplitude: tuple[float, float, float] = (0.125, 0.25, 0.1)
    rotation_ratio: tuple[float, float, float] = (0.5, 1.0, 0.2)
    start: float = 0.0
    ramp_time: float = 0.0
    position_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def _signals(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        amp = np.array(self.translation_amplitude + self.rotation_amplitude)
        w = self.sigma_p * np.array(self.translation_ratio + self.rotation_ratio)
        tau = t - self.start
        if tau <= 0.0:
            return np.zeros(6), np.zeros(6), np.zeros(6)
        if self.ramp_time > 0.0:
            e, de, dde = _smoothstep(tau / self.ramp_time)
            de, dde = de / self.ramp_time, dde / self.ramp_time**2
        else:
            e, de, dde = 1.0, 0.0, 0.0
        s, c = np.sin(w * tau), np.cos(w * tau)
        x = amp * e * s
        dx = amp * (de * s + e * w * c)
        ddx = amp * (dde * s + 2 * de * w * c - e * w * w * s)
        return x, dx, ddx

    def __call__(self, t: float) -> BaseKinematics:
        x, dx, ddx = self._signals(t)
        R, omega, alpha = euler_rates_to_world(x[3:], dx[3:], ddx[3:])
        return BaseKinematics(np.asarray(self.position_offset) + x[:3], rot_to_quat(R), dx[:3], omega, ddx[:3], alpha)


@dataclass(frozen=True)
class StillBase:
    """A base at rest at the origin (tests, calibration)."""

    def __call__(self, t: float) -> BaseKinematics:
        z = np.zeros(3)
        return BaseKinematics(z, np.array([1.0, 0.0, 0.0, 0.0]), z, z, z, z)


class TabulatedBaseMotion:
    """Base poses from a table: columns t [s], x y z [m], alpha beta gamma [rad].

    A C2 cubic spline gives velocities and accelerations; outside the table the pose is
    held at its end values. CSV files need a header row naming those seven columns.
    """

    COLUMNS = ("t", "x", "y", "z", "alpha", "beta", "gamma")

    def __init__(self, t: np.ndarray, poses: np.ndarray) -> None:
        from scipy.interpolate import CubicSpline

        t = np.asarray(t, dtype=float)
        poses = np.asarray(poses, dtype=float)
        if t.ndim != 1 or t.size < 4 or poses.shape != (t.size, 6):
            raise ValueError(f"base-motion table needs >= 4 rows of t and 6 pose columns, got t {t.shape}, poses {poses.shape}")
        if not np.all(np.isfinite(t)) or not np.all(np.isfinite(poses)):
            raise ValueError("base-motion table holds NaN or infinite values")
        if np.any(np.diff(t) <= 0):
            raise ValueError("base-motion table: column t must be strictly increasing")
        self._t0, self._t1 = t[0], t[-1]
        self._spline = CubicSpline(t, poses, axis=0)

    @classmethod
    def from_csv(cls, path: str | Path) -> TabulatedBaseMotion:
        path = Path(path)
        try:
            with path.open() as fh:
                header = [h.strip() for h in fh.readline().split(",")]
                data = np.loadtxt(fh, delimiter=",", ndmin=2)
        except (OSError, ValueError) as exc:
            raise ValueError(f"cannot read base-motion CSV {path}: {exc}") from None
        missing = [c for c in cls.COLUMNS if c not in header]
        if missing:
            raise ValueError(f"base-motion CSV {path}: missing column(s) {missing}; header is {header}")
        cols = [header.index(c) for c in cls.COLUMNS]
        try:
            return cls(data[:, cols[0]], data[:, cols[1:]])
        except ValueError as exc:
            raise ValueError(f"base-motion CSV {path}: {exc}") from None

    def __call__(self, t: float) -> BaseKinematics:
        tc = min(max(t, self._t0), self._t1)
        x = self._spline(tc)
        if tc != t:
            dx = ddx = np.zeros(6)
        else:
            dx, ddx = self._spline(tc, 1), self._spline(tc, 2)
        R, omega, alpha = euler_rates_to_world(x[3:], dx[3:], ddx[3:])
        return BaseKinematics(x[:3].copy(), rot_to_quat(R), dx[:3].copy(), omega, ddx[:3].copy(), alpha)
