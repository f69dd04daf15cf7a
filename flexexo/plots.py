"""Figures of simulation results, in the paper's three panels."""
from __future__ import annotations

import numpy as np

from flexexo.loss import DEFAULT_LOSS


def plot_runs(results, labels, joint: int = 1, ax=None, title: str | None = None):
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
    stopped, and its label says which and when; when some runs completed, the
    axes are scaled to those runs. The angle and error axes never reach beyond
    ±180°, the joint range of :class:`flexexo.loss.LossCriterion`: past it the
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
    for res, label in zip(results, labels):
        name = label if res.ok else f"{label} ({res.status} at {_stop(res):.2f} s)"
        ax[0].plot(res.t, deg(res.q[:, joint]), label=name)
        ax[1].plot(res.t, deg(res.error[:, joint]), label=name)
        ax[2].plot(res.t, res.tau[:, joint], label=name)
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
    ax[0].set_ylabel(f"$q_{joint + 1}$ [deg]")
    ax[1].set_ylabel(f"$e_{joint + 1}$ [deg]")
    ax[2].set_ylabel(rf"$\tau_{joint + 1}$ [N·m]")
    ax[2].set_xlabel("t [s]")
    ax[0].legend(fontsize=8)
    if title:
        ax[0].set_title(title)
    fig.tight_layout()
    return fig


#: The angle and error axes stop at the loss criterion's joint range [deg].
_RANGE_DEG = float(np.degrees(DEFAULT_LOSS.joint_range))


def _stop(res) -> float:
    """When a run stopped [s]: the time its loss was declared, or the sample it diverged at."""
    if res.status == "lost" and "lost" in res.meta:
        return float(res.meta["lost"]["t"])
    every = res.meta.get("record_every", 1)
    return float(res.t[-1] + every * res.meta["Ts"]) if len(res.t) else 0.0
