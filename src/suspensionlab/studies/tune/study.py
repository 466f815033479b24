"""``suspensionlab tune``: multi-objective tuning of a controller over the sampled hardware
loop (:func:`suspensionlab.sim.sampled.simulate_sampled`), with Optuna.

A trial is one parameter set. It runs the controller on every road of the spec (ISO roads once
per seed) through the hardware loop of ``[hardware]`` and yields

- **objectives** (minimised): each arena score of ``[objectives] keys`` averaged over the
  objective roads; comfort, tire-load and travel scores as ratios to the passive suspension
  on the same road and seed (:data:`~.tune_spec.RATIO_KEYS`), the others absolute;
- **constraints** (Optuna's convention: a value <= 0 is satisfied), over every road:
  ``current`` = max peak sampled current (applied, or commanded) / limit - 1, ``pl`` =
  max |PL| / Ps - 1, ``travel`` = max travel use - 1, ``liftoff`` = time in the air (s)
  summed over the no-liftoff roads,
  ``limit_cycle`` = the late-half r.m.s. of the commanded current over the detection
  threshold where :func:`suspensionlab.scoring.metrics.detect_limit_cycle` finds a limit cycle in
  the applied current (0 where it does not),
  ``diverged`` = 1 if a run diverged or was refused (its reason is kept), else 0.

The evaluation is deterministic given the parameters: roads and sensor noise are seeded.
The study lives in ``DIR/study.db`` (SQLite); the driver asks a batch of trials (one per
worker), evaluates them in parallel and tells the results in trial order. A rerun with the
same spec and ``--out`` resumes: trials a killed run left RUNNING are evaluated again and told
under their own number, and new trials are asked until ``study.trials`` are COMPLETE.

Examples
--------
>>> from suspensionlab.studies.tune.study import pareto
>>> import pandas as pd
>>> df = pd.DataFrame({"number": [0, 1, 2], "feasible": [True, True, True],
...                    "aw_rms": [1.0, 0.5, 0.9], "travel_use": [0.2, 0.4, 0.5]})
>>> list(pareto(df, ["aw_rms", "travel_use"]).number)  # 2 is dominated by 1; by aw_rms
[1, 0]
"""

from __future__ import annotations

import contextlib
import errno
import functools
import json
import math
import os
import shutil
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from ...api import simulate
from ...controllers.registry import run_registered, snapshot
from ...hardware import Hardware
from ...infra import outdir
from ...infra.checks import SpecError
from ...infra.parallel import check_reachable, check_workers, connect, pool_size, process_pool
from ...infra.version import provenance
from ...model.gains import running
from ...model.params import ParameterError, Params
from ...model.valve import rated_current_mA
from ...road.events import parse_road_spec
from ...scoring.metrics import detect_limit_cycle
from ...scoring.scores import scores
from ...sim.results import SimulationError
from ...sim.sampled import simulate_sampled
from .pareto import (
    OUTPUTS,
    PENALTY,
    closest_trials,
    no_feasible_note,
    param_file_text,
    pareto,
    trials_frame,
    write_outputs,
    written_outputs,
)
from .spec import PLANT_FIELDS, RATIO_KEYS, TuneSpec, hardware_for, load_spec, spec_from_dict

__all__ = ["SpecError", "TuneFailed", "TuneSpec", "load_spec", "spec_from_dict", "evaluate",
           "run", "pareto", "export", "trials_frame", "hardware_for", "PENALTY", "disk_full",
           "closest_trials", "no_feasible_note", "written_outputs"]

STUDY_DB = "study.db"
#: the study's user attribute listing every driver session (provenance and trials before it)
SESSIONS = "sessions"
LOCK = "study.lock"


class TuneFailed(RuntimeError):
    """The study stopped (a worker crashed, the disk is full); the finished trials are kept
    in the study and a rerun resumes."""


# --- the hardware loop ------------------------------------------------------------------------

def _api():
    """(Hardware, simulate_sampled) of the hardware loop (tests replace this)."""

    return Hardware, simulate_sampled


