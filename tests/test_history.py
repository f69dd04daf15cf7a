"""The study's history (flexexo.reproduction.history): the old verdicts beside the present
ones, and what the friction integration's revision changed, computed from the numbers."""
import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest

from flexexo.reproduction import claims, history, scenarios
from flexexo.reproduction.matrix import judge_all
from flexexo.reproduction.rules import VERDICT_LABELS

ROOT = Path(__file__).resolve().parent.parent
BEFORE = json.loads((ROOT / "book" / "data" / "friction_rk4x80_numbers.json").read_text())
FIRST = json.loads((ROOT / "book" / "data" / "first_study_verdicts.json").read_text())


class _Matrix:
    """A matrix's verdict table alone, as first_study_table reads it."""

    def __init__(self, table):
        self._table = table

    def verdict_table(self):
        return self._table


def _judged(numbers):
    return judge_all([scenarios.scenario(k) for k in numbers], numbers)


def test_the_first_studys_verdicts_stand_beside_the_first_baseline_now():
    first = {"baseline": [
        {"id": "C1-faster", "claim": "ISTSMC tracks | faster", "verdict": "reproduced", "measured": "0.2 s"},
        {"id": "gone", "claim": "an old claim", "verdict": "not reproduced", "measured": "—"}]}
    table = history.first_study_table(first, _Matrix({"C1-faster": {"first-baseline": "inconclusive"}}))
    rows = table.split("\n\n")[0].splitlines()[2:]
    assert rows == [r"| ISTSMC tracks \| faster | ✔ reproduced (0.2 s) | ? inconclusive |",
                    "| an old claim | ✘ not reproduced (—) | no longer a claim of its own |"]
    legend = table.split("\n\n")[1]
    assert all(label in legend for label in VERDICT_LABELS.values())
    with pytest.raises(ValueError, match="first: expected the first study's record"):
        history.first_study_table([], _Matrix({}))


def test_the_committed_first_study_has_a_row_per_claim_it_judged():
    table = history.first_study_table(FIRST, _Matrix({}))
    assert len(table.split("\n\n")[0].splitlines()) == 2 + len(FIRST["baseline"])


def test_numbers_unchanged_by_a_revision_move_nothing():
    keys = ["friction", "first-baseline"]
    before = {"numbers": {k: BEFORE["numbers"][k] for k in keys}}
    now = copy.deepcopy(before["numbers"])
    rev = history.friction_revision(before, now, _judged(now))
    assert rev.keys == tuple(keys) and rev.moved == 0 and rev.compared > 100
    assert rev.flipped == () and rev.changed_verdicts == () and rev.big_by_quantity == {}
    assert [r["seeds"] for r in rev.per_scenario] == [len(before["numbers"][k]) for k in keys]
    assert rev.texts()["verdicts"] == "no verdict" and rev.flipped_table() == "" and rev.verdicts_table() == ""


def test_a_revision_counts_each_moved_number_and_each_changed_outcome():
    before = {"numbers": {"friction": BEFORE["numbers"]["friction"][:3]}}
    now = copy.deepcopy(before["numbers"])
    run = now["friction"][1]["case4"]["ISTSMC"]
    finite = [q for q, v in run.items() if isinstance(v, float) and math.isfinite(v) and v != 0]
    q = finite[0]
    run[q] *= 1.10                                    # a large change (10 % of its size)
    now["friction"][2]["case4"]["ISTSMC"][q] *= 1.01  # a small one
    flip = now["friction"][0]["case1"]["PID"]
    flip["ok"] = not flip["ok"]
    rev = history.friction_revision(before, now, _judged(now))
    assert rev.moved == 3                              # the two numbers and the flag
    assert sorted(np.round(rev.relative, 4)) == [round(0.01 / 1.01, 4), round(0.1 / 1.1, 4)]
    assert rev.big_by_quantity == {q: 1}
    assert rev.flipped == (("friction", "[0]/case1/PID", not flip["ok"], flip["ok"]),)
    assert rev.per_scenario[0]["big"] == 1 and rev.per_scenario[0]["flipped"] == 1
    assert rev.texts()["over"] == "1" and rev.texts()["over_what"] == f"{q} (1)"
    assert "`[0]/case1/PID`" in rev.flipped_table()


def test_a_changed_verdict_is_named_by_its_claims_text():
    numbers = {"friction": BEFORE["numbers"]["friction"][:2]}
    real = _judged(numbers)
    table = real.verdict_table()
    cid = next(c for c in table if table[c]["friction"] != "see row")
    other = "inconclusive" if table[cid]["friction"] != "inconclusive" else "reproduced"
    moved = _Matrix({c: dict(v, friction=other) if c == cid else v for c, v in table.items()})
    rev = history.friction_revision({"numbers": numbers}, copy.deepcopy(numbers), moved)
    assert rev.changed_verdicts == (("friction", cid, table[cid]["friction"], other),)
    text = next(c.text for c in claims.CLAIMS if c.id == cid)
    assert text.replace("|", r"\|") in rev.verdicts_table() and cid not in rev.verdicts_table()


def test_revision_inputs_are_checked():
    with pytest.raises(ValueError, match="before: expected the numbers before the revision"):
        history.friction_revision({"friction": []}, {}, _Matrix({}))
    with pytest.raises(ValueError, match="big_change: expected a positive relative change, got 0"):
        history.friction_revision(BEFORE, {}, _Matrix({}), big_change=0)
    with pytest.raises(ValueError, match="numbers: expected the present numbers of"):
        history.friction_revision(BEFORE, {"friction": []}, _Matrix({}))
    with pytest.raises(ValueError, match="T: expected a positive run length"):
        history.integration_accuracy(T=0.0)
    with pytest.raises(ValueError, match="compared: expected integrators in"):
        history.integration_accuracy(T=0.05, reference_substeps=4, compared=(("x", "euler", 3),))


def test_the_eighth_order_steps_are_the_more_accurate_per_evaluation():
    """On a short stretch of the friction rung, 9 eighth-order steps per sample against 80
    classical ones: fewer plant evaluations and a smaller error against a fine reference."""
    acc = history.integration_accuracy(T=0.5, reference_substeps=1280)
    (_, n4, e4), (_, n8, e8) = acc.rows
    assert (n4, n8) == (320, 99)
    assert 0 < e8 < e4 and acc.ratio == e4 / e8
    assert "| 80 classical steps (before) | 320 |" in acc.table()
