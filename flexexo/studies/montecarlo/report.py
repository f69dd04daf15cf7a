"""What a Monte Carlo study says: each claim's fraction of plants with its interval, drawn.

A study of :mod:`flexexo.studies.montecarlo` leaves one row per drawn plant, each claim's
verdict judged there by the scorecard's rules. Here: the Wilson score interval
(:func:`wilson`), the fraction of plants of each verdict per claim (:func:`claim_fractions`,
over all plants or only the plausible ones), the distributions of the claims' measured
values (:func:`plot_ecdfs`, lost runs shown as the part of the plants that never reaches a
finite value), sentences computed from the results (:func:`headline`), and the runs of a few
plants (:func:`example_plants`, :func:`plot_plants`).

Examples
--------
>>> low, high = wilson(0, 1000)
>>> round(low, 6), round(high, 5)
(0.0, 0.00383)
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from flexexo.reproduction.claims import claim
from flexexo.reproduction.rules import VERDICTS

__all__ = ["wilson", "Z95", "MONTECARLO_FOLDER", "STUDIES", "montecarlo_folder",
           "load_studies", "claim_fractions", "fractions_markdown", "uncertainty_markdown",
           "lost_fractions", "fail_counts", "headline", "MEASURES", "plot_fractions", "plot_ecdfs", "plot_factors", "example_plants",
           "plot_plants"]

#: The two-sided 95 % quantile of the standard normal distribution.
Z95 = 1.959963984540054
#: Where the book's Monte Carlo studies live, from the book's root.
MONTECARLO_FOLDER = Path("book") / "data" / "montecarlo"
#: The book's studies, in the order they are shown.
STUDIES = ("realistic", "tenth")
#: What :func:`~flexexo.studies.maps.run.judge_point` writes in ``fails`` when every run of
#: Cases 1–4 is lost.
NO_RUN = "no run of Cases 1–4 finished"


def wilson(k: int, n: int, z: float = Z95) -> tuple:
    """The Wilson score interval of a binomial fraction ``k / n``.

    Parameters
    ----------
    k : int
        Successes, 0 <= k <= n.
    n : int
        Trials, >= 1.
    z : float
        The normal quantile (1.96 for 95 %), > 0.

    Returns
    -------
    (float, float)
        The interval's low and high ends, within [0, 1].

    Raises
    ------
    ValueError
        If ``n`` < 1, ``k`` is outside [0, n] or ``z`` is not positive.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n: expected an integer >= 1, got {n!r}")
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= k <= n:
        raise ValueError(f"k: expected an integer in [0, n={n}], got {k!r}")
    if not (isinstance(z, (int, float)) and z > 0 and math.isfinite(z)):
        raise ValueError(f"z: expected a finite number > 0, got {z!r}")
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


def montecarlo_folder(start=None) -> Path:
    """The book's Monte Carlo studies: :data:`MONTECARLO_FOLDER` under the book's root.

    Parameters
    ----------
    start : path-like, optional
        Where to look from (see :func:`flexexo.studies.maps.report.maps_folder`).

    Returns
    -------
    pathlib.Path
    """
    from flexexo.studies.maps.report import MAPS_FOLDER, maps_folder

    root = maps_folder(start)
    for _ in MAPS_FOLDER.parts:
        root = root.parent
    return root / MONTECARLO_FOLDER


def load_studies(folder=None) -> dict:
    """The book's Monte Carlo studies, complete.

    Parameters
    ----------
    folder : path-like, optional
        The folder holding one sub-folder per study; by default :func:`montecarlo_folder`.

    Returns
    -------
    dict
        ``{name: table}`` in :data:`STUDIES` order, each as
        :func:`flexexo.studies.montecarlo.run.load_montecarlo` gives it.
    """
    from flexexo.studies.montecarlo.run import load_montecarlo

    folder = montecarlo_folder() if folder is None else Path(folder)
    return {name: load_montecarlo(folder / name) for name in STUDIES}


