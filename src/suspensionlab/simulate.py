"""The simulation entry point: ``simulate(system, case=..., road=..., params=...)``.

Every argument is checked before any work starts: wrong types (a bool or a string is never a
number), out-of-range values, and runs too large to finish (memory of the output grid, number
of integrator steps, the explicit integrators' stability limit) are refused with a one-line
message naming the argument.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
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

METHODS = ("dopri5", "rk4", "rosenbrock", "auto")
BACKENDS = ("numba", "scipy")
SCIPY_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")
_EXPLICIT_SCIPY = ("RK45", "RK23", "DOP853")
#: the step of method="rk4" for the passive suspension when dt is not given, s
RK4_PASSIVE_DT = 1e-4
#: the largest output a run may allocate (states and signals on the output grid), bytes
MAX_RESULT_BYTES = 4 * 2**30
_MAX_STEPS_LIMIT = 2**62

# |h lambda| limits on the imaginary axis: DP5(4) about 3.3, classical RK4 2.8
_STABILITY = {"dopri5": 3.3, "rk4": 2.8}
# a fastest mode above this is not the nominal loop's (8.1e3 rad/s): name the likely cause
_UNPHYSICAL_MODE = 1e5

_RK4_HINT = ("the loop stiffens when the actuator saturates or the wheel lands (the "
             "up-front check linearises it at rest only): reduce dt or use dopri5")


def _shown(v: Any, n: int = 60) -> str:
    """A value as the messages show it: type and repr, cut to n characters."""
    r = repr(v)
    if len(r) > n:
        r = r[:n - 3] + "..."
    return f"{type(v).__name__} {r}"


def check_real(name: str, v: Any, unit: str = "") -> float:
    """``v`` as a float if it is a real number (numpy scalars included, bool excluded) that is
    finite and > 0; otherwise TypeError / ValueError naming ``name``."""
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
        raise TypeError(f"{name} must be a number (got {_shown(v)})")
    f = float(v)
    if not (math.isfinite(f) and f > 0):
        raise ValueError(f"{name} must be a finite number > 0{' ' + unit if unit else ''} "
                         f"(got {v!r})")
    return f


def check_int(name: str, v: Any, lo: int, hi: int) -> int:
    """``v`` as an int if it is an integer (numpy integers included, bool excluded) in
    [lo, hi]; otherwise TypeError / ValueError naming ``name``."""
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Integral):
        raise TypeError(f"{name} must be an integer (got {_shown(v)})")
    i = int(v)
    if not lo <= i <= hi:
        raise ValueError(f"{name} must be an integer in [{lo}, {hi:.3g}] (got {i})")
    return i


def check_choice(name: str, v: Any, choices: tuple[str, ...]) -> str:
    if not isinstance(v, str):
        raise TypeError(f"{name} must be one of {', '.join(map(repr, choices))} "
                        f"(got {_shown(v)})")
    if v not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))} (got {v!r})")
    return v


def resolve_params(params: Params | dict | str | Path | None) -> Params:
    """Params from a Params object, a dict of overrides, a TOML file path or a preset name
    (:mod:`suspensionlab.presets`; the rule of :func:`suspensionlab.presets.source`)."""
    if params is None:
        return Params()
    if isinstance(params, Params):
        return params
    if isinstance(params, Mapping):
        return make_params(dict(params))
    if isinstance(params, str):
        from . import presets

        return presets.resolve(params)
    if isinstance(params, Path):
        return load_params(params)
    raise TypeError("params must be a Params, a dict of overrides or the path of a TOML file "
                    f"(got {_shown(params)})")


def resolve_road(case: int | None, road: Road | None) -> Road:
    """The road of ``case`` (1-4) or ``road``; neither: Case 1; both: ValueError."""
    if road is not None and case is not None:
        raise ValueError("give either case= or road=, not both")
    if road is not None:
        if not isinstance(road, Road):
            raise TypeError(f"road must be a suspensionlab.road.Road (got {_shown(road)})")
        return road
    if case is None:
        return road_case(1)
    if isinstance(case, (bool, np.bool_)) or not isinstance(case, numbers.Integral):
        raise TypeError(f"case must be the integer 1, 2, 3 or 4 (got {_shown(case)})")
    if int(case) not in (1, 2, 3, 4):
        raise ValueError(f"case must be 1, 2, 3 or 4 (got {int(case)})")
    return road_case(int(case))


def output_grid(t_end: float, dt_out: float) -> np.ndarray:
    """The uniform output grid 0, dt_out, ..., (nearest multiple of dt_out to t_end)."""
    n_out = int(round(t_end / dt_out)) + 1
    return np.linspace(0.0, (n_out - 1) * dt_out, n_out)


def check_solver(atol_scale: Any, max_steps: Any, backend: str, method: str,
                 scipy_method: Any) -> tuple[float | None, int, str | None]:
    """The solver arguments shared by the quarter and the full car, checked: (atol_scale,
    max_steps, scipy_method)."""
    if atol_scale is not None:
        atol_scale = check_real("atol_scale", atol_scale)
        if not 1e-20 <= atol_scale <= 1.0:  # a scale of each state's typical size
            raise ValueError(f"atol_scale must be in [1e-20, 1] (got {atol_scale:g})")
    max_steps = check_int("max_steps", max_steps, 1, _MAX_STEPS_LIMIT)
    if backend == "scipy":
        if method != "dopri5":
            raise ValueError("method applies to the numba backend; the scipy backend uses "
                             "scipy_method")
        scipy_method = check_choice("scipy_method", "RK45" if scipy_method is None
                                    else scipy_method, SCIPY_METHODS)
    elif scipy_method is not None:
        raise ValueError("scipy_method applies to backend='scipy' only")
    return atol_scale, max_steps, scipy_method


def _check_numbers(t_end: float, dt_out: float, rtol: float, max_step: float,
                   dt: float | None = None) -> tuple[float, float, float, float, float | None]:
    """The time and tolerance arguments as floats, checked (types, ranges, dt_out <= t_end)."""
    t_end = check_real("t_end", t_end, "s")
    dt_out = check_real("dt_out", dt_out, "s")
    rtol = check_real("rtol", rtol)
    max_step = check_real("max_step", max_step, "s")
    if dt is not None:
        dt = check_real("dt", dt, "s")
    if dt_out > t_end:
        raise ValueError(f"dt_out ({dt_out:g} s) must not exceed t_end ({t_end:g} s)")
    if not 1e-13 <= rtol <= 1e-1:
        raise ValueError(f"rtol must be in [1e-13, 0.1] (got {rtol:g})")
    return t_end, dt_out, rtol, max_step, dt


def check_output_size(t_end: float, dt_out: float, n_signals: int) -> int:
    """The number of output samples; refuse an output grid larger than MAX_RESULT_BYTES."""
    n = t_end / dt_out + 1.0
    size = n * (n_signals + 8) * 8.0  # states, outputs and the metrics' temporaries
    if not size <= MAX_RESULT_BYTES:
        raise ValueError(f"t_end / dt_out = {t_end:g} s / {dt_out:g} s gives {n:.3g} output "
                         f"samples of {n_signals} signals, about {size / 2**30:.3g} GiB, "
                         f"above the {MAX_RESULT_BYTES / 2**30:g} GiB a run may allocate: "
                         "raise dt_out or shorten t_end")
    return int(round(t_end / dt_out)) + 1


def _refuse_steps(needed: float, why: str, t_end: float, max_steps: int, advice: str) -> None:
    if needed > max_steps:
        raise ValueError(f"{why} at least {needed:.3g} steps for t_end = {t_end:g} s, more "
                         f"than max_steps = {max_steps}: {advice}")


def _check_work(system: str, prm: Params, t_end: float, n_out: int, n_bps: int, method: str,
                dt: float | None, max_step: float, max_steps: int, explicit: bool) -> None:
    """Refuse up front a run its integrator cannot finish within max_steps, or whose fixed
    RK4 step is beyond the stability limit of the loop linearised at rest.

    The linearised loop's fastest mode fixes the largest stable step of an explicit method
    (e.g. the printed Vt puts it at 8e10 rad/s). The check is at rest only: it is necessary,
    not sufficient (the loop is stiffer where the actuator saturates or the wheel lands).
    """
    from .analysis import closed_loop_eigenvalues

    if method == "rk4":
        _refuse_steps(t_end / dt + n_bps, f"rk4 with dt = {dt:g} s needs", t_end, max_steps,
                      "raise dt or max_steps, or shorten t_end")
    else:
        _refuse_steps(t_end / max_step, f"max_step = {max_step:g} s needs", t_end, max_steps,
                      "raise max_step or max_steps, or shorten t_end")
    if not explicit:
        return
    lam = float(np.max(np.abs(closed_loop_eigenvalues(system, prm))))
    limit = _STABILITY[method]
    if method == "rk4":
        if lam * dt > limit:
            raise ValueError(f"rk4 with dt = {dt:g} s is unstable: the loop's fastest mode "
                             f"(linearised at rest) is {lam:.3g} rad/s, so dt must be < "
                             f"{limit / lam:.3g} s")
        return
    cause = (" (a mode this fast usually means an unphysical Vt or design gains: errata E1, "
             "E14)" if lam > _UNPHYSICAL_MODE else "")
    _refuse_steps(t_end * lam / limit, f"the loop's fastest mode is {lam:.3g} rad/s{cause}, "
                  "so an explicit integrator needs", t_end, max_steps,
                  "raise max_steps or shorten t_end")


def _initial_state(sysm, prm: Params, x0: Any, xlim: np.ndarray) -> np.ndarray:
    x_init = sysm.initial_state(prm)
    if x0 is None:
        return x_init
    if not isinstance(x0, Mapping):
        raise TypeError("x0 must be a dict {state name: value} (states of "
                        f"{sysm.name}: {', '.join(sysm.state_names)}; got {_shown(x0)})")
    for name, value in x0.items():
        if not isinstance(name, str) or name not in sysm.state_names:
            raise ValueError(f"x0: unknown state {name!r} of {sysm.name}; states are "
                             f"{', '.join(sysm.state_names)}")
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
            raise TypeError(f"x0: {name} must be a number (got {_shown(value)})")
        i = sysm.state_names.index(name)
        if not math.isfinite(float(value)):
            raise ValueError(f"x0: {name} must be finite (got {value!r})")
        if not abs(float(value)) <= xlim[i]:  # the state a run stops at as diverged
            raise ValueError(f"x0: {name} = {float(value):g} is beyond {xlim[i]:g}, the "
                             "value at which a run counts as diverged")
        x_init[i] = float(value)
    return x_init


def simulate(system: str = "nac", case: int | None = None, road: Road | None = None,
             t_end: float = 3.0, params: Params | dict | str | Path | None = None,
             dt_out: float = 1e-3,
             method: Literal["dopri5", "rk4", "rosenbrock", "auto"] = "dopri5",
             rtol: float = 1e-6, atol_scale: float | None = None, max_step: float = 1e-2,
             dt: float | None = None, backend: Literal["numba", "scipy"] = "numba",
             scipy_method: str | None = None, max_steps: int = 10_000_000,
             x0: dict[str, float] | None = None,
             vehicle: Literal["quarter", "full"] = "quarter") -> Result:
    """Simulate one system on one road.

    Every argument is checked before the run starts. Numbers may be Python or NumPy ints
    and floats; a bool, a string or None where a number belongs is refused (TypeError),
    never converted.

    Parameters
    ----------
    system : {"passive", "nac", "annc"}
        The passive suspension, the NAC (nonlinear filter, landing tire, adaptive RBF
        backstepping) or the ANNC (the same controller without the filter).
    case : int, optional
        Road Case 1-4 of the paper (an integer). With neither ``case`` nor ``road``, Case 1.
    road : Road, optional
        Any road built with :mod:`suspensionlab.road` (not together with ``case``).
    t_end : float
        Final time, s, > 0. The output grid ends at the multiple of ``dt_out`` nearest to it.
    params : Params, dict of overrides, or path to a TOML file, optional
        Default: the calibrated defaults of :class:`~suspensionlab.params.Params`.
    dt_out : float
        Output grid spacing, s, in (0, t_end].
    method : {"dopri5", "rk4", "rosenbrock", "auto"}
        Adaptive Dormand-Prince 5(4) (default), classical RK4 with the fixed step ``dt``,
        the L-stable Rosenbrock-W method ROS34PW2 (:mod:`suspensionlab.rosenbrock`, for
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
    vehicle : {"quarter", "full"}
        The quarter car (default) or the full car with the controller at every corner
        (:func:`suspensionlab.vehicle.simulate.simulate_full`: ``road`` may then be a
        four-wheel ``Road4``, ``params`` a ``FullCarParams``; it returns a
        ``FullCarResult`` with columns ``heave``, ``pitch``, ``roll``, ``ST_fl``, ...).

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
    >>> from suspensionlab import simulate
    >>> res = simulate("passive", case=2, t_end=3.0)
    >>> res.metrics["liftoff_intervals"] != []
    True
    """
    if check_choice("vehicle", vehicle, ("quarter", "full")) == "full":
        from .vehicle.simulate import simulate_full

        return simulate_full(system, case, road, t_end, params, dt_out, method, rtol,
                             atol_scale, max_step, dt, backend, scipy_method, max_steps, x0)
    if not isinstance(system, str):
        raise TypeError(f"system must be 'passive', 'nac' or 'annc' (got {_shown(system)})")
    sysm = get_system(system)
    method = check_choice("method", method, METHODS)
    backend = check_choice("backend", backend, BACKENDS)
    t_end, dt_out, rtol, max_step, dt = _check_numbers(t_end, dt_out, rtol, max_step, dt)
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
    prm = resolve_params(params)
    if isinstance(params, dict):
        sysm.check_overrides(params)
    prm = sysm.effective(prm)  # the values an ablation fixes (e.g. nac_noadapt: Gamma_i = 0)
    rd = resolve_road(case, road)
    road_note = _road_end_note(rd, t_end)
    if sysm.is_controller and prm.Ct <= 0:
        raise ValueError("Ct must be > 0 N s/m for the NAC/ANNC: the landing tire (eq. 13) "
                         "divides by it")
    n_signals = sysm.n_states + len(sysm.output_names)
    check_output_size(t_end, dt_out, n_signals)
    atol, xlim = sysm.tolerances(prm, rtol, atol_scale)
    x_init = _initial_state(sysm, prm, x0, xlim)
    t_out = output_grid(t_end, dt_out)
    bps = rd.breakpoints(float(t_out[-1]))
    _check_work(sysm.name, prm, float(t_out[-1]), t_out.size, bps.size, method, dt, max_step,
                max_steps, (backend == "numba" and method in ("dopri5", "rk4"))
                or scipy_method in _EXPLICIT_SCIPY)
    p = sysm.pack(prm)
    ra = rd.arrays
    comp = sysm.compiled
    if backend == "numba" and method in ("rosenbrock", "auto"):
        from . import rosenbrock

        kern = rosenbrock.kernel(comp) if method == "rosenbrock" else rosenbrock.hybrid(comp)
        X, status, tf, xf, st = kern(x_init, p, ra, t_out, bps, rtol, atol, xlim, max_step,
                                     1e-12, max_steps, _P, sysm.n_work)
        detail = ""
    elif backend == "numba" and method == "dopri5":
        X, status, tf, xf, st = comp.dopri5(x_init, p, ra, t_out, bps, rtol, atol, xlim,
                                            max_step, 1e-12, max_steps, _P, sysm.n_work)
        detail = ""
    elif backend == "numba":
        X, status, tf, xf, st = comp.rk4(x_init, p, ra, t_out, bps, xlim, dt, max_steps,
                                         sysm.n_work)
        detail = ""
    else:
        X, status, tf, xf, st, detail = comp.scipy(x_init, p, ra, t_out, bps, rtol, atol,
                                                   xlim, max_step, scipy_method, max_steps)
    if status != OK:
        state = dict(zip(sysm.state_names, map(float, xf)))
        hint = None
        if method == "rk4" and status == NONFINITE:
            msg = f"{system}: rk4 with dt = {dt:g} s diverged"
            hint = _RK4_HINT if sysm.is_controller else "reduce dt or use dopri5"
        elif status == TOO_MANY:
            msg = f"{system}: too many steps (max_steps = {max_steps})"
        else:
            msg = f"{system}: {_STATUS.get(status, status)}"
            if detail:
                msg += f" ({detail})"
        raise SimulationError(msg, float(tf), state, hint=hint)
    stats = SolverStats(scipy_method if backend == "scipy" else method, backend, int(st[0]),
                        None if st[1] < 0 else int(st[1]), int(st[2]))
    Y = comp.outputs_on_grid(t_out, X, p, ra, len(sysm.output_names))
    return build_result(sysm, rd, prm, t_out, X, Y, stats,
                        diagnostics={"road_held_after_s": road_note} if road_note else None)


def _road_end_note(rd: Road, t_end: float) -> float | None:
    """A table road that ends before t_end holds its last value after it: warn, and return
    the time it ends (kept in ``Result.diagnostics["road_held_after_s"]``)."""
    import warnings

    try:
        rd.check_t_end(t_end)
    except ValueError as exc:
        warnings.warn(str(exc), RuntimeWarning, stacklevel=3)
        return float(rd.end_time())
    return None


def build_result(sysm, rd: Road, prm: Params, t_out, X, Y, stats,
                 diagnostics: dict[str, Any] | None = None,
                 system_name: str | None = None) -> Result:
    """A Result from the states X and outputs Y on the grid t_out; the base columns first,
    then (for controllers) their internal states and signals. ``system_name`` replaces the
    system's name (e.g. "nac_sampled")."""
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
