"""The case chapters: their claim tables and conclusions come from the matrix, their figures stay
within the physical ranges and cut a lost run where it stopped, and running a chapter writes
nothing under the repository's tracked folders."""
import dataclasses
import json
import math
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from flexexo.reproduction import case_summary, reproduce
from flexexo.reproduction.case_page import CASE_PAGES, caption_texts, case_page
from flexexo.reproduction.case_summary import (COMMON_VERDICT, claim_rows, claim_table, conclusion,
                                               decided_by, legend)
from flexexo.reproduction.claims import CLAIMS
from flexexo.reproduction.figures import case_figure, load_runs
from flexexo.reproduction.matrix import Matrix
from flexexo.reproduction.rules import VERDICT_LABELS
from flexexo.reproduction.assumptions import TORQUE_LIMIT
from flexexo.sim.loss import DEFAULT_LOSS

ROOT = Path(__file__).resolve().parent.parent
CASES = ("1", "2", "3", "4")


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory):
    """The full reproduction: the book's, if the test command has just built it; else a fresh one."""
    stage = os.environ.get("FLEXEXO_BOOK_STAGE")
    out = Path(stage) / "_build" / "reproduction" if stage else tmp_path_factory.mktemp("reproduction")
    matrix, numbers = reproduce.load_or_run(out)
    return out, matrix, numbers


# --------------------------------------------------------------------------- claim table
@pytest.mark.parametrize("case", CASES)
def test_the_claim_table_is_the_matrix_claims_of_the_case_with_their_verdicts(reproduction, case):
    _, matrix, numbers = reproduction
    rows = claim_rows(matrix, numbers, case)
    mine = [c for c in CLAIMS if c.case == case]
    assert [r.claim for r in rows] == [c.text for c in mine]
    assert [r.verdict for r in rows] == [matrix.verdicts[c.id]["designed"].verdict for c in mine]
    table = claim_table(rows).splitlines()[2:]
    assert len(table) == len(mine)
    for line, r in zip(table, rows):
        cells = [x.strip() for x in re.split(r"(?<!\\)\|", line)[1:-1]]
        assert cells[0] == r.claim.replace("|", "\\|") and cells[3] == VERDICT_LABELS[r.verdict]
        assert all(cells), line  # paper, measured and why are never empty
    # claims by their text, never their id
    ids = {c.id for c in CLAIMS}
    assert not [i for i in ids if re.search(rf"\b{re.escape(i)}\b", claim_table(rows))]


def test_the_claim_rule_that_decided_is_the_one_the_matrix_applied(reproduction):
    """decided_by follows claims.judge: a common rule gives its own verdict, the claim's rule leaves
    the seeds' agreement counted; over every claim and every scenario."""
    _, matrix, numbers = reproduction
    seen = set()
    for c in CLAIMS:
        for key, v in matrix.verdicts[c.id].items():
            rule, _ = decided_by(c, numbers[key])
            seen.add(rule)
            if rule in COMMON_VERDICT:
                assert v.verdict == COMMON_VERDICT[rule] and v.agree is None, (c.id, key, rule)
            elif rule == "rule":
                assert v.agree is not None, (c.id, key)
            else:
                assert rule == "abstract" and v.verdict == "see row"
    # every kind of decision the book's claims reach is met; "none" only while a claim has no rule
    assert {"premise", "subject", "comparator", "rule"} <= seen
    assert ("none" in seen) == any(c.rule == "none" for c in CLAIMS if c.rests_on is None)


def test_a_lost_subject_says_when_and_why_in_the_table(reproduction):
    _, matrix, numbers = reproduction
    row = next(r for r in claim_rows(matrix, numbers, "1") if r.claim == "STSMC tracks the step after 0.7 s")
    rec = numbers["designed"][0].runs["case1"]["STSMC"]
    if rec["status"] != "lost":
        pytest.skip("STSMC no longer loses the arm in Case 1 as designed")
    assert row.verdict == "not reproduced"
    assert f"at {rec['t_end']:.3g} s" in row.why and "lost the arm" in row.why


# --------------------------------------------------------------------------- conclusion
def _flipped(matrix, cid, key, verdict):
    verdicts = {c: dict(row) for c, row in matrix.verdicts.items()}
    verdicts[cid][key] = dataclasses.replace(verdicts[cid][key], verdict=verdict)
    return Matrix(matrix.scenarios, verdicts, matrix.plausibility)


@pytest.mark.parametrize("case", CASES)
def test_the_conclusion_changes_when_a_verdict_changes(reproduction, case):
    _, matrix, numbers = reproduction
    before = conclusion(matrix, numbers, case)
    spec = next(c for c in CLAIMS if c.case == case)
    was = matrix.verdicts[spec.id]["designed"].verdict
    now = "reproduced" if was != "reproduced" else "not reproduced"
    after = conclusion(_flipped(matrix, spec.id, "designed", now), numbers, case)
    assert after != before
    word = {"reproduced": "Reproduced: ", "not reproduced": "Not reproduced: "}[now]
    assert word + f"“{spec.text}”" in after or (word in after and f"“{spec.text}”" in after.split(word, 1)[1])
    assert f"“{spec.text}”" in before


