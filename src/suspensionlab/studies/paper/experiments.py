"""The experiments of the paper's section 4, run in parallel: every system on Cases 1-4, and
the sinusoidal sweep behind Figure 12."""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import as_completed
from dataclasses import dataclass

import numpy as np

from ...api import simulate
from ...infra.parallel import process_pool
from ...model.params import Params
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

#: What each of two workers compiles first, about half of the compile each (measured, CPU s,
#: docs/numerics.md "Cold start": closed loop 13, passive 4.5, the ECU loop with its plant
#: integrator and the LQR 11, each other controller 1.5-2.5). The first ECU group of the
#: second worker compiles the loop the others reuse from the on-disk cache; the first worker
#: reaches its ECU groups after the closed loop, by when that loop and the NAC law are there.
DEFAULT_WARM = (("closed_loop", "ecu_nac", "ecu_mpc_preview"),
                ("passive", "ecu_lqr", "ecu_lqr_preview", "ecu_mpc"))


def warm_up(groups: tuple[str, ...]) -> tuple[str, ...]:
    """Compile (or load from the on-disk cache) the kernels of ``groups``, by one short run
    of each with the argument types of the real runs.

    Run in the workers of a pool before the work, one group list each, a cold start compiles
    every kernel once and in parallel, where otherwise each worker compiles the NAC loop
    itself at the same time (the duplicated compile of a cold ``reproduce``).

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
            warm: tuple[tuple[str, ...], ...] | None = DEFAULT_WARM):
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
    warm : tuple of tuple of str, optional
        What the workers compile before the runs (:func:`warm_up`), one group list per job;
        None: nothing (each worker compiles what its runs need).
    """
    prm = params or Params()
    case_jobs = [(s, c, plan.dt_out, prm) for c in CASES for s in SYSTEMS]
    sweep_jobs = [(s, w, plan.sweep_settle, prm) for s in SYSTEMS for w in plan.omegas]
    runs: dict[tuple[str, int], Result] = {}
    sweep: list[dict] = []
    with process_pool(plan.workers) as ex:
        if warm:  # a barrier: no run starts before every kernel is in the cache
            for fut in [ex.submit(warm_up, w) for w in warm]:
                fut.result()
            if progress:
                progress("kernels compiled (or loaded from the cache)")
        futs = {ex.submit(_case_run, j): ("case", j) for j in case_jobs}
        futs.update({ex.submit(_sweep_point, j): ("sweep", j) for j in sweep_jobs})
        for fut in as_completed(futs):
            kind, job = futs[fut]
            out = fut.result()
            if kind == "case":
                runs[job[0], job[1]] = out
                if progress:
                    progress(f"{job[0]} case {job[1]}")
            else:
                sweep.append(out)
                if progress:
                    progress(f"{job[0]} sweep {job[1]:g} rad/s")
    sweep.sort(key=lambda r: (SYSTEMS.index(r["system"]), r["omega"]))
    return runs, sweep


def run_cases(plan: Plan, params: Params,
              progress: Callable[[str], None] | None = None,
              label: str = "") -> dict[tuple[str, int], Result]:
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
    """
    jobs = [(s, c, plan.dt_out, params) for c in CASES for s in SYSTEMS]
    runs: dict[tuple[str, int], Result] = {}
    with process_pool(plan.workers) as ex:
        futs = {ex.submit(_case_run, j): j for j in jobs}
        for fut in as_completed(futs):
            job = futs[fut]
            runs[job[0], job[1]] = fut.result()
            if progress:
                progress(f"{label}{job[0]} case {job[1]}")
    return runs
