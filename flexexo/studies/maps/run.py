"""Verdict maps: where each claim holds, over a grid of two of the platform's unknowns.

A verdict map (:mod:`flexexo.studies.maps.spec`) judges the paper's claims at every point of
a grid of two unknowns (:mod:`flexexo.studies.maps.unknowns`) around one scenario. At a point,
:func:`judge_point` runs the cases as the reproduction runs them
(:func:`flexexo.reproduction.cases.run_case`, reduced by
:func:`~flexexo.reproduction.cases.case_numbers` and read back through the form
``numbers.json`` holds, as :func:`flexexo.reproduction.reproduce.run_scenario` and its
workers do), judges each claim with the scorecard's own
:func:`flexexo.reproduction.claims.judge` (lost runs, premises, the seeds' spread, the
floors) and the point's plausibility with
:func:`flexexo.reproduction.plausibility.plausibility` and
:func:`~flexexo.reproduction.plausibility.plausible`. Nothing of the rules is written here.

:func:`run_map` runs a map in chunks of points on local processes into a study folder
(:mod:`flexexo.studies.store`: ``spec.toml``, ``study.json`` with the version and the code
fingerprint, ``chunks/chunk-NNNNN.parquet``, ``results.parquet``, ``manifest.json``),
resumably; :func:`load_map` reads it back.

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
from pathlib import Path

from flexexo.reproduction.cases import case_numbers, run_case, run_record
from flexexo.reproduction.claims import claim, judge
from flexexo.reproduction.numbers import CASE_NUMBERS, Plausibility, SeedNumbers
from flexexo.reproduction.plausibility import PLAUSIBILITY_CRITERIA, plausibility, plausible
from flexexo.studies.maps.spec import VerdictMapSpec, verdict_spec_from_dict
from flexexo.studies import store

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

    df = store.pandas().DataFrame(rows)
    df.insert(0, "point", np.arange(start, start + len(rows), dtype=np.int64))
    for col in ("i", "j", "seeds"):
        df[col] = df[col].astype(np.int64)
    return df


def load_verdict_spec(path) -> VerdictMapSpec:
    """Read and check a verdict map's TOML file.

    Parameters
    ----------
    path : path-like
        The spec file (UTF-8 TOML), as :mod:`flexexo.studies.maps.spec` describes.

    Returns
    -------
    VerdictMapSpec

    Raises
    ------
    ValueError
        If the file is not valid TOML, or as
        :func:`~flexexo.studies.maps.spec.verdict_spec_from_dict`.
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
    d = spec.describe()
    lines = [f"# verdict map {spec.name!r}, as flexexo.studies read it", "[study]"]
    lines += [f"{k} = {store.toml_value(v)}" for k, v in d["study"].items()]
    if d["base"]:
        lines += ["", "[base]"] + [f"{k} = {store.toml_value(v)}" for k, v in d["base"].items()]
    for a in d["axis"]:
        lines += ["", "[[axis]]"] + [f"{k} = {store.toml_value(v)}" for k, v in a.items()]
    return "\n".join(lines) + "\n"


def _study_json(spec: VerdictMapSpec, fingerprint: str, done: int) -> bytes:
    units = {"point": "", "i": "", "j": "", "seeds": "", "plausible": "", "fails": "",
             "max_windup_rad": "rad", "max_torque_Nm": "N·m", "max_motor_speed_rad_s": "rad/s"}
    units.update({a.name: a.unknown.unit for a in spec.axes})
    units.update({f"{c}:{k}": claim(c).unit for c in spec.claims for k in ("value", "low", "high")})
    return store.study_json(spec, FORMAT, fingerprint, done, units, kind=spec.kind)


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
    text = None
    if not isinstance(spec, VerdictMapSpec):
        text = Path(spec).read_text(encoding="utf-8")
        spec = load_verdict_spec(spec)

    def chunk(start, stop, pool):
        tasks = [(spec, r) for r in spec.rows(start, stop)]
        return _frame(spec, start, pool.map(_task, tasks, chunksize=1) if pool is not None
                      else list(map(_task, tasks)))

    store.run_chunks(spec, out, spec_text=text if text is not None else render_verdict_spec(spec),
                     study=lambda fingerprint, done: _study_json(spec, fingerprint, done),
                     chunk=chunk, unit="point", workers=workers, progress=progress,
                     max_chunks=max_chunks)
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
        and ``attrs["spec"]`` the :class:`~flexexo.studies.maps.spec.VerdictMapSpec`.

    Raises
    ------
    ValueError
        If ``out`` holds no verdict map, or it is not complete and ``partial`` is false.
    """
    table = store.load_table(out, FORMAT, "a verdict map", "run_map", partial)
    table.attrs["spec"] = verdict_spec_from_dict(table.attrs["study"]["spec"])
    return table
