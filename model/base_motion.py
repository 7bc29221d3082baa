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
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from types import ModuleType
from typing import Any, Protocol, TypeVar, overload

import numpy as np

from model.kinematics import quat_to_rot

__all__ = ["BaseKinematics", "BaseMotion", "PaperWaves", "StillBase", "TabulatedBaseMotion", "sample", "smoothstep"]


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

    @cached_property
    def R(self) -> np.ndarray:
        """Rotation matrix of q (computed once per instance: the plants ask for it several times)."""
        return quat_to_rot(self.q)


class BaseMotion(Protocol):
    """Anything that gives the base kinematics at time t [s].

    A motion may also offer ``sample(times) -> rows`` (n x 19: p, q, v, omega, a, alpha, world frame, as
    :func:`sample`), the same values for many instants in one vectorised call; the plants then batch their nodes.
    """

    def __call__(self, t: float) -> BaseKinematics: ...


def sample(motion: BaseMotion, times: np.ndarray) -> np.ndarray:
    """Rows ``[p, q, v, omega, a, alpha]`` (n x 19) of ``motion`` at ``times``.

    Its own ``sample`` if it has one, else one call per instant.
    """
    times = np.asarray(times, dtype=float)
    vectorised = getattr(motion, "sample", None)
    if vectorised is not None:
        return vectorised(times)
    rows = np.empty((times.size, 19))
    for row, t in zip(rows, times.tolist(), strict=True):
        b = motion(t)
        row[:] = np.concatenate((b.p, b.q, b.v, b.omega, b.a, b.alpha))
    return rows


_Vec = tuple[float, float, float]
_Rows = tuple[np.ndarray, ...]  # the components, one array of instants each


@overload
def _euler_kinematics(
    r: tuple[float, ...], dr: tuple[float, ...], ddr: tuple[float, ...], xp: ModuleType = ...
) -> tuple[tuple[float, float, float, float], _Vec, _Vec]: ...
@overload
def _euler_kinematics(r: np.ndarray, dr: np.ndarray, ddr: np.ndarray, xp: ModuleType = ...) -> tuple[_Rows, _Rows, _Rows]: ...
def _euler_kinematics(
    r: tuple[float, ...] | np.ndarray, dr: tuple[float, ...] | np.ndarray, ddr: tuple[float, ...] | np.ndarray, xp: ModuleType = math
) -> tuple[tuple[Any, ...], tuple[Any, ...], tuple[Any, ...]]:
    """Euler angles ``R = Rz(g) Ry(b) Rx(a)`` and their rates to (scalar-first q with eta >= 0, world omega, world alpha).

    The quaternion is the closed form of ``qz(g) qy(b) qx(a)``; omega = dg e_z + db Rz e_y + da Rz Ry e_x and
    alpha its exact time derivative (written out per component: numpy's per-call cost dominates at this size).
    Plain floats with ``xp = math``; arrays of instants (each component a 1-D array) with ``xp = numpy``.
    """
    a, b, g = r
    da, db, dg = dr
    dda, ddb, ddg = ddr
    cg, sg, cb, sb = xp.cos(g), xp.sin(g), xp.cos(b), xp.sin(b)
    ch, sh = xp.cos(0.5 * a), xp.sin(0.5 * a)
    cbh, sbh, cgh, sgh = xp.cos(0.5 * b), xp.sin(0.5 * b), xp.cos(0.5 * g), xp.sin(0.5 * g)
    q = (ch * cbh * cgh + sh * sbh * sgh, sh * cbh * cgh - ch * sbh * sgh, ch * sbh * cgh + sh * cbh * sgh, ch * cbh * sgh - sh * sbh * cgh)
    sign = xp.copysign(1.0, q[0])  # the hemisphere eta >= 0
    q = (sign * q[0], sign * q[1], sign * q[2], sign * q[3])
    # ey1 = Rz e_y = (-sg, cg, 0), ex2 = Rz Ry e_x = (cg cb, sg cb, -sb); w_z = dg e_z, w_zy = w_z + db ey1
    e1x, e1y = -sg, cg
    e2x, e2y, e2z = cg * cb, sg * cb, -sb
    wx, wy, wz = db * e1x, db * e1y, dg  # w_zy
    omega = (wx + da * e2x, wy + da * e2y, wz + da * e2z)
    # alpha = ddg e_z + ddb ey1 + db (w_z x ey1) + dda ex2 + da (w_zy x ex2); w_z x ey1 = dg (-e1y, e1x, 0)
    alpha = (
        ddb * e1x - db * dg * e1y + dda * e2x + da * (wy * e2z - wz * e2y),
        ddb * e1y + db * dg * e1x + dda * e2y + da * (wz * e2x - wx * e2z),
        ddg + dda * e2z + da * (wx * e2y - wy * e2x),
    )
    return q, omega, alpha


