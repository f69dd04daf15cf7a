"""The paper's claims judged with tuned gains, by the scorecard's own rules.

:func:`judge_tuned` runs every case of the paper (:data:`flexexo.reproduction.cases.CASES`)
on a rung whose controllers carry the tuned gains
(``Assumptions.gains`` (:mod:`flexexo.reproduction.scenarios`)), reduces the runs to the case
numbers and judges every claim with :func:`flexexo.reproduction.matrix.judge_all`, the code
path of the verdict matrix (:func:`flexexo.reproduction.reproduce.run_scenario`, then
:func:`flexexo.reproduction.claims.judge`): nothing is re-implemented. The result is one
column, labelled "tuned", that the scorecard can show beside Table 2's; a tuning within the
platform's limits (a spec with ``torque_limit`` or ``limit_penalty``) gives its own column,
:data:`LIMITS_KEY`, judged on the plant it was tuned on (the drive's torque limit included):
:func:`judge_tuning` picks the key and the plant from the tuning's spec.

The rest of the module lays out a :class:`~flexexo.studies.tuning.run.Tuning` for its chapter:
the costs and gains as tables (:func:`costs_table`, :func:`gains_table`), the cost
histories (:func:`history_figure`), the claims side by side (:func:`verdict_table`) and a
summary written from the numbers (:func:`summary`).
"""
from __future__ import annotations

from dataclasses import dataclass

from flexexo.reproduction.claims import CLAIMS, claim
from flexexo.reproduction.matrix import judge_all
from flexexo.reproduction.reproduce import run_scenario
from flexexo.reproduction.rules import VERDICT_LABELS
from flexexo.reproduction.plausibility import SPEED_LIMIT, WINDUP_LIMIT
from flexexo.reproduction.scenarios import Scenario, scenario
from flexexo.reproduction.assumptions import TORQUE_LIMIT
from flexexo.studies.tuning.space import AT_BOUND, COST_CAP, LOST_BASE, SPACES

__all__ = ["COMPARATIVE", "TUNED_KEY", "LIMITS_KEY", "TunedColumn", "tuned_scenario",
           "judge_tuned", "column_key", "judge_tuning", "procedures_table", "outcomes_table",
           "compare_tunings", "spaces_table", "costs_table", "gains_table", "verdict_table", "history_figure",
           "summary", "as_markdown"]

#: The paper's comparative claims: those that compare their subjects with another
#: controller (a :class:`~flexexo.reproduction.claims.ClaimSpec` with comparators; the
#: abstract's rows rest on them and are not counted again).
COMPARATIVE = tuple(c.id for c in CLAIMS if c.comparators and c.rests_on is None)
#: The key (and column) of the tuned scenario.
TUNED_KEY = "tuned"
#: The key (and column) of the scenario tuned within the platform's limits.
LIMITS_KEY = "tuned-limits"
_NAMES = {"pid": "PID", "stsmc": "STSMC", "istsmc": "ISTSMC"}
_CASE_NAMES = {"case1": "Case 1", "case2": "Case 2", "case3": "Case 3", "case4": "Case 4",
               "sampling": "the sampling sweep"}


@dataclass(frozen=True)
class TunedColumn:
    """The claims judged on a rung with tuned gains: one column of the scorecard.

    Attributes
    ----------
    scenario : Scenario
        The rung with the gains (:func:`tuned_scenario`), key :data:`TUNED_KEY`.
    verdicts : dict
        ``{claim id: Verdict}`` for every claim of
        :data:`~flexexo.reproduction.claims.CLAIMS`, as the verdict matrix holds them.
    numbers : list of SeedNumbers
        The case numbers of each seed of the rung.
    plausibility : dict
        ``{"plausible": bool, "fails": [str]}`` of the column.
    """

    scenario: Scenario
    verdicts: dict
    numbers: list
    plausibility: dict


