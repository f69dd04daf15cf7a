"""Figures of simulation results, in the paper's three panels."""
from __future__ import annotations

import math

import numpy as np

from flexexo.sim.loss import DEFAULT_LOSS

__all__ = ["plot_runs", "mark_handles", "panel_ranges", "drawn_until"]

def drawn_until(res) -> int:
    """How many of a run's samples a figure draws: those before it stopped.

    Parameters
    ----------
    res : SimulationResult

    Returns
    -------
    int
        All samples of a run that completed; for a lost or diverged run, the
        samples at times before :attr:`~flexexo.sim.results.SimulationResult.stopped_at`
        (the time its loss or divergence was declared), so that nothing after
        it is drawn whatever the record holds.
    """
    if res.ok or res.stopped_at is None:
        return len(res.t)
    return int(np.searchsorted(res.t, res.stopped_at, side="left"))


def panel_ranges(results, torque_range: float | None = None) -> tuple:
    """The physical half-ranges the panels of :func:`plot_runs` never reach beyond.

    Parameters
    ----------
    results : sequence of SimulationResult
    torque_range : float, optional
        The drive's peak torque [N·m] where the runs have no finite torque
        limit of their own.

    Returns
    -------
    (float, float, float or None)
        The angle and error half-ranges [deg], the joint range of the runs'
        loss criterion (:class:`flexexo.sim.loss.LossCriterion`, ±180° by
        default): past it the arm has turned over; and the torque half-range
        [N·m]: the largest finite torque limit of the runs, else
        ``torque_range``, else None (no bound).
    """
    ranges = [r.meta["loss"]["joint_range"] for r in results if isinstance(r.meta.get("loss"), dict)]
    joint = math.degrees(max(ranges) if ranges else DEFAULT_LOSS.joint_range)
    limits = [float(v) for r in results for v in np.atleast_1d(r.meta.get("tau_max", math.inf))]
    finite = [v for v in limits if math.isfinite(v)]
    torque = max(finite) if finite else torque_range
    return joint, joint, torque


