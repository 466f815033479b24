"""The experiments of the paper's section 4, run in parallel: every system on Cases 1-4, and
the sinusoidal sweep behind Figure 12."""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ...api import simulate
from ...infra.parallel import Task, run_in_pool
from ...model.params import Params
from ...numerics.jit import CACHE_DIR, on_disk
from ...road.profile import case as road_case
from ...road.profile import sinusoid
from ...sim.results import Result
from ...sim.sampled import simulate_sampled

SYSTEMS = ("nac", "annc", "passive")
CASES = (1, 2, 3, 4)
SWEEP_AMPLITUDE = 0.005  # m; small enough that no system lifts off or reaches a travel limit
HUMAN_BAND = (18.0, 50.0)  # rad/s, the band people feel most (paper's ref. [38])


@dataclass(frozen=True)
class Plan:
    """What to run: the output grid, the sweep frequencies and how long each sweep point
    settles before its amplitude is fitted (the slowest modes: the filter at delta0 =
    1.27 1/s, the passive body at about 1.7 1/s).

    Parameters
    ----------
    dt_out : float
        Output grid spacing, s.
    omegas : tuple of float
        The sweep's road frequencies, rad/s.
    sweep_settle : float
        Time each sweep point settles before its amplitude is fitted, s.
    workers : int
        Worker processes.
    """

    dt_out: float
    omegas: tuple[float, ...]
    sweep_settle: float
    workers: int = 2

    @classmethod
    def full(cls) -> Plan:
        return cls(1e-3, tuple(np.round(np.geomspace(2.0, 120.0, 30), 4)), 6.0)

    @classmethod
    def quick(cls) -> Plan:
        return cls(2e-3, tuple(np.round(np.geomspace(2.0, 120.0, 12), 4)), 6.0)


def steady_amplitude(t: np.ndarray, y: np.ndarray, omega: float, t_fit: float) -> float:
    """Amplitude of the omega-component of y over t >= t_fit (least-squares sine fit).

    Parameters
    ----------
    t : ndarray
        Times, s.
    y : ndarray
        The signal on ``t``.
    omega : float
        The frequency fitted, rad/s.
    t_fit : float
        The fit uses t >= t_fit, s.
    """
    m = t >= t_fit
    M = np.column_stack([np.sin(omega * t[m]), np.cos(omega * t[m]), np.ones(m.sum())])
    c = np.linalg.lstsq(M, y[m], rcond=None)[0]
    return float(np.hypot(c[0], c[1]))


def _sweep_point(args: tuple[str, float, float, Params]) -> dict:
    """Steady-state amplitudes at one frequency: settle for ``settle`` s, then fit over
    max(1 s, 2 periods) (a least-squares fit of a clean steady sine needs no more)."""
    system, omega, settle, prm = args
    window = max(1.0, 2 * 2 * np.pi / omega)
    t_end = settle + window
    res = simulate(system, road=sinusoid(SWEEP_AMPLITUDE, omega), t_end=t_end, params=prm,
                   dt_out=min(2e-3, 2 * np.pi / omega / 40))
    t_fit = settle
    return {"system": system, "omega": omega,
            "accel_amplitude": steady_amplitude(res.t, res["as"], omega, t_fit),
            "xs_amplitude": steady_amplitude(res.t, res.xs, omega, t_fit),
            "liftoff": bool(res.metrics["liftoff_intervals"])}


def _case_run(args: tuple[str, int, float, Params]) -> Result:
    system, case, dt_out, prm = args
    return simulate(system, case=case, dt_out=dt_out, params=prm)


#: The controllers whose 1 kHz ECU loop a group ``ecu_<system>`` of :func:`warm_up` compiles
#: (the report's section "NAC on hardware" runs them all).
ECU_SYSTEMS = ("nac", "lqr", "lqr_preview", "mpc", "mpc_preview")

WARM_GROUPS = ("closed_loop", "passive", "hardware", *(f"ecu_{s}" for s in ECU_SYSTEMS))
"""The groups of compiled kernels :func:`warm_up` compiles: the NAC family's continuous loop,
the passive suspension, the 1 kHz ECU loops of the NAC and the LQR ("hardware"), and the ECU
loop of one controller each (``ecu_<system>``: the loop itself, compiled once for every
controller, and that controller's callbacks,
:func:`suspensionlab.sim.sampled.controller_callbacks`)."""