def claim_fractions(table, plausible_only: bool = False):
    """Per claim, the fraction of plants of each verdict with its Wilson 95 % interval.

    Parameters
    ----------
    table : pandas.DataFrame
        A study's results.
    plausible_only : bool
        Count only the plausible plants.

    Returns
    -------
    pandas.DataFrame
        One row per claim of the study's spec (in its order), with ``claim``, ``n`` (plants
        counted) and, per verdict ``v`` of :data:`~flexexo.reproduction.rules.VERDICTS`,
        ``v`` (plants), ``v:fraction``, ``v:low`` and ``v:high`` (the interval; NaN when
        ``n`` is 0).
    """
    import pandas as pd

    rows = table[table["plausible"]] if plausible_only else table
    n = len(rows)
    out = []
    for cid in table.attrs["spec"].claims:
        r = {"claim": cid, "n": n}
        counts = rows[cid].value_counts()
        for v in VERDICTS:
            k = int(counts.get(v, 0))
            low, high = wilson(k, n) if n else (math.nan, math.nan)
            r.update({v: k, f"{v}:fraction": k / n if n else math.nan,
                      f"{v}:low": low, f"{v}:high": high})
        out.append(r)
    return pd.DataFrame(out)


def _pct(x: float) -> str:
    return "–" if not math.isfinite(x) else f"{100 * x:.1f} %"


def _interval(r, v: str) -> str:
    if not r["n"]:
        return "–"
    return f"{_pct(r[f'{v}:fraction'])} [{_pct(r[f'{v}:low'])}, {_pct(r[f'{v}:high'])}]"


def fractions_markdown(table, plausible_only: bool = False) -> str:
    """A Markdown table: per claim, each verdict's fraction of plants with its interval.

    Parameters
    ----------
    table : pandas.DataFrame
        A study's results.
    plausible_only : bool
        Count only the plausible plants.

    Returns
    -------
    str
        One row per claim; each cell ``fraction [low, high]`` (Wilson 95 %).
    """
    f = claim_fractions(table, plausible_only)
    n = int(f["n"].iloc[0]) if len(f) else 0
    head = f"| claim ({n} plants) | " + " | ".join(VERDICTS) + " |"
    lines = [head, "|" + "---|" * (len(VERDICTS) + 1)]
    for _, r in f.iterrows():
        lines.append(f"| {claim(r['claim']).text} | "
                     + " | ".join(_interval(r, v) for v in VERDICTS) + " |")
    return "\n".join(lines)


def uncertainty_markdown(tables: dict) -> str:
    """A Markdown table of each study's uncertainty, plants and seed, then its reasons.

    Parameters
    ----------
    tables : dict
        ``{name: table}`` as :func:`load_studies` gives.

    Returns
    -------
    str
        The table, then one line per study with its uncertainty's reasons.
    """
    lines = ["| study | masses | lengths | motor inertias | spring rates | friction factor "
             "| plants | seed |", "|---|---|---|---|---|---|---|---|"]
    for name, t in tables.items():
        s = t.attrs["spec"]
        u = s.uncertainty
        lines.append(f"| {name} | ±{100 * u.masses:g} % | ±{100 * u.lengths:g} % "
                     f"| ±{100 * u.inertias:g} % | ±{100 * u.springs:g} % "
                     f"| 0 to {u.friction:g} | {s.plants} | {s.seed} |")
    lines.append("")
    lines += [f"- `{name}`: {t.attrs['spec'].uncertainty.why}." for name, t in tables.items()]
    return "\n".join(lines)


def lost_fractions(table) -> dict:
    """The fractions of plants that are plausible, and on which every run of Cases 1–4 is lost.

    Parameters
    ----------
    table : pandas.DataFrame
        A study's results.

    Returns
    -------
    dict
        ``{"plants": n, "plausible": (k, fraction, low, high), "all lost": (k, fraction,
        low, high)}``, the intervals Wilson 95 %.
    """
    n = len(table)
    out = {"plants": n}
    for key, mask in (("plausible", table["plausible"].astype(bool)),
                      ("all lost", table["fails"].str.contains(NO_RUN, regex=False))):
        k = int(mask.sum())
        out[key] = (k, k / n, *wilson(k, n))
    return out


