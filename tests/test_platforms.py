"""The shipped platform files (cosim/platforms/): each validates, the examples are feasible across three orders of magnitude
of supported mass, and the one that cannot work is refused before synthesis naming legs.force_limit and the numbers.

Platforms not shipped, drawn at random anywhere in the supported range (0.1 kg .. 5 t supported, strokes 5 mm .. 1 m,
actuators 1 N .. 100 kN), validate, and their feasibility check holds the weight and flips at the limits it names.

The designs themselves (stewart-design on each example, a minute or more each) are not run here: their results and the
commands are in cosim/RESULTS.md, "Your platform".
"""

from __future__ import annotations

import re
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from fmu.design import feasibility
from fmu.design.feasibility import FORCE_MARGIN, STROKE_USE_MAX, Feasibility, check_feasibility, sea_motion, sea_period
from fmu.design.platform import Platform, PlatformError, load_platform, parse_platform
from fmu.design.platform_cli import main
from model import kinematics as kin
from model.scale import jacobian_condition

PLATFORMS = Path(__file__).resolve().parent.parent / "cosim" / "platforms"
EXAMPLES = ("micro_hexapod", "antenna_stabiliser", "gangway")
INFEASIBLE = PLATFORMS / "infeasible_weak_actuators.yaml"


@cache
def _feasibility(name: str) -> tuple[Platform, Feasibility]:
    platform = load_platform(PLATFORMS / f"{name}.yaml")
    return platform, check_feasibility(platform)


@pytest.mark.parametrize("path", sorted(PLATFORMS.glob("*.yaml")), ids=lambda p: p.stem)
def test_every_shipped_platform_file_validates(path: Path) -> None:
    platform = load_platform(path)
    params = platform.parameters()
    assert params.home_leg_lengths.min() > 2 * params.legs.stroke
    assert path.read_text().startswith("#")  # each says where its numbers come from


def test_the_examples_span_three_orders_of_magnitude_of_supported_mass() -> None:
    supported = [load_platform(PLATFORMS / f"{n}.yaml") for n in EXAMPLES]
    masses = [p.mechanism.top.mass + p.design.payload_max for p in supported]
    assert max(masses) / min(masses) >= 1e3
    forces = [p.mechanism.legs.force_limit for p in supported]
    assert max(forces) / min(forces) >= 1e3


@pytest.mark.parametrize("name", EXAMPLES)
def test_each_example_is_feasible_with_room_to_spare(name: str) -> None:
    """Holding forces with the margin within the limit, the sea's leg excursions within the stroke's usable share, J_T
    well conditioned (dimensionless, as the FMU checks it) over the whole sea period."""
    f = _feasibility(name)[1]
    assert f.problems == []
    assert f.force_needed < f.force_limit and f.stroke_used < STROKE_USE_MAX
    assert 0.3 < f.stroke_used  # the sea does use the stroke: the platform is not trivially oversized
    assert float(np.max(f.cond)) < 0.1 * f.cond_max


@pytest.mark.parametrize("name", ("paper", *EXAMPLES))
def test_each_shipped_sea_repeats_on_the_sample_grid(name: str) -> None:
    """The sea's whole period is a whole number of sample periods: main.yaml's metric window then holds whole periods on
    exact DFT bins (the attenuations at the sea's frequencies), not the time-domain fall-back."""
    platform = load_platform(PLATFORMS / f"{name}.yaml")
    steps = sea_period(sea_motion(platform)) / platform.mechanism.controller.sample_period
    assert steps == pytest.approx(round(steps), abs=1e-6)


def test_the_feasibility_condition_is_the_fmus_dimensionless_one() -> None:
    """The figure the feasibility check reports at home equals cond_1 of J_T with its rotation columns over the anchors'
    mean radius, the FMU's (and differs from the raw J_T's: the check would pass a micro-hexapod the FMU refuses)."""
    platform, f = _feasibility("micro_hexapod")
    params = platform.parameters()
    J = kin.top_jacobian(params, params.home_position, (1, 0, 0, 0), (0, 0, 0), (1, 0, 0, 0))
    home = int(np.argmin(np.abs(f.times)))
    assert f.cond[home] == pytest.approx(jacobian_condition(J, params, 1), rel=1e-3)
    assert abs(np.linalg.cond(J, 1) - f.cond[home]) > 0.5 * f.cond[home]