def current_limit_mA(spec: TuneSpec, prm: Params) -> float:
    """The current the ``current`` constraint allows, mA."""

    lim = spec.constraints.current_limit_mA
    return rated_current_mA(prm) if lim == "rated" else float(lim)


# --- one trial --------------------------------------------------------------------------------

_PASSIVE: dict[tuple, dict[str, float]] = {}  # (road, seed, t_end) -> passive scores
_ROADS: dict[tuple, Any] = {}


def _road(text: str, seed: int):
    key = (text, seed)
    if key not in _ROADS:

        _ROADS[key] = parse_road_spec(text).build(seed)
    return _ROADS[key]


def passive_scores(road: str, seed: int, t_end: float,
                   plant: Params | None = None) -> dict[str, float]:
    """The passive suspension's scores on a road (the reference of the ratio objectives;
    the untuned vehicle, :class:`Params` defaults, or the passive car of a true ``plant``
    of ``[uncertainty]``), cached in this process."""
    key = (road, seed, t_end, None if plant is None else plant.model_dump_json())
    if key not in _PASSIVE:

        _PASSIVE[key] = scores(simulate("passive", road=_road(road, seed), t_end=t_end,
                                        dt_out=1e-3, params=plant))
    return _PASSIVE[key]


def run_record(res) -> dict[str, Any]:
    """What a trial keeps of one run: the arena scores, the peak sampled current and the
    limit-cycle test."""
    rec = scores(res)
    d = res.diagnostics
    rec["u_peak_sampled_mA"] = float(d.get("u_peak_sampled_mA", rec["u_peak_mA"]))
    rec["u_cmd_peak_mA"] = float(d.get("u_cmd_peak_mA", rec["u_peak_sampled_mA"]))
    lc = res.limit_cycle
    rec["limit_cycle"] = bool(lc)
    rec["lc_rms_late_mA"] = float(lc.rms_late_mA)
    rec["lc_threshold_mA"] = float(lc.threshold_mA)
    rec["lc_frequency_hz"] = float(lc.frequency_hz)
    # the applied current of a limit cycle sits at the hardware's limit whatever the gains;
    # the commanded current's late r.m.s. says how far the loop is from settling (the
    # sampler's measure of the violation; the detection stays the applied current's)
    rec["lc_cmd_rms_late_mA"] = rec["lc_rms_late_mA"]
    if "u_cmd" in res.signals and lc.assessed:

        cmd = detect_limit_cycle(res.t, res["u_cmd"], lc.t_from)
        if math.isfinite(cmd.rms_late_mA):
            rec["lc_cmd_rms_late_mA"] = max(float(cmd.rms_late_mA), rec["lc_rms_late_mA"])
    return rec


def constraint_values(spec: TuneSpec, runs: list[dict[str, Any]],
                      limit_mA: float) -> dict[str, float]:
    """The constraint values (<= 0 satisfied) of a trial's runs (module docstring).

    ``runs``: one dict per (road, seed) with ``road``, ``status`` ("ok", "diverged",
    "refused") and, if ok, the fields of :func:`run_record`."""
    ok = [r for r in runs if r["status"] == "ok"]
    names = spec.constraint_names

    def worst(key: str) -> float:
        return max((float(r[key]) for r in ok), default=0.0)

    out: dict[str, float] = {}
    if "current" in names:
        key = ("u_cmd_peak_mA" if spec.constraints.current_of == "commanded"
               else "u_peak_sampled_mA")
        out["current"] = worst(key) / limit_mA - 1.0 if ok else 0.0
    if "pl" in names:
        out["pl"] = worst("pl_peak_ratio") - 1.0 if ok else 0.0
    if "travel" in names:
        out["travel"] = worst("travel_use") - 1.0 if ok else 0.0
    if "liftoff" in names:
        roads = set(spec.no_liftoff_roads)
        out["liftoff"] = float(sum(r["liftoff_time_s"] for r in ok if r["road"] in roads))
    if "limit_cycle" in names:
        out["limit_cycle"] = max((r.get("lc_cmd_rms_late_mA", r["lc_rms_late_mA"])
                                  / r["lc_threshold_mA"] for r in ok if r["limit_cycle"]),
                                 default=0.0)
    out["diverged"] = 1.0 if len(ok) < len(runs) else 0.0
    # NaN (a score that could not be computed) counts as violated
    return {k: (1.0 if not math.isfinite(v) else float(v)) for k, v in out.items()}


