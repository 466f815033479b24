"""A controller as a compiled component, and the one closed-loop template they all plug into.

A controller is its own states ``xc``, its own parameters (the tail of the parameter vector
``p`` that its ``pack`` builds) and a compiled law::

    u = law(t, y, xc, p, dxc, wk)      # valve current, mA; writes dxc = d xc / dt

where ``y`` holds the eight measurable signals ``xs, vs, xu, vu, PL, Av, xr, vr`` (SI). The
closed loop fills ``y`` only with what the controller declares it measures; every other entry
is NaN, so a law that computes with a signal it did not declare makes the run fail
(non-finite state) instead of silently using it (a law that only compares it, where NaN is
false, would not be caught: the registered laws do arithmetic with every signal they read).
``wk`` is scratch owned by the integrator (the hot path allocates nothing).

The plant (eqs. 1-10, :func:`suspensionlab.model.plant.plant_rhs`) and its options (tire contact,
current limit, relief valve) are the same for every controller: the loop template below is
the only place where plant and controller meet. One loop is compiled per law (``specialise``),
cached under the source-hashed directory like every compiled function of the package.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..model.gains import GAINS, GainSet, gain_values
from ..model.plant import N_PLANT, plant_rhs, saturate_current, tire_force, tire_outputs
from ..numerics.jit import jit, specialise
from ..road.profile import road_eval

MEASURABLE = ("xs", "vs", "xu", "vu", "PL", "Av", "xr", "vr")
N_MEAS = len(MEASURABLE)
# the outputs every closed loop has, before the controller's own signals
BASE_OUTPUTS = ("xr", "vr", "F_Dt", "F_contact", "Rh", "ST", "as", "u")
N_BASE_OUT = len(BASE_OUTPUTS)

# bound per controller by `specialise`
LAW = None
SIGNALS = None
MEASURED = np.ones(N_MEAS)
N_CTRL_WORK = 1


@jit
def measure(t, ts, x, p, road, mask, y):
    """The road (xr, vr) and tire force at t, and the measurements y: the plant state and the
    road where ``mask`` is 1, NaN elsewhere.

    Parameters
    ----------
    t : float
        Time, s.
    ts : float
        The time that selects the road's active components (inside the current step; see
        :func:`~suspensionlab.road.profile.road_eval`), s.
    x : ndarray
        The closed loop's state: the plant's xs, vs, xu, vu, PL, Av (m, m/s, Pa, m^2) first,
        then the controller's states.
    p : ndarray
        The parameter vector (:mod:`suspensionlab.model.layout`).
    road : tuple of ndarray
        The road's arrays (:attr:`Road.arrays <suspensionlab.road.profile.Road.arrays>`).
    mask : ndarray, shape (8,)
        1.0 for each of the signals of :data:`MEASURABLE` the controller measures, 0.0 for the
        others (:attr:`Law.mask`).
    y : ndarray, shape (8,)
        Written: the measurements xs, vs, xu, vu, PL, Av, xr, vr (SI), NaN where ``mask`` is 0.

    Returns
    -------
    xr, vr, F_Dt : float
        Road height (m) and velocity (m/s), and the dynamic tire force of eq. 4 (N, unclipped).
    """
    xr, vr = road_eval(t, ts, road[0], road[1], road[2], road[3])
    f_dt = tire_force(x[2], x[3], xr, vr, p)
    for i in range(N_PLANT):
        y[i] = x[i] if mask[i] > 0.5 else np.nan
    y[6] = xr if mask[6] > 0.5 else np.nan
    y[7] = vr if mask[7] > 0.5 else np.nan
    return xr, vr, f_dt


def _loop_rhs(t, ts, x, p, road, dx, wk):
    """dx/dt of plant + controller: y from the plant state and road, u = LAW(...), plant."""
    y = wk[0:N_MEAS]
    xr, vr, f_dt = measure(t, ts, x, p, road, MEASURED, y)
    u = LAW(t, y, x[N_PLANT:], p, dx[N_PLANT:], wk[N_MEAS:])
    plant_rhs(x, u, f_dt, p, dx)


def _loop_outputs(t, x, p, road, out):
    """BASE_OUTPUTS, then the controller's own signals (SIGNALS) at time t."""
    wk = np.empty(N_MEAS + N_CTRL_WORK)
    dx = np.empty(x.shape[0])
    y = wk[0:N_MEAS]
    xr, vr, f_dt = measure(t, t, x, p, road, MEASURED, y)
    u = LAW(t, y, x[N_PLANT:], p, dx[N_PLANT:], wk[N_MEAS:])
    plant_rhs(x, u, f_dt, p, dx)
    tire_outputs(x, xr, vr, f_dt, p, out)
    out[6] = dx[1]
    out[7] = saturate_current(u, p)
    SIGNALS(t, y, x[N_PLANT:], dx[N_PLANT:], p, wk[N_MEAS:], out[N_BASE_OUT:])


