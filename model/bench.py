"""Speed of the plants: ``python -m model.bench``.

For each plant (rigid; multibody with force-controlled legs; multibody with locked legs) it
runs the paper's base motion (eq. 25) for ``--seconds`` of simulated time in 10 ms
communication steps, each with one ``outputs()`` read (what the co-simulation master does),
and prints microseconds per communication step (the plant's ``outputs()`` + ``step()``, the
stand-in leg law below excluded) and the real-time factor; the multibody plant with each
backend (compiled integration loop and Python loop, :mod:`model.compiled_stepper`). It also prints the
cost of the pieces a multibody step is made of: one ``pinocchio.constraintDynamics`` call,
one evaluation of the base motion, one ``outputs()``; and the cost of the enforced end stops without
contact (against the same plant with the stops only counted); where a compiled step's time goes (the C++ call, Python
around it, the benchmark's own timer reads measured alone and left out) and, on a line of its own, the formulation's
limit: the step's dynamics solves and its end evaluation, timed inside the library in the same run, so the step's ratio
to it holds on any machine. ``--sweep`` adds integrators and
substeps against a fine reference (accuracy vs cost).

Leg forces: on the multibody plant the legs are servoed to the lengths that hold the top at
home (so they move with the waves); on the rigid plant (whose tiny top inertia makes such a
law unstable at 10 ms) the forces give the top its weight back. Neither is the project's
controller: this measures the plants, not the loop.

Times are CPU seconds of this process (``time.process_time``), the best of ``--repeat``
runs, so that other jobs on a shared machine count less; wall-clock figures are beside them,
and the machine's load average is printed with them (CPU time still grows when other jobs
share the cores' caches)."""

from __future__ import annotations

import argparse
import os
import time
import timeit
from collections.abc import Callable
from functools import partial
from typing import TypeVar

import numpy as np
import pinocchio as pin

from model import kinematics as kin
from model.base_motion import PaperWaves, StillBase
from model.compiled_stepper import load_library
from model.multibody import DEFAULT_INTEGRATOR, DEFAULT_SUBSTEP, INTEGRATORS, MultibodyPlant
from model.parameters import StewartParameters
from model.plant import Plant, split_step
from model.rigid import DEFAULT_SUBSTEP as RIGID_SUBSTEP
from model.rigid import RigidPlant
from model.signals import PlantOutputs

H = 0.01
"""[s] communication step of the co-simulation (the controller's T)."""

P = TypeVar("P", bound=Plant)
"""the plant type a run is made with (and hands back)."""


SERVO_GAINS = {"multibody": (300.0, 5.0), "rigid": (30.0, 0.5)}
"""[N/m, N s/m] leg servo (k, d) per plant, stable when sampled at 10 ms: on the multibody plant the largest leg-space
inverse mass is about 8 /kg (d T / m_eff ~ 0.4); the rigid plant's bare top is ~20x lighter in leg space."""


def pd_forces(params: StewartParameters, out: PlantOutputs, feedforward: np.ndarray, gains: tuple[float, float]) -> np.ndarray:
    """[N] leg forces of legs servoed to the lengths that keep the top at home over the moving base (a stand-in controller).

    ``f = f_ff - k (l - l_home) - d dl/dt`` with ``(k, d) = gains``, from the plant's outputs ``out``.
    """
    target = kin.leg_lengths(params, params.home_position, (1.0, 0.0, 0.0, 0.0), out.base_p, out.base_q)
    k, d = gains
    return feedforward - k * (out.leg_lengths - target) - d * out.leg_rates


