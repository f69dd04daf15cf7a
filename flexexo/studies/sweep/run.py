"""Run a study in chunks on the batch engine, resumably, into a folder of Parquet files.

:func:`run_sweep` splits a study's grid (:mod:`flexexo.studies.sweep.spec`) into chunks of
``chunk_size`` consecutive rows. Each chunk's runs go to
:func:`flexexo.sim.batch.simulate_batch` (the rows that differ only in their plant together,
see :mod:`flexexo.studies.sweep.grid`), on local worker processes or a Dask cluster, with a
``summary`` so that no trajectory leaves its worker, and the chunk's rows are written as one
Parquet file. A rerun into the same folder skips the chunks already written, and a rerun
after an interruption gives exactly the table an uninterrupted run gives.

The folder, its resumption and its refusals are those of every study
(:mod:`flexexo.studies.store`); ``study.json``'s ``format`` is :data:`FORMAT`.

Columns: ``run`` (the row's number in grid order), ``controller``, one per axis (named as
the axis, in its target's units), ``seed``, ``status`` (``ok``, ``lost``, ``diverged``),
``t_stop`` (when the run stopped [s]; the horizon if it completed), ``reason`` (the loss
criterion's reason for a lost run, else empty), then the stored metrics over the window
``[t0, t1]``: ``rmse_e1``, ``rmse_e2`` [rad], ``max_e1``, ``max_e2`` [rad],
``chatter_tau1``, ``chatter_tau2`` [N·m/s] (NaN where the run stopped before the window held
enough samples).
"""
from __future__ import annotations

import json
import socket
from pathlib import Path

from flexexo.sim.batch import SCHEDULER_TIMEOUT, simulate_batch
from flexexo.studies import store
from flexexo.studies.sweep.grid import COLUMN_UNITS, Plan, metric_columns
from flexexo.studies.sweep.spec import StudySpec, load_spec

__all__ = ["run_sweep", "load_sweep", "render_spec", "FORMAT"]

#: Version of the layout of ``study.json`` and the tables.
FORMAT = "flexexo.sweep/1"


def render_spec(spec: StudySpec) -> str:
    """A TOML file that :func:`~flexexo.studies.sweep.spec.load_spec` reads back as ``spec``.

    Parameters
    ----------
    spec : StudySpec

    Returns
    -------
    str
        ``[study]``, one ``[[axis]]`` per axis (its values listed), ``[metrics]`` and,
        with a scheduler, ``[run]``.

    Examples
    --------
    >>> from flexexo.studies.sweep.spec import spec_from_dict
    >>> print(render_spec(spec_from_dict({"study": {"name": "x", "T": 1}})).splitlines()[3])
    rung = "designed"
    """
    d = spec.describe()
    lines = [f"# study {spec.name!r}, as flexexo.studies read it", "[study]"]
    lines += [f"{k} = {store.toml_value(v)}" for k, v in d["study"].items()]
    for a in d["axis"]:
        lines += ["", "[[axis]]"] + [f"{k} = {store.toml_value(v)}" for k, v in a.items()]
    lines += ["", "[metrics]"] + [f"{k} = {store.toml_value(v)}" for k, v in d["metrics"].items()]
    if spec.scheduler is not None:
        lines += ["", "[run]", f"scheduler = {store.toml_value(spec.scheduler)}"]
    return "\n".join(lines) + "\n"


def _study_json(spec: StudySpec, fingerprint: str, done: int) -> bytes:
    units = {c: COLUMN_UNITS[c] for c in ("run", "controller")}
    units.update({a.name: "" for a in spec.axes})  # in the target's own units
    units.update({c: COLUMN_UNITS[c] for c in ("seed", "status", "t_stop", "reason")})
    units.update({c: COLUMN_UNITS[c] for c in metric_columns(spec.metrics.store)})
    return store.study_json(spec, FORMAT, fingerprint, done, units)


def _frame(spec: StudySpec, start: int, rows: list, results: list):
    """The chunk's table: one row per run, in grid order."""
    import numpy as np

    pd = store.pandas()
    cols = {"run": np.arange(start, start + len(rows), dtype=np.int64),
            "controller": [r[0] for r in rows]}
    for i, axis in enumerate(spec.axes):
        cols[axis.name] = np.array([r[1][i] for r in rows], dtype=float)
    cols["seed"] = np.array([r[2] for r in rows], dtype=np.int64)
    cols["status"] = [s[0] for s in results]
    cols["t_stop"] = np.array([s[1] for s in results], dtype=float)
    cols["reason"] = [s[2] for s in results]
    for k, name in enumerate(metric_columns(spec.metrics.store)):
        cols[name] = np.array([s[3 + k] for s in results], dtype=float)
    return pd.DataFrame(cols)


def _group(task) -> list:
    """One group's runs, in this process (a task of the pool over groups)."""
    plants, ctrl, reference, T, summary, kw = task
    return simulate_batch(plants, ctrl, reference, T, workers=1, summary=summary, **kw)