def evaluate(spec: TuneSpec, params: dict[str, float]) -> dict[str, Any]:
    """Run one parameter set over every road of the spec.

    Parameters
    ----------
    spec : TuneSpec
    params : dict of name: value
        Values of the tuned fields (the others keep the :class:`Params` defaults).

    Returns
    -------
    dict
        ``objectives`` (name: value, :data:`PENALTY` if a run did not finish),
        ``constraints`` (name: value, <= 0 satisfied), ``feasible`` (bool), ``reason``
        ("" or why the trial failed: the first divergence, a refused parameter set),
        ``runs`` (one dict per road and seed: road, seed, status, detail and the scores).
    """

    _, simulate_sampled = _api()
    keys = spec.objective_keys
    runs: list[dict[str, Any]] = []
    reason = ""
    try:
        with running(spec.study.controller):  # a bare shared gain is the tuned one's
            prm = Params().replace(**params)
        hw = hardware_for(spec, prm)
    except (ParameterError, SpecError) as exc:
        prm, hw, reason = None, None, f"parameters refused: {exc}"
    for corner, road, seed in spec.plant_runs():
        row: dict[str, Any] = {"road": road, "seed": seed, "status": "ok", "detail": ""}
        if corner is not None:
            row["plant"] = corner
        if prm is None or reason:
            row.update(status="skipped", detail="an earlier run failed")
            runs.append(row)
            continue
        t_end = spec.t_end(road)
        plant = None
        try:
            if corner is not None:  # the design stays the trial's; the true plant moves
                plant = spec.corner(corner).plant(prm)
            with warnings.catch_warnings():  # a limit cycle is a constraint here, not news
                warnings.simplefilter("ignore", RuntimeWarning)
                res = simulate_sampled(spec.study.controller, road=_road(road, seed),
                                       params=prm, t_end=t_end, hardware=hw, seed=seed,
                                       plant_params=plant)
            row.update(run_record(res))
        except SimulationError as exc:
            row.update(status="diverged", detail=" ".join(str(exc).split())[:300])
        except (ValueError, TypeError) as exc:
            row.update(status="refused", detail=" ".join(str(exc).split())[:300])
        if row["status"] != "ok":
            on = "" if corner is None else f" on plant {corner}"
            reason = f"{road} (seed {seed}){on} {row['status']}: {row['detail']}"
        else:
            # the corner's own passive car: a lighter body is a different reference
            base = passive_scores(road, seed, t_end, None if plant is None else
                                  Params().replace(**{f: getattr(plant, f)
                                                      for f in PLANT_FIELDS}))
            for k in keys:
                row[f"{k}_passive"] = base[k]
        runs.append(row)
    if prm is None:
        constraints = {n: 1.0 if n == "diverged" else 0.0 for n in spec.constraint_names}
    else:
        constraints = constraint_values(spec, runs, current_limit_mA(spec, prm))
    objectives = {}
    obj_roads = set(spec.objective_roads)
    how = "nominal" if spec.uncertainty is None else spec.uncertainty.objectives
    scored = [None] + ([] if how == "nominal" else
                       [c.name for c in spec.uncertainty.corners])
    for k in keys:
        per_plant = []
        for name in scored:
            vals = []
            for r in runs:
                if r["road"] not in obj_roads or r.get("plant") != name:
                    continue
                if r["status"] != "ok":
                    vals = [math.nan]
                    break
                if k in RATIO_KEYS:
                    ref = r[f"{k}_passive"]
                    vals.append(r[k] / ref if ref > 0 else math.inf)
                else:
                    vals.append(r[k])
            per_plant.append(float(np.mean(vals)) if vals else math.nan)
        v = (float(np.max(per_plant)) if how == "worst" else float(np.mean(per_plant))) \
            if per_plant else math.nan
        objectives[k] = v if math.isfinite(v) and not reason else PENALTY
    feasible = not reason and all(v <= 0 for v in constraints.values())
    return {"objectives": objectives, "constraints": constraints, "feasible": feasible,
            "reason": reason, "runs": runs}