def test_the_conclusion_says_on_which_rungs_runs_lose_the_arm(reproduction):
    """The base rung's losses come from the runs (Case 1 as designed: every run, the old box said
    only the rungs above it), and a run's fate changed moves the text."""
    _, matrix, numbers = reproduction
    text = conclusion(matrix, numbers, "1")
    for name, rec in numbers["designed"][0].runs["case1"].items():
        if rec["status"] != "ok":
            assert f"{name} {'lost the arm' if rec['status'] == 'lost' else 'diverged'}" in text
            assert f"at {rec['t_end']:.3g} s" in text
    seed = numbers["designed"][0]
    runs = json.loads(json.dumps(seed.runs))
    for rec in runs["case1"].values():
        rec.update(status="ok", message="completed", t_end=5.0)
    changed = {**numbers, "designed": [dataclasses.replace(seed, runs=runs)]}
    assert conclusion(matrix, changed, "1") != text
    assert "on *as designed*, every run finished" in conclusion(matrix, changed, "1")


@pytest.mark.parametrize("case", sorted(CASE_PAGES))
def test_every_symbol_of_a_chapters_tables_has_its_legend(reproduction, case):
    out, matrix, numbers = reproduction
    page = case_page(case, out, downloads=out.parent / "test-downloads")
    summary = page.summary_markdown()
    tables = [claim_table(claim_rows(matrix, numbers, page.spec.claims)), page.numbers_markdown(),
              page.verdicts_markdown()]
    line = legend(tables)
    assert line in summary
    symbols = [lab.split(" ", 1)[0] for lab in VERDICT_LABELS.values()] + ["⚠", "—", *case_summary.SYMBOLS]
    for sym in symbols:
        if any(sym in t for t in tables):
            assert re.search(rf"(^|; |: ){re.escape(sym)} \w", line), (sym, line)
    assert "⚠" in "".join(tables)  # the ladder's implausible rungs are marked, so the legend is tested
    ids = {c.id for c in CLAIMS}
    assert not [i for i in ids if re.search(rf"\b{re.escape(i)}\b", summary + page.verdicts_markdown())]


# --------------------------------------------------------------------------- figures
def _run_lines(ax):
    """The lines a run draws (coloured C0…, no marker), as drawn."""
    return [ln for ln in ax.lines if ln.get_marker() in ("None", None, "") and ln.get_linestyle() == "-"]


@pytest.mark.parametrize("case", sorted(CASE_PAGES))
def test_every_axis_stays_within_the_physical_range(reproduction, case):
    out = reproduction[0]
    joint = math.degrees(DEFAULT_LOSS.joint_range)
    assert caption_texts(case)["joint_range"] == f"±{joint:.0f}°"
    assert caption_texts(case)["torque_range"] == f"±{TORQUE_LIMIT:g} N·m"
    for f in CASE_PAGES[case].figures:
        fig = case_figure(out, case, f.key, joints=f.joints)
        for i, ax in enumerate(fig.axes):
            lo, hi = ax.get_ylim()
            cap = TORQUE_LIMIT if ax.get_ylabel().startswith(r"$\tau") else joint
            assert -cap <= lo < hi <= cap, (f.key, ax.get_ylabel(), lo, hi)


def test_a_lost_run_is_cut_at_its_loss_time_and_marked(reproduction):
    """A run whose record goes on after its declared loss is drawn only up to it, marked at its
    last drawn sample, and its legend entry says when."""
    from flexexo.sim.plots import plot_runs

    out = reproduction[0]
    runs = load_runs(out, "designed", "case1")
    lost = runs["STSMC"]
    assert lost.status == "lost"
    meta = json.loads(json.dumps(lost.meta))
    meta["lost"]["t"] = 1.0  # declared at 1 s, the record running on
    early = dataclasses.replace(lost, meta=meta)
    fig = plot_runs([runs["ISTSMC"], early], ["ISTSMC", "STSMC"], joint=1)
    for ax in fig.axes:
        lines = [ln for ln in ax.lines if ln.get_color() == "C1"]
        drawn = [ln for ln in lines if ln.get_marker() in ("None", None, "")]
        marks = [ln for ln in lines if ln.get_marker() in ("x", "^", "v")]
        assert drawn and max(np.max(ln.get_xdata()) for ln in drawn) < 1.0
        assert len(marks) == 1 and marks[0].get_xdata()[0] == pytest.approx(np.max(drawn[0].get_xdata()))
    texts = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "STSMC (lost at 1.00 s)" in texts
    handle = fig.axes[0].get_legend().legend_handles[texts.index("STSMC (lost at 1.00 s)")]
    assert handle.get_marker() == "x"


