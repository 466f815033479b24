"""Monte Carlo robustness: a controller designed on the nominal plant, run on many true plants.

The plant uncertainty of issue 10 (section 3, "Robustness"), every parameter drawn
independently and uniformly (:data:`UNCERTAINTY`):

==============  ===============================================  ==========================
parameter       range                                            source
==============  ===============================================  ==========================
``ms``          nominal x [0.85, 1.15] (kg)                      load: +-15 %
``Ku``          [Ku_min, Ku_max] (m^2/mA)                        Table 2's valve-gain range
``beta_e``      nominal x [0.8, 1.2] (Pa)                        entrained air, temperature
``Ps``          nominal x [0.9, 1.1] (Pa)                        supply regulation
friction        ``Fc0``, ``Fs0``, ``sigma_f`` x k, k in [0, 3]   seal wear, temperature
==============  ===============================================  ==========================

The three friction terms of eq. 5 (Coulomb ``Fc0``, stiction excess ``Fs0``, viscous
``sigma_f``) are scaled by one factor k: a seal that is tighter (or looser) is so for all
three, and one factor keeps the study five-dimensional. k = 0 is a frictionless piston.

Sampling: independent uniform draws from a seeded :class:`numpy.random.Generator` (the
default, ``sampling="uniform"``). Each variant is then an independent Bernoulli trial for
every event, which is what the Wilson intervals of :func:`summary` assume, and the first m
variants of a draw of n are the draw of m (a study can be extended without changing what it
has run). ``sampling="lhs"`` (Latin hypercube, :mod:`scipy.stats.qmc`) covers the
five-dimensional box more evenly for the median scores, but its variants are not
independent: its Wilson intervals are then conservative, not exact.

The controller keeps its design parameters; only the plant is the variant
(``simulate_sampled(system, params=design, plant_params=variant, hardware=...)``). Every
entry runs on the same variants, the same roads and the same noise seeds (common random
numbers), so that the difference between two entries is not sampling noise. With
``hardware=None`` the run is continuous (:func:`suspensionlab.sim.simulate`), which has no
plant/design split: the controller is then designed on the true plant (its design model
uses ``ms``, ``beta_e`` and ``Ps``; ``Ku`` and friction are the plant's alone), which makes
the continuous sweep an optimistic reference, not a robustness test of a fixed design.

Events per run: ``liftoff`` (time in the air > 0), ``travel_limit`` (travel use >= 1:
ST reached ST_C or ST_E), ``limit_cycle`` (:func:`suspensionlab.scoring.metrics.detect_limit_cycle`
on the applied current at every sample) and ``diverged`` (a
:class:`~suspensionlab.sim.results.SimulationError`). The limit-cycle test needs a quiet tail
after the road input (an event road, or a Case): on a road whose input lasts the whole run
(an ISO 8608 road of the run's length) it is not assessed, and ``limit_cycle`` is missing
(NA), not False.
"""

from __future__ import annotations

import itertools
import math
import numbers
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..api import simulate
from ..controllers.registry import require_available, run_registered, snapshot
from ..hardware import Hardware
from ..infra.parallel import check_workers, connect, pool_size, process_pool
from ..model.params import Params
from ..presets import resolve_params
from ..road.events import parse_road_spec
from ..scoring.scores import SCORE_KEYS, empty_scores, scores
from ..sim.results import SimulationError
from ..sim.sampled import simulate_sampled
from ..sim.systems import SYSTEMS

