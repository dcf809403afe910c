"""Model structure: DOF counts, coordinate order, validation errors."""

import pytest
import sympy as sp

from epicycle.model import ModelError, ModelOptions, build, expected_dof
from epicycle.model.bodies import Body
from epicycle.model.reference import default_values


@pytest.mark.parametrize("planets", [3, 4, 5])
@pytest.mark.parametrize("support", ["linear", "ball"])
def test_dof_count_matches_hand_count(planets, support):
    system = build(ModelOptions(planets=planets, support=support))
    # hand count (docs/model.md): 9 central + 3 per planet (+5 per ball bearing) + 2 ends
    hand = 9 + planets * (3 + (5 if support == "ball" else 0)) + 2
    assert system.dof == hand == expected_dof(planets, support)
    assert len(system.derive().rhs) == 2 * hand


def test_housing_adds_two_dof_and_carries_the_supports():
    system = build(ModelOptions(housing=True))
    assert system.dof == 37 == expected_dof(3, "ball", housing=True)
    names = [c.name for c in system.coordinates()]
    assert "x_housing" in names and "y_housing" in names
    link = system.component("ring_support")
    assert link.b is system.component("housing")


def test_default_is_35_dof_in_documented_order():
    names = [c.name for c in build().coordinates()]
    assert len(names) == 35
    assert names[:10] == ["th_motor", "x_sun", "y_sun", "th_sun", "x_ring", "y_ring", "th_ring",
                          "x_carrier", "y_carrier", "th_carrier"]
    assert names[19:24] == ["x_inner1", "y_inner1", "x_outer1", "y_outer1", "y_sprung1"]
    assert names[-1] == "th_load"


def test_zero_planets_is_an_error():
    with pytest.raises(ModelError, match="planets = 0"):
        build(ModelOptions(planets=0))


def test_fault_on_missing_planet_is_an_error():
    with pytest.raises(ModelError, match="planet 4"):
        build(ModelOptions(faults=(("inner_spall", 4),)))


def test_spall_wider_than_ball_spacing_names_the_bearing():
    system = build(ModelOptions(faults=(("outer_spall", 2),)))
    v = default_values()
    v.update({"p2_outer_spall_depth": 1e-6, "p2_outer_spall_start": 0.0,
              "p2_outer_spall_width": 0.9, "p2_outer_spall_taper": 0.5})
    with pytest.raises(ValueError, match=r"bearing2: .*p2_outer_spall_width = 0.9 exceeds "
                                         r"the ball spacing 0.7854 rad"):
        system.component("bearing2").check_values(v)


def test_spall_deeper_than_a_ball_can_drop_into():
    system = build(ModelOptions(faults=(("inner_spall", 1),)))
    v = default_values()
    v.update({"p1_inner_spall_depth": 1e-3, "p1_inner_spall_start": 0.0,
              "p1_inner_spall_width": 0.05, "p1_inner_spall_taper": 0.5})
    with pytest.raises(ValueError, match="drop into"):
        system.component("bearing1").check_values(v)


def test_non_integer_waviness_order():
    system = build(ModelOptions(faults=(("inner_waviness", 1),)))
    v = default_values()
    v.update({"p1_inner_waviness_amp0": 0.0, "p1_inner_waviness_amp": 1e-6,
              "p1_inner_waviness_order": 7.5, "p1_inner_waviness_phase1": 0.0})
    with pytest.raises(ValueError, match="p1_inner_waviness_order = 7.5"):
        system.component("bearing1").check_values(v)


def test_missing_parameter_value_names_component():
    system = build(ModelOptions(support="linear"))
    v = default_values()
    v.pop("k_s")
    v.update({"k_st": 0.0, "c_st": 0.0, "k_ct": 0.0, "c_ct": 0.0})
    with pytest.raises(ValueError, match="sun_support: parameter k_s"):
        system.parameter_vector({k: v[k] for k in system.parameters() if k in v})


def test_coordinate_without_equation():
    system = build(ModelOptions(support="linear"))

    class Ghost(Body):
        def inertia(self, frame):
            return {}

    system.add(Ghost("ghost", mass=sp.Symbol("m_g"), dofs="xy"))
    with pytest.raises(ModelError, match="ghost: coordinate x_ghost has no equation"):
        system.derive()


def test_undeclared_symbol_in_a_load():
    from epicycle.model.component import Component, Load

    system = build(ModelOptions(support="linear"))
    sun = system.handles.sun

    class Leaky(Component):
        def loads(self, frame):
            return [Load(sun.x, sp.Symbol("mystery") * sun.x, self.name)]

    system.add(Leaky("leaky"))
    with pytest.raises(ModelError, match=r"leaky: symbol\(s\) \['mystery'\]"):
        system.derive()


def test_duplicate_component_name():
    system = build(ModelOptions(support="linear"))
    with pytest.raises(ModelError, match="sun: a component of this name"):
        system.add(Body("sun", mass=sp.Symbol("m"), dofs="x"))


def test_every_fault_kind_is_expressible_with_distributed_and_localized_together():
    from epicycle.model.faults import bearing_kinds
    FAULT_KINDS = bearing_kinds()
    faults = tuple((k, 2) for k in FAULT_KINDS)
    system = build(ModelOptions(faults=faults))
    b = system.component("bearing2")
    assert sorted(f.kind for f in b.faults) == sorted(FAULT_KINDS)
    delta = b.approach(0)
    names = {s.name for s in delta.free_symbols}
    for kind in FAULT_KINDS:
        assert any(n.startswith(f"p2_{kind}") for n in names), kind
    assert not system.component("bearing1").faults


def test_derivation_is_cached_and_dropped_on_add():
    system = build(ModelOptions(support="linear", planets=1, motor=False, load=False))
    d1 = system.derive()
    assert system.derive() is d1
    system.add(Body("extra", inertia=sp.Symbol("I_x"), dofs="th"))
    d2 = system.derive()
    assert d2 is not d1 and len(d2.q) == len(d1.q) + 1