def test_the_case_figures_cut_every_stopped_run_where_it_stopped(reproduction):
    out = reproduction[0]
    fig = case_figure(out, "case2", "designed")
    runs = load_runs(out, "designed", "case2")
    stops = sorted(r.stopped_at for r in runs.values() if not r.ok)
    ends = sorted(float(np.max(ln.get_xdata())) for ln in fig.axes[0].lines
                  if ln.get_marker() in ("None", None, "") and ln.get_linestyle() == "-")
    assert len(ends) == len(runs) and stops
    for stop in stops:
        assert any(e < stop for e in ends)
    assert all(e <= max(stops) for e in ends if e < max(r.t[-1] for r in runs.values()) + 1e-9)


# --------------------------------------------------------------------------- downloads
def test_an_interactive_run_writes_nothing_under_the_chapters_folder(reproduction, tmp_path):
    """Running a case chapter, as in Jupyter, leaves notebooks/ as it was; the bundle goes under the
    book's _build, and the page's link reaches it from the book's root."""
    import nbformat
    from nbclient import NotebookClient

    book = tmp_path / "book"
    (book / "notebooks").mkdir(parents=True)
    shutil.copy(ROOT / "_toc.yml", book / "_toc.yml")
    (book / "_build").mkdir()
    os.symlink(reproduction[0].resolve(), book / "_build" / "reproduction")  # reused, not rerun
    src = ROOT / "notebooks" / "11_case1.ipynb"
    shutil.copy(src, book / "notebooks" / src.name)
    before = sorted(p.name for p in (book / "notebooks").iterdir())
    nb = nbformat.read(book / "notebooks" / src.name, as_version=4)
    old = os.environ.get("MPLBACKEND")
    os.environ["MPLBACKEND"] = "Agg"
    try:
        NotebookClient(nb, timeout=600, resources={"metadata": {"path": str(book / "notebooks")}}).execute()
    finally:
        if old is None:
            os.environ.pop("MPLBACKEND")
        else:
            os.environ["MPLBACKEND"] = old
    assert sorted(p.name for p in (book / "notebooks").iterdir()) == before
    bundle = book / "_build" / "downloads" / "case1.zip"
    assert bundle.is_file()
    shown = "".join(o.get("data", {}).get("text/markdown", "") for c in nb.cells if c.cell_type == "code"
                    for o in c.get("outputs", []))
    target = re.search(r"\{download\}`case1\.zip <([^>]+)>`", shown).group(1)
    assert target.startswith("/") and (book / target.lstrip("/")).resolve() == bundle.resolve()


def test_a_legend_explains_what_its_table_shows_and_only_that():
    from flexexo.reproduction.tables import legend

    full = legend()
    for mark in ("✔ reproduced", "◐ partly", "? inconclusive", "✘ not reproduced",
                 "⊘ not testable", "↑ an abstract row", "k/n:", "† a verdict moved",
                 "a greyed column"):
        assert mark in full, mark
    some = legend("| claim | A |\n|---|---|\n| x | ✔ |\n| y | ✘ |")
    assert "✔ reproduced" in some and "✘ not reproduced" in some
    for mark in ("◐", "?", "⊘", "↑", "k/n", "†", "greyed"):
        assert mark not in some.split(". The rules")[0], mark
    assert "k/n" in legend("<td>✔&nbsp;<small>3/5</small></td>")
    assert "greyed" in legend('<th style="opacity:0.6">R2</th>')


def test_a_premise_that_fails_reads_as_a_sentence(reproduction):
    """The flat-top claim's premise fails on the base; its reason names the premise in
    brackets instead of running its clause into "does not hold"."""
    _, matrix, numbers = reproduction
    (row,) = [r for r in claim_rows(matrix, numbers, "4") if "flat top" in r.claim]
    assert row.why.startswith("its premise does not hold (the platform shows a flat top")
    assert not row.why.endswith("does not hold")


def test_a_stopped_run_says_so_in_its_own_column(reproduction):
    """How a run ended has its own column; a number column never holds "lost at …" (Case 2's
    diverged runs were once shown as "stable before the fault: diverged at t = 6.01 s")."""
    from flexexo.reproduction.case_page import case_page

    out = reproduction[0]
    for case in ("case1", "case2"):
        lines = case_page(case, out_dir=out).numbers_markdown().splitlines()
        head = [c.strip() for c in lines[0].strip("|").split("|")]
        assert head[:3] == ["scenario", "run", "ended"]
        for line in lines[2:]:
            cells = [c.strip() for c in line.strip("|").split("|")]
            assert cells[2] == "finished" or " at t = " in cells[2], line
            assert not any(" at t = " in c for c in cells[3:]), line