#: The uncertain plant parameters and their ranges (module docstring).
UNCERTAINTY = {
    "ms": "uniform on nominal x [0.85, 1.15], kg",
    "Ku": "uniform on [Ku_min, Ku_max], m^2/mA",
    "beta_e": "uniform on nominal x [0.8, 1.2], Pa",
    "Ps": "uniform on nominal x [0.9, 1.1], Pa",
    "friction_scale": "uniform on [0, 3]; multiplies Fc0 (N), Fs0 (N) and sigma_f (N s/m)",
}
MS_REL, BETA_E_REL, PS_REL = 0.15, 0.20, 0.10
FRICTION_SCALE = (0.0, 3.0)
#: The plant fields a variant changes.
PLANT_FIELDS = ("ms", "Ku", "beta_e", "Ps", "Fc0", "Fs0", "sigma_f")
SAMPLINGS = ("uniform", "lhs")
#: At most this many runs (entries x variants x roads) in one call.
MAX_RUNS = 200_000
#: At most this many controller samples in one call (runs x t_end x rate): about 1e9 x 0.1 ms
#: = 28 h of one core at 1 kHz.
MAX_SAMPLES = 1_000_000_000
MAX_VARIANTS = 1_000_000
#: Longest road run, s (as the arena).
MAX_T_END = 600.0
#: The events counted, as columns of :func:`run`'s frame, and their names in :func:`summary`.
EVENTS = (("liftoff", "liftoff"), ("travel_limit", "travel_limit"),
          ("limit_cycle", "limit_cycle"), ("diverged", "divergence"))
Z95 = 1.959963984540054


# --- the variants ---------------------------------------------------------------------------

def _check_int(name: str, v: Any, lo: int, hi: int) -> int:
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Integral) or \
            not lo <= v <= hi:
        raise ValueError(f"{name} must be a whole number in [{lo}, {hi}] (got {v!r})")
    return int(v)


def _unit_draws(n: int, seed: int, sampling: str) -> np.ndarray:
    """(n, 5) numbers in [0, 1): ms, Ku, beta_e, Ps, friction."""
    rng = np.random.default_rng(seed)
    if sampling == "uniform":
        return rng.random((n, 5))
    from scipy.stats import qmc

    return qmc.LatinHypercube(d=5, seed=rng).random(n)


def draws(n: int, seed: int = 0, base: Params | None = None,
          sampling: str = "uniform") -> np.ndarray:
    """The sampled values: an (n, 5) array of ms (kg), Ku (m^2/mA), beta_e (Pa), Ps (Pa) and
    the friction scale (-), one row per variant (module docstring).

    Parameters
    ----------
    n : int
        Number of variants, in [1, MAX_VARIANTS].
    seed : int
        Seed of the draws, >= 0.
    base : Params, optional
        The nominal plant the ranges are centred on (default: the calibrated defaults).
    sampling : str
        One of :data:`SAMPLINGS` (e.g. "uniform").

    Raises
    ------
    ValueError
        n, seed or sampling out of range.
    """
    n = _check_int("n", n, 1, MAX_VARIANTS)
    seed = _check_int("seed", seed, 0, 2**63 - 1)
    if sampling not in SAMPLINGS:
        raise ValueError(f"sampling must be one of {', '.join(SAMPLINGS)} (got {sampling!r})")
    b = base or Params()
    if not isinstance(b, Params):
        raise TypeError(f"base must be a Params (got {type(b).__name__})")
    q = _unit_draws(n, seed, sampling)
    out = np.empty_like(q)
    out[:, 0] = b.ms * (1.0 + MS_REL * (2.0 * q[:, 0] - 1.0))
    out[:, 1] = b.Ku_min + q[:, 1] * (b.Ku_max - b.Ku_min)
    out[:, 2] = b.beta_e * (1.0 + BETA_E_REL * (2.0 * q[:, 2] - 1.0))
    out[:, 3] = b.Ps * (1.0 + PS_REL * (2.0 * q[:, 3] - 1.0))
    out[:, 4] = FRICTION_SCALE[0] + q[:, 4] * (FRICTION_SCALE[1] - FRICTION_SCALE[0])
    return out


def _variant(b: Params, row: np.ndarray) -> Params:
    ms, ku, beta_e, ps, k = (float(x) for x in row)
    return b.replace(ms=ms, Ku=ku, beta_e=beta_e, Ps=ps, Fc0=k * b.Fc0, Fs0=k * b.Fs0,
                     sigma_f=k * b.sigma_f)


