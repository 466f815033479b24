"""Linear analysis of a closed loop about static equilibrium (used by the errata's evidence).

The Jacobian is taken by central differences of the compiled right-hand side. That is fine for
analysis; it is never used inside a controller (the controller's Lemma-1 derivatives are exact).
"""

from __future__ import annotations

import numpy as np

from ..model.params import Params
from ..presets import resolve_params
from ..road.profile import flat
from .systems import get_system


def jacobian(system: str, params: Params | dict | None = None, x: np.ndarray | None = None,
             rel_step: float = 1e-6, p: np.ndarray | None = None) -> np.ndarray:
    """d(dx/dt)/dx of ``system`` at state x (default: static equilibrium) on a flat road.

    ``params``: a Params, a dict of overrides or a TOML path (as :func:`simulate` takes).
    ``p``: the compiled parameter vector to use instead of ``system.pack(params)`` (e.g. a
    controller designed for ``params`` on a plant whose entries differ).

    Parameters
    ----------
    system : {"passive", "nac", "annc", ...}
        The system's name (``suspensionlab.sim.systems.get_system``).
    params : Params, dict of overrides or path to a TOML file, optional
        As :func:`suspensionlab.sim.simulate` takes them (default: the calibrated defaults).
    x : ndarray, optional
        The state (SI units, the system's ``state_names``) to linearise at (default: static
        equilibrium).
    rel_step : float
        Central-difference step, relative to each state's typical scale.
    p : ndarray, optional
        The compiled parameter vector to use instead of ``system.pack(params)``.
    """

    s = get_system(system)
    prm = resolve_params(params)
    p = s.pack(prm) if p is None else np.asarray(p, dtype=float)
    x0 = s.initial_state(prm) if x is None else np.asarray(x, dtype=float)
    if x0.shape != (s.n_states,) or not np.all(np.isfinite(x0)):
        raise ValueError(f"x must be {s.n_states} finite values, the states of {s.name}")
    road = flat().arrays
    scale = s.state_scale(prm)
    n = x0.size
    J = np.empty((n, n))
    fp = np.empty(n)
    fm = np.empty(n)
    wk = np.empty(s.n_work)
    for i in range(n):
        h = rel_step * scale[i]
        xp = x0.copy()
        xm = x0.copy()
        xp[i] += h
        xm[i] -= h
        s.compiled.rhs(0.0, 0.0, xp, p, road, fp, wk)
        s.compiled.rhs(0.0, 0.0, xm, p, road, fm, wk)
        J[:, i] = (fp - fm) / (2 * h)
    return J


class NonFiniteLoop(ValueError):
    """The closed loop's rates at rest are NaN or inf: the law returned NaN or inf there (or
    computed with a signal it does not declare). Runners turn it into a
    :class:`~suspensionlab.sim.results.SimulationError` at t = 0 with the state at rest."""


def closed_loop_eigenvalues(system: str, params: Params | dict | None = None) -> np.ndarray:
    """Eigenvalues (1/s) of the linearised closed loop, fastest first.

    Parameters
    ----------
    system : {"passive", "nac", "annc", ...}
        The system's name (``suspensionlab.sim.systems.get_system``).
    params : Params, dict of overrides or path to a TOML file, optional
        As :func:`suspensionlab.sim.simulate` takes them (default: the calibrated defaults).
    """
    J = jacobian(system, params)
    if not np.all(np.isfinite(J)):
        bad = sorted({int(i) for i in np.argwhere(~np.isfinite(J))[:, 0]})
        raise NonFiniteLoop(
            f"{system}: the loop linearised at rest is not finite (the rates of states "
            f"{bad} are NaN or inf): does the law compute with a signal it does not declare "
            "in measures (those reach it as NaN)?")
    ev = np.linalg.eigvals(J)
    return ev[np.argsort(-np.abs(ev))]


def fastest_mode(system: str, params: Params | dict | None = None) -> tuple[float, float]:
    """(natural frequency rad/s, damping ratio) of the fastest oscillatory mode.

    Parameters
    ----------
    system : {"passive", "nac", "annc", ...}
        The system's name (``suspensionlab.sim.systems.get_system``).
    params : Params, dict of overrides or path to a TOML file, optional
        As :func:`suspensionlab.sim.simulate` takes them (default: the calibrated defaults).
    """
    ev = closed_loop_eigenvalues(system, params)
    osc = ev[np.abs(ev.imag) > 1e-9]
    if osc.size == 0:
        raise ValueError(f"{system}: the linearised loop has no oscillatory mode")
    lam = osc[np.argmax(np.abs(osc))]
    wn = float(abs(lam))
    return wn, float(-lam.real / wn)
