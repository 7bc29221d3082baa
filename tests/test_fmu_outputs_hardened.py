"""Outputs are never non-finite with fmi2OK, and the error state holds the last good sample.

Also the parameters' practical bounds: the XML's min/max are :data:`fmu.variables.PARAMETER_RANGES` and the FMU
checks exactly those numbers at fmi2SetReal/fmi2SetInteger.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from controller_fmu import OUTPUT_GROUPS, ControllerFmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Error, fmi2OK, fmi2Warning

from fmu.variables import PARAMETER_RANGES


def _outputs_status(fmu: ControllerFmu) -> tuple[int, np.ndarray]:
    """fmi2GetReal of every output (the forces and the governor's) through the low layer: (status, values), without fmpy
    raising."""
    import ctypes

    names = [f"{g}[{i + 1}]" for g, n in OUTPUT_GROUPS.items() for i in range(n)]
    n = len(names)
    vr = (ctypes.c_uint * n)(*[fmu.vr[name] for name in names])
    values = (ctypes.c_double * n)()
    status = fmu.slave.dll.fmi2GetReal(fmu.slave.component, vr, ctypes.c_size_t(n), values)  # bare ctypes: fmpy would raise
    return int(status), np.array(values)


def _do_step(fmu: ControllerFmu, t: float, H: float) -> int:
    import ctypes

    return int(fmu.slave.dll.fmi2DoStep(fmu.slave.component, ctypes.c_double(t), ctypes.c_double(H), ctypes.c_int(1)))


@pytest.mark.parametrize(
    ("name", "value"),
    [("top.v[1]", 1e307), ("top.v[3]", -1e307), ("ref.p[2]", 1e306), ("base.v[1]", 1e307)],
)
def test_an_overflowing_input_is_an_error_naming_it_and_the_outputs_stay_the_last_good_ones(built_fmu, home_inputs, name, value):
    """The issue's |top.v| >= 1e307, |ref.p| >= 1e306 (which gave f = NaN with fmi2OK): fmi2Error naming the input and its value;
    afterwards fmi2GetReal returns the last good sample's outputs, all 12, with fmi2Warning saying so."""
    fmu = ControllerFmu(built_fmu, "overflow", logging_on=True).start(parameters={"ff.damping": 50.0, "base_twist_source": 2})
    fmu.set(home_inputs)
    fmu.set({"ref.p[1]": home_inputs["ref.p"][0] + 0.01})
    fmu.step(0.0, fmu.T)
    good = fmu.all_outputs()
    fmu.set({name: value})
    status, _ = _outputs_status(fmu)
    assert status == fmi2Error
    message = fmu.log.messages("logStatusError")[-1]
    assert f"input {name} = {value:.16g} is too large" in message
    # the velocities reach J_T through step 6's hold poses first (fmu/hold_pose.py), ref.p the outputs
    assert ("at step 6's hold poses" if ".v[" in name else "would not be finite") in message
    status, held = _outputs_status(fmu)
    assert status == fmi2Warning and held.tobytes() == good.tobytes()
    assert f"outputs are those of the last good sample (t = {fmu.T:.16g})" in fmu.log.messages("logStatusWarning")[-1]
    fmu.free()


def test_a_rejected_jacobian_leaves_every_output_of_the_previous_sample(built_fmu, home_inputs):
    """The issue's half-updated outputs: after a sample refused for an ill-conditioned J_T, f, u_F and u_tau all equal the previous
    sample's (not f old and u_F new)."""
    from model.kinematics import top_jacobian
    from model.scale import jacobian_condition

    p = built_fmu.params
    cond = jacobian_condition(top_jacobian(p, p.home_position, [1, 0, 0, 0], [0, 0, 0], [1, 0, 0, 0]), p, 1)
    fmu = ControllerFmu(built_fmu, "cond").start(parameters={"cond_max": cond * 1.0001})
    fmu.set(home_inputs)
    fmu.step(0.0, fmu.T)
    good = fmu.all_outputs()
    tilted = {"top.q": [np.cos(0.2), np.sin(0.2), 0.0, 0.0], "ref.p": np.asarray(p.home_position) + np.array([0.05, 0, 0])}
    fmu.set(tilted)
    status, _ = _outputs_status(fmu)
    assert status == fmi2Error and "ill-conditioned" in fmu.log.messages("logStatusError")[-1]
    status, held = _outputs_status(fmu)
    assert status == fmi2Warning and held.tobytes() == good.tobytes()
    fmu.free()


def test_no_sample_ever_succeeded_gives_zeros_with_a_warning(built_fmu):
    """An error at the very first sample: the outputs are the reset zeros, and the warning says no sample succeeded."""
    fmu = ControllerFmu(built_fmu, "first", logging_on=True).start()
    fmu.set({"top.p": [0.0, 0.0, 0.0]})  # the base plane: J_T singular
    assert _outputs_status(fmu)[0] == fmi2Error
    status, values = _outputs_status(fmu)
    assert status == fmi2Warning and np.all(values == 0.0)
    assert "no sample succeeded" in fmu.log.messages("logStatusWarning")[-1]
    fmu.free()


def _log_uniform(rng: np.random.Generator, lower: float, upper: float) -> float:
    if lower > 0:
        return float(np.exp(rng.uniform(np.log(lower), np.log(upper))))
    magnitude = float(np.exp(rng.uniform(np.log(1e-6), np.log(max(abs(lower), upper)))))
    return float(np.clip(magnitude * (rng.choice([-1.0, 1.0]) if lower < 0 else 1.0), lower, upper))


def test_random_extreme_parameters_and_inputs_never_give_non_finite_outputs_with_ok(built_fmu, home_inputs):
    """200 instances with parameters drawn over their whole ranges (log-uniform) and inputs up to 1e308: every sample either
    returns fmi2OK with finite outputs or fmi2Error; none gives a NaN or inf with fmi2OK."""
    rng = np.random.default_rng(2024)
    md = built_fmu.model_description
    reals = [v.name for v in md.modelVariables if v.causality == "parameter" and v.type == "Real"]
    inputs = [v.name for v in md.modelVariables if v.causality == "input" and not v.name.startswith(("top.q", "base.q"))]
    ok = errors = 0
    for trial in range(200):
        fmu = ControllerFmu(built_fmu, f"fuzz{trial}")
        # the tracked range's Nyquist rules aside until its bound is drawn (below); step 7a's blend off while T changes (k T <= 1)
        fmu.set_parameters({"freq.track": False, "ff.velocity_blend": 0.0})
        T = _log_uniform(rng, *PARAMETER_RANGES["T"])
        values = {f"rot.ratio[{h}]": 1e-3 for h in range(1, 5)}  # out of the way of the Nyquist rules while T and sigma_r change
        values["T"] = T
        for name in reals:
            group = name.split("[")[0]
            # the geometry and the legs' usable range stay the mechanism's (a random range mostly leaves none: refused at
            # initialisation, as tests/test_fmu_win64.py's random sets keep it too); the schedule's nodes stay ascending
            skip = ("T", "rot.ratio", "rot.schedule_ratio", "anchor.top", "anchor.base", "ws.length_min", "ws.length_max")
            if group in skip or rng.random() < 0.5:
                continue
            values[name] = _log_uniform(rng, *PARAMETER_RANGES[group])
        track = bool(rng.random() < 0.5)  # the resonators then reach freq.max_ratio sigma_r: the rules hold up to there
        scale = values.get("freq.max_ratio", float(built_fmu.params.controller.frequency.max_ratio)) if track else 1.0
        # (1 - 1e-12) when tracking: scale * (0.5 pi / T / scale) may round one ulp above 0.5 pi / T
        values["sigma_r"] = min(values.get("sigma_r", 1.0), 0.5 * math.pi / T / scale * (1.0 - 1e-12 if track else 1.0))
        if "ff.velocity_blend" in values:  # the blend drawn within its rule with this T (set after T: the dict's order)
            values["ff.velocity_blend"] = min(values["ff.velocity_blend"], 1.0 / T)
        fmu.set_parameters(values)
        fmu.set_parameters(
            {f"rot.ratio[{h}]": min(_log_uniform(rng, 1e-3, 1e3), 0.99 * math.pi / T / values["sigma_r"] / scale) for h in range(1, 5)}
        )
        fmu.set_parameters({"freq.track": track})
        fmu.slave.setBoolean([fmu.vr["rot.internal_model"]], [bool(rng.random() < 0.5)])
        fmu.slave.setInteger([fmu.vr["base_twist_source"]], [int(rng.integers(0, 3))])
        fmu.slave.setupExperiment(startTime=0.0)
        fmu.slave.enterInitializationMode()
        try:
            fmu.slave.exitInitializationMode()
        except FMICallException:  # a combination the FMU refuses at initialisation (e.g. a margin that leaves no leg range)
            assert fmu.log.messages("logStatusError"), "refused without saying why"
            errors += 1
            fmu.free()
            continue
        fmu.set(home_inputs)
        for k in range(3):
            fmu.set({name: float(rng.choice([-1, 1]) * 10.0 ** rng.uniform(-3, 308)) for name in rng.choice(inputs, 3, replace=False)})
            status, out = _outputs_status(fmu)
            if status == fmi2OK:
                assert np.all(np.isfinite(out)), (values, out)
                ok += 1
                step = _do_step(fmu, k * T, T)
                assert step in (fmi2OK, fmi2Warning, fmi2Error)
                if step == fmi2Error:
                    errors += 1
                    break
            else:
                assert status == fmi2Error
                errors += 1
                break
        fmu.free()
    assert ok > 0 and errors > 0  # both branches were exercised


def test_every_parameter_declares_its_practical_range_and_the_fmu_checks_the_same_numbers(built_fmu):
    """Each Real and Integer parameter has min and max in the XML equal to PARAMETER_RANGES; at the bound it is accepted, one ulp
    beyond it is refused naming the bound (rules across parameters made slack first where a bound would break one)."""
    md = built_fmu.model_description
    fixed = {"freq.track": False}  # the tracked range's rules (freq.max_ratio sigma_r) aside: fixed-frequency resonators
    blend_off = {"ff.velocity_blend": 0.0}  # step 7a's rule k T <= 1 aside
    slack = {
        "sigma_r": {**fixed, "T": 1e-5, "rot.ratio[4]": 1.0},
        "rot.ratio": {"T": 1e-5},
        "T": {**fixed, **blend_off},
        "ff.velocity_blend": {"T": 1e-5},
    }
    seen = set()
    for v in md.modelVariables:
        if v.causality != "parameter" or v.type == "Boolean":
            continue
        group = v.name.split("[")[0]
        lower, upper = PARAMETER_RANGES[group]
        assert (float(v.min), float(v.max)) == (lower, upper), v.name
        if group in seen:  # one element per group is enough for the set-time check
            continue
        seen.add(group)
        for bound, beyond, word in ((lower, -math.inf, ">="), (upper, math.inf, "<=")):
            fmu = ControllerFmu(built_fmu, f"bound-{group}")
            fmu.set_parameters(slack.get(group, {}))
            if v.type == "Integer":
                fmu.slave.setInteger([v.valueReference], [int(bound)])
                with pytest.raises(FMICallException):
                    fmu.slave.setInteger([v.valueReference], [int(bound) + (1 if beyond > 0 else -1)])
            else:
                fmu.set({v.name: bound})
                outside = math.nextafter(bound, beyond)
                with pytest.raises(FMICallException):
                    fmu.set({v.name: outside})
                assert fmu.log.messages("logStatusError")[-1] == f"fmi2SetReal: {v.name} = {outside:.16g} must be {word} {bound:.16g}"
            fmu.free()
    assert seen == set(PARAMETER_RANGES)
