"""The verdict rules of flexexo.reproduction.claims at their edges: each band is closed where the rule says
so, and a value one ulp beyond an edge is in the next band. Fast; no runs."""
import math

import numpy as np
import pytest

from flexexo.reproduction import claims
from flexexo.reproduction import numbers as N
from flexexo.reproduction.rules import judge_at_most, judge_number, judge_order, judge_zero
from flexexo.reproduction.rules import MIN_EFFECT, ZERO_PARTLY, ZERO_REPRODUCED


def _up(x):
    return float(np.nextafter(x, math.inf))


def _down(x):
    return float(np.nextafter(x, -math.inf))


# a paper's number of 2 or 1 makes measured/paper exact on each edge (division by a power of 2)
@pytest.mark.parametrize("value, paper, verdict", [
    (3.0, 2.0, "reproduced"),             # measured/paper = 1.5: the inner band's upper edge
    (_up(3.0), 2.0, "partly"),
    (1 / 1.5, 1.0, "reproduced"),         # its lower edge
    (_down(1 / 1.5), 1.0, "partly"),
    (6.0, 2.0, "partly"),                 # = 3: the outer band's upper edge
    (_up(6.0), 2.0, "not reproduced"),
    (1 / 3, 1.0, "partly"),               # = 1/3: its lower edge
    (_down(1 / 3), 1.0, "not reproduced"),
])
def test_number_rule_on_each_band_edge(value, paper, verdict):
    assert judge_number(value, paper) == verdict
    assert judge_number([value] * 5, paper) == verdict  # five equal seeds: the same range


def test_number_rule_range_straddling_an_edge_is_inconclusive():
    """Two seeds one on each side of an edge: their 5–95 % range crosses it."""
    assert judge_number([_down(1 / 3), 1 / 3], 1.0) == "inconclusive"
    assert judge_number([6.0, _up(6.0)], 2.0) == "inconclusive"
    assert judge_number([3.0, _up(3.0)], 2.0) == "partly"  # across the inner edge, inside the outer


@pytest.mark.parametrize("value, verdict", [
    (3.0, "reproduced"),        # ≤ 1.5·p
    (_up(3.0), "partly"),
    (6.0, "partly"),            # ≤ 3·p
    (_up(6.0), "not reproduced"),
])
def test_at_most_rule_on_each_band_edge(value, verdict):
    assert judge_at_most(value, 2.0) == verdict
    assert judge_at_most([value] * 5, 2.0) == verdict


@pytest.mark.parametrize("value, verdict", [
    (ZERO_REPRODUCED, "reproduced"),
    (_up(ZERO_REPRODUCED), "partly"),
    (ZERO_PARTLY, "partly"),
    (_up(ZERO_PARTLY), "not reproduced"),
])
def test_zero_rule_on_each_band_edge(value, verdict):
    assert (ZERO_REPRODUCED, ZERO_PARTLY) == (1.0, 5.0)
    assert judge_zero(value) == verdict
    assert judge_zero([value] * 5) == verdict


def test_bound_rules_straddling_an_edge_are_inconclusive():
    assert judge_zero([ZERO_REPRODUCED, _up(ZERO_REPRODUCED)]) == "inconclusive"
    assert judge_zero([ZERO_PARTLY, _up(ZERO_PARTLY)]) == "inconclusive"
    assert judge_at_most([3.0, _up(3.0)], 2.0) == "inconclusive"
    assert judge_at_most([6.0, _up(6.0)], 2.0) == "inconclusive"


def test_order_rule_needs_more_than_the_floor():
    """A difference equal to the floor does not decide; one ulp more does (MIN_EFFECT · mean
    size is below the floor here)."""
    floor = 0.25
    assert judge_order([[(0.0, floor)]], floor=floor) == "inconclusive"
    assert judge_order([[(0.0, _up(floor))]], floor=floor) == "reproduced"
    assert judge_order([[(floor, 0.0)]], floor=floor) == "inconclusive"
    assert judge_order([[(_up(floor), 0.0)]], floor=floor) == "not reproduced"


def test_order_rule_needs_more_than_the_minimum_effect():
    """9.75 < 10.25: the difference 0.5 is exactly MIN_EFFECT (5 %) of the mean size 10."""
    assert MIN_EFFECT == 0.05 and 0.05 * 10.0 == 0.5
    assert judge_order([[(9.75, 10.25)]]) == "inconclusive"
    assert judge_order([[(9.75, _up(10.25))]]) == "reproduced"


def test_order_rule_needs_every_seed_above_zero():
    """The 5 % point of the differences must lie above zero: of 21 seeds, one difference at
    zero and twenty at +1 put it above zero (between the first and second sorted values); two
    at zero put it at zero."""
    one = [[(10.0, 10.0)]] + [[(10.0, 11.0)]] * 20
    assert np.percentile([0.0] + [1.0] * 20, 5) > 0
    assert judge_order(one) == "reproduced"
    two = [[(10.0, 10.0)]] * 2 + [[(10.0, 11.0)]] * 19
    assert np.percentile([0.0] * 2 + [1.0] * 19, 5) == 0
    assert judge_order(two) == "inconclusive"


