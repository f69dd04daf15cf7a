"""The verdict matrix: every claim judged under every scenario.

:func:`judge_all` judges each claim of :data:`flexexo.reproduction.claims.CLAIMS`
once per scenario from the numbers of its seeds, giving the :class:`Matrix`:
one row per claim, one column per scenario, and for each claim the last rung
of the ladder up to which it holds. ``matrix.json`` (schema :data:`SCHEMA`) is
:meth:`Matrix.to_dict`; :func:`write_snapshot` keeps the verdicts alone for review.
"""
from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

from flexexo.reproduction.claims import CLAIMS, judge
from flexexo.reproduction.rules import VERDICTS, VERDICT_LABELS, Verdict
from flexexo.reproduction.numbers import SeedNumbers, json_safe
from flexexo.reproduction.plausibility import plausible
from flexexo.reproduction.scenarios import scenario

__all__ = ["SCHEMA", "Matrix", "md_cell", "judge_all", "write_snapshot"]

#: Version of the layout of ``matrix.json``; later columns (discretizations,
#: tuned gains, studies) add scenarios without changing it.
SCHEMA = "flexexo.verdict-matrix/1"

@dataclass
class Matrix:
    """Verdicts: one row per claim, one column per scenario.

    Attributes
    ----------
    scenarios : list of Scenario
    verdicts : dict
        ``verdicts[claim id][scenario key]`` is a :class:`flexexo.reproduction.rules.Verdict`.
    plausibility : dict
        ``{scenario key: {"plausible": bool, "fails": [str]}}`` from
        :func:`flexexo.reproduction.plausibility.plausible`; a column missing here counts as plausible.
    """

    scenarios: list
    verdicts: dict
    plausibility: dict = field(default_factory=dict)

    def is_plausible(self, key: str) -> bool:
        """Whether the column ``key`` passed every plausibility criterion.

        Parameters
        ----------
        key : str
            Scenario key.

        Returns
        -------
        bool
            An implausible column is shown greyed and never counts in the
            headline or in :meth:`holds_up_to`.
        """
        return bool(self.plausibility.get(key, {}).get("plausible", True))

    def plausible_rungs(self) -> list:
        """The ladder's rungs up to the first that fails plausibility (the rungs above it
        build on an implausible platform).

        Returns
        -------
        list of Scenario
        """
        out = []
        for s in self.scenarios:
            if s.kind == "rung":
                if not self.is_plausible(s.key):
                    break
                out.append(s)
        return out

    def holds_up_to(self, cid: str) -> tuple:
        """``(label, flag)``: the last rung r such that the claim holds on every rung up to r.

        ``label`` is "none" if it fails on the first rung. ``flag`` is true if
        the claim fails on some rung and holds again on a later one.

        Parameters
        ----------
        cid : str
            Id of a claim that is judged itself (not an abstract row, whose
            verdicts are ``"see row"``).

        Returns
        -------
        (str, bool)
            ``(label, flag)``; "holds" means "reproduced". Only the
            plausible rungs count (:meth:`plausible_rungs`).
        """
        rungs = self.plausible_rungs()
        held = [self.verdicts[cid][s.key].verdict == "reproduced" for s in rungs]
        last = "none"
        for s, h in zip(rungs, held):
            if not h:
                break
            last = s.label
        first_fail = held.index(False) if False in held else len(held)
        return last, any(held[first_fail:])

    def counts(self, key: str) -> dict:
        """Verdict counts of one column, abstract rows excluded.

        Parameters
        ----------
        key : str
            Scenario key (column).

        Returns
        -------
        dict
            ``{verdict: number of claims}`` for every verdict of
            :data:`flexexo.reproduction.rules.VERDICTS`, zeros included.
        """
        out = {v: 0 for v in VERDICTS}
        for c in CLAIMS:
            if c.rests_on is None:
                out[self.verdicts[c.id][key].verdict] += 1
        return out

    def to_dict(self) -> dict:
        """The matrix as JSON-ready data, the content of ``matrix.json``.

        Returns
        -------
        dict
            ``"schema"`` (:data:`SCHEMA`); ``"scenarios"``, one dict per
            column (``key``, ``label``, ``kind``, ``change``, ``reason``,
            ``base``, ``seeds``, ``plausible``, ``fails``); ``"rows"``, one per claim: the claim's
            fields, ``holds_up_to`` and ``holds_again_later`` (None and false
            for abstract rows) and its verdicts by scenario key, as dicts.
            Infinite numbers are ``"inf"``/``"-inf"``, NaN is None.
        """
        rows = []
        for c in CLAIMS:
            up_to, flag = self.holds_up_to(c.id) if c.rests_on is None else (None, False)
            rows.append({"claim": asdict(c), "holds_up_to": up_to, "holds_again_later": flag,
                         "verdicts": {k: asdict(v) for k, v in self.verdicts[c.id].items()}})
        return json_safe({"schema": SCHEMA,
                           "scenarios": [{"key": s.key, "label": s.label, "kind": s.kind,
                                          "change": s.change, "reason": s.reason, "base": s.base,
                                          "seeds": len(s.assumptions.seeds),
                                          "plausible": self.is_plausible(s.key),
                                          "fails": self.plausibility.get(s.key, {}).get("fails", [])}
                                         for s in self.scenarios],
                           "rows": rows})

    @classmethod
    def from_dict(cls, d: dict) -> "Matrix":
        """Rebuild a matrix from :meth:`to_dict`'s data.

        Parameters
        ----------
        d : dict
            As :meth:`to_dict` gives it (read from ``matrix.json``). The
            scenarios are looked up by key in
            :data:`flexexo.reproduction.scenarios.SCENARIOS`, not read from ``d``.

        Returns
        -------
        Matrix

        Raises
        ------
        ValueError
            If ``d["schema"]`` is not :data:`SCHEMA`, or a scenario key is
            unknown.
        """
        if d.get("schema") != SCHEMA:
            raise ValueError(f"matrix: expected schema {SCHEMA!r}, got {d.get('schema')!r}")
        scs = [scenario(s["key"]) for s in d["scenarios"]]
        verdicts = {row["claim"]["id"]: {k: Verdict(**v) for k, v in row["verdicts"].items()}
                    for row in d["rows"]}
        plaus = {s["key"]: {"plausible": s.get("plausible", True), "fails": s.get("fails", [])}
                 for s in d["scenarios"]}
        return cls(scs, verdicts, plaus)

    def verdict_table(self) -> dict:
        """``{claim id: {scenario key: verdict}}``, the part a snapshot keeps.

        Returns
        -------
        dict
            ``{claim id: {scenario key: verdict string}}``.
        """
        return {cid: {k: v.verdict for k, v in row.items()} for cid, row in self.verdicts.items()}

    def short_labels(self, kinds=("rung", "history")) -> dict:
        """Short headings for the columns of the given kinds, so that a matrix fits its page.

        Parameters
        ----------
        kinds : tuple of str
            Kinds of scenario (``Scenario.kind``) shown as columns.

        Returns
        -------
        dict
            ``{scenario key: heading}``, numbered in order within each kind: the ladder's
            rungs "R1", "R2", …, the readings "P1", …, the sensitivity columns "S1", …,
            the history "H1", ….
        """
        out, seen = {}, {}
        for s in self.scenarios:
            if s.kind in kinds:
                first = _KIND_LETTERS.get(s.kind, s.kind[:1].upper())
                seen[first] = seen.get(first, 0) + 1
                out[s.key] = f"{first}{seen[first]}"
        return out

    def column_key(self, kinds=("rung", "history")) -> str:
        """Markdown: what each short heading of :meth:`short_labels` stands for.

        Parameters
        ----------
        kinds : tuple of str

        Returns
        -------
        str
            One line: each heading in bold with its column's label, "⚠" after a column
            that fails the plausibility check, and what the marks mean.
        """
        short = self.short_labels(kinds)
        cols = [s for s in self.scenarios if s.kind in kinds]
        key = "; ".join(f"**{short[s.key]}** {md_cell(s.label)}" + ("" if self.is_plausible(s.key) else " ⚠")
                        for s in cols)
        return (f"Columns: {key}. *Up to*: the last rung of the ladder (R1 …, as in the ladder's "
                "table) up to which the claim is reproduced on every rung. ⚠ fails the plausibility "
                "check (greyed on the landing page, counted nowhere).")

    def to_markdown(self, kinds=("rung", "history"), links: bool = True, revised=(), short: bool = False) -> str:
        """The matrix as a Markdown table, for the columns of the given kinds.

        Parameters
        ----------
        kinds : tuple of str
            Kinds of scenario (``Scenario.kind``) to show as columns.
        links : bool
            Append to each claim a MyST ``{ref}`` link to the book's figure
            of its evidence (for the book; off for ``matrix.md``).
        revised : collection of (str, str)
            ``(claim id, scenario key)`` of the cells whose verdict was moved
            by a revision, or depends on a choice moved after verdicts were
            seen: marked "†".
        short : bool
            Short headings (:meth:`short_labels`, explained by :meth:`column_key`) and
            cells that show the verdict's symbol and the seeds that agree ("✔ 17/20"),
            so that every column fits a page; the full labels otherwise (``matrix.md``).

        Returns
        -------
        str
            One row per claim: its text, where the paper prints it, its
            verdict in each column, and the rung it holds up to.
        """
        cols = [s for s in self.scenarios if s.kind in kinds]
        names = self.short_labels(kinds) if short else {s.key: md_cell(s.label) for s in cols}
        label = lambda s: names[s.key] + ("" if self.is_plausible(s.key) else  # noqa: E731
                                          (" ⚠" if short else " ⚠ implausible"))
        # "up to" names a rung by the ladder's short heading, whichever columns are shown
        rungs = {s.label: h for s in self.scenarios for k, h in self.short_labels(("rung",)).items()
                 if s.key == k} if short else {}
        head = ("| claim | paper | " + " | ".join(label(s) for s in cols) +
                f" | {'up to' if short else 'holds up to'} |\n|---|---|" + "---|" * len(cols) + "---|\n")
        lines = []
        for c in CLAIMS:
            text = md_cell(c.text)
            if links and c.figure:
                text += f" ({{ref}}`evidence <{c.figure}>`)"
            if c.rests_on:
                up = "↑" if short else "see “" + md_cell(next(r.text for r in CLAIMS if r.id == c.rests_on)) + "”"
            else:
                up, flag = self.holds_up_to(c.id)
                up = md_cell(rungs.get(up, up)) + (" (reproduced again on a later rung)" if flag else "")
            revised = set(revised)
            cells = [_cell(v, short, (c.id, v.scenario) in revised)
                     for v in (self.verdicts[c.id][s.key] for s in cols)]
            lines.append(f"| {text} | {md_cell(c.where)} | " + " | ".join(cells) + f" | {up} |")
        return head + "\n".join(lines)


