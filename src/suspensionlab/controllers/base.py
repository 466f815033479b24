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

The plant (eqs. 1-10, :func:`suspensionlab.plant.plant_rhs`) and its options (tire contact,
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
    road where ``mask`` is 1, NaN elsewhere. Returns (xr, vr, F_Dt)."""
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
    """The signal law of a controller without extra signals."""
    return None


@jit
def no_projection(xc, p):
    """A controller whose states need no projection after a discrete update."""
    return None


@dataclass(frozen=True)
class Law:
    """The compiled part of a controller: what it measures, its law and its signals."""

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

    ``fixed`` are parameter values the controller imposes (an ablation such as the NAC
    without its landing tire is the NAC law with ``kappa_Rh = 0``); ``source`` cites its
    equations and ``tuning`` says how its gains were chosen. ``gains`` is the controller's
    own :class:`~suspensionlab.model.gains.GainSet` (None: it has none, or its gains are
    fields of :class:`~suspensionlab.model.params.Params`, as the built-in baselines').
    Two controllers are equal only if they are the same object.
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

    @property
    def measures(self) -> tuple[str, ...]:
        """The signals the law reads (a subset of :data:`MEASURABLE`)."""
        return self.law.measures

    def parameter_vector(self, prm: Any) -> np.ndarray:
        """The vector ``p`` the law receives: ``pack(prm)`` with the controller's own gains
        (``prm.gains`` over the gain set's defaults) in ``p[GAINS:GAINS + n]``."""
        p = self.pack(prm)
        if self.gains is not None:
            g = gain_values(self.gains, self.name, prm.gains).vector()
            p[GAINS:GAINS + g.size] = g
        return p
