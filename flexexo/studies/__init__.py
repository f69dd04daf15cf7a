"""Studies: where each claim holds, over grids, drawn plants and tuned gains around a rung.

One sub-package per kind of study: ``sweep`` (a grid of runs with their metrics),
``maps`` (verdict maps: the claims judged over two of the platform's unknowns),
``montecarlo`` (the claims judged on plants drawn within a stated uncertainty) and
``tuning`` (every controller tuned by one stated procedure, and the claims judged again).
Beside them: ``store`` (the resumable, chunked folder every sweep, map and Monte Carlo study
writes), ``study`` (a study file of any kind: :func:`load_spec`, :func:`run_sweep`, what
``python -m flexexo sweep`` runs) and ``overview`` (each claim on the base, over the maps and
tuned, beside the scorecard). Pandas and pyarrow are needed to run or load a study
(``pip install 'flexexo[studies]'``), not to import this layer.
"""
from flexexo.studies.sweep.spec import Axis, Metrics, StudySpec, spec_from_dict
from flexexo.studies.sweep.grid import Plan, Summary
from flexexo.studies.sweep.run import load_sweep, render_spec
from flexexo.studies.maps.unknowns import UNKNOWNS, Unknown
from flexexo.studies.maps.spec import MapAxis, VerdictMapSpec, verdict_spec_from_dict
from flexexo.studies.maps.run import judge_point, load_map, run_map
from flexexo.studies.study import load_spec, run_sweep

__all__ = ["Axis", "Metrics", "StudySpec", "load_spec", "spec_from_dict", "Plan", "Summary",
           "run_sweep", "load_sweep", "render_spec", "UNKNOWNS", "Unknown", "MapAxis",
           "VerdictMapSpec", "verdict_spec_from_dict", "judge_point", "run_map", "load_map"]