def tuned_scenario(gains: tuple, rung: str = "designed", *, torque_limit: float | None = None,
                   key: str = TUNED_KEY) -> Scenario:
    """The rung ``rung`` with its controllers carrying ``gains``.

    Parameters
    ----------
    gains : tuple of (controller, setting, value)
        As ``Assumptions.gains`` (:mod:`flexexo.reproduction.scenarios`) takes them
        (:meth:`flexexo.studies.tuning.run.Tuning.gains`).
    rung : str
        Key of the scenario the gains were tuned on.
    torque_limit : float, optional
        The drive's torque limit [N·m] the gains were tuned under (``tau_max`` of the
        column's plant); None keeps the rung's.
    key : str
        The column's key: :data:`TUNED_KEY`, or :data:`LIMITS_KEY` for gains tuned within
        the platform's limits.

    Returns
    -------
    Scenario
        Key ``key``, kind ``"tuned"``, based on ``rung``.
    """
    base = scenario(rung)
    tuned = sorted({c for c, _, _ in gains})
    a = base.assumptions.replace(gains=tuple(gains))
    who = ', '.join(_NAMES[c] for c in tuned) or 'no controller'
    if torque_limit is None:
        return Scenario(key, f"{base.label}, tuned gains", "tuned", a,
                        f"the gains of {who} replaced by those one tuning procedure found",
                        "every controller tuned by the same optimizer, budget and cost on the "
                        "same cases (flexexo.studies.tuning)", rung)
    return Scenario(key, f"{base.label}, {torque_limit:g} N·m drive, tuned within its limits",
                    "tuned", a.replace(tau_max=float(torque_limit)),
                    f"the drive's torque limited to {torque_limit:g} N·m, and the gains of "
                    f"{who} replaced by those one tuning procedure found within the platform's "
                    f"limits", "every controller tuned by the same optimizer, budget and cost on "
                    "the same cases, on the plant with the drive's limit, runs beyond the "
                    "plausibility check's limits costed above every run within them "
                    "(flexexo.studies.tuning)", rung)


def judge_tuned(gains: tuple, rung: str = "designed", *, torque_limit: float | None = None,
                key: str = TUNED_KEY) -> TunedColumn:
    """Every claim judged with the tuned gains, by the verdict matrix's own code.

    Parameters
    ----------
    gains : tuple of (controller, setting, value)
        The tuned gains; an empty tuple gives Table 2's, and so the rung's own column
        (with ``torque_limit``, the rung's with that limit).
    rung : str
        Key of the scenario the gains were tuned on.
    torque_limit : float, optional
        The drive's torque limit [N·m] they were tuned under; None keeps the rung's.
    key : str
        The column's key (:func:`tuned_scenario`).

    Returns
    -------
    TunedColumn
        Each seed of the rung run by :func:`~flexexo.reproduction.reproduce.run_scenario`
        and every claim judged by :func:`~flexexo.reproduction.matrix.judge_all`.
    """
    sc = tuned_scenario(gains, rung, torque_limit=torque_limit, key=key)
    numbers = [run_scenario(sc, seed) for seed in sc.assumptions.seeds]
    m = judge_all([sc], {sc.key: numbers})
    return TunedColumn(sc, {c.id: m.verdicts[c.id][sc.key] for c in CLAIMS}, numbers,
                       m.plausibility.get(sc.key, {"plausible": True, "fails": []}))


def column_key(spec) -> str:
    """The column key of a tuning's gains: :data:`LIMITS_KEY` within the limits, else
    :data:`TUNED_KEY`.

    Parameters
    ----------
    spec : TuningSpec

    Returns
    -------
    str
    """
    return LIMITS_KEY if (spec.torque_limit is not None or spec.limit_penalty) else TUNED_KEY


def judge_tuning(tuning, table2: bool = False) -> TunedColumn:
    """Every claim judged with a tuning's best gains, on the plant it tuned them on.

    Parameters
    ----------
    tuning : Tuning
        As :func:`flexexo.studies.tuning.run.load_tuning` reads it.
    table2 : bool
        Judge Table 2's gains on that plant instead (the like-for-like baseline of a
        tuning under a torque limit the rung lacks).

    Returns
    -------
    TunedColumn
        :func:`judge_tuned` on the spec's rung and torque limit, keyed by
        :func:`column_key`.
    """
    spec = tuning.spec
    return judge_tuned(() if table2 else tuning.gains(), spec.rung,
                       torque_limit=spec.torque_limit, key=column_key(spec))


