"""Monte Carlo and grid sweeps from a TOML spec, resumable, on Dask.

A spec::

    [sweep]
    systems = ["nac", "passive"]
    cases = [2]                 # and/or roads = ["my_road.csv"]
    samples = 200               # Monte Carlo draws (crossed with every grid)
    seed = 1
    t_end = 3.0
    chunk_size = 50             # variants per Dask task

    [params.ms]                 # one table per varied parameter
    dist = "uniform"            # uniform | normal | list | grid
    low = 250.0
    high = 330.0
    [params.Ku]
    dist = "normal"             # truncated to [low, high] when given
    mean = 3.0e-6
    std = 1.5e-7
    low = 2.72e-6
    high = 3.33e-6
    [params.Cs]
    dist = "grid"
    values = [800.0, 1000.0, 1200.0]

    [base]                      # optional: fixed overrides for every run
    u_max_mA = 40.0

The variants are drawn once (NumPy's PCG64 from ``seed``, parameters in name order, normal
draws by SciPy's truncated normal), validated before any work starts, and split into chunks
of ``chunk_size``; each chunk is one Dask task that runs :func:`simulate_batch`. The driver
writes every finished chunk atomically to ``OUT/chunks/`` and records it in
``OUT/manifest.json``; a rerun with the same spec and ``--out`` skips the finished chunks. The
final table ``OUT/runs.parquet`` has one row per run (``run_id`` unique), sorted by run_id.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .params import ParameterError, Params, make_params, read_toml
from .results import atomic_write, atomic_write_text

QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)
SCALAR_METRICS = ("max_abs_xs", "compensation_pct", "st_min", "st_max", "rh_max",
                  "tire_load_ratio_max", "pl_max_abs", "u_max_abs", "rms_accel",
                  "st_oscillation", "liftoff_intervals_s", "overload_intervals_s",
                  "st_limit_intervals_s")


class SpecError(ValueError):
    """A sweep spec that cannot run; raised before any work starts."""


class Dist(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    dist: Literal["uniform", "normal", "list", "grid"]
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    std: float | None = Field(None, gt=0)
    values: list[float] | None = None

    @model_validator(mode="after")
    def _check(self) -> Dist:
        if self.low is not None and self.high is not None and not self.low < self.high:
            raise ValueError(f"low ({self.low}) must be < high ({self.high})")
        if self.dist == "uniform" and (self.low is None or self.high is None):
            raise ValueError("uniform needs low and high")
        if self.dist == "normal" and (self.mean is None or self.std is None):
            raise ValueError("normal needs mean and std (> 0); low/high truncate it")
        if self.dist == "normal" and self.low is not None and self.high is not None and not (
                self.low <= self.mean <= self.high):
            raise ValueError(f"normal: mean ({self.mean}) outside [low, high]")
        if self.dist in ("list", "grid") and not self.values:
            raise ValueError(f"{self.dist} needs a non-empty values list")
        return self


class SweepSection(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    systems: list[Literal["nac", "annc", "passive"]] = Field(min_length=1)
    cases: list[int] = Field(default_factory=list)
    roads: list[str] = Field(default_factory=list)
    samples: int = Field(1, ge=1, le=10_000_000)
    seed: int = 0
    t_end: float = Field(3.0, gt=0, le=1e4)
    dt_out: float = Field(1e-3, gt=0, le=1.0)
    rtol: float = Field(1e-6, ge=1e-12, le=1e-2)
    chunk_size: int = Field(50, ge=1, le=100_000)

    @model_validator(mode="after")
    def _check(self) -> SweepSection:
        if not self.cases and not self.roads:
            raise ValueError("give at least one of cases = [...] or roads = [...]")
        bad = [c for c in self.cases if c not in (1, 2, 3, 4)]
        if bad:
            raise ValueError(f"cases must be 1-4 (got {bad})")
        return self


class Spec(BaseModel):
    model_config = ConfigDict(extra="forbid")
    sweep: SweepSection
    params: dict[str, Dist] = Field(default_factory=dict)
    base: dict[str, Any] = Field(default_factory=dict)  # fixed overrides for every run


def load_spec(path: str | Path) -> tuple[Spec, str]:
    """Parse and validate a spec; returns it and its canonical hash."""
    path = Path(path)
    raw = read_toml(path, SpecError, "spec")
    if raw.get("sweep", {}).get("samples", 1) == 0:
        raise SpecError(f"{path}: sweep.samples is 0: nothing to run (need >= 1)")
    try:
        spec = Spec.model_validate(raw)
    except ValidationError as err:
        msgs = "; ".join(f"{'.'.join(str(x) for x in e['loc'])}: {e['msg']}"
                         for e in err.errors())
        raise SpecError(f"{path}: {msgs}") from None
    unknown = sorted(set(spec.params) - set(Params.model_fields))
    if unknown:
        raise SpecError(f"{path}: unknown parameter(s) {', '.join(unknown)} (see "
                        "`suspensionlab params`)")
    try:
        make_params(spec.base)
    except ParameterError as exc:
        raise SpecError(f"{path}: [base]: {exc}") from None
    roads = [str((path.parent / r).resolve()) for r in spec.sweep.roads]
    for r in roads:
        if not Path(r).is_file():
            raise SpecError(f"{path}: road file not found: {r}")
    spec.sweep.roads = roads
    canon = json.dumps(spec.model_dump(), sort_keys=True)
    return spec, hashlib.sha256(canon.encode()).hexdigest()[:16]


def draw_variants(spec: Spec) -> list[dict[str, float]]:
    """The parameter variants: ``samples`` random draws crossed with every grid."""
    from scipy.stats import truncnorm

    rng = np.random.default_rng(spec.sweep.seed)
    n = spec.sweep.samples
    random_cols: dict[str, np.ndarray] = {}
    grids: dict[str, list[float]] = {}
    for name in sorted(spec.params):
        d = spec.params[name]
        if d.dist == "uniform":
            random_cols[name] = rng.uniform(d.low, d.high, n)
        elif d.dist == "normal":
            lo = -np.inf if d.low is None else (d.low - d.mean) / d.std
            hi = np.inf if d.high is None else (d.high - d.mean) / d.std
            random_cols[name] = truncnorm.rvs(lo, hi, loc=d.mean, scale=d.std, size=n,
                                              random_state=rng)
        elif d.dist == "list":
            random_cols[name] = np.asarray(d.values)[rng.integers(0, len(d.values), n)]
        else:
            grids[name] = list(d.values)
    out = []
    for i in range(n):
        draw = {k: float(v[i]) for k, v in random_cols.items()}
        for combo in itertools.product(*grids.values()):
            out.append({**draw, **dict(zip(grids.keys(), map(float, combo)))})
    return out


def plan_runs(spec: Spec) -> list[dict[str, Any]]:
    """Every run: system x road x variant, with a stable run_id; validated up front."""
    variants = draw_variants(spec)
    base = make_params(spec.base)
    for i, v in enumerate(variants):
        try:
            make_params(v, base)
        except ParameterError as exc:
            raise SpecError(f"variant {i} ({v}) is not a valid parameter set: {exc}") from None
    roads = [f"case{c}" for c in spec.sweep.cases] + list(spec.sweep.roads)
    runs = []
    rid = 0
    for system in spec.sweep.systems:
        for road in roads:
            for vi, v in enumerate(variants):
                runs.append({"run_id": rid, "system": system, "road": road, "variant": vi,
                             **v})
                rid += 1
    return runs


def chunk_runs(runs: list[dict], size: int) -> list[list[dict]]:
    """Chunks never mix systems or roads (a chunk is one batch call)."""
    chunks: list[list[dict]] = []
    for _, grp in itertools.groupby(runs, key=lambda r: (r["system"], r["road"])):
        grp = list(grp)
        chunks += [grp[i:i + size] for i in range(0, len(grp), size)]
    return chunks


def run_chunk(chunk: list[dict], spec_dump: dict, threads: int | None = None):
    """One Dask task: the batch engine on one chunk; returns its rows as a DataFrame."""
    import pandas as pd

    from .batch import simulate_batch
    from .road import case as road_case
    from .road import from_csv

    s = spec_dump["sweep"]
    road_name = chunk[0]["road"]
    road = (road_case(int(road_name[4:])) if road_name.startswith("case")
            else from_csv(road_name))
    keys = sorted(spec_dump["params"])
    variants = [{k: r[k] for k in keys} for r in chunk]
    df = simulate_batch(chunk[0]["system"], variants, road=road, t_end=s["t_end"],
                        params=make_params(spec_dump.get("base", {})), dt_out=s["dt_out"],
                        rtol=s["rtol"], threads=threads)
    meta = pd.DataFrame([{k: r[k] for k in ("run_id", "system", "road", "variant")}
                         for r in chunk])
    df = pd.concat([meta, df.drop(columns=keys)], axis=1)
    for k in keys:
        df[k] = [r[k] for r in chunk]
    return _flatten(df)


def _flatten(df):
    """Interval lists as JSON strings, so that Parquet round-trips them exactly."""
    for col in df.columns:
        if col.endswith("_intervals") or col == "compensation_pct_windows":
            df[col] = [json.dumps(v) for v in df[col]]
    return df


class Manifest:
    """OUT/manifest.json: the spec hash and the finished chunks; rewritten atomically."""

    def __init__(self, out: Path, spec_hash: str, n_chunks: int):
        self.path = out / "manifest.json"
        if self.path.exists():
            data = json.loads(self.path.read_text())
            if data["spec_hash"] != spec_hash or data["n_chunks"] != n_chunks:
                raise SpecError(f"{out} holds a different sweep (spec hash "
                                f"{data['spec_hash']}); use another --out or remove it")
            self.done = set(data["done"])
        else:
            self.done = set()
        self.spec_hash = spec_hash
        self.n_chunks = n_chunks
        self.save()

    def save(self) -> None:
        atomic_write_text(self.path, json.dumps({"spec_hash": self.spec_hash,
                                                 "n_chunks": self.n_chunks,
                                                 "done": sorted(self.done)}, indent=1))

    def finished(self, i: int, out: Path) -> bool:
        return i in self.done and chunk_path(out, i).is_file()


def chunk_path(out: Path, i: int) -> Path:
    return out / "chunks" / f"chunk-{i:05d}.parquet"


def run_sweep(spec_path: str | Path, out: str | Path, scheduler: str | None = None,
              workers: int = 2, progress=None, client=None) -> dict[str, Any]:
    """Run (or resume) a sweep; returns the summary document.

    scheduler: None for a dask.distributed LocalCluster with ``workers`` worker processes,
    ``"inprocess"`` to run the chunks here one after another (no Dask), or the address of a
    running scheduler (``tcp://host:8786``). ``client`` overrides all of them.
    """
    spec, spec_hash = load_spec(spec_path)
    runs = plan_runs(spec)
    chunks = chunk_runs(runs, spec.sweep.chunk_size)
    out = Path(out)
    (out / "chunks").mkdir(parents=True, exist_ok=True)
    manifest = Manifest(out, spec_hash, len(chunks))
    todo = [i for i in range(len(chunks)) if not manifest.finished(i, out)]
    dump = spec.model_dump()
    if progress:
        progress(f"{len(runs)} runs in {len(chunks)} chunks, {len(chunks) - len(todo)} done",
                 len(chunks), len(chunks) - len(todo))

    def record(i: int, df) -> None:
        atomic_write(chunk_path(out, i), lambda f: df.to_parquet(f, index=False), binary=True)
        manifest.done.add(i)
        manifest.save()
        if progress:
            progress(f"chunk {i + 1}/{len(chunks)}", len(chunks), len(manifest.done))

    if todo and scheduler == "inprocess" and client is None:
        for i in todo:
            record(i, run_chunk(chunks[i], dump))
    elif todo:
        _run_on_dask(chunks, todo, dump, record, scheduler, workers, client)
    return finalise(out, spec, chunks)


def _run_on_dask(chunks, todo, dump, record, scheduler, workers, client) -> None:
    from dask.distributed import Client, LocalCluster, as_completed

    own = None
    if client is None:
        if scheduler:
            client = Client(scheduler)
        else:
            own = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
            client = Client(own)
    try:
        # one Numba thread per single-threaded Dask worker: no oversubscription
        futs = {client.submit(run_chunk, chunks[i], dump, 1, key=f"chunk-{i}", retries=3): i
                for i in todo}
        for fut in as_completed(futs):
            record(futs[fut], fut.result())
    finally:
        if own is not None:
            client.close()
            own.close()


def finalise(out: Path, spec: Spec, chunks) -> dict[str, Any]:
    """Concatenate the chunks into runs.parquet; write the summary and the figures."""
    import pandas as pd

    frames = [pd.read_parquet(chunk_path(out, i)) for i in range(len(chunks))]
    df = pd.concat(frames, ignore_index=True).sort_values("run_id", kind="stable")
    df = df.reset_index(drop=True)
    if df["run_id"].duplicated().any() or len(df) != sum(len(c) for c in chunks):
        raise RuntimeError("sweep table is inconsistent: runs missing or duplicated")
    atomic_write(out / "runs.parquet", lambda f: df.to_parquet(f, index=False), binary=True)
    summary = summarise(df, sorted(spec.params))
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=1, sort_keys=True))
    _summary_md(out, summary)
    _figures(out, df, sorted(spec.params))
    return summary


def summarise(df, param_names: list[str]) -> dict[str, Any]:
    """Quantiles of every metric and the probabilities of liftoff and of reaching a travel
    limit, per system and road."""
    groups = {}
    for (system, road), g in df.groupby(["system", "road"], sort=True):
        ok = g[g["status"] == "ok"]
        q = {}
        for m in SCALAR_METRICS:
            vals = ok[m].astype(float).to_numpy()
            vals = vals[np.isfinite(vals)]
            q[m] = ({f"q{int(p * 100):02d}": float(np.quantile(vals, p)) for p in QUANTILES}
                    | {"mean": float(vals.mean())} if vals.size else {})
        n_ok = len(ok)
        groups[f"{system}/{road}"] = {
            "system": system, "road": road, "runs": int(len(g)), "finished": int(n_ok),
            "p_liftoff": float((ok["liftoff_intervals_s"] > 0).mean()) if n_ok else None,
            "p_travel_limit": float((ok["st_limit_intervals_s"] > 0).mean()) if n_ok else None,
            "p_overload": float((ok["overload_intervals_s"] > 0).mean()) if n_ok else None,
            "quantiles": q,
        }
    return {"parameters": param_names, "groups": groups, "runs": int(len(df))}


def _summary_md(out: Path, s: dict) -> None:
    lines = ["# Sweep summary", "", f"{s['runs']} runs; parameters varied: "
             + (", ".join(s["parameters"]) or "none"), "",
             "| system / road | runs | finished | P(liftoff) | P(travel limit) | "
             "max_abs_xs median (m) | compensation median (%) |", "|---|---|---|---|---|---|---|"]
    for k, g in s["groups"].items():
        med = g["quantiles"].get("max_abs_xs", {}).get("q50", math.nan)
        comp = g["quantiles"].get("compensation_pct", {}).get("q50", math.nan)
        lines.append(f"| {k} | {g['runs']} | {g['finished']} | {g['p_liftoff']} | "
                     f"{g['p_travel_limit']} | {med:.5g} | {comp:.4g} |")
    atomic_write_text(out / "summary.md", "\n".join(lines) + "\n")


def _figures(out: Path, df, params: list[str]) -> None:
    from .figures import plt, save_both

    (out / "figures").mkdir(exist_ok=True)
    ok = df[df["status"] == "ok"]
    for m in ("compensation_pct", "tire_load_ratio_max", "st_min", "liftoff_intervals_s"):
        fig, ax = plt.subplots(figsize=(6, 3.5))
        for (system, road), g in ok.groupby(["system", "road"]):
            ax.hist(g[m].astype(float), bins=30, alpha=0.5, label=f"{system} {road}")
        ax.set_xlabel(m)
        ax.set_ylabel("runs")
        ax.legend(fontsize=8, frameon=False)
        save_both(fig, out / "figures" / f"hist_{m}")
    for p in params:
        fig, ax = plt.subplots(figsize=(6, 3.5))
        for (system, road), g in ok.groupby(["system", "road"]):
            ax.scatter(g[p], g["compensation_pct"].astype(float), s=6, label=f"{system} {road}")
        ax.set_xlabel(p)
        ax.set_ylabel("compensation (%)")
        ax.legend(fontsize=8, frameon=False)
        save_both(fig, out / "figures" / f"scatter_{p}")
