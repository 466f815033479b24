"""The systems a simulation can run: each is a compiled component (states, parameters,
outputs) plugged into the same integrators. Add one by registering a :class:`System`."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import nac, passive
from .engine import Compiled
from .layout import pack
from .params import Params


@dataclass(frozen=True)
class System:
    """A closed loop: its compiled right-hand side and how to start it."""

    name: str
    description: str
    state_names: tuple[str, ...]
    output_names: tuple[str, ...]
    compiled: Compiled
    pack: Callable[[Params], np.ndarray]
    initial_state: Callable[[Params], np.ndarray]
    state_scale: Callable[[Params], np.ndarray]
    is_controller: bool
    n_work: int

    @property
    def n_states(self) -> int:
        return len(self.state_names)

    def tolerances(self, prm: Params, rtol: float, atol_scale: float | None = None):
        """(atol, xlim) per state: atol = atol_scale (default rtol) x the state's scale; a
        state beyond xlim (1e6 x its scale; 1e9 for the adaptive states) has diverged."""
        scale = self.state_scale(prm)
        atol = (rtol if atol_scale is None else atol_scale) * scale
        xlim = 1e6 * scale * np.where(np.arange(scale.size) < 8, 1.0, 1e3)
        return atol, xlim


def _passive_scale(prm: Params) -> np.ndarray:
    return np.array([0.01, 0.1, 0.01, 0.1])


def _nac_scale(prm: Params) -> np.ndarray:
    s = np.empty(nac.N_STATES)
    s[:8] = (0.01, 0.1, 0.01, 0.1, 1e-3 * prm.Ps, 1e-7, 0.01, 1e-3)
    s[8:23] = 1e-3
    s[23] = 1e-3 * prm.beta_bounds[1]
    return s


def _beta_hat0(prm: Params) -> float:
    """Initial beta_hat: the middle of [beta_min, beta_max] (assumed)."""
    lo, hi = prm.beta_bounds
    return 0.5 * (lo + hi)


_PASSIVE = Compiled("passive", passive.rhs, passive.outputs)
_NAC = Compiled("closed_loop", nac.rhs, nac.outputs)  # NAC and ANNC: one compiled loop

SYSTEMS: dict[str, System] = {
    "passive": System("passive", "passive suspension: spring, damper and tire",
                      passive.STATE_NAMES, passive.OUTPUT_NAMES, _PASSIVE,
                      lambda prm: pack(prm), lambda prm: np.zeros(passive.N_STATES),
                      _passive_scale, False, passive.N_WORK),
    "nac": System("nac", "NAC: nonlinear filter + landing tire + adaptive RBF backstepping",
                  nac.STATE_NAMES, nac.OUTPUT_NAMES, _NAC,
                  lambda prm: pack(prm, filtered=True),
                  lambda prm: nac.initial_state(_beta_hat0(prm)), _nac_scale, True,
                  nac.N_WORK),
    "annc": System("annc", "ANNC: the same adaptive backstepping without the filter (y = xs)",
                   nac.STATE_NAMES, nac.OUTPUT_NAMES, _NAC,
                   lambda prm: pack(prm, filtered=False),
                   lambda prm: nac.initial_state(_beta_hat0(prm)), _nac_scale, True,
                  nac.N_WORK),
}


def get_system(name: str) -> System:
    try:
        return SYSTEMS[name.lower()]
    except KeyError:
        raise ValueError(f"unknown system {name!r}; choose one of "
                         f"{', '.join(sorted(SYSTEMS))}") from None
