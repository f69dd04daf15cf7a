"""The sampled-data closed loop as one value: :class:`ClosedLoop`.

A loop is what stays the same from one run to the next: the simulated arm,
the controller (whose ``Ts`` is the loop's one sample time), the sensors, the
motor friction, the disturbances, the torque limit, the integration between
samples, and what counts as a failed run (the state bounds and the loss
criterion). A run adds a reference, a horizon, an initial state and how much to
keep: :meth:`ClosedLoop.run`.

The loop says once

* what is compiled, :meth:`ClosedLoop.structure`: the controller's
  structure, the substeps, the integrator, whether there is friction and the
  rate estimator; loops of equal structure share one compiled sample graph;
* what is a run-time input, :meth:`ClosedLoop.settings`: the plant, the
  controller's constants (gains, nominal model, λ of the explicit laws and the
  sample time, its last entry), the friction coefficients, the encoder
  resolution, the torque limit and whether the rates are estimated;

and builds the inputs, the initial state and the one-sample graph
(:meth:`ClosedLoop.sample_function`) that :func:`flexexo.sim.simulation.simulate`,
:func:`flexexo.sim.batch.simulate_batch` and :mod:`flexexo.analysis.pid_scan` run.
"""
from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import numpy as np

from flexexo import _validation as v
from flexexo._version import __version__
from flexexo.control import PID, Controller
from flexexo.control.sensors import Sensor
from flexexo.model.dynamics import gravity_vector
from flexexo.model.params import Params
from flexexo.model.trig import MAX_ANGLE_BOUND
from flexexo.sim import engine, layouts
from flexexo.sim.disturbances import ActuatorFault, ExternalTorque, Friction
from flexexo.sim.loss import DEFAULT_LOSS, LossCriterion, first_loss
from flexexo.sim.references import Reference
from flexexo.sim.results import DIAG_LABELS, STATE_LABELS, SimulationResult
from flexexo.sim._runs import (_check_memory, _compile_flag, _Inputs, _python_loop,
                               _record_every, _Recording, _shared_inputs)
from flexexo.sim.sample_graph import (_integrator, _quantize, _sample_function, _sample_parts,
                                      _substeps)

__all__ = ["ClosedLoop", "rest_state"]

#: The state bounds of a loop when none are given: (angle [rad], rate [rad/s]).
DEFAULT_BOUNDS = (50.0, 500.0)


def rest_state(q, p: Params) -> np.ndarray:
    """State at rest at joint angles ``q``: springs wound to hold gravity.

    Parameters
    ----------
    q : (2,) array_like
        Joint angles [rad].
    p : Params
        The arm's parameters.

    Returns
    -------
    numpy.ndarray, shape (8,)
        ``[q, 0, 0, θ, 0, 0]`` with ``θ = q + K⁻¹ G(q)`` [rad], all rates zero.

    Examples
    --------
    >>> rest_state([0.0, 0.0], Params.paper(plane="horizontal")).tolist()
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    """
    q = v.as_vector(q, "q", 2)
    theta = q + gravity_vector(q, p) / np.array([p.K1, p.K2])
    return np.concatenate([q, [0.0, 0.0], theta, [0.0, 0.0]])


# --------------------------------------------------------------------------
# Checks of the loop's settings (their messages are part of the interface)
# --------------------------------------------------------------------------

def _tau_max(tau_max) -> np.ndarray:
    if tau_max is None:
        return np.full(2, np.inf)
    if isinstance(tau_max, (bool, np.bool_)):
        raise ValueError(f"tau_max: expected a positive limit [N·m] or two, got {tau_max!r}")
    try:
        arr = np.asarray(tau_max, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"tau_max: expected a positive limit [N·m] or two, got {tau_max!r}") from None
    if arr.ndim > 1 or arr.size not in (1, 2):
        raise ValueError(f"tau_max: expected a positive limit [N·m] or two, got shape {arr.shape}")
    arr = np.broadcast_to(arr, (2,)).copy()
    if np.any(~(arr > 0)):  # NaN fails too; +inf means no limit
        raise ValueError(f"tau_max: expected positive limits, got {arr.tolist()}")
    return arr


