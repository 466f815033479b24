"""Monte Carlo and grid sweeps from a TOML spec, resumable, on Dask.

A spec::

    [sweep]
    systems = ["nac", "passive"]
    cases = [2]                 # and/or roads = ["my_road.csv"] (relative to the spec)
    samples = 200               # Monte Carlo draws (crossed with every grid)
    seed = 1                    # >= 0
    t_end = 3.0                 # s; must reach the end of every road's last event
    dt_out = 1e-3               # s, output grid of the metrics; <= t_end
    rtol = 1e-6
    chunk_size = 50             # variants per Dask task

    [params.ms]                 # one table per varied parameter
    dist = "uniform"            # uniform (low, high) | normal (mean, std; low/high truncate)
    low = 250.0                 # | list (values: drawn at random) | grid (values: crossed)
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

Types are strict: a bool or a string is never a number (``samples = true``, ``seed = "3"``
and ``t_end = true`` are refused), an integer is accepted where a float is expected. Unknown
keys, keys a distribution does not use, a parameter both varied and fixed in ``[base]`` and
repeated systems, cases or roads are refused.

Everything is checked before the first run, and before anything is written: the spec, every
variant as a parameter set, every road CSV (parsed, and its content hashed), ``t_end``
against each road's last event, and the size of the work against these caps:

- at most :data:`MAX_RUNS` runs (systems x roads x samples x grid sizes) and
  :data:`MAX_SIMULATED_S` simulated seconds (runs x t_end) per sweep;
- at most :data:`MAX_CHUNKS` chunks (raise ``chunk_size`` for more runs);
- at most :data:`MAX_TABLE_BYTES` for the variant table and the table of runs in memory;
- at most :data:`MAX_RUN_BYTES` of kept signals per run (``t_end / dt_out`` output samples).

A ``--scheduler`` address is checked and connected to (within :data:`CONNECT_TIMEOUT` s)
before anything is written. A scheduler must be a trusted cluster: Dask deserialises what it
sends.

The variants are drawn once (NumPy's PCG64 from ``seed``, parameters in name order, normal
draws by SciPy's truncated normal) and split into chunks of ``chunk_size``; each chunk is one
Dask task that runs :func:`simulate_batch`. The driver writes every finished chunk atomically
to ``OUT/chunks/`` and records it, with the SHA-256 of the file, in ``OUT/manifest.json``,
which also holds the hash of the spec (including the content of every road CSV). A rerun
with the same spec and ``--out`` resumes:

- a finished chunk that is missing, truncated, edited or swapped with another no longer
  matches its checksum: this is reported in one line and the chunk is recomputed;
- a road CSV changed since the sweep started is refused (runs on two versions of a road are
  never mixed), as is a different spec;
- an empty or unreadable ``manifest.json`` is an error, not rebuilt: it is the only record of
  which sweep the folder holds and of the chunk checksums, so the sweep cannot tell whether
  the chunks are its own; delete the manifest to recompute the sweep there.

The output folder follows the rule of :mod:`suspensionlab.infra.outdir` (the sweep claims it and
records every file it writes; other files are kept). The final table ``OUT/runs.parquet`` has
one row per run (``run_id`` unique), sorted by run_id; ``summary.json``, ``summary.md`` and
``figures/`` are derived from it.
"""

from __future__ import annotations

import hashlib
import io
import itertools
import json
import math
import re
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationError, model_validator

from ..controllers.registry import require_available, run_registered, snapshot
from ..figures.run import plt, save_both
from ..infra import checks, outdir
from ..infra.checks import SpecError, check_work_size, did_you_mean
from ..infra.cluster import local_cluster
from ..infra.outdir import atomic_write, atomic_write_text
from ..infra.parallel import check_scheduler, check_workers, connect, pool_size
from ..infra.version import provenance, provenance_line
from ..model.gains import GainError, owner_of, qualify, running
from ..model.params import ParameterError, Params, is_parameter, make_params, read_toml
from ..road.profile import Road, from_csv
from ..road.profile import case as road_case
from ..sim.batch import bytes_per_run, simulate_batch
from ..sim.checks import check_numbers
from ..sim.systems import system_names

QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)
SCALAR_METRICS = ("max_abs_xs", "compensation_pct", "st_min", "st_max", "rh_max",
                  "tire_load_ratio_max", "pl_max_abs", "u_max_abs", "rms_accel",
                  "st_oscillation", "liftoff_intervals_s", "overload_intervals_s",
                  "st_limit_intervals_s")

MAX_RUNS = checks.MAX_RUNS
"""Runs per sweep (about 14 core-hours of 3-s NAC runs at 50 ms each; the shared rule,
:func:`suspensionlab.infra.checks.check_work_size`)."""
MAX_SIMULATED_S = checks.MAX_SIMULATED_S
"""Simulated seconds per sweep (runs x t_end)."""
MAX_CHUNKS = 2_000
"""Chunks per sweep: the manifest is rewritten after each one."""
MAX_TABLE_BYTES = 2 * 2**30
"""Driver memory for the variant table and the table of runs."""
MAX_RUN_BYTES = 256 * 2**20
"""Signals one run keeps on its output grid."""
MAX_SPEC_BYTES = 8 * 2**20
MAX_ROAD_BYTES = 64 * 2**20

_ROW_BYTES = 1024  # one row of the runs table in pandas: ~25 metrics, 4 JSON interval lists
_MSG_CAP = 600  # characters of a message that echo the user's input


class ManifestError(SpecError):
    """``OUT/manifest.json`` that is unreadable or belongs to another sweep."""


class SweepFailed(RuntimeError):
    """A chunk failed on the cluster; the finished chunks are kept (rerun to resume)."""


class SweepWarning(UserWarning):
    """Something the sweep repaired, e.g. a damaged chunk it recomputed."""


def _cut(text: str, n: int = _MSG_CAP) -> str:
    """One line of at most n characters."""
    text = " ".join(str(text).split())
    return text if len(text) <= n else text[:n - 3] + "..."


