"""The simulation entry point: ``simulate(system, case=..., road=..., params=...)``."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np

from .engine import _P, NONFINITE, OK, TOO_MANY, UNDERFLOW
from .params import Params, load_params, make_params
from .results import BASE_COLUMNS, Result, SimulationError, SolverStats
from .road import Road
from .road import case as road_case
from .systems import get_system

_STATUS = {NONFINITE: "the state diverged (non-finite or beyond 1e6 x its scale)",
           UNDERFLOW: "the step size fell below its minimum", TOO_MANY: "too many steps"}


def resolve_params(params: Params | dict | str | Path | None) -> Params:
    """Params from a Params object, a dict of overrides, or a TOML file path."""
    if params is None:
        return Params()
    if isinstance(params, Params):
        return params
    if isinstance(params, dict):
        return make_params(params)
    return load_params(params)


def resolve_road(case: int | None, road: Road | None) -> Road:
    if road is not None and case is not None:
        raise ValueError("give either case= or road=, not both")
    if road is not None:
        if not isinstance(road, Road):
            raise TypeError(f"road must be a suspensionlab.road.Road (got {type(road)})")
        return road
    return road_case(1 if case is None else int(case))


def output_grid(t_end: float, dt_out: float) -> np.ndarray:
    """The uniform output grid 0, dt_out, ..., (nearest multiple of dt_out to t_end)."""
    n_out = int(round(t_end / dt_out)) + 1
    return np.linspace(0.0, (n_out - 1) * dt_out, n_out)


def _check_numbers(t_end: float, dt_out: float, rtol: float, max_step: float, dt: float):
    for name, v in (("t_end", t_end), ("dt_out", dt_out), ("rtol", rtol),
                    ("max_step", max_step), ("dt", dt)):
        if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a finite number > 0 (got {v!r})")
    if dt_out > t_end:
        raise ValueError(f"dt_out ({dt_out}) must not exceed t_end ({t_end})")
    if not 1e-13 <= rtol <= 1e-1:
        raise ValueError(f"rtol must be in [1e-13, 0.1] (got {rtol})")


# |h lambda| limits on the imaginary axis: DP5(4) about 3.3, classical RK4 2.8
_STABILITY = {"dopri5": 3.3, "rk4": 2.8}


def _check_stability(system: str, prm: Params, t_end: float, method: str, dt: float,
                     max_steps: int) -> None:
    """Refuse up front a run an explicit integrator cannot finish: the linearised loop's
    fastest mode fixes the largest stable step (e.g. the printed Vt puts it at 8e10 rad/s)."""
    from .analysis import closed_loop_eigenvalues

    lam = float(np.max(np.abs(closed_loop_eigenvalues(system, prm))))
    limit = _STABILITY.get(method, 3.3)
    if method == "rk4" and lam * dt > limit:
        raise ValueError(f"rk4 with dt = {dt:g} s is unstable: the loop's fastest mode is "
                         f"{lam:.3g} rad/s, so dt must be < {limit / lam:.3g} s")
    if method == "dopri5" and t_end * lam / limit > max_steps:
        raise ValueError(f"the loop's fastest mode is {lam:.3g} rad/s: an explicit integrator "
                         f"needs at least {t_end * lam / limit:.3g} steps for {t_end:g} s "
                         f"(max_steps = {max_steps}); check Vt and the design gains "
                         "(docs/errata.md E1, E14)")


def simulate(system: str = "nac", case: int | None = None, road: Road | None = None,
             t_end: float = 3.0, params: Params | dict | str | Path | None = None,
             dt_out: float = 1e-3, method: Literal["dopri5", "rk4"] = "dopri5",
             rtol: float = 1e-6, atol_scale: float | None = None, max_step: float = 1e-2,
             dt: float = 1e-4, backend: Literal["numba", "scipy"] = "numba",
             scipy_method: str = "RK45", max_steps: int = 10_000_000,
             x0: dict[str, float] | None = None) -> Result:
    """Simulate one system on one road.

    Parameters
    ----------
    system : {"passive", "nac", "annc"}
    case : int, optional
        Road Case 1-4 of the paper (default 1 when no ``road`` is given).
    road : Road, optional
        Any road built with :mod:`suspensionlab.road`.
    t_end : float
        Final time, s.
    params : Params, dict of overrides, or path to a TOML file, optional
    dt_out : float
        Output grid spacing, s.
    method : {"dopri5", "rk4"}
        Adaptive Dormand-Prince 5(4) (default) or fixed-step RK4 with step ``dt``.
    rtol : float
        Relative tolerance of the adaptive method; the absolute tolerance of each state is
        ``atol_scale`` (default ``rtol``) times the state's typical scale.
    max_step : float
        Largest step of the adaptive method, s.
    backend : {"numba", "scipy"}
        The compiled engine, or SciPy's ``solve_ivp`` on the same equations in plain Python
        (the reference; slow).
    x0 : dict, optional
        Initial values of some states by name (default: rest at static equilibrium).

    Returns
    -------
    Result

    Examples
    --------
    >>> from suspensionlab import simulate
    >>> res = simulate("passive", case=2, t_end=3.0)
    >>> res.metrics["liftoff_intervals"] != []
    True
    """
    sysm = get_system(system)
    prm = resolve_params(params)
    rd = resolve_road(case, road)
    _check_numbers(t_end, dt_out, rtol, max_step, dt)
    if sysm.is_controller and prm.Ct <= 0:
        raise ValueError("Ct must be > 0 N s/m for the NAC/ANNC: the landing tire (eq. 13) "
                         "divides by it")
    if sysm.is_controller and backend == "numba":
        _check_stability(sysm.name, prm, t_end, method, dt, max_steps)
    t_out = output_grid(t_end, dt_out)
    p = sysm.pack(prm)
    x_init = sysm.initial_state(prm)
    for name, value in (x0 or {}).items():
        if name not in sysm.state_names:
            raise ValueError(f"x0: unknown state {name!r} of {sysm.name}; states are "
                             f"{', '.join(sysm.state_names)}")
        if not np.isfinite(value):
            raise ValueError(f"x0: {name} must be finite (got {value!r})")
        x_init[sysm.state_names.index(name)] = float(value)
    atol, xlim = sysm.tolerances(prm, rtol, atol_scale)
    bps = rd.breakpoints(float(t_out[-1]))
    ra = rd.arrays
    comp = sysm.compiled
    if backend == "numba":
        if method == "dopri5":
            X, status, tf, xf, st = comp.dopri5(x_init, p, ra, t_out, bps, rtol, atol, xlim,
                                                max_step, 1e-12, max_steps, _P, sysm.n_work)
        elif method == "rk4":
            X, status, tf, xf, st = comp.rk4(x_init, p, ra, t_out, bps, xlim, dt, max_steps,
                                             sysm.n_work)
        else:
            raise ValueError(f"method must be 'dopri5' or 'rk4' (got {method!r})")
        if status != OK:
            raise SimulationError(f"{system}: {_STATUS.get(status, status)}", float(tf),
                                  dict(zip(sysm.state_names, map(float, xf))))
        stats = SolverStats(method, backend, int(st[0]), int(st[1]), int(st[2]))
    elif backend == "scipy":
        X, nfev = comp.scipy(x_init, p, ra, t_out, bps, rtol, atol, max_step, scipy_method)
        stats = SolverStats(scipy_method, backend, -1, -1, int(nfev))
    else:
        raise ValueError(f"backend must be 'numba' or 'scipy' (got {backend!r})")
    Y = comp.outputs_on_grid(t_out, X, p, ra, len(sysm.output_names))
    return build_result(sysm, rd, prm, t_out, X, Y, stats)


def build_result(sysm, rd: Road, prm: Params, t_out, X, Y, stats) -> Result:
    """A Result from the states X and outputs Y on the grid t_out; the base columns first,
    then (for controllers) their internal states and signals."""
    sig: dict[str, Any] = {"t": t_out}
    for i, name in enumerate(sysm.state_names):
        sig[name] = X[:, i]
    for i, name in enumerate(sysm.output_names):
        sig[name] = Y[:, i]
    for name in ("PL", "Av", "u"):  # the passive suspension has no actuator
        sig.setdefault(name, np.zeros_like(t_out))
    extra = tuple(n for n in sig if n not in BASE_COLUMNS) if sysm.is_controller else ()
    return Result(sysm.name, rd, prm, sig, stats, extra)
