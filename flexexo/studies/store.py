"""A study's folder, written chunk by chunk and resumably: what every kind of study shares.

A sweep (:mod:`flexexo.studies.sweep`), a verdict map (:mod:`flexexo.studies.maps`) and a
Monte Carlo study (:mod:`flexexo.studies.montecarlo`) each split their rows (runs, points,
plants) into chunks of ``chunk_size`` consecutive rows, and :func:`run_chunks` writes each
chunk's table as one Parquet file the moment it is done. A rerun into the same folder skips
the chunks already written, and a rerun after an interruption gives exactly the table an
uninterrupted run gives. :func:`load_table` reads a folder back.

**The folder.**

``spec.toml``
    The spec (the file given, or the spec rendered as TOML).
``study.json``
    ``format`` (and ``kind``, except for a sweep), ``name``, the package ``version``, the
    code's ``fingerprint`` (:func:`flexexo.reproduction.reproduce.fingerprint`),
    ``spec_sha256`` (the spec's ``digest()``), the ``spec`` itself as plain data, ``size``
    (rows), ``chunk_size``, ``n_chunks``, ``chunks_done``, ``complete`` and the columns'
    ``units``.
``chunks/chunk-00000.parquet`` …
    The rows of each chunk, each file written whole (a temporary file, then renamed).
``results.parquet``
    Every chunk, in row order, once all are written.
``manifest.json``
    Every file above with its SHA-256 (``flexexo._manifest``): a study writes only into a
    new or empty folder or one a study wrote, with none of its files changed since.

**Resumption and refusal.** A chunk is done when its file is there (its SHA-256 as the
manifest lists it). Before a file is written, the manifest lists it as pending, so that a run
stopped at any point leaves only files the next run accepts as its own; a study's leftover
temporary files are removed. A folder whose ``study.json`` records another code fingerprint
or another spec hash is refused before anything is run, with what changed and how to start
over (delete the folder, or choose another): chunks of different code or different studies
are never mixed.

A spec, of any kind, has ``name``, ``size``, ``chunk_size``, ``n_chunks``, ``digest()`` and
``describe()`` (plain data: tables of keys, and lists of such tables).
"""
from __future__ import annotations

import contextlib
import hashlib
import io
import json
import re
import sys
from pathlib import Path
from typing import Callable

from flexexo import _manifest
from flexexo._version import __version__

__all__ = ["STUDY", "SPEC", "RESULTS", "CHUNKS", "WRITER", "chunk_name", "pandas", "parquet",
           "read_toml", "toml_value", "study_json", "check_counts", "run_chunks", "load_table"]

#: The manifest's ``writer`` of every study folder. It names the first study command, and
#: stays the same for every kind so that the committed folders stay readable.
WRITER = "flexexo.studies.sweep.run_sweep"
#: File names in the output folder.
STUDY, SPEC, RESULTS, CHUNKS = "study.json", "spec.toml", "results.parquet", "chunks"
_OWN = re.compile(r"^\.(manifest\.json|study\.json|spec\.toml|results\.parquet"
                  r"|chunk-\d{5}\.parquet)\..*\.part$")


def _fingerprint() -> str:
    from flexexo.reproduction.reproduce import fingerprint

    return fingerprint()


def chunk_name(c: int) -> str:
    """The path of chunk ``c``'s file, relative to the folder.

    Parameters
    ----------
    c : int
        The chunk's number, from 0.

    Returns
    -------
    str
    """
    return f"{CHUNKS}/chunk-{c:05d}.parquet"


def pandas():
    """The pandas module, with its Parquet engine present.

    Returns
    -------
    module

    Raises
    ------
    ImportError
        Naming the missing package and what to install.
    """
    try:
        import pandas as pd
        import pyarrow  # noqa: F401 -- the Parquet engine
    except ImportError as exc:
        raise ImportError(f"flexexo.studies needs pandas and pyarrow ({exc.name} is missing): "
                          f"pip install 'flexexo[studies]'") from exc
    return pd


def parquet(df) -> bytes:
    """``df`` as the bytes of a Parquet file (pyarrow, no index).

    Parameters
    ----------
    df : pandas.DataFrame

    Returns
    -------
    bytes
    """
    buf = io.BytesIO()
    df.to_parquet(buf, engine="pyarrow", index=False)
    return buf.getvalue()


