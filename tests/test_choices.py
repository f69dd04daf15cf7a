"""Every number the verdicts rest on is in the dated table, and the record of revised verdicts
agrees with the verdicts now."""
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from flexexo.reproduction import cases, choices, claims, plausibility, reproduce, rules

ROOT = Path(__file__).resolve().parent.parent
REVISIONS = ROOT / "book" / "data" / "verdict_revisions.json"
SNAPSHOT = ROOT / "book" / "data" / "verdict_snapshot.json"
#: Numbers the paper prints, not choices of the reproduction.
FROM_THE_PAPER = {"FAULT_TIME", "FAULT_GAIN", "CASE3_LAMBDAS"}


def _numeric_constants(module):
    for name in module.__all__:
        val = getattr(module, name)
        if name.isupper() and isinstance(val, (int, float, tuple)) and not isinstance(val, bool):
            if isinstance(val, tuple) and not all(isinstance(x, (int, float)) for x in val):
                continue
            yield name, val


@pytest.mark.parametrize("module", [cases, plausibility, rules], ids=lambda m: m.__name__)
def test_every_numeric_constant_the_verdicts_read_is_dated(module):
    dated = {c.name.rsplit(".", 1)[-1]: c for c in choices.CHOICES}
    for name, val in _numeric_constants(module):
        if name in FROM_THE_PAPER:
            continue
        assert name in dated, f"{module.__name__}.{name} is not in flexexo.reproduction.choices.CHOICES"
        got = dated[name].value
        assert np.allclose(np.ravel(got), np.ravel(val), rtol=1e-4), (name, got, val)


def test_every_commit_named_is_in_the_history():
    git = shutil.which("git")
    if git is None or not (ROOT / ".git").exists():
        pytest.skip("no git history here")
    shallow = subprocess.run([git, "-C", str(ROOT), "rev-parse", "--is-shallow-repository"],
                             capture_output=True, text=True).stdout.strip()
    if shallow == "true":
        pytest.skip("a shallow clone: old commits are absent")
    for commit in {c.fixed_in for c in choices.CHOICES} | {choices.FIRST_VERDICTS}:
        out = subprocess.run([git, "-C", str(ROOT), "cat-file", "-t", commit],
                             capture_output=True, text=True)
        assert out.stdout.strip() == "commit", commit


def test_choices_set_after_the_first_verdicts_say_so():
    for c in choices.CHOICES:
        if c.fixed_in == choices.FIRST_VERDICTS:
            assert c.moved == choices.SAME_COMMIT, c.name
        assert c.kind in ("window", "band", "floor", "limit", "platform"), c.name


def test_the_revision_record_ends_on_every_current_verdict():
    """The last recorded verdict of every revised cell is the one in the reviewed snapshot,
    every entry names a recorded change, and each change moved at least one cell."""
    data = json.loads(REVISIONS.read_text())
    now = json.loads(SNAPSHOT.read_text())["verdicts"]
    ids = [c["id"] for c in data["changes"]]
    assert len(ids) == len(set(ids))
    last = {}
    for r in data["revisions"]:
        assert r["change"] in ids, r
        assert r["before"] != r["after"], r
        prev = last.get((r["claim"], r["scenario"]))
        if prev is not None:
            assert prev["after"] == r["before"], (prev, r)  # a cell's history is a chain
        last[r["claim"], r["scenario"]] = r
    for (claim, key), r in last.items():
        assert now[claim][key] == r["after"], (claim, key, r)
    for cid in ids:
        assert any(r["change"] == cid for r in data["revisions"]), cid
    for r in data.get("depends", []):
        assert now[r["claim"]][r["scenario"]] == r["now"], r


def test_the_old_ladder_is_kept_beside_the_record():
    old = json.loads((ROOT / "book" / "data" / "ladder_per_radian_verdicts.json").read_text())
    data = json.loads(REVISIONS.read_text())
    first = {}
    for r in data["revisions"]:
        if r["change"] != "peak-band":
            first.setdefault((r["claim"], r["scenario"]), r["before"])
    for (claim, key), before in first.items():
        assert old["verdicts"][claim][key] == before, (claim, key)


def test_findings_name_entries_of_the_errata():
    """The errata chapter splits ERRATA by FINDINGS: a key that names no entry would hide a
    finding among the discrepancies of the text."""
    from flexexo.paper import ERRATA, FINDINGS
    ids = [e["id"] for e in ERRATA]
    assert len(ids) == len(set(ids))
    assert set(FINDINGS) <= set(ids), set(FINDINGS) - set(ids)
    assert all(FINDINGS[k] for k in FINDINGS)


def test_every_erratum_has_a_stated_severity():
    from flexexo.paper import ERRATA, SEVERITY
    assert set(SEVERITY) == {"result", "proof", "notation"}
    assert all(e.get("severity") in SEVERITY for e in ERRATA), [e["id"] for e in ERRATA
                                                               if e.get("severity") not in SEVERITY]


def _claim_id_pattern():
    import re

    ids = sorted((c.id for c in claims.CLAIMS), key=len, reverse=True)
    return re.compile(r"(?<![\w-])(" + "|".join(re.escape(i) for i in ids) + r")(?![\w-])")


def _texts():
    """Every text of the dated choices and of the scenarios that a page or a file may show."""
    from dataclasses import fields

    from flexexo.reproduction import scenarios

    for c in choices.CHOICES:
        for f in fields(c):
            val = getattr(c, f.name)
            if f.name != "name" and isinstance(val, str):
                yield f"{c.name}.{f.name}", val
    for s in scenarios.SCENARIOS:
        for name in ("label", "change", "reason"):
            yield f"scenario {s.key}.{name}", getattr(s, name)
    for label, _, contradicts in scenarios.BASE_CANDIDATES:
        yield f"base candidate {label}", contradicts


def test_the_choices_and_scenarios_name_claims_by_their_text():
    """Their texts reach the reproduction's files and the pages: a claim is named by its text,
    never by its id (the tables' ``name_claims`` is a safety net, not the way to write them)."""
    pat = _claim_id_pattern()
    found = [(where, m.group(1)) for where, text in _texts() for m in [pat.search(text)] if m]
    assert not found, f"texts naming claims by id: {found}"
