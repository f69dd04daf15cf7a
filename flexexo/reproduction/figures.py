"""The reproduction's figures and downloads: saved runs, case figures, the paper beside them.

:func:`case_figure` draws a case's runs from a reproduction's folder
(:func:`load_runs`) with the paper's printed marks (:func:`paper_marks`);
:func:`download_bundle` zips the runs and figures a page offers for download.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from flexexo.reproduction.claims import CLAIMS
from flexexo.reproduction.matrix import md_cell
from flexexo.reproduction.rules import COMMON_RULES, RULES, VERDICT_LABELS, fmt
from flexexo.reproduction.cases import CASES
from flexexo.reproduction.scenarios import SCENARIOS, scenario

__all__ = ["load_runs", "paper_marks", "measure_marks", "FIGURE_WIDTH", "case_figure", "paper_vs_measured_figure", "download_bundle"]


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
        :data:`flexexo.reproduction.cases.FAULT_TIME` and :data:`flexexo.paper.CASE4_REVERSALS_PRINTED`.
    """
    from flexexo.paper import CASE4_REVERSALS_PRINTED
    from flexexo.reproduction.cases import FAULT_TIME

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


def measure_marks(case: str, key: str, joint: int = 1) -> list:
    """The bands the verdicts measure with, as :func:`flexexo.sim.plots.plot_runs` takes them.

    Parameters
    ----------
    case : {"case1", "case2", "case3", "case4"}
    key : str
        Scenario key (its tracking band and Case 1's step).
    joint : {0, 1}

    Returns
    -------
    list of (panel, axis, value, label)
        Cases 1 and 4: the tracking band on the error panel (``Assumptions.track_band``
        of the step or of the joint's amplitude in
        :func:`flexexo.reproduction.scenarios.sine_reference`),
        within which the time to track is counted; Case 3: the window of its measures,
        :data:`flexexo.reproduction.cases.CASE3_WINDOW`. Case 2 has none (its
        recovery band is each run's own).
    """
    from flexexo.reproduction.cases import CASE3_WINDOW
    from flexexo.reproduction.scenarios import sine_reference

    a = scenario(key).assumptions
    if case in ("case1", "case4"):
        sine = sine_reference()
        amplitude = abs((sine.joint1, sine.joint2)[joint].amplitude)
        size = a.step_deg if case == "case1" else math.degrees(amplitude)
        band = a.track_band * size
        what = "the step" if case == "case1" else "the amplitude"
        size_text = f", ±{fmt(band)}°" if case == "case1" else ""  # Case 4's differs per joint
        return [(1, "y-span", (-band, band),
                 f"tracking band (±{a.track_band:.0%} of {what}{size_text})")]
    if case == "case3":
        return [("all", "t-span", CASE3_WINDOW,
                 f"window of the measures ({CASE3_WINDOW[0]:g}–{CASE3_WINDOW[1]:g} s)")]
    return []


#: The width of a case figure [in]: it fills the text column, whose width it is scaled to.
FIGURE_WIDTH = 7.5


def case_figure(out_dir, case: str, key: str, joints=(1,), runs=None, marks=None,
                torque_range: float | None = None):
    """Figure: one case under one scenario (seed 0): angle, error and torque of each joint.

    Three stacked panels per joint, in the paper's layout, a column per joint;
    one legend below, for the runs (a run that stopped: when, and a cross where)
    and the marks.

    Parameters
    ----------
    out_dir : path-like
        Output folder of :func:`flexexo.reproduction.reproduce.run_all`, read with
        :func:`load_runs`.
    case : {"case1", "case2", "case3", "case4"}
    key : str
        Scenario key.
    joints : sequence of {0, 1}
        Joint indices, one column each (0 for joint 1); joint 2 by default.
    runs : collection of str, optional
        Names of the runs to draw; all of the case's runs by default.
    marks : sequence, optional
        Reference lines and bands (see :func:`flexexo.sim.plots.plot_runs`), the same in
        every column; by default the paper's values (:func:`paper_marks`, Case 1's step
        from the scenario) and the verdicts' bands (:func:`measure_marks`), per joint.
    torque_range : float, optional
        The bound of the torque axes [N·m] where the runs have no torque limit;
        by default the assumed drive's peak,
        :data:`flexexo.reproduction.assumptions.TORQUE_LIMIT`.

    Returns
    -------
    matplotlib.figure.Figure
        :data:`FIGURE_WIDTH` wide; the angle and error axes within the joint range of
        the loss criterion (±180°), the torque axes within ``torque_range`` or the
        runs' own limit (:func:`flexexo.sim.plots.panel_ranges`).
    """
    import matplotlib.pyplot as plt

    from flexexo.reproduction.assumptions import TORQUE_LIMIT
    from flexexo.sim.plots import plot_runs

    joints = list(joints)
    rs = load_runs(out_dir, key, case)
    if runs is not None:
        rs = {n: r for n, r in rs.items() if n in runs}
    fig, axes = plt.subplots(3, len(joints), figsize=(FIGURE_WIDTH, 6.4 if len(joints) == 1 else 7.0),
                             sharex=True, squeeze=False)
    legend = None
    for col, joint in enumerate(joints):
        mk = (list(marks) if marks is not None else
              paper_marks(case, joint, scenario(key).assumptions.step_deg) + measure_marks(case, key, joint))
        plot_runs(list(rs.values()), list(rs), joint=joint, ax=axes[:, col], marks=mk,
                  torque_range=TORQUE_LIMIT if torque_range is None else torque_range)
        leg = axes[0, col].get_legend()
        if legend is None:
            legend = (list(leg.legend_handles), [t.get_text() for t in leg.get_texts()])
        leg.remove()
        if len(joints) > 1:
            axes[0, col].set_title(f"joint {joint + 1}", fontsize=10)
    fig.suptitle(scenario(key).label, fontsize=11)
    rows = math.ceil(len(legend[0]) / 2)
    bottom = (0.3 * rows + 0.15) / fig.get_figheight()  # the legend's rows, 0.3 in each
    fig.tight_layout(rect=(0, bottom, 1, 1))
    fig.legend(*legend, loc="upper center", bbox_to_anchor=(0.5, bottom), ncol=2, fontsize=9,
               frameon=False)
    return fig


def paper_vs_measured_figure(matrix, columns=("designed", "fast-surface")):
    """The paper's numbers beside the measured ones, for every claim that states a number.

    Parameters
    ----------
    matrix : flexexo.reproduction.matrix.Matrix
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


