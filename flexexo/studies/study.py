"""A study of any kind, from one TOML file: a sweep of runs, a verdict map or a Monte Carlo study.

``[study] kind`` tells them apart: ``"sweep"`` (the default) is a grid of runs with their
metrics (:mod:`flexexo.studies.sweep.spec`, :mod:`flexexo.studies.sweep`); ``"verdicts"`` is a
grid of points of two unknowns with the claims judged at each
(:mod:`flexexo.studies.maps.spec`, :mod:`flexexo.studies.maps`). :func:`load_spec` and
:func:`run_sweep` take either, so that ``python -m flexexo sweep SPEC --out DIR`` runs both;
``"montecarlo"`` is the claims judged on drawn plants (:mod:`flexexo.studies.montecarlo`).
"""
from __future__ import annotations


from flexexo.studies import maps, montecarlo, store, sweep
from flexexo.studies.maps.spec import KIND, VerdictMapSpec, verdict_spec_from_dict
from flexexo.studies.sweep.spec import StudySpec, spec_from_dict

__all__ = ["load_spec", "run_sweep", "KINDS", "ROWS", "kind_of"]

#: The kinds of study, by ``[study] kind``.
KINDS = ("sweep", KIND, montecarlo.KIND)
#: What one row of each kind's table is, in the plural: runs, grid points, drawn plants.
ROWS = {"sweep": "runs", KIND: "points", montecarlo.KIND: "plants"}


def _kind(data: dict) -> str:
    study = data.get("study")
    kind = study.get("kind", "sweep") if isinstance(study, dict) else "sweep"
    if kind not in KINDS:
        raise ValueError(f"study.kind: expected one of {list(KINDS)}, got {kind!r}")
    return kind


def load_spec(path):
    """Read and check a study's TOML file, of either kind.

    Parameters
    ----------
    path : path-like
        The spec file (UTF-8 TOML).

    Returns
    -------
    StudySpec, VerdictMapSpec or MonteCarloSpec
        :func:`flexexo.studies.sweep.spec.spec_from_dict`'s spec for a sweep (``[study] kind``
        absent or ``"sweep"``), :func:`flexexo.studies.maps.spec.verdict_spec_from_dict`'s
        for ``kind = "verdicts"``,
        :func:`flexexo.studies.montecarlo.spec.montecarlo_spec_from_dict`'s for
        ``kind = "montecarlo"``.

    Raises
    ------
    ValueError
        If the file is not valid TOML, its kind is unknown, or as the kind's checks,
        naming the key's path.
    OSError
        If the file cannot be read.
    """
    data = store.read_toml(path)
    if _kind(data) == montecarlo.KIND:
        return montecarlo.montecarlo_spec_from_dict(data)
    if _kind(data) == KIND:
        return verdict_spec_from_dict(data)
    study = {k: v for k, v in data["study"].items() if k != "kind"} if "study" in data else None
    return spec_from_dict({**data, "study": study} if study is not None else data)


def kind_of(spec) -> str:
    """The kind of a spec read by :func:`load_spec`.

    Parameters
    ----------
    spec : StudySpec, VerdictMapSpec or MonteCarloSpec

    Returns
    -------
    str
        A key of :data:`ROWS`.

    Raises
    ------
    TypeError
        If ``spec`` is none of them.
    """
    if isinstance(spec, (VerdictMapSpec, montecarlo.MonteCarloSpec)):
        return spec.kind
    if isinstance(spec, StudySpec):
        return "sweep"
    raise TypeError(f"spec: expected a StudySpec, VerdictMapSpec or MonteCarloSpec, got "
                    f"{type(spec).__name__}")


def run_sweep(spec, out, *, workers: int = 2, scheduler=None, progress: bool = True,
              max_chunks: int | None = None):
    """Run a study of either kind into ``out``, or finish the one there.

    Parameters
    ----------
    spec : StudySpec, VerdictMapSpec, MonteCarloSpec or path-like
        The study, or its TOML file (copied to ``out/spec.toml``).
    out : path-like
        The output folder (see :func:`flexexo.studies.sweep.run.run_sweep` and
        :func:`flexexo.studies.maps.run.run_map`).
    workers : int
        Local worker processes, >= 1.
    scheduler : str or distributed.Client, optional
        A sweep's Dask scheduler; a verdict map runs on local processes only.
    progress : bool
        Show a progress bar (only where stderr is a terminal).
    max_chunks : int, optional
        Stop after writing this many chunks.

    Returns
    -------
    pandas.DataFrame
        The sweep's runs or the map's points written so far.

    Raises
    ------
    ValueError
        As the kind's function; for a verdict map also a ``scheduler``, which it cannot use.
    """
    kind = (kind_of(spec) if isinstance(spec, (StudySpec, VerdictMapSpec, montecarlo.MonteCarloSpec))
            else _kind(store.read_toml(spec)))
    if kind in (KIND, montecarlo.KIND):
        if scheduler is not None:
            what = "a verdict map" if kind == KIND else "a Monte Carlo study"
            raise ValueError(f"scheduler: {what} runs on local processes only, got "
                             f"{scheduler!r}")
        if kind == montecarlo.KIND:
            return montecarlo.run_montecarlo(spec, out, workers=workers, progress=progress,
                                             max_chunks=max_chunks)
        return maps.run_map(spec, out, workers=workers, progress=progress, max_chunks=max_chunks)
    if not isinstance(spec, StudySpec) and "kind" in (store.read_toml(spec).get("study") or {}):
        spec = load_spec(spec)  # the sweep's own reader knows no kind key
    return sweep.run_sweep(spec, out, workers=workers, scheduler=scheduler, progress=progress,
                           max_chunks=max_chunks)
