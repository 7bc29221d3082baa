"""The closed-chain multibody plant: base, six U-P-S legs with mass, top, in Pinocchio (the :class:`model.plant.Plant` API).

The mechanism (:mod:`model.mechanism`) hangs off the prescribed base: its state ``(q, v)`` is that of the fixed
model in the base frame (per leg a universal joint and the prismatic actuator, the top's free-flyer relative to the
base; nv = 24), the base's motion enters as an exact generalised force, and the dynamics are solved with the 18
loop-closure rows (``pinocchio.constraintDynamics`` in the Python loop, the same reduced system by hand in the C++
one), Baumgarte-stabilised: ``e'' + Kd e' + Kp e = 0``, ``Kp = w^2``, ``Kd = 2 w``, ``w`` = ``baumgarte_rate``, by
default ``BAUMGARTE_STEPS_RATE / substep``.

Time is a grid: the plant counts its steps k since the last change of the communication step H, and its time is
``t0 + k H`` (:mod:`model.base_nodes`). Integration: an explicit Runge-Kutta :class:`model.integrators.Tableau` on the Lie
group (Munthe-Kaas on the top), the same in the Python reference loop (:func:`model.integrators.lie_rk_step`) and the
compiled one (:mod:`model.compiled_stepper`, stepped in place: :mod:`model.compiled_run`), which agree to rounding. Why RK3
at 10 ms is the default: cosim/RESULTS.md, "Speed". End stops: a leg that passes its stroke in a substep is put back on
its stop at the substep's end with an inelastic impulse (:mod:`model.end_stops`); the compiled loop then redoes the step
one substep at a time. Locked legs (the paper's uncontrolled baseline): :meth:`MultibodyPlant.lock_legs` re-assembles
the mechanism at the requested leg lengths on the reduced model (prismatic joints frozen); ``lock_legs(None)`` releases
them. Outputs (:class:`model.signals.PlantOutputs`): the deck wrench is the mechanism's wrench on the base (world,
torque about the base origin), the energy that of top, legs and payload. Pinocchio's ``[x, y, z, w]`` quaternions stay
inside the model modules.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from model import compiled_stepper as cs
from model import end_stops
from model import kinematics as kin
from model.backend import BACKENDS, choose_backend
from model.base_motion import BaseMotion, PaperWaves
from model.base_nodes import BaseNode, NodeGrid, base_part, node_row
from model.compiled_outputs import STOPS, fill_outputs
from model.compiled_run import InPlaceStepper
from model.integrators import TABLEAUX, Tableau, lie_rk_step, tableau
from model.mechanism import Mechanism
from model.multibody_queries import FreeMechanismQueries
from model.parameters import StewartParameters
from model.plant import EndStopMonitor, PlantDivergedError, PlantInputError, check_forces, check_step, split_step
from model.plant_state import carried_home, locked_state, stop_legs, top_accelerations
from model.scale import jacobian_condition
from model.signals import PlantOutputs

__all__ = ["BACKENDS", "BAUMGARTE_STEPS_RATE", "DEFAULT_INTEGRATOR", "DEFAULT_SUBSTEP", "INTEGRATORS", "LegForceHook", "MultibodyPlant"]

DEFAULT_SUBSTEP = 1e-2
"""[s] default substep (one substep per 10 ms communication step)."""
DEFAULT_INTEGRATOR = "rk3"
"""Kutta's third-order method (the accuracy and cost figures behind the choice: cosim/RESULTS.md, ``python -m model.bench``)."""
BAUMGARTE_STEPS_RATE = 0.2
"""default Baumgarte rate times substep: the closure error decays over ~5 substeps."""
INTEGRATORS = tuple(TABLEAUX)
LegForceHook = Callable[[float, np.ndarray, np.ndarray], np.ndarray]
"""``hook(t, leg_lengths, leg_rates) -> extra leg forces [N]``, evaluated at every dynamics evaluation."""


