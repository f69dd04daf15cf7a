"""The interactive chapter's explorer: Case 2 redrawn under settings a reader chooses.

``notebooks/40_interactive`` draws joint 2 of Case 2 (Case 4's sines, motor 2's
torque gain raised at the fault time) for ISTSMC and STSMC on the printed model
(:meth:`~flexexo.model.params.Params.paper`), which is also the controllers'
model, so that every difference comes from the setting changed. A
:class:`Setting` is one choice of the controllers' gains, the sample time, the
encoders, the motor friction and the fault; :func:`runs` simulates it,
:func:`figure` draws it, and :func:`explorer` puts sliders in front of it
(ipywidgets, in JupyterLab).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

from flexexo.control import ISTSMC, STSMC, Sensor
from flexexo.model.params import TABLE1, Params
from flexexo.paper import TABLE2
from flexexo.reproduction.cases import FAULT_GAIN, FAULT_TIME, T_FAULT
from flexexo.reproduction.scenarios import sine_reference
from flexexo.sim.disturbances import ActuatorFault, Friction
from flexexo.sim.plots import plot_runs
from flexexo.sim.simulation import simulate

__all__ = ["Setting", "runs", "figure", "drawn_with", "controls", "explorer", "LOG_STEPS_PER_DECADE"]

#: Steps per decade of the gains' logarithmic sliders (Table 2's values are on their grid).
LOG_STEPS_PER_DECADE = 10


@dataclass(frozen=True)
class Setting:
    """One setting of the explorer; by default Table 2's gains and Case 2's fault.

    Attributes
    ----------
    lam : float
        ISTSMC's λ, in [−1/2, 0); Table 2's −0.3 by default.
    k1, k2 : float
        Reaching-law gains of both laws; Table 2's 40 and 200 by default.
    Ts_ms : float
        Sample time [ms]; Table 1's by default.
    counts : int
        Encoder counts per revolution on all four angles; 0 for exact angles and rates
        (with counts, rates are backward differences of the sampled angles).
    coulomb : float
        Coulomb friction of both motors [N·m] (static friction 1.6 times it); 0 for none.
    fault_gain : float
        Factor on motor 2's torque from ``fault_time`` on; 1 for no fault.
    fault_time : float
        When the fault starts [s].
    T : float
        Horizon [s], Case 2's.

    Raises
    ------
    ValueError
        If a value is out of its range (the controllers check λ, the gains and
        the sample time themselves).
    """

    lam: float = TABLE2["istsmc"]["lam"]
    k1: float = TABLE2["istsmc"]["k1"]
    k2: float = TABLE2["istsmc"]["k2"]
    Ts_ms: float = TABLE1["Ts"] * 1e3
    counts: int = 0
    coulomb: float = 0.0
    fault_gain: float = FAULT_GAIN
    fault_time: float = FAULT_TIME
    T: float = T_FAULT

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{f.name}: expected a finite number, got {v!r}")
        if self.counts < 0 or int(self.counts) != self.counts:
            raise ValueError(f"counts: expected a whole number >= 0, got {self.counts!r}")
        for name in ("Ts_ms", "fault_gain", "T"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name}: expected a number > 0, got {getattr(self, name)!r}")
        if self.coulomb < 0:
            raise ValueError(f"coulomb: expected a number >= 0 [N·m], got {self.coulomb!r}")
        if not 0 < self.fault_time < self.T:
            raise ValueError(f"fault_time: expected a time in (0, T = {self.T:g}) s, "
                             f"got {self.fault_time!r}")


def runs(setting: Setting = Setting()) -> dict:
    """Case 2 under ``setting``, for ISTSMC and STSMC.

    Parameters
    ----------
    setting : Setting

    Returns
    -------
    dict
        ``{"ISTSMC": SimulationResult, "STSMC": SimulationResult}``, run on
        CasADi's virtual machine (a slider that changes the law's structure
        then costs no compilation).
    """
    if not isinstance(setting, Setting):
        raise ValueError(f"setting: expected a Setting, got {type(setting).__name__}")
    s = setting
    plant = Params.paper()
    sensor = (Sensor(counts_per_rev=(s.counts,) * 4, velocity="difference") if s.counts
              else Sensor())
    friction = Friction(Fc=s.coulomb, Fs=1.6 * s.coulomb) if s.coulomb > 0 else None
    fault = [ActuatorFault(s.fault_time, (1.0, s.fault_gain))] if s.fault_gain != 1.0 else []
    gains = dict(Ts=s.Ts_ms / 1e3, k1=s.k1, k2=s.k2)
    laws = {"ISTSMC": ISTSMC.paper(plant, lam=s.lam, **gains), "STSMC": STSMC.paper(plant, **gains)}
    return {name: simulate(plant, ctrl, sine_reference(), s.T, sensor=sensor, friction=friction,
                           disturbances=fault, compile=False)
            for name, ctrl in laws.items()}


def _exact(v: float) -> str:
    """``v`` as short as it reads back exactly (``40``, ``-0.3``)."""
    short = f"{v:g}"
    return short if float(short) == v else repr(float(v))


def drawn_with(results: dict) -> str:
    """What ISTSMC ran with, read from its run: λ, k1, k2 and the sample time.

    Parameters
    ----------
    results : dict
        As returned by :func:`runs`.

    Returns
    -------
    str
        ``"ISTSMC drawn with λ = -0.3, k1 = 40, k2 = 200, Ts = 0.01 s"``: each
        number as short as it reads back exactly, from the run's own record of
        its controller (``meta["controller"]``).
    """
    c = results["ISTSMC"].meta["controller"]
    return (f"ISTSMC drawn with λ = {_exact(c['lam'])}, k1 = {_exact(c['k1'])}, "
            f"k2 = {_exact(c['k2'])}, Ts = {_exact(c['Ts'])} s")


def figure(setting: Setting = Setting(), results: dict | None = None):
    """Joint 2 of Case 2 under ``setting``: angle, error and torque, ISTSMC beside STSMC.

    Parameters
    ----------
    setting : Setting
    results : dict, optional
        The runs of ``setting`` (:func:`runs`), if already made.

    Returns
    -------
    matplotlib.figure.Figure
        Titled with every field of ``setting`` but the horizon.
    """
    results = runs(setting) if results is None else results
    title = ", ".join(f"{k} = {_exact(v)}" for k, v in asdict(setting).items() if k != "T")
    return plot_runs(list(results.values()), list(results), joint=1, title=title)


def _log_grid(value: float, lo: float, hi: float) -> list:
    """From ``lo`` to ``hi``, :data:`LOG_STEPS_PER_DECADE` steps per decade through ``value``,
    which is on the grid exactly."""
    n = LOG_STEPS_PER_DECADE
    first = math.ceil(n * math.log10(lo / value) - 1e-9)
    last = math.floor(n * math.log10(hi / value) + 1e-9)
    return [value * 10 ** (i / n) if i else value for i in range(first, last + 1)]


def _linear_grid(value: float, lo: float, hi: float, step: float, digits: int) -> list:
    """From ``lo`` to ``hi`` in steps of ``step`` through ``value``, which is on the grid
    exactly; the other points rounded to ``digits`` decimals."""
    first = math.ceil((lo - value) / step - 1e-9)
    last = math.floor((hi - value) / step + 1e-9)
    return [round(value + k * step, digits) if k else value for k in range(first, last + 1)]


def controls(setting: Setting = Setting()) -> dict:
    """One slider per field of :class:`Setting` but the horizon, each starting at ``setting``.

    Every slider but the encoders' selects from a list of numbers that holds ``setting``'s
    value exactly: a float slider of ipywidgets snaps its value to ``min + k·step`` in the
    browser (λ = −0.3 would become −0.29999999999999993) and sends that back.

    Parameters
    ----------
    setting : Setting

    Returns
    -------
    dict
        ``{field name: ipywidgets slider}``; the gains' and the sample time's
        are logarithmic (:data:`LOG_STEPS_PER_DECADE`), the others linear.
    """
    import ipywidgets as w

    s = setting

    def slider(grid, value, description, fmt):
        return w.SelectionSlider(options=[(format(g, fmt), g) for g in grid], value=value,
                                 description=description)

    return {
        "lam": slider(_linear_grid(s.lam, -0.49, -0.05, 0.01, 2), s.lam, "λ", ".2f"),
        "k1": slider(_log_grid(s.k1, s.k1 / 100, s.k1 * 100), s.k1, "k1", ".3g"),
        "k2": slider(_log_grid(s.k2, s.k2 / 100, s.k2 * 1000), s.k2, "k2", ".3g"),
        "Ts_ms": slider(_log_grid(s.Ts_ms, 1.0, 31.7), s.Ts_ms, "Ts [ms]", ".3g"),
        "counts": w.IntSlider(value=s.counts, min=0, max=65536, step=1024, description="counts/rev"),
        "coulomb": slider(_linear_grid(s.coulomb, 0.0, 0.5, 0.01, 2), s.coulomb, "Fc [N·m]", ".2f"),
        "fault_gain": slider(_linear_grid(s.fault_gain, 0.5, 2.0, 0.05, 2), s.fault_gain,
                             "fault gain", ".2f"),
        "fault_time": slider(_linear_grid(s.fault_time, 1.0, 11.0, 0.1, 1), s.fault_time,
                             "fault t [s]", ".1f"),
    }


def explorer(setting: Setting = Setting()):
    """The sliders of :func:`controls` and, below them, the figure they redraw.

    Each redraw shows :func:`drawn_with` above the figure.

    Parameters
    ----------
    setting : Setting
        Where the sliders start.

    Returns
    -------
    ipywidgets.VBox
        The sliders in two columns, then the output the figure is drawn in.
    """
    import ipywidgets as w
    import matplotlib.pyplot as plt

    sliders = controls(setting)
    base = asdict(setting)

    def draw(**values):
        chosen = Setting(**{**base, **values})
        results = runs(chosen)
        print(drawn_with(results))
        figure(chosen, results)
        plt.show()

    out = w.interactive_output(draw, sliders)
    boxes = list(sliders.values())
    return w.VBox([w.HBox([w.VBox(boxes[:4]), w.VBox(boxes[4:])]), out])