def _kinematics(
    p: tuple[float, ...], r: tuple[float, ...], dp: tuple[float, ...], dr: tuple[float, ...], ddp: tuple[float, ...], ddr: tuple[float, ...]
) -> BaseKinematics:
    """BaseKinematics from position and Euler angles with their first two derivatives (plain floats in, three each)."""
    q, omega, alpha = _euler_kinematics(r, dr, ddr)
    # one array, six views: a single numpy construction instead of six
    x = np.array((*p, *q, *dp, *omega, *ddp, *alpha))
    return BaseKinematics(x[0:3], x[3:7], x[7:10], x[10:13], x[13:16], x[16:19])


_F = TypeVar("_F", float, np.ndarray)


def smoothstep(x: _F) -> tuple[_F, _F, _F]:
    """The C2 quintic ``s = 10 x^3 - 15 x^4 + 6 x^5`` (0 -> 1 on [0, 1]) with ds/dx and d2s/dx2, for ``x`` already clipped
    to [0, 1] (a float or an array: plain arithmetic, no clipping, so the plants' per-node scalar path stays cheap).
    Value, slope and curvature are 0 at x = 0 and (1, 0, 0) at x = 1, so a clipped ramp is C2 everywhere."""
    s = x * x * x * (10 - 15 * x + 6 * x * x)
    ds = 30 * x * x * (1 - x) ** 2
    dds = 60 * x * (1 - x) * (1 - 2 * x)
    return s, ds, dds


