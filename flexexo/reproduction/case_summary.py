"""What a case's chapter says first: its claims on the base rung, why each verdict, a conclusion.

Everything is read from the reproduction's :class:`~flexexo.reproduction.matrix.Matrix` and
its numbers (``{scenario key: [SeedNumbers of each seed]}``), so that nothing a chapter says
about its verdicts or its runs can go stale: :func:`claim_rows` gives one
:class:`ClaimRow` per claim of a case (its text, the paper's value and where it is printed,
what was measured, the verdict and why), :func:`run_fates` how each run of a case ended over
a scenario's seeds, :func:`conclusion` the paragraph that sums them up, and :func:`legend`
the meaning of every symbol a chapter's tables use.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

from flexexo.reproduction.claims import CLAIMS, MEASURES
from flexexo.reproduction.matrix import md_cell
from flexexo.reproduction.rules import (FLOORS, MIN_EFFECT, NUMBER_BAND, PARTLY_BAND, VERDICT_LABELS,
                                        ZERO_PARTLY, ZERO_REPRODUCED, fmt, judge_order)
from flexexo.reproduction.scenarios import LADDER, scenario

__all__ = ["BASE", "ClaimRow", "RunFate", "run_fates", "decided_by", "claim_rows", "claim_table",
           "rung_losses", "conclusion", "legend", "SYMBOLS"]

#: The base rung's scenario key: the claims' table and the conclusion judge on it.
BASE = LADDER[0].key

#: The runs a premise is about, by the premise's key in
#: :data:`flexexo.reproduction.claims.MEASURES`: ``(case, run name)``, in the order the premise reads them.
_PREMISE_RUNS = {"pid_stable": (("case1", "PID"), ("case4", "PID"), ("case2", "PID")),
                 "c1_st_tracks": (("case1", "STSMC"),)}


@dataclass(frozen=True)
class RunFate:
    """How one run of a case ended over a scenario's seeds.

    Attributes
    ----------
    case : str
        ``"case1"`` … ``"case4"``.
    run : str
        The run's name (``"PID"``, ``"STSMC"``, ``"ISTSMC"``, or Case 3's ``"λ = -0.3"`` …).
    seeds : int
        Seeds of the scenario.
    stopped : int
        Seeds whose run was lost or diverged.
    status : str
        ``"ok"``, ``"lost"``, ``"diverged"``, or ``"lost or diverged"`` (over the seeds).
    first, last : float
        The earliest and latest stop of those that stopped [s]; NaN if none did.
    causes : tuple of str
        What stopped them, in words, each once (from the loss criterion's reason in each message).
    """

    case: str
    run: str
    seeds: int
    stopped: int
    status: str
    first: float
    last: float
    causes: tuple

    @property
    def ok(self) -> bool:
        """No seed's run stopped."""
        return self.stopped == 0

    def when(self) -> str:
        """When the runs stopped.

        Returns
        -------
        str
            ``"1.99 s"``, or the range over the seeds, ``"0.96–1.35 s"``.
        """
        a, b = fmt(self.first, 3), fmt(self.last, 3)
        return f"{a} s" if a == b else f"{a}–{b} s"

    def text(self, name: bool = True) -> str:
        """The fate in words, e.g. ``"STSMC lost the arm (q2 passed ±π at 1.99 s)"``.

        Parameters
        ----------
        name : bool
            Begin with the run's name.

        Returns
        -------
        str
        """
        who = f"{self.run} " if name else ""
        if self.ok:
            return f"{who}finished" + (f" in every seed" if self.seeds > 1 else "")
        verb = {"lost": "lost the arm", "diverged": "diverged"}.get(self.status, "lost the arm or diverged")
        seeds = f" in {self.stopped} of {self.seeds} seeds" if self.seeds > 1 else ""
        return f"{who}{verb}{seeds} ({'; '.join(self.causes)} at {self.when()})"


def _cause(message: str) -> str:
    """What stopped a run, from its message (:mod:`flexexo.sim.loss`'s reason), in a few words."""
    m = re.search(r"\|q(\d)\| > ([\d.]+) rad \(the joint's range\)", message)
    if m:
        span = "±π" if abs(float(m.group(2)) - math.pi) < 1e-3 else f"±{m.group(2)} rad"
        return f"q{m.group(1)} passed {span}"
    if message.startswith("diverged"):
        return "the state left the simulator's bounds"
    m = re.search(r"lost at t = [^:]*: (.*?)(?: \(since t = [^)]*\))?(?:; the result stops.*)?$", message)
    return m.group(1) if m else message


def run_fates(seeds: list, case: str) -> dict:
    """How each run of one case ended over a scenario's seeds.

    Parameters
    ----------
    seeds : list of SeedNumbers
        The scenario's numbers, one per seed, with their run records (``runs``).
    case : str
        ``"case1"`` … ``"case4"``.

    Returns
    -------
    dict
        ``{run name: RunFate}``, in the order the case ran them.

    Raises
    ------
    ValueError
        If the numbers hold no run records (made before they were kept).
    """
    if any(n.runs is None for n in seeds):
        raise ValueError("seeds: expected numbers with their run records (SeedNumbers.runs), got none")
    out = {}
    for name in seeds[0].runs[case]:
        recs = [n.runs[case][name] for n in seeds]
        bad = [r for r in recs if r["status"] != "ok"]
        kinds = sorted({r["status"] for r in bad})
        times = [float(r["t_end"]) for r in bad]
        out[name] = RunFate(case, name, len(recs), len(bad),
                            "ok" if not bad else (kinds[0] if len(kinds) == 1 else "lost or diverged"),
                            min(times) if times else math.nan, max(times) if times else math.nan,
                            tuple(dict.fromkeys(_cause(r["message"]) for r in bad)))
    return out


def _case_key(spec) -> str:
    return "case" + spec.case if spec.case.isdigit() else spec.case


def _fate_of(fates: dict, spec, name: str) -> RunFate:
    """The fate of the run ``name`` a claim is about; Case 3's ISTSMC is its three λ runs."""
    if name in fates:
        return fates[name]
    runs = list(fates.values())  # Case 3: every λ is ISTSMC
    bad = [f for f in runs if not f.ok]
    if not bad:
        return RunFate(runs[0].case, name, runs[0].seeds, 0, "ok", math.nan, math.nan, ())
    kinds = sorted({f.status for f in bad})
    return RunFate(runs[0].case, name, runs[0].seeds, max(f.stopped for f in bad),
                   kinds[0] if len(kinds) == 1 else "lost or diverged", min(f.first for f in bad),
                   max(f.last for f in bad), tuple(dict.fromkeys(c for f in bad for c in f.causes)))


def decided_by(spec, seeds: list) -> tuple:
    """Which rule decides a claim's verdict on a scenario, in the order
    :func:`flexexo.reproduction.claims.judge` applies them.

    Parameters
    ----------
    spec : ClaimSpec
    seeds : list of SeedNumbers

    Returns
    -------
    (str, object)
        ``("abstract", None)``, ``("none", None)``, ``("premise", [RunFate …])`` (the runs
        the failed premise is about), ``("comparator", RunFate)``, ``("subject", RunFate)``,
        ``("tracking", run name)``, ``("requires", None)`` or ``("rule", None)``: the claim's
        own rule judged the measured values. A common rule decides a verdict of its own
        (:data:`flexexo.reproduction.rules.COMMON_RULES`): not testable for a premise, a
        comparator or a Case 4 run that does not track, not reproduced for a subject or an
        unmet requirement.
    """
    if spec.rests_on is not None:
        return "abstract", None
    if spec.rule == "none" or spec.measure is None:
        return "none", None
    case = _case_key(spec)
    if spec.premise is not None and not all(bool(MEASURES[spec.premise](n)) for n in seeds):
        runs = []
        for c, name in _PREMISE_RUNS.get(spec.premise, ()):
            fate = _fate_of(run_fates(seeds, c), spec, name)
            if not fate.ok:
                runs.append(fate)
        return "premise", runs
    for role, names in (("comparator", spec.comparators), ("subject", spec.subjects)):
        for name in names:
            entries = [n.case(case).run(name) for n in seeds]
            if any(e is not None and not e.ok for e in entries):
                return role, _fate_of(run_fates(seeds, case), spec, name)
    if spec.tracking:
        for name in spec.subjects + spec.comparators:
            if any(not n.case(case).run(name).tracks for n in seeds):
                return "tracking", name
    if spec.requires is not None and not all(MEASURES[spec.requires](n) for n in seeds):
        return "requires", None
    return "rule", None


#: The verdict each common rule gives (:func:`decided_by`'s first item).
COMMON_VERDICT = {"premise": "not testable", "comparator": "not testable", "subject": "not reproduced",
                  "tracking": "not testable", "requires": "not reproduced", "none": "not testable"}


@dataclass(frozen=True)
class ClaimRow:
    """One claim of a case judged on one scenario, for the chapter's first table.

    Attributes
    ----------
    claim : str
        The claim, by its text.
    paper : str
        The paper's value (or, for a claim without one, its words) and where it is printed.
    measured : str
        What was measured, with the seeds' 5–95 % range where the column has several.
    verdict : str
        One of :data:`flexexo.reproduction.rules.VERDICTS`.
    why : str
        One short clause: the common rule that decided, or the claim's rule on the values.
    """

    claim: str
    paper: str
    measured: str
    verdict: str
    why: str


def _paper(spec) -> str:
    if spec.rule == "number":
        value = fmt(spec.paper, 3, spec.unit) if spec.unit else f"ratio {spec.paper:g}"
    elif spec.rule == "at_most":
        value = f"within {fmt(spec.paper, 3, spec.unit)}"
    elif spec.rule == "zero":
        value = "no overshoot"
    else:
        value = f"“{spec.quote}”"
    return f"{value} ({spec.where})"


def _order_why(spec, seeds, unit) -> str:
    """How each inequality of an ordering came out: held, reversed or within the noise."""
    import numpy as np

    pairs = [MEASURES[spec.measure](n) for n in seeds]
    floor = FLOORS[unit][0]
    names = _pair_names(spec, seeds)
    out = []
    for i, per_seed in enumerate(zip(*pairs)):
        kind = judge_order([[p] for p in per_seed], floor)
        a = np.array([p[0] for p in per_seed], float)
        b = np.array([p[1] for p in per_seed], float)
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
            text = "holds" if kind == "reproduced" else "a side never comes"
        else:
            med = float(np.median(b - a))
            size = MIN_EFFECT * 0.5 * (float(np.mean(np.abs(a))) + float(np.mean(np.abs(b))))
            diff = fmt(abs(med), 2, unit)
            if kind == "reproduced":
                text = f"holds by {diff}"
            elif kind == "not reproduced":
                text = f"reversed by {diff}"
            elif abs(med) <= floor and floor >= size:
                text = f"{diff} apart, below the floor of {fmt(floor, 2, unit)}"
            elif abs(med) <= size:
                text = f"{diff} apart, below {MIN_EFFECT:.0%} of the values"
            else:
                text = "the seeds disagree"
        out.append(f"{names[i]}: {text}" if i < len(names) else text)
    return "; ".join(out)


def _rule_why(spec, verdict) -> str:
    """The claim's own rule on the measured value, in one clause."""
    v = verdict
    if spec.rule == "number" and v.value is not None:
        ratio = v.value / spec.paper
        bands = {"reproduced": f"within a factor {NUMBER_BAND:g}",
                 "partly": f"within a factor {PARTLY_BAND:g}, not {NUMBER_BAND:g}",
                 "not reproduced": f"beyond a factor {PARTLY_BAND:g}",
                 "inconclusive": "the seeds straddle a band's edge"}
        return f"measured/paper = {fmt(ratio, 2)}: {bands[v.verdict]}"
    if spec.rule == "at_most" and v.value is not None:
        ratio = v.value / spec.paper
        bands = {"reproduced": f"at most {NUMBER_BAND:g}",
                 "partly": f"at most {PARTLY_BAND:g}, more than {NUMBER_BAND:g}",
                 "not reproduced": f"more than {PARTLY_BAND:g}",
                 "inconclusive": "the seeds straddle a band's edge"}
        return f"{fmt(ratio, 2)} times the paper's bound ({bands[v.verdict]})"
    if spec.rule == "zero" and v.value is not None:
        bands = {"reproduced": f"at most {ZERO_REPRODUCED:g} % of the step",
                 "partly": f"at most {ZERO_PARTLY:g} %, more than {ZERO_REPRODUCED:g} %",
                 "not reproduced": f"more than {ZERO_PARTLY:g} % of the step",
                 "inconclusive": "the seeds straddle a band's edge"}
        return f"overshoot {bands[v.verdict]}"
    if spec.rule == "event":
        return f"the event happened in {v.measured.removeprefix('the event in ')}"
    return v.reason


def _merged(fates) -> str:
    """Several fates of one run (a premise reads it in several cases) in one clause."""
    fates = list(fates)
    if len(fates) == 1:
        return fates[0].text()
    cases = _and(sorted(f.case.removeprefix("case") for f in fates))
    first = min(fates, key=lambda f: f.first)
    both = RunFate(first.case, first.run, first.seeds, max(f.stopped for f in fates),
                   first.status if len({f.status for f in fates}) == 1 else "lost or diverged",
                   min(f.first for f in fates), max(f.last for f in fates),
                   tuple(dict.fromkeys(c for f in fates for c in f.causes)))
    head, _, tail = both.text().partition(" (")
    return f"{head} in Cases {cases} ({tail}"


def _why(spec, verdict, seeds) -> tuple:
    """(measured, why) of one claim on one scenario."""
    rule, detail = decided_by(spec, seeds)
    if rule == "none":
        return "not measured", "the paper defines no measure, and its figures are not available"
    if rule == "premise":
        if not detail:
            return "not measured", f"its premise does not hold ({spec.premise_text})"
        return "not measured", _merged(detail) + ", so there is nothing to test"
    if rule == "subject":
        return f"{detail.run} {detail.status} at {detail.when()}", detail.text()
    if rule == "comparator":
        return (f"{detail.run} {detail.status} at {detail.when()}",
                f"{detail.text()}, so there is nothing to compare")
    if rule == "tracking":
        return f"{detail} does not track", (f"{detail} does not track the sines (RMS error of "
                                            "10 % of a joint's amplitude or more): nothing to compare")
    if rule == "requires":
        return "target never reached", spec.requires_text + ": not in every seed"
    if spec.rule == "order":
        return verdict.measured, _order_why(spec, seeds, spec.unit)
    if spec.measure in _EVENT_DETAIL and len(seeds) == 1:
        return verdict.measured, _EVENT_DETAIL[spec.measure](seeds[0])
    return verdict.measured, _rule_why(spec, verdict)


def _reversal_detail(n) -> str:
    from flexexo.reproduction.cases import REVERSAL_FROM

    r = n.case4.istsmc
    revs = ", ".join(fmt(t, 3) for t in r.reversal_times_s or ())
    return (f"ISTSMC's largest |e1| after {REVERSAL_FROM:g} s falls at {fmt(r.t_max_error_s, 3)} s; q_r1 reverses "
            f"at {revs} s")


#: A clause on what one seed showed, for the claims whose rule is an event.
_EVENT_DETAIL = {"c4_max_at_reversal": _reversal_detail}


def _pair_names(spec, seeds) -> list:
    """What each inequality of an ordering compares, in its order."""
    if spec.measure in ("c3_chatter", "c3_error"):
        lam = seeds[0].case3.lambdas
        return [f"λ = {lam[i]:g} against {lam[i + 1]:g}" for i in range(len(lam) - 1)]
    if spec.measure == "c4_smaller_error":
        return ["joint 1", "joint 2"]
    return []


def claim_rows(matrix, numbers: dict, case: str, key: str = BASE) -> tuple:
    """The claims of one case judged on one scenario, with what decided each verdict.

    Parameters
    ----------
    matrix : flexexo.reproduction.matrix.Matrix
    numbers : dict
        ``{scenario key: [SeedNumbers of each seed]}``.
    case : str
        The claims' case, ``"1"`` … ``"4"``.
    key : str
        Scenario key; the base rung by default.

    Returns
    -------
    tuple of ClaimRow
        In the order of :data:`flexexo.reproduction.claims.CLAIMS`; each verdict is the
        matrix's (``matrix.verdicts[claim id][key]``).
    """
    rows = []
    for spec in CLAIMS:
        if spec.case != case:
            continue
        v = matrix.verdicts[spec.id][key]
        measured, why = _why(spec, v, numbers[key])
        rows.append(ClaimRow(spec.text, _paper(spec), measured, v.verdict, why))
    return tuple(rows)


def claim_table(rows) -> str:
    """Markdown: the claim table of :func:`claim_rows`.

    Parameters
    ----------
    rows : sequence of ClaimRow

    Returns
    -------
    str
        Columns claim, paper, measured, verdict (its label,
        :data:`flexexo.reproduction.rules.VERDICT_LABELS`) and why.
    """
    head = "| claim | paper | measured | verdict | why |\n|---|---|---|---|---|\n"
    return head + "\n".join(f"| {md_cell(r.claim)} | {md_cell(r.paper)} | {md_cell(r.measured)} | "
                            f"{VERDICT_LABELS[r.verdict]} | {md_cell(r.why)} |" for r in rows)


def rung_losses(numbers: dict, case: str, keys=None) -> list:
    """On each rung, the runs of a case that were lost or diverged.

    Parameters
    ----------
    numbers : dict
        ``{scenario key: [SeedNumbers of each seed]}``.
    case : str
        ``"case1"`` … ``"case4"``.
    keys : sequence of str, optional
        Scenario keys; the ladder's rungs by default.

    Returns
    -------
    list of (str, dict)
        ``(scenario key, {run name: RunFate})`` of the runs that stopped in some seed,
        in order; a scenario where every run finished has an empty dict.
    """
    keys = [s.key for s in LADDER] if keys is None else list(keys)
    return [(k, {n: f for n, f in run_fates(numbers[k], case).items() if not f.ok}) for k in keys]


def _quoted(texts) -> str:
    return _and([f"“{t}”" for t in texts])


def _and(items) -> str:
    items = list(items)
    if len(items) <= 1:
        return "".join(items)
    return ", ".join(items[:-1]) + " and " + items[-1]


def _rung_text(fates: dict, stopped: dict) -> str:
    """What a rung's runs did, without times (rungs alike are merged on it)."""
    seeds = next(iter(fates.values())).seeds
    if not stopped:
        return "every run finished" + (" in every seed" if seeds > 1 else "")
    kinds = {f.status for f in stopped.values()}
    verb = {"lost": "lost the arm", "diverged": "diverged"}.get(kinds.pop() if len(kinds) == 1 else "",
                                                              "lost the arm or diverged")
    every = [n for n, f in stopped.items() if f.stopped == f.seeds]
    if len(stopped) == len(fates) and len(every) == len(fates):
        return f"every run {verb}" + (" in every seed" if seeds > 1 else "")
    parts = []
    if every:
        parts.append(f"{_and(every)} {verb}" + (" in every seed" if seeds > 1 else ""))
    parts += [f"{n} {verb} in {f.stopped} of {f.seeds} seeds" for n, f in stopped.items() if n not in every]
    rest = [n for n in fates if n not in stopped]
    if rest:
        parts.append(f"{_and(rest)} finished" + (" in every seed" if seeds > 1 else ""))
    return "; ".join(parts)


def _rung_sentence(numbers: dict, case: str, matrix) -> str:
    """Where the case's runs lose the arm, rung by rung, merging neighbouring rungs alike."""
    groups = []  # [text, [labels], [fates that stopped]]
    for i, (key, stopped) in enumerate(rung_losses(numbers, case)):
        fates = run_fates(numbers[key], case)
        if i == 0:  # the base rung: each run that stopped, with when and why
            if not stopped:
                groups.append(["every run finished", [f"*{scenario(key).label}*"], []])
                continue
            text = _and(f.text() for f in stopped.values())
            rest = [n for n in fates if n not in stopped]
            text = "; ".join(x for x in (text, f"{_and(rest)} finished" if rest else "") if x)
            if len(stopped) == len(fates):
                text = "every run stopped: " + text
            groups.append([text, [f"*{scenario(key).label}*"], []])
            continue
        text = _rung_text(fates, stopped)
        if len(groups) > 1 and groups[-1][0] == text:
            groups[-1][1].append(f"*{scenario(key).label}*")
            groups[-1][2] += list(stopped.values())
        else:
            groups.append([text, [f"*{scenario(key).label}*"], list(stopped.values())])
    parts = []
    for k, (text, labels, stopped) in enumerate(groups):
        when = ""
        if k and stopped:
            lo, hi = min(f.first for f in stopped), max(f.last for f in stopped)
            when = f" ({fmt(lo, 3)}–{fmt(hi, 3)} s)" if fmt(lo, 3) != fmt(hi, 3) else f" ({fmt(lo, 3)} s)"
        parts.append(f"on {_and(labels)}, {text}{when}")
    out = "Rung by rung: " + "; ".join(parts) + "."
    bad = [f"*{s.label}*" for s in LADDER if not matrix.is_plausible(s.key)]
    if bad:
        out += (f" {_and(bad)} {'fails' if len(bad) == 1 else 'fail'} the plausibility check "
                f"and {'counts' if len(bad) == 1 else 'count'} nowhere.")
    return out


def conclusion(matrix, numbers: dict, case: str) -> str:
    """One paragraph on a case, written from its verdicts and its runs: what reproduces,
    what fails and why, and on which rungs the runs lose the arm.

    Parameters
    ----------
    matrix : flexexo.reproduction.matrix.Matrix
    numbers : dict
        ``{scenario key: [SeedNumbers of each seed]}``.
    case : str
        The claims' case, ``"1"`` … ``"4"``.

    Returns
    -------
    str
        Markdown, one paragraph; it changes with any verdict of the case on the base
        rung (:func:`claim_rows`) and with any run's fate on a rung (:func:`rung_losses`).
    """
    rows = claim_rows(matrix, numbers, case)
    by = {v: [r for r in rows if r.verdict == v] for v in VERDICT_LABELS}
    n = len(rows)
    good = len(by["reproduced"])
    tally = ("none" if good == 0 else f"{good}") + f" of Case {case}'s {n} claims"
    out = [f"On the base rung, *{scenario(BASE).label}*, {tally} "
           f"{'is' if good <= 1 else 'are'} reproduced"
           + (f" and {len(by['partly'])} partly" if by["partly"] else "") + "."]
    for verdict, word in (("reproduced", "Reproduced"), ("partly", "Partly reproduced")):
        if by[verdict]:
            out.append(f"{word}: " + "; ".join(f"“{r.claim}” (measured {r.measured}, the paper "
                                               f"{r.paper.split(' (')[0]})" for r in by[verdict]) + ".")
    for verdict, word in (("not reproduced", "Not reproduced"), ("inconclusive", "Inconclusive"),
                          ("not testable", "Not testable")):
        if not by[verdict]:
            continue
        groups = {}
        for r in by[verdict]:
            groups.setdefault(r.why, []).append(r.claim)
        out.append(f"{word}: " + "; ".join(f"{_quoted(claims)} ({why})"
                                           for why, claims in groups.items()) + ".")
    out.append(_rung_sentence(numbers, "case" + case, matrix))
    return " ".join(out)


#: What each symbol of a chapter's tables means, beyond the verdicts' labels.
SYMBOLS = {"⚠": "a column that fails the plausibility check (shown for the record, counted nowhere)",
           "—": "no value: the run stopped before it could be measured, or nothing was measured"}


def legend(tables) -> str:
    """Markdown: the meaning of every symbol the given tables use.

    Parameters
    ----------
    tables : sequence of str
        The chapter's tables (Markdown).

    Returns
    -------
    str
        One line, "Symbols: …": each verdict label of
        :data:`flexexo.reproduction.rules.VERDICT_LABELS` whose symbol the tables use, and
        each entry of :data:`SYMBOLS` they use.
    """
    text = "\n".join(tables)
    items = []
    for v, label in VERDICT_LABELS.items():
        sym, word = label.split(" ", 1)
        if sym in text:
            items.append(f"{sym} {word}")
    items += [f"{sym} {meaning}" for sym, meaning in SYMBOLS.items() if sym in text]
    return "Symbols: " + "; ".join(items) + "."
