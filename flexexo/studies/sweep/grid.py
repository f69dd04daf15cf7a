"""From a study's rows to closed-loop runs: each row's plant, controller and settings.

A row of :meth:`flexexo.studies.sweep.spec.StudySpec.rows` becomes the arguments of one
:func:`flexexo.sim.simulation.simulate` call (:meth:`Plan.run`), and rows that differ only
in their plant share everything else, so that they go to
:func:`flexexo.sim.batch.simulate_batch` together (:meth:`Plan.group_key`). Each run's row of
the results is :class:`Summary` of its result, computed where the run ran.

How a row is built, from the rung's :class:`~flexexo.reproduction.assumptions.Assumptions` ``a``:

* plant: ``a.plant()`` with the ``plant.*`` axes' values;
* controllers' model: ``a.model()`` with the ``model.*`` axes' values and those of the
  ``plant.*`` axes that say ``model_follows = true``;
* controller: as the rung builds it on that model (``Assumptions.stsmc(model=…)``, …:
  ``Ts``, ``surface`` or ``surface_pole`` and ``discretization`` of the rung, PID's gains
  in the rung's ``pid_units``, then the rung's ``gains``), then ``.replace`` with the
  ``controller.*`` axes' values;
* sensor: ``a.sensor`` with the ``sensor.*`` values, seeded with the row's seed; friction:
  ``a.friction`` (or ``Friction()``) with the ``friction.*`` values; ``tau_max`` and
  ``integrator`` of the rung;
* start: at rest at the reference's start for the row's plant; on a rung with a random start
  (``a.start_tolerance > 0``) at the joint angles ``a.start`` draws for the seed, at rest for
  the row's plant. The batch engine shares one start among its runs, so on such a rung runs
  with different plants do not batch together (slower, the same numbers).
"""
from __future__ import annotations

import dataclasses
import math

from flexexo.analysis import metrics
from flexexo.sim.disturbances import ActuatorFault, Friction
from flexexo.sim.closed_loop import rest_state
from flexexo.reproduction.cases import FAULT_GAIN, FAULT_TIME
from flexexo.reproduction.scenarios import scenario, sine_reference, step_reference
from flexexo.studies.sweep.spec import StudySpec, _controllers

__all__ = ["Plan", "Summary", "case_inputs", "metric_columns", "COLUMN_UNITS"]

#: Units of the results' columns (an axis's column is in its target's units).
COLUMN_UNITS = {"run": "", "controller": "", "seed": "", "status": "", "t_stop": "s",
                "reason": "", "rmse_e1": "rad", "rmse_e2": "rad", "max_e1": "rad",
                "max_e2": "rad", "chatter_tau1": "N·m/s", "chatter_tau2": "N·m/s"}
_METRIC_COLUMNS = {"rmse": ("rmse_e1", "rmse_e2"), "max_abs": ("max_e1", "max_e2"),
                   "chattering": ("chatter_tau1", "chatter_tau2")}


def metric_columns(store) -> tuple:
    """The columns that the metrics ``store`` fill, in order.

    Parameters
    ----------
    store : sequence of str
        Some of :data:`flexexo.studies.sweep.spec.METRICS`.

    Returns
    -------
    tuple of str
        Two per metric, joint 1 then joint 2 (``rmse_e1``, ``rmse_e2``, …).
    """
    return tuple(c for m in store for c in _METRIC_COLUMNS[m])


def case_inputs(a, case: str) -> tuple:
    """The reference and the disturbances of one of the paper's cases under ``a``.

    Parameters
    ----------
    a : Assumptions
        The rung's assumptions (Case 1's step, the readings of Cases 2 and 3).
    case : {"case1", "case2", "case3", "case4"}

    Returns
    -------
    (Reference, tuple)
        The reference, and Case 2's actuator fault (motor 2's torque times
        :data:`~flexexo.reproduction.cases.FAULT_GAIN` from
        :data:`~flexexo.reproduction.cases.FAULT_TIME` s on) or ``()``.
    """
    reading = {"case2": a.case2_reference, "case3": a.case3_reference}.get(case, "sine")
    ref = step_reference(a) if case == "case1" or reading == "step" else sine_reference()
    faults = (ActuatorFault(FAULT_TIME, (1.0, FAULT_GAIN)),) if case == "case2" else ()
    return ref, faults


