"""Verdict maps: where each claim holds over a grid of two of the platform's unknowns.

``unknowns`` (the platform's continuous unknowns), ``spec`` (a map as a TOML file of
``kind = "verdicts"``), ``run`` (the claims judged at every point by the scorecard's rules,
in resumable chunks: :func:`~flexexo.studies.maps.run.judge_point`,
:func:`~flexexo.studies.maps.run.run_map`, :func:`~flexexo.studies.maps.run.load_map`),
``report`` (what the maps say, in words) and ``plots`` (the maps drawn; matplotlib is
imported there only).
"""
from flexexo.studies.maps.unknowns import UNKNOWNS, Unknown
from flexexo.studies.maps.spec import KIND, MapAxis, VerdictMapSpec, verdict_spec_from_dict
from flexexo.studies.maps.run import (FORMAT, judge_point, load_map, load_verdict_spec,
                                      render_verdict_spec, run_map)

__all__ = ["UNKNOWNS", "Unknown", "KIND", "MapAxis", "VerdictMapSpec", "verdict_spec_from_dict",
           "FORMAT", "judge_point", "run_map", "load_map", "load_verdict_spec",
           "render_verdict_spec"]