_KEYS = {"uniform": {"low", "high"}, "normal": {"mean", "std", "low", "high"},
         "list": {"values"}, "grid": {"values"}}


class Dist(BaseModel):
    """The distribution of one varied parameter.

    Parameters
    ----------
    dist : {"uniform", "normal", "list", "grid"}
        The distribution: uniform on [low, high]; normal (mean, std), truncated to [low, high]
        when given; a random draw from ``values``; or every one of ``values``, crossed with the
        other grids.
    low, high : float, optional
        Bounds, in the parameter's unit (:class:`~suspensionlab.model.params.Params`).
    mean, std : float, optional
        Of the normal distribution, same unit; std > 0.
    values : list of float, optional
        Of a list or a grid, same unit.
    """

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)
    dist: Literal["uniform", "normal", "list", "grid"]
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    std: float | None = Field(None, gt=0)
    values: list[float] | None = Field(None, max_length=MAX_RUNS)

    @model_validator(mode="after")
    def _check(self) -> Dist:
        unused = sorted(self.model_fields_set - _KEYS[self.dist] - {"dist"})
        if unused:
            raise ValueError(f"{self.dist} does not use {', '.join(unused)} (it takes "
                             f"{', '.join(sorted(_KEYS[self.dist]))})")
        if self.low is not None and self.high is not None:
            if not self.low < self.high:
                raise ValueError(f"low ({self.low}) must be < high ({self.high})")
            if not math.isfinite(self.high - self.low):
                raise ValueError(f"high - low overflows ({self.low} .. {self.high})")
        if self.dist == "uniform" and (self.low is None or self.high is None):
            raise ValueError("uniform needs low and high")
        if self.dist == "normal" and (self.mean is None or self.std is None):
            raise ValueError("normal needs mean and std (> 0); low/high truncate it")
        if self.dist == "normal" and not (
                (self.low is None or self.low <= self.mean)
                and (self.high is None or self.mean <= self.high)):
            raise ValueError(f"normal: mean ({self.mean}) outside [low, high]")
        if self.dist in ("list", "grid") and not self.values:
            raise ValueError(f"{self.dist} needs a non-empty values list")
        if self.dist == "grid" and len(set(self.values)) != len(self.values):
            raise ValueError("grid values repeat (each would be run twice)")
        return self


class SweepSection(BaseModel):
    """The ``[sweep]`` table.

    Parameters
    ----------
    systems : list of str
        The systems, at least one: passive and any registered controller.
    cases : list of int
        The paper's Cases (1-4).
    roads : list of str
        Road CSV files, relative to the spec.
    samples : int
        Monte Carlo draws (crossed with every grid), >= 1.
    seed : int
        Seed of the draws, >= 0.
    t_end : float
        Final time of every run, s, in (0, 1e4].
    dt_out : float
        Output grid spacing, s, in (0, 1].
    rtol : float
        Relative tolerance, in [1e-12, 1e-2].
    chunk_size : int
        Variants per Dask task, in [1, 100000].
    """

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)
    #: any registered system (passive, the built-in controllers, a user's)
    systems: list[str] = Field(min_length=1)
    cases: list[int] = Field(default_factory=list)
    roads: list[str] = Field(default_factory=list)
    samples: int = Field(1, ge=1)  # bounded with the other sizes by _check_size
    seed: int = Field(0, ge=0)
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
        known = system_names()
        bad = [s for s in self.systems if s not in known]
        if bad:
            raise ValueError(f"systems: unknown system {bad[0]!r}"
                             f"{did_you_mean(bad[0], known)}; registered: {', '.join(known)}")
        require_available(self.systems)  # a missing optional extra: refused before any run
        for name in ("systems", "cases", "roads"):
            items = getattr(self, name)
            if len(set(items)) != len(items):
                raise ValueError(f"{name} repeat an entry ({items}): each would be run twice")
        if self.dt_out > self.t_end:
            raise ValueError(f"dt_out ({self.dt_out}) must not exceed t_end ({self.t_end})")
        return self


class Spec(BaseModel):
    """A validated sweep spec (see the module docstring).

    Parameters
    ----------
    sweep : SweepSection
        The ``[sweep]`` table.
    params : dict of str to Dist
        The varied parameters (``[params.NAME]`` tables).
    base : dict
        Fixed overrides for every run (``[base]``).
    """

    model_config = ConfigDict(extra="forbid", strict=True)
    sweep: SweepSection
    params: dict[str, Dist] = Field(default_factory=dict)
    base: dict[str, Any] = Field(default_factory=dict)  # fixed overrides for every run
    # the parsed roads and the SHA-256 of each CSV's content, filled by load_spec
    _roads: dict[str, Road] = PrivateAttr(default_factory=dict)
    _road_sha: dict[str, str] = PrivateAttr(default_factory=dict)


def _format_errors(err: ValidationError) -> str:
    errs = err.errors()
    parts = []
    for e in errs[:4]:
        loc = ".".join(str(x) for x in e["loc"]) or "(spec)"
        msg = e["msg"].removeprefix("Value error, ")
        if e["type"] == "extra_forbidden":
            msg = "unknown key"
        if "input" in e and e["type"] not in ("missing", "value_error"):
            msg += f" (got {_cut(repr(e['input']), 60)})"
        parts.append(f"{loc}: {msg}")
    if len(errs) > 4:
        parts.append(f"and {len(errs) - 4} more")
    return "; ".join(parts)


def _read_spec(path: Path) -> dict[str, Any]:
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise SpecError(f"spec not found: {path}") from None
    except OSError as exc:
        raise SpecError(f"{path}: cannot read the spec ({exc.strerror})") from None
    if path.is_dir():
        raise SpecError(f"{path}: is a folder, not a spec file")
    if size > MAX_SPEC_BYTES:
        raise SpecError(f"{path}: the spec is {size} bytes; a spec is at most "
                        f"{MAX_SPEC_BYTES} bytes")
    try:
        return read_toml(path, SpecError, "spec")
    except UnicodeDecodeError:
        raise SpecError(f"{path}: not a UTF-8 text file") from None
    except RecursionError:
        raise SpecError(f"{path}: nested too deeply to be a spec") from None
    except OSError as exc:
        raise SpecError(f"{path}: cannot read the spec ({exc.strerror or exc})") from None