def procedures_table(columns: dict, claims=COMPARATIVE):
    """The claims' verdicts under several columns, one column each, without the measures.

    Parameters
    ----------
    columns : dict
        ``{heading: {claim id: Verdict}}``, in the order to show them (a
        :class:`TunedColumn`'s ``verdicts``, or a column of the verdict matrix).
    claims : sequence of str
        Claim ids; the comparative claims by default.

    Returns
    -------
    pandas.DataFrame
        Indexed by the claim's text; one column of verdict labels per heading.
    """
    import pandas as pd

    texts = {c.id: c.text for c in CLAIMS}
    rows = [{"claim": texts[cid], **{h: VERDICT_LABELS[col[cid].verdict]
                                     for h, col in columns.items()}} for cid in claims]
    return pd.DataFrame(rows).set_index("claim")


def spaces_table(tuning):
    """The search space of each controller, as the tuning ran it: ranges and reasons.

    Parameters
    ----------
    tuning : Tuning

    Returns
    -------
    pandas.DataFrame
        One row per (controller, gain): ``unit``, ``low``, ``high``, ``scale``,
        ``Table 2`` and ``reason``.
    """
    import pandas as pd

    rows = [{"controller": _NAMES[c], "gain": g["name"], "unit": g["unit"], "low": g["low"],
             "high": g["high"], "scale": g["scale"], "Table 2": g["table2"],
             "reason": g["reason"]}
            for c in tuning.record["spec"]["tuning"]["controllers"]
            for g in tuning.record["spaces"][c]]
    return pd.DataFrame(rows).set_index(["controller", "gain"])


def as_markdown(df, digits: int = 4) -> str:
    """A table as Markdown, numbers to ``digits`` significant digits.

    Parameters
    ----------
    df : pandas.DataFrame
        Its index (one level or several) becomes the first columns.
    digits : int
        Significant digits of floats.

    Returns
    -------
    str
        A Markdown table, every cell escaped with
        :func:`flexexo.reproduction.matrix.md_cell`.
    """
    from flexexo.reproduction.matrix import md_cell

    flat = df.reset_index()
    cell = lambda v: (f"{v:.{digits}g}" if isinstance(v, float) else  # noqa: E731
                      "yes" if v is True else "" if v is False else md_cell(v))
    head = "| " + " | ".join(md_cell(c) for c in flat.columns) + " |"
    rule = "|" + "---|" * len(flat.columns)
    body = ["| " + " | ".join(cell(v) for v in row) + " |" for row in flat.itertuples(index=False)]
    return "\n".join([head, rule, *body])


def costs_table(tuning):
    """Each controller's cost: Table 2's gains, each seed's best and the best of all.

    Parameters
    ----------
    tuning : Tuning

    Returns
    -------
    pandas.DataFrame
        One row per controller: ``Table 2``, ``seed <s>`` for each seed, ``tuned`` (the
        lowest), ``evaluations`` (per seed), in the cost's units.
    """
    import pandas as pd

    rec = tuning.record
    rows = []
    for c in rec["spec"]["tuning"]["controllers"]:
        row = {"controller": _NAMES[c], "Table 2": rec["table2_cost"][c]}
        for r in rec["runs"]:
            if r["controller"] == c:
                row[f"seed {r['seed']}"] = r["best_cost"]
        row["tuned"] = rec["best"][c]["cost"]
        row["evaluations"] = rec["budget"]["evaluations_per_seed"]
        rows.append(row)
    return pd.DataFrame(rows).set_index("controller")


