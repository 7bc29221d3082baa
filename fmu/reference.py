"""Python reference of the controller FMU: fmu/CONTROLLER.md, step by step.

The C FMU implements the same algorithm and is tested against this class to round-off, so the code follows
CONTROLLER.md's numbered steps literally. Translation: ``u_F = K x_a`` (eq. 20, state order of eq. 16) plus the gravity
feed-forward; rotation: the quaternion PD law eq. (22) per axis plus optional resonators on the rotation error; leg forces
``f = J_T^{-T} [u_F; R_T u_tau]`` (eq. 10 with world-frame angular columns, so the body torque is rotated to the world
frame first; at step 6's poses, :mod:`fmu.hold_pose`) plus optional feed-forwards of the actuators' damping of the deck's
motion (step 7b) and of the legs' own weight (step 7c, :mod:`fmu.leg_gravity`).
The resonant (eq. 14-15) and integral states are advanced exactly over T with the errors held;
at a saturated sample their inputs are dropped (conditional integration anti-windup).

Usage at each sample instant ``t_k = k T``::

    out = ctrl.sample(inputs)   # steps 1-8: outputs from the inputs at t_k
    ...                         # apply out.f over [t_k, t_k + T]
    ctrl.advance()              # the internal states to t_k + T
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fmu.adaptation import ADAPTED, EstimateAdaptation
from fmu.configuration_values import BASE_TWIST_SOURCES
from fmu.deck_blend import DeckBlend
from fmu.design.rotation import RotationGains
from fmu.feedforward import leg_inertia_estimates, legs_inertia_wrench
from fmu.frequency import FrequencyEstimator
from fmu.hold_pose import hold_pose
from fmu.leg_gravity import leg_com_distances, legs_gravity_wrench
from fmu.reference_checks import (
    QUATERNION_TOLERANCE,
    ControllerInputError,
    check_all,
    check_nyquist,
    check_tracked_nyquist,
    check_value,
    check_velocity_blend,
    checked_schedule,
    checked_workspace,
    leg_values,
    validated_inputs,
)
from fmu.workspace import GovernorParameters, deck, govern, start_values, workspace_used
from model import kinematics as kin
from model.parameters import RESONATORS, FeedForwardAdaptation, FrequencyTracking, RotationDesign, StewartParameters
from model.scale import anchor_lever, dimensionless_jacobian
from model.signals import OUTPUTS, ControllerInputs

__all__ = ["QUATERNION_TOLERANCE", "ControllerInputError", "ControllerOutputs", "ReferenceController"]


@dataclass(frozen=True)
class ControllerOutputs:
    """f [N] leg forces, u_F [N] world force, u_tau [N m] body torque (after saturation scaling); the reference used
    (ref_used_p [m], ref_used_q), the governor's riding fractions and the workspace used (step 0)."""

    f: np.ndarray
    u_F: np.ndarray
    u_tau: np.ndarray
    saturated: bool
    ref_used_p: np.ndarray
    ref_used_q: np.ndarray
    ride: np.ndarray
    workspace: np.ndarray

    def vector(self) -> np.ndarray:
        """Every output in the FMU's value-reference order (:data:`model.signals.OUTPUTS`)."""
        return np.concatenate([np.atleast_1d(getattr(self, g.attr)) for g in OUTPUTS])