@functools.lru_cache(maxsize=8)
def _spec_of(spec_json: str) -> TuneSpec:
    return spec_from_dict(json.loads(spec_json))


def _evaluate_job(spec_json: str, params: dict[str, float]) -> dict[str, Any]:
    """A worker's job (the spec travels as JSON: small and picklable everywhere)."""
    return evaluate(_spec_of(spec_json), params)


# --- the study --------------------------------------------------------------------------------

def _constraints_func(trial) -> list[float]:
    """Optuna < 5: the constraints from the user attributes (Trial.set_constraint is 5.0's)."""
    c = trial.user_attrs.get("result", {}).get("constraints", {})
    return [float(v) for v in c.values()] or [1.0]


def _sampler(spec: TuneSpec, number: int):
    import optuna

    old = {} if hasattr(optuna.trial.Trial, "set_constraint") else {
        "constraints_func": _constraints_func}

    # one sampler per trial, seeded by the trial's number: trial n's draws depend only on the
    # seed, n and the trials told before it, so a resumed study asks exactly what an
    # uninterrupted one would have (Optuna's samplers keep their state in the study storage,
    # apart from the random stream that this reseeding replaces)
    seed = (spec.study.seed * 1_000_003 + number) % 2**32
    if spec.study.sampler == "tpe":
        return optuna.samplers.TPESampler(seed=seed, **old)
    return optuna.samplers.NSGAIISampler(population_size=spec.study.population or 50,
                                         seed=seed, **old)


@contextlib.contextmanager
def _study_lock(out: Path) -> Iterator[None]:
    """One driver per study at a time: a second one would take the first's RUNNING trials
    for a killed run's and evaluate them twice."""
    import fcntl

    fd = os.open(out / LOCK, os.O_RDWR | os.O_CREAT, outdir.file_mode())
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise outdir.OutputDirError(f"output directory {out}: another `suspensionlab "
                                        "tune` is running on this study; wait for it or "
                                        "give another --out") from None
        yield
    finally:
        os.close(fd)


def _spec_difference(a: dict, b: dict, where: str = "spec") -> str:
    for k in sorted(set(a) | set(b)):
        if k not in a or k not in b:
            return f"{where}.{k}"
        if a[k] != b[k]:
            if isinstance(a[k], dict) and isinstance(b[k], dict):
                return _spec_difference(a[k], b[k], f"{where}.{k}")
            return f"{where}.{k}"
    return where


def _storage(out: Path):
    """The study's SQLite storage, in WAL mode with synchronous=NORMAL: a commit survives the
    process being killed (SIGKILL included; only a power cut may lose the last commits, never
    corrupt the file), and a trial is told about three times faster than with a full fsync
    per commit. WAL needs a local filesystem (not NFS)."""
    import sqlite3

    import optuna

    path = str(out / STUDY_DB)

    def connect() -> sqlite3.Connection:
        con = sqlite3.connect(path, timeout=60.0, check_same_thread=False)
        con.execute("PRAGMA journal_mode=WAL")
        con.execute("PRAGMA synchronous=NORMAL")
        return con

    return optuna.storages.RDBStorage(f"sqlite:///{path}", engine_kwargs={"creator": connect})