#: Estimated CPU time, s, of each group's compile from an empty cache: measured one after
#: another in one process (passive first, then the ECU loop with the LQR, the closed loop
#: and the other ECU controllers; docs/numerics.md "Cold start"); ``hardware`` is the sum of
#: its two controllers'. ``ecu_lqr`` includes the ECU loop itself, which every ECU group needs.
WARM_COST = {"closed_loop": 11.2, "passive": 6.0, "hardware": 15.2, "ecu_lqr": 14.3,
             "ecu_nac": 0.9, "ecu_lqr_preview": 1.8, "ecu_mpc": 3.9, "ecu_mpc_preview": 1.2}

#: The groups each group waits for when both are compiled: those whose kernels it reuses
#: from the on-disk cache instead of compiling them a second time at the same time (the ECU
#: loop, with ``ecu_lqr``; the NAC's law, with ``closed_loop``; the QP and preview pieces).
WARM_AFTER = {"ecu_nac": ("closed_loop", "ecu_lqr"), "hardware": ("closed_loop", "ecu_lqr"),
              "ecu_lqr_preview": ("ecu_lqr",), "ecu_mpc": ("ecu_lqr",),
              "ecu_mpc_preview": ("ecu_lqr", "ecu_mpc", "ecu_lqr_preview")}

#: The groups :func:`run_all` compiles before its runs by default: the continuous loops of its
#: systems (the report adds the ECU groups its section "NAC on hardware" needs).
DEFAULT_WARM = ("closed_loop", "passive")


def warm_group(system: str, ecu: bool = False) -> str | None:
    """The group of :data:`WARM_GROUPS` whose compile a run of ``system`` loads from the
    on-disk cache (None: none covers it; the run compiles what it needs).

    Parameters
    ----------
    system : str
        The system run.
    ecu : bool
        Run in the ECU loop (:func:`~suspensionlab.sim.sampled.simulate_sampled`), not in the
        continuous-time integrator.
    """
    if system == "passive":
        return "passive"  # no controller: the ECU loop runs the continuous system
    if ecu:
        # another controller still reuses the loop, and compiles only its own callbacks
        return f"ecu_{system}" if system in ECU_SYSTEMS else "ecu_lqr"
    return "closed_loop" if system in ("nac", "annc") else None


def warm_key(group: str) -> tuple[str, str]:
    """The key of a group's compile among the tasks of :func:`with_warm_up`.

    Parameters
    ----------
    group : str
        A name of :data:`WARM_GROUPS`.
    """
    return ("warm", group)


#: The kernels whose presence in the on-disk cache means a group's compile would only load
#: them (:func:`suspensionlab.numerics.jit.on_disk`): then it is not run.
WARM_MARKS = {"closed_loop": ("engine.dopri5_closed_loop", "base.loop_rhs_nac", "nac.law"),
              "passive": ("engine.dopri5_passive",),
              "hardware": ("sampled.hw_loop", "sampled.ctrl_step_c_lqr",
                           "sampled.ctrl_step_c_nac"),
              **{f"ecu_{s}": ("sampled.hw_loop", f"sampled.ctrl_step_c_{s}")
                 for s in ECU_SYSTEMS}}


def with_warm_up(tasks: Sequence[Task], extra: Sequence[str] = (),
                 skip_cached: bool = True) -> list[Task]:
    """``tasks`` with, first, a compile task (:func:`warm_up`) for every group they come
    after and every group of ``extra``: each group compiled once, the costliest first, each
    after the groups of :data:`WARM_AFTER` it reuses.

    The runs name the group they load in their ``after`` (``warm_key(group)``, as
    :func:`case_tasks` does). A group already in the on-disk cache (:data:`WARM_MARKS`) is
    not compiled again, and without a usable cache folder nothing is (a worker would not
    see what another compiled): the runs then do not wait for it.

    Parameters
    ----------
    tasks : sequence of Task
        The runs.
    extra : sequence of str
        Groups to compile even if no task names them.
    skip_cached : bool
        Leave out the groups already in the on-disk cache (False: compile tasks for every
        group, whatever is cached).

    Returns
    -------
    list of Task
        The compile tasks (key ``warm_key(group)``), then ``tasks``, whose links to a group
        left out are dropped.

    Raises
    ------
    ValueError
        A group not in :data:`WARM_GROUPS`.
    """
    wanted = list(dict.fromkeys([*extra, *(k[1] for t in tasks for k in t.after
                                           if _is_warm(k))]))
    for g in wanted:
        if g not in WARM_GROUPS:
            raise ValueError(f"warm_up: unknown group {g!r}; choose from "
                             f"{', '.join(WARM_GROUPS)}")
    if skip_cached:
        wanted = [g for g in wanted if CACHE_DIR is not None and not on_disk(*WARM_MARKS[g])]
    keep = {warm_key(g) for g in wanted}
    warm = [Task(warm_key(g), warm_up, ((g,),),
                 after=tuple(warm_key(d) for d in WARM_AFTER.get(g, ()) if d in wanted),
                 cost=WARM_COST[g]) for g in wanted]
    return [*warm, *(replace(t, after=tuple(k for k in t.after if not _is_warm(k) or k in keep))
                     for t in tasks)]


