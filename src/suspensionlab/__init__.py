"""suspensionlab: the NAC electrohydraulic quarter-car active suspension, reproduced.

The public face: one run (:func:`simulate`), many variants (:func:`simulate_batch`), the
controller league (:func:`compare`), the parameters, the results and the roads
(:mod:`suspensionlab.road`). The folders below are the domain, each importing only those
beneath it (docs/architecture.md).

>>> from suspensionlab import simulate
>>> res = simulate("passive", case=2, t_end=3.0)
"""

from .api import simulate
from .controllers.registry import load_plugins as _load_plugins
from .infra import moved as _moved
from .infra.version import __version__
from .model.params import ParameterError, Params, load_params, make_params
from .road.profile import Road
from .sim.batch import simulate_batch
from .sim.results import Result, SimulationError, SimulationInterrupted
from .studies.compare.run import compare

__all__ = ["simulate", "simulate_batch", "compare", "Params", "make_params", "load_params",
           "ParameterError", "Result", "SimulationError", "SimulationInterrupted", "Road",
           "__version__"]

_moved.install()
_load_plugins()  # installed controller plugins, with their gains, are known from here on
