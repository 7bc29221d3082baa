"""Explicit Runge-Kutta methods as Butcher tableaux, and the reference step on the mechanism's Lie group.

One description serves both loops: :class:`Tableau` ``(A, b, c)`` drives :func:`lie_rk_step` (the plain
Python reference) and is handed as is to the compiled loop (:mod:`model.compiled_stepper`), which runs the
same stages; ``c`` places the base-motion nodes (:mod:`model.base_nodes`).

The state is ``(q, v)`` of a Pinocchio model whose top is a free-flyer: the stage increment ``u`` of the
configuration is integrated with ``pinocchio.integrate`` (exact on the Lie group), and on the top's six
velocity coordinates the increment obeys the Munthe-Kaas equation ``u' = Jexp6(u)^-1 v`` (body velocity
``v = Jexp6(u) u'``); the other coordinates are Euclidean, where ``u' = v``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

__all__ = ["TABLEAUX", "Tableau", "lie_rk_step", "tableau"]


@dataclass(frozen=True)
class Tableau:
    """An explicit Runge-Kutta method: ``A`` (s x s, strictly lower triangular), weights ``b`` (s), nodes ``c`` (s).

    Consistency ``c_i = sum_j A_ij`` and ``sum b = 1`` are checked (a method that violates them is first order at best).
    """

    A: np.ndarray
    b: np.ndarray
    c: np.ndarray

    def __post_init__(self) -> None:
        A, b, c = (np.array(x, dtype=float) for x in (self.A, self.b, self.c))
        s = b.size
        if A.shape != (s, s) or c.shape != (s,) or s == 0:
            raise ValueError(f"Tableau: A must be s x s and b, c of length s, got A {A.shape}, b {b.shape}, c {c.shape}")
        if np.any(np.triu(A) != 0):
            raise ValueError("Tableau: A must be strictly lower triangular (an explicit method)")
        if not np.allclose(A.sum(axis=1), c, rtol=0, atol=1e-14) or abs(b.sum() - 1.0) > 1e-14:
            raise ValueError("Tableau: inconsistent (c_i = sum_j A_ij and sum b = 1 are required)")
        for name, x in (("A", A), ("b", b), ("c", c)):
            x.setflags(write=False)
            object.__setattr__(self, name, x)

    @property
    def stages(self) -> int:
        return self.b.size


def _tableau(A: list[list[float]], b: list[float], c: list[float]) -> Tableau:
    """A :class:`Tableau` from nested lists of coefficients (its fields are arrays)."""
    return Tableau(np.array(A, dtype=float), np.array(b, dtype=float), np.array(c, dtype=float))


TABLEAUX = {
    "rk4": _tableau([[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1, 0]], [1 / 6, 1 / 3, 1 / 3, 1 / 6], [0, 0.5, 0.5, 1]),
    "rk3": _tableau([[0, 0, 0], [0.5, 0, 0], [-1, 2, 0]], [1 / 6, 2 / 3, 1 / 6], [0, 0.5, 1]),  # Kutta's third-order method
    "rk2": _tableau([[0, 0], [0.5, 0]], [0, 1], [0, 0.5]),  # explicit midpoint
    "euler": _tableau([[0]], [1], [0]),  # explicit (forward) Euler
}
"""The methods offered by name (:data:`model.multibody.INTEGRATORS`)."""


def tableau(method: str | Tableau) -> Tableau:
    """The tableau of a method name of :data:`TABLEAUX`, or the tableau itself."""
    if isinstance(method, Tableau):
        return method
    try:
        return TABLEAUX[method]
    except (KeyError, TypeError):
        raise ValueError(f"integrator: expected one of {tuple(TABLEAUX)} or a Tableau, got {method!r}") from None


Derivative = Callable[[int, np.ndarray, np.ndarray], np.ndarray]
"""``derivative(stage, q, v) -> dv/dt`` at the node of that stage."""


def lie_rk_step(
    method: Tableau, model: pin.Model, q0: np.ndarray, v0: np.ndarray, h: float, derivative: Derivative, top_v: slice
) -> tuple[np.ndarray, np.ndarray]:
    """One step of length h from (q0, v0): the stages of ``method``, Munthe-Kaas on the velocity coordinates ``top_v``.

    Stage i: ``u_i = h sum_j A_ij u'_j``, ``v_i = v0 + h sum_j A_ij a_j``, ``q_i = integrate(q0, u_i)``,
    ``a_i = derivative(i, q_i, v_i)``, ``u'_i = v_i`` but on the top, ``Jexp6(u_i)^-1 v_i``; then
    ``q1 = integrate(q0, h sum b_i u'_i)``, ``v1 = v0 + h sum b_i a_i``. Returns new arrays.
    """
    du: list[np.ndarray] = []
    dv: list[np.ndarray] = []
    for i in range(method.stages):
        u = np.zeros_like(v0)
        vi = v0.copy()
        for j in range(i):
            if method.A[i, j] != 0.0:
                u += (h * method.A[i, j]) * du[j]
                vi += (h * method.A[i, j]) * dv[j]
        qi = pin.integrate(model, q0, u)
        dv.append(derivative(i, qi, vi))
        vi[top_v] = np.linalg.solve(pin.Jexp6(u[top_v]), vi[top_v])
        du.append(vi)
    dq = np.zeros_like(v0)
    dvel = np.zeros_like(v0)
    for i in range(method.stages):
        dq += (h * method.b[i]) * du[i]
        dvel += (h * method.b[i]) * dv[i]
    return pin.integrate(model, q0, dq), v0 + dvel
