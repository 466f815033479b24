"""Road profiles xr(t), vr(t) (paper section 4; MODEL.md section 6).

A road is a sum of components, each compiled the same way so that every road runs through the
same compiled code:

- raised-cosine windows ``a (1 - cos(w t))`` on ``t0 <= t < t1`` (Cases 1-4);
- sine segments ``a sin(w (t - t0) + phase)`` on ``t0 <= t < t1`` (frequency response);
- one table (t, xr) interpolated by a C2 cubic spline; vr is the spline's own derivative.

Every window start and end is a breakpoint: the integrators land on it and never step across.
Which component is active is decided by a selection time ``ts`` (the middle of the current
step), so the step that ends on a breakpoint sees the road on its own side.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._jit import jit


@dataclass(frozen=True)
class Road:
    """An immutable road profile. Build one with the functions of this module."""

    name: str
    windows: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))  # t0, t1, a, w
    sines: np.ndarray = field(default_factory=lambda: np.zeros((0, 5)))  # t0, t1, a, w, ph
    table_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    table_c: np.ndarray = field(default_factory=lambda: np.zeros((4, 0)))
    description: str = ""

    def __post_init__(self) -> None:
        for arr in (self.windows, self.sines, self.table_t, self.table_c):
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"road {self.name!r}: non-finite value in its definition")
        for kind, arr in (("window", self.windows), ("sine", self.sines)):
            for row in arr:
                if not row[1] > row[0]:
                    raise ValueError(f"road {self.name!r}: {kind} ends (t1={row[1]}) before "
                                     f"it starts (t0={row[0]}); need t1 > t0")
                if row[0] < 0:
                    raise ValueError(f"road {self.name!r}: {kind} starts at t0={row[0]} < 0")

    @property
    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The tuple the compiled code takes."""
        return (np.ascontiguousarray(self.windows, dtype=float),
                np.ascontiguousarray(self.sines, dtype=float),
                np.ascontiguousarray(self.table_t, dtype=float),
                np.ascontiguousarray(self.table_c, dtype=float))

    def breakpoints(self, t_end: float) -> np.ndarray:
        """Sorted times in (0, t_end) where the road's formula changes."""
        pts = list(self.windows[:, :2].ravel()) + list(self.sines[:, :2].ravel())
        if self.table_t.size:
            pts += [self.table_t[0], self.table_t[-1]]
        pts = np.unique(np.asarray(pts, dtype=float))
        return pts[(pts > 0) & (pts < t_end)]

    def __call__(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """xr (m) and vr (m/s) at the times t (s)."""
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.empty((tt.size, 2))
        w, s, tx, tc = self.arrays
        for i, ti in enumerate(tt):
            out[i, 0], out[i, 1] = road_eval(ti, ti, w, s, tx, tc)
        return out[:, 0], out[:, 1]

    def amplitude_windows(self) -> list[tuple[float, float]]:
        """Time spans used for per-window compensation (MODEL.md section 7)."""
        return [(float(r[0]), float(r[1])) for r in self.windows]


@jit
def road_eval(t, ts, windows, sines, table_t, table_c):
    """xr(t), vr(t): the sum of the road's components active at the selection time ts."""
    xr = 0.0
    vr = 0.0
    for i in range(windows.shape[0]):
        if windows[i, 0] <= ts < windows[i, 1]:
            a = windows[i, 2]
            w = windows[i, 3]
            xr += a * (1.0 - math.cos(w * t))
            vr += a * w * math.sin(w * t)
    for i in range(sines.shape[0]):
        if sines[i, 0] <= ts < sines[i, 1]:
            a = sines[i, 2]
            w = sines[i, 3]
            arg = w * (t - sines[i, 0]) + sines[i, 4]
            xr += a * math.sin(arg)
            vr += a * w * math.cos(arg)
    n = table_t.shape[0]
    if n > 1:
        if ts < table_t[0]:
            k = 0
            dt = 0.0
        elif ts >= table_t[n - 1]:
            k = n - 2
            dt = table_t[n - 1] - table_t[n - 2]
        else:
            k = np.searchsorted(table_t, ts, side="right") - 1
            dt = t - table_t[k]
        c0 = table_c[0, k]
        c1 = table_c[1, k]
        c2 = table_c[2, k]
        c3 = table_c[3, k]
        xr += ((c0 * dt + c1) * dt + c2) * dt + c3
        if table_t[0] <= ts < table_t[n - 1]:
            vr += (3.0 * c0 * dt + 2.0 * c1) * dt + c2
    return xr, vr


def bump(a: float, t0: float, t1: float, omega: float, name: str = "bump") -> Road:
    """One raised-cosine window xr = a (1 - cos(omega t)) on [t0, t1)."""
    return Road(name, windows=np.array([[t0, t1, a, omega]], dtype=float))


def case(n: int) -> Road:
    """Road Cases 1-4 of the paper's section 4 (MODEL.md section 6)."""
    w8, w16 = 8 * math.pi, 16 * math.pi
    if n == 1:
        return Road("case1", np.array([[0.5, 0.75, 0.025, w8]]),
                    description="Case 1: bump a(1 - cos 8 pi t), a = 2.5 cm, 0.5-0.75 s")
    if n == 2:
        return Road("case2", np.array([[0.5, 0.625, 0.025, w16], [2.0, 2.125, -0.025, w16]]),
                    description="Case 2: bump then pothole, a = 2.5 cm, 16 pi rad/s, "
                                "0.5-0.625 s and 2.0-2.125 s")
    if n == 3:
        return Road("case3", np.array([[0.5, 0.75, 0.035, w8]]),
                    description="Case 3: bump a(1 - cos 8 pi t), a = 3.5 cm, 0.5-0.75 s")
    if n == 4:
        return Road("case4", np.array([[0.5, 0.75, -0.04, w8]]),
                    description="Case 4: pothole a(1 - cos 8 pi t), a = -4.0 cm, 0.5-0.75 s")
    raise ValueError(f"case must be 1, 2, 3 or 4 (got {n!r})")


def sinusoid(amplitude: float, omega: float, t0: float = 0.0, t1: float = 1e9,
             phase: float = 0.0) -> Road:
    """xr = amplitude sin(omega (t - t0) + phase) on [t0, t1); amplitude in m, omega rad/s."""
    if not omega > 0:
        raise ValueError(f"sinusoid: omega must be > 0 rad/s (got {omega})")
    return Road(f"sine_{omega:g}rad_s", sines=np.array([[t0, t1, amplitude, omega, phase]]),
                description=f"sinusoid {amplitude:g} m at {omega:g} rad/s")


def from_samples(t: np.ndarray, xr: np.ndarray, name: str = "table") -> Road:
    """A road through samples (t_i, xr_i), interpolated by a C2 cubic spline.

    Before the first sample the road holds xr_0; after the last it holds xr_n (vr = 0 there).
    """
    from scipy.interpolate import CubicSpline

    t = np.asarray(t, dtype=float)
    xr = np.asarray(xr, dtype=float)
    if t.ndim != 1 or t.shape != xr.shape or t.size < 2:
        raise ValueError("road table: need two equal-length 1-D columns with >= 2 rows")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(xr))):
        raise ValueError("road table: non-finite value in t or xr")
    if np.any(np.diff(t) <= 0):
        raise ValueError("road table: t must be strictly increasing")
    if t[0] < 0:
        raise ValueError(f"road table: t must start at >= 0 s (got {t[0]})")
    spline = CubicSpline(t, xr, bc_type="natural")
    c = np.array(spline.c, dtype=float)
    return Road(name, table_t=t, table_c=c, description=f"table road {name} ({t.size} samples)")


def from_csv(path: str | Path) -> Road:
    """A road from a CSV file with columns t (s) and xr (m); a header row is optional."""
    path = Path(path)
    try:
        raw = np.genfromtxt(path, delimiter=",", names=None, dtype=float)
    except OSError:
        raise ValueError(f"road file not found: {path}") from None
    if raw.ndim != 2 or raw.shape[1] < 2:
        raise ValueError(f"{path}: need two columns t, xr")
    if np.isnan(raw[0]).all():
        raw = raw[1:]
    return from_samples(raw[:, 0], raw[:, 1], name=path.stem)


def flat() -> Road:
    """A flat road."""
    return Road("flat", description="flat road")
