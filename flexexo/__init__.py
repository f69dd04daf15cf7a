"""flexexo — an open reproduction of the improved super-twisting sliding-mode
controller for a flexible two-link upper-limb exoskeleton (Actuators 2023, 12, 32).

Layers, each a subpackage that imports only from the ones before it
-------------------------------------------------------------------
model         parameters, the SymPy derivation, its generated CasADi code, the numeric model
paper         the paper's printed tables and the errata found so far (a module)
control       PID, STSMC, ISTSMC; their discretizations, rate estimators and sensors
sim           references, disturbances, the sampled closed loop, batches, results
analysis      metrics, the stability proof's checks, sampled-data accuracy, PID scans
reproduction  the scenarios, the paper's claims and rules, the reproduction and its report
export        the controllers as C99 with a replay harness

This face hands on the names a user needs; everything else is in its layer.
"""
from flexexo._version import __version__
from flexexo.model import (PARAM_NAMES, Params, casadi_function, coriolis_matrix, energy,
                           equivalent_control, gravity_vector, joint_derivatives, linearization,
                           mass_matrix, plant_rhs, sliding_variable)
from flexexo.control import ISTSMC, PID, STSMC, Controller, Sensor
from flexexo.sim import ClosedLoop, SimulationResultList
from flexexo.sim import (ActuatorFault, Constant, ExternalTorque, Friction, LossCriterion,
                         Reference, SimulationResult, Sine, Step, load_result, rest_state,
                         simulate, simulate_batch)
from flexexo.analysis import accuracy_orders, sampled_sup
from flexexo.export import CExport, export_c, replay_c, replay_python

__all__ = ["Params", "PARAM_NAMES", "mass_matrix", "coriolis_matrix", "gravity_vector",
           "plant_rhs", "energy", "joint_derivatives", "linearization", "sliding_variable",
           "equivalent_control", "casadi_function", "__version__",
           "Controller", "PID", "STSMC", "ISTSMC", "Constant", "Step", "Sine",
           "Reference", "Friction", "Sensor", "ActuatorFault", "ExternalTorque",
           "LossCriterion", "SimulationResult", "simulate", "simulate_batch", "rest_state",
           "load_result", "CExport", "export_c", "replay_c", "replay_python",
           "accuracy_orders", "sampled_sup"]
__all__ += ["ClosedLoop", "SimulationResultList"]
