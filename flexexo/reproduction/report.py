"""Render the reproduction for the book: case pages, the verdict matrix, the scenarios.

Every chapter of the book that shows results calls these functions on what
:func:`flexexo.reproduction.reproduce.load_or_run` returns, so the chapters hold no
result-handling code of their own and every number they show is computed.
Functions return Markdown strings (for ``IPython.display.Markdown``) or
matplotlib figures.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path


from flexexo.reproduction.claims import CLAIMS, COMMON_RULES, RULES, VERDICT_LABELS, fmt
from flexexo.reproduction.reproduce import CASES, md_cell
from flexexo.reproduction.scenarios import SCENARIOS, scenario

__all__ = ["claims_table", "numbers_table", "case_figure", "scenarios_table", "rules_table",
           "plausibility_table", "headline", "load_runs", "fmt", "matrix_html", "legend",
           "EVIDENCE_PAGES", "COLOURS", "download_bundle", "numbers_moved", "deciders",
           "candidates_table", "criteria_table", "revised_cells", "RootCause", "ROOT_CAUSES",
           "root_causes", "root_causes_table", "paper_vs_measured_figure", "paper_marks"]

#: The book page that shows each case's evidence (the claims' ``figure`` labels are on it).
EVIDENCE_PAGES = {"1": "notebooks/11_case1", "2": "notebooks/12_case2", "3": "notebooks/13_case3",
                  "4": "notebooks/14_case4", "sampling": "notebooks/20_scorecard"}
#: Background colour of each verdict in the HTML matrix.
COLOURS = {"reproduced": "#c8e6c9", "partly": "#fff3b0", "inconclusive": "#dde7f3",
           "not reproduced": "#f8c9c9", "not testable": "#e8e8e8", "see row": "#ffffff"}

_NICE = VERDICT_LABELS
#: Each claim's text by id: pages name claims by their text, never by id.
_TEXT = {c.id: c.text for c in CLAIMS}


def claims_table(matrix, case: str | None = None, keys=None) -> str:
    """Markdown: the claims of one case (or all), the paper's words, and each scenario's verdict.

    Parameters
    ----------
    matrix : flexexo.reproduction.reproduce.Matrix
    case : str, optional
        "1" … "4", "sampling" or "abstract"; all claims if None.
    keys : sequence of str, optional
        Scenario keys (columns); the ladder's rungs by default.

    Returns
    -------
    str
        One row per claim: its text, the paper's words and where they are
        printed, and in each column the verdict (bold) and what was
        measured; a column that fails the plausibility check is marked
        "⚠ implausible" in its heading.
    """
    keys = list(keys) if keys is not None else [s.key for s in matrix.scenarios if s.kind == "rung"]
    cols = [scenario(k) for k in keys]
    label = lambda s: md_cell(s.label) + ("" if matrix.is_plausible(s.key) else " ⚠ implausible")  # noqa: E731
    head = ("| claim | the paper | " + " | ".join(label(s) for s in cols) +
            " |\n|---|---|" + "---|" * len(cols) + "\n")
    rows = []
    for c in CLAIMS:
        if case is not None and c.case != case:
            continue
        cells = []
        for s in cols:
            v = matrix.verdicts[c.id][s.key]
            cells.append(f"**{_NICE[v.verdict]}**<br>{md_cell(v.measured)}")
        rows.append(f"| {md_cell(c.text)} | *“{md_cell(c.quote)}”* ({md_cell(c.where)}) | "
                    + " | ".join(cells) + " |")
    return head + "\n".join(rows)


def numbers_table(numbers: dict, case: str, keys, fields: dict) -> str:
    """Markdown: chosen numbers of one case, one row per (scenario, run), seed 0.

    Parameters
    ----------
    numbers : dict
        ``numbers[scenario key]`` is the list over seeds (from ``load_or_run``).
    case : str
        One of ``flexexo.reproduction.reproduce.CASES``.
    keys : sequence of str
        Scenario keys.
    fields : dict
        ``{column heading: (field, unit)}``; a list-valued field shows joint 1, joint 2.

    Returns
    -------
    str
        A run that was lost or diverged shows that and when instead of its
        numbers; entries of the case that are not runs (Case 3's lists) are
        skipped.

    Raises
    ------
    ValueError
        If ``case`` is not one of ``CASES``.
    """
    if case not in CASES:
        raise ValueError(f"case: expected one of {list(CASES)}, got {case!r}")
    head = "| scenario | run | " + " | ".join(fields) + " |\n|---|---|" + "---|" * len(fields) + "\n"
    rows = []
    for k in keys:
        for run, d in numbers[k][0][case].items():
            if not isinstance(d, dict):
                continue
            if not d.get("ok", True):
                cells = ([f"{d.get('status', 'diverged')} at t = {fmt(d['t_end'], 4)} s"]
                         + ["—"] * (len(fields) - 1))
            else:
                cells = []
                for field, unit in fields.values():
                    val = d.get(field)
                    cells.append(", ".join(fmt(x, 3, unit) for x in val) if isinstance(val, list)
                                 else fmt(val, 3, unit))
            rows.append(f"| {md_cell(scenario(k).label)} | {md_cell(run)} | " + " | ".join(cells) + " |")
    return head + "\n".join(rows)


def load_runs(out_dir, key: str, case: str) -> dict:
    """The saved runs (seed 0) of one case under one scenario: ``{run name: SimulationResult}``.

    The runs come in the order the case ran them (for Case 3, increasing λ).

    Parameters
    ----------
    out_dir : path-like
        Output folder of :func:`flexexo.reproduction.reproduce.run_all` (with its
        ``data/<scenario key>/`` folders).
    key : str
        Scenario key.
    case : {"case1", "case2", "case3", "case4"}
        The saved cases (the sampling sweep is not saved).

    Returns
    -------
    dict
        ``{run name: SimulationResult}``, read with
        :func:`flexexo.sim.results.load_result`.

    Raises
    ------
    ValueError
        If the scenario has no saved runs, or not of this case.
    """
    from flexexo.sim.results import load_result

    return {name: load_result(path) for name, path in _run_files(out_dir, key, case).items()}


def _run_files(out_dir, key: str, case: str) -> dict:
    """``{run name: NPZ path}`` of one saved case, from the index ``runs.json``."""
    import json

    folder = Path(out_dir) / "data" / key
    index = folder / "runs.json"
    if not index.exists():
        raise ValueError(f"out_dir: expected saved runs of scenario {key!r} in {folder}, found none")
    files = json.loads(index.read_text()).get(case)
    if not files:
        raise ValueError(f"case: expected one of the saved cases {sorted(json.loads(index.read_text()))}, "
                         f"got {case!r}")
    return {name: folder / f for name, f in files.items()}


def paper_marks(case: str, joint: int = 1, step_deg: float | None = None) -> list:
    """The paper's values a case figure marks, as :func:`flexexo.sim.plots.plot_runs` takes them.

    Parameters
    ----------
    case : {"case1", "case2", "case3", "case4"}
    joint : {0, 1}
    step_deg : float, optional
        Case 1's step [deg], for the PID's printed overshoot (joint 2 only).

    Returns
    -------
    list of (panel, axis, value, label)
        Case 1: the printed tracking times of the two sliding-mode laws and,
        with ``step_deg``, the PID's printed peak (angle panel); Case 2: the fault time
        and the printed recovery times after it; Case 4: the printed tracking time and the
        printed reversal times. The values are the claims' (:data:`flexexo.reproduction.claims.CLAIMS`),
        :data:`flexexo.reproduction.reproduce.FAULT_TIME` and :data:`flexexo.paper.CASE4_REVERSALS_PRINTED`.
    """
    from flexexo.paper import CASE4_REVERSALS_PRINTED
    from flexexo.reproduction.reproduce import FAULT_TIME

    paper = {c.id: c.paper for c in CLAIMS}
    if case == "case1":
        out = [("all", "t", paper["C1-ISTSMC-track"], f"paper: ISTSMC tracks ({paper['C1-ISTSMC-track']:g} s)"),
               ("all", "t", paper["C1-STSMC-track"], f"paper: STSMC tracks ({paper['C1-STSMC-track']:g} s)")]
        if step_deg is not None and joint == 1:
            peak = step_deg * (1 + paper["C1-PID-overshoot"] / 100)
            out.append((0, "y", peak, f"paper: PID peak (+{paper['C1-PID-overshoot']:g} %)"))
        return out
    if case == "case2":
        return [("all", "t", FAULT_TIME, f"fault ({FAULT_TIME:g} s)"),
                ("all", "t", FAULT_TIME + paper["C2-ISTSMC"], f"paper: ISTSMC recovered (+{paper['C2-ISTSMC']:g} s)"),
                ("all", "t", FAULT_TIME + paper["C2-STSMC"], f"paper: STSMC recovered (+{paper['C2-STSMC']:g} s)")]
    if case == "case4":
        return [("all", "t", paper["C4-ISTSMC-track"], f"paper: both track within {paper['C4-ISTSMC-track']:g} s"),
                *[("all", "t", t, "paper: reversals (" + ", ".join(f"{r:g} s" for r in CASE4_REVERSALS_PRINTED) + ")"
                   if k == 0 else None) for k, t in enumerate(CASE4_REVERSALS_PRINTED)]]
    return []


def case_figure(out_dir, case: str, keys, joint: int = 1, runs=None, marks=None):
    """Figure: joint angle, error and torque of one case under several scenarios (seed 0).

    One column of three panels per scenario, in the paper's layout.

    Parameters
    ----------
    out_dir : path-like
        Output folder of :func:`flexexo.reproduction.reproduce.run_all`, read with
        :func:`load_runs`.
    case : {"case1", "case2", "case3", "case4"}
    keys : sequence of str
        Scenario keys, one column each.
    joint : {0, 1}
        Joint index (0 for joint 1); joint 2 by default.
    runs : collection of str, optional
        Names of the runs to draw; all of the case's runs by default.
    marks : sequence, optional
        Reference lines (see :func:`flexexo.sim.plots.plot_runs`); by default the paper's
        values, :func:`paper_marks` (Case 1's step from the first column's scenario).

    Returns
    -------
    matplotlib.figure.Figure
        Panels of the angle [deg], the error [deg] and the torque [N·m]
        (see :func:`flexexo.sim.plots.plot_runs`), 4.2 in wide per scenario.
    """
    import matplotlib.pyplot as plt

    from flexexo.sim.plots import mark_handles, plot_runs

    keys = list(keys)
    if marks is None:
        marks = paper_marks(case, joint, scenario(keys[0]).assumptions.step_deg)
    fig, axes = plt.subplots(3, len(keys), figsize=(4.2 * len(keys), 6.5), sharex=True,
                             squeeze=False)
    for i, k in enumerate(keys):
        rs = load_runs(out_dir, k, case)
        if runs is not None:
            rs = {n: r for n, r in rs.items() if n in runs}
        plot_runs(list(rs.values()), list(rs), joint=joint,
                  ax=axes[:, i], title=scenario(k).label, marks=marks, marks_in_legend=False)
    handles, labels = mark_handles(marks)
    if handles:  # the paper's values, once for every column, below the panels
        fig.tight_layout(rect=(0, 0.06, 1, 1))
        fig.legend(handles, labels, loc="lower center", ncol=len(handles), fontsize=8,
                   frameon=False)
    else:
        fig.tight_layout()
    return fig


def scenarios_table(kinds=("rung", "reading", "sensitivity", "history")) -> str:
    """Markdown: every scenario, what it changes, from which column, and why.

    Parameters
    ----------
    kinds : tuple of str
        Kinds of scenario (``Scenario.kind``) to list.

    Returns
    -------
    str
        One row per scenario of :data:`flexexo.reproduction.scenarios.SCENARIOS` of
        those kinds, in order, with its number of seeds.
    """
    head = "| column | kind | builds on | change | reason | seeds |\n|---|---|---|---|---|---|\n"
    rows = [f"| {md_cell(s.label)} | {s.kind} | {md_cell(scenario(s.base).label) if s.base else '—'} | "
            f"{md_cell(s.change)} | {md_cell(s.reason)} | {len(s.assumptions.seeds)} |"
            for s in SCENARIOS if s.kind in kinds]
    return head + "\n".join(rows)


def rules_table() -> str:
    """Markdown: the verdict rules, as :data:`flexexo.reproduction.claims.RULES` states them.

    Returns
    -------
    str
        A table of the rules, followed by the numbered list of
        :data:`flexexo.reproduction.claims.COMMON_RULES`.
    """
    out = "| rule | verdict |\n|---|---|\n" + "\n".join(
        f"| {k} | {md_cell(v)} |" for k, v in RULES.items())
    out += "\n\nApplied first, in this order:\n\n" + "\n".join(f"1. {r}" for r in COMMON_RULES)
    return out


def plausibility_table(numbers: dict, keys) -> str:
    """Markdown: the plausibility check of each scenario, its measures (seed 0) and its result.

    Parameters
    ----------
    numbers : dict
        ``numbers[scenario key]`` is the list over seeds (from ``load_or_run``).
    keys : sequence of str
        Scenario keys, one row each.

    Returns
    -------
    str
        Per scenario, seed 0's largest spring wind-up [rad], commanded torque
        [N·m] and motor speed [rad/s], each with the run that reached it, and
        whether ISTSMC tracks Case 4 (see :func:`flexexo.reproduction.reproduce.plausibility`);
        then the result over every seed: "passes", or what fails
        (:func:`flexexo.reproduction.reproduce.plausible`).
    """
    from flexexo.reproduction.reproduce import SPEED_LIMIT, TRACKS_FRACTION, WINDUP_LIMIT, plausible
    from flexexo.reproduction.scenarios import TORQUE_LIMIT

    head = (f"| scenario | largest spring wind-up [rad] (≤ {WINDUP_LIMIT:.3g}) | "
            f"largest commanded torque [N·m] (≤ {TORQUE_LIMIT:g}) | largest motor speed [rad/s] "
            f"(≤ {SPEED_LIMIT:.3g}) | ISTSMC tracks Case 4 (RMS < {TRACKS_FRACTION:.0%} "
            "of amplitude) | over every seed |\n|---|---|---|---|---|---|\n")
    rows = []
    for k in keys:
        p = numbers[k][0]["plausibility"]
        cell = lambda val, run: "no run finished" if not run else f"{fmt(val)} ({md_cell(run)})"  # noqa: E731
        ok, fails = plausible(numbers[k])
        rows.append(f"| {md_cell(scenario(k).label)} | {cell(p['max_windup_rad'], p['windup_run'])} | "
                    f"{cell(p['max_torque_Nm'], p['torque_run'])} | "
                    f"{cell(p['max_motor_speed_rad_s'], p['speed_run'])} | {fmt(p['istsmc_tracks_case4'])} | "
                    f"{'passes' if ok else 'fails: ' + md_cell('; '.join(fails))} |")
    return head + "\n".join(rows)


def candidates_table() -> str:
    """Markdown: the candidates for the ladder's base, what each contradicts, and its springs.

    Returns
    -------
    str
        One row per entry of :data:`flexexo.reproduction.scenarios.BASE_CANDIDATES`, in
        order: the reading, what of the paper's text it contradicts, its
        spring rate [N·m/rad] and the wind-up that holds the arm horizontal
        at rest, ``K⁻¹G(0)`` [rad].
    """
    from flexexo.model.dynamics import gravity_vector
    from flexexo.reproduction.scenarios import BASE_CANDIDATES

    rows = []
    for name, a, contradicts in BASE_CANDIDATES:
        p = a.plant()
        w = gravity_vector([0.0, 0.0], p) / [p.K1, p.K2]
        rows.append(f"| {name} | {md_cell(contradicts)} | {fmt(p.K1, 4)} | {fmt(w[0])}, {fmt(w[1])} |")
    return ("| candidate | contradicts | spring rate [N·m/rad] | wind-up at rest, q = 0 [rad] |\n"
            "|---|---|---|---|\n" + "\n".join(rows))


def criteria_table() -> str:
    """Markdown: the plausibility criteria, with their limits and reasons.

    Returns
    -------
    str
        One row per entry of :data:`flexexo.reproduction.reproduce.PLAUSIBILITY_CRITERIA`.
    """
    from flexexo.reproduction import reproduce
    from flexexo.reproduction.scenarios import TORQUE_LIMIT

    limits = {"windup_ok": ("spring wind-up", f"|θ − q| ≤ {fmt(reproduce.WINDUP_LIMIT)} rad",
                            "half a turn of a torsion spring"),
              "torque_ok": ("commanded torque", f"|τ| ≤ {fmt(TORQUE_LIMIT)} N·m",
                            "the assumed drive's peak, about 2.4 G1(0)"),
              "speed_ok": ("motor speed", f"|θ̇| ≤ {fmt(reproduce.SPEED_LIMIT)} rad/s",
                           "8000 rpm no-load behind the assumed 30:1 reducer"),
              "istsmc_tracks_case4": ("ISTSMC tracks Case 4",
                                      f"RMS error over 2–20 s < {reproduce.TRACKS_FRACTION:.0%} of "
                                      "each amplitude", "the kind of result the paper reports at all")}
    rows = [f"| {limits[key][0]} | {md_cell(limits[key][1])} | {md_cell(limits[key][2])} |"
            for key, _ in reproduce.PLAUSIBILITY_CRITERIA]
    return ("| criterion | passes if, over the finished runs of Cases 1–4 | reason |\n|---|---|---|\n"
            + "\n".join(rows))


def deciders(matrix, cid: str, base: str = "designed") -> list:
    """The one-change columns from ``base`` under which a claim's verdict differs.

    Parameters
    ----------
    matrix : flexexo.reproduction.reproduce.Matrix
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
    matrix : flexexo.reproduction.reproduce.Matrix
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
    out.append(f"{held} claim(s) hold on every plausible rung up to “{top.label}”.")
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
    matrix : flexexo.reproduction.reproduce.Matrix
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
    matrix : flexexo.reproduction.reproduce.Matrix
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


def paper_vs_measured_figure(matrix, columns=("designed", "fast-surface")):
    """The paper's numbers beside the measured ones, for every claim that states a number.

    Parameters
    ----------
    matrix : flexexo.reproduction.reproduce.Matrix
    columns : sequence of str
        Scenario keys whose measured median and 5–95 % range of the seeds are drawn.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels, times [s] and percentages or ratios; per claim the paper's
        value (black diamond) and each column's median with its range, or, where the
        column gives no value, its verdict written at the right edge.
    """
    import matplotlib.pyplot as plt

    rows = [c for c in CLAIMS if c.rests_on is None and c.paper is not None
            and c.rule in ("number", "at_most")]
    panels = [("s", "time [s]"), (None, "percentage [%] or ratio")]
    fig, axes = plt.subplots(1, 2, figsize=(11, 0.55 * len(rows) + 1.6), sharey=True)
    nice = lambda v: VERDICT_LABELS[v].split(" ", 1)[1]  # noqa: E731
    labels = [c.text if len(c.text) <= 52 else c.text[:50] + "…" for c in rows]
    for ax, (unit, xlabel) in zip(axes, panels):
        mine = [i for i, c in enumerate(rows) if (c.unit == "s") == (unit == "s")]
        for i in mine:
            c = rows[i]
            ax.plot([c.paper], [i], "D", color="k", ms=6, zorder=3,
                    label="paper" if i == mine[0] else None)
            for j, key in enumerate(columns):
                v = matrix.verdicts[c.id][key]
                y = i + 0.18 * (j + 1)
                lab = scenario(key).label if i == mine[0] else None
                if v.value is None:
                    why = v.measured if v.measured and v.measured != "—" else nice(v.verdict)
                    ax.annotate(why, (0.99, y), xycoords=("axes fraction", "data"),
                                ha="right", va="center", fontsize=7, color=f"C{j}")
                    ax.plot([], [], "o", color=f"C{j}", label=lab)
                    continue
                ax.errorbar([v.value], [y], xerr=[[v.value - v.low], [v.high - v.value]],
                            fmt="o", color=f"C{j}", ms=4, capsize=2, label=lab)
        ax.set_xlim(left=0)
        ax.set_xlabel(xlabel)
        ax.grid(axis="x", alpha=0.3)
    axes[0].set_yticks(range(len(rows)), labels, fontsize=8)
    axes[0].invert_yaxis()
    axes[0].legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    return fig


def legend() -> str:
    """Markdown: what each symbol of the verdict tables means.

    Returns
    -------
    str
        One line, with MyST ``{ref}`` links to the labels ``revised-verdicts``
        and ``verdict-rules`` and ``{term}`` links to the glossary.
    """
    return ("Legend: " + "; ".join(f"{_NICE[v]}" for v in _NICE if v != "see row")
            + "; ↑ an abstract row, showing the verdict of the case row it rests on; "
              "k/n: the seeds that, judged alone, give the cell's verdict; † a verdict moved by "
              "a revision after results were seen, or that depends on a choice so moved "
              "({ref}`revised-verdicts`); a greyed column fails the plausibility check and is "
              "not counted. The rules are in {ref}`verdict-rules`; the words "
              "{term}`scenario`, {term}`rung`, {term}`reading`, {term}`lost`, {term}`plausible`, "
              "{term}`inconclusive` and {term}`not testable` are defined in the glossary.")


def _column_head(matrix, s, esc) -> str:
    """A column's heading; an implausible column is greyed and says what it fails."""
    if matrix.is_plausible(s.key):
        return f"<th>{esc(s.label)}</th>"
    fails = "; ".join(matrix.plausibility[s.key]["fails"])
    return (f'<th style="opacity:0.6" title="{esc("implausible: " + fails, quote=True)}">'
            f"{esc(s.label)}<br><small>implausible</small></th>")


def revised_cells(path) -> set:
    """The cells a revision moved, or that depend on a choice moved after verdicts were seen.

    Parameters
    ----------
    path : path-like
        ``book/data/verdict_revisions.json``.

    Returns
    -------
    set of (str, str)
        ``(claim id, scenario key)`` of every entry of its ``"revisions"``
        and ``"depends"``.
    """
    import json
    from pathlib import Path

    data = json.loads(Path(path).read_text())
    return {(r["claim"], r["scenario"]) for r in data["revisions"] + data.get("depends", [])}


def matrix_html(matrix, kinds=("rung", "history"), root: str = "..", revised=()) -> str:
    """The verdict matrix as a coloured HTML table (id ``verdict-matrix``).

    Parameters
    ----------
    matrix : flexexo.reproduction.reproduce.Matrix
    kinds : tuple of str
        Kinds of scenario to show as columns.
    root : str
        Relative path from the page that shows the table to the book's root;
        each cell links to the figure that shows its claim's evidence.
    revised : collection of (str, str)
        ``(claim id, scenario key)`` of cells to mark "†" (:func:`flexexo.reproduction.report.revised_cells`).

    Returns
    -------
    str
        HTML, for ``IPython.display.HTML``.
    """
    import html

    cols = [s for s in matrix.scenarios if s.kind in kinds]
    revised = set(revised)
    esc = html.escape
    out = ['<table id="verdict-matrix" class="verdict-matrix" '
           'style="border-collapse:collapse;font-size:0.85em">',
           "<thead><tr><th>claim</th>" + "".join(_column_head(matrix, s, esc) for s in cols)
           + "<th>holds up to</th></tr></thead><tbody>"]
    for c in CLAIMS:
        base = c if c.rests_on is None else next(x for x in CLAIMS if x.id == c.rests_on)
        page = EVIDENCE_PAGES.get(base.case)
        href = f"{root}/{page}.html#{base.figure}" if page and base.figure else None
        cells = []
        for s in cols:
            v = matrix.verdicts[c.id][s.key]
            shown = v.measured if v.verdict == "see row" else v.verdict
            text = _NICE[shown].split(" ")[0] if v.verdict != "see row" else "↑ " + _NICE[shown].split(" ")[0]
            if v.verdict != "see row" and v.agree is not None and v.seeds > 1:
                text += f" <small>{v.agree}/{v.seeds}</small>"  # seeds that agree, each judged alone
            if (c.id, s.key) in revised:
                text += "†"
            tip = esc(f"{s.label}: {shown}. {v.measured}. {v.reason}", quote=True)
            body = f'<a href="{href}" title="{tip}">{text}</a>' if href else f'<span title="{tip}">{text}</span>'
            grey = "" if matrix.is_plausible(s.key) else ";opacity:0.45;filter:grayscale(1)"
            cells.append(f'<td style="background:{COLOURS[shown]};text-align:center{grey}">{body}</td>')
        up = f"see “{_TEXT[c.rests_on]}”" if c.rests_on else matrix.holds_up_to(c.id)[0]
        out.append(f'<tr><td style="min-width:14em">{esc(c.text)} <small>({esc(c.where)})</small></td>'
                   + "".join(cells)
                   + f"<td>{esc(up)}</td></tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


def download_bundle(out_dir, case: str, keys, folder, figures=None) -> Path:
    """A zip of one case's saved runs (NPZ and CSV) and figures (PNG), for a page's download link.

    Parameters
    ----------
    out_dir : path-like
        The reproduction's folder (see :func:`flexexo.reproduction.reproduce.run_all`).
    case : str
        One of the saved cases, "case1" … "case4".
    keys : sequence of str
        Scenario keys whose runs (seed 0) go in the bundle.
    folder : path-like
        Where to write ``<case>.zip`` (created if missing).
    figures : dict, optional
        ``{file name: matplotlib Figure}`` to include as PNG.

    Returns
    -------
    pathlib.Path
        The zip file.
    """
    import io
    import secrets
    import tempfile
    import zipfile

    from flexexo.sim.results import load_result

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / f"{case}.zip"
    tmp = folder / f".{case}.zip.{secrets.token_hex(6)}.part"  # unique per writer
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf, tempfile.TemporaryDirectory() as work:
        for k in keys:
            for path in _run_files(out_dir, k, case).values():
                zf.write(path, f"{k}/{k}_{path.name}")  # the saved file itself
                csv = load_result(path).to_csv(Path(work) / f"{k}_{path.stem}.csv")
                zf.write(csv, f"{k}/{csv.name}")
        for fname, fig in (figures or {}).items():
            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=120)
            zf.writestr(fname, buf.getvalue())
    tmp.replace(target)
    return target


def _leaves(x, path=""):
    """``(path, value)`` of every number, flag and text in nested dicts and lists."""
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
        :func:`~flexexo.reproduction.reproduce.load_or_run` returns them.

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
