"""The verdict maps drawn: one panel per claim, in the book's verdict colours.

:func:`plot_map` draws a map's table (:func:`flexexo.studies.maps.run.load_map`): each claim's
verdict at every grid point (the colours of the book's verdict matrix,
:data:`flexexo.reproduction.tables.COLOURS`), the implausible region hatched and bounded by
each plausibility criterion that fails (:data:`flexexo.reproduction.plausibility.PLAUSIBILITY_CRITERIA`),
the paper's stated conditions as lines (``paper`` of :class:`flexexo.studies.maps.unknowns.Unknown`) and
the scorecard's columns that lie in the map's plane as numbered markers
(:func:`flexexo.studies.maps.report.scorecard_points`). :func:`plot_points` draws the runs behind a few points, to
check that a point's verdict says what its runs show.
"""
from __future__ import annotations

import math

import numpy as np

from flexexo.reproduction.claims import claim
from flexexo.reproduction.plausibility import PLAUSIBILITY_CRITERIA
from flexexo.reproduction.rules import VERDICT_LABELS, VERDICTS
from flexexo.reproduction.tables import COLOURS
from flexexo.studies.maps.report import scorecard_points, varying_claims

__all__ = ["plot_map", "plot_points", "CRITERION_STYLES"]

#: How each plausibility criterion's boundary is drawn: ``(line style, label)``.
CRITERION_STYLES = {"windup_ok": ("-", "spring wind-up"), "torque_ok": ("--", "torque"),
                    "speed_ok": (":", "motor speed"), "istsmc_tracks_case4": ("-.", "ISTSMC tracks Case 4")}
_CRITERIA = dict(PLAUSIBILITY_CRITERIA)


def _scaled(unknown, values):
    """Values on the axis's drawing scale (log10, symmetric log, or as they are)."""
    v = np.asarray(values, dtype=float)
    if unknown.scale == "log":
        return np.log10(v)
    if unknown.scale == "symlog":
        return np.sign(v) * np.log10(1.0 + np.abs(v) / unknown.linthresh)
    return v


def _index(axis, value) -> float:
    """Where ``value`` lies in the axis's index space (grid point k at k), or NaN outside."""
    grid = _scaled(axis.unknown, axis.values)
    s = float(_scaled(axis.unknown, [value])[0])
    if not grid[0] - 1e-12 <= s <= grid[-1] + 1e-12:
        return math.nan
    return float(np.interp(s, grid, np.arange(len(grid))))


def _num(v: float, unit: str) -> str:
    return f"{v:.4g} {unit}".strip()


def _ticks(axis, n: int = 5):
    k = np.unique(np.linspace(0, len(axis.values) - 1, n).round().astype(int))
    return k, [f"{axis.values[i]:.3g}" for i in k]


def _grid(table, column, shape, dtype=object):
    out = np.empty(shape, dtype=dtype)
    out[table["i"].to_numpy(), table["j"].to_numpy()] = table[column].to_numpy()
    return out