def _read_road(spec_path: Path, given: str) -> tuple[str, Road, str]:
    """A road CSV named by the spec: its absolute path, the parsed road and its SHA-256."""

    p = (spec_path.parent / given).resolve()
    if not p.is_file():
        raise SpecError(f"{spec_path}: sweep.roads: road file not found: {p}")
    size = p.stat().st_size
    if size > MAX_ROAD_BYTES:
        raise SpecError(f"{spec_path}: sweep.roads: {p} is {size} bytes; at most "
                        f"{MAX_ROAD_BYTES}")
    try:
        data = p.read_bytes()
        road = from_csv(p)
    except (ValueError, OSError, UnicodeError) as exc:
        why = str(exc) if str(p) in str(exc) else f"{p}: {exc}"
        raise SpecError(_cut(f"{spec_path}: sweep.roads: {why}")) from None
    # a file edited between the two reads would be parsed and hashed differently
    if p.read_bytes() != data:
        raise SpecError(f"{spec_path}: sweep.roads: {p} changed while it was being read")
    return str(p), road, hashlib.sha256(data).hexdigest()


def last_event(road: Road) -> float:
    """The time after which the road no longer changes (0 for a flat road).

    The end of the last window, of the last sine segment that ends (a sinusoid without an
    end is ignored), or of the last table interval over which the profile changes.

    Parameters
    ----------
    road : Road
        The road.
    """
    ends = [0.0]
    if road.windows.size:
        ends.append(float(road.windows[:, 1].max()))
    ends += [float(t1) for t1 in road.sines[:, 1] if t1 < 1e8] if road.sines.size else []
    if road.table_t.size > 1:
        xr = road(road.table_t)[0]
        moving = np.flatnonzero(xr != xr[-1])
        if moving.size:
            ends.append(float(road.table_t[min(moving[-1] + 1, road.table_t.size - 1)]))
    return max(ends)


def load_spec(path: str | Path) -> tuple[Spec, str]:
    """Parse and validate a spec, its roads and its size; returns it and its hash.

    The hash (SHA-256, hex) covers the validated spec and the content of every road CSV.

    Parameters
    ----------
    path : str or Path
        The TOML spec.

    Raises
    ------
    SpecError
        Anything that stops the sweep from running, in one line naming the key or file.
    """

    path = Path(path)
    raw = _read_spec(path)
    sweep_raw = raw.get("sweep")
    if isinstance(sweep_raw, dict) and type(sweep_raw.get("samples")) is int and \
            sweep_raw["samples"] == 0:
        raise SpecError(f"{path}: sweep.samples is 0: nothing to run (need >= 1)")
    try:
        spec = Spec.model_validate(raw)
    except ValidationError as err:
        raise SpecError(_cut(f"{path}: {_format_errors(err)}")) from None
    s = spec.sweep
    unknown = sorted(k for k in spec.params if not is_parameter(k))
    if unknown:
        raise SpecError(_cut(f"{path}: unknown parameter(s) {', '.join(unknown)} in "
                             "[params] (see `suspensionlab params`)"))
    if s.samples > 1 and not any(d.dist != "grid" for d in spec.params.values()):
        raise SpecError(f"{path}: sweep.samples = {s.samples}, but no parameter has a random "
                        "distribution (uniform, normal, list): the draws would be identical "
                        "runs; set samples = 1")
    both = sorted(set(spec.params) & set(spec.base))
    if both:
        raise SpecError(f"{path}: {', '.join(both)} both varied in [params] and fixed in "
                        "[base]; keep one")
    try:
        make_params(spec.base)
    except ParameterError as exc:
        raise SpecError(_cut(f"{path}: [base]: {exc}")) from None
    try:
        check_numbers(s.t_end, s.dt_out, s.rtol, 1e-2, 1e-4)
    except ValueError as exc:
        raise SpecError(_cut(f"{path}: sweep: {exc}")) from None
    _check_size(spec, path)

    roads: dict[str, Road] = {f"case{c}": road_case(c) for c in s.cases}
    road_sha: dict[str, str] = {}
    resolved = []
    for given in s.roads:
        name, road, sha = _read_road(path, given)
        if name in roads:
            raise SpecError(f"{path}: sweep.roads names {name} twice")
        roads[name], road_sha[name] = road, sha
        resolved.append(name)
    s.roads = resolved
    for name, road in roads.items():
        t_last = last_event(road)
        if s.t_end < t_last:
            raise SpecError(f"{path}: sweep.t_end = {s.t_end:g} s ends before the last event "
                            f"of road {name} at {t_last:g} s; need t_end >= {t_last:g} s")
        try:
            road.check_t_end(s.t_end)  # and a table must cover the run
        except ValueError as exc:
            raise SpecError(f"{path}: sweep.t_end: {exc}") from None
    spec._roads, spec._road_sha = roads, road_sha
    return spec, _hashes(spec)[0]


def _hashes(spec: Spec) -> tuple[str, str]:
    """The full hash (spec and road contents) and the hash of the spec alone."""
    core = json.dumps(spec.model_dump(), sort_keys=True, default=str)
    full = json.dumps({"spec": json.loads(core), "road_sha256": spec._road_sha},
                      sort_keys=True)
    return hashlib.sha256(full.encode()).hexdigest(), hashlib.sha256(core.encode()).hexdigest()


def _fmt_bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}"
        n /= 1024
    raise AssertionError  # unreachable


def _n(k: int, what: str) -> str:
    return f"{k} {what}{'' if k == 1 else 's'}"


