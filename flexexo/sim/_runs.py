"""The pieces of one run over a horizon, shared by :mod:`~flexexo.sim.closed_loop`,
:mod:`~flexexo.sim.simulation` and :mod:`~flexexo.sim.batch`.

The loop's input stream (:data:`flexexo.sim.layouts.INPUT`, made chunk by chunk
in sample order), the recording of the reference of the kept samples, the
memory check made before a run, the check of the run's own options, and the
plain numpy loop of ``method="python"``. What the loop *is* (plant, controller,
sensor, …) lives in :class:`flexexo.sim.closed_loop.ClosedLoop`; the sample
time is always its controller's, read here from where it is passed or from the
settings vector's last constant (as the sample graph reads it).
"""
from __future__ import annotations

import functools

import numpy as np

from flexexo.model.dynamics import casadi_function
from flexexo.sim import engine, layouts
from flexexo.sim.disturbances import ActuatorFault, Friction
from flexexo.sim.sample_graph import _STEPS, _quantize



class _Inputs:
    """The loop's inputs (:data:`flexexo.sim.layouts.INPUT`), made chunk by chunk, in order.

    The noise is drawn from one generator in sample order, so a run's inputs do
    not depend on how it is chunked. ``Ts`` is the controller's sample time, the
    spacing of the time grid ``t = k·Ts``.
    """

    def __init__(self, reference, Ts, n, sensor, disturbances):
        # ``disturbances`` as ClosedLoop holds them: a tuple, already checked.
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
    """Refuse up front a run whose records would not fit in memory (``Ts`` [s] for the message)."""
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


def _python_loop(controller, substeps, xa0, inputs, n, P, every, bounds, estimator,
                 integrator="rk4"):
    """The loop written out in numpy, one sample at a time (same results as the engine's).

    The plant is integrated by the same Runge–Kutta steps (``integrator``, a name) as
    the sample graph's, written over numpy arrays. The sample time is read where the
    graph reads it: the last of the controller's constants in ``P``.
    """
    step = _STEPS[integrator][0]
    aug = layouts.augmented(controller.n_state, estimator.n_state)
    xa = aug.split(np.array(xa0, dtype=float))
    x, xc = xa["x"].copy(), xa["xc"].copy()
    zest = [xa[f"est{i}"].copy() for i in range(estimator.n_state)]
    cfg = layouts.settings(len(controller.constants())).split(np.asarray(P, dtype=float))
    Ts = float(cfg["controller"][-1])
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