def run(make: Callable[[], P], seconds: float, locked: bool, params: StewartParameters) -> tuple[float, float, P]:
    """(CPU us per step, wall us per step, plant) for ``seconds`` of 10 ms steps, each with one outputs() read.

    Only the plant's calls are timed (the stand-in law's are not); the timers' own cost (~1 us per step) is included.
    """
    plant = make()
    n = round(seconds / H)
    multibody = isinstance(plant, MultibodyPlant)
    ff = plant.holding_forces() if isinstance(plant, MultibodyPlant) else kin.home_weight_forces(params, params.top.mass)
    gains = SERVO_GAINS["multibody" if multibody else "rigid"]
    if locked:
        plant.lock_legs(params.home_leg_lengths)
    cpu = wall = 0.0
    forces = np.zeros(6)
    for _ in range(n):
        cpu0, wall0 = time.process_time(), time.perf_counter()
        out = plant.outputs()
        cpu1, wall1 = time.process_time(), time.perf_counter()
        if not locked:
            forces = pd_forces(params, out, ff, gains)
        cpu2, wall2 = time.process_time(), time.perf_counter()
        plant.step(forces, H)
        cpu += (time.process_time() - cpu2) + (cpu1 - cpu0)
        wall += (time.perf_counter() - wall2) + (wall1 - wall0)
    return cpu / n * 1e6, wall / n * 1e6, plant


def best(make: Callable[[], P], seconds: float, locked: bool, params: StewartParameters, repeat: int) -> tuple[float, float, P]:
    runs = [run(make, seconds, locked, params) for _ in range(repeat)]
    cpu = min(r[0] for r in runs)
    wall = min(r[1] for r in runs)
    return cpu, wall, runs[-1][2]


def compiled_split(make: Callable[[], Plant], seconds: float, params: StewartParameters, repeat: int = 1) -> tuple[float, float]:
    """(CPU us in the compiled stepper's C++ calls, CPU us in all) per step of a :func:`run` with force-controlled legs: of
    the fastest of ``repeat`` runs (the least disturbed by other jobs, as the other figures' best of runs).

    The library's step functions (``stepper_run_at``, the in-place step with the paper's waves evaluated in it,
    ``stepper_run``, the same on rows handed over by Python, and ``stepper_step``, a step redone substep by substep at an
    end stop) are wrapped with a timer for that run (the wrapper's own ~1 us counts as Python).
    """
    lib = load_library()
    names, spent = ("stepper_run_at", "stepper_run", "stepper_step"), [0.0]

    def timed(original: Callable[..., int]) -> Callable[..., int]:
        def call(*args: object) -> int:
            t0 = time.process_time()
            status = original(*args)
            spent[0] += time.process_time() - t0
            return status

        return call

    originals = {name: getattr(lib, name) for name in names}
    for name in names:  # a timing wrapper stands in for the ctypes function for this run
        setattr(lib, name, timed(originals[name]))
    runs = []
    try:
        for _ in range(repeat):
            spent[0] = 0.0
            total = run(make, seconds, False, params)[0]
            runs.append((spent[0] / round(seconds / H) * 1e6, total))
    finally:
        for name in names:
            setattr(lib, name, originals[name])
    return min(runs, key=lambda r: r[1])


def timer_cost(n: int, repeat: int = 5) -> float:
    """CPU us a step that the split's timing adds to its Python figure: :func:`run`'s timer reads and
    :func:`compiled_split`'s wrapper around the C++ call, in the same pattern with nothing between the reads (a no-op in
    the wrapper; what the wrapper counts inside is left out, as it is counted as the C++ call), best of ``repeat``.
    CPU-time reads are system calls of about a microsecond each."""
    clock, wall = time.process_time, time.perf_counter
    best_us = float("inf")
    for _ in range(repeat):
        cpu, spent = 0.0, 0.0
        for _ in range(n):
            cpu0, _w0 = clock(), wall()
            cpu1, _w1 = clock(), wall()
            cpu2, _w2 = clock(), wall()
            t0 = clock()  # the wrapper's reads, around nothing
            spent += clock() - t0
            cpu += (clock() - cpu2) + (cpu1 - cpu0)
        best_us = min(best_us, (cpu - spent) / n * 1e6)
    return best_us