def gains_table(tuning):
    """Each gain: its range, Table 2's value, the tuned value and whether it sits at a bound.

    Parameters
    ----------
    tuning : Tuning

    Returns
    -------
    pandas.DataFrame
        One row per (controller, gain): ``unit``, ``low``, ``high``, ``scale``,
        ``Table 2``, ``tuned`` (the best seed's), ``position`` (0 at ``low``, 1 at
        ``high``, on the gain's scale), ``at bound`` (``"low"``, ``"high"`` or ``""``),
        and the best of each seed (``seed <s>``).
    """
    import pandas as pd

    from flexexo.studies.tuning.space import Gain

    rec = tuning.record
    rows = []
    for c in rec["spec"]["tuning"]["controllers"]:
        best = rec["best"][c]
        for g in (Gain(**d) for d in rec["spaces"][c]):
            row = {"controller": _NAMES[c], "gain": g.name, "unit": g.unit, "low": g.low,
                   "high": g.high, "scale": g.scale, "Table 2": g.table2,
                   "tuned": best["gains"][g.name],
                   "position": g.position(best["gains"][g.name]),
                   "at bound": best["at_bound"][g.name] or ""}
            for r in rec["runs"]:
                if r["controller"] == c:
                    row[f"seed {r['seed']}"] = r["best"][g.name]
            rows.append(row)
    return pd.DataFrame(rows).set_index(["controller", "gain"])


def verdict_table(table2: dict, tuned: TunedColumn, claims=COMPARATIVE,
                  names=("Table 2", "tuned")):
    """The claims' verdicts with Table 2's gains and with tuned gains, side by side.

    Parameters
    ----------
    table2 : dict
        ``{claim id: Verdict}`` of the rung with Table 2's gains (its column of the verdict
        matrix).
    tuned : TunedColumn
        :func:`judge_tuned` of the tuned gains.
    claims : sequence of str
        Claim ids; the comparative claims by default.
    names : (str, str)
        The two columns' headings (the measures' are ``measured (<name>)``).

    Returns
    -------
    pandas.DataFrame
        One row per claim: ``claim`` (its text), ``where``, the verdict and what was measured
        under ``names[0]`` (by default ``Table 2``) and under ``names[1]`` (``tuned``), and
        ``moved`` (whether the verdict differs).
    """
    import pandas as pd

    texts = {c.id: c for c in CLAIMS}
    rows = []
    for cid in claims:
        a, b = table2[cid], tuned.verdicts[cid]
        first, second = names
        rows.append({"id": cid, "claim": texts[cid].text, "where": texts[cid].where,
                     first: VERDICT_LABELS[a.verdict], f"measured ({first})": a.measured,
                     second: VERDICT_LABELS[b.verdict], f"measured ({second})": b.measured,
                     "moved": a.verdict != b.verdict})
    return pd.DataFrame(rows).set_index("id")


def history_figure(tuning):
    """The best cost against the evaluations, per seed, one panel per controller.

    Parameters
    ----------
    tuning : Tuning

    Returns
    -------
    matplotlib.figure.Figure
        Log-scaled cost; the dashed line is Table 2's gains' cost, the dotted one the
        cap above which a run was lost (or, within the platform's limits, beyond them).
    """
    import matplotlib.pyplot as plt

    from flexexo.studies.tuning.space import COST_CAP

    rec, h = tuning.record, tuning.history
    names = rec["spec"]["tuning"]["controllers"]
    fig, axes = plt.subplots(1, len(names), figsize=(4.0 * len(names), 3.4), sharey=True,
                             squeeze=False)
    for ax, c in zip(axes[0], names):
        mine = h[h["controller"] == c]
        for k, (seed, part) in enumerate(mine.groupby("seed")):
            ax.semilogy(part["evaluation"], part["best"], color=f"C{k}", label=f"seed {seed}")
        ax.axhline(rec["table2_cost"][c], color="k", ls="--", lw=1, label="Table 2's gains")
        ax.axhline(COST_CAP, color="0.5", ls=":", lw=1,
                   label="beyond the limits or lost above" if "limits" in rec["cost"]
                   else "lost above")
        ax.set(title=_NAMES[c], xlabel="evaluations")
    axes[0][0].set_ylabel("best cost so far")
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    return fig


def _fmt(x: float) -> str:
    return f"{x:.3g}"


