"""Simulation: closed loops, their checks, runs and results (quarter car).

- :mod:`.systems`: every system a run can name, built from the controller registry when used;
- :mod:`.checks`: the up-front checks of every runner (types, ranges, size of the work);
- :mod:`.simulate`: one quarter-car run (:func:`simulate_quarter`);
- :mod:`.batch`: many parameter variants in parallel (:func:`simulate_batch`);
- :mod:`.sampled`: the ECU loop: sampled, late, limited, noisy, estimated
  (:func:`simulate_sampled`);
- :mod:`.results`: :class:`Result`, :class:`SimulationError`, atomic export;
- :mod:`.analysis`: linearisation about equilibrium.

Imports: presets, hardware, controllers, model, road, scoring, numerics, infra.
"""

from .batch import simulate_batch
from .results import Result, SimulationError, SimulationInterrupted, SolverStats
from .sampled import DiscreteNAC, simulate_sampled
from .simulate import simulate_quarter
from .systems import SYSTEMS, System, get_system, system_names

__all__ = ["simulate_quarter", "simulate_batch", "simulate_sampled", "DiscreteNAC", "Result",
           "SimulationError", "SimulationInterrupted", "SolverStats", "SYSTEMS", "System",
           "get_system", "system_names"]
