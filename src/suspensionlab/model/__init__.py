"""The model: the parameters, the electrohydraulic quarter car and the NAC's equations.

- :mod:`.params`: :class:`Params`, validated and immutable, with units and evidence labels;
- :mod:`.gains`: a controller's own :class:`~.gains.GainSet`;
- :mod:`.layout`: the flat parameter vector of the compiled code (:func:`~.layout.pack`);
- :mod:`.plant` (eqs. 1-10), :mod:`.passive`, :mod:`.valve` (the rated servovalve);
- the NAC: :mod:`.filter` (eqs. 15-17), :mod:`.landing_tire` (eqs. 12-14), :mod:`.rbf`
  (eqs. 21-23), :mod:`.backstepping` (eqs. 26-50), :mod:`.zero_dynamics` (eqs. 58-73).

Imports: road, numerics, infra.
"""

from .gains import GainSet, gain
from .params import ParameterError, Params, load_params, make_params
from .valve import RATED_CURRENT_MA, rated_current_mA

__all__ = ["Params", "ParameterError", "make_params", "load_params", "GainSet", "gain",
           "rated_current_mA", "RATED_CURRENT_MA"]