def read_toml(path) -> dict:
    """A study's TOML file, read as UTF-8.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    dict

    Raises
    ------
    ValueError
        Naming ``spec``: the file is not UTF-8, or not valid TOML.
    OSError
        If the file cannot be read.
    """
    import tomllib  # Python 3.11 and later

    text = Path(path).read_bytes()
    try:
        return tomllib.loads(text.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ValueError(f"spec: expected a UTF-8 text file: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"spec: not valid TOML: {exc}") from None


def toml_value(v) -> str:
    """``v`` written as a TOML value.

    Parameters
    ----------
    v : bool, int, float, str or list of them

    Returns
    -------
    str
    """
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    return "[" + ", ".join(toml_value(x) for x in v) + "]"


def study_json(spec, fmt: str, fingerprint: str, done: int, units: dict,
               kind: str | None = None) -> bytes:
    """The bytes of ``study.json`` once ``done`` chunks are written (see the module's text).

    Parameters
    ----------
    spec : StudySpec, VerdictMapSpec or MonteCarloSpec
    fmt : str
        The layout's ``format``.
    fingerprint : str
        The code's fingerprint.
    done : int
        Chunks written.
    units : dict
        Each column's unit.
    kind : str, optional
        The study's ``kind`` (a sweep's ``study.json`` has none).

    Returns
    -------
    bytes
    """
    head = {"format": fmt} | ({"kind": kind} if kind is not None else {})
    body = head | {"name": spec.name, "version": __version__, "fingerprint": fingerprint,
                   "spec_sha256": spec.digest(), "spec": spec.describe(), "size": spec.size,
                   "chunk_size": spec.chunk_size, "n_chunks": spec.n_chunks,
                   "chunks_done": done, "complete": done == spec.n_chunks, "units": units}
    return (json.dumps(body, indent=1, ensure_ascii=False) + "\n").encode()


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
    """Remove the temporary files a stopped study left in its own folder (and nothing else)."""
    if _manifest.read(out, WRITER) is None:
        return
    for folder in (out, out / CHUNKS):
        if folder.is_dir() and not folder.is_symlink():
            for p in folder.iterdir():
                if _OWN.match(p.name) and p.is_file() and not p.is_symlink():
                    p.unlink(missing_ok=True)


def _differences(old: dict, new: dict) -> list:
    """The key paths at which two specs' ``describe()`` differ (a list's values not shown)."""
    out = []
    for table in sorted(set(old) | set(new), key=lambda t: (t != "study", t)):
        a, b = old.get(table, {}), new.get(table, {})
        if isinstance(a, list) or isinstance(b, list):
            a, b = a or [], b or []
            if len(a) != len(b):
                out.append(f"the number of {table} tables ({len(a)} -> {len(b)})")
            for i, (x, y) in enumerate(zip(a, b)):
                out += [f"{table}[{i}].{k}" + ("" if isinstance(x.get(k), list)
                                               else f" ({x.get(k)!r} -> {y.get(k)!r})")
                        for k in (*x, *(k for k in y if k not in x)) if x.get(k) != y.get(k)]
        elif isinstance(a, dict) and isinstance(b, dict):
            out += [f"{table}.{k} ({a.get(k)!r} -> {b.get(k)!r})"
                    for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
        elif a != b:
            out.append(f"{table} ({a!r} -> {b!r})")
    return out or ["its description"]


def _open(out: Path, spec, fingerprint: str) -> tuple:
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


def check_counts(workers, max_chunks) -> None:
    """Refuse a ``workers`` or ``max_chunks`` that is not a positive integer.

    Parameters
    ----------
    workers : int
    max_chunks : int or None

    Raises
    ------
    ValueError
        Naming the argument.
    """
    for name, value in (("workers", workers), ("max_chunks", max_chunks)):
        if value is None and name == "max_chunks":
            continue
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"{name}: expected a positive integer, got {value!r}")


def run_chunks(spec, out, *, spec_text: str, study: Callable[[str, int], bytes],
               chunk: Callable, unit: str, workers: int, progress: bool,
               max_chunks: int | None, pool: bool = True) -> None:
    """Write the chunks of ``spec`` that ``out`` lacks, then the whole table once all are there.

    Parameters
    ----------
    spec : StudySpec, VerdictMapSpec or MonteCarloSpec
        The study (see the module's text for what a spec has).
    out : path-like
        The output folder: new, empty, or written by an earlier run of the same spec under
        the same code, whose finished chunks are kept.
    spec_text : str
        The text of ``spec.toml``.
    study : callable
        ``study(fingerprint, chunks_done) -> bytes``: the kind's ``study.json``
        (:func:`study_json`).
    chunk : callable
        ``chunk(start, stop, pool) -> pandas.DataFrame``: the table of rows
        ``start … stop − 1``, in order; ``pool`` is a process pool of ``workers`` processes,
        or None.
    unit : str
        What a row is, for the progress bar ("run", "point", "plant").
    workers : int
        Local processes, >= 1.
    progress : bool
        Show a progress bar of the rows (only where stderr is a terminal).
    max_chunks : int or None
        Stop after writing this many chunks (a rerun finishes the study).
    pool : bool
        Open a pool of ``workers`` forked processes for the chunks (false: ``chunk`` is
        given None, as it is with one worker or where fork is missing).

    Raises
    ------
    ValueError
        Naming the argument: ``out`` holding files not written by a study or changed since,
        or a study of other code or another spec (what changed is named); ``workers`` or
        ``max_chunks`` not a positive integer.
    """
    import multiprocessing

    from tqdm import tqdm

    check_counts(workers, max_chunks)
    out = Path(out)
    fingerprint = _fingerprint()
    listed, found = _open(out, spec, fingerprint)
    (out / CHUNKS).mkdir(parents=True, exist_ok=True)
    folder = _Folder(out, listed)
    spec_bytes = spec_text.encode("utf-8")
    done = {c for c in range(spec.n_chunks)
            if chunk_name(c) in folder.listed and (out / chunk_name(c)).is_file()}
    if found is None or folder.listed.get(SPEC) != hashlib.sha256(spec_bytes).hexdigest():
        folder.commit({SPEC: spec_bytes, STUDY: study(fingerprint, len(done))})
    todo = [c for c in range(spec.n_chunks) if c not in done][:max_chunks]
    rows_done = sum(min(spec.chunk_size, spec.size - c * spec.chunk_size) for c in done)
    show = progress and sys.stderr is not None and sys.stderr.isatty()
    # One pool for the whole study: each process builds the compiled loops once.
    forked = (pool and workers > 1 and bool(todo)
              and "fork" in multiprocessing.get_all_start_methods())
    with contextlib.ExitStack() as stack:
        processes = (stack.enter_context(multiprocessing.get_context("fork").Pool(workers))
                     if forked else None)
        bar = stack.enter_context(tqdm(total=spec.size, initial=rows_done, disable=not show,
                                       desc=spec.name, unit=unit, file=sys.stderr))
        for c in todo:
            start = c * spec.chunk_size
            stop = min(spec.size, start + spec.chunk_size)
            data = parquet(chunk(start, stop, processes))
            done.add(c)
            folder.commit({chunk_name(c): data, STUDY: study(fingerprint, len(done))})
            bar.update(stop - start)
    if len(done) == spec.n_chunks and RESULTS not in folder.listed:
        pd = pandas()
        table = pd.concat([pd.read_parquet(out / chunk_name(c), engine="pyarrow")
                           for c in range(spec.n_chunks)], ignore_index=True)
        folder.commit({RESULTS: parquet(table)})


def load_table(out, fmt: str | None, what: str, writer: str, partial: bool,
               empty: Callable[[dict], object] | None = None):
    """The table of a study folder, with ``attrs["study"]`` holding its ``study.json``.

    Parameters
    ----------
    out : path-like
        The study's folder.
    fmt : str or None
        The ``format`` that ``study.json`` must name (None: any).
    what : str
        The kind of study, for messages ("a verdict map").
    writer : str
        The function that writes such folders, for messages ("run_map").
    partial : bool
        Give the chunks written so far, in row order, if the study is not complete.
    empty : callable, optional
        ``empty(study) -> DataFrame``: the table of a study with no chunk yet (default: an
        empty frame without columns).

    Returns
    -------
    pandas.DataFrame

    Raises
    ------
    ValueError
        If ``out`` holds no readable ``study.json``, one of another format, or a study that
        is not complete while ``partial`` is false.
    """
    pd = pandas()
    out = Path(out)
    try:
        study = json.loads((out / STUDY).read_text())
    except (OSError, ValueError):
        raise ValueError(f"out: expected a folder written by {writer}, got {str(out)!r}, which "
                         f"holds no readable {STUDY}") from None
    if fmt is not None and study.get("format") != fmt:
        raise ValueError(f"out: expected {what} ({fmt}), got {study.get('format')!r} in "
                         f"{str(out)!r}")
    if (out / RESULTS).is_file() and study.get("complete"):
        table = pd.read_parquet(out / RESULTS, engine="pyarrow")
    elif partial:
        chunks = [out / chunk_name(c) for c in range(study["n_chunks"])
                  if (out / chunk_name(c)).is_file()]
        if chunks:
            table = pd.concat([pd.read_parquet(p, engine="pyarrow") for p in chunks],
                              ignore_index=True)
        else:
            table = empty(study) if empty is not None else pd.DataFrame()
    else:
        raise ValueError(f"out: the study in {str(out)!r} is not complete "
                         f"({study.get('chunks_done')} of {study.get('n_chunks')} chunks); "
                         f"rerun {writer} to finish it, or pass partial=True")
    table.attrs["study"] = study
    return table
