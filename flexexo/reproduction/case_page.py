"""A case's chapter of the book: its claims, conclusion, figures, downloads and numbers, by one object.

Each case chapter (``notebooks/11_case1`` … ``14_case4``) is its prose and a
few calls on :func:`case_page`'s :class:`CasePage`: :meth:`CasePage.summary`
shows the claims on the base rung, why each verdict, and a conclusion written
from them (:mod:`flexexo.reproduction.case_summary`); :meth:`CasePage.figures`
glues the chapter's figures, one per scenario, and the texts its captions use;
:meth:`CasePage.downloads`, :meth:`CasePage.numbers_table` and
:meth:`CasePage.verdicts` display the rest. What each chapter shows is
:data:`CASE_PAGES`; the reproduction is the book's
(:func:`flexexo.reproduction.reproduce.book_reproduction`). The download bundle
is written under the book's ``_build`` (:data:`DOWNLOADS`), never beside the
chapter: running a chapter writes nothing under the repository's tracked folders.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexexo.paper import TABLE2
from flexexo.reproduction.case_summary import claim_rows, claim_table, conclusion, legend
from flexexo.reproduction.cases import CASE3_LAMBDAS, CASE3_WINDOW, FAULT_TIME, fault_perturbation
from flexexo.reproduction.claims import claim
from flexexo.reproduction.figures import case_figure, download_bundle, load_runs
from flexexo.reproduction.matrix import md_cell
from flexexo.reproduction.reproduce import BOOK_REPRODUCTION, book_reproduction, load_or_run
from flexexo.reproduction.rules import fmt
from flexexo.reproduction.scenarios import AS_DESIGNED, LADDER, scenario
from flexexo.reproduction.assumptions import TORQUE_LIMIT
from flexexo.reproduction.tables import joint_numbers_table, numbers_table, verdicts_table
from flexexo.sim.loss import DEFAULT_LOSS

__all__ = ["FigureSpec", "PageSpec", "CASE_PAGES", "CasePage", "case_page", "lambda_table",
           "fault_budget", "caption_texts", "DOWNLOADS", "STEP_PROBE_FIGURE"]

#: Where the download bundles are written, relative to the book's root: beside the
#: reproduction, under ``_build``, which is not tracked.
DOWNLOADS = BOOK_REPRODUCTION.parent / "downloads"


@dataclass(frozen=True)
class FigureSpec:
    """One figure of a case's chapter.

    Attributes
    ----------
    glue : str
        The name it is glued under (the chapter's ``{glue:figure}``).
    key : str
        Its scenario's key (seed 0).
    joints : tuple of int
        Joint indices, a column each (0 for joint 1).
    png : str
        Its file name in the download bundle.
    """

    glue: str
    key: str
    joints: tuple = (1,)
    png: str = ""


@dataclass(frozen=True)
class PageSpec:
    """What one case's chapter shows.

    Attributes
    ----------
    case : str
        ``"case1"`` … ``"case4"``.
    claims : str
        The claims' ``case`` ("1" … "4") whose verdicts the chapter shows.
    figures : tuple of FigureSpec
        Its figures, one per scenario, in the order of the page.
    number_keys : tuple of str
        Scenario keys of the numbers table beyond the ladder's rungs.
    fields : tuple of (str, str, str)
        The numbers table's columns, ``(heading, attribute of the case's run
        entry, unit)``; empty for Case 3, whose table is :func:`lambda_table`.
    verdict_keys : tuple of str
        Scenario keys of the second verdict table (the case's readings), beyond the ladder's.
    joint_fields : tuple of (str, str, str)
        Columns shown per joint, one row a joint (Case 4), as ``fields``.
    """

    case: str
    claims: str
    figures: tuple
    number_keys: tuple = ()
    fields: tuple = ()
    verdict_keys: tuple = ()
    joint_fields: tuple = ()

    @property
    def figure_keys(self) -> tuple:
        """The scenario keys of the figures (and of the download bundle), each once."""
        return tuple(dict.fromkeys(f.key for f in self.figures))

    @property
    def glue_names(self) -> tuple:
        """Every name :meth:`CasePage.figures` glues: the figures' and the captions' texts."""
        return tuple(f.glue for f in self.figures) + tuple(caption_texts(self.case))


#: The glue name of Case 1's step-probe figure (:meth:`CasePage.step_probe_figure`).
STEP_PROBE_FIGURE = "case1_sliding"


def _figs(case: str, keys, joints=(1,)) -> tuple:
    return tuple(FigureSpec(f"{case}_{k.replace('-', '_')}", k, joints, f"{case}_{k}.png") for k in keys)


#: Each case chapter's content.
CASE_PAGES = {
    "case1": PageSpec("case1", "1", _figs("case1", ("designed", "friction", "parametric")),
                      ("c1-step10", "c1-smooth"),
                      (("overshoot", "overshoot_pct", "%"), ("time to track", "time_to_track_s", "s")),
                      ("c1-step10", "c1-smooth", "first-baseline")),
    "case2": PageSpec("case2", "2", _figs("case2", ("designed", "c2-additive", "friction")),
                      ("c2-additive", "c2-step"),
                      (("stable before the fault", "stable_before_fault", ""),
                       ("recovery band", "band_deg", "°"), ("recovery", "recovery_s", "s")),
                      ("c2-additive", "c2-step", "first-baseline")),
    "case3": PageSpec("case3", "3", _figs("case3", ("designed", "sensing", "parametric")),
                      ("c3-step",), (), ("c3-step", "first-baseline")),
    "case4": PageSpec("case4", "4", _figs("case4", ("designed", "sensing", "parametric"), (0, 1)),
                      (), (("time to track", "time_to_track_s", "s"),),
                      ("first-baseline",),
                      (("RMS error", "rmse_deg", "°"), ("steady error", "steady_error_deg", "°"),
                       ("reversal error", "reversal_error_deg", "°"),
                       ("flat top", "flat_top_s", "s"),
                       ("peak torque", "peak_torque_Nm", "N·m"),
                       ("chattering", "chattering_Nm_per_s", "N·m/s"))),
}


def caption_texts(case: str) -> dict:
    """The texts a case chapter's captions and prose glue, computed from the constants.

    Parameters
    ----------
    case : str
        ``"case1"`` … ``"case4"``.

    Returns
    -------
    dict
        ``joint_range``: the loss criterion's joint range, the angle and error axes'
        bound (``"±180°"``); ``torque_range``: the torque axes' bound, the assumed drive's
        peak (``"±30 N·m"``); for Case 3 also ``c3_window``, the window of its measures
        (:data:`flexexo.reproduction.cases.CASE3_WINDOW`, ``"5–20 s"``), and ``c3_lambdas``,
        the values of λ in the order its table gives them
        (:data:`flexexo.reproduction.cases.CASE3_LAMBDAS`).
    """
    out = {"joint_range": f"±{math.degrees(DEFAULT_LOSS.joint_range):.0f}°",
           "torque_range": f"±{TORQUE_LIMIT:g} N·m"}
    if case == "case3":
        out["c3_window"] = f"{CASE3_WINDOW[0]:g}–{CASE3_WINDOW[1]:g} s"
        out["c3_lambdas"] = ", ".join(f"{x:g}".replace("-", "−") for x in CASE3_LAMBDAS)
    return out


def lambda_table(numbers: dict, keys) -> str:
    """Markdown: Case 3's chattering and RMS error, one row per scenario and λ (seed 0).

    Parameters
    ----------
    numbers : dict
        ``{scenario key: [SeedNumbers of each seed]}``.
    keys : sequence of str
        Scenario keys.

    Returns
    -------
    str
        Per scenario and λ of :data:`flexexo.reproduction.cases.CASE3_LAMBDAS`, in order,
        the chattering [N·m/s] and the RMS of e2 [°] over
        :data:`flexexo.reproduction.cases.CASE3_WINDOW`; a scenario where no λ has them (its
        runs stopped before the window) has one row, saying how and when the first stopped.
    """
    rows = []
    for k in keys:
        n = numbers[k][0].case3
        label = md_cell(scenario(k).label)
        if all(math.isnan(x) for x in n.rmse_deg):
            st = n.istsmc
            rows.append(f"| {label} | every λ | {st.status} at t = {fmt(st.t_end, 3)} s (the first) | — |")
            continue
        for i, (lam, ch, e) in enumerate(zip(n.lambdas, n.chattering_Nm_per_s, n.rmse_deg)):
            rows.append(f"| {label if i == 0 else ''} | {lam:g} | {fmt(ch)} | {fmt(e)} |")
    return "| scenario | λ | chattering [N·m/s] | RMS of e2 [°] |\n|---|---|---|---|\n" + "\n".join(rows)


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
    """One case's chapter: claims, conclusion, figures, downloads and numbers from the book's
    reproduction.

    Parameters
    ----------
    case : str
        A key of :data:`CASE_PAGES`.
    out_dir : path-like, optional
        The reproduction's folder; by default the book's
        (:func:`flexexo.reproduction.reproduce.book_reproduction`), run
        there first if it is missing or stale
        (:func:`flexexo.reproduction.reproduce.load_or_run`).
    downloads : path-like, optional
        The folder the download bundle is written to; by default :data:`DOWNLOADS`
        under the book's root (the folder of ``_toc.yml`` from the current one up).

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

    def __init__(self, case: str, out_dir=None, downloads=None):
        if case not in CASE_PAGES:
            raise ValueError(f"case: expected one of {list(CASE_PAGES)}, got {case!r}")
        self.spec = CASE_PAGES[case]
        self.out_dir = Path(book_reproduction() if out_dir is None else out_dir)
        self.matrix, self.numbers = load_or_run(self.out_dir)
        self._downloads = None if downloads is None else Path(downloads)
        self._bundle = None

    @property
    def rungs(self) -> list:
        """The ladder's scenario keys, in order."""
        return [s.key for s in LADDER]

    @property
    def downloads_folder(self) -> Path:
        """Where the bundle goes: the ``downloads`` given, else :data:`DOWNLOADS` under the book's root."""
        if self._downloads is not None:
            return self._downloads
        return book_reproduction().parent.parent / DOWNLOADS

    def summary_markdown(self) -> str:
        """The chapter's first lines: the claims on the base rung, the conclusion, the legend.

        Returns
        -------
        str
            Markdown: :func:`flexexo.reproduction.case_summary.claim_table` of the case's
            claims, :func:`~flexexo.reproduction.case_summary.conclusion`, and the
            :func:`~flexexo.reproduction.case_summary.legend` of every table of the chapter.
        """
        table = claim_table(claim_rows(self.matrix, self.numbers, self.spec.claims))
        tables = [table, self.numbers_markdown(), self.verdicts_markdown()]
        return (f"{table}\n\n{legend(tables)}\n\n**Conclusion.** "
                f"{conclusion(self.matrix, self.numbers, self.spec.claims)}")

    def make_figures(self) -> dict:
        """The chapter's figures, by glue name, and its download bundle (``self.bundle``).

        Returns
        -------
        dict
            ``{glue name: matplotlib Figure}``, one per :class:`FigureSpec`; the bundle,
            ``<case>.zip`` in :attr:`downloads_folder`, holds the runs shown and these
            figures as PNG.
        """
        s = self.spec
        figs = {f.glue: case_figure(self.out_dir, s.case, f.key, joints=f.joints) for f in s.figures}
        self._bundle = download_bundle(self.out_dir, s.case, list(s.figure_keys), self.downloads_folder,
                                       {f.png: figs[f.glue] for f in s.figures})
        return figs

    def figures(self) -> None:
        """Glue the chapter's figures under their names (:data:`CASE_PAGES`), and the texts of
        their captions (:func:`caption_texts`); write its bundle.

        The figures are also displayed, so that the notebook shows them when it is run in
        Jupyter; the book shows each once, where its text places it, because the chapter's
        cell that calls this is tagged ``remove-output``.
        """
        import matplotlib.pyplot as plt
        from myst_nb import glue

        for name, fig in self.make_figures().items():
            glue(name, fig, display=True)
            plt.close(fig)
        for name, text in caption_texts(self.spec.case).items():
            glue(name, text, display=False)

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
            Markdown with a MyST ``{download}`` role to the bundle: from the book's root
            (``/_build/downloads/…``) where the bundle lies under it, else relative to the
            current folder.
        """
        bundle = self.bundle.resolve()
        try:
            root = book_reproduction().parent.parent
            target = "/" + bundle.relative_to(root).as_posix()
        except (FileNotFoundError, ValueError):
            target = Path(os.path.relpath(bundle, Path.cwd())).as_posix()
        return (f"Download the runs shown (NPZ and CSV, one folder per scenario) and the "
                f"figures: {{download}}`{bundle.name} <{target}>`.")

    def numbers_markdown(self) -> str:
        """The chapter's table of measured numbers (seed 0).

        Returns
        -------
        str
            Markdown: :func:`flexexo.reproduction.tables.numbers_table` of the spec's
            fields, for Case 4 :func:`flexexo.reproduction.tables.joint_numbers_table`
            (one row per run and joint), for Case 3 :func:`lambda_table`.
        """
        keys = self.rungs + list(self.spec.number_keys)
        fields = {head: (attr, unit) for head, attr, unit in self.spec.fields}
        if self.spec.joint_fields:
            return joint_numbers_table(self.numbers, self.spec.case, keys, fields,
                                       {h: (a, u) for h, a, u in self.spec.joint_fields})
        if not self.spec.fields:
            return lambda_table(self.numbers, keys)
        return numbers_table(self.numbers, self.spec.case, keys, fields)

    def verdicts_markdown(self) -> str:
        """The chapter's verdict tables: on the ladder's rungs, then under the case's readings.

        Returns
        -------
        str
            Markdown: two :func:`flexexo.reproduction.tables.verdicts_table`, each few
            enough columns to fit the text column.
        """
        ladder = verdicts_table(self.matrix, self.spec.claims, self.rungs)
        other = verdicts_table(self.matrix, self.spec.claims, self.spec.verdict_keys)
        return f"On the ladder's rungs:\n\n{ladder}\n\nUnder the case's readings:\n\n{other}"

    def summary(self) -> None:
        """Display :meth:`summary_markdown`."""
        _show(self.summary_markdown())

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

    def _step_probe_rung(self):
        if self.spec.case != "case1":
            raise ValueError(f"case: expected 'case1' for the step probe, got {self.spec.case!r}")
        from flexexo.reproduction.scenarios import scenario

        return scenario("designed").assumptions

    def step_probe(self) -> None:
        """Case 1: display :mod:`~flexexo.reproduction.step_probe`'s table on the base rung and
        what it shows, in words.

        Raises
        ------
        ValueError
            If this is not Case 1's page.
        """
        from flexexo.reproduction import step_probe

        base = self._step_probe_rung()
        rows = step_probe.step_probe(base)
        _show(step_probe.probe_markdown(rows, base.track_band) + "\n\n"
              + step_probe.probe_summary(rows, base))

    def step_probe_figure(self, name: str = STEP_PROBE_FIGURE) -> None:
        """Case 1: glue (and display) :func:`~flexexo.reproduction.step_probe.plot_sliding`
        on the base rung under ``name``.

        Parameters
        ----------
        name : str
            The glue name the chapter's ``{glue:figure}`` uses.

        Raises
        ------
        ValueError
            If this is not Case 1's page.
        """
        import matplotlib.pyplot as plt
        from myst_nb import glue

        from flexexo.reproduction import step_probe

        fig = step_probe.plot_sliding(self._step_probe_rung())
        glue(name, fig, display=True)
        plt.close(fig)


def _show(markdown: str) -> None:
    from IPython.display import Markdown, display

    display(Markdown(markdown))


def case_page(case: str, out_dir=None, downloads=None) -> CasePage:
    """The chapter of one case (:class:`CasePage`), from the book's reproduction by default.

    Parameters
    ----------
    case : str
        ``"case1"`` … ``"case4"``.
    out_dir : path-like, optional
        The reproduction's folder; by default
        :func:`flexexo.reproduction.reproduce.book_reproduction`.
    downloads : path-like, optional
        Where the download bundle is written; by default :data:`DOWNLOADS` under the
        book's root.

    Returns
    -------
    CasePage
    """
    return CasePage(case, out_dir, downloads)