def _check_size(spec: Spec, path: Path) -> None:
    """Refuse, before drawing anything, a sweep too large to finish, with its numbers."""

    s = spec.sweep
    grids = {k: len(d.values) for k, d in sorted(spec.params.items()) if d.dist == "grid"}
    n_var = s.samples * math.prod(grids.values())
    n_roads = len(s.cases) + len(s.roads)
    n_runs = len(s.systems) * n_roads * n_var
    how = (f"sweep.samples = {s.samples}"
           + "".join(f" x {n} values of params.{k}" for k, n in grids.items())
           + f" x {_n(len(s.systems), 'system')} x {_n(n_roads, 'road')} = {n_runs:.4g} runs")
    check_work_size(f"{path}: {how}", n_runs, n_runs * s.t_end, "sweep",
                    each=f" of sweep.t_end = {s.t_end:g} s")
    groups = len(s.systems) * n_roads  # a chunk never mixes systems or roads
    if groups > MAX_CHUNKS:
        raise SpecError(f"{path}: {_n(len(s.systems), 'system')} x {_n(n_roads, 'road')} = "
                        f"{groups} chunks at least: at most {MAX_CHUNKS}")
    n_chunks = groups * math.ceil(n_var / s.chunk_size)
    if n_chunks > MAX_CHUNKS:
        need = math.ceil(n_var / (MAX_CHUNKS // groups))
        raise SpecError(f"{path}: {how} in chunks of sweep.chunk_size = {s.chunk_size} = "
                        f"{n_chunks} chunks: at most {MAX_CHUNKS}; set chunk_size >= {need}")
    table = n_var * max(1, len(spec.params)) * 8 + n_runs * (_ROW_BYTES + 8 * len(spec.params))
    if table > MAX_TABLE_BYTES:
        raise SpecError(f"{path}: {how}: the tables of variants and runs need about "
                        f"{_fmt_bytes(table)}, over the {_fmt_bytes(MAX_TABLE_BYTES)} limit")
    n_out = int(round(s.t_end / s.dt_out)) + 1
    per_run = max(bytes_per_run(sy, n_out) for sy in s.systems)
    if per_run > MAX_RUN_BYTES:
        raise SpecError(f"{path}: sweep.t_end / sweep.dt_out = {n_out} output samples per "
                        f"run need {_fmt_bytes(per_run)} of signals, over the "
                        f"{_fmt_bytes(MAX_RUN_BYTES)} limit per run; raise dt_out or "
                        "lower t_end")


def _variant_table(spec: Spec) -> tuple[list[str], np.ndarray]:
    """The varied names (sorted) and the variants, one row each: ``samples`` random draws,
    each crossed with every grid combination (grids vary fastest)."""
    from scipy.stats import truncnorm

    rng = np.random.default_rng(spec.sweep.seed)
    n = spec.sweep.samples
    names = sorted(spec.params)
    grids = {k: spec.params[k].values for k in names if spec.params[k].dist == "grid"}
    combos = np.array(list(itertools.product(*grids.values())), dtype=float)
    n_combo = combos.shape[0]
    table = np.empty((n * n_combo, len(names)))
    for j, name in enumerate(names):
        d = spec.params[name]
        if d.dist == "grid":
            table[:, j] = np.tile(combos[:, list(grids).index(name)], n)
            continue
        if d.dist == "uniform":
            col = rng.uniform(d.low, d.high, n)
        elif d.dist == "normal":
            lo = -np.inf if d.low is None else (d.low - d.mean) / d.std
            hi = np.inf if d.high is None else (d.high - d.mean) / d.std
            col = truncnorm.rvs(lo, hi, loc=d.mean, scale=d.std, size=n, random_state=rng)
        else:
            col = np.asarray(d.values)[rng.integers(0, len(d.values), n)]
        table[:, j] = np.repeat(col, n_combo)
    return names, table


def draw_variants(spec: Spec) -> list[dict[str, float]]:
    """The parameter variants: ``samples`` random draws crossed with every grid.

    Parameters
    ----------
    spec : Spec
        The validated spec.
    """
    names, table = _variant_table(spec)
    return [dict(zip(names, map(float, row))) for row in table]


@dataclass(frozen=True, eq=False)
class Plan:
    """Every run of a sweep, compactly: run_id = (system x road) group * n_variants +
    variant, and chunks of ``chunk_size`` variants that never mix systems or roads.

    Parameters
    ----------
    systems : tuple of str
        The systems, in the spec's order.
    roads : tuple of str
        The roads' names.
    names : tuple of str
        The varied parameters, in name order.
    variants : ndarray, shape (n_variants, len(names))
        Every variant's values.
    chunk_size : int
        Variants per chunk.
    """

    systems: tuple[str, ...]
    roads: tuple[str, ...]
    names: tuple[str, ...]
    variants: np.ndarray
    chunk_size: int

    @property
    def n_variants(self) -> int:
        return int(self.variants.shape[0])

    @property
    def n_runs(self) -> int:
        return len(self.systems) * len(self.roads) * self.n_variants

    @property
    def chunks(self) -> list[tuple[int, int, int, int]]:
        """(system index, road index, first variant, end variant) of every chunk."""
        out = []
        for si, ri in itertools.product(range(len(self.systems)), range(len(self.roads))):
            out += [(si, ri, v0, min(v0 + self.chunk_size, self.n_variants))
                    for v0 in range(0, self.n_variants, self.chunk_size)]
        return out

    def run_ids(self, chunk: tuple[int, int, int, int]) -> range:
        """The run_ids of one chunk.

        Parameters
        ----------
        chunk : tuple of 4 int
            (system index, road index, first variant, end variant) of :attr:`chunks`.
        """
        si, ri, v0, v1 = chunk
        g = (si * len(self.roads) + ri) * self.n_variants
        return range(g + v0, g + v1)

    def runs(self, chunk: tuple[int, int, int, int]) -> list[dict[str, Any]]:
        """The runs of one chunk: run_id, system, road, variant and the variant's values.

        Parameters
        ----------
        chunk : tuple of 4 int
            (system index, road index, first variant, end variant) of :attr:`chunks`.
        """
        si, ri, v0, v1 = chunk
        return [{"run_id": rid, "system": self.systems[si], "road": self.roads[ri],
                 "variant": vi, **dict(zip(self.names, map(float, self.variants[vi])))}
                for rid, vi in zip(self.run_ids(chunk), range(v0, v1))]


def make_plan(spec: Spec) -> Plan:
    """Draw and validate every variant (the error names the variant and the field).

    Parameters
    ----------
    spec : Spec
        The validated spec.
    """
    names, table = _variant_table(spec)
    base = make_params(spec.base)
    base_dump = base.model_dump()
    # each distinct variant once (a grid-only sweep repeats its rows), in order
    _, first = np.unique(table, axis=0, return_index=True) if names else ([], [0])
    for i in sorted(first):
        v = dict(zip(names, map(float, table[i])))
        try:
            if all(k in base_dump for k in v):  # the fast path: fields of Params only
                Params.model_validate({**base_dump, **v})
            else:  # a controller's own gains are resolved by name
                make_params(v, base)
        except (ValidationError, ParameterError):
            try:
                make_params(v, base)  # for its message
                msg = "invalid"
            except ParameterError as exc:
                msg = str(exc)
            raise SpecError(_cut(f"variant {i} ({v}) is not a valid parameter set: "
                                 f"{msg}")) from None
    roads = [f"case{c}" for c in spec.sweep.cases] + list(spec.sweep.roads)
    return Plan(tuple(spec.sweep.systems), tuple(roads), tuple(names), table,
                spec.sweep.chunk_size)


def plan_runs(spec: Spec) -> list[dict[str, Any]]:
    """Every run: system x road x variant, with a stable run_id; validated up front.

    Parameters
    ----------
    spec : Spec
        The validated spec.
    """
    plan = make_plan(spec)
    return [r for c in plan.chunks for r in plan.runs(c)]


def chunk_runs(runs: list[dict], size: int) -> list[list[dict]]:
    """Chunks never mix systems or roads (a chunk is one batch call).

    Parameters
    ----------
    runs : list of dict
        The runs, grouped by system and road (:func:`plan_runs`).
    size : int
        Most runs per chunk.
    """
    chunks: list[list[dict]] = []
    for _, grp in itertools.groupby(runs, key=lambda r: (r["system"], r["road"])):
        grp = list(grp)
        chunks += [grp[i:i + size] for i in range(0, len(grp), size)]
    return chunks


def run_chunk(chunk: list[dict], road: Road, settings: dict[str, Any],
              threads: int | None = None):
    """One Dask task: the batch engine on one chunk; returns its rows as a DataFrame.

    The road travels with the task (not its path), so every chunk runs the road that was
    hashed, even if the file changes during the sweep.

    Parameters
    ----------
    chunk : list of dict
        The chunk's runs (one system, one road).
    road : Road
        Their road.
    settings : dict
        ``names`` (the varied parameters), ``base`` (fixed overrides), ``t_end``, ``dt_out``,
        ``rtol``.
    threads : int, optional
        Numba threads (default: all cores).
    """
    import pandas as pd


    keys = list(settings["names"])
    system = chunk[0]["system"]
    # a gain applies to its own controller only: the other systems run without it (the
    # table still records the variant)
    mine = [k for k in keys if _applies(k, system)]
    variants = [{k: r[k] for k in mine} for r in chunk]
    base = {k: v for k, v in settings["base"].items() if _applies(k, system)}
    df = simulate_batch(system, variants, road=road, t_end=settings["t_end"],
                        params=make_params(base), dt_out=settings["dt_out"],
                        rtol=settings["rtol"], threads=threads)
    meta = pd.DataFrame([{k: r[k] for k in ("run_id", "system", "road", "variant")}
                         for r in chunk])
    df = pd.concat([meta, df.drop(columns=mine)], axis=1)
    for k in keys:
        df[k] = [r[k] for r in chunk]
    return _flatten(df)


def _applies(name: str, system: str) -> bool:
    """Whether parameter ``name`` of a sweep applies to ``system``: every plant parameter
    does; a controller's gain, to that controller only."""
    if name in Params.model_fields:
        return True
    try:
        with running(system):
            q = qualify(name)
    except GainError:  # a bare name several other controllers have
        return False
    return q is not None and owner_of(q) == system


def _flatten(df):
    """Interval lists as JSON strings, so that Parquet round-trips them exactly."""
    for col in df.columns:
        if col.endswith("_intervals") or col == "compensation_pct_windows":
            df[col] = [json.dumps(v) for v in df[col]]
    return df


def chunk_path(out: Path, i: int) -> Path:
    """The file of chunk ``i``: ``OUT/chunks/chunk-NNNNN.parquet``.

    Parameters
    ----------
    out : Path
        The output folder.
    i : int
        The chunk's index.
    """
    return out / "chunks" / f"chunk-{i:05d}.parquet"


def _sha256(path: Path) -> str | None:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return None


class Manifest:
    """OUT/manifest.json: the spec hash, the road hashes, the finished chunks and the
    SHA-256 of each chunk file; rewritten atomically after every chunk.

    Parameters
    ----------
    out : Path
        The output folder.
    spec : Spec
        The validated spec.
    n_chunks : int
        The number of chunks of the sweep.
    """

    FORMAT = 2

    def __init__(self, out: Path, spec: Spec, n_chunks: int):
        self.out = out
        self.path = out / "manifest.json"
        self.spec_hash, self.core_hash = _hashes(spec)
        self.roads = dict(spec._road_sha)
        self.n_chunks = n_chunks
        self.sha: dict[int, str] = {}
        if self.path.exists():
            self.sha = self._load()

    def _load(self) -> dict[int, str]:
        where = f"{self.path} is unreadable"
        how = ("it is the only record of which sweep this folder holds and of its chunk "
               "checksums, so the chunks cannot be trusted; delete it to recompute the "
               "sweep here, or use another --out")
        try:
            raw = self.path.read_bytes()
            data = json.loads(raw)
        except (OSError, ValueError, RecursionError) as exc:
            why = "empty" if self.path.is_file() and not self.path.stat().st_size else \
                f"not JSON: {_cut(exc, 80)}"
            raise ManifestError(f"{where} ({why}): {how}") from None
        try:
            if not isinstance(data, dict):
                raise ValueError(f"a JSON {type(data).__name__}, not an object")
            if "format" not in data and "spec_hash" in data:
                raise ValueError("written by an older suspensionlab, without chunk checksums")
            if data.get("format") != self.FORMAT:
                raise ValueError(f"format {_cut(repr(data.get('format')), 20)}, "
                                 f"not {self.FORMAT}")
            spec_hash, core_hash = str(data["spec_hash"]), str(data["core_hash"])
            n_chunks, roads = data["n_chunks"], dict(data["roads"])
            sha = {int(k): str(v) for k, v in dict(data["sha256"]).items()}
            done = {int(i) for i in data["done"]}
        except KeyError as exc:
            raise ManifestError(f"{where} (no key {exc}): {how}") from None
        except (AttributeError, TypeError, ValueError) as exc:
            raise ManifestError(f"{where} ({_cut(exc, 80)}): {how}") from None
        if spec_hash != self.spec_hash or n_chunks != self.n_chunks:
            changed = sorted(r for r in set(roads) | set(self.roads)
                             if roads.get(r) != self.roads.get(r))
            if core_hash == self.core_hash and changed:
                r = changed[0]
                raise ManifestError(
                    f"road file {r} changed since the sweep in {self.out} started (sha256 "
                    f"{str(roads.get(r))[:12]} then, {str(self.roads.get(r))[:12]} now): "
                    "runs on two versions of a road are never mixed; restore the file or "
                    "use another --out")
            raise ManifestError(f"{self.out} holds a different sweep (spec hash "
                                f"{spec_hash[:16]}, this spec {self.spec_hash[:16]}); use "
                                "another --out or delete its manifest.json")
        return {i: h for i, h in sha.items() if i in done and 0 <= i < self.n_chunks}

    @property
    def done(self) -> list[int]:
        return sorted(self.sha)

    def save(self) -> None:
        atomic_write_text(self.path, json.dumps({
            "format": self.FORMAT, "spec_hash": self.spec_hash, "core_hash": self.core_hash,
            "n_chunks": self.n_chunks, "roads": self.roads, "done": self.done,
            "sha256": {str(i): h for i, h in sorted(self.sha.items())}}, indent=1))

    def verify(self) -> list[str]:
        """Drop every finished chunk whose file is missing or no longer matches its
        checksum (truncated, edited, swapped); returns what was wrong with each."""
        bad = []
        for i in self.done:
            p = chunk_path(self.out, i)
            if not p.is_file():
                bad.append(f"{p.name} missing")
            elif (h := _sha256(p)) is None:
                bad.append(f"{p.name} cannot be read")
            elif h != self.sha[i]:
                bad.append(f"{p.name} does not match its checksum (truncated, edited or "
                           "swapped)")
            else:
                continue
            del self.sha[i]
        return bad


def run_sweep(spec_path: str | Path, out: str | Path, scheduler: str | None = None,
              workers: int = 2, progress: Callable[[str, int, int], None] | None = None,
              client=None, notify: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run (or resume) a sweep; returns the summary document.

    Parameters
    ----------
    spec_path : str or Path
        The TOML spec (see the module docstring).
    out : str or Path
        The output folder (claimed with :func:`suspensionlab.infra.outdir.claim`).
    scheduler : str, optional
        None for a dask.distributed LocalCluster with ``workers`` worker processes,
        ``"inprocess"`` to run the chunks here one after another (no Dask), or the address
        of a running, trusted scheduler (``tcp://host:8786``). ``client`` overrides them.
    workers : int
        Worker processes of the LocalCluster (``scheduler=None`` only).
    progress : callable, optional
        Called with (message, chunks in all, chunks done).
    client : dask.distributed.Client, optional
        A client to run the chunks with, instead of ``scheduler`` (not closed here).
    notify : callable, optional
        Called with a one-line message about something repaired (a damaged chunk
        recomputed); default: a :class:`SweepWarning`.

    Raises
    ------
    SpecError
        (and its SchedulerError, ManifestError) before any work starts: nothing is written.
    suspensionlab.infra.outdir.OutputDirError
        ``out`` cannot be used.
    SweepFailed
        A chunk failed on the cluster; the finished chunks are kept.
    """

    if notify is None:
        def notify(msg: str) -> None:
            warnings.warn(msg, SweepWarning, stacklevel=3)

    if client is None:
        check_scheduler(scheduler)
        try:
            workers = check_workers(workers)
        except ValueError as exc:
            raise SpecError(str(exc)) from None
    spec, _ = load_spec(spec_path)
    plan = make_plan(spec)
    own_client = None
    if client is None and scheduler not in (None, "inprocess"):
        client = own_client = connect(scheduler)
    try:
        with outdir.command_output(out, "sweep") as out:  # one sweep per folder at a time
            return _sweep_into(out, spec, plan, scheduler, workers, progress, client, notify)
    finally:
        if own_client is not None:
            own_client.close()


def _sweep_into(out: Path, spec: Spec, plan: Plan, scheduler, workers, progress, client,
                notify) -> dict[str, Any]:
    chunks = plan.chunks
    # a file the user put where the sweep would write is never overwritten
    outdir.check_free(out, _output_names(len(chunks), plan.names))
    manifest = Manifest(out, spec, len(chunks))
    bad = manifest.verify()
    (out / "chunks").mkdir(exist_ok=True)
    outdir.record(out, ["manifest.json"])
    manifest.save()
    if bad:
        notify(_cut(f"recomputing {len(bad)} damaged chunk(s) in {out}: "
                    + "; ".join(bad), 400))
    done = set(manifest.done)
    todo = [i for i in range(len(chunks)) if i not in done]
    settings = {"names": list(plan.names), "base": spec.base, "t_end": spec.sweep.t_end,
                "dt_out": spec.sweep.dt_out, "rtol": spec.sweep.rtol}
    if progress:
        progress(f"{plan.n_runs} runs in {len(chunks)} chunks, {len(done)} done",
                 len(chunks), len(done))

    def task(i: int) -> tuple[list[dict], Road, dict]:
        c = chunks[i]
        return plan.runs(c), spec._roads[plan.roads[c[1]]], settings

    def record(i: int, df) -> None:
        ids = df["run_id"].tolist()
        if ids != list(plan.run_ids(chunks[i])):
            raise SweepFailed(f"chunk {i} came back with the runs of another chunk")
        buf = io.BytesIO()
        df.to_parquet(buf, index=False)
        data = buf.getvalue()
        p = chunk_path(out, i)
        outdir.record(out, [p.relative_to(out).as_posix()])
        atomic_write(p, lambda f: f.write(data), binary=True)
        manifest.sha[i] = hashlib.sha256(data).hexdigest()
        manifest.save()
        if progress:
            progress(f"chunk {i + 1}/{len(chunks)}", len(chunks), len(manifest.sha))

    try:
        if todo and scheduler == "inprocess" and client is None:
            for i in todo:
                record(i, run_chunk(*task(i)))
        elif todo:
            # keys unique to this sweep: a client shared by two sweeps must not hand
            # one sweep's chunk 3 to the other
            _run_on_dask(todo, task, record, workers, client,
                         f"sweep-{manifest.spec_hash[:16]}-chunk")
        return finalise(out, spec, plan, manifest)
    except OSError as exc:  # a full disk, a chunk path made a folder, ...
        name = getattr(exc, "filename2", None) or exc.filename  # os.replace: the target
        where = f": {name}" if name else ""
        raise SweepFailed(f"stopped by {type(exc).__name__} ({_cut(exc.strerror or exc, 200)}"
                          f"{where}); the finished chunks are kept, rerun to resume") \
            from None


def _run_on_dask(todo, task, record, workers, client, prefix: str = "chunk") -> None:
    from dask.distributed import Client, as_completed

    own = None
    futs: dict = {}
    if client is None:

        # no dashboard and no HTTP routes: only the Dask comms listen, on 127.0.0.1
        own = local_cluster(pool_size(workers, len(todo)))  # never more workers than chunks
        client = Client(own, set_as_default=False)
    try:
        # one Numba thread per single-threaded Dask worker: no oversubscription
        snap = snapshot()  # controllers registered outside the package travel with the work
        futs = {client.submit(run_registered, snap, run_chunk, *task(i), 1,
                              key=f"{prefix}-{i}", retries=3): i
                for i in todo}
        for fut in as_completed(futs, loop=client.loop):
            i = futs[fut]
            try:
                df = fut.result()
            except Exception as exc:  # noqa: BLE001 - reported with the chunk, then stop
                for f in futs:
                    f.cancel()
                raise SweepFailed(f"chunk {i} failed on the cluster ({type(exc).__name__}: "
                                  f"{_cut(exc, 200)}); the finished chunks are kept, rerun "
                                  "to resume") from exc
            record(i, df)
    except KeyboardInterrupt:
        if own is not None:  # stop the workers now (they ignore Ctrl-C), without a word
            # (no cancel first: a worker logs a warning for each task cancelled under it)
            own.abort()
            client.close()
            own = None
        raise
    finally:
        if own is not None:
            client.close()
            own.close()


def _figure_stems(params) -> list[str]:
    return [f"hist_{m}" for m in METRIC_LABELS] + [f"scatter_{p}" for p in params]


def _output_names(n_chunks: int, params) -> list[str]:
    """Every file a sweep writes, relative to its output folder."""
    return (["manifest.json", "runs.parquet", "summary.json", "summary.md"]
            + [chunk_path(Path(), i).as_posix() for i in range(n_chunks)]
            + [f"figures/{n}.{ext}" for n in _figure_stems(params) for ext in ("png", "svg")])


def finalise(out: Path, spec: Spec, plan: Plan, manifest: Manifest) -> dict[str, Any]:
    """Concatenate the chunks (checked against their checksums and run_ids) into
    runs.parquet; write the summary and the figures.

    Parameters
    ----------
    out : Path
        The output folder.
    spec : Spec
        The validated spec.
    plan : Plan
        Its plan.
    manifest : Manifest
        The finished chunks and their checksums.
    """
    import pandas as pd


    frames = []
    for i, c in enumerate(plan.chunks):
        p = chunk_path(out, i)
        try:
            data = p.read_bytes()
        except OSError as exc:
            raise SweepFailed(f"{p} cannot be read ({exc.strerror}); rerun to recompute "
                              "it") from None
        if hashlib.sha256(data).hexdigest() != manifest.sha.get(i):
            raise SweepFailed(f"{p} changed during the sweep; rerun to recompute it")
        df = pd.read_parquet(io.BytesIO(data))
        if df["run_id"].tolist() != list(plan.run_ids(c)):
            raise SweepFailed(f"{p} holds the wrong runs; rerun to recompute it")
        frames.append(df)
    df = pd.concat(frames, ignore_index=True).sort_values("run_id", kind="stable")
    df = df.reset_index(drop=True)
    if df["run_id"].duplicated().any() or len(df) != plan.n_runs:
        raise SweepFailed("sweep table is inconsistent: runs missing or duplicated")
    figs = sweep_figures(df, list(plan.names))
    outdir.record(out, ["runs.parquet", "summary.json", "summary.md"]
                  + [f"figures/{n}.{ext}" for n in _figure_stems(plan.names)
                     for ext in ("png", "svg")])
    atomic_write(out / "runs.parquet", lambda f: df.to_parquet(f, index=False), binary=True)
    summary = summarise(df, list(plan.names))
    summary["provenance"] = provenance()
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=1, sort_keys=True))
    _summary_md(out, summary)

    for name, fig in figs.items():
        save_both(fig, out / "figures" / name)
    return summary


def summarise(df, param_names: list[str]) -> dict[str, Any]:
    """Quantiles of every metric and the probabilities of liftoff and of reaching a travel
    limit, per system and road.

    Parameters
    ----------
    df : pandas.DataFrame
        The runs (runs.parquet).
    param_names : list of str
        The varied parameters.
    """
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
    def num(v, fmt: str) -> str:
        return "-" if v is None or not math.isfinite(v) else format(v, fmt)

    lines = ["# Sweep summary", "", f"{s['runs']} runs; parameters varied: "
             + (", ".join(s["parameters"]) or "none"), "",
             "Provenance: " + provenance_line(s.get("provenance")) + " (summary.json: "
             "`provenance`).", "",
             "| system / road | runs | finished | P(liftoff) | P(travel limit) | "
             "max_abs_xs median (m) | compensation median (%) |", "|---|---|---|---|---|---|---|"]
    for k, g in s["groups"].items():
        med = g["quantiles"].get("max_abs_xs", {}).get("q50")
        comp = g["quantiles"].get("compensation_pct", {}).get("q50")
        lines.append(f"| {k} | {g['runs']} | {g['finished']} | {num(g['p_liftoff'], '.3g')} | "
                     f"{num(g['p_travel_limit'], '.3g')} | {num(med, '.5g')} | "
                     f"{num(comp, '.4g')} |")
    atomic_write_text(out / "summary.md", "\n".join(lines) + "\n")


METRIC_LABELS = {
    "compensation_pct": "compensation 100 (1 - max|xs| / max|xr|) (%)",
    "tire_load_ratio_max": "peak tire load ratio max|F_Dt| / W (-)",
    "st_min": "lowest suspension travel ST (m)",
    "liftoff_intervals_s": "time with the wheel off the road (s)",
}


def param_label(name: str) -> str:
    """An axis label from the parameter table: ``"ms, sprung (body) mass (kg)"``.

    Parameters
    ----------
    name : str
        A field of :class:`~suspensionlab.model.params.Params`.
    """
    row = next((r for r in Params.field_table() if r["name"] == name), None)
    if row is None:
        return name
    desc = re.split(r"[;,]", row["description"])[0].strip()
    desc = desc if len(desc) <= 40 else desc[:39] + "…"
    unit = row["unit"] if row["unit"] not in ("", "-") else ""
    return f"{name}, {desc}" + (f" ({unit})" if unit else "")


def sweep_figures(df, params: list[str]) -> dict[str, Any]:
    """The histograms of four metrics and a scatter of compensation against each varied
    parameter, one colour per system and road; figures by file stem.

    Parameters
    ----------
    df : pandas.DataFrame
        The runs (runs.parquet).
    params : list of str
        The varied parameters.
    """

    ok = df[df["status"] == "ok"]
    groups = list(ok.groupby(["system", "road"]))
    figs = {}
    for m, label in METRIC_LABELS.items():
        fig, ax = plt.subplots(figsize=(6.5, 3.8))
        vals = {key: g[m].astype(float).to_numpy() for key, g in groups}
        vals = {key: v[np.isfinite(v)] for key, v in vals.items()}
        title = None
        if m == "liftoff_intervals_s":
            # runs that kept contact would be a spike at 0 hiding the rest: counted instead
            n_all = sum(v.size for v in vals.values())
            vals = {key: v[v > 0] for key, v in vals.items()}
            n_none = n_all - sum(v.size for v in vals.values())
            title = (f"runs with liftoff only: {n_none} of {n_all} finished runs had none "
                     "(not shown)")
        allv = np.concatenate([v for v in vals.values()] + [np.zeros(0)])
        if allv.size:
            lo = 0.0 if m == "liftoff_intervals_s" else float(allv.min())
            hi = float(allv.max())
            if not hi > lo:
                lo, hi = lo - 0.5 * (abs(lo) or 1.0), hi + 0.5 * (abs(hi) or 1.0)
            if m == "liftoff_intervals_s":
                lo = 0.0
            bins = np.linspace(lo, hi, 31)
            for (system, road), v in vals.items():
                if v.size:
                    ax.hist(v, bins=bins, alpha=0.5, label=f"{system} {_short(road)}")
            ax.set_xlim(lo, hi)
            ax.legend(fontsize=8, frameon=False)
        else:
            ax.text(0.5, 0.5, "no finished run with a value" if title is None
                    else "no run lost contact with the road", ha="center", va="center",
                    transform=ax.transAxes)
            if m == "liftoff_intervals_s":
                ax.set_xlim(0.0, 1.0)
        if title:
            ax.set_title(title, fontsize=9)
        ax.set_xlabel(label)
        ax.set_ylabel("runs")
        figs[f"hist_{m}"] = fig
    for p in params:
        fig, ax = plt.subplots(figsize=(6.5, 3.8))
        for (system, road), g in groups:
            x, y = g[p].astype(float).to_numpy(), g["compensation_pct"].astype(float).to_numpy()
            keep = np.isfinite(x) & np.isfinite(y)
            if keep.any():
                ax.scatter(x[keep], y[keep], s=6, label=f"{system} {_short(road)}")
        ax.set_xlabel(param_label(p))
        ax.set_ylabel(METRIC_LABELS["compensation_pct"])
        if ax.collections:
            ax.legend(fontsize=8, frameon=False)
        figs[f"scatter_{p}"] = fig
    return figs


def _short(road: str) -> str:
    """A road's legend name: case1, or the CSV's file stem."""
    return road if road.startswith("case") else Path(road).stem