def _open_study(spec: TuneSpec, out: Path, create: bool = True):
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    existed = (out / STUDY_DB).exists()
    if not create and not existed:
        raise outdir.OutputDirError(f"output directory {out}: holds no study ({STUDY_DB}); "
                                    "run the study first")
    try:
        storage = _storage(out)
        names = optuna.get_all_study_names(storage) if existed else []
        if names and names != [spec.study.name]:
            raise SpecError(f"{out}/{STUDY_DB} holds the study {names[0]!r}, not "
                            f"{spec.study.name!r}: a different spec; give another --out")
        study = optuna.create_study(storage=storage, study_name=spec.study.name,
                                    load_if_exists=True,
                                    directions=["minimize"] * len(spec.objective_keys))
    except SpecError:
        raise
    except Exception as exc:  # noqa: BLE001 - sqlalchemy / sqlite errors: a damaged file
        raise outdir.OutputDirError(
            f"output directory {out}: {STUDY_DB} cannot be opened as an Optuna study "
            f"({type(exc).__name__}: {' '.join(str(exc).split())[:160]}); move it away to "
            "start a new study") from None
    if list(study.directions) != [optuna.study.StudyDirection.MINIMIZE] * len(
            spec.objective_keys):
        raise SpecError(f"{out}/{STUDY_DB}: the study has {len(study.directions)} "
                        f"objectives, the spec {len(spec.objective_keys)}: a different spec")
    stored = study.user_attrs.get("spec")
    if stored is None:
        study.set_user_attr("spec", spec.identity())
        study.set_user_attr("spec_sha256", spec.digest())
    elif stored != spec.identity():
        key = _spec_difference(stored, spec.identity())
        raise SpecError(f"{out} holds a study of a different spec ({key} differs); rerun "
                        "with the original spec (only study.trials may change) or give "
                        "another --out")
    return study


def _ask_params(trial, spec: TuneSpec) -> dict[str, float]:
    return {n: trial.suggest_float(n, r.low, r.high, log=r.log)
            for n, r in spec.parameters.items()}


def _tell(study, trial, result: dict[str, Any], keys: list[str]) -> None:
    import optuna

    # before tell: the samplers read the constraints (Trial.set_constraint, Optuna >= 5) of
    # finished trials; the user attributes keep everything for the tables
    # one attribute, one commit: objectives, constraints, feasible, reason, runs
    trial.set_user_attr("result", {k: result[k] for k in (
        "objectives", "constraints", "feasible", "reason", "runs", "same_as") if k in result})
    with warnings.catch_warnings():  # a killed run may have set them already (same values)
        warnings.simplefilter("ignore")
        for name, value in result["constraints"].items():
            if hasattr(trial, "set_constraint"):
                trial.set_constraint(name, float(value))
    study.tell(trial, [float(result["objectives"][k]) for k in keys],
               state=optuna.trial.TrialState.COMPLETE)


class _Evaluator:
    """Runs batches of jobs in this process, on the process pool or on a Dask cluster."""

    def __init__(self, spec: TuneSpec, workers: int, scheduler: str | None):
        self.spec_json = spec.canonical()
        self.snap = snapshot([spec.study.controller])  # a user's controller travels too
        self.workers, self.scheduler = workers, scheduler
        self.trials = spec.study.trials
        self._stack = contextlib.ExitStack()

    def __enter__(self) -> _Evaluator:
        self.client = self.pool = None
        if self.scheduler not in (None, "inprocess"):

            self.client = self._stack.enter_context(contextlib.closing(connect(self.scheduler)))
        elif self.scheduler is None and self.workers > 1:

            # never more processes than trials
            self.pool = self._stack.enter_context(
                process_pool(pool_size(self.workers, self.trials)))
        return self

    def __exit__(self, *exc: Any) -> None:
        self._stack.__exit__(*exc)  # the pool sees a Ctrl-C: it stops its workers at once

    def map(self, jobs: list[dict[str, float]]) -> list[dict[str, Any]]:
        if self.client is not None:
            futs = [self.client.submit(run_registered, self.snap, _evaluate_job, self.spec_json, p,
                                       pure=False)
                    for p in jobs]
            return self.client.gather(futs)
        if self.pool is not None:
            futs = [self.pool.submit(run_registered, self.snap, _evaluate_job, self.spec_json, p)
                    for p in jobs]
            return [f.result() for f in futs]
        return [_evaluate_job(self.spec_json, p) for p in jobs]