#: The letter of each kind of column's short heading (:meth:`Matrix.short_labels`).
_KIND_LETTERS = {"rung": "R", "reading": "P", "sensitivity": "S", "history": "H"}


def _cell(v, short: bool, revised: bool) -> str:
    """A verdict's cell: its label (its symbol if ``short``), the seeds that agree, "†"."""
    def shown(verdict):
        return VERDICT_LABELS[verdict].split(" ", 1)[0] if short else VERDICT_LABELS[verdict]
    if v.verdict == "see row":
        return f"↑ {shown(v.measured)}"
    seeds = ""
    if v.agree is not None and v.seeds > 1:
        # a short cell keeps its symbol and its count together (a no-break space)
        seeds = f"\u00a0{v.agree}/{v.seeds}" if short else f" ({v.agree} of {v.seeds} seeds)"
    return shown(v.verdict) + seeds + (" †" if revised else "")


def md_cell(text) -> str:
    """Text safe inside a Markdown table cell (absolute-value bars would split it).

    Parameters
    ----------
    text : object
        Converted with ``str``.

    Returns
    -------
    str
        With every ``"|"`` escaped as ``"\\|"`` and newlines replaced by spaces.
    """
    return str(text).replace("|", "\\|").replace("\n", " ")


def judge_all(scenarios, numbers: dict) -> Matrix:
    """Judge every claim under every scenario from ``numbers[key] = [numbers of each seed]``.

    Parameters
    ----------
    scenarios : sequence of Scenario
        The columns, in order.
    numbers : dict
        ``{scenario key: [numbers of each seed]}``, each a
        :class:`~flexexo.reproduction.numbers.SeedNumbers` or one seed as
        ``numbers.json`` holds it (:meth:`~flexexo.reproduction.numbers.SeedNumbers.to_json`);
        other keys (the schema version) are ignored.

    Returns
    -------
    Matrix
        Every claim judged with :func:`flexexo.reproduction.claims.judge`; abstract
        rows show ``"see row"`` with the verdict of the row they rest on
        as ``measured``.
    """
    numbers = {s.key: [_seed(n) for n in numbers[s.key]] for s in scenarios}
    verdicts = {c.id: {} for c in CLAIMS}
    for s in scenarios:
        for c in CLAIMS:
            verdicts[c.id][s.key] = judge(c, numbers[s.key], s.key)
        for c in CLAIMS:  # abstract rows show the verdict of the row they rest on
            if c.rests_on:
                base = verdicts[c.rests_on][s.key]
                verdicts[c.id][s.key] = type(base)(c.id, s.key, "see row", base.verdict,
                                                    f"rests on {c.rests_on}; not counted again",
                                                    seeds=base.seeds)
    plaus = {}
    for s in scenarios:
        if all(n.plausibility is not None for n in numbers[s.key]):
            ok, fails = plausible(numbers[s.key])
            plaus[s.key] = {"plausible": ok, "fails": fails}
    return Matrix(list(scenarios), verdicts, plaus)


def write_snapshot(matrix: Matrix, path) -> Path:
    """Write the verdicts alone (``{claim: {scenario: verdict}}``) for review.

    The committed snapshot, ``book/data/verdict_snapshot.json``, is compared
    with every fresh reproduction by the test suite, so a change of any
    verdict must come with a change of that file.

    Parameters
    ----------
    matrix : Matrix
        The verdicts to keep (:meth:`Matrix.verdict_table`).
    path : path-like
        The JSON file; written to a temporary file beside it first, then
        moved into place.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)
    data = {"schema": SCHEMA, "verdicts": matrix.verdict_table()}
    tmp = path.with_name(f".{path.name}.{os.getpid()}.part")
    tmp.write_text(json.dumps(data, indent=1, ensure_ascii=False, sort_keys=True) + "\n")
    tmp.replace(path)
    return path


def _seed(n) -> SeedNumbers:
    """One seed's numbers, typed: as given, or read from its JSON form."""
    return n if isinstance(n, SeedNumbers) else SeedNumbers.from_json(n)
