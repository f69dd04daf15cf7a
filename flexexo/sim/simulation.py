"""Sampled-data closed-loop simulation: :func:`simulate`.

A digital controller runs at its sample time ``Ts`` and holds its torque
between samples (zero-order hold); between samples the plant, Eq. (3) with
optional motor friction and external torques, is integrated with ``substeps``
fixed Runge–Kutta steps per sample: classical ones, or eighth-order ones on
request (:mod:`flexexo.sim.sample_graph`).
The controller sees only what the sensors give (:class:`~flexexo.control.sensors.Sensor`).

Two paths run the same loop:

* ``method="compiled"``: the sample graph run over the horizon by
  :mod:`flexexo.sim.engine`, in C when a compiler is present;
* ``method="python"``: a plain loop, kept for reading and as a check.

:func:`simulate` builds the loop, :class:`flexexo.sim.closed_loop.ClosedLoop`,
and runs it: ``simulate(plant, controller, reference, T, **kw)`` is
``ClosedLoop(plant, controller, ...).run(reference, T, ...)``, bit for bit.
Many runs at once: :func:`flexexo.sim.batch.simulate_batch`. The classes a run
is made of live in :mod:`flexexo.sim.disturbances`, :mod:`flexexo.control.sensors` and
:mod:`flexexo.sim.results`.
"""
from __future__ import annotations

import numpy as np  # noqa: F401 -- the examples' namespace

from flexexo.control import Controller
from flexexo.control.sensors import Sensor
from flexexo.model.params import Params
from flexexo.sim.closed_loop import DEFAULT_BOUNDS, ClosedLoop
from flexexo.sim.disturbances import Friction
from flexexo.sim.loss import DEFAULT_LOSS, LossCriterion
from flexexo.sim.references import Reference
from flexexo.sim.results import SimulationResult
from flexexo.sim._runs import _compile_flag

__all__ = ["simulate"]


