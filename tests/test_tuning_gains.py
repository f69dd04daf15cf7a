"""The optional ``gains`` of a scenario's assumptions: tuned gains on the controllers it builds."""
import numpy as np
import pytest

from flexexo.reproduction.scenarios import AS_DESIGNED, SCENARIOS
from flexexo.reproduction.assumptions import GAIN_CONTROLLERS


def test_no_scenario_carries_gains():
    """Every scenario of the matrix runs Table 2's gains (the field's default)."""
    assert all(s.assumptions.gains == () for s in SCENARIOS)


def test_gains_replace_only_their_controller():
    a = AS_DESIGNED.replace(gains=(("istsmc", "k1", 80.0), ("pid", "kp", (1.0, 2.0))))
    assert a.istsmc().k1 == 80.0 and a.istsmc().k2 == AS_DESIGNED.istsmc().k2
    assert a.stsmc().k1 == AS_DESIGNED.stsmc().k1
    assert a.pid().kp.tolist() == [1.0, 2.0]
    assert a.pid().ki.tolist() == AS_DESIGNED.pid().ki.tolist()
    c = (2.0, 12.0, 6.0)
    b = AS_DESIGNED.replace(gains=(("stsmc", "c", c),))
    assert b.stsmc().c.tolist() == list(c) and b.istsmc().c.tolist() == AS_DESIGNED.istsmc().c.tolist()


def test_an_explicit_lambda_wins_over_the_tuned_one():
    """Case 3 varies λ itself: its λ overrides a tuned λ, which applies otherwise."""
    a = AS_DESIGNED.replace(gains=(("istsmc", "lam", -0.2), ("istsmc", "k2", 500.0)))
    assert a.istsmc().lam == -0.2
    assert a.istsmc(-0.45).lam == -0.45 and a.istsmc(-0.45).k2 == 500.0


def test_gains_survive_another_sample_time():
    """The sampling sweep replaces Ts on the assumptions: the tuned gains stay."""
    a = AS_DESIGNED.replace(gains=(("stsmc", "k2", 900.0),)).replace(Ts=0.002)
    assert a.stsmc().k2 == 900.0 and a.stsmc().Ts == 0.002


def test_default_controllers_are_table2s():
    for name, ctrl in AS_DESIGNED.controllers().items():
        same = AS_DESIGNED.replace(gains=()).controllers()[name]
        assert np.array_equal(ctrl.constants(), same.constants())


@pytest.mark.parametrize("gains, match", [
    ([("istsmc", "k1", 1.0)], "gains: expected a tuple"),
    ((("istsmc", "k1"),), r"gains\[0\]: expected a \(controller"),
    ((("stsmc", "lam", -0.3),), r"gains\[0\]: expected a controller and setting"),
    ((("lqr", "k1", 1.0),), r"gains\[0\]"),
    ((("pid", "kp", float("nan")),), r"gains\[0\]: expected a finite number"),
    ((("pid", "kp", [1.0, 2.0]),), r"gains\[0\]: expected a finite number"),
    ((("pid", "kp", 1.0), ("pid", "kp", 2.0)), r"gains\[1\]: pid.kp is given twice"),
])
def test_bad_gains_are_refused_by_name(gains, match):
    with pytest.raises(ValueError, match=match):
        AS_DESIGNED.replace(gains=gains)


def test_every_settable_gain_is_a_setting_of_its_controller():
    built = AS_DESIGNED.controllers()
    for ctrl, names in GAIN_CONTROLLERS.items():
        c = built[ctrl.upper()]
        for n in names:
            c.replace(**{n: getattr(c, n) if n != "c" else tuple(c.c)})
