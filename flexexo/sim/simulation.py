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

Many runs at once: :func:`flexexo.sim.batch.simulate_batch`. The classes a run
is made of live in :mod:`flexexo.sim.disturbances`, :mod:`flexexo.control.sensors` and
:mod:`flexexo.sim.results`, and are importable from here too.
"""
from __future__ import annotations

import functools

import numpy as np

from flexexo import _validation as v
from flexexo._version import __version__
from flexexo.sim import engine, layouts
from flexexo.sim.loss import DEFAULT_LOSS, LossCriterion, first_loss
from flexexo.model.trig import MAX_ANGLE_BOUND
from flexexo.control import Controller
from flexexo.sim.disturbances import ActuatorFault, ExternalTorque, Friction
from flexexo.model.dynamics import casadi_function, gravity_vector
from flexexo.model.params import Params
from flexexo.sim.references import Reference
from flexexo.sim.results import STATE_LABELS, STATE_UNITS, SimulationResult, load_result
from flexexo.sim.sample_graph import (DEFAULT_SUBSTEPS, _STEPS, _integrator, _quantize,
                                  _sample_function, _substeps, integrate_zoh, zoh_step)
from flexexo.control.sensors import Sensor

__all__ = ["simulate", "rest_state"]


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


_HORIZONS: dict = {}


def _horizon(controller: Controller, substeps: int, compile: bool,
             with_friction: bool = True, estimator=None, integrator=None) -> engine.Horizon:
    """The sample Function made runnable over any horizon, compiled to C when possible.

    The cache key is the controller's structure (everything that is not an
    input of the law), so runs that differ only in gains, models, sample
    times, plants, friction or sensor levels share one compiled loop; the
    horizon ``T`` is not part of it. ``integrator`` None is the default of the case.
    """
    estimator = estimator if estimator is not None else Sensor().estimator()
    integrator = _integrator(integrator, with_friction)
    # The estimator's constants are baked into the graph: its repr (all its fields) is in the
    # key. The sample time is not: it is an input (the controller's last constant).
    key = (controller.structure(), substeps, compile, with_friction, repr(estimator), integrator)
    if key not in _HORIZONS:
        fn = _sample_function(controller, substeps, with_friction, estimator, integrator)
        # Verified against its recorded sha256 and its permissions before loading; an
        # unusable cache (which warns once) or no compiler leaves the CasADi VM.
        _HORIZONS[key] = engine.horizon_for(fn, compile)
    return _HORIZONS[key]


def _clear_caches() -> None:
    """Forget the in-process compiled loops (the disk cache is kept)."""
    _HORIZONS.clear()


# --------------------------------------------------------------------------
# Public entry points
# --------------------------------------------------------------------------

def _settings_vector(plant, controller, friction, sensor, tau_max):
    fr = (friction or Friction()).vector()
    exact = isinstance(sensor.velocity, str) and sensor.velocity == "exact"
    return layouts.settings(len(controller.constants())).pack(
        plant=plant.to_vector(), friction=np.concatenate([fr, fr]),
        resolution=sensor.resolution(), tau_max=tau_max, velocity=0.0 if exact else 1.0,
        controller=controller.constants())


class _Inputs:
    """The loop's inputs (:data:`flexexo.sim.layouts.INPUT`), made chunk by chunk, in order.

    The noise is drawn from one generator in sample order, so a run's inputs do
    not depend on how it is chunked.
    """

    def __init__(self, reference, Ts, n, sensor, disturbances):
        # ``disturbances`` as _disturbances() returns it: a tuple, already checked.
        self.reference, self.Ts, self.n = reference, Ts, n
        self.sensor, self.disturbances = sensor, tuple(disturbances)
        self._rng = np.random.default_rng(sensor.seed)
        self._next = 0
        self._offset = np.zeros(4)
        if sensor.zero_offset:
            # A constant shift before quantization: the encoder's zero at a random fraction of a count.
            self._offset = (np.random.default_rng([sensor.seed, 1]).uniform(-0.5, 0.5, 4)
                            * sensor.resolution())

    def __call__(self, k0: int, k1: int) -> np.ndarray:
        if k0 != self._next:
            raise RuntimeError(f"internal: inputs asked for samples {k0}… out of order "
                               f"(next is {self._next})")
        self._next = k1
        t = np.arange(k0, k1) * self.Ts
        m = len(t)
        U = np.zeros((m, layouts.INPUT.size))
        blk = layouts.INPUT.split(U)
        blk["r"][:] = self.reference.at(t)
        if self.sensor.noise_std > 0:
            blk["noise"][:] = self._rng.normal(0.0, self.sensor.noise_std, (m, 4))
        blk["noise"][:] += self._offset
        blk["gain"][:] = 1.0
        for d in self.disturbances:
            if isinstance(d, ActuatorFault):
                blk["gain"][t >= d.t - 1e-12] = d.gain
            else:
                on = (t >= d.t_start - 1e-12) & (t < d.t_end - 1e-12)
                blk["w"][on] += d.torque
        return U

    def first(self) -> np.ndarray:
        """The first sample's inputs, without consuming the stream."""
        return _Inputs(self.reference, self.Ts, 1, self.sensor, self.disturbances)(0, 1)[0]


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