def _bounds(bounds) -> tuple:
    msg = "bounds: expected (angle bound [rad], rate bound [rad/s]), two positive numbers, got "
    try:
        vals = [float(b) for b in bounds]
    except (TypeError, ValueError):
        raise ValueError(msg + repr(bounds)) from None
    if len(vals) != 2 or any(isinstance(b, (bool, np.bool_)) for b in bounds) \
            or not all(b > 0 for b in vals):  # NaN fails b > 0
        raise ValueError(msg + repr(bounds))
    if vals[0] > MAX_ANGLE_BOUND:
        raise ValueError(f"bounds: expected an angle bound of at most {MAX_ANGLE_BOUND:g} rad "
                         f"(where the compiled loop's sine and cosine are accurate), "
                         f"got {vals[0]!r}")
    return tuple(vals)


def _disturbances(disturbances) -> tuple:
    if isinstance(disturbances, (ActuatorFault, ExternalTorque)):
        return (disturbances,)
    if disturbances is None or isinstance(disturbances, (str, bytes)) \
            or not hasattr(disturbances, "__iter__"):
        raise ValueError(f"disturbances: expected a sequence of ActuatorFault or ExternalTorque, "
                         f"got {disturbances!r}")
    out = tuple(disturbances)
    for d in out:
        if not isinstance(d, (ActuatorFault, ExternalTorque)):
            raise ValueError(f"disturbances: expected ActuatorFault or ExternalTorque items, "
                             f"got {type(d).__name__}")
    return out


def _loss(loss):
    """``loss`` checked: a LossCriterion or None."""
    if loss is not None and not isinstance(loss, LossCriterion):
        raise ValueError(f"loss: expected a flexexo.LossCriterion or None, got {loss!r}")
    return loss


def _check_start(x0, bounds, what: str) -> None:
    """Refuse a start outside the bounds, which would stop at once as "diverged at t = 0"."""
    for j, idx, kind, unit in ((0, layouts.ANGLES, "angles", "rad"),
                               (1, layouts.RATES, "rates", "rad/s")):
        out = [f"{STATE_LABELS[i]} = {float(x0[i])!r}" for i in idx if abs(x0[i]) > bounds[j]]
        if out:
            raise ValueError(f"{what}: expected {kind} within the bound |{kind[:-1]}| <= "
                             f"bounds[{j}] = {float(bounds[j])!r} {unit}, got {', '.join(out)}")


def _default_substeps(substeps, friction, integrator=None):
    """``substeps``, or the default of ``integrator`` (None: the case's default) without or with ``friction``."""
    if substeps is None:
        return _substeps(None, friction is not None, _integrator(integrator, friction is not None))
    return substeps


# --------------------------------------------------------------------------
# What is compiled, and the compiled loops built so far
# --------------------------------------------------------------------------

def _structure(controller, substeps, with_friction, estimator, integrator) -> tuple:
    """What the one-sample graph is built from: everything that is not one of its inputs.

    The estimator's constants are baked into the graph: its repr (all its fields)
    is in the key. The sample time is not: it is an input (the controller's last
    constant), like the plant, the gains, the models and the sensor levels.
    """
    return (controller.structure(), substeps, with_friction, repr(estimator), integrator)


_HORIZONS: dict = {}


def _horizon(controller: Controller, substeps: int, compile: bool,
             with_friction: bool = True, estimator=None, integrator=None) -> engine.Horizon:
    """The sample Function made runnable over any horizon, compiled to C when possible.

    Keyed by :func:`_structure` and ``compile``, so runs that differ only in
    gains, models, sample times, plants, friction or sensor levels share one
    compiled loop; the horizon ``T`` is not part of it. ``integrator`` None is
    the default of the case.
    """
    estimator = estimator if estimator is not None else Sensor().estimator()
    integrator = _integrator(integrator, with_friction)
    key = (_structure(controller, substeps, with_friction, estimator, integrator), compile)
    if key not in _HORIZONS:
        fn = _sample_function(controller, substeps, with_friction, estimator, integrator)
        parts = functools.partial(_sample_parts, controller, substeps, with_friction, estimator,
                                  integrator)  # the batch's lane form of a looped sample
        # Verified against its recorded sha256 and its permissions before loading; an
        # unusable cache (which warns once) or no compiler leaves the CasADi VM.
        _HORIZONS[key] = engine.horizon_for(fn, compile, parts)
    return _HORIZONS[key]