def variants(n: int, seed: int = 0, base: Params | None = None,
             sampling: str = "uniform") -> list[Params]:
    """n true plants drawn around ``base`` (default: the defaults), reproducible from ``seed``.

    Parameters
    ----------
    n : int
        Number of variants, 1 .. 1 000 000.
    seed : int
        Seed of the :class:`numpy.random.Generator`.
    base : Params, optional
        The nominal plant; every field not in :data:`PLANT_FIELDS` is kept.
    sampling : {"uniform", "lhs"}
        Independent uniform draws, or a Latin hypercube (module docstring).

    Returns
    -------
    list of Params

    Examples
    --------
    >>> v = variants(3, seed=1)
    >>> all(0.85 * 290 <= p.ms <= 1.15 * 290 for p in v), v[0] == variants(1, seed=1)[0]
    (True, True)
    """
    b = base or Params()
    return [_variant(b, row) for row in draws(n, seed, b, sampling)]


# --- the runs ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class _Job:
    index: int
    label: str
    system: str
    design: Params
    hardware: Any  # a Hardware, or None (continuous)
    variant: int
    plant: Params
    road: str
    road_seed: int
    t_end: float
    seed: int  # of the sensor noise


_ROADS: dict[tuple[str, int], Any] = {}


def _road(text: str, seed: int):
    """The Road of a spec, built once per process (an ISO road is a sum of many sines)."""
    key = (text, seed)
    if key not in _ROADS:

        if len(_ROADS) > 64:
            _ROADS.clear()
        _ROADS[key] = parse_road_spec(text).build(seed)
    return _ROADS[key]


def _simulate(job: _Job):
    if job.hardware is None:

        # simulate has no plant/design split: the design takes the variant's plant fields
        prm = job.design.replace(**{k: getattr(job.plant, k) for k in PLANT_FIELDS})
        return simulate(job.system, road=_road(job.road, job.road_seed), t_end=job.t_end,
                        params=prm, dt_out=1e-3)

    return simulate_sampled(job.system, road=_road(job.road, job.road_seed), t_end=job.t_end,
                            params=job.design, plant_params=job.plant, hardware=job.hardware,
                            seed=job.seed)


def _run_one(job: _Job) -> dict[str, Any]:
    """One run as a row: its status, events and scores (a divergence is a row, not a crash)."""

    row: dict[str, Any] = {"label": job.label, "system": job.system, "variant": job.variant,
                           "road": job.road, "status": "ok", "detail": "", "diverged": False}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a limit cycle is a column
            res = _simulate(job)
    except SimulationError as exc:
        row.update(status="diverged", detail=str(exc)[:300], diverged=True, liftoff=None,
                   travel_limit=None, limit_cycle=None, u_peak_sampled_mA=math.nan,
                   **empty_scores())
        return row
    except ValueError as exc:  # refused up front by the engine (e.g. too many steps)
        row.update(status="refused", detail=str(exc)[:300], liftoff=None, travel_limit=None,
                   limit_cycle=None, u_peak_sampled_mA=math.nan, **empty_scores())
        return row
    # res.params is the true plant: W, the travel limits and Ps are the variant's
    prm = res.params
    liftoff_s = float(sum(b - a for a, b in res.metrics["liftoff_intervals"]))
    st = res["ST"]
    travel_use = max(float(np.max(st)) / prm.ST_E, float(np.min(st)) / prm.ST_C, 0.0)
    try:
        sc = scores(res)
    except ValueError as exc:  # e.g. an output grid too coarse for the Wk weighting (< 800 Hz)
        sc = {**empty_scores(), "liftoff_time_s": liftoff_s, "travel_use": travel_use,
              "u_peak_mA": float(np.max(np.abs(res["u"])))}
        row["detail"] = f"scores: {str(exc)[:200]}"
    peak = res.diagnostics.get("u_peak_sampled_mA", sc["u_peak_mA"])
    # the events as scores.scores defines liftoff_time_s and travel_use
    lc = res.limit_cycle  # NA when not assessed: no quiet tail after the road input
    row.update(liftoff=liftoff_s > 0, travel_limit=travel_use >= 1,
               limit_cycle=bool(lc) if lc.assessed else None, u_peak_sampled_mA=float(peak),
               **sc)
    return row