def summary(tuning, table2: dict, tuned: TunedColumn) -> str:
    """What the tuning found, in sentences written from its numbers (Markdown).

    Parameters
    ----------
    tuning : Tuning
    table2 : dict
        ``{claim id: Verdict}`` of the rung with Table 2's gains.
    tuned : TunedColumn
        :func:`judge_tuned` of the tuned gains.

    Returns
    -------
    str
        The tuned λ and whether it lies at a bound, whether tuned ISTSMC beats tuned
        STSMC, which optima sit at bounds, the runs of unseen cases that did not finish,
        the plausibility check, and how many comparative claims each column reproduces,
        naming those whose verdict moved.
    """
    rec = tuning.record
    best, t2 = rec["best"], rec["table2_cost"]
    out = []
    if "istsmc" in best:
        lam = best["istsmc"]["gains"]["lam"]
        where = best["istsmc"]["at_bound"]["lam"]
        seeds = [r["best"]["lam"] for r in rec["runs"] if r["controller"] == "istsmc"]
        g = SPACES["istsmc"][3]
        out.append(f"The tuned λ is {_fmt(lam)} (best seed; the seeds' optima span "
                   f"{_fmt(min(seeds))} to {_fmt(max(seeds))}), "
                   f"{100 * g.position(lam):.0f} % of the way from {_fmt(g.low)} to "
                   f"{_fmt(g.high)}"
                   + (f": at the {where} bound of its range." if where else
                      f", not at a bound (at a bound means within {100 * AT_BOUND:g} % of an end).")
                   + (" Table 2's λ is " + _fmt(SPACES["istsmc"][3].table2) + "."))
    if "istsmc" in best and "stsmc" in best:
        a, b = best["istsmc"]["cost"], best["stsmc"]["cost"]
        rel = "at most" if a <= b else "more than"
        out.append(f"Tuned ISTSMC costs {_fmt(a)} against tuned STSMC's {_fmt(b)}: {rel} "
                   f"STSMC's" + ("." if a <= b else
                                 ", although λ = −1/2 (STSMC) lies in ISTSMC's range: within "
                                 "this budget the optimizer did not find STSMC's optimum in "
                                 "ISTSMC's larger space."))
    for c, b in best.items():
        bounds = [f"{g} ({w})" for g, w in b["at_bound"].items() if w]
        what = (" (which lose the arm)" if t2[c] > LOST_BASE else
                " (which go beyond the platform's limits)" if t2[c] > COST_CAP else "")
        out.append(f"{_NAMES[c]}: cost {_fmt(b['cost'])} tuned against {_fmt(t2[c])} with "
                   f"Table 2's gains" + what + "; "
                   + ("gains at a bound: " + ", ".join(bounds) if bounds
                      else "no gain at a bound") + ".")
    tuned_on = set(rec["spec"]["tuning"]["cases"])
    unseen = [f"{_CASE_NAMES.get(case, case)}, {name} {st['status']} at t = {st['t_end']:.2f} s"
              for n in tuned.numbers[:1] for case, runs in n.runs.items()
              if case not in tuned_on for name, st in runs.items() if st["status"] != "ok"]
    out.append("On the cases the tuning did not see, " + (
        "every run with the tuned gains finished." if not unseen else
        f"{len(unseen)} {'run does' if len(unseen) == 1 else 'runs do'} not finish: "
        + "; ".join(unseen) + "."))
    pl = tuned.numbers[0].plausibility if tuned.numbers else None
    limited = "limits" in rec["cost"]
    demands = ("" if pl is None else
               f"commanded torque up to {_fmt(pl.max_torque_Nm)} N·m ({pl.torque_run}) "
               f"against the assumed drive's {_fmt(TORQUE_LIMIT)} N·m, motor speed up to "
               f"{_fmt(pl.max_motor_speed_rad_s)} rad/s ({pl.speed_run}) against "
               f"{_fmt(SPEED_LIMIT)} rad/s")
    if not tuned.plausibility["plausible"] and pl is not None:
        why = ("The rung has no torque limit and the cost no term for peak torque, so nothing "
               "in the tuning held them back." if not limited else
               "The tuning held only its own cases to the limits"
               + (f" ({', '.join(_CASE_NAMES.get(c, c) for c in sorted(tuned_on))}, where "
                  "every tuned controller's best run stays within them)"
                  if all(b["cost"] <= COST_CAP for b in best.values()) else "")
               + "; what exceeds them here is in the cases it did not see.")
        out.append("With the tuned gains the rung fails the plausibility check ("
                   + "; ".join(tuned.plausibility["fails"]) + "): " + demands + ". " + why)
    elif pl is not None:
        out.append("With the tuned gains the rung passes the plausibility check: " + demands
                   + f", spring wind-up up to {_fmt(pl.max_windup_rad)} rad ({pl.windup_run}) "
                   f"against {_fmt(WINDUP_LIMIT)} rad, and ISTSMC tracks Case 4.")
    ok = lambda col: [cid for cid in COMPARATIVE if col[cid].verdict == "reproduced"]  # noqa: E731
    a, b = ok(table2), ok(tuned.verdicts)
    moved = [cid for cid in COMPARATIVE if table2[cid].verdict != tuned.verdicts[cid].verdict]
    out.append(f"Of the {len(COMPARATIVE)} comparative claims, Table 2's gains reproduce "
               f"{len(a)} and the tuned gains {len(b)}; "
               + (f"{len(moved)} {'verdict moves' if len(moved) == 1 else 'verdicts move'}: "
                  + "; ".join(f"“{claim(cid).text}” from {VERDICT_LABELS[table2[cid].verdict]} to "
                              f"{VERDICT_LABELS[tuned.verdicts[cid].verdict]}" for cid in moved)
                  + "." if moved else "no verdict moves."))
    return "\n\n".join(out)


