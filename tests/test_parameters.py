"""The parameter object: defaults, derived values and clear errors naming the field."""

from __future__ import annotations

import math

import pytest

from model.parameters import ParameterError, StewartParameters


def test_defaults_are_the_papers_table_and_design_choices() -> None:
    p = StewartParameters()
    assert p.gravity == 9.85 and p.top.mass == 1.36 and p.controller.sample_period == 0.01
    assert p.top.inertia == (1.705e-4, 1.705e-4, 3.408e-4)
    assert p.top.radius == 0.125 and math.isclose(p.top.anchor_gap, math.pi / 2)
    assert p.base.radius == 0.175 and math.isclose(p.base.anchor_gap, math.pi / 6)
    assert math.isclose(p.sigma_p, 0.4 * math.pi) and p.sigma_r == p.sigma_p
    assert p.legs.stroke >= 0.055


@pytest.mark.parametrize(
    ("updates", "field"),
    [
        ({"top": {"mass": -1.0}}, "top.mass"),
        ({"legs": {"piston_mass": 0.0}}, "legs.piston_mass"),
        ({"top": {"inertia": [1e-4, 1e-4, 3e-4]}}, "top.inertia"),
        ({"payload": {"inertia": [1.0, 0.1, 0.1]}}, "payload.inertia"),
        ({"legs": {"damping": float("nan")}}, "legs.damping"),
        ({"top": {"massa": 2.0}}, "top.massa"),
    ],
)
def test_bad_values_name_the_field(updates: dict, field: str) -> None:
    """Non-positive masses, triangle-inequality violations, NaN, typos -> ParameterError naming it."""
    with pytest.raises(ParameterError) as err:
        StewartParameters().with_updates(updates)
    assert field in str(err.value)


def test_unreachable_home_and_singular_home_jacobian() -> None:
    """Legs that cannot reach home, and a degenerate anchor layout, are rejected at construction."""
    with pytest.raises(ParameterError, match=r"legs\.stroke = 0\.15 m must be below half the home leg length"):
        StewartParameters().with_updates({"legs": {"stroke": 0.15}})
    # all top anchors on one point: J_T loses its rotation columns
    with pytest.raises(ParameterError, match="singular"):
        StewartParameters().with_updates({"top": {"radius": 1e-9}})


@pytest.mark.parametrize("name", ["cylinder_radius", "piston_radius"])
def test_a_leg_rod_too_thick_for_its_length_names_the_field(name: str) -> None:
    """The rods' axial inertia m r^2 / 2 must not exceed twice their transverse m L^2 / 12 (a rigid body's triangle
    inequality): r <= L / sqrt(3), with L = rod_length_fraction * l0; rejected here, not when the URDF is built."""
    p = StewartParameters()
    limit = p.legs.rod_length_fraction * float(p.home_leg_lengths.min()) / math.sqrt(3)
    p.with_updates({"legs": {name: 0.99 * limit}})
    with pytest.raises(ParameterError, match=rf"legs\.{name} = {1.01 * limit!r} m: a 0.1009 m leg rod cannot be thicker"):
        p.with_updates({"legs": {name: 1.01 * limit}})