def _record_every(record_every) -> int:
    # At most C's long long, the compiled loop's type for it (ctypes would wrap 2**64 to 0).
    if isinstance(record_every, (bool, np.bool_)) or not isinstance(record_every, (int, np.integer)) \
            or not 1 <= record_every <= engine.LLONG_MAX:
        raise ValueError(f"record_every: expected an integer from 1 to {engine.LLONG_MAX} (keep "
                         f"one sample in that many), got {record_every!r}")
    return int(record_every)


def _compile_flag(compile) -> bool:
    """``compile``, which must be a bool (a string such as ``"no"`` would read as true)."""
    if not isinstance(compile, (bool, np.bool_)):
        raise ValueError(f"compile: expected a bool, got {compile!r}")
    return bool(compile)


def _check(plant, controller, reference, T, substeps, sensor, friction, tau_max, x0, method,
           bounds):
    if not isinstance(plant, Params):
        raise ValueError(f"plant: expected a flexexo.Params, got {type(plant).__name__}")
    if not isinstance(controller, Controller):
        raise ValueError(f"controller: expected a flexexo controller, got {type(controller).__name__}")
    controller._checked()
    if not isinstance(reference, Reference):
        raise ValueError(f"reference: expected a flexexo.Reference, got {type(reference).__name__}")
    T = v.positive(T, "T")
    if T < controller.Ts:
        raise ValueError(f"T: expected a horizon of at least one sample time Ts = {controller.Ts}, got {T}")
    if not T / controller.Ts <= engine.LLONG_MAX:  # the loop counts samples in a C long long
        raise ValueError(f"T: expected a horizon of at most {engine.LLONG_MAX} samples of "
                         f"Ts = {controller.Ts} s, got T = {T!r} s ({T / controller.Ts:.3g} "
                         f"samples)")
    if isinstance(substeps, (bool, np.bool_)) or not isinstance(substeps, (int, np.integer)) \
            or substeps < 1:
        raise ValueError(f"substeps: expected a positive integer, got {substeps!r}")
    if sensor is not None and not isinstance(sensor, Sensor):
        raise ValueError(f"sensor: expected a flexexo Sensor, got {type(sensor).__name__}")
    if friction is not None and not isinstance(friction, Friction):
        raise ValueError(f"friction: expected a flexexo Friction, got {type(friction).__name__}")
    tau_max = _tau_max(tau_max)
    v.choice(method, "method", {"compiled", "python"})
    bounds = _bounds(bounds)
    if x0 is None:
        x0 = rest_state(reference.before(0.0)[0:2], plant)
        what = "x0 (by default at rest at q_r(0⁻))"
    else:
        x0 = v.as_vector(x0, "x0", 8)
        what = "x0"
    _check_start(x0, bounds, what)
    return T, sensor or Sensor(), tau_max, x0, bounds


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


#: Bytes a run takes at its peak per recorded sample: the chunks' records, their joined copy
#: and the result's arrays. Measured 362–366 (maximum resident size over 0.5 and 2 million
#: samples, Case 4 on the compiled path); a tenth more, so that a run the check admits completes.
_PEAK_BYTES_PER_RECORD = 400


def _available_memory() -> float | None:
    """Bytes this process may still use: free memory, or the address-space limit left."""
    import resource

    avail = None
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    avail = float(line.split()[1]) * 1024
    except OSError:
        pass
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY:
        try:
            with open("/proc/self/statm") as f:
                used = float(f.read().split()[0]) * resource.getpagesize()
        except OSError:
            used = 0.0
        left = soft - used
        avail = left if avail is None else min(avail, left)
    return avail


