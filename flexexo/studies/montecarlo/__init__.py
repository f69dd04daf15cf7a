"""Monte Carlo robustness: the claims judged on many plants drawn around one scenario.

``spec`` (the stated uncertainties, the seeded draws and the study's TOML file), ``run``
(each drawn plant judged as a map's point, in resumable chunks:
:func:`~flexexo.studies.montecarlo.run.run_montecarlo`,
:func:`~flexexo.studies.montecarlo.run.load_montecarlo`) and ``report`` (each claim's
fraction of plants with its interval, the measured values' distributions, a few plants'
runs).
"""
from flexexo.studies.montecarlo.spec import (DRAWN, KIND, REALISTIC, TENTH, UNCERTAINTIES,
                                             MonteCarloSpec, Uncertainty, draws,
                                             load_montecarlo_spec, montecarlo_spec_from_dict)
from flexexo.studies.montecarlo.run import FORMAT, load_montecarlo, run_montecarlo

__all__ = ["DRAWN", "KIND", "REALISTIC", "TENTH", "UNCERTAINTIES", "MonteCarloSpec",
           "Uncertainty", "draws", "load_montecarlo_spec", "montecarlo_spec_from_dict",
           "FORMAT", "run_montecarlo", "load_montecarlo"]