def _evaluate_batch(ev: _Evaluator, jobs: list[dict[str, float]], trials: list,
                    spec: TuneSpec) -> list[dict[str, Any]]:
    """The results of a batch. The evaluation is deterministic, so parameters the sampler
    drew before (NSGA-II can, from identical parents) reuse that trial's result."""
    import optuna

    names = list(spec.parameters)
    seen = {tuple(t.params.get(n) for n in names): t for t in trials
            if t.state == optuna.trial.TrialState.COMPLETE and "result" in t.user_attrs}
    keys = [tuple(p[n] for n in names) for p in jobs]
    todo = [p for p, k in zip(jobs, keys) if k not in seen]
    fresh = iter(ev.map(todo) if todo else [])
    out = []
    for k in keys:
        if k in seen:
            out.append({**seen[k].user_attrs["result"], "same_as": seen[k].number})
        else:
            out.append(next(fresh))
    return out


def disk_full(exc: BaseException) -> bool:
    """Whether ``exc`` (or what caused it) is a full disk: OSError ENOSPC, or SQLite's "database
    or disk is full" (which optuna wraps in a StorageInternalError and SQLAlchemy in an
    OperationalError, sometimes as "string or blob too big" / "exceeding max length").

    Parameters
    ----------
    exc : BaseException
        The error that stopped the study.

    Returns
    -------
    bool
        True for a full disk.
    """
    seen = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        seen.add(id(e))
        if isinstance(e, OSError) and e.errno == errno.ENOSPC:
            return True
        text = str(e).lower()
        if "disk is full" in text or "no space left" in text or "sqlite_full" in text:
            return True
        e = e.__cause__ or e.__context__ or getattr(e, "orig", None)
    return False


def _free(out: Path) -> str:
    try:
        return f"{shutil.disk_usage(out).free / 2**20:.3g} MiB"
    except OSError:
        return "no space"


def _check_workers(workers: Any) -> int:
    return check_workers(workers)  # the shared rule (suspensionlab.infra.parallel)


def run(spec: TuneSpec | str | Path, out: str | Path, workers: int = 2,
        scheduler: str | None = None,
        progress: Callable[[int, int], None] | None = None):
    """Run (or resume) a tuning study and write its outputs into ``out``.

    Parameters
    ----------
    spec : TuneSpec or path of the TOML spec
    out : path
        The output directory (:func:`suspensionlab.infra.outdir.claim` rule, kind "tune"); holds
        ``study.db`` and the outputs. The same ``out`` resumes the study.
    workers : int
        Trials evaluated at once (local processes; 1: in this process).
    scheduler : str, optional
        A trusted Dask scheduler's address to evaluate on instead, or "inprocess".
    progress : callable(complete, trials), optional

    Returns
    -------
    pandas.DataFrame
        One row per trial (:func:`trials_frame`).

    Raises
    ------
    SpecError
        A bad spec (before anything is created), or ``out`` holds a different study.
    suspensionlab.infra.outdir.OutputDirError
        ``out`` cannot be used (foreign content, another tune running on it).
    TuneFailed
        A worker crashed or a write failed; the finished trials are kept, rerun to resume.
    """
    if not isinstance(spec, TuneSpec):
        spec = load_spec(spec)
    workers = _check_workers(workers)
    try:
        check_reachable(scheduler)  # within the connect timeout, before anything is written
    except SpecError:
        raise
    except ValueError as exc:
        raise SpecError(str(exc)) from None
    with outdir.command_output(out, "tune") as out:  # one command per folder at a time
        return _run_into(spec, out, workers, scheduler, progress)


