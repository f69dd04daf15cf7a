"""The claims beside the scorecard: the base rung, the maps' reach and the tuned column, on
hand-built inputs (no closed-loop run)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from flexexo.reproduction.claims import CLAIMS
from flexexo.reproduction.matrix import Matrix
from flexexo.reproduction.rules import VERDICT_LABELS, Verdict
from flexexo.reproduction.scenarios import scenario
from flexexo.studies.maps.report import claim_reach
from flexexo.studies.overview import overview_markdown, with_tuned_column
from flexexo.studies.tuning.verdicts import TunedColumn, tuned_scenario

pytest.importorskip("pandas")


@pytest.fixture
def maps(load_module):
    """The hand-built maps of tests/test_maps_report.py (its ``_table``, ``OK``, ``VERDICTS``)."""
    return load_module("tests/test_maps_report.py")


def _matrix(verdict="not reproduced"):
    base = scenario("designed")
    return Matrix([base], {c.id: {base.key: Verdict(c.id, base.key, verdict, "—", "")} for c in CLAIMS},
                  {base.key: {"plausible": True, "fails": []}})


def _tuned(verdict="reproduced", plausible=True):
    sc = tuned_scenario((("stsmc", "k1", 80.0),))
    fails = [] if plausible else ["the drive's torque limit exceeded"]
    return TunedColumn(sc, {c.id: Verdict(c.id, sc.key, verdict, "—", "") for c in CLAIMS}, [],
                       {"plausible": plausible, "fails": fails})


def test_the_tuned_column_is_added_last_and_the_matrix_is_left_alone():
    m, t = _matrix(), _tuned(plausible=False)
    both = with_tuned_column(m, t)
    assert [s.key for s in both.scenarios] == ["designed", "tuned"]
    assert [s.key for s in m.scenarios] == ["designed"] and "tuned" not in m.verdicts["C4-torque"]
    assert both.verdicts["C4-torque"]["tuned"].verdict == "reproduced"
    assert both.verdicts["C4-torque"]["designed"].verdict == "not reproduced"
    assert not both.is_plausible("tuned") and both.is_plausible("designed")
    assert both.short_labels(("rung", "tuned")) == {"designed": "R1", "tuned": "T1"}


def test_a_second_tuned_column_or_other_claims_are_refused():
    both = with_tuned_column(_matrix(), _tuned())
    with pytest.raises(ValueError, match=r"^matrix: expected no column 'tuned' yet"):
        with_tuned_column(both, _tuned())
    t = _tuned()
    short = dataclasses.replace(t, verdicts={k: v for k, v in t.verdicts.items() if k != "C4-torque"})
    with pytest.raises(ValueError, match=r"^tuned: expected verdicts of the matrix's .*C4-torque"):
        with_tuned_column(_matrix(), short)


def test_the_reach_of_each_claim_adds_up_its_maps(maps):
    _table, OK, VERDICTS = maps._table, maps.OK, maps.VERDICTS
    table = _table(plausible=OK, verdicts=VERDICTS)
    other = _table("other", verdicts={**VERDICTS, "C4-torque": lambda i, j: "not testable"})
    reach = claim_reach({"hand": table, "other": other})
    torque, rev, track = reach["C4-torque"], reach["C4-reversal"], reach["C1-STSMC-track"]
    assert (torque.extent, torque.held, torque.plausible, torque.maps_held, torque.maps) == \
        ("part", 11, 23, 1, 2)
    assert (rev.extent, rev.held, rev.plausible) == ("part", 8, 23)
    assert rev.deciders == ("gravity_factor", "spring_rate")
    assert (track.extent, track.held) == ("nowhere", 0)
    alone = claim_reach({"hand": table})["C4-torque"]
    assert (alone.extent, alone.held, alone.plausible) == ("whole", 11, 11)
    # one plausible point where it fails is enough to make it "part"
    one_off = {**VERDICTS, "C4-torque": lambda i, j: "partly" if (i, j) == (1, 1) else "reproduced"}
    off = claim_reach({"hand": _table(plausible=OK, verdicts=one_off)})["C4-torque"]
    assert (off.extent, off.held, off.plausible) == ("part", 10, 11)
    none = claim_reach({"hand": _table(plausible=np.zeros((3, 4), bool), verdicts=VERDICTS)})
    assert {r.extent for r in none.values()} == {"no plausible point"}


def test_the_overview_has_a_row_per_case_claim_with_its_three_verdicts(maps):
    reach = claim_reach({"hand": maps._table(plausible=maps.OK, verdicts=maps.VERDICTS)})
    md = overview_markdown(_matrix(), reach, _tuned(plausible=False))
    lines = md.splitlines()
    assert lines[0] == "| claim | as designed | where it holds on the maps | tuned gains ⚠ |"
    rows = lines[2:]
    assert len(rows) == sum(c.rests_on is None for c in CLAIMS)
    torque = next(r for r in rows if r.startswith("| ISTSMC's torque is similar in size to STSMC's |"))
    assert torque == (f"| ISTSMC's torque is similar in size to STSMC's | {VERDICT_LABELS['not reproduced']} | "
                      f"everywhere (11 of 11 plausible points, on 1 of 1 map) | {VERDICT_LABELS['reproduced']} ⚠ |")
    rev = next(r for r in rows if r.startswith("| ISTSMC's error at the reversals"))
    assert "in part (4 of 11 plausible points, on 1 of 1 map; decided by gravity in the plane of motion, sin(tilt) and spring rate K1 = K2)" in rev
    assert "nowhere (0 of 11 plausible points, on 0 of 1 map)" in next(r for r in rows if r.startswith("| STSMC tracks the step"))
    assert "— (on no map)" in next(r for r in rows if r.startswith("| PID overshoots"))
    plain = overview_markdown(_matrix(), reach, _tuned(plausible=True))
    assert "⚠" not in plain


def _limits(verdict="reproduced", plausible=True):
    sc = tuned_scenario((("stsmc", "k1", 80.0),), torque_limit=30.0, key="tuned-limits")
    return TunedColumn(sc, {c.id: Verdict(c.id, sc.key, verdict, "—", "") for c in CLAIMS}, [],
                       {"plausible": plausible, "fails": [] if plausible else ["x"]})


def test_both_procedures_get_their_column_in_the_matrix_and_on_the_landing_page(maps):
    both = with_tuned_column(with_tuned_column(_matrix(), _tuned(plausible=False)),
                             _limits(verdict="partly"))
    assert [s.key for s in both.scenarios] == ["designed", "tuned", "tuned-limits"]
    assert both.short_labels(("rung", "tuned")) == {"designed": "R1", "tuned": "T1",
                                                    "tuned-limits": "T2"}
    assert both.scenarios[-1].assumptions.tau_max == 30.0
    reach = claim_reach({"hand": maps._table(plausible=maps.OK, verdicts=maps.VERDICTS)})
    md = overview_markdown(_matrix(), reach, [_tuned(plausible=False), _limits(verdict="partly")])
    lines = md.splitlines()
    assert lines[0] == ("| claim | as designed | where it holds on the maps | tuned gains ⚠ | "
                        "tuned within the limits |")
    assert lines[1] == "|---|---|---|---|---|"
    torque = next(r for r in lines[2:] if r.startswith("| ISTSMC's torque is similar"))
    assert torque.endswith(f"| {VERDICT_LABELS['reproduced']} ⚠ | {VERDICT_LABELS['partly']} |")
    with pytest.raises(ValueError, match=r"^tuned: expected columns of distinct keys"):
        overview_markdown(_matrix(), reach, [_tuned(), _tuned()])


def test_the_fair_tuning_sentence_counts_only_plausible_columns():
    from flexexo.studies.overview import fair_tuning_sentence

    n = sum(c.rests_on is None for c in CLAIMS)
    none = fair_tuning_sentence([_tuned(plausible=False), _limits(plausible=False)])
    assert "No tuned column passes it" in none and "claims are reproduced" not in none
    one = fair_tuning_sentence([_tuned(plausible=False), _limits(verdict="reproduced")])
    assert f"{n} of {n} claims are reproduced" in one and "No tuned column" not in one
    assert "procedure within the limits, whose column passes" in one
    assert ("The column of the first procedure fails the plausibility check (the drive's torque "
            "limit exceeded).") in one
    zero = fair_tuning_sentence([_limits(verdict="partly")])
    assert f"0 of {n} claims are reproduced." in zero
