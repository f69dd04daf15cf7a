"""The claims judged with tuned gains (flexexo.studies.tuning.verdicts), and the chapter's tables."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from flexexo.reproduction.claims import CLAIMS
from flexexo.reproduction.scenarios import AS_DESIGNED, sine_reference
from flexexo.sim.simulation import simulate
from flexexo.studies.tuning.run import load_tuning
from flexexo.studies.tuning.space import AT_BOUND
from flexexo.reproduction.rules import VERDICT_LABELS
from flexexo.studies.tuning.verdicts import (COMPARATIVE, LIMITS_KEY, TUNED_KEY, column_key,
                                             costs_table, gains_table, history_figure,
                                             judge_tuned, judge_tuning, procedures_table,
                                             summary, verdict_table)

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def tuning():
    return load_tuning(ROOT / "book" / "data" / "tuning")


@pytest.fixture(scope="module")
def table2():
    return judge_tuned(())


@pytest.fixture(scope="module")
def tuned(tuning):
    return judge_tuned(tuning.gains())


def test_without_gains_the_column_is_the_scorecards_designed_column(table2):
    """The same code path as the matrix: Table 2's gains give the reviewed verdicts."""
    snap = json.loads((ROOT / "book" / "data" / "verdict_snapshot.json").read_text())["verdicts"]
    assert {c.id: table2.verdicts[c.id].verdict for c in CLAIMS} == {
        c.id: snap[c.id]["designed"] for c in CLAIMS}
    assert table2.plausibility["plausible"]


def test_comparative_claims_are_those_with_comparators():
    ids = {c.id: c for c in CLAIMS}
    assert "C4-smaller-error" in COMPARATIVE and "C2-order" in COMPARATIVE
    assert "C1-PID-overshoot" not in COMPARATIVE and "A-steady" not in COMPARATIVE
    assert all(ids[c].comparators and ids[c].rests_on is None for c in COMPARATIVE)


def test_the_tuned_gains_reach_the_runs(tuning, tuned):
    """Case 4's ISTSMC numbers of the tuned column are those of a plain run with those gains."""
    gains = tuning.record["best"]["istsmc"]["gains"]
    ctrl = tuned.scenario.assumptions.istsmc()
    assert ctrl.k1 == gains["k1"] and ctrl.lam == gains["lam"]
    res = simulate(AS_DESIGNED.plant(), ctrl, sine_reference(), 20.0, **AS_DESIGNED.sim_kwargs(0))
    late = res.t >= 2.0
    rms = [math.degrees(float(np.sqrt(np.mean(res.error[late, j] ** 2)))) for j in (0, 1)]
    np.testing.assert_allclose(tuned.numbers[0].case4.istsmc.rmse_deg, rms, rtol=1e-6)
    assert tuned.verdicts["C4-smaller-error"].measured != "" and tuned.scenario.key == "tuned"


def test_the_side_by_side_table_marks_what_moved(table2, tuned):
    tab = verdict_table(table2.verdicts, tuned)
    assert list(tab.index) == list(COMPARATIVE)
    for cid, row in tab.iterrows():
        assert row["moved"] == (table2.verdicts[cid].verdict != tuned.verdicts[cid].verdict)
    text = summary(load_tuning(ROOT / "book" / "data" / "tuning"), table2.verdicts, tuned)
    n_moved = int(tab["moved"].sum())
    assert (f"{n_moved} verdicts move" in text) or (n_moved == 1 and "1 verdict moves" in text) \
        or (n_moved == 0 and "no verdict moves" in text)


def test_the_tables_follow_the_record(tuning):
    costs = costs_table(tuning)
    rec = tuning.record
    for c, row in zip(rec["spec"]["tuning"]["controllers"], costs.itertuples()):
        assert row.tuned == rec["best"][c]["cost"] and row._1 == rec["table2_cost"][c]
    g = gains_table(tuning)
    for (_, _), row in g.iterrows():
        assert (row["at bound"] == "high") == (row["position"] >= 1 - AT_BOUND)
        assert (row["at bound"] == "low") == (row["position"] <= AT_BOUND)


def test_the_history_figure_has_a_line_per_seed(tuning):
    import matplotlib.pyplot as plt

    fig = history_figure(tuning)
    try:
        seeds = len(tuning.record["spec"]["tuning"]["seeds"])
        assert len(fig.axes) == len(tuning.record["spec"]["tuning"]["controllers"])
        assert all(len(ax.lines) == seeds + 2 for ax in fig.axes)  # seeds, Table 2, the cap
    finally:
        plt.close(fig)


# --------------------------------------------------------------------------- within the limits

@pytest.fixture(scope="module")
def limits_tuning():
    return load_tuning(ROOT / "book" / "data" / "tuning-limits")


@pytest.fixture(scope="module")
def limits_column(limits_tuning):
    return judge_tuning(limits_tuning)


