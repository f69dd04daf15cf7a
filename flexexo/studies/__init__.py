"""Studies: where each claim holds, as grids of runs around a rung of the ladder.

``spec`` (a study as a small TOML file, checked: :func:`load_spec`), ``grid`` (each row's
plant, controller and settings, and what a run leaves in the table) and ``sweep`` (the grid
run in chunks on the batch engine, resumably, into Parquet files: :func:`run_sweep`,
:func:`load_sweep`). Pandas and pyarrow are needed to run or load a sweep
(``pip install 'flexexo[studies]'``), not to import this layer.
"""
from flexexo.studies.spec import Axis, Metrics, StudySpec, load_spec, spec_from_dict
from flexexo.studies.grid import Plan, Summary
from flexexo.studies.sweep import load_sweep, render_spec, run_sweep

__all__ = ["Axis", "Metrics", "StudySpec", "load_spec", "spec_from_dict", "Plan", "Summary",
           "run_sweep", "load_sweep", "render_spec"]