class ReferenceController:
    """The decoupled controller at the sample period T (CONTROLLER.md).

    ``state`` (15,) = ``[xr_x (2), xh_x (2), xr_y, xh_y, xr_z, xh_z, xi (3)]``: resonant pairs at
    sigma_r and 2 sigma_r per axis, then the three integrators (x_a[6:] of eq. 16).
    ``rot_state`` (3 x 8): per axis the rotation resonators (x, x') per ratio.
    ``K`` (3 x 21) defaults to :func:`fmu.design.gains.translation_gain`, ``rotation`` to
    :func:`fmu.design.gains.rotation_gains` of the default configuration, ``internal_model`` to whether
    ``rotation`` has resonators, ``ff_damping`` [N s/m] and ``base_twist_source`` (0, 1, 2 or
    ``"off"``, ``"poses"``, ``"inputs"``), ``ff_cylinder_mass`` and ``ff_piston_mass`` [kg] to the default configuration's
    feed-forward and ``jacobian_lead`` [samples] to its step 6 pose's: the FMU's start values. ``ff_cylinder_com_from_base`` and
    ``ff_piston_com_from_top`` [m] (six each) default to :func:`fmu.leg_gravity.leg_com_distances`, as in the FMU.
    """

    def __init__(
        self,
        params: StewartParameters,
        K: np.ndarray | None = None,
        rotation: RotationGains | None = None,
        internal_model: bool | None = None,
        ff_damping: float | None = None,
        base_twist_source: int | str | None = None,
        ff_cylinder_mass: float | None = None,
        ff_piston_mass: float | None = None,
        ff_cylinder_com_from_base: np.ndarray | None = None,
        ff_piston_com_from_top: np.ndarray | None = None,
        workspace: GovernorParameters | None = None,
        ff_leg_inertia: bool | None = None,
        ff_inertias: tuple[float, float] | None = None,
        frequency: FrequencyTracking | None = None,
        adaptation: FeedForwardAdaptation | None = None,
        jacobian_lead: float | None = None,
    ) -> None:
        if K is None:
            from fmu.design.gains import translation_gain

            K = translation_gain(params)
        K = np.asarray(K, dtype=float)
        if K.shape != (3, 21) or not np.all(np.isfinite(K)):
            raise ControllerInputError(f"K: expected a finite 3 x 21 gain, got shape {K.shape}")
        if rotation is None:
            from fmu.design.gains import rotation_gains

            rotation = rotation_gains(params)
        ff = params.controller.active.feed_forward
        self.params = params
        self.K = K
        c = params.controller
        self.T = c.sample_period
        self.k1 = np.asarray(rotation.k1, dtype=float).reshape(3)
        self.k2 = np.asarray(rotation.k2, dtype=float).reshape(3)
        check_all("K", K)
        check_value("T", self.T)
        check_value("sigma_r", params.sigma_r)
        check_value("f_max", params.legs.force_limit)
        check_value("cond_max", c.jacobian_cond_max)
        self.jacobian_lead = float(c.active.jacobian_lead if jacobian_lead is None else jacobian_lead)
        check_value("jacobian_lead", self.jacobian_lead)
        check_value("m_design", params.top.mass)
        check_value("g", params.gravity)
        check_all("anchor.top", params.top_anchors)
        check_all("anchor.base", params.base_anchors)
        check_all("k1", self.k1)
        check_all("k2", self.k2)
        self.internal_model = bool(rotation.internal_model if internal_model is None else internal_model)
        if rotation.ratios:
            self.ratios = tuple(float(r) for r in rotation.ratios)
            self.K_rot = np.asarray(rotation.K_res, dtype=float)
        else:  # eq. (22) alone: the FMU's placeholders
            self.ratios, self.K_rot = tuple(RotationDesign().ratios), np.zeros((3, 2 * RESONATORS))
        if len(self.ratios) != RESONATORS or self.K_rot.shape != (3, 2 * RESONATORS):
            raise ControllerInputError(f"rotation: expected {RESONATORS} ratios and a 3 x {2 * RESONATORS} K_res, got {self.ratios}")
        check_all("rot.ratio", np.asarray(self.ratios))
        check_all("rot.K", self.K_rot)
        check_nyquist(self.T, self.ratios, params.sigma_r)
        self.schedule = checked_schedule(rotation.schedule_ratios, rotation.schedule_K)  # step 5's gains over the frequency
        self.ff_damping = float(ff.damping if ff_damping is None else ff_damping)
        check_value("ff.damping", self.ff_damping)
        source = ff.base_twist_source if base_twist_source is None else base_twist_source
        if isinstance(source, str) and source in BASE_TWIST_SOURCES:
            source = BASE_TWIST_SOURCES.index(source)
        if isinstance(source, bool) or not isinstance(source, int | np.integer) or not 0 <= source <= 2:
            raise ControllerInputError(f"base_twist_source = {source!r} must be 0, 1 or 2 ({', '.join(BASE_TWIST_SOURCES)})")
        self.base_twist_source = int(source)
        self.ff_cylinder_mass = float(ff.cylinder_mass if ff_cylinder_mass is None else ff_cylinder_mass)
        self.ff_piston_mass = float(ff.piston_mass if ff_piston_mass is None else ff_piston_mass)
        check_value("ff.cylinder_mass", self.ff_cylinder_mass)
        check_value("ff.piston_mass", self.ff_piston_mass)
        d_c, e_p = leg_com_distances(params)
        self.ff_cylinder_com_from_base = leg_values(
            "ff.cylinder_com_from_base", d_c if ff_cylinder_com_from_base is None else ff_cylinder_com_from_base
        )
        self.ff_piston_com_from_top = leg_values(
            "ff.piston_com_from_top", e_p if ff_piston_com_from_top is None else ff_piston_com_from_top
        )
        self.workspace = checked_workspace(GovernorParameters.from_fmu(start_values(params)) if workspace is None else workspace)
        self.ff_leg_inertia = bool(ff.leg_inertia if ff_leg_inertia is None else ff_leg_inertia)
        inertias = leg_inertia_estimates(params, self.ff_cylinder_mass, self.ff_piston_mass) if ff_inertias is None else ff_inertias
        self.ff_inertias = (float(inertias[0]), float(inertias[1]))
        check_value("ff.cylinder_inertia", self.ff_inertias[0])
        check_value("ff.piston_inertia", self.ff_inertias[1])
        tracking = c.frequency if frequency is None else frequency
        for name in ("min_ratio", "max_ratio", "gain", "bandwidth", "max_rate", "min_amplitude"):
            check_value(f"freq.{name}", float(getattr(tracking, name)))
        self.frequency = FrequencyEstimator(params.sigma_r, self.T, tracking)
        if tracking.track:
            check_tracked_nyquist(self.T, self.ratios, params.sigma_r, tracking.max_ratio)
        adapt = c.adaptation if adaptation is None else adaptation
        for name in ("gain", "cutoff", "min_ratio", "max_ratio", "min_excitation"):
            check_value(f"adapt.{name}", float(getattr(adapt, name)))
        self.adaptation = EstimateAdaptation(self.T, adapt)
        self._lever = anchor_lever(params.top_anchors, params.base_anchors)
        self._adapt_in: tuple[np.ndarray, np.ndarray] = (np.zeros((ADAPTED, 6)), np.zeros(6))
        self.deck_velocity_blend = float(c.deck_velocity_blend)
        check_value("ff.velocity_blend", self.deck_velocity_blend)
        check_velocity_blend(self.T, self.deck_velocity_blend)
        self.deck = DeckBlend(self.T, self.deck_velocity_blend, self.base_twist_source == 2)  # step 7a
        self._deck_next: tuple[np.ndarray, ...] | None = None
        self._ldot_B = np.zeros(6)
        self._gff = np.array([0.0, 0.0, params.top.mass * params.gravity]) if c.gravity_feedforward else np.zeros(3)
        self.state = np.zeros(15)
        self.rot_state = np.zeros((3, 2 * RESONATORS))
        self._prev_base: tuple[np.ndarray, np.ndarray] | None = None
        self._e: np.ndarray | None = None
        self._e_rot = np.zeros(3)
        self._base_pose: tuple[np.ndarray, np.ndarray] | None = None
        self._saturated = False
        self.ws_s, self.ws_rate = (0.0, 0.0), (0.0, 0.0)
        self._ws_next = (self.ws_s, self.ws_rate)

    def reset(self) -> None:
        """Back to zero internal states, no previous base pose; the next call must be :meth:`sample`."""
        self.state = np.zeros(15)
        self.rot_state = np.zeros((3, 2 * RESONATORS))
        self._prev_base = None
        self._e = None
        self._base_pose = None
        self._saturated = False
        self.ws_s, self.ws_rate = (0.0, 0.0), (0.0, 0.0)
        self._ws_next = (self.ws_s, self.ws_rate)
        self.frequency.reset()
        self.adaptation.reset()
        self.deck.reset()
        self._deck_next = None

    def sample(self, inputs: ControllerInputs) -> ControllerOutputs:
        """Steps 1-8 of CONTROLLER.md at a sample instant."""
        x = validated_inputs(inputs)
        x["base_q"] = self.deck.attitude(x["base_q"])  # step 7a on the deck's attitude: every later step takes the blend
        p, q, v, omega = x["top_p"], x["top_q"], x["top_v"], x["top_omega"]
        p_B, q_B = x["base_p"], x["base_q"]
        # step 0, on step 7a's deck velocity (the look-ahead does not extrapolate the velocity's noise)
        seen = deck(p_B, q_B, self.deck.velocity(x["base_v"]), x["base_omega"], x["ref_p"], x["base_a"], x["base_omega_dot"])
        governed = govern(self.params, self.workspace, self.T, seen, self.ws_s, self.ws_rate)
        r = governed.ref_p
        e = r - p  # step 2
        x_a = np.concatenate([p - r, v - governed.ref_v, self.state])  # step 3 (the reference's velocity 0 unless governed)
        u_F = self.K @ x_a + self._gff  # step 4
        q_e = q if governed.s[1] == 0.0 else kin.quat_multiply(governed.ref_q * np.array([1.0, -1.0, -1.0, -1.0]), q)
        sgn = 1.0 if q_e[0] >= 0.0 else -1.0  # step 5, on the attitude relative to the reference's
        e_rot = -sgn * q_e[1:]
        u_tau = -self.k1 * sgn * q_e[1:] - self.k2 * (omega - governed.ref_w)
        if self.internal_model:
            K_rot = self.frequency.rotation_gains(self.K_rot, *self.schedule)
            u_tau = u_tau + np.array([K_rot[j] @ self.rot_state[j] for j in range(3)])
        p, q = hold_pose(self.jacobian_lead, self.T, p, q, v, omega)  # steps 6-7d at the hold poses, the deck's by step 7a
        p_Bs, q_Bs = hold_pose(self.jacobian_lead, self.T, p_B, q_B, seen.v, x["base_omega"])
        J = self._checked_jacobian(p, q, p_Bs, q_Bs)  # step 6
        W_fb = np.concatenate([u_F, kin.quat_to_rot(q) @ u_tau])
        f = np.linalg.solve(J.T, W_fb)  # step 7
        ldot_B = np.zeros(6)
        twist = self.base_twist(x)  # steps 7a, 7b (7a's blend is kept for the next sample's prediction)
        if self.base_twist_source != 0 and (self.ff_damping > 0.0 or self.frequency.tracking.track):  # step 7b (and 12's input)
            ldot_B = self.deck_leg_rates(p, q, p_Bs, q_Bs, *twist)
            if self.ff_damping > 0.0:
                f = f + self.ff_damping * ldot_B
        W_legs = None
        if self.ff_cylinder_mass > 0.0 or self.ff_piston_mass > 0.0:  # steps 7c, 7d
            W_legs = self.legs_gravity_wrench(p, q, p_Bs, q_Bs)
            if self.ff_leg_inertia:
                W_legs = W_legs + self.legs_inertia_wrench((p, q, p_Bs, q_Bs), x, twist)
            f = f - np.linalg.solve(J.T, W_legs)
        if self.adaptation.settings.enabled:  # step 14
            phi = self.adaptation_regressor(J, ldot_B, W_legs)
            W_adapt = self.adaptation.correction(phi, self._lever)
            if W_adapt is not None:
                f = f + np.linalg.solve(J.T, W_adapt)
            self._adapt_in = (phi, np.concatenate([W_fb[:3], W_fb[3:] / self._lever]))
        s = float(np.max(np.abs(f))) / self.params.legs.force_limit  # step 8
        saturated = s > 1.0
        if saturated:
            f, u_F, u_tau = f / s, u_F / s, u_tau / s
        if not (np.all(np.isfinite(f)) and np.all(np.isfinite(u_F)) and np.all(np.isfinite(u_tau))):
            raise ControllerInputError(
                f"the outputs would not be finite (f = {f.tolist()}, u_F = {u_F.tolist()}): inputs or states too large"
            )
        self._e, self._e_rot, self._saturated = e, e_rot, saturated
        self._base_pose = (p_B, q_B)
        self._ws_next = (governed.s, governed.rate)
        self._ldot_B = ldot_B
        used = workspace_used(kin.leg_lengths(self.params, p, q, p_Bs, q_Bs), self.workspace)
        return ControllerOutputs(f, u_F, u_tau, saturated, r, governed.ref_q, np.array(governed.s), np.array([used]))

    def base_twist(self, x: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Step 7b: the deck's twist (v_B, w_B), world frame, from the validated inputs ``x`` and the chosen source."""
        if self.base_twist_source == 2:
            v = self.deck.velocity(x["base_v"])
            self._deck_next = (v, x["base_a"], x["base_q"], x["base_omega"], x["base_omega_dot"])
            return v, kin.quat_to_rot(x["base_q"]) @ x["base_omega"]
        if self.base_twist_source == 1 and self._prev_base is not None:
            p_prev, q_prev = self._prev_base
            dq = kin.quat_multiply(x["base_q"], q_prev * np.array([1.0, -1.0, -1.0, -1.0]))  # R(dq) = R_B,k R_B,k-1^T
            return (x["base_p"] - p_prev) / self.T, rotation_vector(dq) / self.T
        return np.zeros(3), np.zeros(3)

    def deck_leg_rates(
        self, p: np.ndarray, q: np.ndarray, p_B: np.ndarray, q_B: np.ndarray, v_B: np.ndarray, w_B: np.ndarray
    ) -> np.ndarray:
        """Step 7b: ``ldot_B,i = -n_i . v_B - ((R_B B_i) x n_i) . w_B``, the leg rates the deck's twist causes (eq. 5 differentiated)."""
        a_B = self.params.base_anchors @ kin.quat_to_rot(q_B).T
        L = self.params.top_anchors @ kin.quat_to_rot(q).T + p - a_B - p_B
        n = L / np.linalg.norm(L, axis=1)[:, None]
        return -(n @ v_B) - kin.cross(a_B, n) @ w_B

    def legs_gravity_wrench(self, p: np.ndarray, q: np.ndarray, p_B: np.ndarray, q_B: np.ndarray) -> np.ndarray:
        """Step 7c: ``W_legs``, the wrench (world, about the top centre) the legs' weight puts on the held top, from the estimates."""
        masses = (self.ff_cylinder_mass, self.ff_piston_mass)
        return legs_gravity_wrench(self.params, p, q, p_B, q_B, *masses, self.ff_cylinder_com_from_base, self.ff_piston_com_from_top)

    def legs_inertia_wrench(
        self,
        pose: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
        x: dict[str, np.ndarray],
        twist: tuple[np.ndarray, np.ndarray],
    ) -> np.ndarray:
        """Step 7d: the wrench the legs' inertia puts on the held top, from the deck's twist ``(v_B, w_B)`` (step 7b's) and
        the inputs ``base.a``, ``base.omega_dot`` (:func:`fmu.feedforward.legs_inertia_wrench`)."""
        v_B, w_B = twist
        alpha_B = kin.quat_to_rot(x["base_q"]) @ x["base_omega_dot"]
        return legs_inertia_wrench(
            self.params,
            pose,
            (v_B, w_B, x["base_a"], alpha_B),
            (self.ff_cylinder_mass, self.ff_piston_mass),
            self.ff_inertias,
            self.ff_cylinder_com_from_base,
            self.ff_piston_com_from_top,
        )

    def adaptation_regressor(self, J: np.ndarray, ldot_B: np.ndarray, W_legs: np.ndarray | None) -> np.ndarray:
        """Step 14's regressor (2 x 6, torques over the anchors' lever): the wrench of step 7b at the design damping, and
        ``W_legs``, that of steps 7c-7d at the design masses and inertias as the sample computed it (None: no leg mass),
        negated (``f -= J_T^-T W_legs``)."""
        phi = np.zeros((ADAPTED, 6))
        for j in range(6):  # J_T^T (c ldot_B) in the C code's order
            s = 0.0
            for i in range(6):
                s += float(J[i, j]) * self.ff_damping * float(ldot_B[i])
            phi[0, j] = s
        if W_legs is not None:
            phi[1] = -W_legs
        phi[:, 3:] /= self._lever
        return phi

    def _checked_jacobian(self, p: np.ndarray, q: np.ndarray, p_B: np.ndarray, q_B: np.ndarray) -> np.ndarray:
        J = kin.top_jacobian(self.params, p, q, p_B, q_B)
        try:
            J_s = dimensionless_jacobian(J, self.params)  # the FMU's lever: its anchor parameters are the params' anchors
            cond = float(np.linalg.norm(J_s, 1) * np.linalg.norm(np.linalg.inv(J_s), 1))
        except np.linalg.LinAlgError:
            cond = math.inf
        cond_max = self.params.controller.jacobian_cond_max
        if not (math.isfinite(cond) and cond <= cond_max):
            raise ControllerInputError(
                f"J_T is singular or ill-conditioned at top.p = {p.tolist()}, top.q = {q.tolist()}, base.p = {p_B.tolist()}, "
                f"base.q = {q_B.tolist()}: 1-norm condition number {cond:.4g} (dimensionless J_T) > cond_max = {cond_max:g}"
            )
        return J

    def advance(self) -> None:
        """Steps 9-11 over one T with the last sample's errors held (anti-windup: inputs dropped if saturated)."""
        if self._e is None:
            raise RuntimeError("advance() needs a sample() at the current instant first")
        gain = 0.0 if self._saturated else 1.0
        sigma_r = self.frequency.sigma  # params.sigma_r unless the resonators follow the deck (step 12)
        for j in range(3):  # step 9
            for h in range(2):
                k = 4 * j + 2 * h
                self.state[k : k + 2] = _resonator_step(self.state[k : k + 2], (h + 1) * sigma_r, self.T, gain * self._e[j])
            self.state[12 + j] += gain * self.T * self._e[j]
        if self.internal_model:  # step 10
            for j in range(3):
                for h, r in enumerate(self.ratios):
                    self.rot_state[j, 2 * h : 2 * h + 2] = _resonator_step(
                        self.rot_state[j, 2 * h : 2 * h + 2], r * sigma_r, self.T, gain * self._e_rot[j]
                    )
        if self.base_twist_source == 1:  # step 11
            self._prev_base = self._base_pose
        if self._deck_next is not None:  # step 7a's predictions
            self.deck.predict(*self._deck_next)
        self.ws_s, self.ws_rate = self._ws_next  # step 13
        self.frequency.advance(self._ldot_B)  # step 12
        riding = any(float(x) != 0.0 for x in self._ws_next[0])  # the governor rides: no step (step 14)
        self.adaptation.advance(*self._adapt_in, self._saturated or riding)


def _resonator_step(x: np.ndarray, w: float, T: float, e: float) -> np.ndarray:
    """x'' = -w^2 x + e over T with e held, exact (eq. 14-15)."""
    c, s = math.cos(w * T), math.sin(w * T)
    return np.array([c * x[0] + (s / w) * x[1] + ((1.0 - c) / w**2) * e, -w * s * x[0] + c * x[1] + (s / w) * e])


def rotation_vector(dq: np.ndarray) -> np.ndarray:
    """The rotation vector of the unit quaternion ``dq`` (its non-negative scalar form), robust for small angles."""
    dq = dq if dq[0] >= 0.0 else -dq
    n = float(np.linalg.norm(dq[1:]))
    factor = 2.0 / dq[0] if n < 1e-12 else 2.0 * math.atan2(n, dq[0]) / n
    return factor * dq[1:]