@jit
def no_signals(t, y, xc, dxc, p, wk, out):
    """The signal law of a controller without extra signals: writes nothing.

    Parameters
    ----------
    t : float
        Time, s.
    y : ndarray, shape (8,)
        The measurements xs, vs, xu, vu, PL, Av, xr, vr (SI; NaN where not measured).
    xc : ndarray
        The controller's states.
    dxc : ndarray
        Their derivatives, as the law wrote them.
    p : ndarray
        The parameter vector (:mod:`suspensionlab.model.layout`).
    wk : ndarray
        Scratch.
    out : ndarray, shape (0,)
        The controller's signals (none).
    """
    return None


@jit
def no_projection(xc, p):
    """The projection of a controller whose states need none after a discrete update: leaves
    ``xc`` as it is.

    Parameters
    ----------
    xc : ndarray
        The controller's states.
    p : ndarray
        The parameter vector (:mod:`suspensionlab.model.layout`).
    """
    return None


@dataclass(frozen=True)
class Law:
    """The compiled part of a controller: what it measures, its law and its signals.

    Attributes
    ----------
    name : str
        The controller's name (a lower-case identifier); it names the compiled loop.
    measures : tuple of str
        The signals the law reads, from :data:`MEASURABLE` (``xs, vs, xu, vu, PL, Av, xr,
        vr``); the others reach it as NaN.
    law : numba dispatcher
        The compiled law ``u = law(t, y, xc, p, dxc, wk)``: valve current u in mA, writes
        ``dxc`` (calling convention in :mod:`suspensionlab.controllers.registry`).
    signals : numba dispatcher
        The compiled ``signals(t, y, xc, dxc, p, wk, out)`` that writes the controller's own
        output signals into ``out`` (:func:`no_signals` if it has none).
    n_work : int
        Floats of scratch the law needs in ``wk``.
    project : numba dispatcher
        Compiled ``project(xc, p)``: keeps the states inside their set after a discrete-time
        update (a projected adaptation law such as the NAC's beta_hat, eq. 50);
        :func:`no_projection` by default.

    Raises
    ------
    ValueError
        ``measures`` names a signal that is not in :data:`MEASURABLE`.
    """

    name: str
    measures: tuple[str, ...]
    law: Any
    signals: Any
    n_work: int
    #: compiled ``project(xc, p)``: keeps the states inside their set after a discrete-time
    #: update (a projected adaptation law such as the NAC's beta_hat, eq. 50)
    project: Any = no_projection

    def __post_init__(self) -> None:
        bad = [m for m in self.measures if m not in MEASURABLE]
        if bad:
            raise ValueError(f"{self.name}: cannot measure {bad}; choose from {MEASURABLE}")

    @property
    def mask(self) -> np.ndarray:
        return np.array([1.0 if m in self.measures else 0.0 for m in MEASURABLE])

    def loop(self):
        """(rhs, outputs) of the closed loop, compiled and cached once per law (keyed by the
        law itself: a law registered again under the same name gets its own loop)."""
        if self not in _LOOPS:
            b = dict(LAW=self.law, SIGNALS=self.signals, MEASURED=self.mask,
                     N_CTRL_WORK=max(1, self.n_work))
            _LOOPS[self] = (specialise(_loop_rhs, f"loop_rhs_{self.name}", **b),
                            specialise(_loop_outputs, f"loop_outputs_{self.name}", **b))
        return _LOOPS[self]


