"""Run a study in chunks on the batch engine, resumably, into a folder of Parquet files.

:func:`run_sweep` splits a study's grid (:mod:`flexexo.studies.spec`) into chunks of
``chunk_size`` consecutive rows. Each chunk's runs go to
:func:`flexexo.sim.batch.simulate_batch` (the rows that differ only in their plant together,
see :mod:`flexexo.studies.grid`), on local worker processes or a Dask cluster, with a
``summary`` so that no trajectory leaves its worker, and the chunk's rows are written as one
Parquet file. A rerun into the same folder skips the chunks already written, and a rerun
after an interruption gives exactly the table an uninterrupted run gives.

**The folder.**

``spec.toml``
    The spec (the file given, or the spec rendered as TOML).
``study.json``
    ``format``, ``name``, the package ``version``, the code's ``fingerprint``
    (:func:`flexexo.reproduction.reproduce.fingerprint`), ``spec_sha256``
    (:meth:`~flexexo.studies.spec.StudySpec.digest`), the ``spec`` itself as plain data,
    ``size`` (runs), ``chunk_size``, ``n_chunks``, ``chunks_done``, ``complete`` and the
    columns' ``units``.
``chunks/chunk-00000.parquet`` …
    The rows of each chunk, each file written whole (a temporary file, then renamed).
``results.parquet``
    Every chunk, in grid order, once all are written.
``manifest.json``
    Every file above with its SHA-256 (``flexexo._manifest``): the sweep writes only
    into a new or empty folder or one it wrote, with none of its files changed since.

Columns: ``run`` (the row's number in grid order), ``controller``, one per axis (named as
the axis, in its target's units), ``seed``, ``status`` (``ok``, ``lost``, ``diverged``),
``t_stop`` (when the run stopped [s]; the horizon if it completed), ``reason`` (the loss
criterion's reason for a lost run, else empty), then the stored metrics over the window
``[t0, t1]``: ``rmse_e1``, ``rmse_e2`` [rad], ``max_e1``, ``max_e2`` [rad],
``chatter_tau1``, ``chatter_tau2`` [N·m/s] (NaN where the run stopped before the window held
enough samples).

**Resumption and refusal.**

A chunk is done when its file is there (its SHA-256 as the manifest lists it). Before a file
is written, the manifest lists it as pending, so that a run stopped at any point leaves only
files the next run accepts as its own; leftover temporary files of the sweep are removed.
A folder whose ``study.json`` records another code fingerprint or another spec hash is
refused before anything is run, with what changed and how to start over (delete the folder,
or choose another): chunks of different code or different studies are never mixed.
"""
from __future__ import annotations

import hashlib
import io
import json
import re
import socket
import sys
from pathlib import Path

from flexexo import _manifest
from flexexo._version import __version__
from flexexo.sim.batch import SCHEDULER_TIMEOUT, simulate_batch
from flexexo.studies.grid import COLUMN_UNITS, Plan, metric_columns
from flexexo.studies.spec import StudySpec, load_spec

__all__ = ["run_sweep", "load_sweep", "render_spec", "WRITER", "FORMAT", "STUDY", "SPEC",
           "RESULTS", "CHUNKS"]

#: The manifest's ``writer``: the folders that :func:`run_sweep` wrote.
WRITER = "flexexo.studies.sweep.run_sweep"
#: Version of the layout of ``study.json`` and the tables.
FORMAT = "flexexo.sweep/1"
#: File names in the output folder.
STUDY, SPEC, RESULTS, CHUNKS = "study.json", "spec.toml", "results.parquet", "chunks"
_OWN = re.compile(r"^\.(manifest\.json|study\.json|spec\.toml|results\.parquet"
                  r"|chunk-\d{5}\.parquet)\..*\.part$")


def _fingerprint() -> str:
    from flexexo.reproduction.reproduce import fingerprint

    return fingerprint()


def _chunk_name(c: int) -> str:
    return f"{CHUNKS}/chunk-{c:05d}.parquet"


def _pandas():
    try:
        import pandas as pd
        import pyarrow  # noqa: F401 -- the Parquet engine
    except ImportError as exc:
        raise ImportError(f"flexexo.studies needs pandas and pyarrow ({exc.name} is missing): "
                          f"pip install 'flexexo[studies]'") from exc
    return pd


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    return "[" + ", ".join(_toml_value(x) for x in v) + "]"


def render_spec(spec: StudySpec) -> str:
    """A TOML file that :func:`~flexexo.studies.spec.load_spec` reads back as ``spec``.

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
    >>> from flexexo.studies.spec import spec_from_dict
    >>> print(render_spec(spec_from_dict({"study": {"name": "x", "T": 1}})).splitlines()[3])
    rung = "designed"
    """
    d = spec.describe()
    lines = [f"# study {spec.name!r}, as flexexo.studies read it", "[study]"]
    lines += [f"{k} = {_toml_value(v)}" for k, v in d["study"].items()]
    for a in d["axis"]:
        lines += ["", "[[axis]]"] + [f"{k} = {_toml_value(v)}" for k, v in a.items()]
    lines += ["", "[metrics]"] + [f"{k} = {_toml_value(v)}" for k, v in d["metrics"].items()]
    if spec.scheduler is not None:
        lines += ["", "[run]", f"scheduler = {_toml_value(spec.scheduler)}"]
    return "\n".join(lines) + "\n"


