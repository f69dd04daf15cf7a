"""What the studies say of each claim, beside the scorecard: the base rung, the maps, the tuning.

The landing page and the scorecard show each claim three ways: its verdict on the ladder's
base (the verdict matrix), where it holds over the plausible points of the verdict maps
(:func:`flexexo.studies.maps.report.claim_reach`), and its verdict with every controller tuned
by the same procedure (:func:`flexexo.studies.tuning.verdicts.judge_tuned`), under each of the
two procedures (the first, and the one within the platform's limits): columns that, like any,
count only if they pass the plausibility check.
"""
from __future__ import annotations

from flexexo.reproduction.claims import CLAIMS
from flexexo.reproduction.matrix import Matrix, md_cell
from flexexo.reproduction.rules import VERDICT_LABELS
from flexexo.studies.maps.unknowns import noun

__all__ = ["with_tuned_column", "overview_markdown", "fair_tuning_sentence"]


def with_tuned_column(matrix: Matrix, tuned) -> Matrix:
    """The verdict matrix with the tuned column as its last scenario (kind ``"tuned"``).

    Parameters
    ----------
    matrix : Matrix
        The reproduction's verdict matrix.
    tuned : flexexo.studies.tuning.verdicts.TunedColumn
        The claims judged with the tuned gains.

    Returns
    -------
    Matrix
        A new matrix: ``matrix``'s scenarios, verdicts and plausibility, and the tuned
        column's; ``matrix`` itself is left as it was.

    Raises
    ------
    ValueError
        If ``matrix`` already has a column of the tuned column's key, or the two do not
        judge the same claims.
    """
    key = tuned.scenario.key
    if any(s.key == key for s in matrix.scenarios):
        raise ValueError(f"matrix: expected no column {key!r} yet, got one")
    if set(tuned.verdicts) != set(matrix.verdicts):
        raise ValueError(f"tuned: expected verdicts of the matrix's {len(matrix.verdicts)} claims, "
                         f"got {len(tuned.verdicts)} (differing: "
                         f"{sorted(set(tuned.verdicts) ^ set(matrix.verdicts))})")
    return Matrix(list(matrix.scenarios) + [tuned.scenario],
                  {cid: {**row, key: tuned.verdicts[cid]} for cid, row in matrix.verdicts.items()},
                  {**matrix.plausibility, key: tuned.plausibility})


def _reach_cell(reach) -> str:
    if reach is None:
        return "— (on no map)"
    if reach.extent == "no plausible point":
        return "— (no plausible point)"
    where = (f"{reach.held} of {reach.plausible} plausible points, on {reach.maps_held} of "
             f"{reach.maps} map{'' if reach.maps == 1 else 's'}")
    if reach.extent == "whole":
        return f"everywhere ({where})"
    if reach.extent == "nowhere":
        return f"nowhere ({where})"
    by = (f"; decided by {' and '.join(noun(d) for d in reach.deciders)}" if reach.deciders
          else "")
    return f"in part ({where}{by})"


#: The heading of a tuned column on the landing page, by its key.
_HEADINGS = {"tuned": "tuned gains", "tuned-limits": "tuned within the limits"}


def overview_markdown(matrix: Matrix, reach: dict, tuned, base: str = "designed") -> str:
    """Markdown: per claim, its verdict on the base, where it holds on the maps, and tuned.

    Parameters
    ----------
    matrix : Matrix
        The reproduction's verdict matrix.
    reach : dict
        ``{claim id: ClaimReach}`` (:func:`flexexo.studies.maps.report.claim_reach`).
    tuned : TunedColumn or sequence of TunedColumn
        The claims judged with tuned gains (:func:`flexexo.studies.tuning.verdicts.judge_tuned`),
        one column each, in order: the first procedure's and the one within the platform's
        limits.
    base : str
        The scenario key of the base rung.

    Returns
    -------
    str
        A table, one row per claim of the paper's cases and contributions (the abstract's
        rest on them): the claim, its verdict on ``base``, where it holds over the maps'
        plausible points ("everywhere", "in part", "nowhere", with the points and the
        unknowns that decide it), and its verdict with each procedure's tuned gains, marked
        ⚠ when that column fails the plausibility check (then it counts nowhere).

    Raises
    ------
    ValueError
        If two tuned columns share a key.
    """
    columns = [tuned] if hasattr(tuned, "verdicts") else list(tuned)
    keys = [t.scenario.key for t in columns]
    if len(set(keys)) != len(keys):
        raise ValueError(f"tuned: expected columns of distinct keys, got {keys}")
    flags = ["" if t.plausibility.get("plausible", True) else " ⚠" for t in columns]
    heads = [_HEADINGS.get(t.scenario.key, t.scenario.label) + f for t, f in zip(columns, flags)]
    head = ("| claim | as designed | where it holds on the maps | " + " | ".join(heads) + " |\n"
            "|---|---|---|" + "---|" * len(columns))
    rows = []
    for c in CLAIMS:
        if c.rests_on is not None:
            continue
        cells = [f"{VERDICT_LABELS[t.verdicts[c.id].verdict]}{f}" for t, f in zip(columns, flags)]
        rows.append(f"| {md_cell(c.text)} | {VERDICT_LABELS[matrix.verdicts[c.id][base].verdict]} | "
                    f"{_reach_cell(reach.get(c.id))} | " + " | ".join(cells) + " |")
    return head + "\n" + "\n".join(rows)


#: How the sentences name a tuned column's procedure, by its key.
_PROCEDURES = {"tuned": "the first procedure", "tuned-limits": "the procedure within the limits"}


def fair_tuning_sentence(tuned) -> str:
    """Markdown: whether any claim survives fair tuning on a plausible column.

    Parameters
    ----------
    tuned : sequence of TunedColumn
        The tuned columns of :func:`overview_markdown`, in its order.

    Returns
    -------
    str
        For each column that passes the plausibility check, the claims (of the paper's
        cases and contributions) it reproduces; for each that fails, what fails; and, if
        none passes, that fair tuning shows no claim holding on a plausible platform.
    """
    from flexexo.reproduction.claims import claim

    ids = [c.id for c in CLAIMS if c.rests_on is None]
    out, ok = [], []
    for t in tuned:
        name = _PROCEDURES.get(t.scenario.key, t.scenario.label)
        if t.plausibility.get("plausible", True):
            held = [cid for cid in ids if t.verdicts[cid].verdict == "reproduced"]
            ok.append(name)
            out.append(f"With the gains of {name}, whose column passes the plausibility check, "
                       f"{len(held)} of {len(ids)} claims are reproduced"
                       + (": " + "; ".join(f"“{claim(cid).text}”" for cid in held) if held
                          else "") + ".")
        else:
            out.append(f"The column of {name} fails the plausibility check ("
                       + "; ".join(t.plausibility.get("fails", [])) + ").")
    if tuned and not ok:
        out.append("No tuned column passes it, so neither procedure shows a claim surviving "
                   "fair tuning on a plausible platform: their verdicts say what gains tuned "
                   "for nominal tracking do, and count nowhere.")
    return " ".join(out)
