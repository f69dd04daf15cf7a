"""Verdict maps: where each claim holds, over a grid of two of the platform's unknowns.

A verdict map (:mod:`flexexo.studies.mapspec`) judges the paper's claims at every point of
a grid of two unknowns (:mod:`flexexo.studies.unknowns`) around one scenario. At a point,
:func:`judge_point` runs the cases as the reproduction runs them
(:func:`flexexo.reproduction.cases.run_case`, reduced by
:func:`~flexexo.reproduction.cases.case_numbers` and read back through the form
``numbers.json`` holds, as :func:`flexexo.reproduction.reproduce.run_scenario` and its
workers do), judges each claim with the scorecard's own
:func:`flexexo.reproduction.claims.judge` (lost runs, premises, the seeds' spread, the
floors) and the point's plausibility with
:func:`flexexo.reproduction.plausibility.plausibility` and
:func:`~flexexo.reproduction.plausibility.plausible`. Nothing of the rules is written here.

:func:`run_map` runs a map in chunks of points on local processes into a folder laid out
as a sweep's (:mod:`flexexo.studies.sweep`: ``spec.toml``, ``study.json`` with the version
and the code fingerprint, ``chunks/chunk-NNNNN.parquet``, ``results.parquet``,
``manifest.json``), resumably; :func:`load_map` reads it back.

**Columns** of the results, one row per point in grid order: ``point``, ``i``, ``j`` (the
indices), the two unknowns (named as the axes, in their units), ``seeds``, ``plausible``,
``fails`` (what fails, ``"; "``-joined), the plausibility measures ``max_windup_rad`` [rad],
``max_torque_Nm`` [N·m], ``max_motor_speed_rad_s`` [rad/s] (largest over the seeds; NaN if
no run of Cases 1–4 finished), their flags ``windup_ok``, ``torque_ok``, ``speed_ok`` and
``istsmc_tracks_case4`` (``"yes"``, ``"no"``, or ``""`` undecided), and per claim ``<id>``
(the verdict), ``<id>:value`` (the median measured value in the claim's unit, NaN where the
rule has none), ``<id>:low``, ``<id>:high`` (the seeds' 5–95 % range the rule judged, NaN
where there is none) and ``<id>:reason``.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

from flexexo.reproduction.cases import case_numbers, run_case, run_record
from flexexo.reproduction.claims import claim, judge
from flexexo.reproduction.numbers import CASE_NUMBERS, Plausibility, SeedNumbers
from flexexo.reproduction.plausibility import PLAUSIBILITY_CRITERIA, plausibility, plausible
from flexexo.studies.mapspec import VerdictMapSpec, verdict_spec_from_dict
from flexexo.studies.sweep import (CHUNKS, RESULTS, STUDY, _chunk_name, _fingerprint, _Folder,
                                   _open, _pandas, _parquet)

__all__ = ["judge_point", "run_map", "load_map", "load_verdict_spec", "render_verdict_spec",
           "FORMAT", "MEASURE_COLUMNS", "FLAG_COLUMNS"]

#: Version of the layout of a verdict map's ``study.json`` and table.
FORMAT = "flexexo.verdict-map/1"
#: The plausibility measures of each point, largest over its seeds.
MEASURE_COLUMNS = ("max_windup_rad", "max_torque_Nm", "max_motor_speed_rad_s")
#: The plausibility criteria's flags of each point (all seeds).
FLAG_COLUMNS = tuple(key for key, _ in PLAUSIBILITY_CRITERIA)


def _flag(values) -> str:
    if any(v is None for v in values):
        return ""
    return "yes" if all(values) else "no"


def judge_point(a, claims, cases=("case1", "case2", "case3", "case4")) -> dict:
    """Judge claims under one point's assumptions, by the scorecard's rules.

    Parameters
    ----------
    a : Assumptions
        The point's assumptions; each of its seeds (``a.seeds``) is run.
    claims : sequence of str
        Ids of claims judged themselves (:data:`flexexo.reproduction.claims.CLAIMS`).
    cases : sequence of str
        The cases to run: Cases 1–4 at least (plausibility looks at all their runs), and
        ``"sampling"`` for a claim on the sampling sweep.

    Returns
    -------
    dict
        The point's columns of the module's text, without its indices and coordinates.

    Raises
    ------
    ValueError
        If ``cases`` lacks one of Cases 1–4, or a claim needs a case not run.
    """
    cases = tuple(cases)
    if {"case1", "case2", "case3", "case4"} - set(cases):
        raise ValueError(f"cases: expected Cases 1-4 among them (plausibility looks at every "
                         f"run of them), got {list(cases)!r}")
    numbers = []
    for seed in a.seeds:
        runs = {case: run_case(case, a, seed) for case in cases}
        # Through the file's form, as the reproduction's workers: what numbers.json would hold.
        nums = {case: CASE_NUMBERS[case].from_json(case_numbers(case, runs[case], a).to_json())
                for case in cases}
        plaus = Plausibility.from_json(plausibility(runs, a, nums["case4"]).to_json())
        numbers.append(SeedNumbers(**{c: nums.get(c) for c in CASE_NUMBERS}, plausibility=plaus,
                                   runs={c: {n: run_record(r) for n, r in runs[c].items()}
                                         for c in cases}))
    ok, fails = plausible(numbers)
    row = {"seeds": len(numbers), "plausible": ok, "fails": "; ".join(fails)}
    for col in MEASURE_COLUMNS:
        vals = [getattr(n.plausibility, col) for n in numbers]
        row[col] = max(vals) if all(math.isfinite(v) for v in vals) else math.nan
    for col in FLAG_COLUMNS:
        row[col] = _flag([getattr(n.plausibility, col) for n in numbers])
    for cid in claims:
        spec = claim(cid)
        case = "case" + spec.case if spec.case.isdigit() else spec.case
        if case not in cases:
            raise ValueError(f"claims: {cid!r} needs the case {case!r}, which is not run")
        v = judge(spec, numbers, "map")
        row[cid] = v.verdict
        for key, val in (("value", v.value), ("low", v.low), ("high", v.high)):
            row[f"{cid}:{key}"] = math.nan if val is None else float(val)
        row[f"{cid}:reason"] = v.reason
    return row


def _task(args):
    spec, (i, j, x, y) = args
    return {"i": i, "j": j, spec.axes[0].name: x, spec.axes[1].name: y,
            **judge_point(spec.point(x, y), spec.claims, spec.cases)}


def _frame(spec: VerdictMapSpec, start: int, rows: list):
    import numpy as np

    pd = _pandas()
    df = pd.DataFrame(rows)
    df.insert(0, "point", np.arange(start, start + len(rows), dtype=np.int64))
    for col in ("i", "j", "seeds"):
        df[col] = df[col].astype(np.int64)
    return df


def load_verdict_spec(path) -> VerdictMapSpec:
    """Read and check a verdict map's TOML file.

    Parameters
    ----------
    path : path-like
        The spec file (UTF-8 TOML), as :mod:`flexexo.studies.mapspec` describes.

    Returns
    -------
    VerdictMapSpec

    Raises
    ------
    ValueError
        If the file is not valid TOML, or as
        :func:`~flexexo.studies.mapspec.verdict_spec_from_dict`.
    """
    import tomllib

    try:
        data = tomllib.loads(Path(path).read_bytes().decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ValueError(f"spec: not a valid UTF-8 TOML file: {exc}") from None
    return verdict_spec_from_dict(data)


def render_verdict_spec(spec: VerdictMapSpec) -> str:
    """A TOML file that :func:`load_verdict_spec` reads back as ``spec``.

    Parameters
    ----------
    spec : VerdictMapSpec

    Returns
    -------
    str
    """
    import json

    def val(v):
        if isinstance(v, str):
            return json.dumps(v, ensure_ascii=False)
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        return repr(v)

    d = spec.describe()
    lines = [f"# verdict map {spec.name!r}, as flexexo.studies read it", "[study]"]
    lines += [f"{k} = {val(v)}" for k, v in d["study"].items()]
    if d["base"]:
        lines += ["", "[base]"] + [f"{k} = {val(v)}" for k, v in d["base"].items()]
    for a in d["axis"]:
        lines += ["", "[[axis]]"] + [f"{k} = {val(v)}" for k, v in a.items()]
    return "\n".join(lines) + "\n"


def _study_json(spec: VerdictMapSpec, fingerprint: str, done: int) -> bytes:
    import json

    from flexexo._version import __version__

    units = {"point": "", "i": "", "j": "", "seeds": "", "plausible": "", "fails": "",
             "max_windup_rad": "rad", "max_torque_Nm": "N·m", "max_motor_speed_rad_s": "rad/s"}
    units.update({a.name: a.unknown.unit for a in spec.axes})
    units.update({f"{c}:{k}": claim(c).unit for c in spec.claims for k in ("value", "low", "high")})
    body = {"format": FORMAT, "kind": spec.kind, "name": spec.name, "version": __version__,
            "fingerprint": fingerprint, "spec_sha256": spec.digest(), "spec": spec.describe(),
            "size": spec.size, "chunk_size": spec.chunk_size, "n_chunks": spec.n_chunks,
            "chunks_done": done, "complete": done == spec.n_chunks, "units": units}
    return (json.dumps(body, indent=1, ensure_ascii=False) + "\n").encode()


def run_map(spec, out, *, workers: int = 2, progress: bool = True,
            max_chunks: int | None = None):
    """Run a verdict map into ``out``, or finish the one there: the results as a table.

    Parameters
    ----------
    spec : VerdictMapSpec or path-like
        The map, or its TOML file (copied to ``out/spec.toml``).
    out : path-like
        The output folder: new, empty, or written by an earlier run of the same spec under
        the same code, whose finished chunks are kept.
    workers : int
        Local processes, >= 1; each judges whole points.
    progress : bool
        Show a progress bar of the points (only where stderr is a terminal).
    max_chunks : int, optional
        Stop after writing this many chunks (a rerun finishes the map).

    Returns
    -------
    pandas.DataFrame
        One row per point written so far, in grid order; the columns of the module's text.

    Raises
    ------
    ValueError
        Naming the argument: ``out`` holding files not written by a study or changed since,
        or a study of other code or another spec; ``workers`` or ``max_chunks`` not a
        positive integer.
    """
    import contextlib
    import hashlib
    import multiprocessing

    from tqdm import tqdm

    text = None
    if not isinstance(spec, VerdictMapSpec):
        text = Path(spec).read_text(encoding="utf-8")
        spec = load_verdict_spec(spec)
    for name, value in (("workers", workers), ("max_chunks", max_chunks)):
        if value is None and name == "max_chunks":
            continue
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"{name}: expected a positive integer, got {value!r}")
    out = Path(out)
    fingerprint = _fingerprint()
    listed, study = _open(out, spec, fingerprint)
    (out / CHUNKS).mkdir(parents=True, exist_ok=True)
    folder = _Folder(out, listed)
    spec_bytes = (text if text is not None else render_verdict_spec(spec)).encode("utf-8")
    done = {c for c in range(spec.n_chunks)
            if _chunk_name(c) in folder.listed and (out / _chunk_name(c)).is_file()}
    if study is None or folder.listed.get("spec.toml") != hashlib.sha256(spec_bytes).hexdigest():
        folder.commit({"spec.toml": spec_bytes, STUDY: _study_json(spec, fingerprint, len(done))})
    todo = [c for c in range(spec.n_chunks) if c not in done][:max_chunks]
    show = progress and sys.stderr is not None and sys.stderr.isatty()
    local = workers > 1 and "fork" in multiprocessing.get_all_start_methods() and todo
    with contextlib.ExitStack() as stack:
        pool = (stack.enter_context(multiprocessing.get_context("fork").Pool(workers))
                if local else None)
        bar = stack.enter_context(tqdm(total=spec.size, disable=not show, desc=spec.name,
                                       unit="point", file=sys.stderr,
                                       initial=spec.size - sum(min(spec.chunk_size, spec.size - c
                                                                   * spec.chunk_size)
                                                               for c in range(spec.n_chunks)
                                                               if c not in done)))
        for c in todo:
            start = c * spec.chunk_size
            tasks = [(spec, r) for r in spec.rows(start, min(spec.size, start + spec.chunk_size))]
            rows = pool.map(_task, tasks, chunksize=1) if pool is not None else list(map(_task, tasks))
            done.add(c)
            folder.commit({_chunk_name(c): _parquet(_frame(spec, start, rows)),
                           STUDY: _study_json(spec, fingerprint, len(done))})
            bar.update(len(rows))
    if len(done) == spec.n_chunks and RESULTS not in folder.listed:
        pd = _pandas()
        table = pd.concat([pd.read_parquet(out / _chunk_name(c), engine="pyarrow")
                           for c in range(spec.n_chunks)], ignore_index=True)
        folder.commit({RESULTS: _parquet(table)})
    return load_map(out, partial=True)


def load_map(out, partial: bool = False):
    """The results of a verdict map written by :func:`run_map`.

    Parameters
    ----------
    out : path-like
        The map's folder.
    partial : bool
        Give the chunks written so far if the map is not complete.

    Returns
    -------
    pandas.DataFrame
        ``results.parquet`` (or the chunks so far); ``attrs["study"]`` holds ``study.json``
        and ``attrs["spec"]`` the :class:`~flexexo.studies.mapspec.VerdictMapSpec`.

    Raises
    ------
    ValueError
        If ``out`` holds no verdict map, or it is not complete and ``partial`` is false.
    """
    import json

    pd = _pandas()
    out = Path(out)
    try:
        study = json.loads((out / STUDY).read_text())
    except (OSError, ValueError):
        raise ValueError(f"out: expected a folder written by run_map, got {str(out)!r}, which "
                         f"holds no readable {STUDY}") from None
    if study.get("format") != FORMAT:
        raise ValueError(f"out: expected a verdict map ({FORMAT}), got {study.get('format')!r} "
                         f"in {str(out)!r}")
    spec = verdict_spec_from_dict(study["spec"])
    if (out / RESULTS).is_file() and study.get("complete"):
        table = pd.read_parquet(out / RESULTS, engine="pyarrow")
    elif partial:
        chunks = [out / _chunk_name(c) for c in range(study["n_chunks"])
                  if (out / _chunk_name(c)).is_file()]
        table = (pd.concat([pd.read_parquet(p, engine="pyarrow") for p in chunks],
                           ignore_index=True) if chunks else pd.DataFrame())
    else:
        raise ValueError(f"out: the map in {str(out)!r} is not complete "
                         f"({study.get('chunks_done')} of {study.get('n_chunks')} chunks); "
                         f"rerun run_map to finish it, or pass partial=True")
    table.attrs["study"] = study
    table.attrs["spec"] = spec
    return table
