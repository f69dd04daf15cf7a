"""Many closed-loop runs at once: local worker processes, or a Dask cluster."""
from __future__ import annotations

import dataclasses
import itertools
import pickle
from collections.abc import Iterable

import numpy as np

from flexexo.sim import engine, lanes, layouts
from flexexo.control import Controller
from flexexo.sim.references import Reference
from flexexo.model.dynamics import casadi_function
from flexexo.model.params import PARAM_NAMES, Params
from flexexo.sim.closed_loop import DEFAULT_BOUNDS, ClosedLoop, _check_start
from flexexo.sim.loss import DEFAULT_LOSS
from flexexo.sim.results import SimulationResultList
from flexexo.sim._runs import _check_memory, _compile_flag, _record_every, _Recording

__all__ = ["simulate_batch", "SCHEDULER_TIMEOUT"]

#: How long connecting to a Dask scheduler may take [s] before ``simulate_batch`` gives up:
#: a scheduler answers its connection at once with a handshake of a few dozen bytes.
SCHEDULER_TIMEOUT = 10.0
#: The largest first frame a scheduler's handshake may announce [bytes]; anything larger
#: is not a Dask handshake (an HTTP reply read as one announces exabytes).
_HANDSHAKE_MAX = 1 << 20


#: The jobs of the calls under way, by id: filled before a pool forks (the children inherit
#: it) and emptied when the call ends. Each call has its own entry, so calls in several
#: threads, or a ``summary`` that runs a batch itself, never see another call's job.
_JOBS: dict[int, dict] = {}
_JOB_IDS = itertools.count()

#: A batch computes the inputs once for all its runs when they take at most this many bytes.
_SHARED_INPUT_BYTES = 64 * 2**20
#: Bytes of records a block of runs side by side may hold at once (a block is at most 64 runs).
_BLOCK_RECORD_BYTES = 256 * 2**20


def _recording(job):
    if job["U"] is not None:
        U = job["U"]
        source = lambda k0, k1: U[k0:k1]  # noqa: E731 -- the batch's shared inputs
    else:
        source = job["loop"].inputs(job["reference"], job["n"])
    return _Recording(source, job["every"])


def _result(job, i, run, recording):
    # Each result owns its metadata (the shared parts are not aliased between results); a
    # pickle round trip is a deep copy several times faster than copy.deepcopy.
    meta = pickle.loads(pickle.dumps(job["meta"][i], pickle.HIGHEST_PROTOCOL))
    if not job["horizon"].compiled:  # what ran here: CasADi's VM, not compiled code
        meta["method"] = "vm-batch"
    res = job["loop"].finish(run, recording, job["n"], meta)
    return res if job["summary"] is None else job["summary"](res)


def _batch_run(job, i):
    """Run ``i`` of the batch ``job``, alone: its result, or ``summary(result)``."""
    recording = _recording(job)
    run = engine.run_chunked(job["horizon"], job["xa0"][i], recording, job["n"], job["P"][i],
                             job["every"], job["loop"].bounds)
    return _result(job, i, run, recording)


def _rest_states(plants, q) -> np.ndarray:
    """:func:`~flexexo.sim.closed_loop.rest_state` of every plant at ``q``, in one mapped call."""
    m = len(plants)
    x = np.zeros((8, m))
    x[0:2] = np.asarray(q, dtype=float)[:, None]
    p = np.column_stack([pl.to_vector() for pl in plants])
    G = np.array(casadi_function("gravity_vector").map(m)(x, p), dtype=float)  # (2, m)
    K = p[[PARAM_NAMES.index("K1"), PARAM_NAMES.index("K2")]]
    out = np.zeros((m, 8))
    out[:, 0:2] = x[0:2].T
    out[:, 4:6] = (x[0:2] + G / K).T
    return out


def _batch_block(job, indices):
    """The runs ``indices`` of the batch ``job``: side by side on the lanes when they can be."""
    rows = engine._records_in(0, job["n"], job["every"])
    fits = len(indices) * rows * layouts.RECORD.size * 8 <= _BLOCK_RECORD_BYTES
    if len(indices) > 1 and fits and job["horizon"].lanes() is not None:
        recording = _recording(job)  # the inputs, and so the references, are shared
        idx = [int(i) for i in indices]
        runs = engine.run_batch(job["horizon"], [job["xa0"][i] for i in idx], recording,
                                job["n"], [job["P"][i] for i in idx], job["every"],
                                job["loop"].bounds)
        return [_result(job, i, run, recording) for i, run in zip(idx, runs)]
    return [_batch_run(job, int(i)) for i in indices]


