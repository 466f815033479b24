"""Performance measures of one run (docs/model.md sections 2 and 7).

All interval lists are [t0, t1] pairs in s whose ends are located by linear interpolation
between output grid points (so to within the output grid).

- ``compensation_pct``: 100 (1 - max|xs| / max|xr|). The same per road window (each window
  until the next one starts, e.g. Case 2's bump and pothole) is :func:`compensation_windows`
  (``Result.compensation_windows``), kept out of the metric dict, whose keys are a contract.
- ``st_limit_intervals``: ST <= ST_C or ST >= ST_E (eq. 8).
- ``rh_max``: the largest signed road-holding ratio Rh = -F_Dt / W (eq. 11).
- ``liftoff_intervals``: the contact force W + max(F_Dt, -W) is zero (Rh >= 1).
- ``tire_load_ratio_max``, ``overload_intervals``: max |F_Dt| / W and |F_Dt| > W (eq. 6).
- ``pl_max_abs`` (Pa), ``u_max_abs`` (mA), ``rms_accel`` (RMS of dvs/dt, m/s^2).
- ``st_oscillation`` (m): the paper never defines "suspension travel oscillation"; here it is
  the RMS of ST from the end of the last road window to the end of the run, i.e. what is left
  ringing once the road input is over (for a road without windows: the whole run).

``METRIC_UNITS`` gives the unit of every key. Beside the metric dict (whose keys are a
contract), :func:`detect_limit_cycle` is the reusable test for a valve current that keeps
oscillating once the road input is over (``Result.limit_cycle``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

METRIC_KEYS = ("max_abs_xs", "max_abs_xr", "compensation_pct", "st_min", "st_max",
               "st_limit_intervals", "rh_max", "liftoff_intervals", "tire_load_ratio_max",
               "overload_intervals", "pl_max_abs", "u_max_abs", "rms_accel", "st_oscillation")

#: The unit of each metric (interval lists are [t0, t1] pairs in s; "-" dimensionless).
METRIC_UNITS = {"max_abs_xs": "m", "max_abs_xr": "m", "compensation_pct": "%", "st_min": "m",
                "st_max": "m", "st_limit_intervals": "s", "rh_max": "-",
                "liftoff_intervals": "s", "tire_load_ratio_max": "-",
                "overload_intervals": "s", "pl_max_abs": "Pa", "u_max_abs": "mA",
                "rms_accel": "m/s^2", "st_oscillation": "m"}

#: A current still oscillating by more than this RMS (mA) once the road is over is a limit
#: cycle: the continuous loop's is below 0.3 mA there in Cases 1-4, a sampled loop below
#: 80 kHz has hundreds of mA (docs/numerics.md).
LIMIT_CYCLE_THRESHOLD_MA = 1.0
#: ... unless it is decaying: the late half's RMS below this fraction of the early half's.
LIMIT_CYCLE_DECAY_RATIO = 0.5


def intervals(t: np.ndarray, g: np.ndarray) -> list[list[float]]:
    """Maximal intervals where g > 0, ends linearly interpolated between grid points.

    Parameters
    ----------
    t : ndarray
        The output grid, s.
    g : ndarray
        A signal on ``t``; the intervals are where it is > 0.
    """
    inside = g > 0
    if not inside.any():
        return []
    out = []
    edges = np.flatnonzero(np.diff(inside.astype(np.int8)))
    starts = [0] if inside[0] else []
    ends = []
    for e in edges:
        if inside[e + 1]:
            starts.append(e + 1)
        else:
            ends.append(e)
    if inside[-1]:
        ends.append(len(t) - 1)
    for s, e in zip(starts, ends):
        t0 = t[s] if s == 0 else _cross(t[s - 1], t[s], g[s - 1], g[s])
        t1 = t[e] if e == len(t) - 1 else _cross(t[e], t[e + 1], g[e], g[e + 1])
        out.append([float(t0), float(t1)])
    return out


def _cross(ta: float, tb: float, ga: float, gb: float) -> float:
    return ta + (tb - ta) * ga / (ga - gb) if ga != gb else ta


def compensation_windows(t: np.ndarray, xs: np.ndarray, xr: np.ndarray,
                         windows: list[tuple[float, float]]) -> list[float]:
    """Compensation (%) per road window, each window running until the next one starts.

    Parameters
    ----------
    t : ndarray
        The output grid, s.
    xs : ndarray
        The body travel, m.
    xr : ndarray
        The road height, m.
    windows : list of (float, float)
        The road's windows (t0, t1), s.
    """
    out = []
    for i, (a, _b) in enumerate(windows):
        hi = windows[i + 1][0] if i + 1 < len(windows) else t[-1] + 1.0
        m = (t >= a) & (t < hi)
        mr = float(np.max(np.abs(xr[m]))) if m.any() else 0.0
        out.append(100.0 * (1.0 - float(np.max(np.abs(xs[m]))) / mr) if mr > 0 else
                   float("nan"))
    return out


def road_end(windows: list[tuple[float, float]]) -> float:
    """When the road input ends (last window's end; 0 for a road without windows).

    Parameters
    ----------
    windows : list of (float, float)
        The road's windows (t0, t1), s.
    """
    return max((w[1] for w in windows), default=0.0)


def compute(t: np.ndarray, s: dict[str, np.ndarray], W: float, st_c: float, st_e: float,
            windows: list[tuple[float, float]]) -> dict[str, Any]:
    """The metric dict of one run from its signals s (xs, xr, ST, Rh, F_Dt, F_contact, PL,
    u, as).

    Parameters
    ----------
    t : ndarray
        The output grid, s.
    s : dict of str to ndarray
        The run's signals on ``t`` (SI units; u in mA).
    W : float
        The static tire load (ms + mu) g, N.
    st_c, st_e : float
        The suspension travel limits in compression (< 0) and extension (> 0), m.
    windows : list of (float, float)
        The road's windows (t0, t1), s.
    """
    xs, xr, st = s["xs"], s["xr"], s["ST"]
    max_xs = float(np.max(np.abs(xs)))
    max_xr = float(np.max(np.abs(xr)))
    comp = 100.0 * (1.0 - max_xs / max_xr) if max_xr > 0 else float("nan")
    ratio = np.abs(s["F_Dt"]) / W
    t_free = road_end(windows)
    free = t >= t_free
    st_osc = float(np.sqrt(np.mean(st[free] ** 2))) if free.sum() > 1 else float("nan")
    return {
        "max_abs_xs": max_xs,
        "max_abs_xr": max_xr,
        "compensation_pct": comp,
        "st_min": float(np.min(st)),
        "st_max": float(np.max(st)),
        "st_limit_intervals": sorted(intervals(t, st_c - st) + intervals(t, st - st_e)),
        "rh_max": float(np.max(s["Rh"])),
        "liftoff_intervals": intervals(t, s["Rh"] - 1.0),
        "tire_load_ratio_max": float(np.max(ratio)),
        "overload_intervals": intervals(t, ratio - 1.0),
        "pl_max_abs": float(np.max(np.abs(s["PL"]))),
        "u_max_abs": float(np.max(np.abs(s["u"]))),
        "rms_accel": float(np.sqrt(np.mean(s["as"] ** 2))),
        "st_oscillation": st_osc,
    }


@dataclass(frozen=True)
class LimitCycle:
    """The outcome of :func:`detect_limit_cycle`; true (``bool()``) when detected.

    Attributes
    ----------
    detected : bool
        The valve current keeps oscillating after the road input is over.
    assessed : bool
        False when the run has too little time after the road input (then not detected).
    t_from, t_to : float
        The interval examined, s (from the end of the road input to the end of the run).
    rms_early_mA, rms_late_mA : float
        RMS of u about its mean over the first and the second half of that interval, mA.
    threshold_mA, decay_ratio : float
        The criterion (see :func:`detect_limit_cycle`).
    frequency_hz : float
        The strongest frequency of u over the second half, on the series' own grid (aliased
        when the grid is coarser than half the oscillation's period).
    """

    detected: bool
    assessed: bool
    t_from: float
    t_to: float
    rms_early_mA: float
    rms_late_mA: float
    threshold_mA: float
    decay_ratio: float
    frequency_hz: float

    def __bool__(self) -> bool:
        return self.detected

    def describe(self) -> str:
        """One line: the verdict and the numbers behind it."""
        if not self.assessed:
            return "limit cycle not assessed: too little time after the road input"
        return f"{'limit cycle' if self.detected else 'no limit cycle'}: {self.numbers()}"

    def numbers(self) -> str:
        """The measured RMS values, the criterion and the frequency, in words."""
        return (f"valve current RMS {self.rms_late_mA:.3g} mA over "
                f"{0.5 * (self.t_from + self.t_to):.4g}-{self.t_to:.4g} s, after the road "
                f"input ({self.rms_early_mA:.3g} mA over the half before; threshold "
                f"{self.threshold_mA:g} mA), strongest at {self.frequency_hz:.4g} Hz")


def detect_limit_cycle(t: np.ndarray, u: np.ndarray, t_from: float,
                       threshold_mA: float = LIMIT_CYCLE_THRESHOLD_MA,
                       decay_ratio: float = LIMIT_CYCLE_DECAY_RATIO,
                       min_samples: int = 16) -> LimitCycle:
    """Does the valve current u (mA) keep oscillating once the road input is over?

    The interval from ``t_from`` (when the road input ends) to the end of the series is cut
    in two halves. A limit cycle is a current that neither dies out nor decays there: the RMS
    of u about its mean over the late half is above ``threshold_mA``, and at least
    ``decay_ratio`` times that of the early half (a transient after the road decays; a
    limit cycle does not). RMS values are insensitive to the grid (a sustained oscillation
    sampled on a coarse grid keeps its RMS), so the test works on any uniform output grid.

    Parameters
    ----------
    t, u : ndarray
        Times (s, uniform) and the valve current (mA).
    t_from : float
        When the road input is over, s (e.g. the end of its last window).
    threshold_mA, decay_ratio : float
        The criterion (module defaults ``LIMIT_CYCLE_THRESHOLD_MA``,
        ``LIMIT_CYCLE_DECAY_RATIO``).
    min_samples : int
        Fewest samples in each half for an assessment.

    Returns
    -------
    LimitCycle
    """
    t = np.asarray(t, dtype=float)
    u = np.asarray(u, dtype=float)
    idx = np.flatnonzero(t >= t_from)
    nan = float("nan")
    if idx.size < 2 * min_samples:
        return LimitCycle(False, False, float(t_from), float(t[-1]), nan, nan, threshold_mA,
                          decay_ratio, nan)
    half = idx.size // 2
    early, late = u[idx[:half]], u[idx[half:]]
    rms_early = float(np.std(early))
    rms_late = float(np.std(late))
    detected = bool(rms_late > threshold_mA and rms_late >= decay_ratio * rms_early)
    dt = (t[idx[-1]] - t[idx[0]]) / (idx.size - 1)
    spec = np.abs(np.fft.rfft(late - late.mean()))
    freq = np.fft.rfftfreq(late.size, dt)
    f_peak = float(freq[int(np.argmax(spec[1:])) + 1]) if spec.size > 1 and rms_late > 0 else nan
    return LimitCycle(detected, True, float(t_from), float(t[idx[-1]]), rms_early, rms_late,
                      threshold_mA, decay_ratio, f_peak if math.isfinite(f_peak) else nan)


def road_input_end(breakpoints: np.ndarray) -> float:
    """When a road's input is over: its last breakpoint (0 for a flat road).

    Parameters
    ----------
    breakpoints : ndarray
        The road's breakpoints, s, sorted (:meth:`Road.breakpoints`).
    """
    return float(breakpoints[-1]) if len(breakpoints) else 0.0
