"""Controllers are values: frozen after construction, changed only into new, validated ones.

A controller changed after a run once ran a law that was neither the old nor
the new one (a surface of two gains read past the settings vector in C; a new
λ with the old proportional exponent). Here every setting is frozen, and
``replace`` (or :func:`dataclasses.replace`) builds a new controller through
the constructor's checks, its derived quantities derived again.
"""
import dataclasses
import math
import pickle

import numpy as np
import pytest

import flexexo as fx
from flexexo.paper import surface_gains

C = surface_gains("triple_pole")
P = fx.Params.paper()
SINES = fx.Reference(fx.Sine(math.radians(-15), 0.5), fx.Sine(math.radians(20), 0.5))


def _controllers():
    return {
        "pid": fx.PID.paper(gravity=P),
        "pid-motor": fx.PID(2.0, 1.0, 0.1, Ts=0.01, feedback="motor", model=P),
        "istsmc-constructor": fx.ISTSMC(C, 40.0, 200.0, -0.3, 0.01, P),
        "stsmc": fx.STSMC.paper(P),
        "istsmc": fx.ISTSMC.paper(P),
    }


SETTINGS = {
    "pid": {"kp": 1.0, "ki": 1.0, "kd": 1.0, "Ts": 0.02, "Tf": 0.02, "tau_max": 5.0,
            "feedback": "motor", "gravity": None, "form": "ideal", "model": P},
    "pid-motor": {"kp": 1.0, "Ts": 0.02, "model": None},
    "istsmc-constructor": {"c": [1.0, 2.0], "k1": -1.0, "k2": 1.0, "lam": 5.0, "Ts": 0.0,
                           "model": None, "exponent": -1.0, "discretization": "proper"},
    "stsmc": {"c": [1.0, 2.0, 3.0], "k1": 1.0, "k2": -1.0, "Ts": 0.02, "model": P,
              "paper_exponent": True, "discretization": "implicit", "lam": -0.3,
              "exponent": 1.0},
    "istsmc": {"c": [1.0, 2.0], "k1": 1.0, "k2": -1.0, "lam": -0.2, "Ts": -0.01, "model": P,
               "exponent": 0.8, "discretization": "implicit"},
}
CASES = [(kind, name) for kind, names in SETTINGS.items() for name in names]


@pytest.mark.parametrize("kind, name", CASES, ids=[f"{k}-{n}" for k, n in CASES])
def test_no_setting_can_be_assigned_after_construction(kind, name):
    ctrl = _controllers()[kind]
    before = ctrl.settings()
    with pytest.raises(AttributeError, match=r"replace") as info:
        setattr(ctrl, name, SETTINGS[kind][name])
    assert isinstance(info.value, dataclasses.FrozenInstanceError)
    assert name in str(info.value)
    with pytest.raises(AttributeError, match=r"replace"):
        delattr(ctrl, name)
    assert ctrl.settings() == before


@pytest.mark.parametrize("kind", ["pid", "istsmc"])
def test_no_new_attribute_and_no_runtime_state_can_be_set(kind):
    ctrl = _controllers()[kind]
    for name in ("state", "diagnostics", "gain", "_law"):
        with pytest.raises(AttributeError, match=r"replace"):
            setattr(ctrl, name, np.zeros(4))


@pytest.mark.parametrize("kind, name", [("pid", "kp"), ("pid", "ki"), ("pid", "kd"),
                                        ("istsmc", "c"), ("stsmc", "c")])
def test_array_settings_are_read_only_and_not_shared_with_the_caller(kind, name):
    ctrl = _controllers()[kind]
    with pytest.raises(ValueError, match="read-only"):
        getattr(ctrl, name)[0] = 123.0
    given = np.array([1.0, 2.0, 3.0]) if name == "c" else np.array([1.0, 2.0])
    other = ctrl.replace(**{name: given})
    given[0] = 123.0  # the caller's array changed afterwards: not the controller's
    assert getattr(other, name)[0] == 1.0


def test_a_surface_of_two_gains_after_a_run_cannot_produce_a_result():
    """The issue's case: ``c.c = [1, 2]`` after a run once gave ``status="ok"`` and a
    15°/20° error, the compiled loop reading 8 bytes past the settings."""
    ctrl = fx.ISTSMC.paper(P)
    fx.simulate(P, ctrl, SINES, 0.5)
    with pytest.raises(AttributeError, match="replace"):
        ctrl.c = np.array([1.0, 2.0])
    with pytest.raises(ValueError, match=r"^c: expected shape \(3,\)"):
        ctrl.replace(c=np.array([1.0, 2.0]))
    with pytest.raises(ValueError, match=r"^c: expected shape \(3,\)"):
        dataclasses.replace(ctrl, c=np.array([1.0, 2.0]))


