"""Performance measures of one run (MODEL.md sections 2 and 7).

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
  ringing once the road input is over (NaN for a road without windows).
"""

from __future__ import annotations

from typing import Any

import numpy as np

METRIC_KEYS = ("max_abs_xs", "max_abs_xr", "compensation_pct", "st_min", "st_max",
               "st_limit_intervals", "rh_max", "liftoff_intervals", "tire_load_ratio_max",
               "overload_intervals", "pl_max_abs", "u_max_abs", "rms_accel", "st_oscillation")


def intervals(t: np.ndarray, g: np.ndarray) -> list[list[float]]:
    """Maximal intervals where g > 0, ends linearly interpolated between grid points."""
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
    """Compensation (%) per road window, each window running until the next one starts."""
    out = []
    for i, (a, _b) in enumerate(windows):
        hi = windows[i + 1][0] if i + 1 < len(windows) else t[-1] + 1.0
        m = (t >= a) & (t < hi)
        mr = float(np.max(np.abs(xr[m]))) if m.any() else 0.0
        out.append(100.0 * (1.0 - float(np.max(np.abs(xs[m]))) / mr) if mr > 0 else
                   float("nan"))
    return out


def road_end(windows: list[tuple[float, float]]) -> float:
    """When the road input ends (last window's end; 0 for a road without windows)."""
    return max((w[1] for w in windows), default=0.0)


def compute(t: np.ndarray, s: dict[str, np.ndarray], W: float, st_c: float, st_e: float,
            windows: list[tuple[float, float]]) -> dict[str, Any]:
    """The metric dict of one run from its signals s (xs, xr, ST, Rh, F_Dt, F_contact, PL,
    u, as)."""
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