def _load() -> str:
    """The 1/5/15-minute load averages (how many jobs shared the cores while this ran)."""
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "unknown"


def _micro(f: Callable[[], object], number: int = 200, repeat: int = 7) -> float:
    """CPU microseconds per call of f, best of ``repeat``."""
    return min(timeit.repeat(f, timer=time.process_time, number=number, repeat=repeat)) / number * 1e6


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="simulated seconds per run (default 5)")
    parser.add_argument("--repeat", type=int, default=3, help="runs per plant, best kept (default 3)")
    parser.add_argument("--substep", type=float, default=DEFAULT_SUBSTEP, help=f"multibody substep [s] (default {DEFAULT_SUBSTEP})")
    parser.add_argument("--integrator", choices=INTEGRATORS, default=DEFAULT_INTEGRATOR)
    parser.add_argument("--rigid-substep", type=float, default=RIGID_SUBSTEP, help=f"rigid-plant RK4 substep [s] (default {RIGID_SUBSTEP})")
    parser.add_argument("--sweep", action="store_true", help="also sweep integrators and substeps (accuracy vs cost, closed loop)")
    parser.add_argument("--energy", action="store_true", help="only the integrator study: numerical dissipation on stiff leg springs")
    args = parser.parse_args(argv)
    params = StewartParameters()
    waves = PaperWaves(sigma_p=params.sigma_p, ramp_time=1.0)
    if args.energy:
        energy_study(params)
        return

    print(
        f"communication step {H * 1e3:.0f} ms, {args.seconds:g} s simulated per run, CPU time best of {args.repeat}, load average {_load()}"
    )
    for stops in (True, False):
        cpu, wall, rigid = best(
            partial(RigidPlant, params, waves, substep=args.rigid_substep, end_stops=stops), args.seconds, False, params, args.repeat
        )
        print(
            f"rigid (RK4, substep {args.rigid_substep * 1e3:g} ms, end stops {'enforced' if stops else 'counted'}): {cpu:8.1f} us/step "
            f"(wall {wall:.1f}), real-time factor: {H * 1e6 / cpu:.1f}, end-stop hits {rigid.outputs().end_stop_hits} (the stand-in law "
            "reaches them)"
        )

    def make_mb(substep: float = args.substep, integrator: str = args.integrator, backend: str = "auto") -> MultibodyPlant:
        return MultibodyPlant(params, waves, substep=substep, integrator=integrator, backend=backend)

    for backend in ("auto", "python"):
        for locked in (False, True):
            cpu, wall, plant = best(partial(make_mb, backend=backend), args.seconds, locked, params, args.repeat)
            mode = "legs locked" if locked else "force-controlled legs"
            print(
                f"multibody ({plant.backend} loop, {args.integrator}, substep {args.substep * 1e3:g} ms, {mode}): {cpu:8.1f} us/step "
                f"(wall {wall:.1f}), real-time factor: {H * 1e6 / cpu:.1f}, closure residual {plant.outputs().closure_residual:.2e} m"
            )

    # the end stops' cost without contact (model.end_stops): enforced (the default) against only counted, same run
    on = best(lambda: make_mb(), args.seconds, False, params, args.repeat)[0]
    off = best(
        lambda: MultibodyPlant(params, waves, substep=args.substep, integrator=args.integrator, end_stops=False),
        args.seconds,
        False,
        params,
        args.repeat,
    )[0]
    print(f"end stops without contact (multibody, force-controlled legs): enforced {on:.1f} us/step, only counted {off:.1f} us/step")

    plant = make_mb(backend="python")
    plant.step(np.zeros(6), H)
    mech, node = plant.mechanism, plant.node()
    q, v, tau = plant.q.copy(), plant.v.copy(), np.zeros(mech.fixed.nv)
    t_cd = _micro(
        lambda: pin.constraintDynamics(mech.fixed, mech.data, q, v, tau, mech.constraints, mech.constraint_datas, mech.settings), 1000
    )
    t_frame = _micro(lambda: mech.frame_force(node, q, v), 1000)
    t_eval = _micro(lambda: mech.acceleration(node, q, v, tau), 500)
    t_base = _micro(lambda: waves(1.2345), 500)
    t_out = _micro(plant.outputs, 200)
    print(
        f"one constraintDynamics call from Python (the prescribed base's fixed model: nv = {mech.fixed.nv}, "
        f"{mech.n_rows} constraint rows): "
        f"{t_cd:.1f} us; the moving frame's generalised force (two RNEA passes): {t_frame:.1f} us; one dynamics evaluation "
        f"(both): {t_eval:.1f} us"
    )
    print(
        f"one base-motion evaluation (PaperWaves): {t_base:.1f} us; "
        f"one outputs() (Python loop, incl. one solve for the deck wrench): {t_out:.1f} us"
    )
    fast = make_mb()
    stepper = fast.compiled_stepper  # None unless the compiled backend is in use (the legs are free)
    if stepper is not None:
        fast.step(np.zeros(6), H)
        row = fast.node().row
        t_c = _micro(lambda: stepper.evaluate(fast.q, fast.v, np.zeros(6), row), 1000)
        print(
            f"one compiled evaluation (nv = {stepper.nv}, {stepper.n_rows} constraint rows: the solve, deck wrench, closure gap, energy, "
            f"cond(J_T), through ctypes): {t_c:.1f} us; "
            f"one outputs() after a step (compiled loop: the step's own end evaluation, no solve): {_micro(fast.outputs, 200):.1f} us"
        )
        parts = stepper.time_parts(fast.q, fast.v, np.zeros(6), np.tile(row, stepper.stages + 1))
        print(
            "inside the C++ (us a call): "
            + ", ".join(f"{name} {us:.1f}" for name, us in parts.items())
            + " (reference derivative: rnea_full, rnea_fixed and constraintDynamics, the Python loop's route; derivative: rnea_full "
            "and the reduced system by hand, the compiled loop's)"
        )
        inside, measured = compiled_split(make_mb, args.seconds, params, args.repeat)
        timers = timer_cost(round(args.seconds / H))
        total = measured - timers
        runs = f"{args.repeat} runs" if args.repeat != 1 else "1 run"
        print(
            f"where a step of the compiled loop goes (force-controlled legs, best of {runs}): the C++ call {inside:.1f} us, "
            f"Python around it {total - inside:.1f} us, of {total:.1f} us (Python's share {100 * (total - inside) / total:.0f} %; "
            f"the benchmark's own timer reads, {timers:.1f} us a step measured alone, not counted)"
        )
        derivatives, limit = stepper.limit(parts, split_step(H, fast.substep)[0])
        print(
            f"limit of the formulation (measured in this run): {derivatives} derivatives of {parts['derivative']:.1f} us and one "
            f"evaluation of {parts['evaluate']:.1f} us, {limit:.1f} us a step, real-time factor: {H * 1e6 / limit:.1f}; "
            f"the compiled step above: {total / limit:.2f}x the limit"
        )
    print(f"load average at the end: {_load()}")
    if args.sweep:
        sweep(params, waves, args.seconds, args.repeat)


