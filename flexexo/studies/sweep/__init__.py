"""A sweep: a grid of runs around a rung of the ladder, with their metrics.

``spec`` (the study as a small TOML file, checked:
:func:`~flexexo.studies.sweep.spec.load_spec`), ``grid`` (each row's plant, controller and
settings, and what a run leaves in the table) and ``run`` (the grid run in chunks on the
batch engine, resumably, into Parquet files: :func:`~flexexo.studies.sweep.run.run_sweep`,
:func:`~flexexo.studies.sweep.run.load_sweep`).
"""
from flexexo.studies.sweep.spec import Axis, Metrics, StudySpec, load_spec, spec_from_dict
from flexexo.studies.sweep.grid import Plan, Summary
from flexexo.studies.sweep.run import FORMAT, load_sweep, render_spec, run_sweep

__all__ = ["Axis", "Metrics", "StudySpec", "load_spec", "spec_from_dict", "Plan", "Summary",
           "FORMAT", "run_sweep", "load_sweep", "render_spec"]
