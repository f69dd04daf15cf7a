"""flexexo — an open reproduction of the improved super-twisting sliding-mode
controller for a flexible two-link upper-limb exoskeleton (Actuators 2023, 12, 32).

Modules
-------
params     physical parameters (:class:`Params`)
symbolic   the sympy derivation (imported on demand; needs sympy)
codegen    CasADi code generation from the symbolic model
model      numeric model backed by the generated code
simulation the sampled-data closed loop (with disturbances, sensors, results,
           sample_graph, engine, layouts and batch)
sampling   sampled-data accuracy of the super-twisting loops on the sliding variable
"""
from flexexo.params import PARAM_NAMES, Params
from flexexo.model import (casadi_function, coriolis_matrix, energy, equivalent_control,
                           gravity_vector, joint_derivatives, linearization, mass_matrix,
                           plant_rhs, sliding_variable)

__version__ = "0.1.0"

__all__ = ["Params", "PARAM_NAMES", "mass_matrix", "coriolis_matrix", "gravity_vector",
           "plant_rhs", "energy", "joint_derivatives", "linearization", "sliding_variable",
           "equivalent_control", "casadi_function", "__version__"]

from flexexo.controllers import ISTSMC, PID, STSMC, Controller, SuperTwisting
from flexexo.references import Constant, Reference, Sine, Step
from flexexo.disturbances import ActuatorFault, ExternalTorque, Friction
from flexexo.sensors import Sensor
from flexexo.loss import LossCriterion
from flexexo.results import SimulationResult, load_result
from flexexo.simulation import rest_state, simulate
from flexexo.batch import simulate_batch

__all__ += ["Controller", "PID", "STSMC", "ISTSMC", "SuperTwisting", "Constant", "Step", "Sine",
            "Reference", "Friction", "Sensor", "ActuatorFault", "ExternalTorque",
            "LossCriterion", "SimulationResult", "simulate", "simulate_batch", "rest_state", "load_result"]

from flexexo.export import CExport, export_c, replay_c, replay_python

__all__ += ["CExport", "export_c", "replay_c", "replay_python"]

from flexexo.sampling import accuracy_orders, sampled_sup

__all__ += ["accuracy_orders", "sampled_sup"]