def _run_into(spec: TuneSpec, out: Path, workers: int, scheduler: str | None,
              progress: Callable[[int, int], None] | None):
    import optuna

    outdir.check_free(out, [STUDY_DB, LOCK, *OUTPUTS])
    outdir.record(out, [STUDY_DB, f"{STUDY_DB}-journal", f"{STUDY_DB}-wal", f"{STUDY_DB}-shm",
                        LOCK])
    total = spec.study.trials
    with _study_lock(out):
        study = _open_study(spec, out)
        # every driver session is recorded with its provenance: a resumed study may mix code
        sessions = [*study.user_attrs.get(SESSIONS, []),
                    {**provenance(), "trials_before": len(study.get_trials(deepcopy=False))}]
        study.set_user_attr(SESSIONS, sessions)
        state = optuna.trial.TrialState

        def drawn(trial) -> tuple[Any, dict[str, float]]:
            # the trial's own sampler for every draw (relative at ask, independent at
            # suggest): a batch's later ask must not reseed an earlier trial's suggestions
            study.sampler = _sampler(spec, trial.number)
            return trial, _ask_params(trial, spec)

        def ask() -> tuple[Any, dict[str, float]]:
            study.sampler = _sampler(spec, len(study.get_trials(deepcopy=False)))
            return drawn(study.ask())
        try:
            with _Evaluator(spec, workers, scheduler) as ev:
                while True:
                    trials = study.get_trials(deepcopy=False)
                    n_done = sum(t.state == state.COMPLETE for t in trials)
                    if progress:
                        progress(n_done, total)
                    # a killed run's trials first, under their own numbers and alone: a
                    # new trial is asked only once every earlier one is told, as in an
                    # uninterrupted run
                    pairs = [drawn(optuna.trial.Trial(study, t._trial_id)) for t in trials
                             if t.state == state.RUNNING][:workers]
                    if not pairs:
                        pairs = [ask() for _ in range(max(min(workers, total - n_done), 0))]
                    if not pairs:
                        break
                    batch, jobs = [t for t, _ in pairs], [p for _, p in pairs]
                    for t, res in zip(batch, _evaluate_batch(ev, jobs, trials, spec)):
                        _tell(study, t, res, spec.objective_keys)
        except Exception as exc:  # noqa: BLE001 - a crashed worker (BrokenProcessPool), a
            # full disk, a bug in a law: one line; the batch stays RUNNING for the rerun
            if disk_full(exc):
                raise TuneFailed(f"the disk holding {out} is full ({_free(out)} free) while "
                                 f"writing {STUDY_DB}: free some space and rerun the same "
                                 "command to resume (the finished trials are kept)") from exc
            raise TuneFailed(f"the study stopped ({type(exc).__name__}: "
                             f"{' '.join(str(exc).split())[:200]}); the finished trials are "
                             f"kept in {out}/{STUDY_DB}, rerun to resume") from exc
        df = trials_frame(study, spec)
        write_outputs(df, spec, out, sessions)
    return df


def export(spec: TuneSpec | str | Path, out: str | Path, number: int) -> Path:
    """Write ``params/trial_<number>.toml`` for a COMPLETE trial of the study in ``out``.

    Parameters
    ----------
    spec : TuneSpec, str or Path
        The spec, or its TOML file.
    out : str or Path
        The study's output folder.
    number : int
        The trial, >= 0.
    """
    if not isinstance(spec, TuneSpec):
        spec = load_spec(spec)
    if isinstance(number, bool) or not isinstance(number, int) or number < 0:
        raise ValueError(f"--export must be a trial number >= 0 (got {number!r})")
    with outdir.command_output(out, "tune") as out:
        return _export_from(spec, out, number)


def _export_from(spec: TuneSpec, out: Path, number: int) -> Path:
    with _study_lock(out):
        study = _open_study(spec, out, create=False)
        df = trials_frame(study, spec)
        sessions = study.user_attrs.get(SESSIONS, [])
    rows = df[(df.number == number) & (df.state == "COMPLETE")]
    if rows.empty:
        have = df[df.state == "COMPLETE"].number
        rng = f"0..{int(have.max())}" if len(have) else "none yet"
        raise ValueError(f"--export {number}: no COMPLETE trial {number} in the study "
                         f"(COMPLETE trials: {rng})")
    name = f"params/trial_{number}.toml"
    outdir.check_free(out, [name])
    outdir.record(out, [name])
    outdir.atomic_write(out / name,
                        lambda f: f.write(param_file_text(spec, rows.iloc[0].to_dict(),
                                                          sessions)))
    return out / name