def test_the_limits_column_runs_on_the_plant_it_was_tuned_on(limits_tuning, limits_column):
    """Key, drive limit and gains of the second procedure's column; its Case 4 ISTSMC numbers
    are those of a plain run with those gains and the 30 N·m drive."""
    from flexexo.reproduction.assumptions import TORQUE_LIMIT

    sc = limits_column.scenario
    assert (sc.key, sc.kind, sc.assumptions.tau_max) == (LIMITS_KEY, "tuned", TORQUE_LIMIT)
    assert sc.assumptions.gains == limits_tuning.gains()
    assert column_key(limits_tuning.spec) == LIMITS_KEY
    assert column_key(load_tuning(ROOT / "book" / "data" / "tuning").spec) == TUNED_KEY
    ctrl = sc.assumptions.istsmc()
    assert ctrl.k2 == limits_tuning.record["best"]["istsmc"]["gains"]["k2"]
    res = simulate(AS_DESIGNED.plant(), ctrl, sine_reference(), 20.0,
                   **AS_DESIGNED.replace(tau_max=TORQUE_LIMIT).sim_kwargs(0))
    late = res.t >= 2.0
    rms = [math.degrees(float(np.sqrt(np.mean(res.error[late, j] ** 2)))) for j in (0, 1)]
    np.testing.assert_allclose(limits_column.numbers[0].case4.istsmc.rmse_deg, rms, rtol=1e-6)


def test_table2_on_the_limited_plant_is_its_own_baseline(limits_tuning):
    """Table 2's gains on the plant with the drive's limit: the same key and limit, no gains."""
    base = judge_tuning(limits_tuning, table2=True)
    assert base.scenario.assumptions.gains == () and base.scenario.assumptions.tau_max == 30.0
    assert set(base.verdicts) == {c.id for c in CLAIMS}


def test_the_summary_says_what_the_limits_held(limits_tuning, limits_column):
    text = summary(limits_tuning, judge_tuning(limits_tuning, table2=True).verdicts,
                   limits_column)
    if limits_column.plausibility["plausible"]:
        assert "passes the plausibility check" in text
    else:
        assert "fails the plausibility check" in text and "did not see" in text
        assert "has no torque limit" not in text  # that is the first procedure's reason


def test_the_procedures_table_has_a_column_per_procedure(table2, tuned, limits_column):
    tab = procedures_table({"Table 2": table2.verdicts, "T1": tuned.verdicts,
                            "T2": limits_column.verdicts})
    assert list(tab.columns) == ["Table 2", "T1", "T2"] and len(tab) == len(COMPARATIVE)
    texts = {c.id: c.text for c in CLAIMS}
    for cid in COMPARATIVE:
        assert tab.loc[texts[cid], "T2"] == VERDICT_LABELS[limits_column.verdicts[cid].verdict]


def test_the_outcomes_add_up_and_only_the_limits_procedure_has_runs_beyond_them(tuning,
                                                                                limits_tuning):
    from flexexo.studies.tuning.space import COST_CAP, LOST_BASE
    from flexexo.studies.tuning.verdicts import outcomes_table

    for t in (tuning, limits_tuning):
        tab = outcomes_table(t)
        h = t.history
        ok = "within the limits" if t is limits_tuning else "finished"
        for name, row in tab.iterrows():
            assert row[ok] + row["beyond the limits"] + row["lost"] == row["evaluations"]
        assert tab["evaluations"].sum() == len(h)
        assert tab["lost"].sum() == int((h["cost"] > LOST_BASE).sum())
    assert outcomes_table(tuning)["beyond the limits"].sum() == 0  # no limits in its cost
    beyond = limits_tuning.history["cost"].between(COST_CAP, LOST_BASE, inclusive="right")
    assert outcomes_table(limits_tuning)["beyond the limits"].sum() == int(beyond.sum())


def test_the_comparison_of_two_tunings_names_equal_and_differing_gains(tuning, limits_tuning):
    from flexexo.studies.tuning.verdicts import compare_tunings

    same = compare_tunings(tuning, tuning)
    assert same.count("with the same gains") == len(tuning.record["best"])
    text = compare_tunings(tuning, limits_tuning)
    a, b = tuning.record["best"], limits_tuning.record["best"]
    for c, name in (("pid", "PID"), ("stsmc", "STSMC"), ("istsmc", "ISTSMC")):
        part = text.split(f"{name} costs ")[1].split(";")[0]
        assert ("with the same gains" in part) == (a[c]["gains"] == b[c]["gains"]), c


def test_the_side_by_side_table_takes_its_headings(table2, tuned):
    tab = verdict_table(table2.verdicts, tuned, names=("Table 2, 30 N·m", "T2"))
    assert list(tab.columns) == ["claim", "where", "Table 2, 30 N·m", "measured (Table 2, 30 N·m)",
                                 "T2", "measured (T2)", "moved"]