def _sendable(summary):
    """``summary``, raising instead of an exception that could not come back from a worker.

    A worker process sends an exception back pickled; one that does not
    unpickle (an ``__init__`` with other arguments than its ``args``) would
    leave the call waiting forever, so it is replaced by a :class:`RuntimeError`
    naming it. Exceptions that do come back pass through as themselves.
    """
    if summary is None:
        return None

    def call(result):
        try:
            return summary(result)
        except Exception as exc:
            try:
                pickle.loads(pickle.dumps(exc, pickle.HIGHEST_PROTOCOL))
            except Exception:
                raise RuntimeError(f"summary raised {type(exc).__name__}: {exc} (not picklable, "
                                   f"so not sent back as itself)") from None
            raise
    return call


def _block_of(job_id, indices):
    """The runs ``indices`` of the job ``job_id`` of :data:`_JOBS` (in a forked worker)."""
    job = _JOBS[job_id]
    return _batch_block({**job, "summary": _sendable(job["summary"])}, indices)


def _dask_block(job, indices):
    """One block of a batch on a Dask worker: the loop is built (or found) in that process.

    The horizon goes into a copy of the job, so blocks run at once in one
    worker's threads share nothing but the read-only job they were sent.
    """
    return _batch_block({**job, "horizon": job["loop"].horizon(job["compile"]),
                         "summary": _sendable(job["summary"])}, indices)


def _probe_scheduler(address: str, timeout: float) -> None:
    """Refuse, within ``timeout``, an address where no Dask scheduler answers.

    A scheduler sends its handshake as soon as a connection is accepted; its first 8 bytes are
    the frames' length, little-endian. A silent service (an HTTP server waits for a request)
    times out, and one that answers with anything else is refused before distributed reads a
    length out of it. Only plain TCP addresses are probed; others go to distributed as given.
    """
    import socket
    import struct

    rest = address[len("tcp://"):] if address.startswith("tcp://") else address
    if "://" in rest:
        return
    host, sep, port = rest.rpartition(":")
    if not sep or not port.isdigit():
        raise ValueError(f"scheduler: expected a Dask scheduler address such as "
                         f"'tcp://host:8786', got {address!r}")
    host = host.strip("[]") or "127.0.0.1"
    try:
        with socket.create_connection((host, int(port)), timeout=timeout) as sock:
            sock.settimeout(timeout)
            head = b""
            while len(head) < 8:
                chunk = sock.recv(8 - len(head))
                if not chunk:
                    break
                head += chunk
    except socket.timeout:
        raise ValueError(f"scheduler: no Dask scheduler answered at {address!r} within "
                         f"{timeout:g} s (a silent service, or not a scheduler: is it the "
                         f"dashboard's port?)") from None
    except OSError as exc:
        raise ValueError(f"scheduler: cannot connect to a Dask scheduler at {address!r}: "
                         f"{exc.strerror or exc}") from None
    n = struct.unpack("<Q", head)[0] if len(head) == 8 else 0
    if not 0 < n <= _HANDSHAKE_MAX:
        raise ValueError(f"scheduler: expected a Dask scheduler at {address!r}, but the service "
                         f"there answered {head[:8]!r}, which is not a Dask handshake")


def _dask_map(scheduler, job, blocks, timeout: float = SCHEDULER_TIMEOUT):
    """Run the blocks on a Dask cluster, in order; ``scheduler`` an address or a Client."""
    try:
        from distributed import Client
    except ImportError as exc:
        raise ImportError("simulate_batch(scheduler=...): expected dask.distributed to be "
                          "installed (pip install distributed)") from exc
    own = not isinstance(scheduler, Client)
    if own and not isinstance(scheduler, str):
        raise ValueError(f"scheduler: expected a Dask scheduler address such as "
                         f"'tcp://host:8786' or a distributed.Client, got {scheduler!r}")
    if own:
        _probe_scheduler(scheduler, timeout)
    client = Client(scheduler, timeout=timeout) if own else scheduler
    try:
        # Sent once to every worker, whole and under a key of its own: a dict scattered as
        # such goes value by value under its own keys ("n", "loop", ...), which an earlier
        # call's release then drops under this call's blocks ("lost dependencies").
        [shared] = client.scatter([job], broadcast=True, hash=False)
        futures = [client.submit(_dask_block, shared, b, pure=False) for b in blocks]
        return client.gather(futures)
    finally:
        if own:
            client.close()


