"""The sampled-data closed loop: references, disturbances, the loop and its results.

``references`` and ``disturbances`` (what the loop is driven by), ``loss`` (when
a run has lost the arm), ``sample_graph`` (one sample as a CasADi graph),
``layouts`` (the packed vectors), ``engine`` and ``lanes`` (the compiled loop,
one plant or sixteen side by side), ``closed_loop`` (:class:`ClosedLoop`, the loop
as one value) and ``_runs`` (the pieces of a run), ``simulation`` (:func:`simulate`),
``batch`` (:func:`simulate_batch`), ``results`` and ``plots``.
"""
from flexexo.sim.batch import simulate_batch
from flexexo.sim.closed_loop import ClosedLoop
from flexexo.sim.disturbances import ActuatorFault, ExternalTorque, Friction
from flexexo.sim.loss import LossCriterion
from flexexo.sim.references import Constant, Reference, Sine, Step
from flexexo.sim.results import SimulationResult, SimulationResultList, load_result
from flexexo.sim.closed_loop import rest_state
from flexexo.sim.simulation import simulate

__all__ = ["simulate", "simulate_batch", "rest_state", "ClosedLoop", "SimulationResult",
           "SimulationResultList", "load_result",
           "Reference", "Constant", "Step", "Sine", "Friction", "ActuatorFault", "ExternalTorque",
           "LossCriterion"]