BAD_REPLACEMENTS = [
    ("istsmc", {"k2": -1.0}, r"^k2: expected a positive number"),
    ("istsmc", {"k1": 0.0}, r"^k1: expected a positive number"),
    ("istsmc", {"exponent": -1.0}, r"^exponent: expected a positive number"),
    ("istsmc", {"lam": 5.0}, r"^lam: expected a value in \[-1/2, 0\)"),
    ("istsmc", {"Ts": 0.0}, r"^Ts: expected a positive number"),
    ("istsmc", {"Ts": -0.01}, r"^Ts: expected a positive number"),
    ("istsmc", {"Ts": float("nan")}, r"^Ts: expected a finite number"),
    ("istsmc", {"model": None}, r"^model: expected a flexexo.Params"),
    ("istsmc", {"discretization": "rk4"}, r"^discretization: expected one of"),
    ("istsmc", {"c": [1.0, -2.0, 3.0]}, r"^c: expected positive surface gains"),
    ("stsmc", {"k2": -1.0}, r"^k2: expected a positive number"),
    ("stsmc", {"paper_exponent": "yes"}, r"^paper_exponent: expected True or False"),
    ("pid", {"kp": -1.0}, r"^kp: expected non-negative gains"),
    ("pid", {"kd": [1.0, 2.0, 3.0]}, r"^kd: expected one gain or one per joint"),
    ("pid", {"Tf": -1.0}, r"^Tf: expected a non-negative number"),
    ("pid", {"tau_max": 0.0}, r"^tau_max: expected a positive number or inf"),
    ("pid", {"feedback": "motor"}, r"^model: expected a flexexo.Params with feedback='motor'"),
    ("pid", {"form": "series"}, r"^form: expected one of"),
    ("pid", {"Ts": 0.0}, r"^Ts: expected a positive number"),
]


@pytest.mark.parametrize("kind, changes, msg", BAD_REPLACEMENTS,
                         ids=[f"{k}-{'-'.join(c)}" for k, c, _ in BAD_REPLACEMENTS])
def test_replace_refuses_what_the_constructor_refuses(kind, changes, msg):
    ctrl = _controllers()[kind]
    with pytest.raises(ValueError, match=msg):
        ctrl.replace(**changes)
    with pytest.raises(ValueError, match=msg):
        dataclasses.replace(ctrl, **changes)


def test_replace_refuses_unknown_and_fixed_names():
    with pytest.raises(ValueError, match=r"^ISTSMC.replace: unknown setting\(s\) \['gain'\]"):
        fx.ISTSMC.paper(P).replace(gain=1.0)
    # STSMC is λ = -1/2 with the exponent of paper_exponent: neither can be replaced
    for name in ("lam", "exponent"):
        with pytest.raises(ValueError, match=rf"^STSMC.replace: unknown setting\(s\) \['{name}'\]"):
            fx.STSMC.paper(P).replace(**{name: 0.7})


def test_replacing_lambda_derives_the_proportional_exponent_again():
    """λ set to −0.2 gives p = 0.8: the law of a controller built with λ = −0.2, not a hybrid
    of the new λ and the old p = 0.7."""
    ctrl = fx.ISTSMC.paper(P)
    fx.simulate(P, ctrl, SINES, 0.5)
    changed = ctrl.replace(lam=-0.2)
    fresh = fx.ISTSMC.paper(P, lam=-0.2)
    assert changed.proportional_exponent == 0.8 == fresh.proportional_exponent
    assert changed == fresh and hash(changed) == hash(fresh)
    np.testing.assert_array_equal(changed.constants(), fresh.constants())
    a, b = fx.simulate(P, changed, SINES, 0.5), fx.simulate(P, fresh, SINES, 0.5)
    np.testing.assert_array_equal(a.x, b.x)
    assert a.meta["controller"] == b.meta["controller"]
    assert a.meta["controller"]["lam"] == -0.2 and a.meta["controller"]["exponent"] == 0.8
    # an explicit exponent is a setting of its own and survives a new λ
    fixed = fx.ISTSMC.paper(P, exponent=0.9).replace(lam=-0.2)
    assert fixed.proportional_exponent == 0.9 and fixed.exponent == 0.9
    # STSMC's exponent follows paper_exponent
    st = fx.STSMC.paper(P)
    assert (st.proportional_exponent, st.replace(paper_exponent=True).proportional_exponent) \
        == (0.5, 1.0)
    assert st.lam == -0.5