def simulate_batch(plants, controller: Controller, reference: Reference, T: float, *,
                   workers: int = 2, summary=None, scheduler=None,
                   scheduler_timeout: float = SCHEDULER_TIMEOUT, **kwargs) -> list:
    """Run :func:`~flexexo.sim.simulation.simulate` for many plants, split over worker processes.

    Every run shares the controller, the reference, the sensor and the
    disturbances; only the plant differs. The compiled loop is built once and
    the runs are shared among ``workers`` forked processes (one per core),
    or sent to a Dask cluster (``scheduler``). In each process the runs go
    side by side, :data:`flexexo.sim.lanes.LANES` plants in the vector registers
    at once (see :mod:`flexexo.sim.lanes`), and give bit for bit what each plant
    gives alone. Every keyword of
    :func:`~flexexo.sim.simulation.simulate` except ``method`` is accepted; each run
    starts at rest at ``q_r(0⁻)`` for its own plant unless ``x0`` is given.

    Parameters
    ----------
    plants : sequence of Params
        The simulated arms, at least one.
    controller : Controller
        Shared by every run; its ``Ts`` is the sample time.
    reference : Reference
        Joint reference, shared by every run.
    T : float
        Horizon [s]; ``round(T / Ts)`` samples are taken.
    workers : int
        Number of forked worker processes, >= 1; with 1, or where ``fork``
        is unavailable, the runs go one after the other in this process.
    summary : callable, optional
        ``summary(result) -> value``, called in the worker on each run's
        :class:`~flexexo.sim.results.SimulationResult`; the batch then returns these values, and
        no trajectory leaves the worker, so memory stays proportional to what
        ``summary`` returns (for example a few metrics). It must return
        something picklable. By default the full results are returned.
    scheduler : str or distributed.Client, optional
        A Dask scheduler's address (``"tcp://host:8786"``) or a connected
        ``distributed.Client``: the same blocks of runs go to the cluster's
        workers instead of local processes, and the results come back in the
        same order and, on one machine, bit for bit the same. Each worker
        process builds the compiled loop once (in its own cache folder: set
        ``FLEXEXO_CACHE`` on the workers if their home is shared). Libraries
        are compiled for each worker's CPU by its compiler, so results from
        workers on other machines may differ in the last bits. ``workers``
        is then ignored.
    scheduler_timeout : float
        How long connecting to ``scheduler`` may take [s] (an address only): a
        service that does not answer as a Dask scheduler within it, or
        answers otherwise, is refused with a ``ValueError`` naming
        ``scheduler``.
    **kwargs
        Keywords of :func:`~flexexo.sim.simulation.simulate`: ``x0``, ``substeps``, ``sensor``,
        ``friction``, ``disturbances``, ``tau_max``, ``bounds``, ``compile``,
        ``record_every``, ``integrator``, ``loss``.

    Returns
    -------
    SimulationResultList or list
        In the order of ``plants``: each run's :class:`~flexexo.sim.results.SimulationResult`,
        in a :class:`~flexexo.sim.results.SimulationResultList` (a list with
        ``statuses``, ``plot`` and ``to_pandas``)
        (the same content as a :func:`~flexexo.sim.simulation.simulate` call with the same
        arguments, except ``meta["method"]``: ``"compiled-batch"``, or ``"vm-batch"`` where
        CasADi's VM ran the loop); with ``summary``, a plain list of
        ``summary`` of each.

    Raises
    ------
    ValueError
        If ``plants`` is not a sequence of Params or is empty, ``method`` or
        an unknown keyword is given,
        ``workers`` is not a positive integer, ``summary`` is not callable,
        ``scheduler`` is neither an address nor a Client, or :func:`~flexexo.sim.simulation.simulate`
        would reject an argument.
    RuntimeError
        If ``summary`` raises, in a worker process or on a Dask worker, an
        exception that cannot be pickled and so cannot come back as itself
        (it is named in the message); other exceptions come back as themselves.

    Examples
    --------
    The largest joint error after 2 s [deg] of three arms whose second link
    is 0, 10 and 20 % heavier than the controller's model, without keeping
    their trajectories (Table 2's gains do not absorb that much mismatch):

    >>> import dataclasses
    >>> from flexexo import Params, ISTSMC, Reference, Sine, simulate_batch
    >>> p = Params.paper()
    >>> arms = [dataclasses.replace(p, m2=p.m2 * f) for f in (1.0, 1.1, 1.2)]
    >>> r = Reference(Sine(-0.26, 0.5), Sine(0.35, 0.5))
    >>> late_error = lambda res: round(float(np.degrees(abs(res.error[res.t >= 2]).max())), 1)
    >>> simulate_batch(arms, ISTSMC.paper(p), r, T=5.0, workers=1, summary=late_error)
    [0.1, 36.4, 42.9]
    """
    import multiprocessing

    if isinstance(plants, (Params, str, bytes)) or not isinstance(plants, Iterable):
        raise ValueError(f"plants: expected a sequence of flexexo.Params, got "
                         f"{type(plants).__name__}")
    plants = list(plants)
    if not plants:
        raise ValueError("plants: expected at least one Params, got an empty sequence")
    for i, plant in enumerate(plants):  # every entry, before anything uses one
        if not isinstance(plant, Params):
            raise ValueError(f"plants: expected a sequence of flexexo.Params, got "
                             f"{type(plant).__name__} at index {i}")
    if "method" in kwargs:
        raise ValueError("method: simulate_batch always runs the compiled path")
    allowed = {"x0", "substeps", "sensor", "friction", "disturbances", "tau_max", "bounds",
               "compile", "record_every", "integrator", "loss"}
    unknown = set(kwargs) - allowed
    if unknown:
        raise ValueError(f"simulate_batch: unknown keyword(s) {sorted(unknown)}; expected some of {sorted(allowed)}")
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise ValueError(f"workers: expected a positive integer, got {workers!r}")
    if summary is not None and not callable(summary):
        raise ValueError(f"summary: expected a callable taking a SimulationResult, got {summary!r}")
    if (isinstance(scheduler_timeout, bool) or not isinstance(scheduler_timeout, (int, float))
            or not 0 < scheduler_timeout < float("inf")):
        raise ValueError(f"scheduler_timeout: expected a positive number of seconds, got "
                         f"{scheduler_timeout!r}")
    if isinstance(scheduler, str) and not scheduler.strip():
        raise ValueError(f"scheduler: expected a Dask scheduler address such as "
                         f"'tcp://host:8786' or a distributed.Client, got {scheduler!r}")
    compile = _compile_flag(kwargs.get("compile", True))
    # Everything but the plant is shared: the loop is checked once, around the first plant,
    # and each run is that loop around its own plant.
    loop = ClosedLoop(plants[0], controller, sensor=kwargs.get("sensor"),
                      friction=kwargs.get("friction"),
                      disturbances=kwargs.get("disturbances", ()), tau_max=kwargs.get("tau_max"),
                      integrator=kwargs.get("integrator"), substeps=kwargs.get("substeps"),
                      bounds=kwargs.get("bounds", DEFAULT_BOUNDS),
                      loss=kwargs.get("loss", DEFAULT_LOSS))
    every = _record_every(kwargs.get("record_every", 1))
    T_, n, x0 = loop._start(reference, T, kwargs.get("x0"))
    if summary is None:
        _check_memory(n * len(plants), every, loop.Ts)
    first = loop.inputs(reference, n).first()
    x0s = (np.broadcast_to(x0, (len(plants), 8)) if kwargs.get("x0") is not None
           else _rest_states(plants, reference.before(0.0)[0:2]))
    for i, x in enumerate(x0s):  # each plant's own rest state must lie inside the bounds
        _check_start(x, loop.bounds, f"x0 of plants[{i}] (at rest at q_r(0⁻))")
    base_meta = loop.meta(reference, T_, x0, "compiled-batch", every)
    xa0s, Ps, metas = [], [], []
    for plant, x in zip(plants, x0s):
        each = dataclasses.replace(loop, plant=plant)
        xa0s.append(each.initial_state(x, first))
        Ps.append(each.settings())
        metas.append({**base_meta, "plant": plant.to_dict(), "x0": x.tolist()})
    shared = n * layouts.INPUT.size * 8 <= _SHARED_INPUT_BYTES
    U = loop.inputs(reference, n)(0, n) if shared else None
    job = dict(loop=loop, compile=compile, n=n, xa0=xa0s, P=Ps, meta=metas, U=U,
               reference=reference, every=every, summary=summary)
    # Blocks of whole lane groups, at most 64 runs, fewer when their records are long.
    per_block = -(-len(plants) // (4 * workers))
    per_block = min(64, -(-per_block // lanes.LANES) * lanes.LANES)
    rows = engine._records_in(0, n, every)
    per_block = max(1, min(per_block, _BLOCK_RECORD_BYTES // (rows * layouts.RECORD.size * 8)))
    blocks = [np.arange(i, min(len(plants), i + per_block))
              for i in range(0, len(plants), per_block)]
    if scheduler is not None:
        return _collect(_dask_map(scheduler, job, blocks, scheduler_timeout), summary)
    job["horizon"] = loop.horizon(compile)
    if any(len(b) > 1 for b in blocks):
        job["horizon"].lanes()  # built before the workers fork, so that they share it
    if workers > 1 and len(plants) > 1 and "fork" in multiprocessing.get_all_start_methods():
        job_id = next(_JOB_IDS)
        _JOBS[job_id] = job  # before the fork: the workers inherit it
        try:
            with multiprocessing.get_context("fork").Pool(min(workers, len(blocks))) as pool:
                parts = pool.starmap(_block_of, [(job_id, b) for b in blocks], chunksize=1)
        finally:
            del _JOBS[job_id]
    else:
        parts = [_batch_block(job, b) for b in blocks]
    return _collect(parts, summary)


def _collect(parts, summary):
    """The blocks' results in order: a SimulationResultList, or the summaries' plain list."""
    out = [r for part in parts for r in part]
    return out if summary is not None else SimulationResultList(out)