SPRING_STIFFNESS = 3000.0
"""[N/m] leg spring of the integrator study (:func:`energy_study`): its fastest mode is the stiff one at 10 ms."""


def energy_study(params: StewartParameters, seconds: float = 5.0) -> None:
    """Numerical dissipation per integrator: no damping, still base, legs are springs about home (``f_hold - k (l - l0)``,
    evaluated at every stage), the top started with a twist; the share of the oscillation energy lost after ``seconds``.

    The oscillation energy is the mechanical energy plus the springs' and the constant holding forces' potentials,
    ``1/2 k |l - l0|^2 - f_hold . (l - l0)``, above its value at rest at home; an exact integrator keeps it.
    """
    free = params.with_updates({"legs": {"damping": 0.0}})
    l0, k = free.home_leg_lengths, SPRING_STIFFNESS
    rest = MultibodyPlant(free, StillBase())
    hold = rest.holding_forces()
    e_rest = rest.outputs().energy

    def spring(t: float, lengths: np.ndarray, rates: np.ndarray) -> np.ndarray:
        return -k * (lengths - l0)

    def oscillation(out: PlantOutputs) -> float:
        dl = out.leg_lengths - l0
        return out.energy + 0.5 * k * float(dl @ dl) - float(hold @ dl) - e_rest

    print(f"integrator study: no damping, leg springs {k:g} N/m about home, still base, {seconds:g} s (energy lost, CPU us/step)")
    for integrator, substep in (("rk3", 0.01), ("rk4", 0.01), ("rk4", 0.005), ("rk3", 0.005)):
        plant = MultibodyPlant(free, StillBase(), substep=substep, integrator=integrator, leg_force_hook=spring)
        plant.set_top_state(
            np.asarray(free.home_position), np.array([1.0, 0.0, 0.0, 0.0]), np.array([0.0, 0.0, 0.05]), np.array([0.2, -0.1, 0.1])
        )
        e0 = oscillation(plant.outputs())
        cpu0 = time.process_time()
        for _ in range(round(seconds / H)):
            plant.step(hold, H)
        cpu = (time.process_time() - cpu0) / round(seconds / H) * 1e6
        lost = 1.0 - oscillation(plant.outputs()) / e0
        print(
            f"  {integrator} {substep * 1e3:4.1f} ms: {100 * lost:5.1f} % lost, {cpu:7.1f} us/step ({plant.backend} loop: a hook is Python)"
        )


