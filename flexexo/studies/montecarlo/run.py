"""Run a Monte Carlo study (:mod:`flexexo.studies.montecarlo.spec`) and read it back.

:func:`run_montecarlo` judges each drawn plant with
:func:`flexexo.studies.maps.run.judge_point` (the scorecard's rules and the plausibility check;
nothing of the rules is written here), in chunks of plants on local processes, into a study
folder (:mod:`flexexo.studies.store`: ``spec.toml``, ``study.json`` with the version and the
code fingerprint, ``chunks/chunk-NNNNN.parquet``, ``results.parquet``, ``manifest.json``),
resumably; :func:`load_montecarlo` reads it back. **Columns**: ``plant`` (its index), one
column per :data:`~flexexo.studies.montecarlo.spec.DRAWN` factor (dimensionless), then
:func:`~flexexo.studies.maps.run.judge_point`'s columns.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from flexexo.reproduction.claims import claim
from flexexo.studies import store
from flexexo.studies.montecarlo.spec import (DRAWN, KIND, MonteCarloSpec, load_montecarlo_spec,
                                             montecarlo_spec_from_dict)

__all__ = ["FORMAT", "run_montecarlo", "load_montecarlo"]

#: Version of the layout of a Monte Carlo study's ``study.json`` and table.
FORMAT = "flexexo.montecarlo/1"


def _task(args):
    from flexexo.studies.maps.run import judge_point

    spec, index, factors = args
    return {"plant": index, **dict(zip(DRAWN, (float(x) for x in factors))),
            **judge_point(spec.plant(factors), spec.claims, spec.cases)}


def _study_json(spec: MonteCarloSpec, fingerprint: str, done: int) -> bytes:
    units = {"plant": "", **{n: "" for n in DRAWN}, "seeds": "", "plausible": "", "fails": "",
             "max_windup_rad": "rad", "max_torque_Nm": "N·m", "max_motor_speed_rad_s": "rad/s"}
    units.update({f"{c}:{k}": claim(c).unit for c in spec.claims for k in ("value", "low", "high")})
    return store.study_json(spec, FORMAT, fingerprint, done, units, kind=KIND)


def _render(spec: MonteCarloSpec) -> str:
    d = spec.describe()["study"]
    return "[study]\n" + "".join(f"{k} = {store.toml_value(v)}\n"
                                  for k, v in d.items())


def run_montecarlo(spec, out, *, workers: int = 2, progress: bool = True,
                   max_chunks: int | None = None):
    """Run a Monte Carlo study into ``out``, or finish the one there: the results.

    Parameters
    ----------
    spec : MonteCarloSpec or path-like
        The study, or its TOML file (copied to ``out/spec.toml``).
    out : path-like
        The output folder: new, empty, or written by an earlier run of the same spec under
        the same code, whose finished chunks are kept.
    workers : int
        Local processes, >= 1; each judges whole plants.
    progress : bool
        Show a progress bar (only where stderr is a terminal).
    max_chunks : int, optional
        Stop after writing this many chunks (a rerun finishes the study).

    Returns
    -------
    pandas.DataFrame
        One row per plant written so far, in plant order; the module's columns.

    Raises
    ------
    ValueError
        Naming the argument: ``out`` holding files not written by a study or changed since,
        or a study of other code or another spec; ``workers`` or ``max_chunks`` not a
        positive integer.
    """
    text = None
    if not isinstance(spec, MonteCarloSpec):
        text = Path(spec).read_text(encoding="utf-8")
        spec = load_montecarlo_spec(spec)
    factors = spec.factors()

    def chunk(start, stop, pool):
        tasks = [(spec, i, factors[i]) for i in range(start, stop)]
        df = store.pandas().DataFrame(pool.map(_task, tasks, chunksize=1) if pool is not None
                                      else list(map(_task, tasks)))
        for col in ("plant", "seeds"):
            df[col] = df[col].astype(np.int64)
        return df

    store.run_chunks(spec, out, spec_text=text if text is not None else _render(spec),
                     study=lambda fingerprint, done: _study_json(spec, fingerprint, done),
                     chunk=chunk, unit="plant", workers=workers, progress=progress,
                     max_chunks=max_chunks)
    return load_montecarlo(out, partial=True)


def load_montecarlo(out, partial: bool = False):
    """The results of a Monte Carlo study written by :func:`run_montecarlo`.

    Parameters
    ----------
    out : path-like
        The study's folder.
    partial : bool
        Give the chunks written so far if the study is not complete.

    Returns
    -------
    pandas.DataFrame
        ``results.parquet`` (or the chunks so far); ``attrs["study"]`` holds ``study.json``
        and ``attrs["spec"]`` the :class:`MonteCarloSpec`.

    Raises
    ------
    ValueError
        If ``out`` holds no Monte Carlo study, or it is not complete and ``partial`` is false.
    """
    table = store.load_table(out, FORMAT, "a Monte Carlo study", "run_montecarlo", partial)
    table.attrs["spec"] = montecarlo_spec_from_dict({"study": table.attrs["study"]["spec"]["study"]})
    return table
