"""The systems a simulation can run: the passive suspension, and the electrohydraulic plant
closed by every registered controller (:mod:`suspensionlab.controllers`). Each is a compiled
right-hand side plugged into the same integrators; :data:`SYSTEMS` lists them all.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass

import numpy as np

from ..controllers.base import BASE_OUTPUTS, N_MEAS, Controller, Law
from ..controllers.registry import get as get_controller
from ..controllers.registry import names as controller_names
from ..infra.checks import did_you_mean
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
    """``prm`` with the values controller ``ctrl`` fixes (an ablation such as
    ``nac_nolanding`` fixes kappa_Rh = 0); ``prm`` itself when it fixes none or they hold."""
    fixed = ctrl.fixed if ctrl else {}
    if not fixed or all(getattr(prm, k) == v for k, v in fixed.items()):
        return prm
    return prm.replace(**fixed)


_COMPILED: dict[Law, Compiled] = {}


def _compiled(ctrl: Controller) -> Compiled:
    """One compiled loop per law (the NAC family shares one; a law registered again under
    the same name gets its own)."""
    law = ctrl.law
    if law not in _COMPILED:
        rhs, outputs = law.loop()
        # "closed_loop" keeps the NAC's historical name (batch and cache keys use it)
        _COMPILED[law] = Compiled("closed_loop" if law.name == "nac" else f"loop_{law.name}",
                                  rhs, outputs)
    return _COMPILED[law]


def controlled_system(ctrl: Controller) -> System:
    """The electrohydraulic plant (eqs. 1-10) closed by ``ctrl``."""

    return System(
        ctrl.name, ctrl.description, PLANT_STATES + ctrl.state_names,
        BASE_OUTPUTS + ctrl.signal_names, _compiled(ctrl),
        lambda prm, c=ctrl: c.parameter_vector(effective_params(c, prm)),
        lambda prm, c=ctrl: np.concatenate((np.zeros(N_PLANT), c.initial_state(prm))),
        lambda prm, c=ctrl: np.concatenate((plant_scale(prm), c.state_scale(prm))),
        True, N_MEAS + max(1, ctrl.law.n_work), ctrl)


PASSIVE = _passive_system()
_SYSTEMS: dict[Controller, System] = {}


def system_names() -> tuple[str, ...]:
    """Every system a run can name: ``passive`` and each registered controller."""
    return ("passive", *controller_names())


def get_system(name: str) -> System:
    """The system ``name`` (case-insensitive), read from the controller registry when called;
    a clear error for an unknown one."""
    if not isinstance(name, str):
        raise TypeError(f"system must be a string naming one of {', '.join(system_names())} "
                        f"(got {type(name).__name__})")
    if name.lower() == "passive":
        return PASSIVE
    try:
        ctrl = get_controller(name)
    except ValueError:
        raise ValueError(f"unknown system {name!r}{did_you_mean(name, system_names())}; "
                         f"choose one of {', '.join(sorted(system_names()))}") from None
    if ctrl not in _SYSTEMS:
        _SYSTEMS[ctrl] = controlled_system(ctrl)
    return _SYSTEMS[ctrl]


class _Systems(Mapping[str, System]):
    """Every system by name, read from the registry at each access (read-only)."""

    def __getitem__(self, name: str) -> System:
        if not isinstance(name, str) or name.lower() not in system_names():
            raise KeyError(name)
        return get_system(name)

    def __iter__(self) -> Iterator[str]:
        return iter(system_names())

    def __len__(self) -> int:
        return len(system_names())


#: Every system by name: a live, read-only view of the registry (plus ``passive``).
SYSTEMS: Mapping[str, System] = _Systems()