def _run_chunk(jobs: list[_Job]) -> list[tuple[int, dict[str, Any]]]:
    return [(j.index, _run_one(j)) for j in jobs]


def _entries(entries: Sequence[Any]) -> list[tuple[str, str, Params]]:

    if isinstance(entries, (str, bytes, Mapping)) or not isinstance(entries, Sequence) or \
            not entries:
        raise ValueError("entries must be a non-empty list of (label, system, design params)")
    out = []
    for i, e in enumerate(entries):
        if not isinstance(e, (tuple, list)) or len(e) != 3:
            raise ValueError(f"entry {i + 1}: must be (label, system, design params) (got "
                             f"{str(e)[:60]!r})")
        label, system, design = e
        if not isinstance(label, str) or not label.strip():
            raise ValueError(f"entry {i + 1}: the label must be a non-empty string")
        if not isinstance(system, str) or system.lower() not in SYSTEMS:
            raise ValueError(f"entry {label!r}: unknown system {system!r}; choose from "
                             f"{', '.join(sorted(SYSTEMS))}")
        require_available([system])  # a missing optional extra: refused before any run
        out.append((label, system.lower(), resolve_params(design)))
    labels = [e[0] for e in out]
    twice = sorted({x for x in labels if labels.count(x) > 1})
    if twice:
        raise ValueError(f"entries: label {twice[0]!r} given twice")
    return out


def _roads(roads: Sequence[str] | str, t_end: float | None) -> list[tuple[str, int, float]]:

    if isinstance(roads, str):
        roads = roads.split(",")
    if not isinstance(roads, Sequence) or not roads:
        raise ValueError("roads must be a non-empty list of road specs (e.g. case1, "
                         "iso:C@20:len=100)")
    out = []
    for r in roads:
        sp = parse_road_spec(r.strip() if isinstance(r, str) else r)
        end = sp.default_t_end() if t_end is None else float(t_end)
        if not 0 < end <= MAX_T_END:
            raise ValueError(f"road {sp.text!r}: runs {end:g} s; at most {MAX_T_END:g} s per "
                             "road (shorten it with :len= or t_end)")
        seed = int(sp.kwargs.get("seed", 0)) if sp.seed_given else 0
        out.append((sp.text, seed, end))
    texts = [r[0] for r in out]
    twice = sorted({x for x in texts if texts.count(x) > 1})
    if twice:
        raise ValueError(f"roads: {twice[0]!r} given twice")
    return out


def resolve_hardware(hardware: Any, design: Params):
    """A Hardware for the entry (a profile name resolved with its design parameters: the
    rated current is a property of the ECU, not of the true plant), or None.

    Parameters
    ----------
    hardware : Hardware, str, dict or None
        A Hardware, a profile name (e.g. "ecu-1kHz"), a dict of its fields, or None (the
        continuous loop).
    design : Params
        The entry's design parameters (a profile's rated current is the ECU's).
    """
    if hardware is None:
        return None

    if isinstance(hardware, Hardware):
        return hardware
    if isinstance(hardware, str):
        return Hardware.profile(hardware, design)
    if isinstance(hardware, Mapping):
        return Hardware(**hardware)
    raise TypeError("hardware must be a Hardware, a profile name (e.g. 'ecu-1kHz'), a dict "
                    f"of its fields, or None (got {type(hardware).__name__})")


def noise_seed(seed: int, variant: int) -> int:
    """The sensor-noise seed of a variant: the same for every entry and road (common random
    numbers), independent between variants.

    Parameters
    ----------
    seed : int
        The study's seed.
    variant : int
        The variant's index.
    """
    return int(np.random.SeedSequence([seed, variant]).generate_state(1)[0])


