"""Figures of simulation results, in the paper's three panels."""
from __future__ import annotations

import numpy as np

from flexexo.sim.loss import DEFAULT_LOSS


def plot_runs(results, labels, joint: int = 1, ax=None, title: str | None = None, marks=(),
              marks_in_legend: bool = True):
    """Trajectory, error and torque of one joint for several runs.

    Parameters
    ----------
    results : sequence of SimulationResult
        The runs, at least one; the reference is drawn from the longest.
    labels : sequence of str
        Legend entry of each run, in the order of ``results``.
    joint : {0, 1}
        Joint index (0 for joint 1).
    ax : array of 3 matplotlib Axes, optional
        Panels for the angle [deg], the error [deg] and the torque [N·m];
        a new 7 × 7 in figure with three stacked panels by default.
    title : str, optional
        Title of the top panel.
    marks : sequence of (panel, axis, value, label)
        Reference lines, the paper's values: ``panel`` 0, 1, 2 (angle, error,
        torque) or ``"all"``; ``axis`` ``"t"`` for a vertical line at the time
        ``value`` [s] or ``"y"`` for a horizontal line at ``value`` in the
        panel's unit [deg or N·m]; ``label`` goes to the legend.
    marks_in_legend : bool
        List the marks in the top panel's legend (False: the caller lists them,
        e.g. once for a figure of several columns, :func:`mark_handles`).

    Returns
    -------
    matplotlib.figure.Figure
        The figure holding ``ax``.

    Raises
    ------
    ValueError
        If ``results`` is empty (there is no reference to draw), ``labels``
        does not hold one label per run, or ``joint`` is not 0 or 1; checked
        before any figure is made.

    Notes
    -----
    A run that was lost or diverged is drawn up to the sample before it
    stopped, marked there with a cross, and its label says which and when; when some runs completed, the
    axes are scaled to those runs. The angle and error axes never reach beyond
    ±180°, the joint range of :class:`flexexo.sim.loss.LossCriterion`: past it the
    arm has turned over, and a run's numbers there only hide the others.
    """
    import matplotlib.pyplot as plt

    results, labels = list(results), list(labels)
    if not results:
        raise ValueError("results: expected at least one SimulationResult, got none")
    if len(labels) != len(results):
        raise ValueError(f"labels: expected one label per run ({len(results)}), got {len(labels)}")
    if joint not in (0, 1):
        raise ValueError(f"joint: expected 0 or 1, got {joint!r}")
    if ax is None:
        fig, ax = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    else:
        fig = ax[0].figure
    deg = np.degrees
    longest = max(results, key=lambda r: r.t.size)  # a diverged run stops early
    ax[0].plot(longest.t, deg(longest.q_ref[:, joint]), "k--", lw=1, label="reference")
    for i, (res, label) in enumerate(zip(results, labels)):
        name = label if res.ok else f"{label} ({res.status} at {res.stopped_at:.2f} s)"
        series = (deg(res.q[:, joint]), deg(res.error[:, joint]), res.tau[:, joint])
        for a, y in zip(ax, series):
            a.plot(res.t, y, color=f"C{i}", label=name)
            if not res.ok and len(res.t):  # where it stopped, clipped into the panel's range
                a.plot(res.t[-1], y[-1], "x", color=f"C{i}", ms=7, mew=2, clip_on=True)
    ok = [r for r in results if r.ok]
    if ok and len(ok) < len(results):
        # Scale to the runs that completed: a diverged run would flatten them to a line.
        for a, get in ((ax[0], lambda r: np.r_[deg(r.q[:, joint]), deg(r.q_ref[:, joint])]),
                       (ax[1], lambda r: deg(r.error[:, joint])), (ax[2], lambda r: r.tau[:, joint])):
            vals = np.concatenate([get(r) for r in ok])
            lo, hi = float(vals.min()), float(vals.max())
            pad = 0.1 * (hi - lo) if hi > lo else max(1.0, abs(hi)) * 0.1
            a.set_ylim(lo - pad, hi + pad)
    for a in (ax[0], ax[1]):
        lo, hi = a.get_ylim()
        a.set_ylim(max(lo, -_RANGE_DEG), min(hi, _RANGE_DEG))
    for k, (panel, axis, value, label) in enumerate(marks):
        style = {**_mark_style(k), "label": label if marks_in_legend else None}
        for j in ((0, 1, 2) if panel == "all" else (panel,)):
            (ax[j].axvline if axis == "t" else ax[j].axhline)(value, **style)
            style["label"] = None  # one legend entry per mark
    ax[0].set_ylabel(f"$q_{joint + 1}$ [deg]")
    ax[1].set_ylabel(f"$e_{joint + 1}$ [deg]")
    ax[2].set_ylabel(rf"$\tau_{joint + 1}$ [N·m]")
    ax[2].set_xlabel("t [s]")
    ax[0].legend(fontsize=8)
    if title:
        ax[0].set_title(title)
    fig.tight_layout()
    return fig


def _mark_style(k: int) -> dict:
    """The line style of the ``k``-th mark: grey, a dash of its own."""
    return dict(color="0.35", lw=1, ls=(0, (4, 2 + 2 * k)))


def mark_handles(marks) -> tuple:
    """Legend handles and labels for ``marks`` (as :func:`plot_runs` takes them).

    Parameters
    ----------
    marks : sequence of (panel, axis, value, label)

    Returns
    -------
    (list of matplotlib.lines.Line2D, list of str)
        One proxy line per labelled mark, in the style :func:`plot_runs` draws it.
    """
    from matplotlib.lines import Line2D

    pairs = [(Line2D([], [], **_mark_style(k)), m[3]) for k, m in enumerate(marks) if m[3]]
    return [h for h, _ in pairs], [lab for _, lab in pairs]


#: The angle and error axes stop at the loss criterion's joint range [deg].
_RANGE_DEG = float(np.degrees(DEFAULT_LOSS.joint_range))