def _check_memory(n: int, every: int, Ts: float) -> None:
    """Refuse up front a run whose records would not fit in memory."""
    rows = -(-n // every)
    need = rows * _PEAK_BYTES_PER_RECORD
    avail = _available_memory()
    if avail is None or need <= 0.8 * avail:
        return
    fit = max(1, int(0.8 * avail // _PEAK_BYTES_PER_RECORD))
    suggest = -(-n // fit)
    raise ValueError(
        f"T: expected a run whose records fit in memory; {n} samples recorded every {every} "
        f"would keep {rows} records ({need / 2**30:.3g} GiB), more than the "
        f"{avail / 2**30:.3g} GiB available. Pass record_every={suggest} or more (one sample "
        f"in {suggest}, every {suggest * Ts:.4g} s), or a shorter T")


def simulate(plant: Params, controller: Controller, reference: Reference, T: float, *,
             x0=None, substeps: int | None = None, sensor: Sensor | None = None,
             friction: Friction | None = None, disturbances=(), tau_max=None,
             bounds=(50.0, 500.0), method: str = "compiled", compile: bool = True,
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
        holding gravity (:func:`rest_state`), so a step at ``t0 = 0`` is a step.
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
    integrator = _integrator(integrator, friction is not None)
    substeps = _default_substeps(substeps, friction, integrator)
    T, sensor, tau_max, x0, bounds = _check(plant, controller, reference, T, substeps, sensor,
                                            friction, tau_max, x0, method, bounds)
    disturbances = _disturbances(disturbances)
    every = _record_every(record_every)
    Ts = controller.Ts
    n = int(round(T / Ts))
    _check_memory(n, every, Ts)
    inputs = _Inputs(reference, Ts, n, sensor, disturbances)
    if n <= engine.CHUNK:  # one chunk: the same inputs serve every run that shares them
        inputs = _shared_inputs(inputs)
    P = _settings_vector(plant, controller, friction, sensor, tau_max)
    controller.reset()
    xa0 = _initial_augmented_state(controller, x0, inputs.first(), sensor)
    meta = _meta(plant, controller, reference, T, substeps, sensor, friction, disturbances,
                 tau_max, x0, method)
    if every > 1:
        meta["record_every"] = every
    meta["integrator"] = integrator
    meta["loss"] = None if _loss(loss) is None else loss.describe()
    rec_inputs = _Recording(inputs, every)
    if method == "compiled":
        horizon = _horizon(controller, substeps, compile, friction is not None,
                           sensor.estimator(), integrator)
        run = engine.run_chunked(horizon, xa0, rec_inputs, n, P, every, bounds)
        if not horizon.compiled:  # compile=False, no compiler or an unusable cache
            meta["method"] = "vm"
    else:
        run = _python_loop(controller, Ts, substeps, xa0, rec_inputs, n, P, every,
                           bounds, sensor.estimator(), integrator)
    return _finish(run, rec_inputs, Ts, n, bounds, meta)


class _Whole:
    """All the inputs of a one-chunk run, made once (read-only)."""

    def __init__(self, U, first):
        self.U, self._first = U, first

    def __call__(self, k0, k1):
        return self.U[k0:k1]

    def first(self):
        return self._first


@functools.lru_cache(maxsize=32)
def _inputs_of(reference, Ts, n, sensor, disturbances) -> _Whole:
    made = _Inputs(reference, Ts, n, sensor, disturbances)
    U = made(0, n)
    U.flags.writeable = False
    return _Whole(U, U[0].copy())


def _shared_inputs(inputs: "_Inputs"):
    """The inputs of ``inputs``' run, from a small cache keyed by everything they depend on.

    A parameter study runs many plants or gains on one reference, sensor and set of
    disturbances: their inputs are the same floats, made once. Settings that cannot be
    hashed are made afresh.
    """
    key = (inputs.reference, float(inputs.Ts), inputs.n, inputs.sensor, inputs.disturbances)
    try:
        return _inputs_of(*key)
    except TypeError:  # something unhashable in the settings
        return inputs


class _Recording:
    """An input stream that keeps the reference of the samples a run records (every ``every``-th)."""

    def __init__(self, inputs, every: int):
        self.inputs, self.every, self.refs = inputs, every, []

    def __call__(self, k0, k1):
        U = self.inputs(k0, k1)
        first = -k0 % self.every  # first recorded row of this chunk
        self.refs.append(U[first::self.every, layouts.INPUT.slice("r")].copy())
        return U

    def reference(self, rows: int) -> np.ndarray:
        """The reference of the first ``rows`` recorded samples, (rows, 10)."""
        return np.concatenate(self.refs)[:rows] if self.refs else np.zeros((0, 10))


def _meta(plant, controller, reference, T, substeps, sensor, friction, disturbances, tau_max,
          x0, method) -> dict:
    """Settings of a run, as stored in its result and its file."""
    return {
        "plant": plant.to_dict(), "controller": controller.settings(),
        "reference": reference.describe(), "T": T, "Ts": controller.Ts, "substeps": substeps,
        "sensor": sensor.describe(),
        "friction": None if friction is None else friction.__dict__.copy(),
        "disturbances": [{"type": type(d).__name__, **d.__dict__} for d in disturbances],
        "tau_max": tau_max.tolist(), "x0": x0.tolist(), "method": method,
        "version": _version()}


def _python_loop(controller, Ts, substeps, xa0, inputs, n, P, every, bounds, estimator,
                 integrator="rk4"):
    """The loop written out in numpy, one sample at a time (same results as the engine's).

    The plant is integrated by the same Runge–Kutta steps (``integrator``, a name) as
    the sample graph's, written over numpy arrays.
    """
    step = _STEPS[integrator][0]
    aug = layouts.augmented(controller.n_state, estimator.n_state)
    xa = aug.split(np.array(xa0, dtype=float))
    x, xc = xa["x"].copy(), xa["xc"].copy()
    zest = [xa[f"est{i}"].copy() for i in range(estimator.n_state)]
    cfg = layouts.settings(len(controller.constants())).split(np.asarray(P, dtype=float))
    fric = (cfg["friction"][0:5], cfg["friction"][5:10])
    plant = casadi_function("plant_rhs")
    rows, stopped = [], None
    for k0 in range(0, n, engine.CHUNK):
        U = inputs(k0, min(n, k0 + engine.CHUNK))
        for j, row in enumerate(U):
            u = layouts.INPUT.split(row)
            state = layouts.RECORD.pack(x=x, y=np.zeros(8), tau=np.zeros(2),
                                        tau_applied=np.zeros(2), diag=np.zeros(4))
            if engine.first_outside(state[None, :], bounds) is not None:
                stopped = k0 + j  # the state left the bounds: nothing is measured from it
                break
            meas = _quantize(np.concatenate([x[0:2], x[4:6]]) + u["noise"], cfg["resolution"], np)
            zest_next, est_rates = estimator.update(zest, meas, Ts, xp=np)
            rates = (np.asarray(est_rates, dtype=float) if cfg["velocity"][0] > 0
                     else np.concatenate([x[2:4], x[6:8]]))
            y = np.concatenate([meas[0:2], rates[0:2], meas[2:4], rates[2:4]])
            tau, xc_next, diag = (np.array(a, dtype=float).ravel()
                                  for a in controller.law(xc, y, u["r"], cfg["controller"]))
            tau_app = np.clip(u["gain"] * tau, -cfg["tau_max"], cfg["tau_max"])

            def f(xs):
                tf = np.array([Friction.torque(xs[6], fric[0]), Friction.torque(xs[7], fric[1])])
                return np.array(plant(xs, tau_app, u["w"] - np.array([0, 0, *tf]), cfg["plant"]),
                                dtype=float).ravel()

            rec = layouts.RECORD.pack(x=x, y=y, tau=tau, tau_applied=tau_app, diag=diag)
            if engine.first_outside(rec[None, :], bounds) is not None:
                stopped = k0 + j  # stop at once: never integrate a state already out of bounds
                break
            if (k0 + j) % every == 0:
                rows.append(rec)
            with np.errstate(all="ignore"):
                x = step(f, x, Ts / substeps, substeps)
            xc, zest = xc_next, [np.asarray(z, dtype=float).ravel() for z in zest_next]
        if stopped is not None:
            break
    rec = np.array(rows).reshape(-1, layouts.RECORD.size)
    return rec, stopped


def _finish(run, recording, Ts, n, bounds, meta):
    """The result of a run: its kept records, status and message.

    Every run is checked against the loss criterion named in ``meta["loss"]``
    (none if absent or None), a diverged one over the samples it kept inside
    ``bounds``: a lost run keeps the samples before the one at which its loss
    is declared, and a loss declared before the state left the bounds makes
    the run lost, not diverged.
    """
    rec, stopped = run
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
        message = (f"diverged at t = {stopped * Ts:.4g} s: the state went non-finite or left the "
                   f"bounds |angle| <= {bounds[0]} rad, |rate| <= {bounds[1]} rad/s; "
                   f"the result stops at the last sample inside them")
    meta["status"] = status
    blk = layouts.RECORD.split(rec)
    return SimulationResult(t=t, x=blk["x"], y=blk["y"], tau=blk["tau"],
                            tau_applied=blk["tau_applied"], ref=ref,
                            diag=blk["diag"], status=status, message=message, meta=meta)


def _loss_of(rec, ref, t, meta):
    """The :class:`~flexexo.sim.loss.Loss` of a finished run's records, or None."""
    if meta.get("loss") is None or len(rec) == 0:
        return None
    blk = layouts.RECORD.split(rec)
    q = blk["x"][:, 0:2]
    return first_loss(t, q, ref[:, 0:2] - q, blk["tau"], np.asarray(meta["tau_max"], dtype=float),
                      LossCriterion(**meta["loss"]))


def _loss(loss):
    """``loss`` checked: a LossCriterion or None."""
    if loss is not None and not isinstance(loss, LossCriterion):
        raise ValueError(f"loss: expected a flexexo.LossCriterion or None, got {loss!r}")
    return loss


def _version():
    return __version__