class _Folder:
    """The output folder and its manifest: every write is listed as pending, then as done."""

    def __init__(self, out: Path, listed: dict):
        self.out, self.listed = out, dict(listed)

    def commit(self, files: dict) -> None:
        """Write ``{relative path: bytes}``, listed first as pending, then as written."""
        hashes = {rel: hashlib.sha256(data).hexdigest() for rel, data in files.items()}
        _manifest.write(self.out, WRITER, self.listed, pending=hashes)
        for rel, data in files.items():
            _manifest.write_bytes(self.out / rel, data)
        self.listed.update(hashes)
        _manifest.write(self.out, WRITER, self.listed)


def _remove_own_leftovers(out: Path) -> None:
    """Remove the temporary files a stopped sweep left in its own folder (and nothing else)."""
    if _manifest.read(out, WRITER) is None:
        return
    for folder in (out, out / CHUNKS):
        if folder.is_dir() and not folder.is_symlink():
            for p in folder.iterdir():
                if _OWN.match(p.name) and p.is_file() and not p.is_symlink():
                    p.unlink(missing_ok=True)


def _differences(old: dict, new: dict) -> list:
    """The key paths at which two :meth:`StudySpec.describe` dicts differ."""
    out = []
    for table in ("study", "metrics"):
        a, b = old.get(table, {}), new.get(table, {})
        out += [f"{table}.{k} ({a.get(k)!r} -> {b.get(k)!r})" for k in sorted(set(a) | set(b))
                if a.get(k) != b.get(k)]
    oa, na = old.get("axis", []), new.get("axis", [])
    if len(oa) != len(na):
        out.append(f"the number of axes ({len(oa)} -> {len(na)})")
    for i, (a, b) in enumerate(zip(oa, na)):
        out += [f"axis[{i}].{k}" + (f" ({a.get(k)!r} -> {b.get(k)!r})" if k != "values" else "")
                for k in ("name", "values", "model_follows") if a.get(k) != b.get(k)]
    return out or ["its description"]


def _open(out: Path, spec: StudySpec, fingerprint: str) -> tuple:
    """Check ``out`` and read what it holds: ``(listed files, study.json or None)``."""
    _remove_own_leftovers(out)
    listed = _manifest.check(out, WRITER, "out", "run_sweep")
    if STUDY not in listed:
        return listed, None
    try:
        study = json.loads((out / STUDY).read_text())
    except ValueError:
        raise ValueError(f"out: {str(out)!r} holds a {STUDY} that is not JSON; delete the "
                         f"folder or choose another to start over") from None
    again = (f"chunks are not mixed: delete {str(out)!r} to start over, or choose another "
             f"folder")
    if study.get("fingerprint") != fingerprint:
        raise ValueError(f"out: {str(out)!r} holds a study run by other code (code fingerprint "
                         f"{study.get('fingerprint')}, version {study.get('version')}; this "
                         f"code {fingerprint}, version {__version__}); {again}")
    if study.get("spec_sha256") != spec.digest():
        changed = ", ".join(_differences(study.get("spec", {}), spec.describe()))
        raise ValueError(f"out: {str(out)!r} holds a study of another spec (changed: "
                         f"{changed}); {again}")
    return listed, study


def _study_json(spec: StudySpec, fingerprint: str, done: int) -> bytes:
    units = {c: COLUMN_UNITS[c] for c in ("run", "controller")}
    units.update({a.name: "" for a in spec.axes})  # in the target's own units
    units.update({c: COLUMN_UNITS[c] for c in ("seed", "status", "t_stop", "reason")})
    units.update({c: COLUMN_UNITS[c] for c in metric_columns(spec.metrics.store)})
    body = {"format": FORMAT, "name": spec.name, "version": __version__,
            "fingerprint": fingerprint, "spec_sha256": spec.digest(), "spec": spec.describe(),
            "size": spec.size, "chunk_size": spec.chunk_size, "n_chunks": spec.n_chunks,
            "chunks_done": done, "complete": done == spec.n_chunks, "units": units}
    return (json.dumps(body, indent=1, ensure_ascii=False) + "\n").encode()


def _frame(spec: StudySpec, start: int, rows: list, results: list):
    """The chunk's table: one row per run, in grid order."""
    import numpy as np

    pd = _pandas()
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


def _parquet(df) -> bytes:
    buf = io.BytesIO()
    df.to_parquet(buf, engine="pyarrow", index=False)
    return buf.getvalue()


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