def run(entries: Sequence[tuple[str, str, Params]], roads: Sequence[str] | str,
        n: int = 1000, seed: int = 0, hardware: Any = "ecu-1kHz", workers: int = 2,
        scheduler: str | None = None, *, base: Params | None = None,
        plants: Sequence[Params] | None = None, sampling: str = "uniform",
        t_end: float | None = None, progress: Callable[[int, int], None] | None = None):
    """Every entry on every variant and road: one row per (entry, variant, road).

    Parameters
    ----------
    entries : list of (label, system, design Params)
        The controllers compared: a unique label, a system of
        :data:`suspensionlab.sim.systems.SYSTEMS` and the parameters it is designed with (a
        Params, a dict of overrides or a TOML path).
    roads : list of str or comma-separated str
        Road specs (:func:`suspensionlab.road.parse_road_spec`); a seeded road without its
        own ``:seed=`` uses seed 0, the same for every variant.
    n : int
        Number of variants (ignored with ``plants``).
    seed : int
        Seed of the variants and of the sensor noise (:func:`noise_seed`).
    hardware : Hardware, profile name, dict or None
        The loop (:func:`suspensionlab.sim.sampled.simulate_sampled`); default the 1 kHz ECU.
        None: the continuous loop, with no plant/design split (module docstring).
    workers : int
        Local processes (1: run here, in this process).
    scheduler : str, optional
        Address of a trusted Dask scheduler to run on instead (:func:`suspensionlab.studies.sweep.
        connect`).
    base : Params, optional
        The nominal plant the variants are drawn around (default: the defaults).
    plants : list of Params, optional
        The true plants to use instead of drawing ``n`` variants.
    sampling : {"uniform", "lhs"}
    t_end : float, optional
        Run length, s (default as the arena: 3 s for Cases, the road's length for ISO roads).
    progress : callable(done, total), optional
        Called after each chunk.

    Returns
    -------
    pandas.DataFrame
        label, system, variant, road, status ("ok", "diverged", "refused"), detail, the
        events ``diverged`` (bool) and ``liftoff``, ``travel_limit``, ``limit_cycle``
        (nullable booleans, missing for a run that did not finish; ``limit_cycle`` also
        where the test was not assessed), the variant's ms, Ku,
        beta_e, Ps and friction_scale, ``u_peak_sampled_mA`` and the scores
        (:data:`suspensionlab.scoring.scores.SCORE_KEYS`), ordered by entry, variant and road.

    Raises
    ------
    ValueError, TypeError
        A bad entry, road, hardware or count, or a study larger than :data:`MAX_RUNS` runs
        or :data:`MAX_SAMPLES` samples (refused before any run, with its size).
    """
    import pandas as pd

    ents = _entries(entries)
    rds = _roads(roads, t_end)
    seed = _check_int("seed", seed, 0, 2**63 - 1)
    if plants is None:
        n_var = _check_int("n", n, 1, MAX_VARIANTS)
    else:
        if isinstance(plants, Params) or not isinstance(plants, Sequence) or not plants or \
                not all(isinstance(p, Params) for p in plants):
            raise ValueError("plants must be a non-empty list of Params")
        n_var = len(plants)
    check_workers(workers)  # the shared cap (suspensionlab.infra.parallel)
    hws = [resolve_hardware(hardware, d) for _, _, d in ents]
    # the size, before any variant is built or run
    total = len(ents) * n_var * len(rds)
    if total > MAX_RUNS:
        raise ValueError(f"the study has {total} runs ({len(ents)} entries x {n_var} "
                         f"variants x {len(rds)} roads); at most {MAX_RUNS}")
    samples = sum(n_var * end * (hw.rate_hz if hw is not None else 1e3)
                  for hw in hws for _, _, end in rds)
    if samples > MAX_SAMPLES:
        raise ValueError(f"the study takes {samples:.3g} controller samples (runs x t_end x "
                         f"rate_hz); at most {MAX_SAMPLES:.0e}: fewer variants or roads, "
                         "shorter roads or a lower rate")
    if plants is None:
        b = base or Params()
        table = draws(n_var, seed, b, sampling)
        plist = [_variant(b, row) for row in table]
    else:
        plist = list(plants)
        table = None

    cells = itertools.product(zip(ents, hws), enumerate(plist), rds)
    jobs = [_Job(i, label, system, design, hw, v, plant, text, rseed, end, noise_seed(seed, v))
            for i, (((label, system, design), hw), (v, plant), (text, rseed, end))
            in enumerate(cells)]
    size = max(1, min(32, math.ceil(total / (4 * workers))))
    chunks = [jobs[i:i + size] for i in range(0, total, size)]
    rows: list[dict[str, Any] | None] = [None] * total
    done = 0

    def finished(part: list[tuple[int, dict[str, Any]]]) -> None:
        nonlocal done
        for i, row in part:
            rows[i] = row
        done += len(part)
        if progress:
            progress(done, total)

    if scheduler is not None:
        from dask.distributed import as_completed


        client = connect(scheduler)
        try:
            snap = snapshot()  # controllers registered outside the package travel with the work
            futs = [client.submit(run_registered, snap, _run_chunk, c, pure=False)
                    for c in chunks]
            for fut in as_completed(futs, loop=client.loop):
                finished(fut.result())
        finally:
            client.close()
    elif workers == 1 or len(chunks) == 1:
        for c in chunks:
            finished(_run_chunk(c))
    else:
        from concurrent.futures import as_completed as completed


        with process_pool(pool_size(workers, len(chunks))) as ex:
            snap = snapshot()
            for fut in completed([ex.submit(run_registered, snap, _run_chunk, c)
                                  for c in chunks]):
                finished(fut.result())

    df = pd.DataFrame(rows)
    for k in SCORE_KEYS:
        if k not in df:
            df[k] = np.nan
    for col in ("liftoff", "travel_limit", "limit_cycle"):
        df[col] = df[col].astype("boolean")
    df["diverged"] = df["diverged"].astype(bool)
    if table is None:
        table = np.array([[p.ms, p.Ku, p.beta_e, p.Ps, math.nan] for p in plist])
    for k, name in enumerate(("ms", "Ku", "beta_e", "Ps", "friction_scale")):
        df.insert(4 + k, name, table[df["variant"].to_numpy(), k])
    return df


