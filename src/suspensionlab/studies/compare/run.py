"""The controller arena (``suspensionlab.compare``): every controller on the same plant, the
same roads and the same scores.

:func:`compare` runs each controller on each road (seeded roads once per seed) under each
valve-current budget and returns one row per run: the scores of :mod:`suspensionlab.scoring.scores`
and the run's status. :func:`league` folds the seeds into mean and spread.

Budgets (the fairness rule): every controller makes its force through the same servovalve and
piston, and runs once with the valve current unlimited (``"ideal"``, as in the paper) and once
limited to the current that opens the spool as far as a real valve of this actuator's size
opens at its rated current (:func:`rated_current_mA`, ``"rated"``). A run that diverges, or
that the engine refuses up front, is a row with its status, not a crash.

Loops (``hardware``): the continuous loop (``None`` or ``"ideal"``: the controller sees the
true state at once, :func:`suspensionlab.simulate`), or an ECU profile of
:data:`suspensionlab.hardware.PROFILES` (``"ecu-1kHz"``: one sample of delay, realistic
sensor noise, 12-bit ADC, the Kalman estimator; :func:`suspensionlab.sim.sampled.simulate_sampled`).
In an ECU loop the budget maps onto the ECU exactly as a tuning spec's ``[hardware]`` table
does (:func:`league_hardware`: rated, the rated current and the 12-bit DAC; ideal, the
current unlimited and no DAC), the sensor noise is seeded with the road's seed, and passive
(no controller, nothing sampled) runs as the tuner's passive reference does, continuously.
A tuned preset is fairly judged in the loop it was tuned in (:func:`preset_loop`); the
command line's league runs there by default.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...api import simulate
from ...controllers.registry import require_available, run_registered, snapshot
from ...hardware import PROFILES, Hardware
from ...infra.checks import check_work_size
from ...infra.parallel import Task, check_workers, connect, run_in_pool
from ...model.params import Params, read_toml
from ...model.valve import rated_current_mA
from ...presets import PresetError, resolve_params
from ...presets import hardware as preset_hardware
from ...presets import names as preset_names
from ...presets import path as preset_path
from ...road.events import parse_road_spec
from ...scoring.scores import SCORE_KEYS, empty_scores, scores
from ...sim.results import SimulationError
from ...sim.sampled import design_at_rate, simulate_sampled
from ...sim.systems import SYSTEMS
from ...vehicle.params import resolve_fullcar_params
from ...vehicle.road4 import parse_full_spec
from ...vehicle.simulate import SYSTEM_NAMES
from ..paper.experiments import warm_after, with_warm_up
from ..tune.spec import hardware_from_table
from .full import run_full_job

BUDGETS = ("ideal", "rated")
#: the default league (README): the paper's Cases, a bump and 60 s of ISO 8608 class C at
#: 20 m/s (1200 m), over DEFAULT_SEEDS seeds, long enough to resolve the body mode
DEFAULT_CONTROLLERS = ("passive", "skyhook", "groundhook", "hybrid", "lqr", "lk", "nac", "annc")
DEFAULT_ROADS = ("case1", "case2", "case3", "case4", "bump:0.05x2.5@20", "iso:C@20:len=1200")
DEFAULT_SEEDS = 3
#: which gains each controller runs at: "tuned" (the presets the baseline tuning studies
#: shipped, scripts/baselines and docs/baselines.md; the hand-picked gains where a
#: controller has none) or "hand" (the hand-picked defaults of Params: the paper's for the NAC)
GAINS = ("tuned", "hand")
#: (controller, budget) -> the preset of its tuned gains: each baseline tuned for each
#: budget (scripts/baselines; the rated LQR's 600-trial study found a better trial, 0.997 x
#: passive, than the hardware study's lqr-1kHz, 1.18 x); the NAC by the hardware study
#: (docs/hardware.md: the same loop, roads and constraints), for the rated current only
#: (its preset serves both budgets)
TUNED_PRESETS = {**{(c, b): f"{c}-{b}" for c in ("skyhook", "groundhook", "hybrid", "lqr", "hinf")
                    for b in BUDGETS},
                 ("nac", "ideal"): "hardware-1kHz", ("nac", "rated"): "hardware-1kHz"}


#: the loops a league runs in: the continuous loop ("ideal") or an ECU profile
#: (:data:`suspensionlab.hardware.PROFILES`, as ``suspensionlab run --hardware``)
LOOPS = PROFILES
#: the loop the tuned presets were tuned in (scripts/baselines, scripts/hardware: the 1 kHz
#: ECU), where the command line's league judges them by default
TUNED_LOOP = "ecu-1kHz"
#: what each budget sets in an ECU loop, as the tuning specs' ``[hardware]`` tables do
#: (``scripts/baselines/*_ideal.toml``, ``*_rated.toml``; :func:`league_hardware`)
BUDGET_HARDWARE = {"ideal": {"u_max_mA": "none", "dac_bits": "none"},
                   "rated": {"u_max_mA": "rated"}}
#: the Hardware fields a budget sets: not part of what makes one loop another
BUDGET_FIELDS = ("u_max_mA", "dac_bits")


def default_controllers(loop: str | None) -> tuple[str, ...]:
    """The command line's default league for ``loop``: :data:`DEFAULT_CONTROLLERS` in the
    continuous loop; in an ECU loop, those with tuned gains for every budget (and passive).
    ``lk`` and ``annc`` have none: at their hand-picked gains (made for the continuous loop)
    they limit-cycle at 13-23 A in the 1 kHz loop, which costs minutes of integration per
    run and says nothing about the controllers (docs/arena.md, "The loop").

    Parameters
    ----------
    loop : str or None
        The league's loop (:func:`check_loop`): None for the continuous loop.
    """
    if loop is None:
        return DEFAULT_CONTROLLERS
    return tuple(c for c in DEFAULT_CONTROLLERS
                 if c == "passive" or all(tuned_preset(c, b) for b in BUDGETS))


def check_loop(hardware: str | None, what: str = "hardware") -> str | None:
    """The league's loop as a profile name, None for the continuous loop (``None`` or
    ``"ideal"``); anything else is refused with one line naming ``what`` and the choices.

    Parameters
    ----------
    hardware : str or None
        A name of :data:`LOOPS` (case-insensitive), or None.
    what : str
        The name in the message (``"--hardware"`` on the command line).
    """
    if hardware is None:
        return None
    key = ({k.lower(): k for k in LOOPS}.get(hardware.strip().lower())
           if isinstance(hardware, str) else None)
    if key is None:
        raise ValueError(f"{what} must be one of {', '.join(LOOPS)} (ideal: the continuous "
                         f"loop) (got {hardware!r})")
    return None if key == "ideal" else key


def league_hardware(hardware: str | None, budget: str, params: Params) -> Hardware | None:
    """The :class:`~suspensionlab.hardware.Hardware` of a league's run: the profile with the
    budget's ``[hardware]`` fields over it (:data:`BUDGET_HARDWARE`), made by the function
    that makes a tuning spec's loop
    (:func:`suspensionlab.studies.tune.spec.hardware_from_table`); None in the continuous
    loop.

    Parameters
    ----------
    hardware : str or None
        A profile of :data:`LOOPS` (None or "ideal": the continuous loop).
    budget : {"ideal", "rated"}
        The current budget.
    params : Params
        The run's parameters (the rated current depends on them).
    """
    profile = check_loop(hardware)
    if profile is None:
        return None
    if budget not in BUDGET_HARDWARE:
        raise ValueError(f"unknown budget {budget!r}; choose from {', '.join(BUDGETS)}")
    return hardware_from_table({"profile": profile, **BUDGET_HARDWARE[budget]}, params)


def loop_label(hardware: str | None) -> str:
    """The loop's name in a league's rows (``loop``): "continuous" or the profile.

    Parameters
    ----------
    hardware : str or None
        A profile of :data:`LOOPS`, or None.
    """
    return check_loop(hardware) or "continuous"


def loop_words(hardware: str | None, short: bool = False) -> str:
    """The loop in words, for the league's text: "the continuous loop" or, e.g., "the 1 kHz
    ECU loop: one sample of delay, sensor noise, Kalman estimator".

    Parameters
    ----------
    hardware : str or None
        A profile of :data:`LOOPS`, a row's ``loop`` ("continuous"), or None.
    short : bool
        Only the name ("the 1 kHz ECU loop", "... with the delay predictor"): a heading's.
    """
    if hardware is None or str(hardware).lower() == "continuous":
        return "the continuous loop"
    profile = check_loop(hardware)
    if profile is None:
        return "the continuous loop"
    hw = Hardware.profile(profile)
    rate = float(hw.rate_hz)
    txt = f"{rate / 1000:g} kHz" if rate >= 1000 else f"{rate:g} Hz"
    delay = hw.delay_samples
    if short:
        return f"the {txt} ECU loop" + (" with the delay predictor" if hw.predictor else "")
    return (f"the {txt} ECU loop: {'one' if delay == 1 else delay} sample{'s' * (delay != 1)}"
            " of delay, sensor noise, Kalman estimator"
            + (", delay predictor" if hw.predictor else ""))


def _same_loop(a: Hardware, b: Hardware) -> bool:
    drop = set(BUDGET_FIELDS)
    return ({k: v for k, v in a.model_dump().items() if k not in drop}
            == {k: v for k, v in b.model_dump().items() if k not in drop})


@functools.cache
def preset_loop(name: str) -> str:
    """The loop preset ``name`` was tuned in, as a league's ``loop``: the profile of
    :data:`LOOPS` whose ECU its provenance's ``hardware`` is (the budget's fields aside:
    :data:`BUDGET_FIELDS`), "continuous" if it records none, else the loop described.

    Parameters
    ----------
    name : str
        A preset name (:func:`suspensionlab.presets.names`).
    """
    hw = preset_hardware(name)
    if hw is None:
        return "continuous"
    for p in LOOPS:
        if p != "ideal" and _same_loop(hw, Hardware.profile(p)):
            return p
    return hw.describe()


def _gains_and_loops(runs) -> list[tuple[Any, str]]:
    if hasattr(runs, "columns"):  # a DataFrame of rows
        if "gains" not in runs or "loop" not in runs:
            return []
        return list(zip(runs.gains, runs.loop))
    return [(j.preset or "hand", loop_label(j.hardware)) for j in runs]


def loop_mismatches(runs) -> dict[str, list[str]]:
    """The tuned presets of a league that run in another loop than the one they were tuned
    in: preset loop -> the presets (sorted), empty if every preset is at home.

    Parameters
    ----------
    runs : pandas.DataFrame or sequence of Job
        The rows of :func:`compare` (columns ``gains`` and ``loop``), or its plan.
    """
    out: dict[str, set[str]] = {}
    for g, loop in _gains_and_loops(runs):
        if isinstance(g, str) and g != "hand" and g in preset_names():
            home = preset_loop(g)
            if home != loop:
                out.setdefault(home, set()).add(g)
    return {k: sorted(v) for k, v in out.items()}


def mismatch_line(runs) -> str:
    """One line saying which tuned presets run outside the loop they were tuned in ("" if
    none): the Gains table's note and the command line's warning.

    Parameters
    ----------
    runs : pandas.DataFrame or sequence of Job
        The rows of :func:`compare`, or its plan.
    """
    bad = loop_mismatches(runs)
    if not bad:
        return ""
    here = ", ".join(dict.fromkeys(str(loop) for _, loop in _gains_and_loops(runs)))
    n = sum(map(len, bad.values()))
    home = next(iter(bad))
    return ("; ".join(f"the tuned preset{'s' * (len(v) > 1)} {', '.join(v)} "
                      f"{'were' if len(v) > 1 else 'was'} tuned in the {k} loop"
                      for k, v in bad.items())
            + f" and run{'s' * (n == 1)} here in the {here} loop, not the loop "
            f"{'they were' if n > 1 else 'it was'} tuned in"
            + (f" (`--hardware {home}` judges {'them' if n > 1 else 'it'} there)"
               if home in LOOPS else ""))


def tuned_preset(controller: str, budget: str) -> str | None:
    """The preset of ``controller``'s tuned gains for ``budget``, None if it has none shipped.

    Parameters
    ----------
    controller : str
        A system name.
    budget : {"ideal", "rated"}
        The current budget.
    """
    name = TUNED_PRESETS.get((controller, budget))
    return name if name is not None and name in preset_names() else None


@functools.cache
def preset_gains(name: str) -> dict[str, Any]:
    """The fields a preset sets (its TOML's keys and values), to lay over a league's params.

    Parameters
    ----------
    name : str
        A preset name (:func:`suspensionlab.presets.names`).
    """
    data = read_toml(preset_path(name), PresetError, f"preset {name}")
    return dict(data.get("params", data))


@dataclass(frozen=True)
class Job:
    """One run of the arena.

    Parameters
    ----------
    controller : str
        The system (a controller name or "passive").
    road : str
        A road spec (:func:`suspensionlab.road.parse_road_spec`; full car: with ``:wheels=``).
    seed : int
        The seed of a seeded road.
    budget : {"ideal", "rated"}
        The current budget: unlimited, or the valve's rated current.
    t_end : float
        Final time, s.
    vehicle : {"quarter", "full"}
        The quarter car or the full car.
    preset : str, optional
        The preset whose gains this run uses over the league's params (:data:`TUNED_PRESETS`);
        None: the params' own (hand-picked) gains.
    hardware : str, optional
        The loop: an ECU profile of :data:`LOOPS` (:func:`league_hardware`); None: the
        continuous loop.
    """

    controller: str
    road: str
    seed: int
    budget: str
    t_end: float
    vehicle: str = "quarter"  # or "full": the full car (suspensionlab.studies.compare.full)
    preset: str | None = None  # the preset of tuned gains laid over the params (None: hand)
    hardware: str | None = None  # the ECU profile of the loop (None: the continuous loop)


#: the vehicles of the arena ("quarter" is the default)
VEHICLES = ("quarter", "full")


def _names(value: Sequence[str] | str, what: str) -> list[str]:
    if isinstance(value, str):
        value = value.split(",")
    out = [str(v).strip() for v in value]
    if not out or any(not v for v in out):
        raise ValueError(f"{what}: give a non-empty, comma-separated list (got {value!r})")
    # names are case-insensitive (a controller, a road kind): passive,PASSIVE is one twice
    folded = [v.casefold() for v in out]
    twice = [v for i, v in enumerate(out) if folded.index(folded[i]) != i]
    if twice:
        first = out[folded.index(twice[0].casefold())]
        same = "given twice" if first == twice[0] else f"and {first!r} are one (case-insensitive)"
        raise ValueError(f"{what}: {twice[0]!r} {same}: each would be run twice")
    return out


def plan(controllers: Sequence[str] | str, roads: Sequence[str] | str, seeds: int = 1,
         budgets: Sequence[str] | str = BUDGETS, t_end: float | None = None,
         vehicle: str = "quarter", gains: str = "hand",
         hardware: str | None = None) -> list[Job]:
    """Every run of a league, validated before any work: an unknown controller, a malformed
    road spec, a bad seed count or budget is refused with one line naming the culprit.
    ``vehicle="full"``: the full car's systems and road specs (``:wheels=``,
    :mod:`suspensionlab.studies.compare.full`).

    Parameters
    ----------
    controllers : str or sequence of str
        The systems (comma-separated in one string, or a list).
    roads : str or sequence of str
        The road specs.
    seeds : int
        Seeds per seeded road, >= 1.
    budgets : str or sequence of str
        Current budgets, of ``"ideal"`` and ``"rated"``.
    t_end : float, optional
        Final time, s, in (0, 600] (default: each road's own).
    vehicle : {"quarter", "full"}
        The quarter car or the full car.
    gains : {"hand", "tuned"}
        The controllers' gains: the params' own, or each controller's tuned preset for the
        budget (:func:`tuned_preset`; the quarter car only: the full car keeps the params').
    hardware : str, optional
        The loop: None or "ideal", the continuous loop; an ECU profile of :data:`LOOPS`
        (the quarter car only).
    """
    if gains not in GAINS:
        raise ValueError(f"gains must be one of {', '.join(GAINS)} (got {gains!r})")
    if vehicle not in VEHICLES:
        raise ValueError(f"vehicle must be one of {', '.join(VEHICLES)} (got {vehicle!r})")
    loop = check_loop(hardware)
    if loop is not None and vehicle == "full":
        raise ValueError(f"hardware {loop!r}: the ECU loop runs the quarter car; the full "
                         "car's league runs in the continuous loop (hardware ideal)")
    systems, parse = (SYSTEM_NAMES, parse_full_spec) if vehicle == "full" else (SYSTEMS,
                                                                                parse_road_spec)
    ctrls = [c.lower() for c in _names(controllers, "controllers")]
    bad = [c for c in ctrls if c not in systems]
    if bad:
        raise ValueError(f"unknown controller {bad[0]!r}; choose from "
                         f"{', '.join(sorted(systems))}")
    require_available(ctrls)  # a missing optional extra: refused before any run
    texts = _names(roads, "roads")
    specs = [parse(r) for r in texts]
    keys = [getattr(sp, "key", t.casefold()) for t, sp in zip(texts, specs)]
    for i, k in enumerate(keys):
        if keys.index(k) != i:
            raise ValueError(f"roads: {texts[i]!r} is the road {texts[keys.index(k)]!r} again: "
                             "each would be run twice")
    if isinstance(seeds, bool) or not isinstance(seeds, (int, np.integer)) or \
            not 1 <= seeds <= 1000:
        raise ValueError(f"seeds must be a whole number from 1 to 1000 (got {seeds!r})")
    bud = _names(budgets, "budgets")
    for b in bud:
        if b not in BUDGETS:
            raise ValueError(f"unknown budget {b!r}; choose from {', '.join(BUDGETS)}")
    if t_end is not None and (isinstance(t_end, bool) or not isinstance(t_end, (int, float))
                              or not 0 < t_end <= 600):
        raise ValueError(f"t_end must be a number of seconds in (0, 600] (got {t_end!r})")
    ends = []
    for sp in specs:
        end = sp.default_t_end() if t_end is None else float(t_end)
        if end > 600:
            raise ValueError(f"road {sp.text!r} lasts {end:g} s; the arena runs at most 600 s "
                             "per road (shorten it with :len=)")
        ends.append(end)
    # the size, before a single job is made: work too large to finish is refused up front
    per_road = [int(seeds) if sp.seeded and not sp.seed_given else 1 for sp in specs]
    n_runs = sum(per_road) * len(ctrls) * len(bud)
    check_work_size(f"the league: {len(ctrls)} controllers x {sum(per_road)} roads and seeds "
                    f"x {len(bud)} budgets = {n_runs} runs", n_runs,
                    sum(n * e for n, e in zip(per_road, ends)) * len(ctrls) * len(bud),
                    "league", each=f" of {max(ends):g} s at most")
    jobs = []
    for text, sp, end in zip(texts, specs, ends):
        own = sp.kwargs.get("seed", 0) if sp.seed_given else None
        for s in range(int(seeds) if sp.seeded and own is None else 1):
            for c in ctrls:
                for b in bud:
                    tuned = (tuned_preset(c, b) if gains == "tuned" and vehicle == "quarter"
                             else None)
                    jobs.append(Job(c, sp.text if vehicle == "quarter" else text.strip(),
                                    s if own is None else own, b, float(end), vehicle, tuned,
                                    loop))
    if len(jobs) > 100_000:
        raise ValueError(f"the league has {len(jobs)} runs; at most 100000")
    return jobs


def _warm_after(job: Job) -> tuple:
    """The warm-up group a run loads its kernels from (none for the full car)."""
    return () if job.vehicle == "full" else warm_after(job.controller,
                                                       ecu=job.hardware is not None)


def run_job(job: Job, params: Params | None = None) -> dict[str, Any]:
    """One arena run: a row with the job, its status and its scores.

    Parameters
    ----------
    job : Job
        The run.
    params : Params, optional
        The parameters (default: the calibrated defaults); the budget sets ``u_max_mA``.
    """

    if job.vehicle == "full":

        return run_full_job(job, params)
    row: dict[str, Any] = {"controller": job.controller, "road": job.road, "seed": job.seed,
                           "budget": job.budget, "t_end_s": job.t_end, "status": "ok",
                           "detail": "", "gains": job.preset or "hand",
                           "loop": loop_label(job.hardware)}
    try:
        res = simulate_job(job, params)
    except SimulationError as exc:
        row.update(status="diverged", detail=str(exc)[:300], **empty_scores())
        return row
    except (ValueError, TypeError) as exc:  # refused up front (e.g. a step the explicit
        # engine cannot take; in the ECU loop, an option simulate_sampled refuses)
        if isinstance(exc, TypeError) and job.hardware is None:
            raise  # the continuous loop as it always was: a TypeError is a bug, not a row
        row.update(status="refused", detail=str(exc)[:300], **empty_scores())
        return row
    row.update(scores(res))
    return row


def simulate_job(job: Job, params: Params | None = None):
    """The simulation of one quarter-car arena run, with its signals (:func:`run_job` scores
    it; the league's spectral figures draw it).

    The continuous loop: :func:`suspensionlab.simulate` on a 1 ms grid. An ECU loop:
    :func:`suspensionlab.sim.sampled.simulate_sampled` in :func:`league_hardware` (a design
    rate gain at the ECU's rate, :func:`suspensionlab.sim.sampled.design_at_rate`), the
    sensor noise seeded with the road's seed, as a tuning trial runs; passive (nothing to
    sample) as the tuner's passive reference, continuously.

    Parameters
    ----------
    job : Job
        The run (``vehicle="quarter"``).
    params : Params, optional
        The parameters (default: the calibrated defaults); the budget sets ``u_max_mA``.
    """
    prm = params or Params()
    if job.preset is not None:  # the tuned gains over the league's plant
        prm = prm.replace(**preset_gains(job.preset))
    # the budget owns the current limit: "ideal" is unlimited whatever params say
    prm = prm.replace(u_max_mA=rated_current_mA(prm) if job.budget == "rated" else None)
    road = parse_road_spec(job.road).build(job.seed)
    hw = league_hardware(job.hardware, job.budget, prm)
    if hw is None or job.controller == "passive":
        return simulate(job.controller, road=road, t_end=job.t_end, params=prm, dt_out=1e-3)
    with warnings.catch_warnings():  # a limit cycle shows in the scores (current, comfort)
        warnings.simplefilter("ignore", RuntimeWarning)
        return simulate_sampled(job.controller, road=road, t_end=job.t_end,
                                params=design_at_rate(job.controller, prm, float(hw.rate_hz)),
                                hardware=hw, seed=int(job.seed))


def compare(controllers: Sequence[str] | str = DEFAULT_CONTROLLERS,
            roads: Sequence[str] | str = DEFAULT_ROADS, seeds: int = 1,
            budgets: Sequence[str] | str = BUDGETS, params: Params | dict | None = None,
            t_end: float | None = None, workers: int = 2, scheduler: str | None = None,
            progress: Callable[[int, int], None] | None = None, vehicle: str = "quarter",
            gains: str = "hand", hardware: str | None = None):
    """Run the arena and return one row per run as a pandas DataFrame.

    Parameters
    ----------
    controllers : list of str or comma-separated str
        Systems of :data:`suspensionlab.sim.systems.SYSTEMS` (``"passive"`` included).
    roads : list of str or comma-separated str
        Road specs of :func:`suspensionlab.road.parse_road_spec` (``case2``, ``iso:C@20``,
        ``bump:0.05x2.5@20``, ...).
    seeds : int
        Seeds 0 .. seeds-1 of every seeded road (ISO 8608) without its own ``:seed=``.
    budgets : {"ideal", "rated"} or both
        Valve current unlimited, or limited to :func:`rated_current_mA`.
    params : Params or dict of overrides, optional
    t_end : float, optional
        Run length, s; default 3 s for the paper's Cases, length / speed for ISO roads, the
        input's end + 2 s for events.
    workers : int
        Local processes (1: run in this process).
    scheduler : str, optional
        Address of a trusted Dask scheduler to run on instead.
    progress : callable(done, total), optional
    vehicle : {"quarter", "full"}
        The full car: its systems (``skyhook_modal`` too), road specs with ``:wheels=``,
        :class:`~suspensionlab.vehicle.params.FullCarParams` (a quarter-car Params is every
        corner) and :func:`suspensionlab.vehicle.comfort.vehicle_scores`.
    gains : {"hand", "tuned"}
        ``"hand"``: every controller at the params' gains (the hand-picked defaults unless
        ``params`` sets them); ``"tuned"``: each at the gains its tuning study shipped for the
        budget (:data:`TUNED_PRESETS`, laid over ``params``), the hand-picked ones where it
        has none. The ``gains`` column of the rows names the preset used. The command line's
        default is ``"tuned"``.
    hardware : str, optional
        The loop: None or ``"ideal"`` (the default), the continuous loop; an ECU profile of
        :data:`LOOPS` (``"ecu-1kHz"``, as ``suspensionlab run --hardware``), each budget
        mapped onto it as the tuning specs map theirs (:func:`league_hardware`), the sensor
        noise seeded with the road's seed. The ``loop`` column of the rows names it. The
        command line's default with ``--gains tuned`` is :data:`TUNED_LOOP`, where the
        presets were tuned (:func:`preset_loop`).

    Returns
    -------
    pandas.DataFrame
        controller, road, seed, budget, t_end_s, status, detail, gains, loop and the scores
        (:data:`suspensionlab.scoring.scores.SCORE_KEYS`), in the order of the plan.

    Examples
    --------
    >>> from suspensionlab import compare
    >>> df = compare(["passive", "skyhook"], ["case1"], budgets="ideal", workers=1)
    >>> list(df.controller), bool((df.status == "ok").all())
    (['passive', 'skyhook'], True)
    """
    import pandas as pd


    if vehicle == "full":

        prm = resolve_fullcar_params(params)
    else:
        prm = resolve_params(params)
    jobs = plan(controllers, roads, seeds, budgets, t_end, vehicle, gains, hardware)
    check_workers(workers)  # at most MAX_WORKERS, and never more processes than runs
    rows: list[dict[str, Any] | None] = [None] * len(jobs)
    done = 0

    def finished(i: int, row: dict[str, Any]) -> None:
        nonlocal done
        rows[i] = row
        done += 1
        if progress:
            progress(done, len(jobs))

    if scheduler is not None:
        from dask.distributed import as_completed


        client = connect(scheduler)
        try:
            # the controllers registered outside the package travel with the work
            snap = snapshot({j.controller for j in jobs})
            futs = {client.submit(run_registered, snap, run_job, j, prm, pure=False): i
                    for i, j in enumerate(jobs)}
            for fut in as_completed(futs, loop=client.loop):
                finished(futs[fut], fut.result())
        finally:
            client.close()
    elif workers == 1 or len(jobs) == 1:
        for i, j in enumerate(jobs):
            finished(i, run_job(j, prm))
    else:
        snap = snapshot({j.controller for j in jobs})
        # each kernel group compiled once, first, where every worker would compile the same
        # loop at the same time on a cold start (studies.paper.experiments.with_warm_up)
        tasks = with_warm_up([Task(i, run_registered, (snap, run_job, j, prm),
                                   after=_warm_after(j)) for i, j in enumerate(jobs)])
        run_in_pool(tasks, workers, size=len(jobs),
                    done=lambda k, v: None if isinstance(k, tuple) else finished(k, v))
    df = pd.DataFrame(rows)
    for k in SCORE_KEYS:
        if k not in df:
            df[k] = np.nan
    return df