_LOOPS: dict[Law, tuple[Any, Any]] = {}


@dataclass(frozen=True, eq=False)
class Controller:
    """A registered controller: a compiled :class:`Law` and how to start and scale it.

    Two controllers are equal only if they are the same object.

    Attributes
    ----------
    name : str
        The name it is registered under (a lower-case identifier).
    description : str
        One line for tables and ``--help``.
    law : Law
        The compiled law, what it measures and its signals.
    state_names : tuple of str
        Names of the controller's own states ``xc``.
    signal_names : tuple of str
        Names of the extra signals the signal law writes into each run's results.
    pack : callable(Params) -> ndarray
        The parameter vector ``p`` before the controller's own gains
        (:func:`suspensionlab.model.layout.pack` and whatever the controller adds).
    initial_state : callable(Params) -> ndarray
        The controller's states at rest.
    state_scale : callable(Params) -> ndarray
        Typical magnitude of each controller state (tolerances, divergence limits).
    source : str
        The reference of the law's equations.
    tuning : str
        How its gains were chosen.
    fixed : dict of str to value
        Parameter values the controller imposes (an ablation such as the NAC without its
        landing tire is the NAC law with ``kappa_Rh = 0``).
    gains : GainSet subclass or None
        The controller's own :class:`~suspensionlab.model.gains.GainSet` (None: it has none,
        or its gains are fields of :class:`~suspensionlab.model.params.Params`, as the
        built-in baselines').
    needs_tire_damping : bool
        The controller uses the landing tire (eq. 13 divides by Ct): Ct = 0 is refused.
    requires : callable() -> None, optional
        Raises a one-line ImportError (naming the extra to install) when an optional package
        the design needs is missing; every runner calls it before any work.
    substep : callable(Params) -> float, optional
        The largest step, s, with which a sampled loop may integrate the controller's own
        states by RK4 (its fastest mode's time scale; None: the loop's default, 1 ms). An
        ECU implements a continuous design discretised; a step beyond RK4's stability limit
        would make the controller diverge on its own.
    """

    name: str
    description: str
    law: Law
    state_names: tuple[str, ...]
    signal_names: tuple[str, ...]
    pack: Callable[[Any], np.ndarray]
    initial_state: Callable[[Any], np.ndarray]
    state_scale: Callable[[Any], np.ndarray]
    source: str
    tuning: str
    fixed: dict[str, Any] = field(default_factory=dict)
    gains: type[GainSet] | None = None
    #: the controller uses the landing tire (eq. 13 divides by Ct): Ct = 0 is refused
    needs_tire_damping: bool = False
    #: raises a one-line ImportError when an optional package the design needs is missing
    requires: Callable[[], None] | None = None
    #: the largest RK4 step, s, of its own states in a sampled loop (None: the loop's default)
    substep: Callable[[Any], float] | None = None

    @property
    def measures(self) -> tuple[str, ...]:
        """The signals the law reads (a subset of :data:`MEASURABLE`)."""
        return self.law.measures

    def parameter_vector(self, prm: Any) -> np.ndarray:
        """The vector ``p`` the law receives: ``pack(prm)`` with the controller's own gains
        (``prm.gains`` over the gain set's defaults) in ``p[GAINS:GAINS + n]``.

        Parameters
        ----------
        prm : Params
            The parameters of the run (with the values the controller fixes already applied,
            see :func:`suspensionlab.sim.systems.effective_params`).

        Returns
        -------
        ndarray
            The parameter vector (:mod:`suspensionlab.model.layout`, then the gains at
            :data:`~suspensionlab.model.gains.GAINS`).
        """
        p = self.pack(prm)
        if self.gains is not None:
            g = gain_values(self.gains, self.name, prm.gains).vector()
            p[GAINS:GAINS + g.size] = g
        return p