def _run_chunk(plan: Plan, rows: list, workers: int, scheduler, pool=None) -> list:
    """Every row's summary, in order: the rows that differ only in their plant batched.

    With a scheduler, each group goes to the cluster through ``simulate_batch``. Locally, a
    chunk of fewer groups than workers gives each group all the workers; one of more groups
    (axes of the controller, its model, the sensor, the friction or the seed) shares the
    groups among the processes of ``pool``, largest first, each group on one. Either way every
    run gives what it gives alone, bit for bit.
    """
    groups = {}
    for pos, row in enumerate(rows):
        groups.setdefault(plan.group_key(row), []).append((pos, row))
    tasks = []
    for members in groups.values():
        runs = [plan.run(row) for _, row in members]
        tasks.append(([r[0] for r in runs], runs[0][1], plan.reference, plan.spec.T,
                      plan.summary, runs[0][2]))
    if pool is not None and len(tasks) >= workers:
        order = sorted(range(len(tasks)), key=lambda i: -len(tasks[i][0]))
        parts = pool.map(_group, [tasks[i] for i in order], chunksize=1)
        results = [None] * len(tasks)
        for i, part in zip(order, parts):
            results[i] = part
    else:
        results = [simulate_batch(t[0], t[1], t[2], t[3], workers=workers, summary=t[4],
                                  scheduler=scheduler, **t[5]) for t in tasks]
    out = [None] * len(rows)
    for members, part in zip(groups.values(), results):
        for (pos, _), s in zip(members, part):
            out[pos] = s
    return out


def _client(scheduler):
    """A Dask client for an address (opened once for the whole sweep), or None."""
    if scheduler is None or not isinstance(scheduler, str):
        return scheduler, False
    try:
        from distributed import Client
    except ImportError as exc:
        raise ImportError("run_sweep(scheduler=...): expected dask.distributed to be "
                          "installed (pip install distributed)") from exc
    if not scheduler.strip():
        raise ValueError(f"scheduler: expected a Dask scheduler address such as "
                         f"'tcp://host:8786', got {scheduler!r}")
    host, sep, port = scheduler.removeprefix("tcp://").rpartition(":")
    if "://" not in scheduler.removeprefix("tcp://") and sep and port.isdigit():
        try:  # a closed port is refused at once, not after the client's retries
            socket.create_connection((host.strip("[]") or "127.0.0.1", int(port)),
                                     timeout=SCHEDULER_TIMEOUT).close()
        except OSError as exc:
            raise ValueError(f"scheduler: cannot connect to a Dask scheduler at {scheduler!r}: "
                             f"{exc.strerror or exc}") from None
    try:
        return Client(scheduler, timeout=SCHEDULER_TIMEOUT), True
    except (OSError, TimeoutError, ValueError) as exc:
        raise ValueError(f"scheduler: cannot connect to a Dask scheduler at {scheduler!r} "
                         f"within {SCHEDULER_TIMEOUT:g} s: {' '.join(str(exc).split())}") from None


def run_sweep(spec, out, *, workers: int = 2, scheduler=None, progress: bool = True,
              max_chunks: int | None = None):
    """Run a study into ``out``, or finish the one there: the results as a table.

    Parameters
    ----------
    spec : StudySpec or path-like
        The study, or its TOML file (read by :func:`~flexexo.studies.sweep.spec.load_spec`, and
        copied to ``out/spec.toml``).
    out : path-like
        The output folder: new, empty, or written by an earlier ``run_sweep`` of the same
        spec under the same code (see the module's text), whose finished chunks are kept.
    workers : int
        Local worker processes of :func:`~flexexo.sim.batch.simulate_batch`, >= 1.
    scheduler : str or distributed.Client, optional
        Run on this Dask cluster instead (an address is connected to once for the whole
        sweep); by default the spec's ``[run] scheduler``, if any.
    progress : bool
        Show a progress bar of the runs (only where stderr is a terminal).
    max_chunks : int, optional
        Stop after writing this many chunks (the rest are left for a rerun).

    Returns
    -------
    pandas.DataFrame
        One row per run written so far, in grid order (every run once the study is
        complete); the columns of the module's text.

    Raises
    ------
    ValueError
        Naming the argument: ``out`` a file, a folder holding files the sweep did not write
        or changed since, or a study of other code or another spec (what changed is
        named); ``workers`` or ``max_chunks`` not a positive integer; a ``scheduler`` that
        cannot be reached. As :func:`~flexexo.studies.sweep.spec.load_spec` for a bad spec file.
    OSError
        If the spec cannot be read or ``out`` cannot be written.
    """
    text = None
    if not isinstance(spec, StudySpec):
        text = Path(spec).read_text(encoding="utf-8")
        spec = load_spec(spec)
    store.check_counts(workers, max_chunks)
    client, own = _client(scheduler if scheduler is not None else spec.scheduler)
    plan = Plan(spec)

    def chunk(start, stop, pool):
        rows = list(spec.rows(start, stop))
        return _frame(spec, start, rows, _run_chunk(plan, rows, workers, client, pool))

    try:  # connected (or refused) before anything is written
        store.run_chunks(spec, out, spec_text=text if text is not None else render_spec(spec),
                         study=lambda fingerprint, done: _study_json(spec, fingerprint, done),
                         chunk=chunk, unit="run", workers=workers, progress=progress,
                         max_chunks=max_chunks, pool=client is None)
    finally:
        if own:
            client.close()
    return load_sweep(out, partial=True)


def load_sweep(out, partial: bool = False):
    """The results of a sweep written by :func:`run_sweep`.

    Parameters
    ----------
    out : path-like
        The sweep's output folder.
    partial : bool
        Give the chunks written so far (in grid order) if the study is not complete.

    Returns
    -------
    pandas.DataFrame
        ``results.parquet``, or the chunks written so far with ``partial``; its
        ``attrs["study"]`` holds ``study.json``.

    Raises
    ------
    ValueError
        If ``out`` holds no sweep (no ``study.json``), or the study is not complete and
        ``partial`` is false.
    """
    return store.load_table(out, None, "a sweep", "run_sweep", partial,
                            empty=lambda study: _frame(_spec_of(study), 0, [], []))


def _spec_of(study: dict) -> StudySpec:
    from flexexo.studies.sweep.spec import spec_from_dict

    d = study["spec"]
    return spec_from_dict({"study": d["study"], "axis": d["axis"], "metrics": d["metrics"]})

