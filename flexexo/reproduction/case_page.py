"""A case's chapter of the book: its figures, downloads, numbers and verdicts, by one object.

Each case chapter (``notebooks/11_case1`` … ``14_case4``) is its prose and a
few calls on :func:`case_page`'s :class:`CasePage`: :meth:`CasePage.figures`
glues the chapter's figures under the names its prose shows, and
:meth:`CasePage.downloads`, :meth:`CasePage.numbers_table` and
:meth:`CasePage.verdicts` display the rest. What each chapter shows, its
columns and its numbers, is :data:`CASE_PAGES`; the reproduction is the
book's (:func:`flexexo.reproduction.reproduce.book_reproduction`).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexexo.paper import TABLE2
from flexexo.reproduction.cases import FAULT_TIME, fault_perturbation
from flexexo.reproduction.claims import claim
from flexexo.reproduction.figures import case_figure, download_bundle, load_runs
from flexexo.reproduction.matrix import md_cell
from flexexo.reproduction.reproduce import book_reproduction, load_or_run
from flexexo.reproduction.rules import fmt
from flexexo.reproduction.scenarios import AS_DESIGNED, LADDER, scenario
from flexexo.reproduction.tables import claims_table, numbers_table

__all__ = ["PageSpec", "CASE_PAGES", "CasePage", "case_page", "lambda_table", "fault_budget",
           "DOWNLOADS"]

#: The folder, beside the chapter, that its download bundle is written to.
DOWNLOADS = "downloads"


@dataclass(frozen=True)
class PageSpec:
    """What one case's chapter shows.

    Attributes
    ----------
    case : str
        ``"case1"`` … ``"case4"``.
    claims : str
        The claims' ``case`` ("1" … "4") whose verdicts the chapter shows.
    figure_keys : tuple of str
        Scenario keys of the figure's columns (seed 0).
    figures : tuple of (str, int, str)
        Per figure, ``(glue name, joint index, PNG file name in the bundle)``.
    number_keys : tuple of str
        Scenario keys of the numbers table beyond the ladder's rungs.
    fields : tuple of (str, str, str)
        The numbers table's columns, ``(heading, attribute of the case's run
        entry, unit)``; empty for Case 3, whose table is :func:`lambda_table`.
    verdict_keys : tuple of str
        Scenario keys of the verdict table beyond the ladder's rungs.
    """

    case: str
    claims: str
    figure_keys: tuple
    figures: tuple
    number_keys: tuple = ()
    fields: tuple = ()
    verdict_keys: tuple = ()


#: Each case chapter's content.
CASE_PAGES = {
    "case1": PageSpec("case1", "1", ("designed", "friction", "parametric"),
                      (("case1_fig", 1, "case1_joint2.png"),), ("c1-step10", "c1-smooth"),
                      (("overshoot", "overshoot_pct", "%"), ("time to track", "time_to_track_s", "s")),
                      ("c1-step10", "c1-smooth", "first-baseline")),
    "case2": PageSpec("case2", "2", ("designed", "c2-additive", "friction"),
                      (("case2_fig", 1, "case2_joint2.png"),), ("c2-additive", "c2-step"),
                      (("stable before the fault", "stable_before_fault", ""),
                       ("recovery band", "band_deg", "°"), ("recovery", "recovery_s", "s")),
                      ("c2-additive", "c2-step", "first-baseline")),
    "case3": PageSpec("case3", "3", ("designed", "sensing", "parametric"),
                      (("case3_fig", 1, "case3_joint2.png"),), ("c3-step",), (),
                      ("c3-step", "first-baseline")),
    "case4": PageSpec("case4", "4", ("designed", "sensing", "parametric"),
                      (("case4_fig1", 0, "case4_joint1.png"), ("case4_fig2", 1, "case4_joint2.png")),
                      (), (("time to track", "time_to_track_s", "s"),
                           ("RMS error (j1, j2)", "rmse_deg", "°"),
                           ("steady error (j1, j2)", "steady_error_deg", "°"),
                           ("reversal error (j1, j2)", "reversal_error_deg", "°"),
                           ("peak torque (j1, j2)", "peak_torque_Nm", "N·m"),
                           ("chattering (j1, j2)", "chattering_Nm_per_s", "N·m/s")),
                      ("first-baseline",)),
}


def lambda_table(numbers: dict, keys) -> str:
    """Markdown: Case 3's chattering and RMS error per λ, one row per scenario (seed 0).

    Parameters
    ----------
    numbers : dict
        ``{scenario key: [SeedNumbers of each seed]}``.
    keys : sequence of str
        Scenario keys.

    Returns
    -------
    str
        Per scenario, the chattering [N·m/s] and the RMS of e2 [°] for each λ
        of :data:`flexexo.reproduction.cases.CASE3_LAMBDAS`, in order.
    """
    rows = []
    for k in keys:
        n = numbers[k][0].case3
        rows.append(f"| {md_cell(scenario(k).label)} | "
                    + ", ".join(fmt(x) for x in n.chattering_Nm_per_s) + " | "
                    + ", ".join(fmt(x) for x in n.rmse_deg) + " |")
    return "| scenario | chattering [N·m/s] | RMS of e2 [°] |\n|---|---|---|\n" + "\n".join(rows)


def _span(lo: float, hi: float) -> str:
    return fmt(lo, 2) if fmt(lo, 2) == fmt(hi, 2) else f"{fmt(lo, 2)} to {fmt(hi, 2)}"


def fault_budget(out_dir) -> tuple:
    """What Case 2's fault asks of the sliding-mode laws, as designed, and what Table 2 gives.

    From the *as designed* runs in the second before the fault, had the fault
    acted then: the largest perturbation of ṡ per joint and its rate
    (:func:`flexexo.reproduction.cases.fault_perturbation`), under both
    readings; then, for the gain reading and Table 2's gains, how long z
    (whose rate is ``k2·|s|^(1+2λ)``) needs to catch up for STSMC, and how
    large ``|s|`` (and the joint error it means) would have to be for ISTSMC
    to recover within the paper's time.

    Parameters
    ----------
    out_dir : path-like
        The reproduction's folder.

    Returns
    -------
    (str, dict)
        The Markdown table (controller, reading, largest perturbation
        [rad/s⁴] and its largest rate [rad/s⁵] per joint) and the texts the
        chapter glues, by name: ``c2_delta`` [rad/s⁴], ``c2_k1``, ``c2_k2``,
        ``c2_rec_st``, ``c2_rec_ist`` [s] (the paper's), ``c2_t_st`` [s],
        ``c2_s_need`` [rad/s³], ``c2_e_need`` [°], ``c2_exp``.
    """
    a = AS_DESIGNED
    rows, deltas = [], {}
    for name in ("STSMC", "ISTSMC"):
        run = load_runs(out_dir, "designed", "case2")[name]
        pre = (run.t >= FAULT_TIME - 1.0) & (run.t < FAULT_TIME)
        for reading in ("gain", "additive"):
            d = fault_perturbation(run, a.model(), reading)[pre]
            rate = np.abs(np.diff(d, axis=0)).max(axis=0) / a.Ts
            deltas[(name, reading)] = np.abs(d[:, 1]).max()   # the faulted joint's term
            rows.append(f"| {name} | {reading} | {fmt(np.abs(d[:, 0]).max())}, "
                        f"{fmt(np.abs(d[:, 1]).max())} | {fmt(rate[0])}, {fmt(rate[1])} |")
    table = ("| controller | reading | largest perturbation of ṡ (joint 1, joint 2) [rad/s⁴] "
             "| its largest rate [rad/s⁵] |\n|---|---|---|---|\n" + "\n".join(rows))
    # What absorbing the faulted joint's term takes from z, whose rate is k2·|s|^(1+2λ) [rad/s⁵]
    # (s in rad/s³), under the ladder's gain reading and Table 2's gains.
    recovery = {"STSMC": claim("C2-STSMC").paper, "ISTSMC": claim("C2-ISTSMC").paper}  # [s]
    st, ist = TABLE2["stsmc"], TABLE2["istsmc"]
    c1 = st["c1"]                                # the surface's static gain from s to e1 is 1/c1
    t_st = deltas[("STSMC", "gain")] / st["k2"]  # λ = −1/2: z's rate is k2 whatever s
    s_need = (deltas[("ISTSMC", "gain")] / (recovery["ISTSMC"] * ist["k2"])) ** (1 / (1 + 2 * ist["lam"]))
    glued = {"c2_delta": _span(min(deltas.values()), max(deltas.values())),
             "c2_k1": fmt(st["k1"]), "c2_rec_st": f"{recovery['STSMC']:g}",
             "c2_rec_ist": f"{recovery['ISTSMC']:g}", "c2_k2": fmt(st["k2"]),
             "c2_t_st": fmt(t_st, 2), "c2_s_need": f"{s_need:.2g}",
             "c2_e_need": f"{np.degrees(s_need / c1):.2g}",
             "c2_exp": fmt(1 / (1 + 2 * ist["lam"]), 2)}
    return table, glued


class CasePage:
    """One case's chapter: figures, downloads, numbers and verdicts from the book's reproduction.

    Parameters
    ----------
    case : str
        A key of :data:`CASE_PAGES`.
    out_dir : path-like, optional
        The reproduction's folder; by default the book's
        (:func:`flexexo.reproduction.reproduce.book_reproduction`), run
        there first if it is missing or stale
        (:func:`flexexo.reproduction.reproduce.load_or_run`).

    Attributes
    ----------
    spec : PageSpec
        What the chapter shows.
    out_dir : pathlib.Path
    matrix : Matrix
    numbers : dict
        ``{scenario key: [SeedNumbers of each seed]}``.

    Raises
    ------
    ValueError
        If ``case`` is not a key of :data:`CASE_PAGES`.
    """

    def __init__(self, case: str, out_dir=None):
        if case not in CASE_PAGES:
            raise ValueError(f"case: expected one of {list(CASE_PAGES)}, got {case!r}")
        self.spec = CASE_PAGES[case]
        self.out_dir = Path(book_reproduction() if out_dir is None else out_dir)
        self.matrix, self.numbers = load_or_run(self.out_dir)
        self._bundle = None

    @property
    def rungs(self) -> list:
        """The ladder's scenario keys, in order."""
        return [s.key for s in LADDER]

    def make_figures(self) -> dict:
        """The chapter's figures, by glue name, and its download bundle (``self.bundle``).

        Returns
        -------
        dict
            ``{glue name: matplotlib Figure}``; the bundle, ``<case>.zip`` in
            :data:`DOWNLOADS`, holds the runs shown and these figures as PNG.
        """
        s = self.spec
        figs = {glue: case_figure(self.out_dir, s.case, list(s.figure_keys), joint=joint)
                for glue, joint, _ in s.figures}
        self._bundle = download_bundle(self.out_dir, s.case, list(s.figure_keys), DOWNLOADS,
                                       {png: figs[glue] for glue, _, png in s.figures})
        return figs

    def figures(self) -> None:
        """Glue the chapter's figures under their names (:data:`CASE_PAGES`) and write its bundle.

        The figures are also displayed, so that the notebook shows them when it is run in
        Jupyter; the book shows each once, where its text places it, because the chapter's
        cell that calls this is tagged ``remove-output``.
        """
        import matplotlib.pyplot as plt
        from myst_nb import glue

        for name, fig in self.make_figures().items():
            glue(name, fig, display=True)
            plt.close(fig)

    @property
    def bundle(self) -> Path:
        """The download bundle (written by :meth:`make_figures` if not yet)."""
        if self._bundle is None:
            import matplotlib.pyplot as plt

            for fig in self.make_figures().values():
                plt.close(fig)
        return self._bundle

    def downloads_markdown(self) -> str:
        """The chapter's download link.

        Returns
        -------
        str
            Markdown with a MyST ``{download}`` role to the bundle.
        """
        name = self.bundle.name
        return (f"Download the runs shown (NPZ and CSV, one folder per scenario) and the "
                f"figures: {{download}}`{name} <{DOWNLOADS}/{name}>`.")

    def numbers_markdown(self) -> str:
        """The chapter's table of measured numbers (seed 0).

        Returns
        -------
        str
            Markdown: :func:`flexexo.reproduction.tables.numbers_table` of the
            spec's fields, or for Case 3 :func:`lambda_table`.
        """
        keys = self.rungs + list(self.spec.number_keys)
        if not self.spec.fields:
            return lambda_table(self.numbers, keys)
        return numbers_table(self.numbers, self.spec.case, keys,
                             {head: (attr, unit) for head, attr, unit in self.spec.fields})

    def verdicts_markdown(self) -> str:
        """The chapter's verdict table.

        Returns
        -------
        str
            Markdown: :func:`flexexo.reproduction.tables.claims_table` of the case's claims.
        """
        return claims_table(self.matrix, self.spec.claims, self.rungs + list(self.spec.verdict_keys))

    def downloads(self) -> None:
        """Display :meth:`downloads_markdown`."""
        _show(self.downloads_markdown())

    def numbers_table(self) -> None:
        """Display :meth:`numbers_markdown`."""
        _show(self.numbers_markdown())

    def verdicts(self) -> None:
        """Display :meth:`verdicts_markdown`."""
        _show(self.verdicts_markdown())

    def fault_budget(self) -> None:
        """Case 2: display :func:`fault_budget`'s table and glue its texts.

        Raises
        ------
        ValueError
            If this is not Case 2's page.
        """
        from myst_nb import glue

        if self.spec.case != "case2":
            raise ValueError(f"case: expected 'case2' for the fault's budget, got {self.spec.case!r}")
        table, glued = fault_budget(self.out_dir)
        _show(table)
        for name, text in glued.items():
            glue(name, text, display=False)


def _show(markdown: str) -> None:
    from IPython.display import Markdown, display

    display(Markdown(markdown))


def case_page(case: str, out_dir=None) -> CasePage:
    """The chapter of one case (:class:`CasePage`), from the book's reproduction by default.

    Parameters
    ----------
    case : str
        ``"case1"`` … ``"case4"``.
    out_dir : path-like, optional
        The reproduction's folder; by default
        :func:`flexexo.reproduction.reproduce.book_reproduction`.

    Returns
    -------
    CasePage
    """
    return CasePage(case, out_dir)
