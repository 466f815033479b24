"""Many parameter variants through the same compiled engine, in parallel (Numba ``prange``,
adaptive steps for each variant): ``simulate_batch``.

Each variant is integrated exactly as :func:`suspensionlab.sim.simulate` integrates it (the same
compiled DP5(4) of its system), the eight signals the metrics need are kept on the output grid,
and the metrics are computed by the one definition in :mod:`suspensionlab.scoring.metrics`.
Memory is bounded by processing the variants in blocks.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from typing import Any

import numba
import numpy as np

from ..infra.checks import check_choice, check_int, shown
from ..model.gains import running
from ..model.params import ParameterError, Params, make_params
from ..numerics import interrupt, rosenbrock
from ..numerics.engine import DP5_TABLEAU, INTERRUPTED, OK
from ..numerics.jit import specialise
from ..presets import resolve_params
from ..road.profile import Road
from ..scoring import metrics as _metrics
from .checks import (
    STATUS,
    check_gains_of,
    check_numbers,
    check_output_size,
    check_tire_damping,
    check_work,
    output_grid,
    resolve_road,
)
from .results import SimulationInterrupted
from .systems import System, get_system

SIGNALS = ("xs", "xr", "ST", "Rh", "F_Dt", "PL", "u", "as")

MAX_VARIANTS = 1_000_000
"""Variants per call: one row of metrics each stays in memory."""
MAX_BATCH_BYTES = 2 * 2**30
"""Memory of the kept signals of a block plus the states and outputs being integrated."""


def bytes_per_run(system: str, n_out: int) -> int:
    """Bytes one variant needs on an output grid of ``n_out`` samples: its kept signals
    and, while it is integrated, its states and outputs.

    Parameters
    ----------
    system : {"passive", "nac", "annc", ...}
        The system's name (``suspensionlab.sim.systems.get_system``).
    n_out : int
        Samples of the output grid.
    """
    sysm = get_system(system)
    return 8 * n_out * (len(SIGNALS) + len(sysm.state_names) + len(sysm.output_names))


def _block_size(sysm: System, n_out: int, block: int, n_threads: int) -> int:
    """The largest block <= ``block`` whose memory stays within MAX_BATCH_BYTES; refuse if
    not even one variant per thread fits."""
    kept = 8 * n_out * len(SIGNALS)
    working = 8 * n_out * (len(sysm.state_names) + len(sysm.output_names))
    need = n_threads * (kept + working)
    if need > MAX_BATCH_BYTES:
        raise ValueError(f"{n_out} output samples per variant need {need / 2**20:.4g} MiB on "
                         f"{n_threads} thread(s), above the {MAX_BATCH_BYTES / 2**30:g} GiB a "
                         "batch may allocate: raise dt_out or shorten t_end")
    return max(1, min(block, (MAX_BATCH_BYTES - n_threads * working) // kept))


def _batch_template(X0, P, road, t_out, bps, rtol, ATOL, XLIM, h_max, h_min, max_steps, Pm,
                    n_work, n_outputs, sig_src, sig_idx, stop=None):
    """Integrate every variant (row of X0 and P) in parallel; keep the metric signals
    (``stop``: :mod:`suspensionlab.numerics.interrupt`)."""
    nv = X0.shape[0]
    n_out = t_out.shape[0]
    S = np.full((nv, n_out, sig_src.shape[0]), np.nan)
    status = np.zeros(nv, dtype=np.int64)
    t_fail = np.zeros(nv)
    steps = np.zeros(nv, dtype=np.int64)
    for v in numba.prange(nv):
        X, st, tf, _xf, stats = DOPRI(X0[v], P[v], road, t_out, bps, rtol, ATOL[v], XLIM[v],
                                      h_max, h_min, max_steps, Pm, n_work, stop)
        status[v] = st
        t_fail[v] = tf
        steps[v] = stats[0]
        if st == 0:
            Y = OUTPUTS_ON_GRID(t_out, X, P[v], road, n_outputs)
            for k in range(sig_src.shape[0]):
                for i in range(n_out):
                    if sig_src[k] == 0:
                        S[v, i, k] = X[i, sig_idx[k]]
                    elif sig_src[k] == 1:
                        S[v, i, k] = Y[i, sig_idx[k]]
                    else:
                        S[v, i, k] = 0.0
    return S, status, t_fail, steps


DOPRI = None  # bound per system by specialise
OUTPUTS_ON_GRID = None

_BATCH: dict[tuple[Any, str], Any] = {}


def _compiled_batch(sysm: System, method: str = "dopri5"):
    name = sysm.compiled.name if method == "dopri5" else f"{sysm.compiled.name}_{method}"
    key = (sysm.compiled, method)  # the compiled loop itself, not its name
    if key not in _BATCH:
        if method != "dopri5":  # the very kernel simulate(method=...) calls

            kern = (rosenbrock.kernel(sysm.compiled) if method == "rosenbrock"
                    else rosenbrock.hybrid(sysm.compiled))
        else:
            kern = sysm.compiled.dopri5
        _BATCH[key] = specialise(_batch_template, f"batch_{name}", parallel=True, DOPRI=kern,
                                 OUTPUTS_ON_GRID=sysm.compiled.outputs_on_grid)
    return _BATCH[key]


def _signal_map(sysm: System) -> tuple[np.ndarray, np.ndarray]:
    src = np.empty(len(SIGNALS), dtype=np.int64)
    idx = np.zeros(len(SIGNALS), dtype=np.int64)
    for k, name in enumerate(SIGNALS):
        if name in sysm.state_names:
            src[k], idx[k] = 0, sysm.state_names.index(name)
        elif name in sysm.output_names:
            src[k], idx[k] = 1, sysm.output_names.index(name)
        else:
            src[k] = 2  # not in this system (PL, u of the passive suspension): zero
    return src, idx


def _variant_list(variants) -> list[dict[str, Any]]:
    try:
        import pandas as pd

        if isinstance(variants, pd.DataFrame):
            if len(variants) > MAX_VARIANTS:
                raise ValueError(f"{len(variants)} variants: at most {MAX_VARIANTS} per call")
            return [{k: (v.item() if hasattr(v, "item") else v) for k, v in row.items()}
                    for row in variants.to_dict(orient="records")]
    except ImportError:  # pragma: no cover
        pass
    if isinstance(variants, Mapping):
        raise TypeError("variants must be a list of dicts (or a DataFrame), not one dict")
    if variants is None or isinstance(variants, (str, bytes)) or not hasattr(variants,
                                                                             "__iter__"):
        raise TypeError("variants must be a list of dicts of parameter overrides (got "
                        f"{shown(variants)})")
    out = list(itertools.islice(variants, MAX_VARIANTS + 1))
    if len(out) > MAX_VARIANTS:
        raise ValueError(f"more than {MAX_VARIANTS} variants: at most {MAX_VARIANTS} per call")
    for i, v in enumerate(out):
        if not isinstance(v, Mapping):
            raise TypeError(f"variant {i} must be a dict of parameter overrides (got "
                            f"{shown(v)})")
    return [dict(v) for v in out]


def validate_variants(variants: Sequence[Mapping[str, Any]], base: Params) -> list[Params]:
    """Every variant as validated Params; the error names the variant and the field.

    Parameters
    ----------
    variants : sequence of mapping
        Parameter overrides, one mapping per variant.
    base : Params
        The parameters each variant overrides.
    """
    out = []
    for i, v in enumerate(variants):
        try:
            out.append(make_params(dict(v), base))
        except ParameterError as exc:
            raise ParameterError(f"variant {i}: {exc}") from None
    return out


def simulate_batch(system: str, variants, case: int | None = None, road: Road | None = None,
                   t_end: float = 3.0, params: Params | dict | None = None,
                   dt_out: float = 1e-3, rtol: float = 1e-6, max_step: float = 1e-2,
                   max_steps: int = 2_000_000, block: int = 256, threads: int | None = None,
                   method: str = "dopri5"):
    """Run N parameter variants of one system on one road; one metrics row per variant.

    The arguments are checked as :func:`suspensionlab.sim.simulate` checks them (the same
    messages): a bool or a string is never a number, ``t_end``, ``dt_out``, ``rtol`` and
    ``max_step`` must be finite and > 0, ``dt_out <= t_end``, rtol in [1e-13, 0.1].

    Parameters
    ----------
    system : {"passive", "nac", "annc"}
    variants : list of dict, or pandas.DataFrame
        Parameter overrides, one dict (or row) per variant, on top of ``params``; at most
        :data:`MAX_VARIANTS`.
    case, road, t_end, dt_out, rtol, max_step, max_steps : as in
        :func:`suspensionlab.sim.simulate`.
    block : int
        Most variants integrated together (bounds the memory of the kept signals; lowered
        further so that a block stays within :data:`MAX_BATCH_BYTES`).
    threads : int, optional
        Numba threads (default: all cores).
    method : {"dopri5", "rosenbrock", "auto"}
        The integrator, as in :func:`suspensionlab.sim.simulate`. Each variant's row is
        bit-identical to its single run.
    params : Params, dict of overrides or path to a TOML file, optional
        The base every variant overrides (default: the calibrated defaults).

    Returns
    -------
    pandas.DataFrame
        One column per parameter any variant overrides, holding the value each variant
        used (the base value where it did not override it), ``status`` ("ok" or why it
        stopped), ``t_stop``, ``steps`` and every metric key of :mod:`suspensionlab.scoring.metrics`
        (interval lists are kept as lists, with their total duration in ``<name>_s``).

    Raises
    ------
    TypeError, ValueError
        A bad argument, or a batch too large for memory, before any work starts.
    ParameterError
        A variant that is not a valid parameter set (the message names the variant and
        the field).

    Examples
    --------
    >>> from suspensionlab import simulate_batch
    >>> df = simulate_batch("passive", [{"ms": 250.0}, {"ms": 330.0}], case=1)
    >>> list(df["ms"])
    [250.0, 330.0]
    """
    import pandas as pd

    if not isinstance(system, str):
        raise TypeError(f"system must be a string naming a system (got {shown(system)})")
    sysm = get_system(system)
    t_end, dt_out, rtol, max_step, _ = check_numbers(t_end, dt_out, rtol, max_step)
    max_steps = check_int("max_steps", max_steps, 1, 2**62)
    block = check_int("block", block, 1, 2**62)
    n_threads = numba.config.NUMBA_NUM_THREADS
    if threads is not None:
        n_threads = min(check_int("threads", threads, 1, 2**62), n_threads)
    with running(sysm.name):  # a bare gain name is the system's own
        base = resolve_params(params)
    method = check_choice("method", method, ("dopri5", "rosenbrock", "auto"))
    rd = resolve_road(case, road)
    rd.check_t_end(t_end)  # batch rows have no diagnostics: a table must cover the run
    vlist = _variant_list(variants)
    if not vlist:
        raise ValueError("variants is empty: give at least one (an empty dict is the default)")
    n_out = check_output_size(t_end, dt_out, len(sysm.state_names) + len(sysm.output_names))
    block = _block_size(sysm, n_out, block, n_threads)
    for v in vlist:
        sysm.check_overrides(v)
    with running(sysm.name):
        prms = [sysm.effective(pr) for pr in validate_variants(vlist, base)]
    for pr in prms:
        check_gains_of(sysm.name, pr)
    check_tire_damping(sysm, prms)
    t_out = output_grid(t_end, dt_out)
    bps = rd.breakpoints(float(t_out[-1]))
    # simulate's step-count check; the stability limit of each variant's loop is not
    # checked up front: a variant that cannot finish is reported in its status row
    check_work(sysm.name, base, float(t_out[-1]), n_out, bps.size, method, None, max_step,
                max_steps, False)
    # the parameter columns: every name a variant overrides, in order of appearance
    keys = list(dict.fromkeys(k for v in vlist for k in v))
    ra = rd.arrays
    fn = _compiled_batch(sysm, method)
    src, idx = _signal_map(sysm)
    old_threads = numba.get_num_threads()
    if threads is not None:
        numba.set_num_threads(n_threads)
    rows = []
    try:
        for b0 in range(0, len(prms), block):
            chunk = prms[b0:b0 + block]
            P = np.stack([sysm.pack(pr) for pr in chunk])
            X0 = np.stack([sysm.initial_state(pr) for pr in chunk])
            tol = [sysm.tolerances(pr, rtol) for pr in chunk]
            ATOL = np.stack([a for a, _ in tol])
            XLIM = np.stack([x for _, x in tol])
            S, status, t_fail, steps = interrupt.call(
                fn, X0, P, ra, t_out, bps, rtol, ATOL, XLIM, max_step, 1e-12, max_steps,
                DP5_TABLEAU, sysm.n_work, len(sysm.output_names), src, idx)
            if np.any(status == INTERRUPTED):  # the first variant stopped, and its time
                j = int(np.argmax(status == INTERRUPTED))
                raise SimulationInterrupted(f"simulate_batch {sysm.name}, variant {b0 + j} of "
                                            f"{len(prms)}", float(t_fail[j]),
                                            float(t_out[-1]), {})
            for j, pr in enumerate(chunk):
                row: dict[str, Any] = {k: pr.value(k) for k in keys}
                row["status"] = "ok" if status[j] == OK else STATUS.get(int(status[j]),
                                                                          str(status[j]))
                row["t_stop"] = float(t_fail[j])
                row["steps"] = int(steps[j])
                if status[j] == OK:
                    sig = {name: S[j, :, k] for k, name in enumerate(SIGNALS)}
                    m = _metrics.compute(t_out, sig, pr.W, pr.ST_C, pr.ST_E,
                                         rd.amplitude_windows())
                    row["compensation_pct_windows"] = _metrics.compensation_windows(
                        t_out, sig["xs"], sig["xr"], rd.amplitude_windows())
                else:
                    m = {k: None for k in _metrics.METRIC_KEYS}
                    row["compensation_pct_windows"] = None
                for k in _metrics.METRIC_KEYS:
                    row[k] = m[k]
                for k in ("st_limit_intervals", "liftoff_intervals", "overload_intervals"):
                    row[f"{k}_s"] = (None if m[k] is None
                                     else float(sum(b - a for a, b in m[k])))
                rows.append(row)
    finally:
        numba.set_num_threads(old_threads)
    return pd.DataFrame(rows)