def plot_runs(results, labels, joint: int = 1, ax=None, title: str | None = None, marks=(),
              marks_in_legend: bool = True, torque_range: float | None = None,
              horizon: float | None = None):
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
        The paper's values: ``panel`` 0, 1, 2 (angle, error, torque) or
        ``"all"``; ``axis`` ``"t"`` for a vertical line at the time ``value``
        [s], ``"y"`` for a horizontal line at ``value`` in the panel's unit
        [deg or N·m], ``"t-span"`` or ``"y-span"`` for a shaded band between
        the two values of ``value``; ``label`` goes to the legend (None: no entry).
    marks_in_legend : bool
        List the marks in the top panel's legend (False: the caller lists them,
        e.g. once for a figure of several columns, :func:`mark_handles`).
    torque_range : float, optional
        The drive's peak torque [N·m] that bounds the torque axis where the
        runs have no finite limit of their own (:func:`panel_ranges`).
    horizon : float, optional
        The time axis' end [s]; by default the longest horizon the runs were
        asked for (``meta["T"]``), so that a run that stopped early is seen to.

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
    A run that was lost or diverged is drawn up to the time it stopped
    (:func:`drawn_until`), marked there with a cross (with a triangle on the
    axis' edge where its last value lies beyond the axis), and its label says
    which and when. The axes are scaled to the runs that completed and the
    reference when some did (a run that left would flatten them to a line),
    else to every run drawn; and never beyond the physical ranges of
    :func:`panel_ranges`: the joint range of the loss criterion for the angle
    and the error (±180° by default), the torque limit for the torque.
    """
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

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
    longest = max(results, key=lambda r: r.t.size)  # a lost run stops early
    end = horizon if horizon is not None else max(
        [float(r.meta["T"]) for r in results if "T" in r.meta] or [float(longest.t[-1])])
    t_ref, q_ref = _reference(longest, joint, end)
    ref_line, = ax[0].plot(t_ref, deg(q_ref), "k--", lw=1, label="reference")
    handles, names = [ref_line], ["reference"]
    drawn = []  # per run: (series of the three panels, its times, stopped)
    for i, (res, label) in enumerate(zip(results, labels)):
        n = drawn_until(res)
        t = res.t[:n]
        series = (deg(res.q[:n, joint]), deg(res.error[:n, joint]), res.tau[:n, joint])
        for a, y in zip(ax, series):  # each panel's line carries the run's label
            a.plot(t, y, color=f"C{i}", lw=1.3, label=label)
        stopped = not res.ok
        drawn.append((series, t, stopped, i))
        handles.append(Line2D([], [], color=f"C{i}", lw=1.3, marker="x" if stopped else None,
                              ms=7, mew=2))
        names.append(label if res.ok else f"{label} ({res.status} at {res.stopped_at:.2f} s)")
    caps = panel_ranges(results, torque_range)
    ok = [d for d in drawn if not d[2]]
    basis = ok if ok else drawn
    for p, a in enumerate(ax):
        vals = [s[p] for s, *_ in basis if len(s[p])]
        if p == 0 and ok:
            vals.append(deg(q_ref))
        vals = np.concatenate(vals) if vals else np.zeros(1)
        vals = vals[np.isfinite(vals)]
        lo, hi = (float(vals.min()), float(vals.max())) if vals.size else (-1.0, 1.0)
        pad = 0.1 * (hi - lo) if hi > lo else max(1.0, abs(hi)) * 0.1
        lo, hi = lo - pad, hi + pad
        if caps[p] is not None:
            lo, hi = max(lo, -caps[p]), min(hi, caps[p])
        a.set_ylim(lo, hi)
    for k, (panel, axis, value, label) in zip(_style_index(marks), marks):
        style = _mark_style(k, axis)
        for j in ((0, 1, 2) if panel == "all" else (panel,)):
            draw = {"t": ax[j].axvline, "y": ax[j].axhline, "t-span": ax[j].axvspan,
                    "y-span": ax[j].axhspan}[axis]
            draw(*np.atleast_1d(value), **style)
        if label and marks_in_legend:
            handles.append(_mark_handle(k, axis))
            names.append(label)
    for series, t, stopped, i in drawn:  # where each stopped run stopped, inside the panel
        if not (stopped and len(t)):
            continue
        for a, y in zip(ax, series):
            lo, hi = a.get_ylim()
            last = float(y[-1])
            inside = lo <= last <= hi
            a.plot(t[-1], min(max(last, lo), hi), "x" if inside else ("^" if last > hi else "v"),
                   color=f"C{i}", ms=7, mew=2, clip_on=False, zorder=5)
    ax[0].set_xlim(0.0, end)
    ax[0].set_ylabel(f"$q_{joint + 1}$ [deg]")
    ax[1].set_ylabel(f"$e_{joint + 1}$ [deg]")
    ax[2].set_ylabel(rf"$\tau_{joint + 1}$ [N·m]")
    ax[2].set_xlabel("t [s]")
    ax[0].legend(handles, names, fontsize=8)
    if title:
        ax[0].set_title(title)
    fig.tight_layout()
    return fig


def _reference(res, joint: int, end: float) -> tuple:
    """``(t, q_r)`` of one joint [s, rad] up to ``end``: from the run's recorded reference,
    continued from the reference its ``meta`` describes where the run stopped before ``end``."""
    from flexexo.sim import references

    t, q = res.t, res.q_ref[:, joint]
    desc = res.meta.get("reference")
    if not (len(t) and t[-1] < end and isinstance(desc, dict)):
        return t, q
    try:
        signals = [getattr(references, d["type"])(**{k: v for k, v in d.items() if k != "type"})
                   for d in (desc["joint1"], desc["joint2"])]
    except (KeyError, TypeError, ValueError, AttributeError):
        return t, q  # a description this version cannot rebuild: the recorded part only
    step = res.meta.get("Ts", (t[-1] - t[0]) / max(len(t) - 1, 1)) * res.meta.get("record_every", 1)
    more = np.arange(t[-1] + step, end + 0.5 * step, step)
    return np.r_[t, more], np.r_[q, references.Reference(*signals).at(more)[:, joint]]


def _style_index(marks) -> list:
    """Each mark's style number: a mark without a label continues the one before it
    (a second reversal time looks like the first)."""
    out, k = [], -1
    for m in marks:
        k += 1 if (m[3] or k < 0) else 0
        out.append(k)
    return out


def _mark_style(k: int, axis: str = "t") -> dict:
    """The style of the ``k``-th mark: a grey line with a dash of its own, or a grey band."""
    if axis.endswith("span"):
        return dict(color=f"{0.6 + 0.1 * (k % 3):.2f}", alpha=0.35, lw=0, zorder=0)
    return dict(color="0.35", lw=1, ls=(0, (4, 2 + 2 * k)))


def _mark_handle(k: int, axis: str):
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    style = _mark_style(k, axis)
    if axis.endswith("span"):
        return Patch(facecolor=style["color"], alpha=style["alpha"])
    return Line2D([], [], **style)


def mark_handles(marks) -> tuple:
    """Legend handles and labels for ``marks`` (as :func:`plot_runs` takes them).

    Parameters
    ----------
    marks : sequence of (panel, axis, value, label)

    Returns
    -------
    (list of matplotlib artists, list of str)
        One proxy line (or patch, for a band) per labelled mark, in the style
        :func:`plot_runs` draws it.
    """
    pairs = [(_mark_handle(k, m[1]), m[3]) for k, m in zip(_style_index(marks), marks) if m[3]]
    return [h for h, _ in pairs], [lab for _, lab in pairs]