# --- the summary ------------------------------------------------------------------------------

def wilson(k: Any, n: Any, z: float = Z95) -> tuple[np.ndarray, np.ndarray]:
    """The Wilson score interval of a binomial proportion k / n (default 95 %).

    Parameters
    ----------
    k, n : int or array
        Events and trials (n = 0 gives NaN).
    z : float
        Normal quantile (1.96 for 95 %).

    Returns
    -------
    (lo, hi) : arrays

    Examples
    --------
    >>> lo, hi = wilson(0, 10)
    >>> float(lo), round(float(hi), 4)
    (0.0, 0.2775)
    """
    k = np.asarray(k, dtype=float)
    n = np.asarray(n, dtype=float)
    if np.any(k < 0) or np.any(k > n) or np.any(n < 0):
        raise ValueError("wilson: need 0 <= k <= n")
    with np.errstate(invalid="ignore", divide="ignore"):
        p = k / n
        den = 1.0 + z * z / n
        centre = (p + z * z / (2.0 * n)) / den
        half = z / den * np.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n))
        # at k = 0 (k = n) the bound is exactly 0 (1): rounding must not move it off
        lo = np.where(k <= 0, 0.0, np.clip(centre - half, 0.0, 1.0))
        hi = np.where(k >= n, 1.0, np.clip(centre + half, 0.0, 1.0))
    return np.where(n > 0, lo, np.nan), np.where(n > 0, hi, np.nan)