class Summary:
    """What one run leaves in the results: a tuple of plain numbers and strings.

    Parameters
    ----------
    T : float
        The horizon [s] (the stop time of a completed run).
    t0, t1 : float
        The metrics' window [s]; a run that stopped early is measured on what it recorded
        of it, and a metric without enough samples there (two for the chattering index,
        one otherwise) is NaN.
    store : tuple of str
        Some of :data:`flexexo.studies.sweep.spec.METRICS`.
    """

    def __init__(self, T: float, t0: float, t1: float, store: tuple):
        self.T, self.t0, self.t1, self.store = float(T), float(t0), float(t1), tuple(store)

    def __call__(self, res) -> tuple:
        """The row of ``res``.

        Parameters
        ----------
        res : SimulationResult
            One run.

        Returns
        -------
        tuple
            ``(status, t_stop [s], reason, metrics...)``: the loss criterion's reason for a
            lost run, else ``""``; the metrics in the order of :func:`metric_columns`
            (RMS and largest ``|e|`` [rad], chattering index of the commanded torque
            [N·m/s]).
        """
        stop = res.stopped_at
        lost = res.meta.get("lost")
        reason = lost["reason"] if res.status == "lost" and isinstance(lost, dict) else ""
        out = [res.status, self.T if stop is None else float(stop), reason]
        for m in self.store:
            for j in (0, 1):
                out.append(self._metric(m, res, j))
        return tuple(out)

    def _metric(self, m, res, j) -> float:
        try:
            if m == "chattering":
                return metrics.chattering_index(res.t, res.tau[:, j], self.t0, self.t1)
            f = metrics.rmse if m == "rmse" else metrics.max_abs
            return f(res.t, res.error[:, j], self.t0, self.t1)
        except ValueError:  # the run stopped before the window held enough samples
            return math.nan


class Plan:
    """The runs of a study: each row's arguments, and which rows batch together.

    Parameters
    ----------
    spec : StudySpec
        The checked study.
    """

    def __init__(self, spec: StudySpec):
        self.spec = spec
        self.a = scenario(spec.rung).assumptions
        self.reference, self.disturbances = case_inputs(self.a, spec.case)
        self.summary = Summary(spec.T, spec.metrics.t0, spec.metrics.t1, spec.metrics.store)
        self._controllers = {}

    def _changes(self, values) -> dict:
        out = {k: {} for k in ("plant", "model", "controller", "sensor", "friction")}
        for axis, v in zip(self.spec.axes, values):
            out[axis.kind][axis.field] = v
            if axis.model_follows:
                out["model"][axis.field] = v
        return out

    def controller(self, name: str, values: tuple):
        """The controller of a row.

        Parameters
        ----------
        name : {"pid", "stsmc", "istsmc"}
        values : tuple of float
            The row's value of each axis.

        Returns
        -------
        Controller
            Built once per distinct setting and reused.
        """
        ch = self._changes(values)
        key = (name, tuple(sorted(ch["model"].items())), tuple(sorted(ch["controller"].items())))
        if key not in self._controllers:
            model = self.a.model().replace(**ch["model"]) if ch["model"] else self.a.model()
            base = _controllers(self.a, model)[name]
            self._controllers[key] = base.replace(**ch["controller"]) if ch["controller"] else base
        return self._controllers[key]

    def run(self, row) -> tuple:
        """The arguments of one row's :func:`~flexexo.sim.simulation.simulate` call.

        Parameters
        ----------
        row : (str, tuple, int)
            ``(controller, values, seed)`` from :meth:`flexexo.studies.sweep.spec.StudySpec.rows`.

        Returns
        -------
        (Params, Controller, dict)
            The plant, the controller and the keywords (``sensor``, ``friction``,
            ``tau_max`` [N·m], ``integrator``, ``disturbances``, and ``x0`` on a rung with
            a random start): ``simulate(plant, controller, plan.reference, spec.T,
            **keywords)`` is the row's run.
        """
        name, values, seed = row
        a, ch = self.a, self._changes(values)
        plant = a.plant().replace(**ch["plant"]) if ch["plant"] else a.plant()
        sensor = dataclasses.replace(a.sensor, **ch["sensor"]) if ch["sensor"] else a.sensor
        friction = (dataclasses.replace(a.friction or Friction(), **ch["friction"])
                    if ch["friction"] else a.friction)
        kw = {"sensor": sensor.with_seed(seed), "friction": friction, "tau_max": a.tau_max,
              "integrator": a.integrator, "disturbances": self.disturbances}
        if a.start_tolerance > 0:
            q0 = a.start(self.reference, seed)[0:2]  # the seed's draw of the start angles
            kw["x0"] = rest_state(q0, plant)
        return plant, self.controller(name, values), kw

    def group_key(self, row) -> tuple:
        """What a row shares with the rows it can batch with (all but the plant).

        Parameters
        ----------
        row : (str, tuple, int)

        Returns
        -------
        tuple
            Equal for rows whose runs differ only in their plant (and, on a rung with a
            random start, not even in that).
        """
        name, values, seed = row
        shared = tuple(v for axis, v in zip(self.spec.axes, values)
                       if not (axis.plant_only and self.a.start_tolerance == 0))
        return name, shared, seed