def _clear_caches() -> None:
    """Forget the in-process compiled loops and sample graphs (the disk cache is kept)."""
    _HORIZONS.clear()
    _SAMPLES.clear()


#: One-sample graphs built so far, by structure (for analyses that differentiate them).
_SAMPLES: dict = {}


def _settings_vector(plant, controller, friction, sensor, tau_max):
    fr = (friction or Friction()).vector()
    exact = isinstance(sensor.velocity, str) and sensor.velocity == "exact"
    return layouts.settings(len(controller.constants())).pack(
        plant=plant.to_vector(), friction=np.concatenate([fr, fr]),
        resolution=sensor.resolution(), tau_max=tau_max, velocity=0.0 if exact else 1.0,
        controller=controller.constants())


def _initial_augmented_state(controller, x0, u0, sensor):
    """``[x0, controller state, rate-estimator state]``: what the loop starts from.

    ``u0`` is the first sample's inputs (:data:`flexexo.sim.layouts.INPUT`).
    """
    u = layouts.INPUT.split(u0)
    angles = _quantize(np.concatenate([x0[0:2], x0[4:6]]) + u["noise"], sensor.resolution(), np)
    y0 = np.concatenate([angles[0:2], x0[2:4], angles[2:4], x0[6:8]])
    zest = sensor.estimator().initial_state(angles)
    return np.concatenate([x0, controller.initial_state(y0, u["r"]),
                           *[np.asarray(z, dtype=float).ravel() for z in zest]])


def _loss_of(rec, ref, t, meta):
    """The :class:`~flexexo.sim.loss.Loss` of a finished run's records, or None."""
    if meta.get("loss") is None or len(rec) == 0:
        return None
    blk = layouts.RECORD.split(rec)
    q = blk["x"][:, 0:2]
    return first_loss(t, q, ref[:, 0:2] - q, blk["tau"], np.asarray(meta["tau_max"], dtype=float),
                      LossCriterion(**meta["loss"]))