def _probabilities(row: dict[str, Any], counts: dict[str, tuple[int, int]]) -> None:
    for _, name in EVENTS:
        k, m = counts[name]
        lo, hi = wilson(k, m)
        row[f"n_{name}"] = int(k)
        row[f"m_{name}"] = int(m)
        row[f"p_{name}"] = k / m if m else math.nan
        row[f"p_{name}_lo"] = float(lo)
        row[f"p_{name}_hi"] = float(hi)


def summary(df) -> Any:
    """P(liftoff), P(travel limit), P(limit cycle), P(divergence) with Wilson 95 % intervals,
    and the median scores, per entry: first over "any" road, then per road.

    Row ``road == "any"`` of an entry counts a variant once: it diverged if it diverged on
    any road; for the other events, a variant that finished every road shows the event if
    it does so on any road. Per road, over the variants on that road. P(divergence) is over
    every variant (``variants``); the other probabilities are over the variants that
    finished (``finished``): they are conditional on not diverging (a run that did not
    finish has no liftoff to count). P(limit cycle) is over the finished variants on which
    the test was assessed (``m_limit_cycle``; see the module docstring). ``n_<event>`` is
    the count of variants with the event, ``m_<event>`` the number it is out of. The medians
    (``median_<score>``) are over the finished runs of one road; in the "any" row of a
    study of several roads they are NaN (scores of different roads do not pool).

    Parameters
    ----------
    df : pandas.DataFrame
        The frame of :func:`run` (label, system, variant, road, status and the events).

    Returns
    -------
    pandas.DataFrame
        label, system, road, variants, finished, then per event ``n_``, ``m_``, ``p_``,
        ``p_*_lo``, ``p_*_hi``, then ``median_<score>`` for each score present.
    """
    import pandas as pd

    need = {"label", "system", "variant", "road", "status", "diverged", "liftoff",
            "travel_limit", "limit_cycle"}
    missing = sorted(need - set(df.columns))
    if missing:
        raise ValueError(f"summary: the frame lacks the column(s) {', '.join(missing)} (give "
                         "the frame of suspensionlab.studies.robustness.run)")
    keys = [k for k in SCORE_KEYS if k in df.columns]
    out = []
    for label in dict.fromkeys(df["label"]):
        g = df[df["label"] == label]
        ok = g["status"] == "ok"
        roads = list(dict.fromkeys(g["road"]))
        per_v = g.assign(ok=ok).groupby("variant", sort=True)
        fin_v = per_v["ok"].all()
        counts = {"divergence": (int(per_v["diverged"].any().sum()), int(fin_v.size))}
        for col, name in EVENTS[:3]:
            # over the finished variants that were assessed on at least one road
            seen = g[col].notna().groupby(g["variant"]).any() & fin_v
            hit = g[col].fillna(False).astype(bool).groupby(g["variant"]).any()
            counts[name] = (int((hit & seen).sum()), int(seen.sum()))
        row = {"label": label, "system": g["system"].iloc[0], "road": "any",
               "variants": int(fin_v.size), "finished": int(fin_v.sum())}
        _probabilities(row, counts)
        if len(roads) == 1:
            for k in keys:
                row[f"median_{k}"] = float(g.loc[ok, k].median()) if ok.any() else math.nan
        else:
            row.update({f"median_{k}": math.nan for k in keys})
        out.append(row)
        for r in roads:
            gr = g[g["road"] == r]
            okr = gr["status"] == "ok"
            counts = {"divergence": (int(gr["diverged"].sum()), len(gr))}
            for col, name in EVENTS[:3]:
                seen = okr & gr[col].notna()
                counts[name] = (int(gr.loc[seen, col].astype(bool).sum()), int(seen.sum()))
            row = {"label": label, "system": g["system"].iloc[0], "road": r,
                   "variants": len(gr), "finished": int(okr.sum())}
            _probabilities(row, counts)
            for k in keys:
                row[f"median_{k}"] = float(gr.loc[okr, k].median()) if okr.any() else math.nan
            out.append(row)
    return pd.DataFrame(out)
