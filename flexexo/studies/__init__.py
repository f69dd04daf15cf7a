"""Studies: where each claim holds, as grids of runs around a rung of the ladder.

``spec`` (a study as a small TOML file, checked: :func:`load_spec`), ``grid`` (each row's
plant, controller and settings, and what a run leaves in the table) and ``sweep`` (the grid
run in chunks on the batch engine, resumably, into Parquet files: :func:`run_sweep`,
:func:`load_sweep`). Verdict maps: ``unknowns`` (the platform's continuous unknowns),
``mapspec`` (a map as a TOML file of ``kind = "verdicts"``), ``maps`` (the claims judged at
every point by the scorecard's rules, in resumable chunks: :func:`run_map`, :func:`load_map`),
``map_report`` (what the maps say, in words) and ``map_plots`` (the maps drawn). ``study``
takes a file of either kind (:func:`load_spec`, :func:`run_sweep`). The fair comparison:
``tuning_space`` (each controller's search space and the cost), ``tuning_spec`` (its TOML
file), ``tuning`` (differential evolution on batched runs) and ``tuning_verdicts`` (the
claims judged with the tuned gains). ``montecarlo`` and ``montecarlo_report``: drawn plants of a stated
uncertainty, each judged as a map's point, and the fractions on which each claim holds.
``overview``: each claim on the base, over the maps and tuned, beside the scorecard. Pandas and pyarrow are
needed to run or load a study (``pip install 'flexexo[studies]'``), not to import this layer.
"""
from flexexo.studies.spec import Axis, Metrics, StudySpec, spec_from_dict
from flexexo.studies.grid import Plan, Summary
from flexexo.studies.sweep import load_sweep, render_spec
from flexexo.studies.unknowns import UNKNOWNS, Unknown
from flexexo.studies.mapspec import MapAxis, VerdictMapSpec, verdict_spec_from_dict
from flexexo.studies.maps import judge_point, load_map, run_map
from flexexo.studies.study import load_spec, run_sweep

__all__ = ["Axis", "Metrics", "StudySpec", "load_spec", "spec_from_dict", "Plan", "Summary",
           "run_sweep", "load_sweep", "render_spec", "UNKNOWNS", "Unknown", "MapAxis",
           "VerdictMapSpec", "verdict_spec_from_dict", "judge_point", "run_map", "load_map"]
