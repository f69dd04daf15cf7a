"""The verdict maps' unknowns: the new Assumptions fields, each unknown's axis, the specs.

No closed-loop run here: the fields' defaults leave every scenario as it was, each field
does what its docstring says, each unknown reads back what it set, the scorecard's columns
that lie in a map's plane are found (and only those), a verdict map's spec is checked
naming the key path, and what the report says follows from a table built by hand.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from flexexo.control.sensors import Sensor
from flexexo.model.params import Params
from flexexo.paper import surface_gains
from flexexo.reproduction.scenarios import AS_DESIGNED, AS_PRINTED, SCENARIOS, scenario
from flexexo.reproduction.assumptions import PLATFORM_FRICTION, Assumptions
from flexexo.studies.maps.spec import DEFAULT_CLAIMS, verdict_spec_from_dict
from flexexo.studies.maps.unknowns import UNKNOWNS, in_plane

NEW_FIELDS = ("spring_rate", "gravity_factor", "surface_pole", "friction_factor")


def test_the_new_fields_are_one_block_with_neutral_defaults():
    names = [f.name for f in dataclasses.fields(Assumptions)]
    start = names.index(NEW_FIELDS[0])
    assert tuple(names[start:start + len(NEW_FIELDS)]) == NEW_FIELDS
    for s in SCENARIOS:
        a = s.assumptions
        assert (a.spring_rate, a.gravity_factor, a.surface_pole, a.friction_factor) == \
            (None, 1.0, None, 1.0), s.key
        # The plant exactly as Params.paper and the plant factors made it before the fields.
        p = Params.paper(links=a.plant_links, plane=a.plane, spring=a.spring)
        p = p.replace(**{k: getattr(p, k) * f for k, f in a.plant_factors}) if a.plant_factors else p
        assert a.plant() == p, s.key
        assert a.model() == Params.paper(links=a.model_links, plane=a.plane, spring=a.spring)
        assert a.sim_kwargs(0)["friction"] is a.friction
        for ctrl in (a.stsmc(), a.istsmc()):
            assert np.array_equal(ctrl.c, surface_gains(a.surface)), s.key


def test_spring_rate_and_gravity_factor_set_plant_and_model_alike():
    per_degree = AS_PRINTED.replace(spring_rate=2.0 * 180.0 / math.pi)
    assert per_degree.plant() == AS_DESIGNED.plant() and per_degree.model() == AS_DESIGNED.model()
    flat = AS_DESIGNED.replace(gravity_factor=0.0)
    horizontal = AS_DESIGNED.replace(plane="horizontal")
    assert flat.plant() == horizontal.plant() and flat.model() == horizontal.model()
    half = AS_DESIGNED.replace(gravity_factor=0.5, plant_factors=(("m2", 1.1),))
    assert half.plant().g == half.model().g == 0.5 * AS_DESIGNED.plant().g
    assert half.plant().m2 == pytest.approx(1.21) and half.model().m2 == 1.1


def test_surface_pole_gives_both_laws_a_triple_pole():
    a = AS_DESIGNED.replace(surface_pole=21.0)
    for ctrl in (a.stsmc(), a.istsmc(), a.istsmc(lam=-0.45)):
        assert np.allclose(ctrl.c, (21.0**3, 3 * 21.0**2, 63.0), rtol=0, atol=1e-9)
    pole = 50.0 ** (1 / 3)
    assert np.allclose(AS_DESIGNED.replace(surface_pole=pole).istsmc().c, AS_DESIGNED.istsmc().c,
                       rtol=1e-12)


def test_friction_factor_scales_the_friction_and_zero_removes_it():
    a = AS_DESIGNED.replace(friction=PLATFORM_FRICTION, friction_factor=0.5)
    f = a.sim_kwargs()["friction"]
    assert (f.Fc, f.Fs, f.Fv) == (0.025, 0.04, 0.0025) and (f.vs, f.eps) == (PLATFORM_FRICTION.vs,
                                                                          PLATFORM_FRICTION.eps)
    assert AS_DESIGNED.replace(friction=PLATFORM_FRICTION, friction_factor=0.0).sim_kwargs()[
        "friction"] is None


@pytest.mark.parametrize("changes, name", [
    (dict(spring_rate=0.0), "spring_rate"), (dict(spring_rate=-2.0), "spring_rate"),
    (dict(surface_pole=math.inf), "surface_pole"), (dict(gravity_factor=1.5), "gravity_factor"),
    (dict(gravity_factor=True), "gravity_factor"), (dict(friction_factor=-1.0), "friction_factor"),
    (dict(friction_factor=2.0), "friction_factor"),  # no friction to scale
])
def test_bad_values_name_the_field(changes, name):
    with pytest.raises(ValueError, match=rf"^{name}: expected"):
        AS_DESIGNED.replace(**changes)


def _bases():
    return {"spring_rate": AS_DESIGNED, "gravity_factor": AS_DESIGNED, "surface_pole": AS_DESIGNED,
            "friction_factor": AS_DESIGNED.replace(friction=PLATFORM_FRICTION),
            "mass_error": AS_DESIGNED, "Ts": AS_DESIGNED,
            "encoder_counts": AS_DESIGNED.replace(sensor=Sensor(counts_per_rev=4096.0,
                                                                velocity="difference"))}


@pytest.mark.parametrize("name, value", [
    ("spring_rate", 7.5), ("gravity_factor", 0.3), ("surface_pole", 12.0),
    ("friction_factor", 0.2), ("mass_error", -0.5), ("Ts", 0.004), ("encoder_counts", 65536.0)])
def test_each_unknown_reads_back_what_it_set(name, value):
    base = _bases()[name]
    u = UNKNOWNS[name]
    a = u.apply(base, value)
    assert u.coordinate(a, base) == pytest.approx(value, rel=1e-12)
    # Only its own fields changed.
    assert a.replace(**{f: getattr(base, f) for f in u.fields}) == base


def test_mass_error_is_the_plant_only_and_in_per_cent():
    a = UNKNOWNS["mass_error"].apply(AS_DESIGNED, 10.0)
    assert a.plant().m2 == pytest.approx(1.21) and a.model().m2 == AS_DESIGNED.model().m2
    assert UNKNOWNS["mass_error"].coordinate(scenario("parametric").assumptions, AS_DESIGNED) is None


def test_the_scorecard_columns_in_a_plane_are_found():
    sx, gy = UNKNOWNS["spring_rate"], UNKNOWNS["gravity_factor"]
    found = {s.key: in_plane(s.assumptions, AS_DESIGNED, sx, gy) for s in SCENARIOS}
    inside = {k: v for k, v in found.items() if v is not None}
    assert set(inside) == {"designed", "spring-radian", "horizontal"}
    assert inside["spring-radian"] == (2.0, 1.0) and inside["horizontal"][1] == 0.0
    pole, ts = UNKNOWNS["surface_pole"], UNKNOWNS["Ts"]
    inside = {s.key for s in SCENARIOS if in_plane(s.assumptions, AS_DESIGNED, pole, ts)}
    assert inside == {"designed", "fast-surface"}  # the literal surface is no triple pole
    fr, mass = UNKNOWNS["friction_factor"], UNKNOWNS["mass_error"]
    base = AS_DESIGNED.replace(friction=PLATFORM_FRICTION)
    inside = {s.key: in_plane(s.assumptions, base, fr, mass) for s in SCENARIOS}
    assert {k for k, v in inside.items() if v} == {"designed"} and inside["designed"] == (0.0, 0.0)


def _map(**study):
    return {"study": {"kind": "verdicts", "name": "t", **study},
            "axis": [{"name": "spring_rate", "values": [10.0, 114.6]},
                     {"name": "gravity_factor", "start": 0.0, "stop": 1.0, "num": 3}]}


def test_a_map_spec_is_its_grid_in_order():
    spec = verdict_spec_from_dict(_map())
    assert spec.claims == DEFAULT_CLAIMS and spec.size == 6 and spec.shape == (2, 3)
    assert list(spec.rows()) == [(0, 0, 10.0, 0.0), (0, 1, 10.0, 0.5), (0, 2, 10.0, 1.0),
                                 (1, 0, 114.6, 0.0), (1, 1, 114.6, 0.5), (1, 2, 114.6, 1.0)]
    a = spec.point(10.0, 0.5)
    assert a.plant().K1 == 10.0 and a.plant().g == pytest.approx(4.905)
    assert verdict_spec_from_dict(spec.describe()).digest() == spec.digest()
    sampling = verdict_spec_from_dict(_map(claims=["S-sampling", "C4-torque"]))
    assert sampling.claims == ("C4-torque", "S-sampling") and sampling.cases[-1] == "sampling"


@pytest.mark.parametrize("data, message", [
    ({**_map(), "metrics": {}}, r"^metrics: unknown key"),
    (_map(claims=["A-faster"]), r"^study\.claims: expected"),
    (_map(claims=["C9"]), r"^study\.claims: expected"),
    (_map(rung="sensing"), r"^study\.rung: a verdict map runs one seed"),
    ({"study": _map()["study"], "axis": _map()["axis"][:1]}, r"^axis: expected exactly two"),
    ({"study": _map()["study"], "axis": [_map()["axis"][0], {"name": "gravity_factor",
                                                             "values": [0.0, 1.5]}]},
     r"^axis\[1\]\.values\[1\]: gravity_factor: expected"),
    ({"study": _map()["study"], "axis": [_map()["axis"][0], {"name": "friction_factor",
                                                             "values": [0.5]}]},
     r"^axis\[1\]\.values\[0\]: friction_factor: expected a base with motor friction"),
    ({"study": _map()["study"], "axis": [_map()["axis"][0], {"name": "spring_rate",
                                                             "values": [1.0]}]},
     r"^axis\[1\]\.name: 'spring_rate' is already"),
    ({"study": _map()["study"], "axis": [_map()["axis"][0], {"name": "wind", "values": [1.0]}]},
     r"^axis\[1\]\.name: expected one of"),
    ({**_map(), "base": {"friction": "lots"}}, r"^base\.friction: expected one of"),
])
def test_a_bad_map_spec_names_the_key(data, message):
    with pytest.raises(ValueError, match=message):
        verdict_spec_from_dict(data)


def test_the_example_verdict_map_is_valid():
    from pathlib import Path

    from flexexo.studies import load_spec

    spec = load_spec(Path(__file__).resolve().parents[1] / "examples" / "verdicts-pole-Ts.toml")
    assert spec.kind == "verdicts" and spec.shape == (5, 5)
    assert spec.claims == ("C1-ISTSMC-track", "C4-ISTSMC-track", "C4-torque")