@dataclass(frozen=True)
class PaperWaves:
    """Eq. (25) on the base, starting at ``start`` [s], optionally ramped in over ``ramp_time`` [s].

    Each of the six components is ``A_k env(t) sin(c_k sigma_p (t - start))``.
    ``translation_amplitude`` [m] and ``rotation_amplitude`` [rad] are (x, y, z) and
    (alpha, beta, gamma); ``*_ratio`` are the frequency multiples c_k of sigma_p. ``frequency_drift = (k_start, k_end)``
    scales every frequency linearly from k_start to k_end over ``drift_time`` [s] after ``start`` (a ship changing
    heading), the phase integrated: ``c_k sigma_p (k_start tau + (k_end - k_start) tau^2 / (2 drift_time))``; the
    default (1, 1) is eq. (25) bit for bit. ``tones`` adds components beyond eq. (25): ``(axis, A, c)`` with axis 0-5 in the
    order x y z alpha beta gamma, ``A`` [m or rad], ``c`` the multiple of sigma_p (drifting with the others), for a
    disturbance away from the sea's lines such as a vessel's machinery heave.
    Evaluated in plain floats: the plants call it at every Runge-Kutta node, where numpy's per-call overhead dominates.
    """

    sigma_p: float = 0.4 * math.pi
    translation_amplitude: tuple[float, float, float] = (0.0, 0.0, 0.005)
    translation_ratio: tuple[float, float, float] = (1.0, 1.0, 1.0)
    rotation_amplitude: tuple[float, float, float] = (0.125, 0.25, 0.1)
    rotation_ratio: tuple[float, float, float] = (0.5, 1.0, 0.2)
    start: float = 0.0
    ramp_time: float = 0.0
    position_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    frequency_drift: tuple[float, float] = (1.0, 1.0)
    drift_time: float = 1.0
    tones: tuple[tuple[int, float, float], ...] = ()
    _components: tuple[tuple[float, float], ...] = field(init=False, repr=False, compare=False)
    _drift: tuple[float, float] = field(init=False, repr=False, compare=False)
    _tones: tuple[tuple[int, float, float], ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        k_start, k_end = (float(k) for k in self.frequency_drift)
        if not (k_start > 0 and k_end > 0 and math.isfinite(k_start + k_end) and self.drift_time > 0):
            raise ValueError(f"frequency_drift = {self.frequency_drift}: needs positive factors and drift_time > 0, got {self.drift_time}")
        object.__setattr__(self, "_drift", (k_start, (k_end - k_start) / self.drift_time))
        amp = (*self.translation_amplitude, *self.rotation_amplitude)
        ratio = (*self.translation_ratio, *self.rotation_ratio)
        object.__setattr__(self, "_components", tuple((float(A), float(self.sigma_p * c)) for A, c in zip(amp, ratio, strict=True)))
        for axis, A, c in self.tones:
            if axis not in range(6) or not (math.isfinite(A) and math.isfinite(c) and c > 0):
                raise ValueError(f"tone ({axis}, {A}, {c}): needs an axis 0-5, a finite amplitude and a positive frequency ratio")
        object.__setattr__(self, "_tones", tuple((int(i), float(A), float(self.sigma_p * c)) for i, A, c in self.tones))

    def _signals(self, t: float) -> tuple[list[float], list[float], list[float]]:
        """The six components (x y z alpha beta gamma) and their first two time derivatives."""
        tau = t - self.start
        if tau <= 0.0:
            return [0.0] * 6, [0.0] * 6, [0.0] * 6
        if self.ramp_time > 0.0:
            e, de, dde = smoothstep(min(tau / self.ramp_time, 1.0))  # tau > 0 here
            de, dde = de / self.ramp_time, dde / self.ramp_time**2
        else:
            e, de, dde = 1.0, 0.0, 0.0
        k0, rate = self._drift
        scale, dscale = k0 * tau + 0.5 * rate * tau * tau, k0 + rate * tau  # the phase's time scale and its rate
        x, dx, ddx = [], [], []
        for A, w in self._components:
            wt, wd, wdd = w * scale, w * dscale, w * rate  # phase w scale(tau) and its two derivatives
            s, c = math.sin(wt), math.cos(wt)
            x.append(A * e * s)
            dx.append(A * (de * s + e * wd * c))
            ddx.append(A * (dde * s + 2 * de * wd * c + e * (wdd * c - wd * wd * s)))
        for i, A, w in self._tones:
            wt, wd, wdd = w * scale, w * dscale, w * rate
            s, c = math.sin(wt), math.cos(wt)
            x[i] += A * e * s
            dx[i] += A * (de * s + e * wd * c)
            ddx[i] += A * (dde * s + 2 * de * wd * c + e * (wdd * c - wd * wd * s))
        return x, dx, ddx

    def __call__(self, t: float) -> BaseKinematics:
        x, dx, ddx = self._signals(float(t))
        o = self.position_offset
        p = (o[0] + x[0], o[1] + x[1], o[2] + x[2])
        return _kinematics(p, tuple(x[3:]), tuple(dx[:3]), tuple(dx[3:]), tuple(ddx[:3]), tuple(ddx[3:]))

    def sample(self, times: np.ndarray) -> np.ndarray:
        """:meth:`__call__` at many instants in one vectorised evaluation: rows [p, q, v, omega, a, alpha] (n x 19)."""
        tau = np.asarray(times, dtype=float) - self.start
        de: np.ndarray | float  # the envelope's rates: arrays over the ramp, 0.0 without one
        dde: np.ndarray | float
        if self.ramp_time > 0.0:
            e, de, dde = smoothstep(np.clip(tau / self.ramp_time, 0.0, 1.0))
            de, dde = de / self.ramp_time, dde / self.ramp_time**2
        else:
            e, de, dde = (tau > 0.0).astype(float), 0.0, 0.0
        A, w = np.array(self._components).T[:, :, None]
        k0, rate = self._drift
        wt, wd, wdd = w * (k0 * tau + 0.5 * rate * tau * tau), w * (k0 + rate * tau), w * rate
        s, c = np.sin(wt), np.cos(wt)
        x, dx, ddx = A * e * s, A * (de * s + e * wd * c), A * (dde * s + 2 * de * wd * c + e * (wdd * c - wd * wd * s))
        for i, a, wi in self._tones:
            st, ct = np.sin(wi * (k0 * tau + 0.5 * rate * tau * tau)), np.cos(wi * (k0 * tau + 0.5 * rate * tau * tau))
            wd_i = wi * (k0 + rate * tau)
            x[i] += a * e * st
            dx[i] += a * (de * st + e * wd_i * ct)
            ddx[i] += a * (dde * st + 2 * de * wd_i * ct + e * (wi * rate * ct - wd_i * wd_i * st))
        q, omega, alpha = _euler_kinematics(x[3:], dx[3:], ddx[3:], xp=np)
        p = x[:3] + np.asarray(self.position_offset)[:, None]
        return np.column_stack((*p, *q, *dx[:3], *omega, *ddx[:3], *alpha))

    def compiled_parameters(self) -> np.ndarray:
        """The constants of :meth:`sample` for the compiled stepper's copy of it (``model/cpp/stepper_base.hpp``), each one
        the float :meth:`sample` computes: start, ramp time and its square, the drift's start factor and rate, half the
        rate, the position offset (3), the amplitudes A_k (6), the frequencies w_k (6); then per tone its axis, A, w and
        w times the rate."""
        k0, rate = self._drift
        head = [self.start, self.ramp_time, self.ramp_time**2, k0, rate, 0.5 * rate, *self.position_offset]
        waves = [A for A, _ in self._components] + [w for _, w in self._components]
        tones = [x for axis, A, w in self._tones for x in (axis, A, w, w * rate)]
        return np.array(head + waves + tones, dtype=float)


@dataclass(frozen=True)
class StillBase:
    """A base at rest at the origin (tests, calibration)."""

    def __call__(self, t: float) -> BaseKinematics:
        z = np.zeros(3)
        return BaseKinematics(z, np.array([1.0, 0.0, 0.0, 0.0]), z, z, z, z)

    def sample(self, times: np.ndarray) -> np.ndarray:
        rows = np.zeros((np.asarray(times).size, 19))
        rows[:, 3] = 1.0
        return rows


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
    def from_csv(cls, path: str | Path, scale: float = 1.0) -> TabulatedBaseMotion:
        """The table of ``path``, every pose column (x, y, z, alpha, beta, gamma) times ``scale`` (the same sea, bigger)."""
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
            return cls(data[:, cols[0]], scale * data[:, cols[1:]])
        except ValueError as exc:
            raise ValueError(f"base-motion CSV {path}: {exc}") from None

    def __call__(self, t: float) -> BaseKinematics:
        tc = min(max(t, self._t0), self._t1)
        x = self._spline(tc)
        if tc != t:
            dx = ddx = np.zeros(6)
        else:
            dx, ddx = self._spline(tc, 1), self._spline(tc, 2)
        pose, rate, accel = x.tolist(), dx.tolist(), ddx.tolist()
        return _kinematics(tuple(pose[:3]), tuple(pose[3:]), tuple(rate[:3]), tuple(rate[3:]), tuple(accel[:3]), tuple(accel[3:]))

    def sample(self, times: np.ndarray) -> np.ndarray:
        """:meth:`__call__` at many instants in one vectorised evaluation: rows [p, q, v, omega, a, alpha] (n x 19)."""
        t = np.asarray(times, dtype=float)
        tc = np.clip(t, self._t0, self._t1)
        moving = (tc == t)[:, None]  # outside the table the pose is held: no velocity, no acceleration
        x, dx, ddx = (np.where(moving, self._spline(tc, k), 0.0) if k else self._spline(tc) for k in range(3))
        q, omega, alpha = _euler_kinematics(x[:, 3:].T, dx[:, 3:].T, ddx[:, 3:].T, xp=np)
        return np.column_stack((*x[:, :3].T, *q, *dx[:, :3].T, *omega, *ddx[:, :3].T, *alpha))
