"""The checks every runner makes before it starts (simulate, batch, sampled, full car).

A run is refused up front, with a one-line message naming the argument, when an argument is of
the wrong type or out of range, or when the run is too large to finish: an output grid above
:data:`MAX_RESULT_BYTES`, more integrator steps than ``max_steps`` (estimated from the
linearised loop's fastest mode), or an explicit step beyond the stability limit at rest.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..infra.checks import check_choice, check_int, check_real, shown
from ..model.gains import owner_of, running
from ..model.params import ParameterError, Params
from ..numerics.engine import INTERRUPTED, NONFINITE, TOO_MANY, UNDERFLOW
from ..presets import resolve_params
from ..road.profile import Road
from ..road.profile import case as road_case
from .analysis import NonFiniteLoop, closed_loop_eigenvalues
from .results import SimulationError
from .systems import get_system

STATUS = {NONFINITE: "the state diverged (non-finite or beyond 1e6 x its scale)",
           UNDERFLOW: "the step size fell below its minimum", TOO_MANY: "too many steps",
           INTERRUPTED: "interrupted"}


METHODS = ("dopri5", "rk4", "rosenbrock", "auto")


BACKENDS = ("numba", "scipy")


SCIPY_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")


EXPLICIT_SCIPY = ("RK45", "RK23", "DOP853")


#: the largest output a run may allocate (states and signals on the output grid), bytes
MAX_RESULT_BYTES = 4 * 2**30


MAX_STEPS_LIMIT = 2**62


# |h lambda| limits on the imaginary axis: DP5(4) about 3.3, classical RK4 2.8
STABILITY = {"dopri5": 3.3, "rk4": 2.8}


# a fastest mode above this is not the nominal loop's (8.1e3 rad/s): name the likely cause
UNPHYSICAL_MODE = 1e5


#: attempts per stability-limited step of an adaptive explicit method: on a stiff loop the
#: step-size controller hovers about the stability limit, alternating accepted and rejected
#: steps (Hairer & Wanner, Solving ODEs II, sec. IV.2). Measured: the NAC on Case 2 for 20 s
#: takes 4985 steps/s, 2.0 x the 2454/s of the limit alone (8.1e3 rad/s / 3.3); so
#: ``run --t-end 3000`` (1.5e7 steps) is refused up front, not after 41 s of work.
STEP_CONTROL_FACTOR = 2.0


def resolve_road(case: int | None, road: Road | None) -> Road:
    """The road of ``case`` (1-4) or ``road``; neither: Case 1; both: ValueError.

    Parameters
    ----------
    case : int or None
        The paper's Case 1-4.
    road : Road or None
        A road built with :mod:`suspensionlab.road`.
    """
    if road is not None and case is not None:
        raise ValueError("give either case= or road=, not both")
    if road is not None:
        if not isinstance(road, Road):
            raise TypeError(f"road must be a suspensionlab.road.Road (got {shown(road)})")
        return road
    if case is None:
        return road_case(1)
    if isinstance(case, (bool, np.bool_)) or not isinstance(case, numbers.Integral):
        raise TypeError(f"case must be the integer 1, 2, 3 or 4 (got {shown(case)})")
    if int(case) not in (1, 2, 3, 4):
        raise ValueError(f"case must be 1, 2, 3 or 4 (got {int(case)})")
    return road_case(int(case))


def output_grid(t_end: float, dt_out: float) -> np.ndarray:
    """The uniform output grid 0, dt_out, ..., (nearest multiple of dt_out to t_end).

    Parameters
    ----------
    t_end : float
        Final time, s.
    dt_out : float
        Output grid spacing, s.
    """
    n_out = int(round(t_end / dt_out)) + 1
    return np.linspace(0.0, (n_out - 1) * dt_out, n_out)


def check_solver(atol_scale: Any, max_steps: Any, backend: str, method: str,
                 scipy_method: Any) -> tuple[float | None, int, str | None]:
    """The solver arguments shared by the quarter and the full car, checked: (atol_scale,
    max_steps, scipy_method).

    Parameters
    ----------
    atol_scale : float, optional
        Absolute tolerance relative to each state's scale, in [1e-20, 1].
    max_steps : int
        Most integrator steps the run may take.
    backend : {"numba", "scipy"}
        The engine.
    method : str
        The numba integrator ("dopri5", "rk4", "rosenbrock", "auto").
    scipy_method : str, optional
        The ``solve_ivp`` method (scipy backend only; default "RK45").
    """
    if atol_scale is not None:
        atol_scale = check_real("atol_scale", atol_scale)
        if not 1e-20 <= atol_scale <= 1.0:  # a scale of each state's typical size
            raise ValueError(f"atol_scale must be in [1e-20, 1] (got {atol_scale:g})")
    max_steps = check_int("max_steps", max_steps, 1, MAX_STEPS_LIMIT)
    if backend == "scipy":
        if method != "dopri5":
            raise ValueError("method applies to the numba backend; the scipy backend uses "
                             "scipy_method")
        scipy_method = check_choice("scipy_method", "RK45" if scipy_method is None
                                    else scipy_method, SCIPY_METHODS)
    elif scipy_method is not None:
        raise ValueError("scipy_method applies to backend='scipy' only")
    return atol_scale, max_steps, scipy_method


def check_numbers(t_end: float, dt_out: float, rtol: float, max_step: float,
                   dt: float | None = None) -> tuple[float, float, float, float, float | None]:
    """The time and tolerance arguments as floats, checked (types, ranges, dt_out <= t_end).

    Parameters
    ----------
    t_end : float
        Final time, s.
    dt_out : float
        Output grid spacing, s.
    rtol : float
        Relative tolerance, in [1e-13, 0.1].
    max_step : float
        Largest step of the adaptive methods, s.
    dt : float, optional
        The fixed step of rk4, s.
    """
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
    """The number of output samples; refuse an output grid larger than MAX_RESULT_BYTES.

    Parameters
    ----------
    t_end : float
        Final time, s.
    dt_out : float
        Output grid spacing, s.
    n_signals : int
        Signals kept per sample.
    """
    n = t_end / dt_out + 1.0
    size = n * (n_signals + 8) * 8.0  # states, outputs and the metrics' temporaries
    if not size <= MAX_RESULT_BYTES:
        raise ValueError(f"t_end / dt_out = {t_end:g} s / {dt_out:g} s gives {n:.3g} output "
                         f"samples of {n_signals} signals, about {size / 2**30:.3g} GiB, "
                         f"above the {MAX_RESULT_BYTES / 2**30:g} GiB a run may allocate: "
                         "raise dt_out or shorten t_end")
    return int(round(t_end / dt_out)) + 1


def refuse_steps(needed: float, why: str, t_end: float, max_steps: int, advice: str) -> None:
    """Refuse (ValueError) a run that needs more than ``max_steps`` steps.

    Parameters
    ----------
    needed : float
        Steps the run needs (an estimate).
    why : str
        The start of the message: what needs them.
    t_end : float
        Final time, s.
    max_steps : int
        Most steps the run may take.
    advice : str
        The end of the message: what to change.
    """
    if needed > max_steps:
        raise ValueError(f"{why} at least {needed:.3g} steps for t_end = {t_end:g} s, more "
                         f"than max_steps = {max_steps}: {advice}")


def check_work(system: str, prm: Params, t_end: float, n_out: int, n_bps: int, method: str,
                dt: float | None, max_step: float, max_steps: int, explicit: bool) -> None:
    """Refuse up front a run its integrator cannot finish within max_steps, or whose fixed
    RK4 step is beyond the stability limit of the loop linearised at rest.

    The linearised loop's fastest mode fixes the largest stable step of an explicit method
    (e.g. the printed Vt puts it at 8e10 rad/s). The check is at rest only: it is necessary,
    not sufficient (the loop is stiffer where the actuator saturates or the wheel lands).

    Parameters
    ----------
    system : str
        The system's name.
    prm : Params
        The parameters of the run.
    t_end : float
        Final time, s.
    n_out : int
        Samples of the output grid.
    n_bps : int
        Breakpoints of the road (each one costs rk4 an extra step).
    method : str
        The integrator.
    dt : float or None
        The rk4 step, s.
    max_step : float
        Largest step of the adaptive methods, s.
    max_steps : int
        Most steps the run may take.
    explicit : bool
        Whether the integrator is explicit (then its stability limit is checked).
    """

    if method == "rk4":
        refuse_steps(t_end / dt + n_bps, f"rk4 with dt = {dt:g} s needs", t_end, max_steps,
                      "raise dt or max_steps, or shorten t_end")
    else:
        refuse_steps(t_end / max_step, f"max_step = {max_step:g} s needs", t_end, max_steps,
                      "raise max_step or max_steps, or shorten t_end")
    if not explicit:
        return
    try:
        lam = float(np.max(np.abs(closed_loop_eigenvalues(system, prm))))
    except NonFiniteLoop:  # one rule for every runner: a run that cannot go on stops with
        # the time and the state (the sampled loop's "diverged at t = 0 s")
        sysm = get_system(system)
        rest = sysm.initial_state(prm)
        raise SimulationError(f"{system}: the law returned NaN or inf (the loop's rates are "
                              "not finite)", 0.0, dict(zip(sysm.state_names, map(float, rest))),
                              hint="does it compute with a signal it does not declare in "
                              "measures (those reach it as NaN)?") from None
    limit = STABILITY[method]
    if method == "rk4":
        if lam * dt > limit:
            raise ValueError(f"rk4 with dt = {dt:g} s is unstable: the loop's fastest mode "
                             f"(linearised at rest) is {lam:.3g} rad/s, so dt must be < "
                             f"{limit / lam:.3g} s")
        return
    cause = (" (a mode this fast usually means an unphysical Vt or design gains: errata E1, "
             "E14)" if lam > UNPHYSICAL_MODE else "")
    refuse_steps(STEP_CONTROL_FACTOR * t_end * lam / limit,
                 f"the loop's fastest mode is {lam:.3g} rad/s{cause}, so an explicit "
                 "integrator (whose step control hovers about its stability limit) needs",
                 t_end, max_steps, "raise max_steps, shorten t_end or use method='rosenbrock'")


def initial_state(sysm, prm: Params, x0: Any, xlim: np.ndarray) -> np.ndarray:
    """The initial state: rest, with the states that ``x0`` names set to its values (checked).

    Parameters
    ----------
    sysm : System
        The compiled system.
    prm : Params
        The parameters of the run.
    x0 : dict of str to float, or None
        Initial values of some states by name, SI units (None: rest at static equilibrium).
    xlim : ndarray
        Per state, the magnitude at which a run counts as diverged.
    """
    x_init = sysm.initial_state(prm)
    if x0 is None:
        return x_init
    if not isinstance(x0, Mapping):
        raise TypeError("x0 must be a dict {state name: value} (states of "
                        f"{sysm.name}: {', '.join(sysm.state_names)}; got {shown(x0)})")
    for name, value in x0.items():
        if not isinstance(name, str) or name not in sysm.state_names:
            raise ValueError(f"x0: unknown state {name!r} of {sysm.name}; states are "
                             f"{', '.join(sysm.state_names)}")
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
            raise TypeError(f"x0: {name} must be a number (got {shown(value)})")
        i = sysm.state_names.index(name)
        if not math.isfinite(float(value)):
            raise ValueError(f"x0: {name} must be finite (got {value!r})")
        if not abs(float(value)) <= xlim[i]:  # the state a run stops at as diverged
            raise ValueError(f"x0: {name} = {float(value):g} is beyond {xlim[i]:g}, the "
                             "value at which a run counts as diverged")
        x_init[i] = float(value)
    return x_init


def road_end_note(rd: Road, t_end: float) -> float | None:
    """A table road that ends before t_end holds its last value after it: warn, and return
    the time it ends (kept in ``Result.diagnostics["road_held_after_s"]``).

    Parameters
    ----------
    rd : Road
        The road of the run.
    t_end : float
        Final time of the run, s.
    """
    import warnings

    try:
        rd.check_t_end(t_end)
    except ValueError as exc:
        warnings.warn(str(exc), RuntimeWarning, stacklevel=3)
        return float(rd.end_time())
    return None


class PhysicalRangeWarning(UserWarning):
    """A value far outside the physical range of a car (a unit typed wrong, most often): the
    run goes on, as asked, and says so."""


#: body ride frequency sqrt(Ks / ms) / 2 pi, Hz, of cars: passenger cars 1-1.5 Hz, sports
#: cars up to 2.5 Hz (Gillespie, Fundamentals of Vehicle Dynamics, SAE 1992, ch. 5); a value
#: outside this band is far from any car (the paper's plant: 1.21 Hz)
RIDE_HZ = (0.5, 5.0)
#: wheel-hop frequency sqrt((Ks + Kt) / mu) / 2 pi, Hz: 10-15 Hz for cars (Gillespie ch. 5;
#: the paper's plant: 9.4 Hz); warned outside this band
WHEEL_HOP_HZ = (3.0, 40.0)


def physical_notes(prm: Params) -> list[str]:
    """What is far outside the physical range of a car in ``prm`` (one sentence each).

    Parameters
    ----------
    prm : Params
        The parameters of the run.

    Returns
    -------
    list of str
        The notes (empty for a car-like plant such as the paper's).
    """
    out = []
    ride = math.sqrt(prm.Ks / prm.ms) / (2 * math.pi)
    if not RIDE_HZ[0] <= ride <= RIDE_HZ[1]:
        out.append(f"Ks = {prm.Ks:g} N/m and ms = {prm.ms:g} kg put the body's ride frequency "
                   f"at {ride:.3g} Hz, far from any car's ({RIDE_HZ[0]:g}-{RIDE_HZ[1]:g} Hz; "
                   "passenger cars 1-1.5 Hz, Gillespie 1992 ch. 5): Ks is in N/m (the "
                   "paper's 16812), ms in kg")
    hop = math.sqrt((prm.Ks + prm.Kt) / prm.mu) / (2 * math.pi)
    if not WHEEL_HOP_HZ[0] <= hop <= WHEEL_HOP_HZ[1]:
        out.append(f"Kt = {prm.Kt:g} N/m and mu = {prm.mu:g} kg put the wheel-hop frequency at "
                   f"{hop:.3g} Hz, far from any car's ({WHEEL_HOP_HZ[0]:g}-{WHEEL_HOP_HZ[1]:g} "
                   "Hz; 10-15 Hz, Gillespie 1992 ch. 5): Kt is in N/m (the paper's 190000)")
    return out


def road_checks(rd: Road, prm: Params, t_end: float) -> None:
    """Warn (:class:`PhysicalRangeWarning`) when the run cannot be what was meant: a table road
    starts moving only after t_end (a table in ms read as s: all-zero metrics), its height is
    larger than the suspension's whole travel ST_E - ST_C (a 5-m bump: a unit typed wrong), or
    the plant is far from any car (:func:`physical_notes`).

    Parameters
    ----------
    rd : Road
        The road of the run.
    prm : Params
        Its parameters (the travel limits ST_C, ST_E).
    t_end : float
        Final time of the run, s.
    """
    import warnings

    notes = physical_notes(prm)
    start = rd.start_time()
    # a table's times are the user's numbers (a spec's or a Case's are in s by construction)
    if rd.table_t.size and math.isfinite(start) and start >= t_end:
        notes.append(f"road {rd.name!r} starts moving at t = {start:g} s, after t_end = "
                     f"{t_end:g} s: the run sees a flat road (times are in seconds; a table in "
                     "ms?)")
    travel = prm.ST_E - prm.ST_C
    peak = rd.peak_height()
    if peak > travel:
        notes.append(f"road {rd.name!r} reaches |xr| = {peak:g} m, more than the suspension's "
                     f"whole travel ST_E - ST_C = {travel:g} m (speed humps are 0.025-0.1 m, "
                     "UK Highways (Road Humps) Regulations 1999): heights are in metres")
    for n in notes:
        warnings.warn(n, PhysicalRangeWarning, stacklevel=3)


def check_gains_of(system: str, prm: Params) -> None:
    """Refuse gains of another controller in the parameters of a run of ``system``: they
    would change nothing (a gain applies to its own controller only).

    Parameters
    ----------
    system : str
        The system being run.
    prm : Params
        Its parameters.

    Raises
    ------
    ParameterError
        A gain in ``prm.gains`` that ``system`` does not own.
    """
    other = [k for k, _ in prm.gains if owner_of(k) != system]
    if other:
        raise ParameterError(f"params: {', '.join(other)} belongs to {owner_of(other[0])}, "
                             f"not to {system}: a gain applies to its own controller only")


def check_tire_damping(sysm: Any, prms: Any, where: str = "") -> None:
    """Refuse Ct = 0 for a controller that divides by it (the landing tire, eq. 13).

    Parameters
    ----------
    sysm : System or FullCarSystem
        The system being run.
    prms : iterable of Params
        The parameter sets (variants, corners) it runs with.
    where : str
        A prefix for the message (a corner's name).

    Raises
    ------
    ValueError
        Ct <= 0 for a controller with ``needs_tire_damping``.
    """
    ctrl = sysm.controller
    if ctrl is not None and ctrl.needs_tire_damping and any(p.Ct <= 0 for p in prms):
        raise ValueError(f"{where}Ct must be > 0 N s/m for the {sysm.name}: the landing tire "
                         "(eq. 13) divides by it")


def run_params(sysm: Any, params: Any) -> Params:
    """The parameters a run of ``sysm`` uses, from what the caller gave.

    ``params`` is resolved as :func:`~suspensionlab.presets.resolve_params` does, with a bare
    gain name taken as the system's own (:func:`suspensionlab.model.gains.running`); an
    override of a value the controller fixes, a gain of another controller and Ct = 0 for the
    landing tire are refused; the values the controller fixes are applied.

    Parameters
    ----------
    sysm : System
        The system being run.
    params : Params, dict, str, Path or None
        What the caller gave.

    Returns
    -------
    Params
        The effective parameters.
    """
    with running(sysm.name):
        prm = resolve_params(params)
    if isinstance(params, Mapping):
        sysm.check_overrides(params)
    check_gains_of(sysm.name, prm)
    prm = sysm.effective(prm)
    check_tire_damping(sysm, [prm])
    return prm
