"""The closed-chain multibody plant: base, six U-P-S legs with mass, top, in Pinocchio.

Topology (built from :func:`model.urdf.urdf_string` of the plant's parameters, so the
URDF's closure convention is the one used here): the base is a free-flyer held to the
prescribed deck motion by a 6D constraint to the world; the top is a free-flyer; each leg
is a universal joint (two revolutes) at B_i, the cylinder, a prismatic joint along the leg
(the actuator: force f_i, viscous damping ``-c dl/dt``) and the piston, whose tip frame is
held on the top anchor T_i by a 3D point constraint. 6 + 18 constraint rows on 30 velocity
coordinates leave mobility 6.

Dynamics: ``pinocchio.constraintDynamics`` (exact KKT solve) gives the joint accelerations
and the constraint forces. The base's configuration and velocity are not integrated: they
are set from ``base_motion(t)`` before every evaluation and its 6D constraint imposes the
prescribed spatial acceleration (``contact_acceleration_desired``, no Baumgarte term), so the
base follows the deck exactly and the constraint force is the deck's reaction.

Drift control: Baumgarte stabilisation on the 18 closure rows,
``e'' + Kd e' + Kp e = 0`` with ``Kp = w^2``, ``Kd = 2 w`` (critically damped, ``w`` =
``baumgarte_rate``, by default ``BAUMGARTE_STEPS_RATE / substep`` so it stays inside the
integrator's stability region at any substep).

Integration: fixed-step Runge-Kutta on the Lie group (Munthe-Kaas form for the top
free-flyer: the stage increment ``u`` of the top obeys ``u' = Jexp6(u)^-1 v``; the other
coordinates are Euclidean). ``integrator`` is ``"rk3"`` (Kutta's third-order method, the default), ``"rk4"``,
``"rk2"`` (midpoint) or ``"euler"`` (semi-implicit). The default integrator and substep are chosen by
``python -m model.bench`` (:data:`DEFAULT_INTEGRATOR`).

End stops: a leg that passes its stroke during a substep is put back on its stop at the substep's end, with an
inelastic impulse (:mod:`model.end_stops`); the compiled loop redoes such a step one substep at a time in that case,
so a step without contact costs what it did.

Locked legs (the paper's uncontrolled baseline): :meth:`MultibodyPlant.lock_legs` first
re-assembles the mechanism with the requested leg lengths (forward kinematics, velocity
consistent with locked legs), then switches to a reduced model (``pin.buildReducedModel``
with the six prismatic joints frozen; pistons merge into cylinders), integrated the same way.
``lock_legs(None)`` returns to the full model at the current state.

Outputs (:class:`model.signals.PlantOutputs`): deck wrench = the mechanism's wrench on the
base (the base's own inertia and weight removed), world frame, torque about the base
origin; energy = kinetic + gravity potential of top, legs and payload (base excluded).
The base body is massless in the Pinocchio model: its motion is prescribed, so its inertia
would only change its own constraint force, which without it is minus the deck wrench.

Backends: the integration loop runs in C++ (:mod:`model.compiled_stepper`, compiled on first use
against the pin wheel) or in this module; both run the same stages on the same Pinocchio model and
agree to rounding. Cost (``python -m model.bench``): a 10 ms step is bounded by its constraintDynamics
solves (one per stage, the first reusing the outputs() solve: three for RK3, four for RK4, ~31-38 us
each) and by the count of small numpy calls around them (~0.5-4 us each here, more than their
arithmetic): hence one C++ call per step on the compiled path (which also evaluates the outputs at
the step's end), plain floats for 3-vectors and 6 x 3 blocks in the Python loop. The base
motion is evaluated in vectorised batches of nodes (:meth:`MultibodyPlant._prefetch`).
Pinocchio's ``[x, y, z, w]`` quaternions stay inside this module.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from model import compiled_stepper as cs
from model import end_stops
from model import kinematics as kin
from model.base_motion import BaseKinematics, BaseMotion, PaperWaves, sample
from model.compiled_stepper import CompiledStepper, CompiledStepperError, load_library
from model.parameters import StewartParameters
from model.payload import payload_fraction, top_with_payload
from model.plant import EndStopMonitor, PlantDivergedError, PlantInputError, check_forces, check_step, split_step
from model.signals import PlantOutputs
from model.urdf import closure_frame_pairs, urdf_string

__all__ = ["BACKENDS", "BAUMGARTE_STEPS_RATE", "DEFAULT_INTEGRATOR", "DEFAULT_SUBSTEP", "INTEGRATORS", "LegForceHook", "MultibodyPlant"]

DEFAULT_SUBSTEP = 1e-2
"""[s] default substep (one substep per 10 ms communication step)."""
DEFAULT_INTEGRATOR = "rk3"
"""At 10 ms, RK3 tracks an RK4 0.5 ms reference to ~1e-7 m over 5 s closed loop and RK4 to ~7e-9 m
(``python -m model.bench --sweep``); the controlled platform's error is ~7e-5 m RMS, so either is exact for the
paper's metrics (the main scenario prints the same figures with both). RK3 costs three solves a step instead
of four: 55-57x real time instead of ~48x (``python -m model.bench``), past the 50x goal."""
BAUMGARTE_STEPS_RATE = 0.2
"""default Baumgarte rate times substep: the closure error decays over ~5 substeps."""
PREFETCH_STEPS = 200
"""communication steps of base nodes evaluated in one batch (:meth:`MultibodyPlant._prefetch`; ~1 us a node)."""

LegForceHook = Callable[[float, np.ndarray, np.ndarray], np.ndarray]
"""``hook(t, leg_lengths, leg_rates) -> extra leg forces [N]``, evaluated at every dynamics evaluation."""

# Butcher tableaux (a rows, b weights, c nodes) of the explicit methods offered
_STAGES = {
    "rk4": (((0.5,), (0.0, 0.5), (0.0, 0.0, 1.0)), (1 / 6, 1 / 3, 1 / 3, 1 / 6), (0.0, 0.5, 0.5, 1.0)),
    "rk3": (((0.5,), (-1.0, 2.0)), (1 / 6, 2 / 3, 1 / 6), (0.0, 0.5, 1.0)),  # Kutta's third-order method
    "rk2": (((0.5,),), (0.0, 1.0), (0.0, 0.5)),
}
INTEGRATORS = ("rk4", "rk3", "rk2", "euler")
BACKENDS = ("auto", "compiled", "python")
"""Where the integration loop runs: ``compiled`` (:mod:`model.compiled_stepper`), ``python`` (this module), or ``auto``:
compiled when it can be built (a warning and Python otherwise) and no ``leg_force_hook`` is set (a Python callable)."""


def _xyzw(q_wxyz: np.ndarray) -> np.ndarray:
    return np.array([q_wxyz[1], q_wxyz[2], q_wxyz[3], q_wxyz[0]])


_XYZW_TO_WXYZ = np.array([3, 0, 1, 2])


def _wxyz(q_xyzw: np.ndarray) -> np.ndarray:
    return q_xyzw[_XYZW_TO_WXYZ]


@dataclass
class _Joints:
    """Index maps of one Pinocchio model of the mechanism."""

    base: int
    top: int
    base_q: slice
    base_v: slice
    top_q: slice
    top_v: slice
    prismatic_v: np.ndarray  # velocity indices of the six actuators (empty when locked)
    prismatic_q: np.ndarray


class _BaseState:
    """The prescribed base at one instant in Pinocchio's terms (free-flyer q, body twist, spatial acceleration).

    Also holds what depends on that instant only, so that every Runge-Kutta stage and the outputs at the same
    node share it: ``payload_share`` (set by the plant), the world base anchors (:meth:`base_anchors`) and the
    node's row for the compiled stepper (:attr:`row`). Each is computed on first use.
    """

    __slots__ = ("_anchors", "_pin", "_row", "kin", "payload_share")

    def __init__(self, base: BaseKinematics) -> None:
        self.kin = base
        self.payload_share = 0.0
        self._anchors: np.ndarray | None = None
        self._pin: tuple[np.ndarray, np.ndarray, pin.Motion] | None = None
        self._row: np.ndarray | None = None

    @property
    def R(self) -> np.ndarray:
        return self.kin.R

    def _pinocchio(self) -> tuple[np.ndarray, np.ndarray, pin.Motion]:
        if self._pin is None:
            base = self.kin
            # in plain floats: a dozen numpy calls on 3-vectors cost several times the arithmetic
            (r11, r12, r13), (r21, r22, r23), (r31, r32, r33) = base.R.tolist()

            def body(x: float, y: float, z: float) -> tuple[float, float, float]:  # R^T (x, y, z)
                return r11 * x + r21 * y + r31 * z, r12 * x + r22 * y + r32 * z, r13 * x + r23 * y + r33 * z

            w, x, y, z = base.q.tolist()
            vx, vy, vz = base.v.tolist()
            ox, oy, oz = base.omega.tolist()
            ax, ay, az = base.a.tolist()
            # the 6D LOCAL constraint prescribes the spatial acceleration in the base frame: (R^T (a - omega x v), R^T alpha)
            spatial = body(ax - (oy * vz - oz * vy), ay - (oz * vx - ox * vz), az - (ox * vy - oy * vx))
            self._pin = (
                np.array((*base.p.tolist(), x, y, z, w)),
                np.array((*body(vx, vy, vz), *body(ox, oy, oz))),
                pin.Motion(np.array((*spatial, *body(*base.alpha.tolist())))),
            )
        return self._pin

    @property
    def q(self) -> np.ndarray:
        """Base free-flyer configuration [p, x y z w]."""
        return self._pinocchio()[0]

    @property
    def v(self) -> np.ndarray:
        """Base body twist (R^T v, R^T omega)."""
        return self._pinocchio()[1]

    @property
    def acceleration(self) -> pin.Motion:
        """Spatial acceleration of the base in its own frame (what its 6D LOCAL constraint prescribes)."""
        return self._pinocchio()[2]

    @property
    def row(self) -> np.ndarray:
        """The node as the compiled stepper takes it (:data:`model.compiled_stepper.NODE_SIZE` numbers, world frame)."""
        if self._row is None:
            b = self.kin
            self._row = np.concatenate((b.p, b.q, b.v, b.omega, b.a, b.alpha, (self.payload_share,)))
        return self._row

    def base_anchors(self, params: StewartParameters) -> np.ndarray:
        """[m] world positions of the base anchors B_i (6 x 3), computed once per node."""
        if self._anchors is None:
            self._anchors = self.kin.p + params.base_anchors @ self.R.T
        return self._anchors


class _Mechanism:
    """A Pinocchio model of the mechanism with its constraints: the full one, or with the legs locked."""

    def __init__(self, model: pin.Model, params: StewartParameters, baumgarte: tuple[float, float], compiled: str | None = None) -> None:
        """``compiled``: the integrator for a :class:`model.compiled_stepper.CompiledStepper` of this model, or None (Python only)."""
        model.gravity = pin.Motion(np.array([0.0, 0.0, -params.gravity, 0.0, 0.0, 0.0]))
        self.gravity = np.array([0.0, 0.0, -params.gravity])
        self.model = model
        self.data = model.createData()
        self.joints = self._index(model)
        # The base's motion is prescribed, so its own inertia only enters its 6D constraint force: without it that force
        # is the mechanism's wrench on the deck directly, and the base drops out of the energy (no terms to remove)
        model.inertias[self.joints.base] = pin.Inertia.Zero()
        self.base_inertia = pin.Inertia.Zero()
        self.models = pin.StdVec_RigidConstraintModel()
        # the base's constraint is first: its force is lambda_c[:6]
        self.models.append(
            pin.RigidConstraintModel(
                pin.ContactType.CONTACT_6D, model, self.joints.base, pin.SE3.Identity(), 0, pin.SE3.Identity(), pin.ReferenceFrame.LOCAL
            )
        )
        corrector = pin.BaumgarteCorrectorParameters(*baumgarte)
        self.tip_frames, self.anchor_frames = [], []
        closures = []
        for tip, anchor in closure_frame_pairs():
            ft, fa = model.frames[model.getFrameId(tip)], model.frames[model.getFrameId(anchor)]
            self.tip_frames.append(model.getFrameId(tip))
            self.anchor_frames.append(model.getFrameId(anchor))
            closures.append((ft.parentJoint, ft.placement, fa.parentJoint, fa.placement))
            cm = pin.RigidConstraintModel(pin.ContactType.CONTACT_3D, model, *closures[-1], pin.ReferenceFrame.LOCAL)
            cm.setBaumgarteCorrectorParameters(corrector)
            self.models.append(cm)
        self.datas = pin.StdVec_RigidConstraintData()
        for cm in self.models:
            self.datas.append(cm.createData())
        pin.initConstraintDynamics(model, self.data, self.models, self.datas)
        self.settings = pin.ProximalSettings()  # defaults: mu = 0, one iteration = the exact KKT solve
        self.closure_datas = list(self.datas)[1:]
        self.n_rows = 6 + 3 * len(self.closure_datas)
        self.solves = 0  # counts factorisations of data.constraint_chol (a reused one must still be the last)
        self._payload_k = None
        self._payload_params: tuple[np.ndarray, np.ndarray] | None = None
        self.base_data = self.datas[0]
        self.prismatic_v = _as_slice(self.joints.prismatic_v)
        self.prismatic_q = _as_slice(self.joints.prismatic_q)
        self.no_forces = np.zeros(0)
        self.compiled: CompiledStepper | None = None
        if compiled is not None:
            actuators = None  # the locked legs' reduced model has none
            if self.joints.prismatic_v.size:
                actuators = (self.joints.prismatic_q, self.joints.prismatic_v, self.tip_offsets(), params.legs.damping)
            self.compiled = CompiledStepper(
                model,
                closures,
                baumgarte,
                self.joints.base,
                self.joints.top,
                _payload_dynamic_parameters(params),
                (params.base_anchors, params.top_anchors),
                _tableau(compiled),
                actuators,
            )

    def tip_offsets(self) -> np.ndarray:
        """[m] per leg, the leg length at zero prismatic coordinate (tip frame height on the prismatic axis; full model)."""
        return np.array([self.model.frames[f].placement.translation[2] for f in self.tip_frames])

    @staticmethod
    def _index(model: pin.Model) -> _Joints:
        def q_slice(j: int) -> slice:
            return slice(model.idx_qs[j], model.idx_qs[j] + model.nqs[j])

        def v_slice(j: int) -> slice:
            return slice(model.idx_vs[j], model.idx_vs[j] + model.nvs[j])

        base, top = model.getJointId("base_joint"), model.getJointId("top_joint")
        prism = [model.getJointId(f"leg{i}_prismatic") for i in range(1, 7) if model.existJointName(f"leg{i}_prismatic")]
        return _Joints(
            base,
            top,
            q_slice(base),
            v_slice(base),
            q_slice(top),
            v_slice(top),
            np.array([model.idx_vs[j] for j in prism], dtype=int),
            np.array([model.idx_qs[j] for j in prism], dtype=int),
        )

    def set_payload(self, params: StewartParameters, t: float, k: float | None = None) -> None:
        """Top inertia with the payload share at t (``k``, when known, is that share); only rebuilt when the share changes."""
        if k is None:
            k = payload_fraction(params, t) if params.payload.mass > 0 else 0.0
        if k == self._payload_k:
            return
        if self._payload_params is None:
            self._payload_params = _payload_dynamic_parameters(params)
        bare, share = self._payload_params
        self.model.inertias[self.joints.top] = pin.Inertia.FromDynamicParameters(bare + k * share)
        self._payload_k = k

    def set_base(self, q: np.ndarray, v: np.ndarray, base: _BaseState) -> None:
        """Write the prescribed base pose and body twist into (q, v); set its constraint's spatial acceleration."""
        q[self.joints.base_q] = base.q
        v[self.joints.base_v] = base.v
        self.base_data.contact_acceleration_desired = base.acceleration

    def acceleration(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Joint accelerations from the constrained dynamics; constraint forces left in ``data.lambda_c``."""
        self.solves += 1
        return pin.constraintDynamics(self.model, self.data, q, v, tau, self.models, self.datas, self.settings)

    def acceleration_change(self, dtau: np.ndarray) -> np.ndarray:
        """Change of the joint accelerations for a change ``dtau`` of the joint forces, same (q, v), from the last solve.

        The constrained dynamics are affine in tau: the KKT matrix factored by the last :meth:`acceleration` call
        (``data.constraint_chol``) maps ``[0; dtau]`` to ``[-dlambda; da]``, exactly (one back-substitution, ~3 us).
        """
        rhs = np.zeros(self.n_rows + self.model.nv)
        rhs[self.n_rows :] = dtau
        return self.data.constraint_chol.solve(rhs)[self.n_rows :]

    def closure_gap(self) -> float:
        """[m] largest tip-to-anchor distance at the state of the last :meth:`acceleration` call (its constraint data)."""
        return max(math.sqrt(x * x + y * y + z * z) for x, y, z in (d.c1Mc2.translation.tolist() for d in self.closure_datas))


def _payload_share(params: StewartParameters, t: float) -> float:
    """:func:`model.payload.payload_fraction` in plain floats (its ``np.clip`` on one number costs ~10 us per node)."""
    ramp = params.payload.ramp_time
    return 1.0 if ramp <= 0.0 else min(max(t / ramp, 0.0), 1.0)


def _payload_dynamic_parameters(params: StewartParameters) -> tuple[np.ndarray, np.ndarray]:
    """Pinocchio dynamic parameters (m, m c, inertia about the top centre) of the top at payload share 0, and per unit share.

    The body of :func:`model.payload.top_with_payload` is linear in the share k in these coordinates (mass, first
    moment and inertia about the top centre each gain k times the payload's), so ``bare + k * share`` is that body at
    any k without rebuilding it (one call instead of ~30 us per new share during the ramp).
    """

    def dynamic_parameters(t: float) -> np.ndarray:
        body = top_with_payload(params, t)
        S = kin.skew(body.com)
        return pin.Inertia(body.mass, body.com, body.inertia + body.mass * S @ S).toDynamicParameters()

    ramp = params.payload.ramp_time
    if ramp <= 0.0:  # the whole payload from the start: the share is always 1
        return dynamic_parameters(0.0), np.zeros(10)
    bare = dynamic_parameters(0.0)  # share 0 at t = 0, share 1 at t = ramp
    return bare, dynamic_parameters(ramp) - bare


def _as_slice(idx: np.ndarray) -> slice | np.ndarray:
    """Equally spaced indices as a slice (a view instead of a fancy-indexing copy), otherwise the indices themselves."""
    if idx.size >= 2 and np.all(np.diff(idx) == idx[1] - idx[0]) and idx[1] > idx[0]:
        return slice(int(idx[0]), int(idx[-1]) + 1, int(idx[1] - idx[0]))
    if idx.size == 1:
        return slice(int(idx[0]), int(idx[0]) + 1)
    return idx


class MultibodyPlant:
    """Closed-chain Pinocchio plant with the :class:`model.plant.Plant` interface.

    ``substep`` [s] is the fixed integration step inside a communication step; ``integrator``
    one of :data:`INTEGRATORS`; ``baumgarte_rate`` [rad/s] the closure drift-control rate
    (default ``BAUMGARTE_STEPS_RATE / substep``); ``leg_force_hook`` adds leg forces evaluated
    at every dynamics evaluation (e.g. a conservative leg spring), on top of the held forces;
    ``backend`` one of :data:`BACKENDS` (the one in use is :attr:`backend`). Both backends run the
    same stages on the same Pinocchio model; they agree to rounding (``tests/test_compiled_stepper.py``).
    ``end_stops``: a leg that passes its stroke is stopped there, inelastically, at the end of the
    substep (:mod:`model.end_stops`); with False the stops are only counted.
    """

    def __init__(
        self,
        params: StewartParameters,
        base_motion: BaseMotion | None = None,
        substep: float = DEFAULT_SUBSTEP,
        t0: float = 0.0,
        *,
        integrator: str = DEFAULT_INTEGRATOR,
        baumgarte_rate: float | None = None,
        leg_force_hook: LegForceHook | None = None,
        backend: str = "auto",
        end_stops: bool = True,
    ) -> None:
        self.params = params
        self.end_stops = end_stops
        self.base_motion = base_motion if base_motion is not None else PaperWaves(sigma_p=params.sigma_p)
        self.substep = check_step(substep)
        if integrator not in INTEGRATORS:
            raise PlantInputError(f"integrator: expected one of {INTEGRATORS}, got {integrator!r}")
        self.integrator = integrator
        rate = BAUMGARTE_STEPS_RATE / self.substep if baumgarte_rate is None else baumgarte_rate
        if not (np.isfinite(rate) and rate >= 0):
            raise PlantInputError(f"baumgarte_rate: expected a non-negative finite rate [rad/s], got {baumgarte_rate!r}")
        self._baumgarte = (rate**2, 2.0 * rate)
        self.leg_force_hook = leg_force_hook
        self.t = float(t0)
        self.backend = self._choose_backend(backend)
        self._full = self._mechanism(pin.buildModelFromXML(urdf_string(params)))
        self._mech = self._full
        self._l0 = self._full.tip_offsets()
        self._damping_v = np.zeros(self._full.model.nv)
        self._damping_v[self._full.prismatic_v] = params.legs.damping
        self._embedded: np.ndarray | None = None  # the held leg forces as joint forces (built by _tau)
        self._has_payload = params.payload.mass > 0
        self._forces = np.zeros(6)
        self._locked: np.ndarray | None = None
        self._keep_q = self._keep_v = None
        self._stops = EndStopMonitor(params)
        self._top_anchors = [tuple(a) for a in params.top_anchors.tolist()]
        self._base_cache: dict[float, _BaseState] = {}
        self._split: tuple[float, int, float] = (math.nan, 1, self.substep)  # (H, n, h) of the last step
        self._base_rows: dict[float, np.ndarray] = {}  # node time -> compiled-stepper row, from the last _prefetch batch
        self._node_blocks: dict[tuple[float, float], np.ndarray] = {}  # (t, H) -> the rows of that step's substeps
        self._evaluated: tuple | None = None  # (state key, mechanism, outputs) of the compiled stepper's end-of-step evaluation
        self._last_eval: tuple | None = None  # (state key, mechanism, solve count, tau, accelerations) of the outputs() solve
        self._last_tau = np.zeros(0)  # joint forces of the last _derivative call
        base = self._base(self.t).kin
        p_T = base.p + base.R @ np.asarray(params.home_position)
        twist = self._carried_twist(base, p_T)
        self.q, self.v = self.assemble(base, p_T, base.q, twist[:3], base.R.T @ twist[3:])

    # ---- Plant interface ------------------------------------------------------------
    def step(self, forces: np.ndarray, H: float) -> None:
        """Integrate [t, t + H] with the leg forces held (ignored while the legs are locked)."""
        self._forces = check_forces(forces).copy()  # private: _tau keys its joint-force image on this object
        self._embedded = None
        H = check_step(H)
        if H != self._split[0]:
            self._split = (H, *split_step(H, self.substep))
        _, n, h = self._split
        self._prefetch(H, n, h)
        if self._mech.compiled is not None:
            self._step_compiled(H, n, h)
        else:
            self._step_python(H, n, h)

    def _step_python(self, H: float, n: int, h: float) -> None:
        t_start = self.t
        a0 = self._reused_acceleration()
        q, v = self._active_state()
        try:
            for t0, t1 in self._substep_spans(self.t, H, n, h):
                q, v = self._substep(q, v, t0, h, t1, a0)
                a0 = None
                if not (np.isfinite(q).all() and np.isfinite(v).all()):
                    raise PlantDivergedError("the integration produced a non-finite state (leg forces or substep too large?)")
                self.t = t1
                if self._locked is None:
                    q, v = self._stop_legs(q, v, t1)
                    self._stops.update(self._l0 + q[self._full.prismatic_q])
        except PlantDivergedError:
            self.t = t_start  # the state is still the one at t_start
            raise
        self._store_state(q, v)

    def _step_compiled(self, H: float, n: int, h: float) -> None:
        """The whole step in one call of the compiled stepper, which also evaluates the end (the next outputs())."""
        q, v = self._active_state()
        mech = self._mech
        rows = self._step_rows(H, n, h)
        q_end, v_end, lengths, out = mech.compiled.advance(q, v, self._held_forces(mech), h, n, rows)
        t_end = self.t + H
        if self._locked is None and self.end_stops and any(end_stops.any_beyond(row, self.params) for row in lengths):
            # a leg went past its stop: the step again one substep at a time, each put back on its stops (model.end_stops)
            per = rows.size // n
            for k, (_, t1) in enumerate(self._substep_spans(self.t, H, n, h)):
                if k > 0 or n > 1:
                    q, v, lengths, out = mech.compiled.advance(q, v, self._held_forces(mech), h, 1, rows[k * per : (k + 1) * per])
                else:
                    q, v = q_end, v_end
                q, v = self._stop_legs(q, v, t1)
                self._stops.update(self._l0 + q[self._full.prismatic_q])
            self.t = t_end
            self._store_state(q, v)  # its end evaluation is made by outputs() (the state key has changed)
            return
        if self._locked is None:
            for row in lengths:  # after each substep
                self._stops.update(row)
        self.t = t_end
        self._store_state(q_end, v_end)
        self._evaluated = (self._state_key(), self._mech, out)

    def lock_legs(self, lengths: np.ndarray | None) -> None:
        """Hold the legs at ``lengths`` [m] (re-assembling the mechanism there), or release them with None."""
        if lengths is None:
            self._locked = None
            self._mech = self._full
            return
        lengths = np.asarray(lengths, dtype=float)
        if lengths.shape != (6,) or not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
            raise PlantInputError(f"lengths: expected 6 positive finite leg lengths [m], got {lengths}")
        base = self._base(self.t).kin
        p_T, q_T = self.top_pose()
        try:
            p_T, q_T = kin.forward_kinematics(self.params, lengths, base.p, base.q, guess=(p_T, q_T))
        except kin.KinematicsError as exc:
            raise PlantInputError(f"lengths: cannot lock the legs at {np.round(lengths, 6).tolist()} m: {exc}") from None
        twist = self._carried_twist(base, p_T, q_T)
        self.q, self.v = self.assemble(base, p_T, q_T, twist[:3], kin.quat_to_rot(q_T).T @ twist[3:])
        j = self._full.joints
        reduced = pin.buildReducedModel(self._full.model, [self._full.model.getJointId(f"leg{i}_prismatic") for i in range(1, 7)], self.q)
        self._mech = self._mechanism(reduced)
        self._keep_q = np.setdiff1d(np.arange(self._full.model.nq), j.prismatic_q)
        self._keep_v = np.setdiff1d(np.arange(self._full.model.nv), j.prismatic_v)
        self._locked = lengths.copy()
        self._stops.update(self._l0 + self.q[j.prismatic_q])

    def outputs(self) -> PlantOutputs:
        """The plant's outputs at t; its one dynamics solve (for the deck wrench) is reused by the next step's first stage.

        On the compiled backend that solve is the one the last step ended with, unless the state changed since.
        """
        full = self._full
        legs = None
        if self._mech.compiled is not None:
            o = self._compiled_evaluation()
            pose, wrench, gap, energy, cond = tuple(o[i] for i in cs.POSE), o[cs.WRENCH], o[cs.GAP], o[cs.ENERGY], o[cs.COND]
            if self._locked is None:  # the reduced model of locked legs has no actuators to report
                legs = o[cs.OUTPUT_SIZE : cs.OUTPUT_SIZE + 6], o[cs.OUTPUT_SIZE + 6 : cs.OUTPUT_SIZE + 12]
        else:
            base = self._base(self.t)
            row = base.row
            wrench, gap, energy, cond, top_v = self._solve_outputs(base)
            x = self.q[full.joints.top_q]
            pose = (x[:3].copy(), _wxyz(x[3:]), top_v, self.v[full.joints.top_v][3:].copy(), row[0:3].copy(), row[3:7].copy())
        if legs is None:
            legs = self._l0 + self.q[full.prismatic_q], self.v[full.prismatic_v].copy()
        base_row = self._base_row(self.t)  # the base twist from the base motion at t (world), omega to the base frame
        return PlantOutputs(
            self.t,
            *pose,
            base_row[7:10].copy(),
            kin.quat_to_rot(base_row[3:7]).T @ base_row[10:13],
            *legs,
            closure_residual=float(gap),
            deck_wrench=wrench,
            energy=float(energy),
            jacobian_cond=float(cond),
            end_stop=self._stops.active.copy(),
            end_stop_hits=self._stops.hits,
        )

    # ---- state and assembly ---------------------------------------------------------
    def top_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Top centre position [m] and scalar-first quaternion."""
        x = self.q[self._full.joints.top_q]
        return x[:3].copy(), _wxyz(x[3:])

    def set_top_state(self, p: np.ndarray, q: np.ndarray, v: np.ndarray, omega: np.ndarray) -> None:
        """Put the top at pose (p, q) with world velocity v of its centre and body angular velocity omega; legs follow.

        Only while the legs are free (locked legs fix the top's motion).
        """
        if self._locked is not None:
            raise PlantInputError("set_top_state: the legs are locked; release them with lock_legs(None) first")
        self.q, self.v = self.assemble(self._base(self.t).kin, p, q, v, omega)

    def assemble(
        self, base: BaseKinematics, p_T: np.ndarray, q_T: np.ndarray, v_T: np.ndarray, omega_T: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Full-model (q, v) with the base at ``base`` and the top at the given pose and twist, all closures satisfied.

        Legs: each universal joint points its leg at the top anchor, the prismatic joint spans the
        distance (exact), and the leg joint rates make every tip move with its anchor (a 3 x 3 solve per leg).
        """
        q_T = np.asarray(q_T, dtype=float)
        q_T = q_T / np.linalg.norm(q_T)
        mech = self._full
        model, data, j = mech.model, mech.data, mech.joints
        q = pin.neutral(model)
        v = np.zeros(model.nv)
        mech.set_base(q, v, _BaseState(base))
        q[j.top_q] = np.concatenate([p_T, _xyzw(q_T)])
        R_T = kin.quat_to_rot(q_T)
        v[j.top_v] = np.concatenate([R_T.T @ np.asarray(v_T, dtype=float), omega_T])
        oMb = pin.XYZQUATToSE3(q[j.base_q])
        anchors = (R_T @ self.params.top_anchors.T).T + p_T
        for leg in range(6):
            u1 = model.getJointId(f"leg{leg + 1}_u1")
            frame = oMb * model.jointPlacements[u1]
            u = frame.rotation.T @ (anchors[leg] - frame.translation)
            length = np.linalg.norm(u)
            ux, uy, uz = u / length
            # leg direction Rx(a) Ry(b) e_z = (sin b, -sin a cos b, cos a cos b)
            q[model.idx_qs[u1]] = np.arctan2(-uy, uz)
            q[model.idx_qs[u1] + 1] = np.arcsin(np.clip(ux, -1.0, 1.0))
            q[model.idx_qs[u1] + 2] = length - self._l0[leg]
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for leg in range(6):
            J_tip = pin.getFrameJacobian(model, data, mech.tip_frames[leg], pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
            J_anchor = pin.getFrameJacobian(model, data, mech.anchor_frames[leg], pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
            cols = slice(model.idx_vs[model.getJointId(f"leg{leg + 1}_u1")], model.idx_vs[model.getJointId(f"leg{leg + 1}_u1")] + 3)
            rest = (J_anchor - J_tip) @ v  # leg columns of v are still zero
            v[cols] = np.linalg.solve(J_tip[:, cols], rest)
        return q, v

    def closure_residual(self) -> float:
        """[m] largest distance between a piston tip and its top anchor."""
        mech = self._full
        pin.framesForwardKinematics(mech.model, mech.data, self.q)
        return max(
            float(np.linalg.norm(mech.data.oMf[a].translation - mech.data.oMf[b].translation))
            for a, b in zip(mech.tip_frames, mech.anchor_frames, strict=True)
        )

    def energy(self) -> float:
        """[J] kinetic + gravity potential energy of top, legs and payload (the base excluded)."""
        mech = self._full
        base = self._base(self.t)
        mech.set_payload(self.params, self.t, base.payload_share)
        model, data = mech.model, mech.data
        # the model's base body is massless (see _Mechanism), so these are the energies of everything but the base
        return float(pin.computeMechanicalEnergy(model, data, self.q, self.v))

    def accelerations(
        self, t: float, p: np.ndarray, q: np.ndarray, v: np.ndarray, omega: np.ndarray, forces: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """At the state (top pose, world v, body omega; legs assembled) with leg forces: (world acc of the top centre, body angular acc).

        Same contract as :meth:`model.rigid.RigidPlant.accelerations`; uses only Pinocchio's dynamics (damping included).
        """
        forces = check_forces(forces)
        base = self._base(t)
        qq, vv = self.assemble(base.kin, p, q, v, omega)
        mech = self._full
        mech.set_payload(self.params, t, base.payload_share)
        mech.set_base(qq, vv, base)
        a = mech.acceleration(qq, vv, self._tau(mech, t, qq, vv, forces))
        j = mech.joints
        a_top, v_top = a[j.top_v], vv[j.top_v]
        R = kin.quat_to_rot(q / np.linalg.norm(q))
        # Pinocchio's free-flyer acceleration is spatial (body frame): classical = dv + w x v
        return R @ (a_top[:3] + kin.cross(v_top[3:], v_top[:3])), a_top[3:].copy()

    def holding_forces(self) -> np.ndarray:
        """[N] leg forces that hold the current configuration at rest (zero velocities, base still): g(q) = S f + J_c^T lambda."""
        mech = self._full
        mech.set_payload(self.params, self.t)
        model, data, j = mech.model, mech.data, mech.joints
        v0 = np.zeros(model.nv)
        mech.datas[0].contact_acceleration_desired = pin.Motion.Zero()
        mech.acceleration(self.q, v0, np.zeros(model.nv))  # runs each constraint's calc so the Jacobian is valid
        Jc = pin.getConstraintsJacobian(model, data, mech.models, mech.datas)
        g = pin.computeGeneralizedGravity(model, data, self.q)
        S = np.zeros((model.nv, 6))
        S[j.prismatic_v, np.arange(6)] = 1.0
        return np.linalg.solve(np.hstack([S, Jc.T]), g)[:6]

    # ---- internals ------------------------------------------------------------------
    def _stop_legs(self, q: np.ndarray, v: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) of the full model with every leg past its stop put back on it (:mod:`model.end_stops`); as given when none is.

        Position: the nearest top pose with those legs at their stop, then :meth:`assemble` with the top's twist.
        Velocity: the inelastic impulse in the full model's mass metric, keeping the base's velocity and the closures.
        """
        mech = self._full
        j = mech.joints
        lengths = self._l0 + q[mech.prismatic_q]
        if not (self.end_stops and end_stops.any_beyond(lengths, self.params)):
            return q, v
        state = self._base(t)
        base = state.kin
        mech.set_payload(self.params, t, state.payload_share)  # the mass matrix at t (the compiled loop leaves it elsewhere)
        x = q[j.top_q]
        p_T, q_T = x[:3].copy(), _wxyz(x[3:])
        R_T = kin.quat_to_rot(q_T)
        v_T, omega_T = R_T @ v[j.top_v][:3], v[j.top_v][3:].copy()
        p_T, q_T = end_stops.stopped_pose(self.params, lengths, p_T, q_T, base.p, base.q)
        q, v = self.assemble(base, p_T, q_T, v_T, omega_T)
        model, data = mech.model, mech.data
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        closures = [
            pin.getFrameJacobian(model, data, tip, world)[:3] - pin.getFrameJacobian(model, data, anchor, world)[:3]
            for tip, anchor in zip(mech.tip_frames, mech.anchor_frames, strict=True)
        ]
        kept = np.vstack([np.eye(model.nv)[j.base_v], *closures])
        D = np.eye(model.nv)[j.prismatic_v]
        v, _ = end_stops.inelastic_impulse(M, kept, D, np.zeros(6), v, self._l0 + q[mech.prismatic_q], self.params)
        return q, v

    def _carried_twist(self, base: BaseKinematics, p_T: np.ndarray, q_T: np.ndarray | None = None) -> np.ndarray:
        """World twist [v; w] of the top that keeps every leg length constant while the base moves (-J_T^-1 J_B twist_B)."""
        q_T = base.q if q_T is None else q_T
        J = kin.jacobian(self.params, p_T, q_T, base.p, base.q)
        return np.linalg.solve(J[:, :6], -J[:, 6:] @ np.concatenate([base.v, base.omega]))

    def _base(self, t: float) -> _BaseState:
        """The base at t, cached: a Runge-Kutta step asks for the same instants several times, outputs() once more.

        From the batch of :meth:`_prefetch` when t is one of its nodes, else one call of the base motion.
        """
        state = self._base_cache.get(t)
        if state is None:
            if len(self._base_cache) > 8:
                self._base_cache.clear()
            row = self._base_rows.get(t)
            if row is None:
                state = _BaseState(self.base_motion(t))
                state.payload_share = _payload_share(self.params, t) if self._has_payload else 0.0
            else:
                state = _BaseState(BaseKinematics(row[0:3], row[3:7], row[7:10], row[10:13], row[13:16], row[16:19]))
                state.payload_share = float(row[19])
                state._row = row
            self._base_cache[t] = state
        return state

    def _prefetch(self, H: float, n: int, h: float) -> None:
        """Evaluate the base at the nodes of this step and the next :data:`PREFETCH_STEPS` in one vectorised call.

        Only when this step's end node is not known yet. The node times are predicted with the float operations that
        :meth:`step` will use, so they are the same numbers; a prediction that misses (another H) costs a new batch, never
        a wrong base.
        """
        if self.t + H in self._base_rows:
            return
        if n == 1:  # the usual case, vectorised: np.add.accumulate adds in sequence, as step() advances t (same floats)
            t = np.add.accumulate(np.concatenate(([self.t], np.full(PREFETCH_STEPS, H))))
            t0, t1 = t[:-1], t[1:]
            later = [] if self.integrator == "euler" else [t1 if ci == 1.0 else t0 + ci * h for _, ci in _PLANS[self.integrator][0]]
            node_times = np.column_stack([t0, *later, t1])  # one row per step: its nodes, as _node_times gives them
            starts = t0.tolist()
        else:
            starts, rows_of_times, t = [], [], self.t
            for _ in range(PREFETCH_STEPS):
                spans = self._substep_spans(t, H, n, h)
                starts.append(t)
                rows_of_times.append([ti for t0, t1 in spans for ti in self._node_times(t0, h, t1)])
                t = spans[-1][1]
            node_times = np.array(rows_of_times)
        times, where = np.unique(node_times, return_inverse=True)
        rows = np.empty((times.size, 20))
        rows[:, :19] = sample(self.base_motion, times)
        ramp = self.params.payload.ramp_time
        # as _payload_share, elementwise (same floats: one division, then the clip)
        rows[:, 19] = (1.0 if ramp <= 0.0 else np.clip(times / ramp, 0.0, 1.0)) if self._has_payload else 0.0
        self._base_rows = dict(zip(times.tolist(), rows, strict=True))
        # each step's rows as the compiled stepper takes them (its n substeps' in order), gathered in one indexing operation
        blocks = rows[where.reshape(node_times.shape)].reshape(PREFETCH_STEPS, -1)
        self._node_blocks = dict(zip(zip(starts, [H] * PREFETCH_STEPS, strict=True), blocks, strict=True))

    def _active_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) of the active mechanism; the full model's are the state arrays themselves (never written in place)."""
        if self._locked is None:
            return self.q, self.v
        return self.q[self._keep_q], self.v[self._keep_v]

    def _store_state(self, q: np.ndarray, v: np.ndarray) -> None:
        if self._locked is None:
            self.q, self.v = q, v
        else:
            self.q[self._keep_q] = q
            self.v[self._keep_v] = v

    def _tau(self, mech: _Mechanism, t: float, q: np.ndarray, v: np.ndarray, forces: np.ndarray) -> np.ndarray:
        """Joint forces: leg forces minus the legs' viscous damping, plus the hook's (all zero while the legs are locked)."""
        if self._locked is not None and mech is not self._full:
            return np.zeros(mech.model.nv)
        if forces is self._forces:  # the step's own copy: its joint-force image is built once per step
            embedded = self._embedded_forces()
        else:
            embedded = np.zeros(mech.model.nv)
            embedded[mech.prismatic_v] = forces
        tau = embedded - self._damping_v * v  # the damping vector is zero but on the actuator rows
        if self.leg_force_hook is not None:
            rates = v[mech.prismatic_v]
            tau[mech.prismatic_v] += np.asarray(self.leg_force_hook(t, self._l0 + q[mech.prismatic_q], rates), dtype=float)
        return tau

    def _derivative(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Joint accelerations at (t, q, v); writes the prescribed base state into q and v first."""
        mech = self._mech
        base = self._base(t)
        mech.set_payload(self.params, t, base.payload_share)
        mech.set_base(q, v, base)
        self._last_tau = self._tau(mech, t, q, v, self._forces)
        return mech.acceleration(q, v, self._last_tau)

    def _state_key(self) -> tuple:
        """Identifies the current state by value (so that a state changed in place is never mistaken for the old one)."""
        return self.t, self.q.tobytes(), self.v.tobytes()

    def _reused_acceleration(self) -> np.ndarray | None:
        """The accelerations at the current state and forces from the outputs() solve there, or None if there is none.

        Same (t, q, v), other leg forces: the dynamics are affine in tau, so one back-substitution with the factored
        KKT matrix gives them exactly (:meth:`_Mechanism.acceleration_change`). Only valid while that factorisation
        is the mechanism's last one.
        """
        last, self._last_eval = self._last_eval, None
        if last is None:
            return None
        key, mech, solves, tau, a = last
        if mech is not self._mech or mech.solves != solves or key != self._state_key():
            return None
        q, v = self._active_state()
        dtau = self._tau(mech, self.t, q, v, self._forces) - tau
        if not dtau.any():
            return a
        return a + mech.acceleration_change(dtau)

    def _substep(
        self, q0: np.ndarray, v0: np.ndarray, t: float, h: float, t1: float, a0: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """One Runge-Kutta (Munthe-Kaas on the top free-flyer) or semi-implicit Euler step from t to t1 = t + h.

        ``a0``, when given, is the derivative at (t, q0, v0) already known (from the outputs() solve).
        q0 and v0 are not modified (beyond their base coordinates, rewritten with the same prescribed values).
        """
        mech = self._mech
        model, top_v = mech.model, mech.joints.top_v
        if a0 is None:
            a0 = self._derivative(t, q0, v0)
        if self.integrator == "euler":
            v1 = v0 + h * a0
            q1 = pin.integrate(model, q0, h * v1)
            mech.set_base(q1, v1, self._base(t1))
            return q1, v1
        stages, weights = _PLANS[self.integrator]
        du, dv = [v0], [a0]  # stage derivatives of the Lie-algebra increment u and of v
        for (terms, _), ti in zip(stages, self._node_times(t, h, t1)[1:-1], strict=True):
            u = _stage_sum(du, terms, h)
            vi = v0 + _stage_sum(dv, terms, h)
            qi = pin.integrate(model, q0, u)
            ai = self._derivative(ti, qi, vi)
            # Munthe-Kaas: the top's body velocity is v = Jexp6(u) u' (pin.Jlog6(exp6(u)), its inverse in theory,
            # loses 8 digits at |u| ~ 1e-3, a typical increment here); LAPACK's gesv directly, np.linalg.solve costs ~5x more
            vi[top_v] = lapack.dgesv(pin.Jexp6(u[top_v]), vi[top_v])[2]
            du.append(vi)
            dv.append(ai)
        # the update of u and of v in one product: [b 0; 0 b] [du; dv] (a few numpy calls instead of 2 per stage)
        increment = h * (weights @ np.array(du + dv))
        q1 = pin.integrate(model, q0, increment[0])
        v1 = v0 + increment[1]
        mech.set_base(q1, v1, self._base(t1))
        return q1, v1

    def _compiled_evaluation(self) -> np.ndarray:
        """The compiled stepper's evaluation at the current state (:meth:`model.compiled_stepper.CompiledStepper.evaluate`):
        the one the last step ended with when the state is still that step's end, else a new one. A fresh array per call."""
        mech = self._mech
        evaluated = self._evaluated
        if evaluated is not None and evaluated[1] is mech and evaluated[0] == self._state_key():
            return evaluated[2].copy()
        # the active mechanism's energy: with locked legs the reduced model's, the same bodies and motion as the full one
        out = mech.compiled.evaluate(*self._active_state(), self._held_forces(mech), self._base_row(self.t))
        self._evaluated = (self._state_key(), mech, out)
        return out.copy()

    def _solve_outputs(self, base: _BaseState) -> tuple[np.ndarray, float, float, float, np.ndarray]:
        """Python loop: (deck wrench [N, N m] (world, torque about the base origin), closure gap [m], energy [J], cond(J_T),
        world velocity of the top centre) at the current state, base ``base`` (the one at t).

        From one dynamics evaluation. The base's Newton-Euler equations in its own frame, with the constraint force f_c
        the world applies to it, give f_mech = I_B (a_B - a_g) + v_B x* I_B v_B - f_c; the model's base body is massless
        (see _Mechanism), so f_mech = -f_c (the base's own inertia and weight removed by construction). The compiled
        stepper computes the same from its solve. The solve is kept for the next step's first stage (:meth:`_reused_acceleration`).
        """
        mech = self._mech
        key = self._state_key()
        a = self._derivative(self.t, *self._active_state())
        self._last_eval = (key, mech, mech.solves, self._last_tau, a)
        f_c = mech.data.lambda_c[:6].reshape(2, 3)
        px, py, pz, x, y, z, w = self.q[self._full.joints.top_q].tolist()
        R_T = kin.quat_to_rot(np.array((w, x, y, z)))
        cond = _cond(_top_jacobian(R_T, (px, py, pz), self._top_anchors, base.base_anchors(self.params)))
        top_v = R_T @ self.v[self._full.joints.top_v][:3]
        return -(f_c @ base.R.T).reshape(6), mech.closure_gap(), self.energy(), cond, top_v

    def _choose_backend(self, backend: str) -> str:
        if backend not in BACKENDS:
            raise PlantInputError(f"backend: expected one of {BACKENDS}, got {backend!r}")
        if backend == "python" or (backend == "auto" and self.leg_force_hook is not None):
            return "python"
        if backend == "compiled" and self.leg_force_hook is not None:
            raise PlantInputError("backend: 'compiled' cannot call a leg_force_hook (a Python callable); use 'python' or 'auto'")
        try:
            load_library()
        except CompiledStepperError as exc:
            if backend == "compiled":
                raise
            warnings.warn(f"the compiled multibody stepper is unavailable, integrating in Python (~4x slower): {exc}", stacklevel=3)
            return "python"
        return "compiled"

    def _mechanism(self, model: pin.Model) -> _Mechanism:
        return _Mechanism(model, self.params, self._baumgarte, self.integrator if self.backend == "compiled" else None)

    def _held_forces(self, mech: _Mechanism) -> np.ndarray:
        """The held leg forces as the compiled stepper of ``mech`` takes them (none for the locked legs' reduced model)."""
        return self._forces if mech is self._full else mech.no_forces

    def _embedded_forces(self) -> np.ndarray:
        """The held leg forces as joint forces of the full model (Python loop), built once per step."""
        if self._embedded is None:
            self._embedded = np.zeros(self._full.model.nv)
            self._embedded[self._full.prismatic_v] = self._forces
        return self._embedded

    @staticmethod
    def _substep_spans(t: float, H: float, n: int, h: float) -> list[tuple[float, float]]:
        """(start, end) of the n substeps of the step from t: length h, the last ending at t + H exactly. Both loops and the
        prefetch take their times from here, so they meet the same floats."""
        t_end, spans = t + H, []
        for k in range(n):
            t1 = t_end if k == n - 1 else t + h
            spans.append((t, t1))
            t = t1
        return spans

    def _node_times(self, t: float, h: float, t1: float) -> tuple[float, ...]:
        """The base nodes of one substep from t to t1: one per stage (the first at t; :meth:`_substep` evaluates these), then t1."""
        if self.integrator == "euler":
            return t, t1
        return (t, *(t1 if ci == 1.0 else t + ci * h for _, ci in _PLANS[self.integrator][0]), t1)

    def _base_row(self, t: float) -> np.ndarray:
        """The base node at t as the compiled stepper takes it (:attr:`_BaseState.row`), from the prefetched batch when it has it."""
        row = self._base_rows.get(t)
        return self._base(t).row if row is None else row

    def _step_rows(self, H: float, n: int, h: float) -> np.ndarray:
        """The compiled stepper's base rows for the step from t: per substep (:meth:`_substep_spans`) its :meth:`_node_times`,
        from the prefetched batch when it has them."""
        block = self._node_blocks.get((self.t, H))
        if block is None:
            spans = self._substep_spans(self.t, H, n, h)
            block = np.concatenate([self._base_row(ti) for t0, t1 in spans for ti in self._node_times(t0, h, t1)])
        return block


def _stage_sum(x: list[np.ndarray], terms: tuple[tuple[int, float], ...], h: float) -> np.ndarray:
    """h * sum_k w_k x[k] over the ``(k, w_k)`` terms (the nonzero weights of a Runge-Kutta stage)."""
    (k, w), *rest = terms
    out = (h * w) * x[k]
    for k, w in rest:
        out += (h * w) * x[k]
    return out


def _plan(rows: tuple[tuple[float, ...], ...], b: tuple[float, ...], c: tuple[float, ...]) -> tuple[tuple, np.ndarray]:
    """A Butcher tableau as ((nonzero terms of row i, node c_i) per stage after the first, the update's [b 0; 0 b])."""

    def terms(weights: tuple[float, ...]) -> tuple[tuple[int, float], ...]:
        return tuple((k, w) for k, w in enumerate(weights) if w)

    update = np.zeros((2, 2 * len(b)))
    update[0, : len(b)] = update[1, len(b) :] = b
    return tuple((terms(row), ci) for row, ci in zip(rows, c[1:], strict=True)), update


_PLANS = {name: _plan(*tableau) for name, tableau in _STAGES.items()}


def _tableau(integrator: str) -> tuple[np.ndarray, np.ndarray] | None:
    """(A, b) of an integrator's Butcher tableau for the compiled stepper; None for semi-implicit Euler."""
    if integrator == "euler":
        return None
    rows, b, _ = _STAGES[integrator]
    A = np.zeros((len(b), len(b)))
    for i, row in enumerate(rows, start=1):
        A[i, : len(row)] = row
    return A, np.array(b)


def _top_jacobian(
    R_T: np.ndarray, p_T: tuple[float, float, float], top_anchors: list[tuple[float, float, float]], base_anchors: np.ndarray
) -> np.ndarray:
    """J_T of :func:`model.kinematics.top_jacobian` (rows ``[n_i, (R_T a_i) x n_i]``, world angular columns).

    From the top's rotation and centre, the top anchors a_i (top frame) and the world base anchors; in plain floats,
    since on 6 x 3 arrays each numpy call costs more than the arithmetic (this is ~4x faster than the array form).
    """
    (r11, r12, r13), (r21, r22, r23), (r31, r32, r33) = R_T.tolist()
    px, py, pz = p_T
    rows = []
    for (ax, ay, az), (bx, by, bz) in zip(top_anchors, base_anchors.tolist(), strict=True):
        wx, wy, wz = r11 * ax + r12 * ay + r13 * az, r21 * ax + r22 * ay + r23 * az, r31 * ax + r32 * ay + r33 * az
        lx, ly, lz = wx + px - bx, wy + py - by, wz + pz - bz
        length = math.sqrt(lx * lx + ly * ly + lz * lz)
        nx, ny, nz = lx / length, ly / length, lz / length
        rows.append((nx, ny, nz, wy * nz - wz * ny, wz * nx - wx * nz, wx * ny - wy * nx))
    return np.array(rows)


def _cond(J: np.ndarray) -> float:
    """2-norm condition number of a square matrix (LAPACK's singular values directly: np.linalg.cond costs ~5x more here)."""
    s = lapack.dgesdd(J, compute_uv=0)[1]
    return float(s[0] / s[-1]) if s[-1] > 0 else math.inf