# --------------------------------------------------------------------------
# The loop
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class ClosedLoop:
    """A sampled-data closed loop: everything a run needs but the reference and the horizon.

    The fields are checked at construction, with the messages of
    :func:`~flexexo.sim.simulation.simulate`; ``dataclasses.replace(loop, plant=p)``
    gives the same loop around another arm. The sample time is the
    controller's ``Ts`` and nowhere else.

    Parameters
    ----------
    plant : Params
        The simulated arm (the controller has its own nominal model).
    controller : Controller
        PID, STSMC or ISTSMC; its ``Ts`` [s] is the loop's sample time.
    sensor : Sensor, optional
        Exact angles and rates by default (stored as ``Sensor()``).
    friction : Friction, optional
        Motor friction, the same on both motors; none by default.
    disturbances : sequence of ActuatorFault or ExternalTorque
        Faults and external torques; none by default (stored as a tuple).
    tau_max : float or (2,), optional
        Motor torque limit [N·m]; none by default. Stored as two floats,
        ``inf`` for no limit.
    integrator : {"rk4", "rk8"}, optional
        The fixed-step integrator between samples; None is the default of the
        case (:data:`~flexexo.sim.sample_graph.DEFAULT_INTEGRATOR`), resolved by
        :attr:`integrator_name` (so that replacing ``friction`` changes it).
    substeps : int, optional
        Steps of the integrator per sample; None is its default
        (:data:`~flexexo.sim.sample_graph.INTEGRATOR_SUBSTEPS`), resolved by
        :attr:`steps_per_sample`.
    bounds : (float, float)
        A run whose angles exceed ``bounds[0]`` [rad] or rates ``bounds[1]``
        [rad/s], or goes non-finite, is stopped as diverged; ``bounds[0]`` at
        most :data:`flexexo.model.trig.MAX_ANGLE_BOUND`. A property of the
        loop, not of a run: it says when the loop has failed, and every run of
        a batch shares it.
    loss : LossCriterion or None
        When a run has lost the arm (:class:`flexexo.sim.loss.LossCriterion`);
        None checks only ``bounds``. Like ``bounds``, the loop's.

    Raises
    ------
    ValueError
        If a field has the wrong type, shape or range.

    Examples
    --------
    One loop, run twice on another reference; the loop around a heavier arm
    shares its compiled code (same :meth:`structure`) but not its
    :meth:`settings`:

    >>> import dataclasses
    >>> from flexexo import Params, ISTSMC, Reference, Sine, Step
    >>> p = Params.paper()
    >>> loop = ClosedLoop(p, ISTSMC.paper(p))
    >>> loop.Ts, loop.integrator_name, loop.steps_per_sample
    (0.01, 'rk4', 5)
    >>> res = loop.run(Reference(Sine(-0.26, 0.5), Sine(0.35, 0.5)), T=1.0)
    >>> res.status, res.t.shape
    ('ok', (100,))
    >>> heavy = dataclasses.replace(loop, plant=dataclasses.replace(p, m2=1.1 * p.m2))
    >>> heavy.structure() == loop.structure(), bool(np.all(heavy.settings() == loop.settings()))
    (True, False)
    """

    plant: Params
    controller: Controller
    sensor: Sensor | None = None
    friction: Friction | None = None
    disturbances: tuple = ()
    tau_max: tuple | float | None = None
    integrator: str | None = None
    substeps: int | None = None
    bounds: tuple = DEFAULT_BOUNDS
    loss: LossCriterion | None = DEFAULT_LOSS

    def __post_init__(self):
        set_ = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731
        _integrator(self.integrator, self.friction is not None)
        if not isinstance(self.plant, Params):
            raise ValueError(f"plant: expected a flexexo.Params, got {type(self.plant).__name__}")
        if not isinstance(self.controller, Controller):
            raise ValueError(f"controller: expected a flexexo controller, got "
                             f"{type(self.controller).__name__}")
        self.controller._checked()
        s = self.substeps
        if s is not None and (isinstance(s, (bool, np.bool_))
                              or not isinstance(s, (int, np.integer)) or s < 1):
            raise ValueError(f"substeps: expected a positive integer, got {s!r}")
        if self.sensor is not None and not isinstance(self.sensor, Sensor):
            raise ValueError(f"sensor: expected a flexexo Sensor, got {type(self.sensor).__name__}")
        if self.friction is not None and not isinstance(self.friction, Friction):
            raise ValueError(f"friction: expected a flexexo Friction, got "
                             f"{type(self.friction).__name__}")
        set_("sensor", self.sensor or Sensor())
        set_("tau_max", tuple(_tau_max(self.tau_max).tolist()))
        set_("bounds", _bounds(self.bounds))
        set_("disturbances", _disturbances(self.disturbances))
        _loss(self.loss)

    # -- derived settings ----------------------------------------------------
    @property
    def Ts(self) -> float:
        """The sample time [s]: the controller's ``Ts``, the loop's only one."""
        return self.controller.Ts

    @property
    def integrator_name(self) -> str:
        """The integrator between samples: ``integrator``, or the default of the case."""
        return _integrator(self.integrator, self.friction is not None)

    @property
    def steps_per_sample(self) -> int:
        """Steps of :attr:`integrator_name` per sample: ``substeps``, or its default."""
        return _default_substeps(self.substeps, self.friction, self.integrator_name)

    @property
    def diag_labels(self) -> tuple:
        """Names and units of the controller's four diagnostics, as its results label them.

        ``(("e1", "rad"), …)`` for PID (the error and its integral), ``(("s1",
        "rad/s³"), …)`` for the sliding-mode laws (``s`` and ``z``):
        :data:`flexexo.sim.results.DIAG_LABELS`.
        """
        return DIAG_LABELS["pid" if isinstance(self.controller, PID) else "sliding"]

    # -- what is compiled, what is an input ------------------------------------
    def structure(self) -> tuple:
        """What the compiled sample graph is built from (its cache key).

        Returns
        -------
        tuple
            Hashable: the controller's
            :meth:`~flexexo.control.base.Controller.structure`, the substeps
            per sample, whether the plant has friction, the rate estimator
            (its repr: its constants are compiled in) and the integrator.
            Two loops with equal structures run one compiled loop; everything
            else is in :meth:`settings` or the run's inputs.
        """
        return _structure(self.controller, self.steps_per_sample, self.friction is not None,
                          self.sensor.estimator(), self.integrator_name)

    def settings(self) -> np.ndarray:
        """The run-time settings vector ``P`` (:func:`flexexo.sim.layouts.settings`).

        Returns
        -------
        numpy.ndarray
            The plant's parameters, the friction coefficients (both motors),
            the encoder resolution [rad], the torque limit [N·m], the rate flag
            (1 when the rates are estimated) and the controller's constants,
            which end with the sample time [s]. Changing any of them needs no
            new compiled code.
        """
        return _settings_vector(self.plant, self.controller, self.friction, self.sensor,
                                np.array(self.tau_max))

    def sample_function(self):
        """The one-sample graph ``sample(xa, u, P) -> (xa_next, rec)`` (a CasADi Function).

        Returns
        -------
        casadi.Function
            ``xa`` the augmented state (:meth:`augmented_layout`), ``u`` a
            row of :data:`~flexexo.sim.layouts.INPUT`, ``P`` :meth:`settings`,
            ``rec`` a row of :data:`~flexexo.sim.layouts.RECORD`. Built once per
            :meth:`structure`.
        """
        key = self.structure()
        if key not in _SAMPLES:
            _SAMPLES[key] = _sample_function(self.controller, self.steps_per_sample,
                                             self.friction is not None, self.sensor.estimator(),
                                             self.integrator_name)
        return _SAMPLES[key]

    def augmented_layout(self) -> layouts.Layout:
        """The layout of the loop's state ``xa``: plant, controller, rate estimator.

        Returns
        -------
        flexexo.sim.layouts.Layout
            :func:`flexexo.sim.layouts.augmented` of this controller and estimator.
        """
        return layouts.augmented(self.controller.n_state, self.sensor.estimator().n_state)

    def horizon(self, compile: bool = True) -> engine.Horizon:
        """The sample graph runnable over any horizon, compiled to C when possible.

        Parameters
        ----------
        compile : bool
            Compile to C when a compiler exists (else CasADi's virtual machine).

        Returns
        -------
        flexexo.sim.engine.Horizon
            Shared by every loop of equal :meth:`structure` (and ``compile``).
        """
        return _horizon(self.controller, self.steps_per_sample, compile,
                        self.friction is not None, self.sensor.estimator(), self.integrator_name)

    # -- a run -----------------------------------------------------------------
    def inputs(self, reference: Reference, n: int):
        """The input stream of ``n`` samples: reference, sensor noise, faults, external torques.

        Parameters
        ----------
        reference : Reference
            Joint reference.
        n : int
            Samples, at ``t = k·Ts``.

        Returns
        -------
        callable
            ``inputs(k0, k1)`` → rows ``k0 … k1 − 1`` of
            :data:`~flexexo.sim.layouts.INPUT`, asked for in order; ``.first()``
            the first row.
        """
        return _Inputs(reference, self.Ts, n, self.sensor, self.disturbances)

    def initial_state(self, x0, u0) -> np.ndarray:
        """The augmented state the loop starts from.

        Parameters
        ----------
        x0 : (8,) array_like
            The plant's state [rad, rad/s].
        u0 : (20,) array_like
            The first sample's inputs (a row of :data:`~flexexo.sim.layouts.INPUT`).

        Returns
        -------
        numpy.ndarray
            ``[x0, controller state, rate-estimator state]``
            (:meth:`augmented_layout`).
        """
        return _initial_augmented_state(self.controller, np.asarray(x0, dtype=float),
                                        np.asarray(u0, dtype=float), self.sensor)

    def _start(self, reference: Reference, T, x0):
        """The run's horizon, sample count and start, checked as ``simulate`` checks them."""
        if not isinstance(reference, Reference):
            raise ValueError(f"reference: expected a flexexo.Reference, got "
                             f"{type(reference).__name__}")
        Ts = self.Ts
        T = v.positive(T, "T")
        if T < Ts:
            raise ValueError(f"T: expected a horizon of at least one sample time Ts = {Ts}, "
                             f"got {T}")
        if not T / Ts <= engine.LLONG_MAX:  # the loop counts samples in a C long long
            raise ValueError(f"T: expected a horizon of at most {engine.LLONG_MAX} samples of "
                             f"Ts = {Ts} s, got T = {T!r} s ({T / Ts:.3g} samples)")
        return T, int(round(T / Ts)), self._x0(reference, x0)

    def _x0(self, reference, x0):
        if x0 is None:
            x0 = rest_state(reference.before(0.0)[0:2], self.plant)
            what = "x0 (by default at rest at q_r(0⁻))"
        else:
            x0 = v.as_vector(x0, "x0", 8)
            what = "x0"
        _check_start(x0, self.bounds, what)
        return x0

    def meta(self, reference: Reference, T: float, x0, method: str, every: int = 1) -> dict:
        """Settings of a run of this loop, as stored in its result and its file.

        Parameters
        ----------
        reference : Reference
            The run's reference.
        T : float
            Its horizon [s].
        x0 : (8,) numpy.ndarray
            Its initial state [rad, rad/s].
        method : str
            What runs it (``"compiled"``, ``"python"``, ``"compiled-batch"``).
        every : int
            Keep one sample in ``every``.

        Returns
        -------
        dict
            JSON-serializable: plant, controller, reference, ``T``, ``Ts``,
            substeps, sensor, friction, disturbances, ``tau_max``, ``x0``,
            method, version, and ``record_every`` (when above 1), the
            integrator and the loss criterion.
        """
        meta = {
            "plant": self.plant.to_dict(), "controller": self.controller.settings(),
            "reference": reference.describe(), "T": T, "Ts": self.Ts,
            "substeps": self.steps_per_sample, "sensor": self.sensor.describe(),
            "friction": None if self.friction is None else self.friction.__dict__.copy(),
            "disturbances": [{"type": type(d).__name__, **d.__dict__} for d in self.disturbances],
            "tau_max": list(self.tau_max), "x0": x0.tolist(), "method": method,
            "version": __version__}
        if every > 1:
            meta["record_every"] = every
        meta["integrator"] = self.integrator_name
        meta["loss"] = None if self.loss is None else self.loss.describe()
        return meta

    def run(self, reference: Reference, T: float, *, x0=None, method: str = "compiled",
            compile: bool = True, record_every: int = 1) -> SimulationResult:
        """Run the loop on ``reference`` for ``T`` seconds.

        Parameters
        ----------
        reference : Reference
            Joint reference ``q_r(t)`` and its derivatives.
        T : float
            Horizon [s]; ``round(T / Ts)`` samples are taken (``Ts`` the
            controller's), at most :data:`flexexo.sim.engine.LLONG_MAX`.
        x0 : (8,) array_like, optional
            Initial state [rad, rad/s]; by default at rest at ``q_r(0⁻)``
            (:func:`rest_state`).
        method : {"compiled", "python"}
            The compiled loop over the horizon, or the plain numpy loop.
        compile : bool
            With ``method="compiled"``, compile to C when a compiler exists.
        record_every : int
            Keep one sample in ``record_every``.

        Returns
        -------
        SimulationResult
            As :func:`flexexo.sim.simulation.simulate` returns (which builds
            the loop and calls this).

        Raises
        ------
        ValueError
            If an argument has the wrong type, shape or range, or the kept
            samples would not fit in memory.

        Examples
        --------
        >>> from flexexo import Params, PID, Reference, Step
        >>> p = Params.paper()
        >>> res = ClosedLoop(p, PID.paper(), loss=None).run(Reference(Step(0.1), Step(0.1)), T=0.5)
        >>> float(res.t[1]), res.s is None, res.diag_labels[0]
        (0.01, True, ('e1', 'rad'))
        """
        compile = _compile_flag(compile)
        v.choice(method, "method", {"compiled", "python"})
        T, n, x0 = self._start(reference, T, x0)
        every = _record_every(record_every)
        _check_memory(n, every, self.Ts)
        inputs = self.inputs(reference, n)
        if n <= engine.CHUNK:  # one chunk: the same inputs serve every run that shares them
            inputs = _shared_inputs(inputs)
        P = self.settings()
        self.controller.reset()
        xa0 = self.initial_state(x0, inputs.first())
        meta = self.meta(reference, T, x0, method, every)
        rec_inputs = _Recording(inputs, every)
        if method == "compiled":
            horizon = self.horizon(compile)
            run = engine.run_chunked(horizon, xa0, rec_inputs, n, P, every, self.bounds)
            if not horizon.compiled:  # compile=False, no compiler or an unusable cache
                meta["method"] = "vm"
        else:
            run = _python_loop(self.controller, self.steps_per_sample, xa0, rec_inputs, n, P,
                               every, self.bounds, self.sensor.estimator(), self.integrator_name)
        return self.finish(run, rec_inputs, n, meta)

    def finish(self, run, recording, n: int, meta: dict) -> SimulationResult:
        """The result of a run of this loop: its kept records, status and message.

        Every run is checked against the loss criterion named in ``meta["loss"]``
        (none if absent or None), a diverged one over the samples it kept inside
        the bounds: a lost run keeps the samples before the one at which its loss
        is declared, and a loss declared before the state left the bounds makes
        the run lost, not diverged.

        Parameters
        ----------
        run : (numpy.ndarray, int or None)
            The records (rows of :data:`~flexexo.sim.layouts.RECORD`) and the
            sample at which the state left the bounds, if it did.
        recording : object
            The run's input stream, which kept the reference of the recorded
            samples (``recording.reference(rows)``).
        n : int
            Samples the run was to take.
        meta : dict
            The run's :meth:`meta`; completed here (status, loss, divergence).

        Returns
        -------
        SimulationResult
        """
        rec, stopped = run
        Ts, bounds = self.Ts, self.bounds
        every = meta.get("record_every", 1)
        t = (np.arange(len(rec)) * every) * Ts  # the same floats as the full run's t[::every]
        ref = recording.reference(len(rec))
        # the earlier event decides: an arm lost before the state leaves the bounds is lost then
        lost = _loss_of(rec, ref, t, meta)
        if lost is not None:
            status = "lost"
            message = (f"lost at t = {lost.t:.4g} s: {lost.reason}; the result stops at the "
                       f"sample before")
            # copies: the samples after the loss are not kept alive behind a view
            rec, ref, t = rec[:lost.index].copy(), ref[:lost.index].copy(), t[:lost.index].copy()
            meta["lost"] = {"t": lost.t, "since": lost.since, "reason": lost.reason}
        elif stopped is None:
            status = "ok"
            kept = "" if every == 1 else f", kept {len(rec)} (one in {every})"
            message = f"completed {n} samples to t = {n * Ts:.4g} s{kept}"
        else:
            status = "diverged"
            meta["diverged"] = {"t": stopped * Ts}
            message = (f"diverged at t = {stopped * Ts:.4g} s: the state went non-finite or left "
                       f"the bounds |angle| <= {bounds[0]} rad, |rate| <= {bounds[1]} rad/s; "
                       f"the result stops at the last sample inside them")
        meta["status"] = status
        blk = layouts.RECORD.split(rec)
        return SimulationResult(t=t, x=blk["x"], y=blk["y"], tau=blk["tau"],
                                tau_applied=blk["tau_applied"], ref=ref, diag=blk["diag"],
                                status=status, message=message, meta=meta,
                                diag_labels=self.diag_labels)

    def replace(self, **changes) -> "ClosedLoop":
        """``dataclasses.replace(self, **changes)``: the same loop with some fields changed.

        Parameters
        ----------
        **changes
            New field values, by name.

        Returns
        -------
        ClosedLoop
            Checked as at construction; ``self`` is unchanged.
        """
        return dataclasses.replace(self, **changes)
