"""The reproduction's tables, as Markdown or HTML: claims, numbers, scenarios, rules, the matrix.

Every function returns a string for ``IPython.display.Markdown`` (or HTML for
:func:`matrix_html`), computed from what
:func:`flexexo.reproduction.reproduce.load_or_run` returns.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

from flexexo.reproduction.claims import CLAIMS
from flexexo.reproduction.matrix import md_cell
from flexexo.reproduction.rules import COMMON_RULES, RULES, VERDICT_LABELS, fmt
from flexexo.reproduction.cases import CASES
from flexexo.reproduction.scenarios import SCENARIOS, scenario

__all__ = ["EVIDENCE_PAGES", "COLOURS", "claims_table", "numbers_table", "scenarios_table",
           "rules_table", "plausibility_table", "candidates_table", "criteria_table", "legend",
           "revised_cells", "name_claims", "matrix_html", "verdicts_table", "joint_numbers_table"]

#: The book page that shows each case's evidence (the claims' ``figure`` labels are on it).
EVIDENCE_PAGES = {"1": "notebooks/11_case1", "2": "notebooks/12_case2", "3": "notebooks/13_case3",
                  "4": "notebooks/14_case4", "sampling": "notebooks/20_scorecard"}
#: Background colour of each verdict, in the HTML matrix and (``book/_ext/verdict_cells.py``)
#: in every verdict cell of the book: inconclusive blue and not testable grey, well apart.
COLOURS = {"reproduced": "#c8e6c9", "partly": "#fff3b0", "inconclusive": "#c9dcf6",
           "not reproduced": "#f8c9c9", "not testable": "#e2e2e2", "see row": "#ffffff"}

_NICE = VERDICT_LABELS
#: Each claim's text by id: pages name claims by their text, never by id.
_TEXT = {c.id: c.text for c in CLAIMS}
_IDS = re.compile(r"(?<![\w-])(" + "|".join(re.escape(c) for c in sorted(_TEXT, key=len, reverse=True))
                  + r")(?![\w-])")


def name_claims(text: str) -> str:
    """``text`` with every claim id in it replaced by the claim's text, quoted: pages name
    claims by their text.

    Parameters
    ----------
    text : str

    Returns
    -------
    str

    Examples
    --------
    >>> name_claims("as C1-faster states")
    'as “ISTSMC tracks the step 57 % faster than STSMC” states'
    """
    return _IDS.sub(lambda m: f"“{_TEXT[m.group(1)]}”", text)


def claims_table(matrix, case: str | None = None, keys=None) -> str:
    """Markdown: the claims of one case (or all), the paper's words, and each scenario's verdict.

    Parameters
    ----------
    matrix : flexexo.reproduction.matrix.Matrix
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
        ``numbers[scenario key]`` is the list over seeds of
        :class:`~flexexo.reproduction.numbers.SeedNumbers` (from ``load_or_run``).
    case : str
        One of ``flexexo.reproduction.cases.CASES``.
    keys : sequence of str
        Scenario keys.
    fields : dict
        ``{column heading: (attribute, unit)}``, each an attribute of the
        case's entry of a run (for Case 1, of
        :class:`~flexexo.reproduction.numbers.Case1Run`); a pair shows
        joint 1, joint 2.

    Returns
    -------
    str
        The column "ended" says whether each run finished, or was lost or diverged and
        when; a run that stopped shows "—" for its numbers (a yes/no field, such as being
        stable before Case 2's fault, still shows).

    Raises
    ------
    ValueError
        If ``case`` is not one of ``CASES``, or a field is not an attribute
        of the case's runs.
    """
    if case not in CASES:
        raise ValueError(f"case: expected one of {list(CASES)}, got {case!r}")
    head = ("| scenario | run | ended | " + " | ".join(fields) + " |\n|---|---|---|"
            + "---|" * len(fields) + "\n")
    rows = []
    for k in keys:
        for run, d in numbers[k][0].case(case).runs().items():
            bad = [f for f, _ in fields.values() if not hasattr(d, f)]
            if bad:
                raise ValueError(f"fields: expected attributes of {type(d).__name__}, got {bad}")
            cells = ["finished" if d.ok else f"{d.status} at t = {fmt(d.t_end, 4)} s"]
            for field, unit in fields.values():
                val = getattr(d, field)
                if not d.ok and not isinstance(val, bool):
                    cells.append("—")  # a number of a run that stopped measures nothing
                elif isinstance(val, (list, tuple)):
                    cells.append(", ".join(fmt(x, 3, unit) for x in val))
                else:
                    cells.append(fmt(val, 3, unit))
            rows.append(f"| {md_cell(scenario(k).label)} | {md_cell(run)} | " + " | ".join(cells) + " |")
    return head + "\n".join(rows)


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
            f"{md_cell(name_claims(s.change))} | {md_cell(name_claims(s.reason))} | {len(s.assumptions.seeds)} |"
            for s in SCENARIOS if s.kind in kinds]
    return head + "\n".join(rows)


def rules_table() -> str:
    """Markdown: the verdict rules, as :data:`flexexo.reproduction.rules.RULES` states them.

    Returns
    -------
    str
        A table of the rules, followed by the numbered list of
        :data:`flexexo.reproduction.rules.COMMON_RULES`.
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
        ``numbers[scenario key]`` is the list over seeds of
        :class:`~flexexo.reproduction.numbers.SeedNumbers` (from ``load_or_run``).
    keys : sequence of str
        Scenario keys, one row each.

    Returns
    -------
    str
        Per scenario, seed 0's largest spring wind-up [rad], commanded torque
        [N·m] and motor speed [rad/s], each with the run that reached it, and
        whether ISTSMC tracks Case 4 (see :func:`flexexo.reproduction.plausibility.plausibility`);
        then the result over every seed: "passes", or what fails
        (:func:`flexexo.reproduction.plausibility.plausible`).
    """
    from flexexo.reproduction.cases import TRACKS_FRACTION
    from flexexo.reproduction.plausibility import SPEED_LIMIT, WINDUP_LIMIT, plausible
    from flexexo.reproduction.assumptions import TORQUE_LIMIT

    head = (f"| scenario | largest spring wind-up [rad] (≤ {WINDUP_LIMIT:.3g}) | "
            f"largest commanded torque [N·m] (≤ {TORQUE_LIMIT:g}) | largest motor speed [rad/s] "
            f"(≤ {SPEED_LIMIT:.3g}) | ISTSMC tracks Case 4 (RMS < {TRACKS_FRACTION:.0%} "
            "of amplitude) | over every seed |\n|---|---|---|---|---|---|\n")
    rows = []
    for k in keys:
        p = numbers[k][0].plausibility
        cell = lambda val, run: "no run finished" if not run else f"{fmt(val)} ({md_cell(run)})"  # noqa: E731
        ok, fails = plausible(numbers[k])
        rows.append(f"| {md_cell(scenario(k).label)} | {cell(p.max_windup_rad, p.windup_run)} | "
                    f"{cell(p.max_torque_Nm, p.torque_run)} | "
                    f"{cell(p.max_motor_speed_rad_s, p.speed_run)} | {fmt(p.istsmc_tracks_case4)} | "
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
        One row per entry of :data:`flexexo.reproduction.plausibility.PLAUSIBILITY_CRITERIA`.
    """
    from flexexo.reproduction import cases, plausibility
    from flexexo.reproduction.assumptions import TORQUE_LIMIT

    limits = {"windup_ok": ("spring wind-up", f"|θ − q| ≤ {fmt(plausibility.WINDUP_LIMIT)} rad",
                            "half a turn of a torsion spring"),
              "torque_ok": ("commanded torque", f"|τ| ≤ {fmt(TORQUE_LIMIT)} N·m",
                            "the assumed drive's peak, about 2.4 G1(0)"),
              "speed_ok": ("motor speed", f"|θ̇| ≤ {fmt(plausibility.SPEED_LIMIT)} rad/s",
                           "8000 rpm no-load behind the assumed 30:1 reducer"),
              "istsmc_tracks_case4": ("ISTSMC tracks Case 4",
                                      f"RMS error over 2–20 s < {cases.TRACKS_FRACTION:.0%} of "
                                      "each amplitude", "the kind of result the paper reports at all")}
    rows = [f"| {limits[key][0]} | {md_cell(limits[key][1])} | {md_cell(limits[key][2])} |"
            for key, _ in plausibility.PLAUSIBILITY_CRITERIA]
    return ("| criterion | passes if, over the finished runs of Cases 1–4 | reason |\n|---|---|---|\n"
            + "\n".join(rows))



def legend(table: str | None = None) -> str:
    """Markdown: what each symbol of a verdict table means.

    Parameters
    ----------
    table : str, optional
        The table the legend stands under (its Markdown or HTML): the legend then explains
        only the symbols it shows (each verdict's, ↑, k/n, †, a greyed column). By default
        every symbol.

    Returns
    -------
    str
        One line, with MyST ``{ref}`` links to the labels ``revised-verdicts``
        and ``verdict-rules`` and ``{term}`` links to the glossary.
    """
    def shown(mark: str) -> bool:
        return table is None or mark in table

    verdicts = [v for v in _NICE if v != "see row" and shown(_NICE[v].split(" ", 1)[0])]
    parts = [f"{_NICE[v]}" for v in verdicts]
    if shown("↑"):
        parts.append("↑ an abstract row, showing the verdict of the case row it rests on")
    if table is None or "<small>" in table:
        parts.append("k/n: the seeds that, judged alone, give the cell's verdict")
    if shown("†"):
        parts.append("† a verdict moved by a revision after results were seen, or that "
                     "depends on a choice so moved ({ref}`revised-verdicts`)")
    if table is None or "opacity" in table:
        parts.append("a greyed column fails the plausibility check and is not counted")
    return ("Legend: " + "; ".join(parts) + ". The rules are in {ref}`verdict-rules`; the "
            "words {term}`scenario`, {term}`rung`, {term}`reading`, {term}`lost`, "
            "{term}`plausible`, {term}`inconclusive`, {term}`not testable`, {term}`holds up to` "
            "and {term}`first baseline (superseded)` are defined in the glossary.")


def _column_head(matrix, s, short, esc) -> str:
    """A column's short heading, its full label in the tooltip; an implausible column is
    greyed, marked ⚠, and its tooltip says what it fails."""
    if matrix.is_plausible(s.key):
        return f'<th title="{esc(s.label, quote=True)}">{esc(short)}</th>'
    fails = "; ".join(matrix.plausibility[s.key]["fails"])
    return (f'<th style="opacity:0.6" title="{esc(s.label + ": implausible: " + fails, quote=True)}">'
            f"{esc(short)}&nbsp;⚠</th>")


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
    matrix : flexexo.reproduction.matrix.Matrix
    kinds : tuple of str
        Kinds of scenario to show as columns.
    root : str
        Relative path from the page that shows the table to the book's root;
        each cell links to the figure that shows its claim's evidence.
    revised : collection of (str, str)
        ``(claim id, scenario key)`` of cells to mark "†" (:func:`revised_cells`).

    Returns
    -------
    str
        HTML, for ``IPython.display.HTML``: a line that names each column's short
        heading (:meth:`~flexexo.reproduction.matrix.Matrix.short_labels`), then the
        table, one row per claim; each heading's tooltip is the column's label, each
        cell's the verdict, what was measured and why.
    """
    import html

    cols = [s for s in matrix.scenarios if s.kind in kinds]
    short = matrix.short_labels(kinds)
    revised = set(revised)
    esc = html.escape
    up_to = {s.label: short[s.key] for s in cols}   # "holds up to" names a rung: its short heading
    key = "; ".join(f"<b>{esc(short[s.key])}</b> {esc(s.label)}"
                    + ("" if matrix.is_plausible(s.key) else " ⚠") for s in cols)
    out = [f'<p class="verdict-matrix-columns"><small>Columns: {key}; <b>up to</b>: the last rung '
           "up to which the claim is reproduced on every rung. ⚠ fails the plausibility check "
           "(greyed, not counted).</small></p>",
           '<table id="verdict-matrix" class="verdict-matrix" '
           'style="border-collapse:collapse;font-size:0.85em">',
           "<thead><tr><th>claim</th>" + "".join(_column_head(matrix, s, short[s.key], esc) for s in cols)
           + '<th title="holds up to">up to</th></tr></thead><tbody>']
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
                text += f"&nbsp;<small>{v.agree}/{v.seeds}</small>"  # seeds that agree, each judged alone
            if (c.id, s.key) in revised:
                text += "†"
            reason = "" if v.verdict == "see row" else f" {v.reason}"  # an abstract row's reason names its row's id
            tip = esc(f"{s.label}: {shown}. {v.measured}.{reason}", quote=True)
            body = f'<a href="{href}" title="{tip}">{text}</a>' if href else f'<span title="{tip}">{text}</span>'
            grey = "" if matrix.is_plausible(s.key) else ";opacity:0.45;filter:grayscale(1)"
            cells.append(f'<td style="background:{COLOURS[shown]};text-align:center{grey}">{body}</td>')
        if c.rests_on:
            up = f'<span title="{esc("see “" + _TEXT[c.rests_on] + "”", quote=True)}">↑</span>'
        else:
            label = matrix.holds_up_to(c.id)[0]
            up = f'<span title="{esc(label, quote=True)}">{esc(up_to.get(label, label))}</span>'
        out.append(f'<tr><td>{esc(c.text)} <small>({esc(c.where)})</small></td>'
                   + "".join(cells)
                   + f"<td>{up}</td></tr>")
    out.append("</tbody></table>")
    return "\n".join(out)




def verdicts_table(matrix, case: str, keys) -> str:
    """Markdown: the verdicts of one case's claims in a few columns, without the paper's words.

    Parameters
    ----------
    matrix : flexexo.reproduction.matrix.Matrix
    case : str
        "1" … "4".
    keys : sequence of str
        Scenario keys (columns); keep them few, so that the table fits a page's text column.

    Returns
    -------
    str
        One row per claim, by its text; each cell the verdict's label
        (:data:`flexexo.reproduction.rules.VERDICT_LABELS`) and what was measured; a
        column that fails the plausibility check has "⚠" in its heading.
    """
    cols = [scenario(k) for k in keys]
    head = ("| claim | " + " | ".join(md_cell(s.label) + ("" if matrix.is_plausible(s.key) else " ⚠")
                                     for s in cols) + " |\n|---|" + "---|" * len(cols) + "\n")
    rows = []
    for c in CLAIMS:
        if c.case != case:
            continue
        cells = [f"{_NICE[v.verdict]}<br>{md_cell(v.measured)}"
                 for v in (matrix.verdicts[c.id][s.key] for s in cols)]
        rows.append(f"| {md_cell(c.text)} | " + " | ".join(cells) + " |")
    return head + "\n".join(rows)


def joint_numbers_table(numbers: dict, case: str, keys, run_fields: dict, joint_fields: dict) -> str:
    """Markdown: one case's numbers in two narrow tables, seed 0: how each run ended, then the
    finished runs' numbers, one row per run and joint.

    Parameters
    ----------
    numbers : dict
        ``numbers[scenario key]`` is the list over seeds of
        :class:`~flexexo.reproduction.numbers.SeedNumbers`.
    case : str
        One of ``flexexo.reproduction.cases.CASES``.
    keys : sequence of str
        Scenario keys.
    run_fields : dict
        ``{heading: (attribute, unit)}`` of numbers of the run as a whole, shown in the
        first table beside "finished".
    joint_fields : dict
        ``{heading: (attribute, unit)}`` of (joint 1, joint 2) pairs, a joint a row in the
        second table; the unit goes to the heading.

    Returns
    -------
    str
        The first table has a row per scenario and a column per run ("lost at t = … s" for a
        run that stopped); the second only the runs that finished.

    Raises
    ------
    ValueError
        If ``case`` is not one of ``CASES``, or a field is not an attribute of its runs.
    """
    if case not in CASES:
        raise ValueError(f"case: expected one of {list(CASES)}, got {case!r}")
    names = list(numbers[keys[0]][0].case(case).runs())
    first = ["| scenario | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    head = ("| run | joint | " + " | ".join(f"{h} [{u}]" if u else h for h, (_, u) in joint_fields.items())
            + " |")
    second = [head, "|---|---|" + "---|" * len(joint_fields)]
    for k in keys:
        cells = []
        for run, d in numbers[k][0].case(case).runs().items():
            bad = [f for f, _ in (*run_fields.values(), *joint_fields.values()) if not hasattr(d, f)]
            if bad:
                raise ValueError(f"run_fields, joint_fields: expected attributes of {type(d).__name__}, "
                                 f"got {bad}")
            if not d.ok:
                cells.append(f"{d.status} at t = {fmt(d.t_end, 3)} s")
                continue
            cells.append("finished; " + "; ".join(f"{h} {fmt(getattr(d, f), 3, u)}"
                                                   for h, (f, u) in run_fields.items()))
            for j in (0, 1):
                who = f"{md_cell(run)} ({md_cell(scenario(k).label)})" if j == 0 else ""
                second.append(f"| {who} | {j + 1} | "
                              + " | ".join(fmt(getattr(d, f)[j], 3) for f, _ in joint_fields.values()) + " |")
        first.append(f"| {md_cell(scenario(k).label)} | " + " | ".join(cells) + " |")
    out = "\n".join(first)
    if len(second) > 2:
        out += "\n\nThe runs that finished, a joint a row:\n\n" + "\n".join(second)
    return out