def fail_counts(table) -> dict:
    """How many plants fail each plausibility criterion (a plant may fail several).

    Parameters
    ----------
    table : pandas.DataFrame
        A study's results.

    Returns
    -------
    dict
        ``{what fails: plants}``, as ``fails`` names it, most frequent first.
    """
    from collections import Counter

    c = Counter(part for text in table["fails"] for part in text.split("; ") if part)
    return dict(c.most_common())


def headline(tables: dict) -> list:
    """Sentences computed from the studies: plausibility, lost runs and each claim's share.

    Parameters
    ----------
    tables : dict
        ``{name: table}`` as :func:`load_studies` gives.

    Returns
    -------
    list of str
        Per study: how many plants are plausible and how many lose every run, then which
        claims are reproduced on a plausible plant, on what fraction, with its interval.
    """
    out = []
    for name, t in tables.items():
        lf = lost_fractions(t)
        n = lf["plants"]
        k, p, lo, hi = lf["plausible"]
        kl, pl, lol, hil = lf["all lost"]
        fails = fail_counts(t)
        why = "; ".join(f"{what}: {c} ({_pct(c / n)})" for what, c in fails.items())
        out.append(f"Study `{name}`: {k} of {n} plants are plausible ({_pct(p)}, 95 % interval "
                   f"{_pct(lo)} to {_pct(hi)}); on {kl} ({_pct(pl)}) every run of Cases 1–4 is "
                   f"lost. Plants failing each plausibility criterion: {why or 'none'}.")
        f = claim_fractions(t, plausible_only=True)
        held = f[f["reproduced"] > 0]
        if not k:
            out.append(f"Study `{name}`: with no plausible plant, no claim holds on any.")
        elif held.empty:
            out.append(f"Study `{name}`: no claim is reproduced on any plausible plant "
                       f"(each fraction below {_pct(wilson(0, k)[1])} at 95 %).")
        else:
            parts = [f"“{claim(r['claim']).text}” on {r['reproduced']} "
                     f"({_interval(r, 'reproduced')})"
                     for _, r in held.iterrows()]
            out.append(f"Study `{name}`, among its {k} plausible plants: " + "; ".join(parts)
                       + f"; every other claim on none (below {_pct(wilson(0, k)[1])}).")
    return out


_COLOURS = {"reproduced": "#2e7d32", "partly": "#9ccc65", "inconclusive": "#bdbdbd",
            "not reproduced": "#c62828", "not testable": "#eeeeee"}


def _wrap(text: str, width: int) -> str:
    import textwrap

    return "\n".join(textwrap.wrap(text, width))


def plot_fractions(tables: dict, plausible_only: bool = False):
    """Per study and claim, the fraction of plants of each verdict, with the reproduced
    fraction's Wilson 95 % interval.

    Parameters
    ----------
    tables : dict
        ``{name: table}`` as :func:`load_studies` gives.
    plausible_only : bool
        Count only the plausible plants.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per study: a stacked horizontal bar per claim (fractions of plants), the
        black bar the interval of "reproduced".
    """
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(tables), figsize=(5.4 * len(tables), 7.0), squeeze=False,
                             sharey=True)
    for ax, (name, t) in zip(axes[0], tables.items()):
        f = claim_fractions(t, plausible_only)
        y = np.arange(len(f))[::-1]
        left = np.zeros(len(f))
        for v in VERDICTS:
            w = f[f"{v}:fraction"].fillna(0.0).to_numpy()
            ax.barh(y, w, left=left, color=_COLOURS[v], edgecolor="#777", lw=0.3, label=v)
            left += w
        p = np.nan_to_num(f["reproduced:fraction"].to_numpy())
        lo = np.nan_to_num(f["reproduced:low"].to_numpy())
        hi = np.nan_to_num(f["reproduced:high"].to_numpy())
        # rounding can put an end a hair on the wrong side of the fraction
        ax.errorbar(p, y, xerr=[np.maximum(p - lo, 0.0), np.maximum(hi - p, 0.0)],
                    fmt="none", ecolor="k", capsize=2, lw=0.8)
        ax.set_yticks(y, [_wrap(claim(c).text, 48) for c in f["claim"]], fontsize=6)
        ax.set_xlim(0, 1)
        n = int(f["n"].iloc[0]) if len(f) else 0
        ax.set_title(f"{name}: {n} {'plausible ' if plausible_only else ''}plants", fontsize=9)
        ax.set_xlabel("fraction of plants")
    axes[0][0].legend(fontsize=7, loc="lower left", bbox_to_anchor=(0, 1.05), ncol=3)
    fig.tight_layout()
    return fig


