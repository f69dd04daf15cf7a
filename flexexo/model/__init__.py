"""The plant: physical parameters, the symbolic derivation, its generated code and the numeric model.

``params`` (:class:`Params`), ``symbolic`` (the SymPy derivation; imported on
demand, needs SymPy), ``codegen`` (SymPy → CasADi, writes ``generated/``),
``generated`` (never edited by hand), ``dynamics`` (the numeric model backed by
the generated code) and ``trig`` (sine and cosine from arithmetic alone).
"""
from flexexo.model.dynamics import (cancellation_residual, casadi_function, coriolis_matrix, energy,
                                    equivalent_control, gravity_vector, joint_derivatives,
                                    linearization, mass_matrix, plant_rhs, sliding_variable,
                                    state_space)
from flexexo.model.params import PARAM_NAMES, Params

__all__ = ["Params", "PARAM_NAMES", "mass_matrix", "coriolis_matrix", "gravity_vector",
           "plant_rhs", "energy", "joint_derivatives", "linearization", "sliding_variable",
           "equivalent_control", "casadi_function", "cancellation_residual", "state_space"]