def simulate(plant: Params, controller: Controller, reference: Reference, T: float, *,
             x0=None, substeps: int | None = None, sensor: Sensor | None = None,
             friction: Friction | None = None, disturbances=(), tau_max=None,
             bounds=DEFAULT_BOUNDS, method: str = "compiled", compile: bool = True,
             record_every: int = 1, integrator: str | None = None,
             loss: LossCriterion | None = DEFAULT_LOSS) -> SimulationResult:
    """Simulate the sampled-data closed loop.

    Parameters
    ----------
    plant : Params
        The simulated arm (the controller has its own nominal model).
    controller : Controller
        PID, STSMC or ISTSMC; its ``Ts`` is the sample time. It is reset first.
    reference : Reference
        Joint reference ``q_r(t)`` and its derivatives.
    T : float
        Horizon [s]; ``round(T / Ts)`` samples are taken, at most
        :data:`flexexo.sim.engine.LLONG_MAX` (2⁶³ − 1, the compiled loop's count).
    x0 : (8,) array_like, optional
        Initial state; by default at rest at ``q_r(0⁻)`` (the reference just
        before the first sample, :meth:`flexexo.sim.references.Reference.before`) with the springs
        holding gravity (:func:`~flexexo.sim.closed_loop.rest_state`), so a step at ``t0 = 0`` is a step.
    substeps : int, optional
        Steps of ``integrator`` per sample; by default
        :data:`~flexexo.sim.sample_graph.INTEGRATOR_SUBSTEPS`: 5 classical steps
        without ``friction``, 9 eighth-order steps with it; with
        ``integrator="rk4"`` and ``friction``, 80 classical steps, and with
        ``integrator="rk8"`` and no friction, 1.
    sensor : Sensor, optional
        Exact angles and rates by default.
    friction : Friction, optional
        Motor friction, the same on both motors; none by default.
    disturbances : sequence of ActuatorFault or ExternalTorque
        Faults and external torques; none by default.
    tau_max : float or (2,), optional
        Motor torque limit [N·m]; none by default.
    bounds : (float, float)
        A run whose angles exceed ``bounds[0]`` [rad] or rates ``bounds[1]``
        [rad/s], or goes non-finite, is stopped and reported as diverged.
        ``bounds[0]`` is at most :data:`flexexo.model.trig.MAX_ANGLE_BOUND`.
    method : {"compiled", "python"}
        The CasADi loop over the horizon, or the plain numpy loop (slower,
        same result).
    compile : bool
        With ``method="compiled"``, compile the loop to C when a compiler
        exists (otherwise CasADi's virtual machine runs it, and the result's
        ``meta["method"]`` says ``"vm"``: it names what ran).
    record_every : int
        Keep one sample in ``record_every`` (``t = 0, d·Ts, 2d·Ts, …``), from
        1 to :data:`flexexo.sim.engine.LLONG_MAX` (2⁶³ − 1, C's ``long long``); the
        loop still runs every sample. The horizon runs in chunks of
        :data:`flexexo.sim.engine.CHUNK` samples, so memory grows only with what
        is kept: about 280 bytes per kept sample.
    integrator : {"rk4", "rk8"}, optional
        The fixed-step integrator between samples: classical Runge–Kutta, or
        Cooper and Verner's eighth-order method; by default
        (:data:`~flexexo.sim.sample_graph.DEFAULT_INTEGRATOR`) the first without
        ``friction`` and the second with it, where it reaches at least the
        accuracy of 80 classical steps with 9, in well under half the time of
        a compiled run (``benchmarks/bench_friction.py``). A run's ``meta``
        names its integrator (files saved before the default with friction
        changed name it only when it was not the default, then ``"rk4"``).
    loss : LossCriterion or None
        When the run has lost the arm (:class:`flexexo.sim.loss.LossCriterion`:
        a joint beyond ±π, an error above 1 rad held 0.5 s, a torque pinned
        at ``tau_max`` for 1 s), checked on the kept samples of a run that
        stayed inside ``bounds``; None checks only the bounds. Recorded in
        ``meta["loss"]``.

    Returns
    -------
    SimulationResult
        Sampled at ``t = 0, Ts, …`` (or every ``record_every``-th of them);
        ``status`` is ``"diverged"`` (and the arrays stop early) if the run
        left ``bounds``, ``"lost"`` (the arrays stop before the sample at which
        the loss is declared; the message says why and when) if it met
        ``loss``, else ``"ok"``.

    Raises
    ------
    ValueError
        If an argument has the wrong type, shape or range (e.g. ``T`` shorter
        than one sample time), or the kept samples would not fit in the
        memory available (the message says which ``record_every`` would).

    See Also
    --------
    flexexo.sim.closed_loop.ClosedLoop : the loop this builds; ``ClosedLoop(plant,
        controller, ...).run(reference, T, ...)`` gives the same result.

    Examples
    --------
    Case 4's sines for 20 s, the controller knowing the plant exactly and
    measuring it exactly: starting at rest while the reference already moves,
    ISTSMC catches up within the first seconds and then tracks both joints to
    within a fraction of a degree.

    >>> from flexexo import Params, ISTSMC, Reference, Sine, simulate
    >>> p = Params.paper()
    >>> r = Reference(Sine(-0.26, 0.5), Sine(0.35, 0.5))
    >>> res = simulate(p, ISTSMC.paper(p), r, T=20.0)
    >>> res.status, res.t.shape
    ('ok', (2000,))
    >>> late = res.t >= 2.0
    >>> bool(np.degrees(np.abs(res.error[late])).max() < 0.5)
    True
    """
    compile = _compile_flag(compile)
    loop = ClosedLoop(plant, controller, sensor=sensor, friction=friction,
                      disturbances=disturbances, tau_max=tau_max, integrator=integrator,
                      substeps=substeps, bounds=bounds, loss=loss)
    return loop.run(reference, T, x0=x0, method=method, compile=compile,
                    record_every=record_every)
