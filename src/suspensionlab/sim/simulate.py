"""One run of the quarter car: ``simulate_quarter(system, case=..., road=..., params=...)``,
what :func:`suspensionlab.sim.simulate` runs with ``vehicle="quarter"``.

Every argument is checked before any work starts: wrong types (a bool or a string is never a
number), out-of-range values, and runs too large to finish (memory of the output grid, number
of integrator steps, the explicit integrators' stability limit) are refused with a one-line
message naming the argument.
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ..infra.checks import check_choice, shown
from ..model.params import Params
from ..numerics import interrupt, rosenbrock
from ..numerics.engine import DP5_TABLEAU, INTERRUPTED, NONFINITE, OK, TOO_MANY
from ..road.profile import Road
from .checks import (
    BACKENDS,
    EXPLICIT_SCIPY,
    METHODS,
    STATUS,
    check_numbers,
    check_output_size,
    check_solver,
    check_work,
    initial_state,
    output_grid,
    resolve_road,
    road_checks,
    road_end_note,
    run_params,
)
from .results import BASE_COLUMNS, Result, SimulationError, SimulationInterrupted, SolverStats
from .systems import get_system, system_names

#: the step of method="rk4" for the passive suspension when dt is not given, s
RK4_PASSIVE_DT = 1e-4


_RK4_HINT = ("the loop stiffens when the actuator saturates or the wheel lands (the "
             "up-front check linearises it at rest only): reduce dt or use dopri5")


def simulate_quarter(system: str = "nac", case: int | None = None, road: Road | None = None,
                     t_end: float = 3.0, params: Params | dict | str | Path | None = None,
                     dt_out: float = 1e-3,
                     method: Literal["dopri5", "rk4", "rosenbrock", "auto"] = "dopri5",
                     rtol: float = 1e-6, atol_scale: float | None = None,
                     max_step: float = 1e-2, dt: float | None = None,
                     backend: Literal["numba", "scipy"] = "numba",
                     scipy_method: str | None = None, max_steps: int = 10_000_000,
                     x0: dict[str, float] | None = None) -> Result:
    """Simulate one system on one road: the quarter car (``suspensionlab.sim.simulate`` with
    ``vehicle="quarter"``).

    Every argument is checked before the run starts. Numbers may be Python or NumPy ints
    and floats; a bool, a string or None where a number belongs is refused (TypeError),
    never converted.

    Parameters
    ----------
    system : str
        ``"passive"`` or any registered controller, case-insensitive: the NAC (``"nac"``:
        nonlinear filter, landing tire, adaptive RBF backstepping), the ANNC (``"annc"``,
        the same controller without the filter), its ablations and the arena's baselines,
        and any controller you register (docs/controllers.md). Built in:
        {BUILT_IN}.
        :func:`suspensionlab.sim.systems.system_names` lists them all.
    case : int, optional
        Road Case 1-4 of the paper (an integer). With neither ``case`` nor ``road``, Case 1.
    road : Road, optional
        Any road built with :mod:`suspensionlab.road` (not together with ``case``).
    t_end : float
        Final time, s, > 0. The output grid ends at the multiple of ``dt_out`` nearest to it.
    params : Params, dict of overrides, or path to a TOML file, optional
        Default: the calibrated defaults of :class:`~suspensionlab.model.params.Params`.
    dt_out : float
        Output grid spacing, s, in (0, t_end].
    method : {"dopri5", "rk4", "rosenbrock", "auto"}
        Adaptive Dormand-Prince 5(4) (default), classical RK4 with the fixed step ``dt``,
        the L-stable Rosenbrock-W method ROS34PW2 (:mod:`suspensionlab.numerics.rosenbrock`, for
        stiff loops), or ``"auto"``: DP5(4) that switches to ROS34PW2 wherever it is held
        at its stability limit by the loop's fastest mode, and back (docs/numerics.md).
    rtol : float
        Relative tolerance of the adaptive methods, in [1e-13, 0.1].
    atol_scale : float, optional
        The absolute tolerance of each state is ``atol_scale`` (default ``rtol``) times the
        state's typical scale (xs 1 cm, PL 1e-3 Ps, ...); in [1e-20, 1].
    max_step : float
        Largest step of the adaptive methods, s (default 10 ms; a bump that starts from rest
        would otherwise be stepped over).
    dt : float, optional
        The step of ``method="rk4"``, s; only with rk4. Required for the NAC and ANNC: the
        up-front stability check linearises the loop at rest, but the loop is stiffer where
        the actuator saturates or the wheel lands (Case 2 diverges at dt = 5e-5 s though the
        check allows 3.5e-4 s; 2e-5 s runs Cases 1-4). The passive suspension, which is
        linear up to the wheel leaving the road, defaults to 1e-4 s.
    backend : {"numba", "scipy"}
        The compiled engine, or SciPy's ``solve_ivp`` on the same equations in plain Python
        (the reference; about 100 times slower).
    scipy_method : {"RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA"}, optional
        The ``solve_ivp`` method of the scipy backend (default "RK45"); only with it.
    max_steps : int
        Most integrator steps the run may take (>= 1). A run that needs more, estimated
        from ``t_end`` / ``max_step`` (or ``dt``) and from the linearised loop's fastest
        mode, is refused before it starts.
    x0 : dict, optional
        Initial values of some states by name (default: rest at static equilibrium).

    Returns
    -------
    Result
        The time series on the output grid, the metrics, the inputs and the solver's
        statistics.

    Raises
    ------
    TypeError
        An argument of the wrong type (e.g. ``case=2.7``, ``t_end=True``, ``x0=[...]``,
        ``params=123``, ``system=None``).
    ValueError
        An argument out of range, both ``case`` and ``road``, an option that does not apply
        (``dt`` without rk4, ``scipy_method`` without the scipy backend), ``rk4`` on a
        controller without ``dt``, or a run refused up front: an output grid above
        ``MAX_RESULT_BYTES`` (4 GiB), more steps than ``max_steps``, an rk4 step beyond
        the stability limit at rest.
    ParameterError
        (a ValueError) A parameter out of its range, of the wrong type, or unknown; the
        message names the field and its allowed range.
    SimulationError
        The run diverged or could not finish; it carries the time and the state.

    Examples
    --------
    >>> from suspensionlab.sim.simulate import simulate_quarter
    >>> res = simulate_quarter("passive", case=2, t_end=3.0)
    >>> res.metrics["liftoff_intervals"] != []
    True
    """
    if not isinstance(system, str):
        raise TypeError(f"system must be a string naming 'passive' or a controller: "
                        f"{', '.join(system_names())} (got {shown(system)})")
    sysm = get_system(system)
    method = check_choice("method", method, METHODS)
    backend = check_choice("backend", backend, BACKENDS)
    t_end, dt_out, rtol, max_step, dt = check_numbers(t_end, dt_out, rtol, max_step, dt)
    atol_scale, max_steps, scipy_method = check_solver(atol_scale, max_steps, backend, method,
                                                       scipy_method)
    if method == "rk4" and dt is None:
        if sysm.is_controller:
            raise ValueError(f"method='rk4' on the {sysm.name} needs an explicit dt: the "
                             "stability check linearises the loop at rest only, and the loop "
                             "is stiffer where the actuator saturates or the wheel lands "
                             "(Case 2 diverges at dt = 5e-5 s, which the check allows); "
                             "dt = 2e-5 s runs Cases 1-4, or use dopri5")
        dt = RK4_PASSIVE_DT
    elif method != "rk4" and dt is not None:
        raise ValueError("dt is the step of method='rk4'; dopri5 chooses its own steps "
                         "(bound them with max_step)")
    prm = run_params(sysm, params)  # with the values an ablation fixes (nac_noadapt: Gamma_i = 0)
    rd = resolve_road(case, road)
    road_note = road_end_note(rd, t_end)
    road_checks(rd, prm, t_end)  # warns where a unit was likely typed wrong
    n_signals = sysm.n_states + len(sysm.output_names)
    check_output_size(t_end, dt_out, n_signals)
    atol, xlim = sysm.tolerances(prm, rtol, atol_scale)
    x_init = initial_state(sysm, prm, x0, xlim)
    t_out = output_grid(t_end, dt_out)
    bps = rd.breakpoints(float(t_out[-1]))
    check_work(sysm.name, prm, float(t_out[-1]), t_out.size, bps.size, method, dt, max_step,
                max_steps, (backend == "numba" and method in ("dopri5", "rk4"))
                or scipy_method in EXPLICIT_SCIPY)
    p = sysm.pack(prm)
    ra = rd.arrays
    comp = sysm.compiled
    if backend == "numba" and method in ("rosenbrock", "auto"):

        kern = rosenbrock.kernel(comp) if method == "rosenbrock" else rosenbrock.hybrid(comp)
        X, status, tf, xf, st = interrupt.call(kern, x_init, p, ra, t_out, bps, rtol, atol,
                                               xlim, max_step, 1e-12, max_steps, DP5_TABLEAU,
                                               sysm.n_work)
        detail = ""
    elif backend == "numba" and method == "dopri5":
        X, status, tf, xf, st = interrupt.call(comp.dopri5, x_init, p, ra, t_out, bps, rtol,
                                               atol, xlim, max_step, 1e-12, max_steps,
                                               DP5_TABLEAU, sysm.n_work)
        detail = ""
    elif backend == "numba":
        X, status, tf, xf, st = interrupt.call(comp.rk4, x_init, p, ra, t_out, bps, xlim, dt,
                                               max_steps, sysm.n_work)
        detail = ""
    else:
        X, status, tf, xf, st, detail = comp.scipy(x_init, p, ra, t_out, bps, rtol, atol,
                                                   xlim, max_step, scipy_method, max_steps)
    if status == INTERRUPTED:
        raise SimulationInterrupted(f"{sysm.name} on {rd.name}", float(tf), float(t_out[-1]),
                                    dict(zip(sysm.state_names, map(float, xf))))
    if status != OK:
        state = dict(zip(sysm.state_names, map(float, xf)))
        hint = None
        if method == "rk4" and status == NONFINITE:
            msg = f"{system}: rk4 with dt = {dt:g} s diverged"
            hint = _RK4_HINT if sysm.is_controller else "reduce dt or use dopri5"
        elif status == TOO_MANY:
            msg = f"{system}: too many steps (max_steps = {max_steps})"
        else:
            msg = f"{system}: {STATUS.get(status, status)}"
            if detail:
                msg += f" ({detail})"
        raise SimulationError(msg, float(tf), state, hint=hint)
    stats = SolverStats(scipy_method if backend == "scipy" else method, backend, int(st[0]),
                        None if st[1] < 0 else int(st[1]), int(st[2]))
    Y = comp.outputs_on_grid(t_out, X, p, ra, len(sysm.output_names))
    return build_result(sysm, rd, prm, t_out, X, Y, stats,
                        diagnostics={"road_held_after_s": road_note} if road_note else None)


# the built-in systems, read from the registry (a controller registered later is listed by
# system_names(), which the docstring names)
simulate_quarter.__doc__ = (simulate_quarter.__doc__ or "").replace("{BUILT_IN}", textwrap.fill(
    ", ".join(system_names()), 84, subsequent_indent=" " * 8))


def build_result(sysm, rd: Road, prm: Params, t_out, X, Y, stats,
                 diagnostics: dict[str, Any] | None = None,
                 system_name: str | None = None) -> Result:
    """A Result from the states X and outputs Y on the grid t_out; the base columns first,
    then (for controllers) their internal states and signals. ``system_name`` replaces the
    system's name (e.g. "nac_sampled").

    Parameters
    ----------
    sysm : System
        The compiled system that ran.
    rd : Road
        The road it ran on.
    prm : Params
        The parameters it ran with.
    t_out : ndarray
        The output grid, s.
    X : ndarray
        The states on the grid, one row per sample.
    Y : ndarray
        The outputs (derived signals) on the grid, one row per sample.
    stats : SolverStats
        What the integrator did.
    diagnostics : dict, optional
        Checks made by the producer (kept in ``Result.diagnostics``).
    system_name : str, optional
        The name the Result carries instead of the system's (e.g. "nac_sampled").
    """
    sig: dict[str, Any] = {"t": t_out}
    for i, name in enumerate(sysm.state_names):
        sig[name] = X[:, i]
    for i, name in enumerate(sysm.output_names):
        sig[name] = Y[:, i]
    for name in ("PL", "Av", "u"):  # the passive suspension has no actuator
        sig.setdefault(name, np.zeros_like(t_out))
    extra = tuple(n for n in sig if n not in BASE_COLUMNS) if sysm.is_controller else ()
    return Result(system_name or sysm.name, rd, prm, sig, stats, extra,
                  dict(diagnostics or {}))