#: The plausibility measures drawn with the claims' values: (column, label, unit).
MEASURES = (("max_windup_rad", "largest spring wind-up", "rad"),
            ("max_torque_Nm", "largest torque", "N·m"),
            ("max_motor_speed_rad_s", "largest motor speed", "rad/s"))


def plot_ecdfs(tables: dict, claims=None, ncols: int = 4, panel: float = 2.6):
    """The empirical distribution of the plausibility measures and of each claim's measured
    value over the plants.

    Parameters
    ----------
    tables : dict
        ``{name: table}`` as :func:`load_studies` gives.
    claims : sequence of str, optional
        Claim ids; by default every claim with a finite value on some plant of some study.
        The :data:`MEASURES` come first in every case.
    ncols : int
        Panels per row.
    panel : float
        Width of a panel [inch].

    Returns
    -------
    matplotlib.figure.Figure
        One panel per measure and claim, one step curve per study: the fraction of all
        plants whose value is at most x. Plants whose runs are lost (no finite value) never
        enter, so a curve ends below 1 by the fraction of them, written in the legend; the
        vertical axis ends a little above the highest curve.
    """
    import matplotlib.pyplot as plt

    if claims is None:
        claims = [c for c in next(iter(tables.values())).attrs["spec"].claims
                  if any(np.isfinite(t[f"{c}:value"]).any() for t in tables.values())]
    panels = [(col, f"{label} [{unit}]") for col, label, unit in MEASURES]
    panels += [(f"{c}:value", _wrap(claim(c).text, 40)
                + (f" [{claim(c).unit}]" if claim(c).unit else ""))
               for c in claims]
    nrows = -(-len(panels) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(panel * ncols, 2.3 * nrows), squeeze=False)
    for ax, (col, label) in zip(axes.flat, panels):
        top = 0.0
        for name, t in tables.items():
            v = t[col].to_numpy(dtype=float)
            fin = np.sort(v[np.isfinite(v)])
            lost = 1.0 - fin.size / v.size
            if fin.size:
                ax.step(np.r_[fin[0], fin], np.r_[0.0, np.arange(1, fin.size + 1) / v.size],
                        where="post", lw=1.0, label=f"{name} ({_pct(lost)} no value)")
            else:
                ax.plot([], [], label=f"{name} (no value)")
            top = max(top, 1.0 - lost)
        ax.set_ylim(0, min(1.0, max(1.15 * top, 0.01)))
        ax.set_xlabel(label, fontsize=7)
        ax.set_ylabel("fraction of plants", fontsize=7)
        ax.tick_params(labelsize=6)
        ax.legend(fontsize=6)
    for ax in list(axes.flat)[len(panels):]:
        ax.set_visible(False)
    fig.tight_layout()
    return fig


def example_plants(table, cid: str) -> list:
    """Two plants to look at for a claim: the first where it holds, the first where it fails.

    Parameters
    ----------
    table : pandas.DataFrame
        A study's results.
    cid : str
        A claim id of the study.

    Returns
    -------
    list of (str, int)
        ``(title, plant index)``, plausible plants preferred; a kind missing from the study
        is left out.
    """
    out = []
    for what, verdicts in (("holds", ("reproduced",)), ("fails", ("not reproduced",))):
        hit = table[table[cid].isin(verdicts)]
        good = hit[hit["plausible"]]
        pick = good if len(good) else hit
        if len(pick):
            r = pick.iloc[0]
            out.append((f"plant {int(r['plant'])}: the claim {what} ({r[cid]}; "
                        f"{'plausible' if r['plausible'] else 'implausible'})", int(r["plant"])))
    return out