def _read_chunks(out: Path, spec: StudySpec, chunks):
    pd = _pandas()
    frames = [pd.read_parquet(out / _chunk_name(c), engine="pyarrow") for c in chunks]
    if not frames:
        return _frame(spec, 0, [], [])
    return pd.concat(frames, ignore_index=True)


def run_sweep(spec, out, *, workers: int = 2, scheduler=None, progress: bool = True,
              max_chunks: int | None = None):
    """Run a study into ``out``, or finish the one there: the results as a table.

    Parameters
    ----------
    spec : StudySpec or path-like
        The study, or its TOML file (read by :func:`~flexexo.studies.spec.load_spec`, and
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
        cannot be reached. As :func:`~flexexo.studies.spec.load_spec` for a bad spec file.
    OSError
        If the spec cannot be read or ``out`` cannot be written.
    """
    text = None
    if not isinstance(spec, StudySpec):
        text = Path(spec).read_text(encoding="utf-8")
        spec = load_spec(spec)
    for name, value in (("workers", workers), ("max_chunks", max_chunks)):
        if value is None and name == "max_chunks":
            continue
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"{name}: expected a positive integer, got {value!r}")
    out = Path(out)
    fingerprint = _fingerprint()
    listed, study = _open(out, spec, fingerprint)
    client, own = _client(scheduler if scheduler is not None else spec.scheduler)
    try:  # connected (or refused) before anything is written
        (out / CHUNKS).mkdir(parents=True, exist_ok=True)
        folder = _Folder(out, listed)
        spec_bytes = (text if text is not None else render_spec(spec)).encode("utf-8")
        done = {c for c in range(spec.n_chunks) if _chunk_name(c) in folder.listed
                and (out / _chunk_name(c)).is_file()}
        if study is None or folder.listed.get(SPEC) != hashlib.sha256(spec_bytes).hexdigest():
            folder.commit({SPEC: spec_bytes, STUDY: _study_json(spec, fingerprint, len(done))})
        _run_chunks(spec, folder, done, workers, client, progress, max_chunks, fingerprint)
    finally:
        if own:
            client.close()
    if len(done) == spec.n_chunks and RESULTS not in folder.listed:
        table = _read_chunks(out, spec, range(spec.n_chunks))
        folder.commit({RESULTS: _parquet(table)})
    return load_sweep(out, partial=True)


def _run_chunks(spec, folder, done, workers, scheduler, progress, max_chunks, fingerprint):
    import contextlib
    import multiprocessing

    from tqdm import tqdm

    plan = Plan(spec)
    todo = [c for c in range(spec.n_chunks) if c not in done]
    runs_done = sum(min(spec.chunk_size, spec.size - c * spec.chunk_size) for c in done)
    show = progress and sys.stderr is not None and sys.stderr.isatty()
    # One pool over groups for the whole sweep: each process builds the compiled loops once.
    local = scheduler is None and workers > 1 and "fork" in multiprocessing.get_all_start_methods()
    pool = multiprocessing.get_context("fork").Pool(workers) if local and todo else None
    with contextlib.ExitStack() as stack, tqdm(total=spec.size, initial=runs_done, disable=not show,
                                               desc=spec.name, unit="run", file=sys.stderr) as bar:
        if pool is not None:
            stack.enter_context(pool)
        for k, c in enumerate(todo):
            if max_chunks is not None and k >= max_chunks:
                break
            start = c * spec.chunk_size
            rows = list(spec.rows(start, min(spec.size, start + spec.chunk_size)))
            results = _run_chunk(plan, rows, workers, scheduler, pool)
            data = _parquet(_frame(spec, start, rows, results))
            done.add(c)
            folder.commit({_chunk_name(c): data,
                           STUDY: _study_json(spec, fingerprint, len(done))})
            bar.update(len(rows))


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
    pd = _pandas()
    out = Path(out)
    try:
        study = json.loads((out / STUDY).read_text())
    except (OSError, ValueError):
        raise ValueError(f"out: expected a folder written by run_sweep, got {str(out)!r}, "
                         f"which holds no readable {STUDY}") from None
    if (out / RESULTS).is_file() and study.get("complete"):
        table = pd.read_parquet(out / RESULTS, engine="pyarrow")
    elif partial:
        spec = _spec_of(study)
        chunks = [c for c in range(study["n_chunks"]) if (out / _chunk_name(c)).is_file()]
        table = _read_chunks(out, spec, chunks)
    else:
        raise ValueError(f"out: the study in {str(out)!r} is not complete "
                         f"({study.get('chunks_done')} of {study.get('n_chunks')} chunks); "
                         f"rerun run_sweep to finish it, or pass partial=True")
    table.attrs["study"] = study
    return table


def _spec_of(study: dict) -> StudySpec:
    from flexexo.studies.spec import spec_from_dict

    d = study["spec"]
    return spec_from_dict({"study": d["study"], "axis": d["axis"], "metrics": d["metrics"]})