def outcomes_table(tuning):
    """How the evaluations of each controller ended: within the limits, beyond them, lost.

    Parameters
    ----------
    tuning : Tuning

    Returns
    -------
    pandas.DataFrame
        One row per controller: ``evaluations`` (over every seed), ``finished`` (cost at
        most the cap; headed ``within the limits`` under ``limit_penalty``), ``beyond the
        limits`` (above the cap, at most ``LOST_BASE``: finished beyond a limit; always 0
        without ``limit_penalty``) and ``lost`` (above ``LOST_BASE``: lost or diverged).
    """
    import pandas as pd

    h = tuning.history
    ok = "within the limits" if "limits" in tuning.record["cost"] else "finished"
    rows = []
    for c in tuning.record["spec"]["tuning"]["controllers"]:
        cost = h.loc[h["controller"] == c, "cost"]
        rows.append({"controller": _NAMES[c], "evaluations": len(cost),
                     ok: int((cost <= COST_CAP).sum()),
                     "beyond the limits": int(((cost > COST_CAP) & (cost <= LOST_BASE)).sum()),
                     "lost": int((cost > LOST_BASE).sum())})
    return pd.DataFrame(rows).set_index("controller")


def compare_tunings(first, second) -> str:
    """Two procedures' optima compared, in sentences written from their records (Markdown).

    Parameters
    ----------
    first, second : Tuning
        The first procedure's tuning and the one within the platform's limits.

    Returns
    -------
    str
        How many of the second's evaluations went beyond the limits, per controller; and
        per controller the two best costs and the largest relative difference between the
        two procedures' best gains.
    """
    out = []
    hits = outcomes_table(second)
    beyond = [f"{c} {int(r['beyond the limits'])} of {int(r['evaluations'])}"
              for c, r in hits.iterrows()]
    out.append("Evaluations of the second procedure that finished beyond the platform's "
               "limits (and so cost above every run within them): " + ", ".join(beyond) + ".")
    a, b = first.record["best"], second.record["best"]
    parts = []
    for c in second.record["spec"]["tuning"]["controllers"]:
        if c not in a:
            continue
        rel, gain = max((abs(b[c]["gains"][g] - v) / abs(v), g) for g, v in a[c]["gains"].items())
        pct = f"{100 * rel:.2g}" if 100 * rel < 10 else f"{100 * rel:.0f}"
        same = ("the same gains" if rel == 0.0 else
                f"gains that differ from the first's by up to {pct} % ({gain})")
        parts.append(f"{_NAMES[c]} costs {_fmt(b[c]['cost'])} (first procedure: "
                     f"{_fmt(a[c]['cost'])}), with {same}")
    out.append("Best of all seeds: " + "; ".join(parts) + ".")
    return "\n\n".join(out)