def sweep(params: StewartParameters, waves: PaperWaves, seconds: float, repeat: int) -> None:
    """Cost and accuracy per integrator and substep, closed loop (servoed legs), against RK4 at 0.5 ms."""

    def closed_loop(integrator: str, substep: float) -> tuple[MultibodyPlant, float, float]:
        plant = MultibodyPlant(params, waves, substep=substep, integrator=integrator)
        ff = plant.holding_forces()
        res = 0.0
        cpu0 = time.process_time()
        for _ in range(round(seconds / H)):
            plant.step(pd_forces(params, plant.outputs(), ff, SERVO_GAINS["multibody"]), H)
            res = max(res, plant.outputs().closure_residual)
        return plant, (time.process_time() - cpu0) / round(seconds / H) * 1e6, res

    ref = closed_loop("rk4", 5e-4)[0].outputs()
    print(
        "sweep, closed loop: integrator, substep, us/step (incl. the law's outputs()), RTF, top position / attitude error, "
        "max closure residual"
    )
    cases = [
        ("rk4", 0.01),
        ("rk4", 0.005),
        ("rk4", 0.0025),
        ("rk3", 0.01),
        ("rk3", 0.005),
        ("rk2", 0.01),
        ("rk2", 0.005),
        ("rk2", 0.0025),
        ("euler", 0.002),
        ("euler", 0.001),
    ]
    for integrator, substep in cases:
        runs = [closed_loop(integrator, substep) for _ in range(repeat)]
        out = runs[-1][0].outputs()
        cpu = min(r[1] for r in runs)
        err_p = np.linalg.norm(out.top_p - ref.top_p)
        err_q = np.linalg.norm(out.top_q - ref.top_q)
        print(
            f"  {integrator:5s} {substep * 1e3:5.2f} ms {cpu:8.1f} us/step RTF {H * 1e6 / cpu:6.1f}  "
            f"err {err_p:.1e} m {err_q:.1e}  residual {runs[-1][2]:.1e} m"
        )


if __name__ == "__main__":
    main()
