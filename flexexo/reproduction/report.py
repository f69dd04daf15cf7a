"""The reproduction summed up for the book: the headline, its deciders, the root causes.

The tables, figures and case chapters are in :mod:`~flexexo.reproduction.tables`,
:mod:`~flexexo.reproduction.figures` and :mod:`~flexexo.reproduction.case_page`. The
chapters call these functions on what
:func:`flexexo.reproduction.reproduce.load_or_run` returns, so the chapters hold no
result-handling code of their own and every number they show is computed.
Functions return Markdown strings (for ``IPython.display.Markdown``) or
matplotlib figures.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from flexexo.reproduction.claims import CLAIMS
from flexexo.reproduction.matrix import md_cell
from flexexo.reproduction.numbers import from_json
from flexexo.reproduction.rules import COMMON_RULES, RULES, VERDICT_LABELS, fmt
from flexexo.reproduction.cases import CASES
from flexexo.reproduction.scenarios import SCENARIOS, scenario

__all__ = ["headline", "deciders", "RootCause", "ROOT_CAUSES", "root_causes", "root_causes_table",
           "numbers_moved", "fmt"]


def deciders(matrix, cid: str, base: str = "designed") -> list:
    """The one-change columns from ``base`` under which a claim's verdict differs.

    Parameters
    ----------
    matrix : flexexo.reproduction.matrix.Matrix
    cid : str
        Id of a claim judged itself (not an abstract row).
    base : str
        Key of the base column.

    Returns
    -------
    list of (Scenario, str, bool)
        ``(column, its verdict, whether the column is plausible)`` for every
        column whose ``base`` is ``base`` and whose verdict differs from the
        base's, in the matrix's order.
    """
    here = matrix.verdicts[cid][base].verdict
    return [(s, matrix.verdicts[cid][s.key].verdict, matrix.is_plausible(s.key))
            for s in matrix.scenarios
            if s.base == base and matrix.verdicts[cid][s.key].verdict != here]


def headline(matrix, decides: bool = True) -> str:
    """The verdicts on the base rung, what fails plausibility, and what decides each claim.

    Parameters
    ----------
    matrix : flexexo.reproduction.matrix.Matrix
    decides : bool
        Add the list of what decides each claim (False: the counts alone, where
        :func:`root_causes_table` says it by cause).

    Returns
    -------
    str
        Markdown: the counts on the ladder's plausible rungs (columns that
        fail plausibility are named with what fails and never counted), how
        many claims hold up to the last plausible rung, and for each claim
        not reproduced on the base rung the one-change columns that change its
        verdict (:func:`flexexo.reproduction.report.deciders`; implausible ones marked), or that none does.
    """
    rungs = matrix.plausible_rungs()
    judged = [c for c in CLAIMS if c.rests_on is None]
    if not rungs:
        return "No rung of the ladder passes the plausibility check: no claim is judged."
    base = rungs[0]
    first = matrix.counts(base.key)
    counts = ", ".join(f"{first[v]} {v}" for v in ("reproduced", "partly", "inconclusive",
                                                     "not reproduced", "not testable") if first[v])
    parts = [f"{matrix.counts(s.key)['reproduced']} on “{s.label}”" for s in rungs]
    out = [f"Of the {len(judged)} claims judged (abstract rows rest on case rows), on the base "
           f"rung “{base.label}” (the paper's model as plant and controller model, on the first "
           f"reading of Table 1 that passes every plausibility check, with exact measurements): "
           f"{counts}."]
    if len(rungs) > 1:
        out.append("Reproduced on each plausible rung: " + "; ".join(parts) + ".")
    grey = [s for s in matrix.scenarios if not matrix.is_plausible(s.key)]
    if grey:
        out.append("Not counted, because they fail the plausibility check: " + "; ".join(
            f"“{s.label}” ({', '.join(matrix.plausibility[s.key]['fails'])})" for s in grey) + ".")
    top = rungs[-1]
    held = sum(matrix.holds_up_to(c.id)[0] == top.label for c in judged)
    claims = "claim holds" if held == 1 else "claims hold"
    out.append(f"{held} {claims} on every plausible rung up to “{top.label}”.")
    lines = []
    for c in judged:
        v = matrix.verdicts[c.id][base.key].verdict
        if v == "reproduced" or c.rule == "none":
            continue
        ch = deciders(matrix, c.id, base.key)
        if ch:
            what = "; ".join(f"{nv} under “{s.label}”" + ("" if ok else " (implausible)")
                             for s, nv, ok in ch)
        else:
            what = "no one-change column changes it"
        lines.append(f"- {c.text}: {v} here; {what}.")
    text = " ".join(out)
    if lines and decides:
        text += ("\n\nWhat decides each claim not reproduced on the base rung, read from the "
                 "one-change columns:\n\n" + "\n".join(lines))
    return text


@dataclass(frozen=True)
class RootCause:
    """A cause the book establishes, and how the claims it decides are read off the matrix.

    Attributes
    ----------
    cause : str
        What it is, in words (no number: the numbers are on the evidence page).
    kind : {"premise", "case", "column", "ladder"}
        ``"premise"``: the claims with the premise ``key`` that are not testable on the
        base; ``"case"``: the claims of case ``key`` not reproduced on the base, the PID's
        aside; ``"column"``: the claims whose verdict differs between the base and the
        one-change column ``key``; ``"ladder"``: the rungs above the base that fail the
        plausibility check, on which no claim is counted.
    key : str or None
    evidence : tuple of str
        The labels of the sections that show it (MyST ``{ref}`` targets).
    """

    cause: str
    kind: str
    key: str | None
    evidence: tuple


#: The causes the book establishes, in the order the landing page lists them.
ROOT_CAUSES = (
    RootCause("Table 2's PID destabilizes the arm under every reading of its gains scanned, so "
              "every claim about the PID is untestable", "premise", "pid_stable", ("pid-scan",)),
    RootCause("with the exact model and the reproduction's surface, both sliding-mode laws lose "
              "the arm after Case 1's step at Table 1's sample time; a shorter sample time, a "
              "smaller step or the faster surface keeps it, the implicit laws do not",
              "case", "1", ("case1-sampling",)),
    RootCause("Case 2's fault perturbs the sliding dynamics far beyond what Table 2's integral "
              "gain can absorb in the paper's recovery times", "case", "2", ("case2-section",)),
    RootCause("the tracking times are those of the sliding surface the reproduction had to choose "
              "(Table 2's is unstable as printed); a faster surface changes them",
              "column", "fast-surface", ("surface-section",)),
    RootCause("the chattering and sampling differences between the two laws come from sampling "
              "them by explicit Euler; an implicit discretization changes them",
              "column", "implicit", ("discretization-verdicts",)),
    RootCause("Table 1's spring read per radian gives other verdicts, but winds the springs up "
              "almost a full turn to hold the arm (implausible)", "column", "spring-radian",
              ("base-choice",)),
    RootCause("any model error leaves a residual in the sliding dynamics far above Table 2's "
              "integral gain, and with the platform's encoders the rate estimates diverge: the "
              "arm is lost on every rung above the base", "ladder", None,
              ("phi-section", "rate-estimator")),
)


def root_causes(matrix, base: str = "designed") -> list:
    """Each root cause with the claims it decides, read off the matrix.

    Parameters
    ----------
    matrix : flexexo.reproduction.matrix.Matrix
    base : str
        Key of the base column.

    Returns
    -------
    list of (RootCause, list of str)
        For each of :data:`ROOT_CAUSES`, what it decides as short phrases: a claim's
        text with its verdict's symbol on the base (``"… (✘)"``), and for a column cause
        the symbol under the column too (``"… (✘ → ✔)"``); for the ladder, the rungs not
        counted and what they fail.
    """
    judged = [c for c in CLAIMS if c.rests_on is None]
    sym = lambda v: VERDICT_LABELS[v].split(" ", 1)[0]  # noqa: E731 -- the verdict's symbol
    here = {c.id: matrix.verdicts[c.id][base].verdict for c in judged}
    out = []
    for rc in ROOT_CAUSES:
        if rc.kind == "premise":
            hits = [f"{c.text} ({sym(here[c.id])})" for c in judged
                    if c.premise == rc.key and here[c.id] == "not testable"]
        elif rc.kind == "case":
            hits = [f"{c.text} ({sym(here[c.id])})" for c in judged
                    if c.case == rc.key and c.premise != "pid_stable"
                    and here[c.id] in ("not reproduced", "not testable")]
        elif rc.kind == "column":
            hits = [f"{c.text} ({sym(here[c.id])} → {sym(matrix.verdicts[c.id][rc.key].verdict)})"
                    for c in judged if matrix.verdicts[c.id][rc.key].verdict != here[c.id]]
        elif rc.kind == "ladder":
            hits = [f"“{s.label}”: {', '.join(matrix.plausibility[s.key]['fails'])}"
                    for s in matrix.scenarios
                    if s.kind == "rung" and s.key != base and not matrix.is_plausible(s.key)]
        else:  # pragma: no cover - ROOT_CAUSES is fixed above
            raise ValueError(f"kind: expected premise, case, column or ladder, got {rc.kind!r}")
        out.append((rc, hits))
    return out


def root_causes_table(matrix, base: str = "designed") -> str:
    """Markdown: cause | what it decides | evidence, for every root cause (:func:`root_causes`).

    Parameters
    ----------
    matrix : flexexo.reproduction.matrix.Matrix
    base : str

    Returns
    -------
    str
    """
    rows = []
    for rc, hits in root_causes(matrix, base):
        decides = "; ".join(md_cell(h) for h in hits) if hits else "nothing on this base"
        refs = ", ".join(f"{{ref}}`{label}`" for label in rc.evidence)
        rows.append(f"| {md_cell(rc.cause[0].upper() + rc.cause[1:])} | {decides} | {refs} |")
    legend = ", ".join(VERDICT_LABELS[v] for v in VERDICT_LABELS if v != "see row")
    return ("| cause | the claims it decides (the verdict on the base rung → under the change) | "
            "evidence |\n|---|---|---|\n" + "\n".join(rows) + f"\n\nSymbols: {legend}.")



def _leaves(x, path=""):
    """``(path, value)`` of every number, flag and text in nested dicts and lists (numbers'
    dataclasses as ``numbers.json`` holds them, read back)."""
    if hasattr(x, "to_json"):
        x = from_json(x.to_json())
    if isinstance(x, dict):
        for k, val in x.items():
            yield from _leaves(val, f"{path}/{k}")
    elif isinstance(x, (list, tuple)):
        for i, val in enumerate(x):
            yield from _leaves(val, f"{path}[{i}]")
    else:
        yield path, x


def numbers_moved(before, after) -> dict:
    """How much two sets of numbers of :func:`flexexo.reproduction.reproduce.run_scenario` differ, entry by entry.

    Parameters
    ----------
    before, after : dict or list
        The same structure (for example ``numbers[key]``, one entry per
        seed), as ``numbers.json`` holds them or as
        :func:`~flexexo.reproduction.reproduce.load_or_run` returns them
        (:class:`~flexexo.reproduction.numbers.SeedNumbers`, compared in
        their file's form).

    Returns
    -------
    dict
        ``compared`` (entries present in both), ``moved`` (entries whose
        value differs; NaN, None and ``"nan"`` count as equal to each
        other), ``relative`` (the relative change ``|a − b| / max(|a|, |b|)``
        of each moved pair of finite numbers, by path), ``largest`` (the
        largest of them, 0 if none) and ``largest_at`` (its path,
        ``"[seed]/case/run/quantity"``), ``changed`` (paths of moved entries
        that are not both finite numbers: flags, texts, non-finite or
        missing values), ``flipped`` (the runs whose ``ok`` changed, that
        is, that finished in one and diverged in the other, as
        ``(path, before, after)``) and ``unmatched`` (paths in only one of
        the two).

    Examples
    --------
    >>> r = numbers_moved([{"case4": {"rmse": 2.0, "ok": True}}], [{"case4": {"rmse": 2.1, "ok": True}}])
    >>> r["compared"], r["moved"], round(r["largest"], 4), r["largest_at"]
    (2, 1, 0.0476, '[0]/case4/rmse')
    """
    a, b = dict(_leaves(before)), dict(_leaves(after))
    out = {"compared": 0, "moved": 0, "relative": {}, "largest": 0.0, "largest_at": None,
           "changed": [], "flipped": [], "unmatched": sorted(set(a) ^ set(b))}

    def undecided(x):
        return x is None or x == "nan" or (isinstance(x, float) and math.isnan(x))

    for path in sorted(set(a) & set(b)):
        x, y = a[path], b[path]
        out["compared"] += 1
        if x == y or (undecided(x) and undecided(y)):
            continue
        out["moved"] += 1
        numeric = all(isinstance(z, (int, float)) and not isinstance(z, bool) and math.isfinite(z)
                      for z in (x, y))
        if not numeric:
            out["changed"].append(path)
            if path.endswith("/ok"):
                out["flipped"].append((path[: -len("/ok")], x, y))
            continue
        rel = abs(x - y) / max(abs(x), abs(y))
        out["relative"][path] = rel
        if rel > out["largest"]:
            out["largest"], out["largest_at"] = rel, path
    return out