def test_the_infeasible_platform_exits_2_naming_the_force_limit_and_the_numbers(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "design"
    assert main([str(INFEASIBLE), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "platform.legs.force_limit = 30 N" in err
    needed = float(re.search(r"needs ([0-9.]+) N", err).group(1))
    # the top and the payload alone weigh (25 + 8) kg g: at least a sixth of that a leg, times the margin
    assert needed > FORCE_MARGIN * (25.0 + 8.0) * 9.81 / 6 > 30.0
    assert "(25 + 8 kg)" in err
    assert not out.exists()  # nothing written


RANDOM_SEEDS = range(5)
MASS_RANGE = (0.1, 5000.0)  # [kg] supported: top + payload_max
STROKE_RANGE = (0.005, 1.0)  # [m]
FORCE_RANGE = (1.0, 1.0e5)  # [N]


def _random_platform(seed: int) -> dict:
    """A platform file's content, not shipped: supported mass log-uniform over the range, lengths by the mass's cube root
    (the paper's proportions, jittered), stroke clipped to the range, a sea that uses a fraction of the stroke."""
    rng = np.random.default_rng(seed)
    supported = float(np.exp(rng.uniform(*np.log(MASS_RANGE))))
    payload = supported * rng.uniform(0.1, 0.5)
    top = supported - payload
    size = 0.18 * (supported / 1.36) ** (1 / 3) * rng.uniform(0.8, 1.25)  # [m] base radius
    r_top = size * rng.uniform(0.6, 0.8)
    stroke = float(np.clip(size * rng.uniform(0.15, 0.4), *STROKE_RANGE))
    g = 9.81
    return {
        "platform": {
            "gravity": g,
            "home_position": [0.0, 0.0, size * rng.uniform(0.9, 1.2)],
            "top": {"mass": top, "inertia": [top * r_top**2 / 4] * 2 + [top * r_top**2 / 2], "radius": r_top, "anchor_gap": 1.5708},
            "base": {"radius": size, "anchor_gap": 0.5236},
            "legs": {
                "cylinder_mass": 0.08 * top,
                "piston_mass": 0.04 * top,
                "damping": 0.05 * supported * np.sqrt(g / size),
                "stroke": stroke,
                "force_limit": FORCE_RANGE[1],
                "cylinder_radius": 0.06 * size,
                "piston_radius": 0.035 * size,
            },
        },
        "sea": {
            "sigma_p": rng.uniform(0.15, 0.35) * np.sqrt(g / size),
            "translation_amplitude_m": [0.05 * stroke, 0.05 * stroke, rng.uniform(0.1, 0.25) * stroke],
            "rotation_amplitude_rad": list(rng.uniform(0.02, 0.08, 3) * stroke / r_top),
        },
        "design": {"payload_max": payload, "damping_range": [0.0, 0.1 * supported * np.sqrt(g / size)], "leg_mass_factor": [0.8, 1.2]},
    }


def _with(data: dict, **legs: float) -> dict:
    return {**data, "platform": {**data["platform"], "legs": {**data["platform"]["legs"], **legs}}}


@pytest.mark.parametrize("seed", RANDOM_SEEDS)
def test_a_platform_not_shipped_validates_and_its_feasibility_flips_at_the_named_limits(
    seed: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Anywhere in the range: the file validates (the FMU's parameter ranges included), the static holding forces at home carry
    the top and payload (their vertical components sum to the weight plus at most the legs' own), and the check passes
    just above the force it needs and the stroke it uses and names each field with its numbers just below."""
    source = tmp_path / f"random_{seed}.yaml"
    data = _random_platform(seed)
    platform = parse_platform(data, source)
    params = platform.parameters()
    supported = platform.mechanism.top.mass + platform.design.payload_max
    assert MASS_RANGE[0] <= supported <= MASS_RANGE[1]

    monkeypatch.setattr(feasibility, "SAMPLES_PER_PERIOD", 400)  # the same samples in every check below: fast
    f = check_feasibility(platform)
    # the sea starts from rest at the origin (eq. 25 with sines): the first sample is the home pose on a still deck
    legs = kin.leg_vectors(params, params.home_position, (1, 0, 0, 0), (0, 0, 0), (1, 0, 0, 0))
    up = legs[:, 2] / np.linalg.norm(legs, axis=1)
    lift = float(up @ f.holding[0])
    weight = supported * params.gravity
    leg_weight = 6 * platform.design.leg_mass_factor[1] * (params.legs.cylinder_mass + params.legs.piston_mass) * params.gravity
    assert weight < lift < weight + leg_weight
    assert not [m for m in f.problems if "force_limit" in m or "stroke" in m]

    need, used = f.force_needed, f.stroke_used * params.legs.stroke
    assert FORCE_RANGE[0] / 10 < need < FORCE_RANGE[1]
    ok = parse_platform(_with(data, force_limit=1.001 * need, stroke=1.001 * used / STROKE_USE_MAX), source)
    assert check_feasibility(ok).problems == []
    weak = parse_platform(_with(data, force_limit=0.999 * need), source)
    (msg,) = check_feasibility(weak).problems
    assert msg.startswith(f"{source}: platform.legs.force_limit = {0.999 * need:.6g} N") and f"needs {need:.6g} N" in msg
    short = parse_platform(_with(data, stroke=0.999 * used / STROKE_USE_MAX), source)
    (msg,) = check_feasibility(short).problems
    assert f"platform.legs.stroke = {0.999 * used / STROKE_USE_MAX:.6g} m" in msg and "% of the stroke" in msg


@pytest.mark.parametrize(
    ("field", "value", "fmu_name"),
    [("top.mass", 2.0e6, "m_design"), ("legs.force_limit", 2.0e9, "f_max"), ("legs.piston_mass", 2.0e6, "ff.piston_mass")],
)
def test_a_platform_beyond_the_fmus_ranges_is_refused_naming_the_field(tmp_path: Path, field: str, value: float, fmu_name: str) -> None:
    """Far past the supported range, where the controller FMU would refuse its parameter: refused when the file is read
    (not after minutes of synthesis), naming the file, the platform file's field, its value and the FMU's bound."""
    data = _random_platform(0)
    part, name = field.split(".")
    data["platform"][part][name] = value
    with pytest.raises(PlatformError) as exc:
        parse_platform(data, tmp_path / "random.yaml")
    assert str(exc.value).startswith(f"{tmp_path / 'random.yaml'}: platform.{field} = {value:.6g}: outside")
    assert f"{fmu_name} = " in str(exc.value) and "must be <=" in str(exc.value)