def _is_warm(key: Hashable) -> bool:
    return isinstance(key, tuple) and len(key) == 2 and key[0] == "warm"


def warm_after(system: str, ecu: bool = False) -> tuple:
    """The ``after`` of a run of ``system``: the key of its group's compile
    (:func:`warm_group`), or nothing when no group covers it.

    Parameters
    ----------
    system : str
        The system run.
    ecu : bool
        Run in the ECU loop, not in the continuous-time integrator.

    Returns
    -------
    tuple
        ``(warm_key(group),)`` or ``()``.
    """
    group = warm_group(system, ecu)
    return () if group is None else (warm_key(group),)


def case_tasks(plan: Plan, params: Params, label: str = "") -> list[Task]:
    """A task per system and Case (key ``("case", label, system, case)``), each after the
    compile of its group.

    Parameters
    ----------
    plan : Plan
        What to run.
    params : Params
        The parameters.
    label : str
        Part of the keys: tells one set of Case runs from another (another tire reading).

    Returns
    -------
    list of Task
        One per Case of :data:`CASES` and system of :data:`SYSTEMS`; each returns a
        :class:`~suspensionlab.sim.results.Result`.
    """
    return [Task(("case", label, s, c), _case_run, ((s, c, plan.dt_out, params),),
                 after=warm_after(s), cost=0.3)
            for c in CASES for s in SYSTEMS]


def sweep_tasks(plan: Plan, params: Params) -> list[Task]:
    """A task per system and sweep frequency (key ``("sweep", system, omega)``), each after the
    compile of its group.

    Parameters
    ----------
    plan : Plan
        What to run.
    params : Params
        The parameters.

    Returns
    -------
    list of Task
        One per system and frequency; each returns a dict of the steady amplitudes (body
        acceleration, m/s^2; travel, m) and whether the wheel left the road.

    Raises
    ------
    ValueError
        A frequency listed twice (its two runs would have one key).
    """
    for i, w in enumerate(plan.omegas):
        if w in plan.omegas[:i]:
            raise ValueError(f"plan.omegas: {w:g} rad/s is listed twice")
    return [Task(("sweep", s, w), _sweep_point, ((s, w, plan.sweep_settle, params),),
                 after=warm_after(s), cost=0.1)
            for s in SYSTEMS for w in plan.omegas]


def progress_message(key: Hashable) -> str | None:
    """What the progress line says when the task ``key`` of :func:`case_tasks`,
    :func:`sweep_tasks` or :func:`with_warm_up` finishes (None: nothing; a compile is
    reported once they all have).

    Parameters
    ----------
    key : hashable
        The task's key.
    """
    if not isinstance(key, tuple) or not key:
        return None
    if key[0] == "case":
        return f"{key[1]}{key[2]} case {key[3]}"
    if key[0] == "sweep":
        return f"{key[1]} sweep {key[2]:g} rad/s"
    return None


def reporter(tasks: Sequence[Task], progress: Callable[[str], None] | None
             ) -> Callable[[Hashable, Any], None] | None:
    """The ``done`` callback of :func:`~suspensionlab.infra.parallel.run_tasks` that turns
    finished tasks into progress lines: :func:`progress_message` per run, and "kernels
    compiled (or loaded from the cache)" once the last compile has finished.

    Parameters
    ----------
    tasks : sequence of Task
        The tasks run.
    progress : callable(str), optional
        Called with each line (None: no callback).
    """
    if progress is None:
        return None
    warm = {t.key for t in tasks if _is_warm(t.key)}

    def done(key: Hashable, _result: Any) -> None:
        if key in warm:
            warm.discard(key)
            if not warm:
                progress("kernels compiled (or loaded from the cache)")
        elif (msg := progress_message(key)) is not None:
            progress(msg)

    return done


