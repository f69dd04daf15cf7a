"""The study's history: what a choice revised after results were seen had given.

The book keeps every old verdict beside the present one. :func:`first_study_table` sets the
first study's own verdicts (as that study recorded them) beside its baseline judged now;
:func:`integration_accuracy`, :func:`friction_revision` and :func:`revision_figure` show
what replacing the classical Runge–Kutta steps of the runs with friction by eighth-order
steps changed: the accuracy per cost that motivated it, every number and verdict of the
friction scenarios before and after, and one run under both integrations.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexexo.reproduction.claims import CLAIMS
from flexexo.reproduction.matrix import judge_all, md_cell
from flexexo.reproduction.report import numbers_moved
from flexexo.reproduction.rules import VERDICT_LABELS, VERDICTS, fmt
from flexexo.reproduction.cases import run_case
from flexexo.reproduction.scenarios import FRICTION_AS_REVISED, sine_reference, scenario
from flexexo.sim.simulation import simulate

__all__ = ["first_study_table", "IntegrationAccuracy", "integration_accuracy", "FrictionRevision",
           "friction_revision", "revision_figure", "BIG_CHANGE", "EVALUATIONS_PER_STEP"]

#: A relative change of a number counted as large in :class:`FrictionRevision`.
BIG_CHANGE = 0.05
#: Plant evaluations per step of each integrator (classical Runge–Kutta; Cooper and Verner).
EVALUATIONS_PER_STEP = {"rk4": 4, "rk8": 11}
#: Each claim's text by id: pages name claims by their text.
_TEXT = {c.id: c.text for c in CLAIMS}


def _shown(verdict: str) -> str:
    return VERDICT_LABELS.get(verdict, verdict)


def first_study_table(first: dict, matrix) -> str:
    """Markdown: the first study's verdicts beside its baseline judged by the present rules.

    Parameters
    ----------
    first : dict
        ``book/data/first_study_verdicts.json`` as loaded: ``{"baseline": [{"id", "claim",
        "verdict", "measured"}, …]}``, written by the first study's code.
    matrix : flexexo.reproduction.matrix.Matrix
        The present matrix, with the column ``first-baseline``.

    Returns
    -------
    str
        One row per claim of the first study (its text, its verdict and what it measured,
        the verdict now), then the legend of the symbols.
    """
    if not isinstance(first, dict) or not isinstance(first.get("baseline"), list):
        raise ValueError(f"first: expected the first study's record, a dict with a list "
                         f"'baseline', got {type(first).__name__}")
    now = matrix.verdict_table()
    rows = [f"| {md_cell(c['claim'])} | {_shown(c['verdict'])} ({md_cell(c['measured'])}) | "
            f"{_shown(now.get(c['id'], {}).get('first-baseline', 'no longer a claim of its own'))} |"
            for c in first["baseline"]]
    return ("| claim | first study | first baseline now |\n|---|---|---|\n" + "\n".join(rows)
            + "\n\nLegend: " + "; ".join(VERDICT_LABELS[v] for v in VERDICTS)
            + f"; {VERDICT_LABELS['see row']}: an abstract row, judged by the case row it rests on.")


@dataclass(frozen=True)
class IntegrationAccuracy:
    """The two integrations of a run with friction against a fine reference.

    Attributes
    ----------
    rows : tuple of (str, int, float)
        Per integration: its label, plant evaluations per sample, and the largest joint-angle
        error over the run [rad] against the reference.
    reference_substeps : int
        Classical Runge–Kutta steps per sample of the reference.
    T : float
        The run's length [s].
    """

    rows: tuple
    reference_substeps: int
    T: float

    @property
    def ratio(self) -> float:
        """How many times more accurate the second integration is than the first."""
        return self.rows[0][2] / self.rows[1][2]

    def table(self) -> str:
        """Markdown: one row per integration.

        Returns
        -------
        str
            Its label, plant evaluations per sample and largest joint-angle error [rad].
        """
        return ("| integration | plant evaluations per sample | largest joint-angle error over "
                f"{self.T:g} s [rad] |\n|---|---|---|\n"
                + "\n".join(f"| {label} | {n} | {err:.1e} |" for label, n, err in self.rows))


def integration_accuracy(T: float = 5.0, reference_substeps: int = 2560,
                         compared=(("80 classical steps (before)", "rk4", 80),
                                   ("9 eighth-order steps (now)", "rk8", 9))) -> IntegrationAccuracy:
    """ISTSMC on Case 4's sines on the friction rung the revision was measured on
    (:data:`~flexexo.reproduction.scenarios.FRICTION_AS_REVISED`, seed 0), integrated each way.

    Parameters
    ----------
    T : float
        Length of the runs [s], positive.
    reference_substeps : int
        Classical Runge–Kutta steps per sample of the reference run.
    compared : sequence of (str, str, int)
        Each integration compared: label, integrator (``"rk4"`` or ``"rk8"``), steps per sample.

    Returns
    -------
    IntegrationAccuracy
    """
    if not T > 0:
        raise ValueError(f"T: expected a positive run length [s], got {T!r}")
    fr, ref = FRICTION_AS_REVISED, sine_reference()

    def run(integrator, substeps):
        return simulate(fr.plant(), fr.istsmc(), ref, T, substeps=substeps,
                        **{**fr.sim_kwargs(0), "integrator": integrator})

    fine = run("rk4", reference_substeps)
    rows = []
    for label, integrator, steps in compared:
        if integrator not in EVALUATIONS_PER_STEP:
            raise ValueError(f"compared: expected integrators in {sorted(EVALUATIONS_PER_STEP)}, "
                             f"got {integrator!r}")
        r = run(integrator, steps)
        rows.append((label, EVALUATIONS_PER_STEP[integrator] * steps,
                     float(np.abs(r.x[:, 0:2] - fine.x[:, 0:2]).max())))
    return IntegrationAccuracy(tuple(rows), reference_substeps, float(T))


@dataclass(frozen=True)
class FrictionRevision:
    """What the integration's revision changed in the friction scenarios.

    Attributes
    ----------
    keys : tuple of str
        The friction scenarios compared, by key.
    per_scenario : tuple of dict
        Per scenario: ``key``, ``seeds``, ``compared``, ``moved``, ``median`` (median relative
        change of the moved numbers), ``big`` (how many moved by more than ``big_change``),
        ``flipped`` and ``verdicts`` (how many runs and verdicts changed).
    flipped : tuple of (str, str, bool, bool)
        The runs whose outcome changed: scenario key, ``numbers.json`` path, finished before,
        finished now.
    changed_verdicts : tuple of (str, str, str, str)
        Scenario key, claim id, verdict before, verdict now.
    relative : tuple of float
        The relative change of every moved number.
    big_by_quantity : dict
        Quantity name → how many of its numbers moved by more than ``big_change``.
    compared, moved : int
        Numbers compared and moved, over every scenario.
    big_change : float
        The relative change counted as large.
    """

    keys: tuple
    per_scenario: tuple
    flipped: tuple
    changed_verdicts: tuple
    relative: tuple
    big_by_quantity: dict
    compared: int
    moved: int
    big_change: float

    def table(self) -> str:
        """Markdown: one row per friction scenario.

        Returns
        -------
        str
            Seeds, numbers compared and moved, the median change of the moved ones, how many
            moved by more than ``big_change``, and how many runs and verdicts changed.
        """
        rows = [f"| {scenario(r['key']).label} | {r['seeds']} | {r['compared']} | {r['moved']} | "
                f"{fmt(100 * r['median'])} % | {r['big']} | {r['flipped']} | {r['verdicts']} |"
                for r in self.per_scenario]
        return (f"| scenario | seeds | numbers | moved | median change (moved) | moved > "
                f"{100 * self.big_change:g} % | runs finished ↔ diverged | verdicts changed |\n"
                "|---|---|---|---|---|---|---|---|\n" + "\n".join(rows))

    def flipped_table(self) -> str:
        """Markdown: the runs whose outcome changed.

        Returns
        -------
        str
            A sentence and a table, or "" if no run's outcome changed.
        """
        if not self.flipped:
            return ""
        return ("The runs whose outcome changed (`numbers.json` path: seed, case, run):\n\n"
                "| scenario | run | 80 classical steps | now |\n|---|---|---|---|\n" + "\n".join(
                    f"| {scenario(k).label} | `{path}` | {'finished' if b else 'diverged'} | "
                    f"{'finished' if a else 'diverged'} |" for k, path, b, a in self.flipped))

    def verdicts_table(self) -> str:
        """Markdown: the verdicts the integration changed, claims named by their text.

        Returns
        -------
        str
            A sentence and a table, or "" if no verdict changed.
        """
        if not self.changed_verdicts:
            return ""
        return ("Verdicts changed by the integration:\n\n| scenario | claim | 80 classical steps | now |\n"
                "|---|---|---|---|\n" + "\n".join(
                    f"| {scenario(k).label} | {md_cell(_TEXT[c])} | {_shown(b)} | {_shown(a)} |"
                    for k, c, b, a in self.changed_verdicts))

    def texts(self) -> dict:
        """The values the chapter's prose quotes, as text.

        Returns
        -------
        dict
            ``moved``, ``compared`` (numbers), ``median`` (median relative change of the moved
            ones [%]), ``over`` (how many moved by more than ``big_change``), ``big``
            (``big_change`` [%]), ``flipped`` (runs whose outcome changed), ``over_what``
            (those numbers by quantity) and ``verdicts`` ("no verdict" or "N verdicts").
        """
        rel = np.array(self.relative) if self.relative else np.zeros(1)
        return {"moved": str(self.moved), "compared": str(self.compared),
                "median": fmt(100 * np.median(rel)), "over": str(int((rel > self.big_change).sum())),
                "big": f"{100 * self.big_change:g}", "flipped": str(len(self.flipped)),
                "over_what": ", ".join(f"{n} ({c})" for n, c in
                                       sorted(self.big_by_quantity.items(), key=lambda i: -i[1])),
                "verdicts": ("no verdict" if not self.changed_verdicts
                             else f"{len(self.changed_verdicts)} verdicts")}


def friction_revision(before: dict, numbers: dict, matrix, big_change: float = BIG_CHANGE) -> FrictionRevision:
    """Every number and verdict of the friction scenarios before the revision and now.

    Parameters
    ----------
    before : dict
        ``book/data/friction_rk4x80_numbers.json`` as loaded: ``{"numbers": {scenario key:
        [numbers of each seed]}}``, written by ``scripts/friction_integrator_before.py``.
    numbers : dict
        The present numbers, ``{scenario key: [numbers of each seed]}``, as
        :func:`~flexexo.reproduction.reproduce.load_or_run` returns them.
    matrix : flexexo.reproduction.matrix.Matrix
        The present matrix.
    big_change : float
        The relative change counted as large, positive.

    Returns
    -------
    FrictionRevision
        Both sets judged by the present rules (:func:`~flexexo.reproduction.matrix.judge_all`).
    """
    if not isinstance(before, dict) or not isinstance(before.get("numbers"), dict):
        raise ValueError(f"before: expected the numbers before the revision, a dict with a dict "
                         f"'numbers', got {type(before).__name__}")
    if not big_change > 0:
        raise ValueError(f"big_change: expected a positive relative change, got {big_change!r}")
    keys = tuple(before["numbers"])
    missing = [k for k in keys if k not in numbers]
    if missing:
        raise ValueError(f"numbers: expected the present numbers of {list(keys)}, got none for {missing}")
    old = judge_all([scenario(k) for k in keys], before["numbers"]).verdict_table()
    now = matrix.verdict_table()
    per, flipped, changed, rel, big = [], [], [], [], {}
    compared = moved = 0
    for k in keys:
        m = numbers_moved(before["numbers"][k], numbers[k])
        flips = [(c, old[c][k], now[c][k]) for c in now if old[c][k] != now[c][k]]
        changed += [(k, *f) for f in flips]
        flipped += [(k, *f) for f in m["flipped"]]
        rel += list(m["relative"].values())
        for path, r in m["relative"].items():   # what moved by more than big_change: the quantity's name
            if r > big_change:
                name = path.rsplit("/", 1)[-1].split("[")[0]
                big[name] = big.get(name, 0) + 1
        compared += m["compared"]
        moved += m["moved"]
        r = np.array(list(m["relative"].values()) or [0.0])
        per.append({"key": k, "seeds": len(before["numbers"][k]), "compared": m["compared"],
                    "moved": m["moved"], "median": float(np.median(r)), "big": int((r > big_change).sum()),
                    "flipped": len(m["flipped"]), "verdicts": len(flips)})
    return FrictionRevision(keys, tuple(per), tuple(flipped), tuple(changed), tuple(rel), big,
                            compared, moved, float(big_change))


def revision_figure(revision: FrictionRevision):
    """The first run whose outcome changed (or, if none did, Case 4's ISTSMC run of the first
    friction scenario, seed 0), rerun under both integrations: its joint angles [deg].

    Parameters
    ----------
    revision : FrictionRevision

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    if revision.flipped:
        key, path, _, _ = revision.flipped[0]
        seed, case, name = int(path.split("]")[0][1:]), path.split("/")[1], path.split("/")[2]
    else:
        key, seed, case, name = revision.keys[0], 0, "case4", "ISTSMC"
    a = scenario(key).assumptions
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.2), sharex=True)
    for label, assumptions in (("80 classical steps", a.replace(integrator="rk4")),
                               ("9 eighth-order steps (now)", a)):
        run = run_case(case, assumptions, seed)[name]
        for j, ax in enumerate(axes):
            ax.plot(run.t, np.degrees(run.q[:, j]), label=f"{label}: {run.status}")
    for j, ax in enumerate(axes):
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"q{j + 1} [deg]")
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{scenario(key).label}, seed {seed}, {case}, {name}")
    fig.tight_layout()
    return fig
