"""The systems a simulation can run: the passive suspension, and the electrohydraulic plant
closed by every registered controller (:mod:`suspensionlab.controllers`). Each is a compiled
right-hand side plugged into the same integrators; :data:`SYSTEMS` lists them all.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..controllers.base import BASE_OUTPUTS, N_MEAS, Controller, Law
from ..controllers.registry import get as get_controller
from ..controllers.registry import names as controller_names
from ..infra.checks import did_you_mean
from ..model import passive
from ..model.gains import GainError, qualify, running
from ..model.layout import pack
from ..model.params import ParameterError, Params, make_params
from ..model.plant import N_PLANT
from ..numerics.engine import Compiled

PLANT_STATES = ("xs", "vs", "xu", "vu", "PL", "Av")


@dataclass(frozen=True)
class System:
    """A closed loop (or the passive suspension): its compiled right-hand side and how to
    start it.

    Attributes
    ----------
    name : str
        ``"passive"`` or the controller's name.
    description : str
        One line for tables and ``--help``.
    state_names : tuple of str
        The states: the plant's xs, vs, xu, vu, PL, Av (the passive suspension: xs, vs, xu,
        vu), then the controller's.
    output_names : tuple of str
        The outputs: :data:`~suspensionlab.controllers.base.BASE_OUTPUTS`, then the
        controller's signals.
    compiled : Compiled
        The compiled right-hand side and outputs the integrators run.
    pack : callable(Params) -> ndarray
        The parameter vector of a run (with the values the controller fixes).
    initial_state : callable(Params) -> ndarray
        The state at rest.
    state_scale : callable(Params) -> ndarray
        Typical magnitude of each state (SI), for tolerances and divergence limits.
    is_controller : bool
        False for the passive suspension.
    n_work : int
        Floats of scratch the right-hand side needs.
    controller : Controller or None
        The controller that closes the loop (None: passive).
    """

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
        ablation such as ``nac_nolanding`` fixes kappa_Rh = 0).

        Parameters
        ----------
        prm : Params
            The parameters asked for.

        Returns
        -------
        Params
            :func:`effective_params` of this system's controller.
        """
        return effective_params(self.controller, prm)

    def check_overrides(self, names) -> None:
        """Refuse an override of a value the controller fixes.

        Parameters
        ----------
        names : iterable of str
            The names of the parameters the caller overrides.

        Raises
        ------
        ParameterError
            One of them is a value the controller fixes.
        """
        fixed = {self._own_name(k): v for k, v in
                 (self.controller.fixed if self.controller else {}).items()}
        bad = sorted({self._own_name(n) for n in names} & set(fixed))
        if bad:
            shown = ', '.join(f'{k} = {fixed[k]:g}' for k in bad)
            raise ParameterError(f"{self.name} fixes {shown}"
                                 "; use another system to change it")

    def _own_name(self, name: Any) -> Any:
        """A parameter's name with this controller's gains written bare ("k" for
        "controller.k"), so that both spellings compare equal."""
        if not isinstance(name, str):
            return name
        try:
            with running(self.name):
                q = qualify(name)
        except GainError:
            return name
        return q.partition(".")[2] if q and q.startswith(self.name + ".") else name

    def tolerances(self, prm: Params, rtol: float, atol_scale: float | None = None):
        """(atol, xlim) per state: atol = atol_scale (default rtol) x the state's scale; a
        state beyond xlim (1e6 x its scale; 1e9 for adaptive states) has diverged.

        Parameters
        ----------
        prm : Params
            The parameters (the state scales depend on them).
        rtol : float
            The integrator's relative tolerance.
        atol_scale : float, optional
            The absolute tolerance in units of each state's scale (default ``rtol``).

        Returns
        -------
        atol : ndarray
            Absolute tolerance per state, in the state's unit.
        xlim : ndarray
            Divergence limit per state, in the state's unit: 1e6 x its scale for the first
            eight states, 1e9 x for the others.
        """
        scale = self.state_scale(prm)
        atol = (rtol if atol_scale is None else atol_scale) * scale
        xlim = 1e6 * scale * np.where(np.arange(scale.size) < 8, 1.0, 1e3)
        return atol, xlim


def plant_scale(prm: Params) -> np.ndarray:
    """Typical magnitude of each plant state (SI), for tolerances and divergence limits.

    Parameters
    ----------
    prm : Params
        The parameters (the supply pressure Ps sets the scale of PL).

    Returns
    -------
    ndarray, shape (6,)
        0.01 m, 0.1 m/s, 0.01 m, 0.1 m/s, 1e-3 Ps (Pa), 1e-7 m^2 for xs, vs, xu, vu, PL, Av.
    """
    return np.array([0.01, 0.1, 0.01, 0.1, 1e-3 * prm.Ps, 1e-7])


def _passive_system() -> System:
    return System("passive", "passive suspension: spring, damper and tire",
                  passive.STATE_NAMES, passive.OUTPUT_NAMES,
                  Compiled("passive", passive.rhs, passive.outputs),
                  lambda prm: pack(prm), lambda prm: np.zeros(passive.N_STATES),
                  lambda prm: np.array([0.01, 0.1, 0.01, 0.1]), False, passive.N_WORK)


def effective_params(ctrl: Controller | None, prm: Params) -> Params:
    """``prm`` with the values controller ``ctrl`` fixes (an ablation such as
    ``nac_nolanding`` fixes kappa_Rh = 0); ``prm`` itself when it fixes none or they hold.

    Parameters
    ----------
    ctrl : Controller or None
        The controller (None: the passive suspension, which fixes nothing).
    prm : Params
        The parameters asked for.

    Returns
    -------
    Params
        The parameters the run uses.
    """
    fixed = ctrl.fixed if ctrl else {}
    if not fixed:
        return prm
    with running(ctrl.name):  # a fixed value may be one of the controller's own gains
        if all(prm.value(k) == v for k, v in fixed.items()):
            return prm
        return make_params(fixed, base=prm)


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
    """The electrohydraulic plant (eqs. 1-10) closed by ``ctrl``.

    Parameters
    ----------
    ctrl : Controller
        A registered controller.

    Returns
    -------
    System
        The closed loop: the six plant states, then the controller's; one compiled loop per
        law.
    """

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
    a clear error for an unknown one.

    Parameters
    ----------
    name : str
        ``"passive"`` or a registered controller's name.

    Returns
    -------
    System
        The system (built once per controller).

    Raises
    ------
    TypeError
        ``name`` is not a string.
    ValueError
        No such system (the message suggests close names).

    Examples
    --------
    >>> from suspensionlab.sim.systems import get_system
    >>> get_system("passive").state_names
    ('xs', 'vs', 'xu', 'vu')
    >>> get_system("lqr").state_names
    ('xs', 'vs', 'xu', 'vu', 'PL', 'Av')
    """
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