def plot_map(table, claims=None, ncols: int = 3, panel: float = 2.9):
    """Draw a verdict map: one panel per claim.

    Parameters
    ----------
    table : pandas.DataFrame
        A complete map (:func:`flexexo.studies.maps.run.load_map`).
    claims : sequence of str, optional
        The claims to draw, in order; by default those whose verdict is not the same at
        every point (:func:`flexexo.studies.maps.report.varying_claims`).
    ncols : int
        Panels per row.
    panel : float
        Width and height of a panel [in].

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    spec = table.attrs["spec"]
    claims = list(varying_claims(table) if claims is None else claims)
    if not claims:
        raise ValueError("claims: expected at least one claim to draw, got none (no claim's "
                         "verdict varies over this map; pass claims to draw uniform ones)")
    (ax_x, ax_y), shape = spec.axes, spec.shape
    nrows = -(-len(claims) // ncols)
    legend_height = 2.2  # [in]: the verdicts, the criteria, the paper's lines, the columns
    fig, axes = plt.subplots(nrows, ncols, figsize=(panel * ncols, panel * nrows + legend_height),
                             squeeze=False, sharex=True, sharey=True)
    cmap = ListedColormap([COLOURS[v] for v in VERDICTS])
    ok = _grid(table, "plausible", shape).astype(float)
    flags = {k: _grid(table, k, shape) for k in CRITERION_STYLES}
    paper_x = [(v, t) for v, t in ax_x.unknown.paper if not math.isnan(_index(ax_x, v))]
    paper_y = [(v, t) for v, t in ax_y.unknown.paper if not math.isnan(_index(ax_y, v))]
    points = scorecard_points(spec)
    xs, ys = np.arange(shape[0]), np.arange(shape[1])
    for k, axp in enumerate(axes.flat):
        if k >= len(claims):
            axp.set_visible(False)
            continue
        cid = claims[k]
        codes = np.vectorize(VERDICTS.index)(_grid(table, cid, shape)).astype(float)
        axp.pcolormesh(xs, ys, codes.T, cmap=cmap, vmin=-0.5, vmax=len(VERDICTS) - 0.5,
                       shading="nearest")
        if (ok == 0).any():
            fx, fy, fine = _cells(ok, shape)
            axp.contourf(fx, fy, fine.T, levels=[-0.5, 0.5], colors="none", hatches=["////"])
            for key, (style, _) in CRITERION_STYLES.items():
                bad = (flags[key] == "no").astype(float)
                if bad.any() and not bad.all():
                    axp.contour(*_cells(bad, shape, transpose=True), levels=[0.5], colors="k", linestyles=style,
                                linewidths=1.0)
        for v, _ in paper_x:
            axp.axvline(_index(ax_x, v), color="#1f4e9c", lw=1.2, alpha=0.8)
        for v, _ in paper_y:
            axp.axhline(_index(ax_y, v), color="#1f4e9c", lw=1.2, alpha=0.8)
        for k, (key, label, x, y) in enumerate(points, start=1):
            px, py = _index(ax_x, x), _index(ax_y, y)
            axp.plot(px, py, "o", ms=9, mfc="white", mec="k", mew=1.0, clip_on=False, zorder=4)
            axp.text(px, py, str(k), ha="center", va="center", fontsize=7, zorder=5)
        axp.set_title(_wrap(claim(cid).text, 36), fontsize=9)
        axp.set_xticks(*_ticks(ax_x))
        axp.set_yticks(*_ticks(ax_y))
        axp.tick_params(labelsize=7.5)
    for axp in axes[-1]:
        axp.set_xlabel(ax_x.unknown.label, fontsize=8.5)
        axp.tick_params(labelbottom=True)
    for axp in axes[:, 0]:
        axp.set_ylabel(ax_y.unknown.label, fontsize=8.5)
    handles = [Patch(facecolor=COLOURS[v], edgecolor="0.5", label=VERDICT_LABELS[v]) for v in VERDICTS]
    handles.append(Patch(facecolor="white", edgecolor="k", hatch="////", label="implausible"))
    handles += [Line2D([], [], color="k", ls=style, label=f"fails: {label}")
                for key, (style, label) in CRITERION_STYLES.items()
                if (flags[key] == "no").any() and not (flags[key] == "no").all()]
    handles += [Line2D([], [], color="#1f4e9c", lw=1.2, label=f"{t} ({_num(v, u.unit)})")
                for u, marks in ((ax_x.unknown, paper_x), (ax_y.unknown, paper_y)) for v, t in marks]
    handles += [Line2D([], [], marker=f"${k}$", ls="", color="k", ms=6,
                       label=f"scorecard column: {label}")
                for k, (key, label, x, y) in enumerate(points, start=1)]
    fig.legend(handles=handles, loc="lower center", ncol=min(3, ncols), fontsize=8.5,
               frameon=False)
    fig.tight_layout(rect=(0, legend_height / (panel * nrows + legend_height), 1, 1))
    return fig


def _cells(mask, shape, transpose: bool = False, k: int = 8):
    """A grid's cells sampled ``k`` times finer, so that a contour follows the cells' edges."""
    fine = np.kron(np.asarray(mask, dtype=float), np.ones((k, k)))
    fx = (np.arange(shape[0] * k) + 0.5) / k - 0.5
    fy = (np.arange(shape[1] * k) + 0.5) / k - 0.5
    return (fx, fy, fine.T) if transpose else (fx, fy, fine)


def _wrap(text: str, width: int = 40) -> str:
    import textwrap

    return "\n".join(textwrap.wrap(text, width))


def plot_points(spec, points, case: str = "case4", joint: int = 1):
    """The runs of one case at a few points of a map: the error of each controller.

    Parameters
    ----------
    spec : VerdictMapSpec
    points : sequence of (str, float, float)
        ``(title, x, y)`` for each point.
    case : {"case1", "case2", "case3", "case4"}
        The case whose runs are drawn (:func:`flexexo.reproduction.cases.run_case`).
    joint : {0, 1}
        The joint whose error is drawn.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per point: each run's error of the joint [deg] against time [s], its
        status in the legend.
    """
    import matplotlib.pyplot as plt

    from flexexo.reproduction.cases import run_case

    fig, axes = plt.subplots(1, len(points), figsize=(4.2 * len(points), 3.0), squeeze=False)
    for axp, (title, x, y) in zip(axes[0], points):
        for name, r in run_case(case, spec.point(x, y)).items():
            axp.plot(r.t, np.degrees(r.error[:, joint]), lw=0.9, label=f"{name} ({r.status})")
        axp.set_title(_wrap(title, 60), fontsize=7.5)
        axp.set_xlabel("t [s]")
        axp.set_ylabel(f"e{joint + 1} [deg]")
        axp.set_yscale("symlog", linthresh=0.1)
        axp.legend(fontsize=7)
    fig.tight_layout()
    return fig