class MultibodyPlant(FreeMechanismQueries):
    """Closed-chain Pinocchio plant with the :class:`model.plant.Plant` interface.

    ``substep`` [s] is the fixed integration step inside a communication step; ``integrator`` one of
    :data:`INTEGRATORS` or a :class:`model.integrators.Tableau`; ``baumgarte_rate`` [rad/s] the closure drift-control
    rate; ``leg_force_hook`` adds leg forces at every dynamics evaluation (e.g. a conservative leg spring);
    ``backend`` one of :data:`BACKENDS` (the one in use is :attr:`backend`); ``end_stops``: a leg that passes its
    stroke is stopped there (with False the stops are only counted).

    The state :attr:`q`, :attr:`v` (read-only arrays) is the fixed model's of the free legs (:attr:`mechanism` while
    the legs are free), in the base frame; :meth:`world_state` gives the full model's, in the world.
    """

    def __init__(
        self,
        params: StewartParameters,
        base_motion: BaseMotion | None = None,
        substep: float = DEFAULT_SUBSTEP,
        t0: float = 0.0,
        *,
        integrator: str | Tableau = DEFAULT_INTEGRATOR,
        baumgarte_rate: float | None = None,
        leg_force_hook: LegForceHook | None = None,
        backend: str = "auto",
        end_stops: bool = True,
    ) -> None:
        self.params = params
        self.end_stops = end_stops
        self.base_motion = base_motion if base_motion is not None else PaperWaves(sigma_p=params.sigma_p)
        self.substep = check_step(substep)
        self.integrator = integrator if isinstance(integrator, str) else "tableau"
        """the integrator's name (``"tableau"`` for a :class:`model.integrators.Tableau` given directly)."""
        try:
            self.method = tableau(integrator)
        except ValueError as exc:
            raise PlantInputError(str(exc)) from None
        rate = BAUMGARTE_STEPS_RATE / self.substep if baumgarte_rate is None else baumgarte_rate
        if not (np.isfinite(rate) and rate >= 0):
            raise PlantInputError(f"baumgarte_rate: expected a non-negative finite rate [rad/s], got {baumgarte_rate!r}")
        self._baumgarte = (rate**2, 2.0 * rate)
        self.leg_force_hook = leg_force_hook
        self.backend = choose_backend(backend, self.leg_force_hook is not None)
        self.free = Mechanism(params, self._baumgarte)
        """the mechanism with free legs (its fixed model is the one of :attr:`q`, :attr:`v`)."""
        self.mechanism: Mechanism = self.free
        """the mechanism in use: :attr:`free`, or the reduced one while the legs are locked."""
        self._l0 = self.free.leg_offsets
        self._start = float(t0)
        self._initial = carried_home(self.free, params, BaseNode(node_row(self.base_motion, params, self._start), params.gravity))
        self.reset()

    def reset(self) -> None:
        """Back to the constructed state: t0, the legs free at the home pose carried by the base, no end-stop entries, a new
        compiled stepper and node grid (nothing of an earlier run kept: the same bits as a new plant)."""
        self.mechanism = self.free
        self._stepper = self._make_stepper(self.free)
        self._locked: np.ndarray | None = None
        self._keep_q = self._keep_v = np.zeros(0, dtype=np.intp)  # the free mechanism's q, v indices kept while locked
        self._stops = EndStopMonitor(self.params)
        self._t0, self._k = self._start, 0  # time = t0 + k H on the current grid
        self._grid: NodeGrid | None = None
        self._forces = np.zeros(6)
        self._qa: np.ndarray | None = None  # the state's arrays (q, v): None while it lives in the stepper only (in place)
        self._va: np.ndarray | None = None
        self._set_state(*self._initial)  # copies; the compiled stepper's evaluation (none yet) invalidated

    # ---- time and state --------------------------------------------------------------
    @property
    def t(self) -> float:
        """[s] the plant's time, ``t0 + k H`` on its grid."""
        return self._grid.time(self._k) if self._grid is not None else self._t0

    @property
    def steps(self) -> int:
        """communication steps taken on the current grid (since the start or the last change of H)."""
        return self._k

    def node(self) -> BaseNode:
        """The prescribed base at :attr:`t`."""
        return BaseNode(self._row(), self.params.gravity)

    def _row(self) -> np.ndarray:
        """The base's node row at :attr:`t` (:mod:`model.base_nodes`)."""
        return self._grid.start(self._k) if self._grid is not None else node_row(self.base_motion, self.params, self._t0)

    @property
    def q(self) -> np.ndarray:
        """The fixed model's configuration (read-only; a new array after each step, made when first read)."""
        return self._state()[0]

    @property
    def v(self) -> np.ndarray:
        """The fixed model's velocity (read-only; a new array after each step, made when first read)."""
        return self._state()[1]

    def _state(self) -> tuple[np.ndarray, np.ndarray]:
        if self._qa is None or self._va is None:  # in place: the arrays made from the stepper's buffers on first read
            assert self._stepper is not None
            self._qa, self._va = self._stepper.state_copy()
        return self._qa, self._va

    def _set_state(self, q: np.ndarray, v: np.ndarray, fresh: bool = False) -> None:
        """The new state (copied unless ``fresh``: arrays nobody else holds), read-only; the compiled evaluation invalidated."""
        self._qa, self._va = (q, v) if fresh else (np.array(q, dtype=float), np.array(v, dtype=float))
        self._qa.setflags(write=False)
        self._va.setflags(write=False)
        self._evaluated: np.ndarray | None = None  # the compiled stepper's evaluation at the current state, if still valid
        # the stepper's state buffers hold the state (its last step was an in-place one); its outputs vector holds the outputs
        self._in_place = self._y_valid = False

    def _active(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) of the mechanism in use."""
        if self._locked is None:
            return self.q, self.v
        return self.q[self._keep_q], self.v[self._keep_v]

    def _store(self, q: np.ndarray, v: np.ndarray) -> None:
        """Store the active mechanism's new (q, v), fresh arrays."""
        if self._locked is not None:
            q_all, v_all = self.q.copy(), self.v.copy()
            q_all[self._keep_q], v_all[self._keep_v] = q, v
            q, v = q_all, v_all
        self._set_state(q, v, fresh=True)

    @property
    def compiled_stepper(self) -> InPlaceStepper | None:
        """The compiled stepper of the mechanism in use (None on the Python backend)."""
        return self._stepper

    # ---- Plant interface ------------------------------------------------------------
    def step(self, forces: np.ndarray, H: float) -> None:
        """Integrate [t, t + H] with the leg forces held (ignored while the legs are locked)."""
        grid, stepper = self._grid, self._routine(H)
        if grid is not None and stepper is not None:
            # the common step (the paper's waves, evaluated by the C++ side): the forces checked there (finite) and held there
            status = stepper.run_at(self._k, forces)
            self._forces = stepper.held_forces
            return self._stepped(grid, stepper, status)
        self._forces = check_forces(np.array(forces, dtype=float))  # a copy: the caller may reuse its array
        grid = self._grid
        if grid is None or H != grid.H:  # the step checked once per grid (a NaN or a non-number differs from every H)
            H = check_step(H)
            n, _ = split_step(H, self.substep)
            self._t0, self._k = self.t, 0
            grid = self._grid = NodeGrid(self.base_motion, self.params, self.method, self._t0, H, n)
        if self._stepper is not None:
            self._step_compiled(grid, self._stepper)
        else:
            self._step_python(grid)

    def _step_python(self, grid: NodeGrid) -> None:
        """The reference loop: per substep, :func:`model.integrators.lie_rk_step` with the base at its stages' nodes."""
        mech, k, h, m = self.mechanism, self._k, grid.H / grid.n, grid.rows_per_substep
        q, v = self._active()
        times = (grid.t0 + (k + grid.fractions) * grid.H).reshape(grid.n, m)  # the nodes' times, as the grid computes them
        for j in range(grid.n):
            nodes = [BaseNode(row, self.params.gravity) for row in grid.substep(k, j)]

            def derivative(i: int, qi: np.ndarray, vi: np.ndarray, nodes: list[BaseNode] = nodes, t: np.ndarray = times[j]) -> np.ndarray:
                return mech.acceleration(nodes[i], qi, vi, self._tau(mech, float(t[i]), qi, vi, self._forces))

            q, v = lie_rk_step(self.method, mech.fixed, q, v, h, derivative, mech.top_v)
            if not (np.isfinite(q).all() and np.isfinite(v).all()):
                raise PlantDivergedError("the integration produced a non-finite state (leg forces or substep too large?)")
            if self._locked is None:
                q, v = self._stop(q, v, nodes[-1])
        self._k += 1
        self._store(q, v)

    def _step_compiled(self, grid: NodeGrid, stepper: InPlaceStepper) -> None:
        """The step in one call of the compiled stepper, its end evaluated too (free legs: in place, :mod:`model.compiled_run`)."""
        self._evaluated, self._y_valid = None, False  # the stepper writes the buffers they refer to (and may fail half-way)
        if self._locked is not None:
            q_end, v_end, _, out, _ = stepper.advance(*self._active(), np.zeros(0), grid.H / grid.n, grid.n, grid.block(self._k))
            self._k += 1
            self._store(q_end, v_end)
            self._evaluated = out
            return
        if not (self._in_place and stepper.in_place):  # the state into the stepper (unless it holds it from its last step)
            stepper.load_state(*self._state())
            self._in_place = True
        self._stepped(grid, stepper, stepper.step(grid, self._k, self._forces))

    def _stepped(self, grid: NodeGrid, stepper: InPlaceStepper, flags: int, steps: int = 1) -> None:
        """After an in-place step with these stop flags (< 0: it failed, the state kept): the end stops' monitor and the
        outputs from the stepper's, or the step redone substep by substep when a leg passed its stop (``steps``: as many
        routine steps, flags 0 and no leg on its stop, at once)."""
        if flags < 0:
            self._evaluated, self._y_valid = None, False
            raise stepper.failure(flags)
        if not (self.end_stops and flags & cs.PAST_STOP):
            if flags & cs.ON_STOP or self._stops.any_active:  # the monitor only changes near a stop
                for row in stepper.lengths:  # after each substep
                    self._stops.update(row)
            self._k += steps
            self._qa = self._va = None  # the new state is the stepper's
            self._evaluated, self._y_valid = stepper.evaluation, True
            return
        q, v = stepper.start_state()  # past a stop: the step again substep by substep, each put back on its stops (end_stops)
        n, h, forces = grid.n, grid.H / grid.n, self._forces
        for j in range(n):
            if j > 0 or n > 1:
                q, v, _, _, _ = stepper.advance(q, v, forces, h, 1, grid.substep(self._k, j))
            else:
                q, v = (x.copy() for x in stepper.state)
            q, v = self._stop(q, v, BaseNode(grid.substep(self._k, j)[-1], self.params.gravity))
        self._k += 1
        self._store(q, v)  # its end evaluation is made by outputs()

    def in_place_block(self, H: float) -> InPlaceStepper | None:
        """The compiled stepper when the next steps of H may be its routine calls made by a compiled loop (:meth:`InPlaceStepper.run_call`;
        ``y`` current with its end stops' part, no leg on its stop), else None; told of them by :meth:`stepped_in_place`."""
        stepper = self._routine(H)
        if stepper is None or self._stops.any_active or not self._y_valid:
            return None
        self._current_stops(stepper)
        return stepper

    def _routine(self, H: float) -> InPlaceStepper | None:
        """The compiled stepper when a step of H is its routine ``stepper_run_at`` (its own waves' grid, state in place)."""
        grid, stepper = self._grid, self._stepper
        routine = grid is not None and stepper is not None and stepper.waves is grid and H == grid.H and stepper.in_place
        return stepper if routine and self._in_place else None

    def _current_stops(self, stepper: InPlaceStepper) -> None:
        """The stepper's outputs vector with the end stops' part (the monitor's, not the C++ side's; a new array at a change)."""
        if stepper.y_stops is not self._stops.outputs:
            stepper.y[STOPS] = stepper.y_stops = self._stops.outputs

    def stepped_in_place(self, n: int, status: int | None = None) -> None:
        """After ``n`` calls of :meth:`in_place_block`'s stepper that returned 0 and, with ``status``, one more that returned
        it: the plant as :meth:`step` leaves it (for that last one the end stops' monitor, a redo or the failure raised)."""
        grid, stepper = self._grid, self._stepper
        assert grid is not None and stepper is not None
        if n:  # the routine case, n times
            self._forces = stepper.held_forces
            self._stepped(grid, stepper, stepper.ran(0), n)
        if status is not None:
            status = stepper.ran(status)
            self._forces = stepper.held_forces
            self._stepped(grid, stepper, status)

    def _stop(self, q: np.ndarray, v: np.ndarray, node: BaseNode) -> tuple[np.ndarray, np.ndarray]:
        if self.end_stops:
            q, v = stop_legs(self.free, self.params, node, q, v)
        self._stops.update(self._l0 + q[self.free.prismatic_q])
        return q, v

    def lock_legs(self, lengths: np.ndarray | None) -> None:
        """Hold the legs at ``lengths`` [m] (re-assembling the mechanism there), or release them with None."""
        self._set_state(*self._state(), fresh=True)  # out of the stepper about to be replaced
        if lengths is None:
            self._locked = None
            self.mechanism = self.free
            self._stepper = self._make_stepper(self.free)
            return
        lengths = np.asarray(lengths, dtype=float)
        self._set_state(*locked_state(self.free, self.params, self.node(), lengths, self.top_pose()))
        self.mechanism = Mechanism(self.params, self._baumgarte, locked=self.q)
        self._keep_q = np.setdiff1d(np.arange(self.free.fixed.nq), self.free.prismatic_q)
        self._keep_v = np.setdiff1d(np.arange(self.free.fixed.nv), self.free.prismatic_v)
        self._locked = lengths.copy()
        self._stepper = self._make_stepper(self.mechanism)
        self._stops.update(self._l0 + self.q[self.free.prismatic_q])

    def outputs(self) -> PlantOutputs:
        """The plant's outputs at t (on the compiled backend from the evaluation the last step ended with, if still valid):
        one new vector, filled by slices (:data:`model.signals.PLANT_FIELDS`)."""
        stepper, grid = self._stepper, self._grid
        if stepper is None:
            return self._outputs_python()
        if self._y_valid:  # the stepper's vector; its end stops' part rewritten when the monitor changed
            self._current_stops(stepper)
            return PlantOutputs.of_vector(stepper.y.copy())
        o = self._evaluated
        if o is None or grid is None:
            row = self._row()
            if o is None:
                forces = self._forces if self._locked is None else np.zeros(0)  # the locked legs' stepper has no actuators
                o = self._evaluated = stepper.evaluate(*self._active(), forces, row)
            base = base_part(row)
        else:
            base = grid.start_base(self._k)  # the grid's, evaluated for a batch of steps at once (the same bits)
        legs = None if self._locked is None else (self._l0 + self.q[self.free.prismatic_q], self.v[self.free.prismatic_v])
        return fill_outputs(self.t, o, base, self._stops.outputs, legs)

    def _outputs_python(self) -> PlantOutputs:
        """outputs() on the Python backend: one solve at the current state for the deck wrench."""
        row = self._row()
        node, mech = BaseNode(row, self.params.gravity), self.mechanism
        q, v = self._active()
        a = mech.acceleration(node, q, v, self._tau(mech, self.t, q, v, self._forces))
        wrench, energy = mech.deck_wrench(node, q, v, a), mech.energy(node, q, v)
        p_T, q_T, v_T, omega_T = mech.top_world(node, q, v)
        base = node.kinematics
        cond = jacobian_condition(kin.top_jacobian(self.params, p_T, q_T, base.p, base.q), self.params)
        legs = (self._l0 + self.q[self.free.prismatic_q], self.v[self.free.prismatic_v])
        evaluation = np.concatenate((p_T, q_T, v_T, omega_T, row[0:7], wrench, [mech.closure_gap(), energy, cond], *legs))
        return fill_outputs(self.t, evaluation, base_part(row), self._stops.outputs)  # the compiled evaluation's order

    # ---- state and physics queries ---------------------------------------------------
    def set_top_state(self, p: np.ndarray, q: np.ndarray, v: np.ndarray, omega: np.ndarray) -> None:
        """Put the top at pose (p, q) with world velocity v of its centre and body angular velocity omega; legs follow.

        Only while the legs are free (locked legs fix the top's motion).
        """
        if self._locked is not None:
            raise PlantInputError("set_top_state: the legs are locked; release them with lock_legs(None) first")
        self._set_state(*self.assemble(self.node(), p, q, v, omega))

    def accelerations(
        self, t: float, p: np.ndarray, q: np.ndarray, v: np.ndarray, omega: np.ndarray, forces: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """At the state (top pose, world v, body omega; legs assembled) with leg forces: (world acc of the top centre, body angular acc).

        Same contract as :meth:`model.rigid.RigidPlant.accelerations`; uses only Pinocchio's dynamics (damping included).
        """
        forces = check_forces(forces)
        mech = self.free
        node = BaseNode(node_row(self.base_motion, self.params, t), self.params.gravity)
        qq, vv = self.assemble(node, p, q, v, omega)
        return top_accelerations(mech, node, qq, vv, mech.acceleration(node, qq, vv, self._tau(mech, t, qq, vv, forces)), q)

    # ---- internals ------------------------------------------------------------------
    def _tau(self, mech: Mechanism, t: float, q: np.ndarray, v: np.ndarray, forces: np.ndarray) -> np.ndarray:
        """Joint forces: leg forces minus the legs' viscous damping, plus the hook's (none while the legs are locked)."""
        tau = np.zeros(mech.fixed.nv)
        if mech.locked:
            return tau
        legs = mech.prismatic_v
        tau[legs] = forces - self.params.legs.damping * v[legs]
        if self.leg_force_hook is not None:
            tau[legs] += np.asarray(self.leg_force_hook(t, self._l0 + q[mech.prismatic_q], v[legs]), dtype=float)
        return tau

    def _make_stepper(self, mech: Mechanism) -> InPlaceStepper | None:
        if self.backend != "compiled":
            return None
        actuators = None if mech.locked else (mech.prismatic_q, mech.prismatic_v, mech.leg_offsets, self.params.legs.damping)
        anchors = (self.params.base_anchors, self.params.top_anchors)
        stops = None if mech.locked else (self.params.home_leg_lengths, self.params.legs.stroke, end_stops.contact_tolerance(self.params))
        return InPlaceStepper(mech, self._baumgarte, self.method, anchors, actuators, stops)
