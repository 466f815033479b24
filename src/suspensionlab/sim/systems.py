"""The systems a simulation can run: the passive suspension, and the electrohydraulic plant
closed by every registered controller (:mod:`suspensionlab.controllers`). Each is a compiled
right-hand side plugged into the same integrators; :data:`SYSTEMS` lists them all.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..controllers import CONTROLLERS, Controller
from ..controllers.base import BASE_OUTPUTS, N_MEAS
from ..model import passive
from ..model.layout import pack
from ..model.params import ParameterError, Params
from ..model.plant import N_PLANT
from ..numerics.engine import Compiled

PLANT_STATES = ("xs", "vs", "xu", "vu", "PL", "Av")


@dataclass(frozen=True)
class System:
    """A closed loop (or the passive suspension): its compiled right-hand side and how to
    start it."""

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
    controller: Controller | None = None

    @property
    def n_states(self) -> int:
        return len(self.state_names)

    def effective(self, prm: Params) -> Params:
        """The parameters the run uses: ``prm`` with the values the controller fixes (an
        ablation such as ``nac_nolanding`` fixes kappa_Rh = 0)."""
        return effective_params(self.controller, prm)

    def check_overrides(self, names) -> None:
        """Refuse an override of a value the controller fixes."""
        fixed = self.controller.fixed if self.controller else {}
        bad = sorted(set(names) & set(fixed))
        if bad:
            shown = ', '.join(f'{k} = {fixed[k]:g}' for k in bad)
            raise ParameterError(f"{self.name} fixes {shown}"
                                 "; use another system to change it")

    def tolerances(self, prm: Params, rtol: float, atol_scale: float | None = None):
        """(atol, xlim) per state: atol = atol_scale (default rtol) x the state's scale; a
        state beyond xlim (1e6 x its scale; 1e9 for adaptive states) has diverged."""
        scale = self.state_scale(prm)
        atol = (rtol if atol_scale is None else atol_scale) * scale
        xlim = 1e6 * scale * np.where(np.arange(scale.size) < 8, 1.0, 1e3)
        return atol, xlim


def plant_scale(prm: Params) -> np.ndarray:
    """Typical magnitude of each plant state (SI), for tolerances and divergence limits."""
    return np.array([0.01, 0.1, 0.01, 0.1, 1e-3 * prm.Ps, 1e-7])


def _passive_system() -> System:
    return System("passive", "passive suspension: spring, damper and tire",
                  passive.STATE_NAMES, passive.OUTPUT_NAMES,
                  Compiled("passive", passive.rhs, passive.outputs),
                  lambda prm: pack(prm), lambda prm: np.zeros(passive.N_STATES),
                  lambda prm: np.array([0.01, 0.1, 0.01, 0.1]), False, passive.N_WORK)


def effective_params(ctrl: Controller | None, prm: Params) -> Params:
    fixed = ctrl.fixed if ctrl else {}
    if not fixed or all(getattr(prm, k) == v for k, v in fixed.items()):
        return prm
    return prm.replace(**fixed)


_COMPILED: dict[str, Compiled] = {}


def _compiled(ctrl: Controller) -> Compiled:
    """One compiled loop per law (the NAC family shares one)."""
    name = ctrl.law.name
    if name not in _COMPILED:
        rhs, outputs = ctrl.law.loop()
        # "closed_loop" keeps the NAC's historical name (batch and cache keys use it)
        _COMPILED[name] = Compiled("closed_loop" if name == "nac" else f"loop_{name}", rhs,
                                   outputs)
    return _COMPILED[name]


def controlled_system(ctrl: Controller) -> System:
    """The electrohydraulic plant (eqs. 1-10) closed by ``ctrl``."""

    return System(
        ctrl.name, ctrl.description, PLANT_STATES + ctrl.state_names,
        BASE_OUTPUTS + ctrl.signal_names, _compiled(ctrl),
        lambda prm, c=ctrl: c.pack(effective_params(c, prm)),
        lambda prm, c=ctrl: np.concatenate((np.zeros(N_PLANT), c.initial_state(prm))),
        lambda prm, c=ctrl: np.concatenate((plant_scale(prm), c.state_scale(prm))),
        True, N_MEAS + max(1, ctrl.law.n_work), ctrl)


SYSTEMS: dict[str, System] = {"passive": _passive_system(),
                              **{n: controlled_system(c) for n, c in CONTROLLERS.items()}}


def get_system(name: str) -> System:
    """The system ``name`` (case-insensitive); a clear error for an unknown one."""
    if not isinstance(name, str):
        raise TypeError(f"system must be a string naming one of {', '.join(sorted(SYSTEMS))} "
                        f"(got {type(name).__name__})")
    try:
        return SYSTEMS[name.lower()]
    except KeyError:
        raise ValueError(f"unknown system {name!r}; choose one of "
                         f"{', '.join(sorted(SYSTEMS))}") from None