def plot_plants(spec, plants, case: str = "case4", joint: int = 1):
    """The runs of one case on a few plants of a study: the error of each controller.

    Parameters
    ----------
    spec : MonteCarloSpec
    plants : sequence of (str, int)
        ``(title, plant index)`` for each panel.
    case : {"case1", "case2", "case3", "case4"}
        The case whose runs are drawn.
    joint : {0, 1}
        The joint whose error is drawn.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per plant: each run's error of the joint [deg] against time [s], its
        status in the legend.
    """
    import matplotlib.pyplot as plt

    from flexexo.reproduction.cases import run_case

    factors = spec.factors(0, max(i for _, i in plants) + 1)
    fig, axes = plt.subplots(1, len(plants), figsize=(4.2 * len(plants), 3.0), squeeze=False)
    for axp, (title, i) in zip(axes[0], plants):
        for name, r in run_case(case, spec.plant(factors[i])).items():
            axp.plot(r.t, np.degrees(r.error[:, joint]), lw=0.9, label=f"{name} ({r.status})")
        axp.set_title(title, fontsize=7.5)
        axp.set_xlabel("t [s]")
        axp.set_ylabel(f"e{joint + 1} [deg]")
        axp.set_yscale("symlog", linthresh=0.1)
        axp.legend(fontsize=7)
    fig.tight_layout()
    return fig


def plot_factors(tables: dict, bins: int = 10):
    """Per drawn factor, the fraction of plants on which some run of Cases 1–4 finishes.

    Parameters
    ----------
    tables : dict
        ``{name: table}`` as :func:`load_studies` gives.
    bins : int
        Equal-width bins over each factor's drawn range, >= 1.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per :data:`~flexexo.studies.montecarlo.spec.DRAWN` factor, one curve per study
        against the factor's relative position in its range (0 its low end, 1 its high
        end): the fraction of the bin's plants that keep a run, with the Wilson 95 %
        interval shaded. A factor that matters shows a slope; one that does not, a flat
        line within its interval.
    """
    import matplotlib.pyplot as plt

    from flexexo.studies.montecarlo.spec import DRAWN

    if isinstance(bins, bool) or not isinstance(bins, int) or bins < 1:
        raise ValueError(f"bins: expected an integer >= 1, got {bins!r}")
    ncols = 5
    nrows = -(-len(DRAWN) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(2.4 * ncols, 2.2 * nrows), squeeze=False,
                             sharey=True)
    for ax, col in zip(axes.flat, DRAWN):
        for name, t in tables.items():
            u = t.attrs["spec"].uncertainty
            lo, hi = ((0.0, u.friction) if col == "friction_factor"
                      else (1 - u.half_width(col), 1 + u.half_width(col)))
            pos = (t[col].to_numpy() - lo) / (hi - lo) if hi > lo else np.zeros(len(t))
            kept = ~t["fails"].str.contains(NO_RUN, regex=False).to_numpy()
            which = np.minimum((pos * bins).astype(int), bins - 1)
            mid, frac, low, high = [], [], [], []
            for b in range(bins):
                m = which == b
                if m.any():
                    k, n = int(kept[m].sum()), int(m.sum())
                    mid.append((b + 0.5) / bins)
                    frac.append(k / n)
                    low.append(wilson(k, n)[0])
                    high.append(wilson(k, n)[1])
            line, = ax.plot(mid, frac, lw=1.0, marker=".", label=name)
            ax.fill_between(mid, low, high, color=line.get_color(), alpha=0.2, lw=0)
        ax.set_title(col, fontsize=8)
        ax.set_xlabel("place in its range", fontsize=7)
        ax.tick_params(labelsize=6)
        ax.set_ylim(0, 1)
    for ax in list(axes.flat)[len(DRAWN):]:
        ax.set_visible(False)
    axes[0][0].set_ylabel("plants keeping a run", fontsize=7)
    axes[0][0].legend(fontsize=6)
    fig.tight_layout()
    return fig
