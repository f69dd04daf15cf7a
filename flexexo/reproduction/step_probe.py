"""Case 1 under other sample times, step heights, laws and surfaces: where the step is lost.

On the base rung (*as designed*: the controllers' model is the plant, the measurements are
exact) both sliding-mode laws lose the arm in Case 1, while the same laws track Case 4's
sines to a small fraction of a degree. :func:`step_probe` reruns Case 1 exactly as the
reproduction runs it (:func:`flexexo.reproduction.cases.run_case`) with one of three things
changed at a time: the sample time, the step's height, the laws' discretization (the
implicit laws of :mod:`flexexo.control.discretization` instead of the paper's explicit Euler)
and the sliding surface (the scorecard's faster surface, ``"fast_triple_pole"`` of
:func:`flexexo.paper.surface_gains`, instead of the rung's).
What the grid shows is read off it by :func:`probe_summary`, never typed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flexexo.reproduction.assumptions import Assumptions
from flexexo.reproduction.cases import run_case

__all__ = ["STEPS_DEG", "SAMPLE_TIMES", "SLIDING_MODE", "VARIANTS", "StepRun", "step_probe", "probe_summary",
           "probe_markdown", "plot_sliding"]

#: Step heights of the probe [deg]: the case's own first.
STEPS_DEG = (20.0, 10.0, 5.0, 1.0)
#: Sample times of the probe [s]: Table 1's first.
SAMPLE_TIMES = (0.01, 0.005, 0.002, 0.001)
#: The laws the probe runs (the PID's Case 1 is lost for another reason: its scan).
SLIDING_MODE = ("STSMC", "ISTSMC")
#: What a run changes besides the step and the sample time: nothing (the paper's explicit
#: laws on the rung's surface), the implicit laws, or the faster surface (both at the rung's
#: sample time), each as the rung's ``Assumptions`` fields it replaces.
VARIANTS = {"explicit": {}, "implicit laws": {"discretization": "implicit"},
            "faster surface": {"surface": "fast_triple_pole"}}


@dataclass(frozen=True)
class StepRun:
    """One Case 1 run of the probe.

    Attributes
    ----------
    controller : str
        ``"STSMC"`` or ``"ISTSMC"``.
    step_deg : float
        The step's height [deg].
    Ts : float
        The sample time [s].
    variant : str
        A key of :data:`VARIANTS`.
    status : str
        ``"ok"``, ``"lost"`` or ``"diverged"``.
    t_stop : float
        When the run stopped [s] (the horizon if it finished).
    final_error_deg : float
        ``|e2|`` at the last sample [deg] (NaN if the run did not finish).
    """

    controller: str
    step_deg: float
    Ts: float
    variant: str
    status: str
    t_stop: float
    final_error_deg: float


def step_probe(a: Assumptions, steps=STEPS_DEG, sample_times=SAMPLE_TIMES,
               variants: bool = True, seed: int = 0) -> list:
    """Case 1 on ``a`` for every step height and sample time, and each of :data:`VARIANTS`.

    Parameters
    ----------
    a : Assumptions
        The rung (the book runs the base, *as designed*).
    steps : sequence of float
        Step heights [deg], each > 0.
    sample_times : sequence of float
        Sample times [s], each > 0; the explicit laws run at every one.
    variants : bool
        Also run the other :data:`VARIANTS` at ``a.Ts`` for every step height.
    seed : int
        The sensors' seed.

    Returns
    -------
    list of StepRun
        In the order: the explicit laws by step then sample time, then each other variant
        by step.

    Raises
    ------
    ValueError
        If a step height or a sample time is not a positive finite number.
    """
    for name, values in (("steps", steps), ("sample_times", sample_times)):
        for v in values:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (0 < v < math.inf):
                raise ValueError(f"{name}: expected positive finite numbers, got {v!r}")
    plan = [(float(h), float(Ts), "explicit") for h in steps for Ts in sample_times]
    if variants:
        plan += [(float(h), a.Ts, v) for v in VARIANTS if v != "explicit" for h in steps]
    out = []
    for h, Ts, variant in plan:
        runs = run_case("case1", a.replace(step_deg=h, Ts=Ts, **VARIANTS[variant]), seed=seed)
        for name in SLIDING_MODE:
            r = runs[name]
            t_stop = float(r.t[-1] + r.meta["Ts"]) if len(r.t) else 0.0
            err = math.degrees(abs(r.q_ref[-1, 1] - r.q[-1, 1])) if r.ok else math.nan
            out.append(StepRun(name, h, Ts, variant, r.status, t_stop, err))
    return out


def _ms(Ts: float) -> str:
    return f"{Ts * 1e3:g} ms"


def probe_summary(rows, a: Assumptions) -> str:
    """What the probe shows, in words generated from its runs.

    Parameters
    ----------
    rows : list of StepRun
        :func:`step_probe`'s runs on ``a``.
    a : Assumptions
        The rung they ran on (its step height and sample time are the case's).

    Returns
    -------
    str
        Which sample times, step heights and variants keep the arm with the case's step.
    """
    def ok(h, Ts, variant="explicit"):
        sel = [r for r in rows if r.step_deg == h and r.Ts == Ts and r.variant == variant]
        return bool(sel) and all(r.status == "ok" for r in sel)

    steps = sorted({r.step_deg for r in rows}, reverse=True)
    times = sorted({r.Ts for r in rows if r.variant == "explicit"}, reverse=True)
    h0, T0 = a.step_deg, a.Ts
    kept_t = [Ts for Ts in times if ok(h0, Ts)]
    kept_h = [h for h in steps if ok(h, T0)]
    if ok(h0, T0):
        parts = [f"At the case's own step of {h0:g}° and {_ms(T0)}, both laws keep the arm"]
    else:
        parts = [f"At the case's own step of {h0:g}° and Table 1's sample time of {_ms(T0)}, "
                 f"both sliding-mode laws lose the arm"]
    if kept_t:
        parts.append(f"with the same step both keep it at {', '.join(_ms(t) for t in kept_t)}")
    if kept_h:
        parts.append(f"at {_ms(T0)} both keep it for a step of "
                     f"{', '.join(f'{h:g}°' for h in kept_h)}")
    for v in VARIANTS:
        mine = [r for r in rows if r.variant == v and r.step_deg == h0]
        if v == "explicit" or not mine:
            continue
        lost = [r.controller for r in mine if r.status != "ok"]
        parts.append(f"with the {v} at the case's step and sample time " + (
            f"{' and '.join(lost)} lose it" if lost else "both keep it"))
    text = "; ".join(parts) + "."
    slow = [r for r in rows if r.status == "ok" and r.final_error_deg > a.track_band * r.step_deg]
    if slow:
        text += (" Of the runs that keep the arm, " + ", ".join(
            f"{r.controller} ({r.step_deg:g}°, {_ms(r.Ts)}, {r.variant})" for r in slow)
            + f" end outside the tracking band ({100 * a.track_band:g} % of the step).")
    return text


def probe_markdown(rows, band: float = 0.05) -> str:
    """The probe as a Markdown table: a row per law and step, a column per sample time and variant.

    Parameters
    ----------
    rows : list of StepRun
    band : float
        The tracking band, a fraction of the step (the rung's ``track_band``).

    Returns
    -------
    str
        Each cell ``✔ 0.0004°`` (finished within ``band`` of the step, and its final
        ``|e2|``), ``◐ 5.4°`` (finished, the arm kept, but outside the band) or
        ``✘ lost at 1.98 s``.
    """
    times = sorted({r.Ts for r in rows if r.variant == "explicit"}, reverse=True)
    others = [v for v in VARIANTS if v != "explicit" and any(r.variant == v for r in rows)]
    head = ["law", "step"] + [_ms(t) for t in times] + [
        f"{v}, {', '.join(_ms(t) for t in sorted({r.Ts for r in rows if r.variant == v}))}"
        for v in others]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]

    def cell(sel):
        if not sel:
            return "–"
        r = sel[0]
        if r.status != "ok":
            return f"✘ {r.status} at {r.t_stop:.2f} s"
        return ("✔" if r.final_error_deg <= band * r.step_deg else "◐") + f" {r.final_error_deg:.2g}°"

    for name in SLIDING_MODE:
        for h in sorted({r.step_deg for r in rows}, reverse=True):
            mine = [r for r in rows if r.controller == name and r.step_deg == h]
            cells = [cell([r for r in mine if r.Ts == t and r.variant == "explicit"])
                     for t in times]
            cells += [cell([r for r in mine if r.variant == v]) for v in others]
            lines.append(f"| {name} | {h:g}° | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot_sliding(a: Assumptions, sample_times=SAMPLE_TIMES, seed: int = 0):
    """Joint 2's sliding variable in Case 1 on ``a`` at each sample time, both laws.

    Parameters
    ----------
    a : Assumptions
    sample_times : sequence of float
        [s].
    seed : int

    Returns
    -------
    matplotlib.figure.Figure
        ``|s2|`` on a logarithmic axis against time, one panel per law, one line per
        sample time; a lost run ends with a cross at its loss time.
    """
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(SLIDING_MODE), figsize=(11, 3.6), sharey=True,
                             constrained_layout=True)
    for Ts in sample_times:
        runs = run_case("case1", a.replace(Ts=Ts), seed=seed)
        for ax, name in zip(axes, SLIDING_MODE):
            r = runs[name]
            s2 = np.abs(np.asarray(r.s)[:, 1])
            label = _ms(Ts) + ("" if r.ok else f" (lost at {r.t[-1] + r.meta['Ts']:.2f} s)")
            line, = ax.semilogy(r.t, np.maximum(s2, 1e-9), lw=1.2, label=label)
            if not r.ok:
                ax.plot(r.t[-1], max(s2[-1], 1e-9), "x", color=line.get_color(), ms=8)
    for ax, name in zip(axes, SLIDING_MODE):
        ax.set_title(f"{name}, step of {a.step_deg:g}°")
        ax.set_xlabel("t [s]")
        ax.grid(True, which="major", alpha=0.3)
        ax.legend(title="sample time", fontsize=8)
    axes[0].set_ylabel("|s₂| [rad/s³]")
    return fig
