"""The fair comparison: every controller tuned by one stated procedure.

``space`` (each controller's search space and the cost), ``spec`` (the tuning's TOML file),
``run`` (differential evolution on batched runs, its folder:
:func:`~flexexo.studies.tuning.run.run_tuning`,
:func:`~flexexo.studies.tuning.run.load_tuning`; ``python -m flexexo.studies.tuning SPEC
--out DIR``) and ``verdicts`` (the claims judged with the tuned gains).
"""
from flexexo.studies.tuning.space import SPACES, Gain, run_cost, settings_of
from flexexo.studies.tuning.spec import TuningSpec, load_tuning_spec, tuning_spec_from_dict
from flexexo.studies.tuning.run import (FORMAT, OPTIMIZER, Evaluator, Tuning, load_tuning,
                                        run_tuning, tune)

__all__ = ["SPACES", "Gain", "run_cost", "settings_of", "TuningSpec", "load_tuning_spec",
           "tuning_spec_from_dict", "FORMAT", "OPTIMIZER", "Evaluator", "Tuning", "load_tuning", "run_tuning",
           "tune"]