@pytest.mark.parametrize("kind", list(_controllers()))
def test_a_replaced_controller_runs_as_one_built_with_the_new_values(kind):
    ctrl = _controllers()[kind]
    changes = {"Ts": 0.005} if kind.startswith("pid") else {"Ts": 0.005, "k1": 30.0}
    first = fx.simulate(P, ctrl, SINES, 0.3, compile=False)
    changed = ctrl.replace(**changes)
    built = type(ctrl)(**{**{f.name: getattr(ctrl, f.name) for f in dataclasses.fields(ctrl)
                             if f.init}, **changes})
    assert changed == built and changed != ctrl
    a = fx.simulate(P, changed, SINES, 0.3, compile=False)
    b = fx.simulate(P, built, SINES, 0.3, compile=False)
    np.testing.assert_array_equal(a.x, b.x)
    assert a.meta["controller"] == b.meta["controller"]
    again = fx.simulate(P, ctrl, SINES, 0.3, compile=False)  # the original is unchanged
    np.testing.assert_array_equal(again.x, first.x)


@pytest.mark.parametrize("kind", list(_controllers()))
def test_pickling_keeps_the_controller_and_its_law(kind):
    ctrl = _controllers()[kind]
    y, r = np.zeros(8), np.r_[0.1, 0.0, 0.05, np.zeros(7)]
    expected = ctrl.step(0.0, y, r)
    back = pickle.loads(pickle.dumps(ctrl))
    assert back == ctrl and hash(back) == hash(ctrl) and repr(back) == repr(ctrl)
    back.reset()
    np.testing.assert_array_equal(back.step(0.0, y, r), expected)
    with pytest.raises(AttributeError, match="replace"):
        back.Ts = 1.0


def test_equality_and_hash_follow_the_settings():
    a, b = fx.ISTSMC.paper(P), fx.ISTSMC.paper(P)
    assert a == b and hash(a) == hash(b) and len({a, b}) == 1
    assert a != a.replace(k1=41.0)
    assert fx.ISTSMC.paper(P, lam=-0.5) != fx.STSMC.paper(P)
    a.step(0.0, np.zeros(8), np.zeros(10))  # the runtime state is not a setting
    assert a == b
    assert fx.PID.paper() == fx.PID.paper() and fx.PID.paper() != fx.PID.paper(Ts=0.02)


def test_repr_names_the_class_and_every_setting():
    text = repr(fx.ISTSMC.paper(P))
    assert text.startswith("ISTSMC(c=[") and "lam=-0.3" in text and "Ts=0.01" in text
    assert "discretization='euler'" in text


def test_step_and_reset_keep_a_runtime_state_that_does_not_change_the_law():
    ctrl = fx.ISTSMC.paper(P)
    y, r = np.zeros(8), np.r_[0.1, 0.0, 0.05, np.zeros(7)]
    first = ctrl.step(0.0, y, r)
    assert ctrl.state is not None and ctrl.diagnostics.shape == (4,)
    with pytest.raises(ValueError, match="read-only"):
        ctrl.diagnostics[0] = 1.0
    ctrl.reset()
    assert ctrl.state is None
    np.testing.assert_array_equal(ctrl.step(0.0, y, r), first)


@pytest.mark.parametrize("name, value, msg", [("Ts", -1.0, r"^Ts: expected a positive number"),
                                              ("k2", -1.0, r"^k2: expected a positive number"),
                                              ("c", np.array([1.0, 2.0]), r"^c: expected shape")])
def test_simulate_and_export_check_a_controller_by_its_constructor(tmp_path, name, value, msg):
    """A field set around the checks (``object.__setattr__``) is refused by the same checks
    before a run or an export: ``export_c`` once wrote ``#define ISTSMC_TS -1.0``."""
    from flexexo import export

    ctrl = fx.ISTSMC.paper(P)
    object.__setattr__(ctrl, name, value)
    with pytest.raises(ValueError, match=msg):
        fx.simulate(P, ctrl, SINES, 0.1)
    with pytest.raises(ValueError, match=msg):
        fx.simulate_batch([P], ctrl, SINES, 0.1, workers=1)
    with pytest.raises(ValueError, match=msg):
        export.export_c(ctrl, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_export_c_at_minus_one_half_points_to_stsmc_like_simulate(tmp_path):
    from flexexo.cli import main

    code = main(["export-c", "--lam", "-0.5", "--out", str(tmp_path / "x")])
    assert code == 2 and not (tmp_path / "x").exists()