def _track_numbers(values):
    """Per seed, typed numbers whose STSMC time to track in Case 1 is ``values[i]`` (what
    C1-STSMC-track reads); every other entry a finished run with fillers."""
    ok = {"ok": True, "status": "ok", "t_end": 20.0}
    c1 = lambda v: N.Case1Run(**ok, overshoot_pct=0.0, time_to_track_s=v, reached_band=True)  # noqa: E731
    c2 = N.Case2Run(**ok, stable_before_fault=True, diverged_after_fault=False, band_deg=1.0,
                    recovery_s=1.0)
    c4 = N.Case4Run(**ok, rmse_deg=(1.0, 1.0), tracks=True, time_to_track_s=1.0,
                    steady_error_deg=(1.0, 1.0))
    c3 = N.Case3Numbers(N.RunStatus(**ok), (-0.45, -0.3, -0.1), (1.0, 1.0, 1.0), (1.0, 1.0, 1.0))
    sw = N.SamplingNumbers(*(N.SamplingRun(**ok, rmse_deg={"1": 1.0}, growth=1.0) for _ in "ab"))
    return [N.SeedNumbers(N.Case1Numbers(c1(1.0), c1(v), c1(1.0)), N.Case2Numbers(c2, c2, c2), c3,
                          N.Case4Numbers(c4, c4, c4), sw) for v in values]


def test_a_verdict_reports_the_sample_standard_deviation_of_the_seeds():
    """0.6, 0.7, 0.8 s: sample standard deviation 0.1 s (with n − 1), not 0.0816 s (with n)."""
    v = claims.judge(claims.claim("C1-STSMC-track"), _track_numbers([0.6, 0.7, 0.8]), "x")
    assert v.verdict == "reproduced"  # 0.7 s against the paper's 0.7 s
    assert v.spread == pytest.approx(0.1, rel=1e-12)
    assert v.value == pytest.approx(0.7, rel=1e-12)
    assert (v.low, v.high) == (pytest.approx(0.61), pytest.approx(0.79))
    one = claims.judge(claims.claim("C1-STSMC-track"), _track_numbers([0.7]), "x")
    assert one.spread == 0.0


def _flat_top_numbers(ist, st, st_ok=True):
    """One seed whose Case 4 ISTSMC and STSMC runs have the flat tops ``ist``, ``st`` [s] (per
    joint); STSMC lost at 3 s when not ``st_ok``."""
    [n] = _track_numbers([1.0])
    c4 = n.case4
    ok = dict(rmse_deg=(1.0, 1.0), tracks=True, time_to_track_s=1.0, steady_error_deg=(1.0, 1.0))
    stsmc = (N.Case4Run(ok=True, status="ok", t_end=20.0, flat_top_s=st, **ok) if st_ok
             else N.Case4Run(ok=False, status="lost", t_end=3.0))
    istsmc = N.Case4Run(ok=True, status="ok", t_end=20.0, flat_top_s=ist, **ok)
    return [N.SeedNumbers(n.case1, n.case2, n.case3, N.Case4Numbers(c4.pid, stsmc, istsmc),
                          n.sampling)]


@pytest.mark.parametrize("ist, st, verdict", [
    ((0.05, 0.02), (0.20, 0.10), "reproduced"),      # less dwell on both joints
    ((0.20, 0.10), (0.05, 0.02), "not reproduced"),  # more on both
    ((0.0, 0.0), (0.01, 0.0), "not testable"),       # STSMC's is one sample time: no flat top seen
    ((0.0, 0.0), (_up(0.01), _up(0.01)), "reproduced"),  # just above it: seen, and ISTSMC has none
])
def test_the_flat_top_claim_needs_a_flat_top_and_less_of_it(ist, st, verdict):
    """The paper's "ISTSMC handles this phenomenon better": judged only where STSMC shows a flat
    top of more than one sample time, then as an ordering on both joints."""
    v = claims.judge(claims.claim("C4-flat-top"), _flat_top_numbers(ist, st), "x")
    assert v.verdict == verdict, v
    if verdict == "not testable":
        assert v.reason.startswith("premise failed: the platform shows a flat top")


def test_the_flat_top_claim_with_a_lost_comparator_says_so():
    """A lost STSMC run has no flat top; the premise lets the rule on lost runs say why."""
    v = claims.judge(claims.claim("C4-flat-top"), _flat_top_numbers((0.0, 0.0), None, False), "x")
    assert (v.verdict, v.measured) == ("not testable", "STSMC lost")