def collect(results: dict[Hashable, Any], label: str = ""
            ) -> tuple[dict[tuple[str, int], Result], list[dict]]:
    """The Case runs (keyed (system, case)) and the sweep rows (in the order of
    :data:`SYSTEMS` and frequency) among the results of :func:`case_tasks` and
    :func:`sweep_tasks`.

    Parameters
    ----------
    results : dict
        What :func:`~suspensionlab.infra.parallel.run_tasks` returned.
    label : str
        The label of the Case runs taken.
    """
    runs = {(k[2], k[3]): v for k, v in results.items()
            if isinstance(k, tuple) and k[0] == "case" and k[1] == label}
    sweep = [v for k, v in results.items() if isinstance(k, tuple) and k[0] == "sweep"]
    sweep.sort(key=lambda r: (SYSTEMS.index(r["system"]), r["omega"]))
    return dict(sorted(runs.items())), sweep


def _run(tasks: list[Task], workers: int, executor: Executor | None,
         progress: Callable[[str], None] | None) -> dict[Hashable, Any]:
    return run_in_pool(tasks, workers, executor, reporter(tasks, progress))


def warm_up(groups: tuple[str, ...]) -> tuple[str, ...]:
    """Compile (or load from the on-disk cache) the kernels of ``groups``, by one short run
    of each with the argument types of the real runs.

    Run as tasks of a pool before the runs that need them (:func:`with_warm_up`), a cold
    start compiles every kernel once, in parallel, where otherwise each worker compiles the
    NAC loop itself at the same time (the duplicated compile of a cold ``reproduce``).

    Parameters
    ----------
    groups : tuple of str
        Names of :data:`WARM_GROUPS`.

    Returns
    -------
    tuple of str
        ``groups``.
    """
    for g in groups:
        if g not in WARM_GROUPS:
            raise ValueError(f"warm_up: unknown group {g!r}; choose from "
                             f"{', '.join(WARM_GROUPS)}")
    for g in groups:
        if g == "closed_loop":
            simulate("nac", case=1, t_end=0.01)
        elif g == "passive":
            simulate("passive", case=1, t_end=0.01)
        else:
            for system in (("lqr", "nac") if g == "hardware" else (g[len("ecu_"):],)):
                simulate_sampled(system, road=road_case(1), t_end=0.01, hardware="ecu-1kHz")
    return groups


def run_all(plan: Plan, params: Params | None = None,
            progress: Callable[[str], None] | None = None,
            warm: Sequence[str | tuple[str, ...]] | None = DEFAULT_WARM,
            executor: Executor | None = None):
    """Run every case and sweep point; returns (runs, sweep rows). Deterministic: the
    results do not depend on the order in which the workers finish.

    Parameters
    ----------
    plan : Plan
        What to run.
    params : Params, optional
        The parameters (default: the calibrated defaults).
    progress : callable, optional
        Called with a short message as each run finishes.
    warm : sequence of str, optional
        Groups compiled first beside those the runs load (:func:`with_warm_up`; a nested
        tuple of groups, the form of earlier versions, is flattened), each run after the
        group it loads; None or empty: no warm-up (each worker compiles what its runs need).
    executor : concurrent.futures.Executor, optional
        A pool of ``plan.workers`` processes to run in (default: one started here).
    """
    prm = params or Params()
    tasks = case_tasks(plan, prm) + sweep_tasks(plan, prm)
    if not warm:
        tasks = [replace(t, after=()) for t in tasks]
    else:
        flat = [g for w in warm for g in ((w,) if isinstance(w, str) else w)]
        tasks = with_warm_up(tasks, flat)
    return collect(_run(tasks, plan.workers, executor, progress))


def run_cases(plan: Plan, params: Params,
              progress: Callable[[str], None] | None = None,
              label: str = "", executor: Executor | None = None
              ) -> dict[tuple[str, int], Result]:
    """Run every system on Cases 1-4 only (no sweep), e.g. under another tire-contact reading;
    returns runs keyed (system, case), as :func:`run_all`. ``label`` prefixes the progress
    messages.

    Parameters
    ----------
    plan : Plan
        What to run.
    params : Params
        The parameters.
    progress : callable, optional
        Called with a short message as each run finishes.
    label : str
        Prefix of the progress messages.
    executor : concurrent.futures.Executor, optional
        A pool of ``plan.workers`` processes to run in (default: one started here).
    """
    tasks = [replace(t, after=()) for t in case_tasks(plan, params, label)]
    return collect(_run(tasks, plan.workers, executor, progress), label)[0]
