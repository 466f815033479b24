"""The one entry point of a single run: ``simulate(system, ..., vehicle=...)``.

It dispatches to the quarter car (:func:`suspensionlab.sim.simulate.simulate_quarter`) or the
full car (:func:`suspensionlab.vehicle.simulate.simulate_full`); both check every argument
before any work starts.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from .infra.checks import check_choice
from .model.params import Params
from .road.profile import Road
from .sim.simulate import simulate_quarter
from .vehicle.simulate import simulate_full

__all__ = ["simulate"]

VEHICLES = ("quarter", "full")


def simulate(system: str = "nac", case: int | None = None, road: Road | Any | None = None,
             t_end: float = 3.0, params: Params | Any | dict | str | Path | None = None,
             dt_out: float = 1e-3,
             method: Literal["dopri5", "rk4", "rosenbrock", "auto"] = "dopri5",
             rtol: float = 1e-6, atol_scale: float | None = None, max_step: float = 1e-2,
             dt: float | None = None, backend: Literal["numba", "scipy"] = "numba",
             scipy_method: str | None = None, max_steps: int = 10_000_000,
             x0: dict[str, float] | None = None,
             vehicle: Literal["quarter", "full"] = "quarter"):
    if check_choice("vehicle", vehicle, VEHICLES) == "full":
        return simulate_full(system, case, road, t_end, params, dt_out, method, rtol,
                             atol_scale, max_step, dt, backend, scipy_method, max_steps, x0)
    return simulate_quarter(system, case, road, t_end, params, dt_out, method, rtol,
                            atol_scale, max_step, dt, backend, scipy_method, max_steps, x0)


_VEHICLE_DOC = '''    vehicle : {"quarter", "full"}
        The quarter car (default) or the full car with the controller at every corner
        (:func:`suspensionlab.vehicle.simulate.simulate_full`: ``road`` may then be a
        four-wheel ``Road4``, ``params`` a ``FullCarParams``; it returns a
        ``FullCarResult`` with columns ``heave``, ``pitch``, ``roll``, ``ST_fl``, ...).

'''


def _doc() -> str:
    """The quarter car's docstring with the ``vehicle`` argument: one text for both."""
    doc = simulate_quarter.__doc__ or ""
    head, sep, tail = doc.partition("    Returns\n    -------")
    doc = head.rstrip("\n") + "\n" + _VEHICLE_DOC + sep + tail
    doc = doc.replace("one road: the quarter car (``suspensionlab.sim.simulate`` with\n    "
                      "``vehicle=\"quarter\"``).", "one road, on the quarter car or the full car.")
    return doc.replace("from suspensionlab.sim.simulate import simulate_quarter",
                       "from suspensionlab import simulate").replace(
        "simulate_quarter(\"passive\"", "simulate(\"passive\"")


simulate.__doc__ = _doc()
