"""Road profiles xr(t), vr(t) (paper section 4; docs/model.md section 6).

A road is a sum of components, each compiled the same way so that every road runs through the
same compiled code:

- raised-cosine windows ``a (1 - cos(w t))`` on ``t0 <= t < t1`` (Cases 1-4);
- sine segments ``a sin(w (t - t0) + phase)`` on ``t0 <= t < t1`` (frequency response);
- one table (t, xr) interpolated by a shape-preserving piecewise cubic (PCHIP, see
  :func:`from_samples`); vr is the interpolant's own derivative. A table ends at its last
  sample (:meth:`Road.end_time`); after it the road holds its last value.

Every window start and end is a breakpoint: the integrators land on it and never step across.
Which component is active is decided by a selection time ``ts`` (the middle of the current
step), so the step that ends on a breakpoint sees the road on its own side.
"""

from __future__ import annotations

import csv
import io
import math
import os
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..infra.checks import show, show_path
from ..numerics.jit import jit

MAX_CSV_BYTES = 100 * 2**20
"""A road CSV larger than this (about 4 million rows) is refused up front with its size."""
MIN_SPACING = 1e-6
"""Smallest time between two table samples, s (closer samples give an absurd vr)."""
MAX_XR = 10.0
#: the latest time a road table may hold, s (a 1e300-s sample would overflow PCHIP)
MAX_TABLE_T = 1e7
"""Largest |xr| of a table, m: xr is the road height relative to the car's rest position, in
metres (a larger value is almost always millimetres or an absolute elevation)."""


@dataclass(frozen=True)
class Road:
    """An immutable road profile. Build one with the functions of this module.

    Parameters
    ----------
    name : str
        Short name (``case2``, ``bump-0.05x2.5m-20mps``, ...).
    windows : ndarray, shape (k, 4)
        Raised-cosine windows t0, t1 (s), a (m), omega (rad/s): xr = a (1 - cos(omega t)) on
        [t0, t1), the form of the paper's Cases (section 4).
    sines : ndarray, shape (k, 5)
        Sines t0, t1 (s), a (m), omega (rad/s), phase (rad): xr = a sin(omega (t - t0) + phase)
        on [t0, t1).
    table_t : ndarray, shape (n,)
        Times of a sampled table road, s, strictly increasing (empty: none).
    table_c : ndarray, shape (4, n - 1)
        The cubic (PCHIP) of each interval of the table, highest power first: xr = ((c0 dt + c1)
        dt + c2) dt + c3 with dt = t - table_t[k] (m/s^3, m/s^2, m/s, m).
    description : str
        One line saying what the road is.
    """

    name: str
    windows: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))  # t0, t1, a, w
    sines: np.ndarray = field(default_factory=lambda: np.zeros((0, 5)))  # t0, t1, a, w, ph
    table_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    table_c: np.ndarray = field(default_factory=lambda: np.zeros((4, 0)))
    description: str = ""

    def __repr__(self) -> str:
        # the sizes, not the arrays: a table road has thousands of samples
        desc = self.description if len(self.description) <= 60 else (
            self.description[:57] + "...")
        parts = [f"name={self.name!r}"]
        if self.windows.shape[0]:
            parts.append(f"windows={self.windows.shape[0]}")
        if self.sines.shape[0]:
            parts.append(f"sines={self.sines.shape[0]}")
        if self.table_t.shape[0]:
            parts.append(f"table={self.table_t.shape[0]} samples over "
                         f"[{self.table_t[0]:g}, {self.table_t[-1]:g}] s")
        if desc:
            parts.append(f"description={desc!r}")
        return f"Road({', '.join(parts)})"

    def __post_init__(self) -> None:
        for arr in (self.windows, self.sines, self.table_t, self.table_c):
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"road {self.name!r}: non-finite value in its definition")
        # the compiled road_eval does not check bounds: refuse a layout it would misread
        n = self.table_t.shape[0] if self.table_t.ndim == 1 else -1
        if (self.windows.ndim != 2 or self.windows.shape[1] != 4 or self.sines.ndim != 2
                or self.sines.shape[1] != 5 or n < 0 or n == 1 or self.table_c.ndim != 2
                or self.table_c.shape != (4, max(n - 1, 0))):
            raise ValueError(f"road {self.name!r}: arrays of the wrong shape (windows k x 4, "
                             "sines k x 5, table_t n >= 2 or empty, table_c 4 x (n - 1))")
        if n > 1 and not np.all(np.diff(self.table_t) > 0):
            raise ValueError(f"road {self.name!r}: table_t must be strictly increasing")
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
        """Sorted times in (0, t_end) where the road's formula changes.

        Parameters
        ----------
        t_end : float
            Final time of the run, s.
        """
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
        """Time spans used for per-window compensation (docs/model.md section 7)."""
        return [(float(r[0]), float(r[1])) for r in self.windows]

    def end_time(self) -> float:
        """The last time (s) at which the road is defined by its data.

        A table road ends at its last sample; after it the road only holds its last value
        (vr = 0). An analytic road (windows, sines, flat) is defined for every t: ``inf``.
        """
        return float(self.table_t[-1]) if self.table_t.size else math.inf

    def start_time(self) -> float:
        """The first time (s) at which the road moves: the earliest window or sine start, or
        the start of the first table interval whose height changes (inf: never moves).

        A run that ends before it sees a flat road: a table in milliseconds read as seconds,
        for instance (:func:`suspensionlab.sim.checks.road_checks` warns).
        """
        starts = [float(r[0]) for r in self.windows if r[2] != 0.0]
        starts += [float(r[0]) for r in self.sines if r[2] != 0.0]
        if self.table_t.size:
            moving = np.flatnonzero(np.any(self.table_c[:3] != 0.0, axis=0))
            if moving.size:
                starts.append(float(self.table_t[moving[0]]))
        return min(starts) if starts else math.inf

    def peak_height(self) -> float:
        """The largest |xr| (m) the road's data reach: window and sine amplitudes (summed,
        a bound where they overlap) and the table's samples.

        Returns
        -------
        float
            The bound, m.
        """
        peak = float(np.sum(np.abs(self.windows[:, 2])) + np.sum(np.abs(self.sines[:, 2])))
        if self.table_t.size:
            knots = np.append(self.table_c[3], float(self(self.table_t[-1])[0][0]))
            peak += float(np.max(np.abs(knots)))
        return peak

    def check_t_end(self, t_end: float) -> None:
        """Refuse a simulation that would run past the end of a table road.

        Parameters
        ----------
        t_end : float
            Final time of the run, s.

        Raises
        ------
        ValueError
            ``t_end`` is later than :meth:`end_time` (beyond a relative 1e-9, so a table that
            ends at t_end on a rounded grid passes); the message names the road, where it
            ends and the value it would hold.
        """
        end = self.end_time()
        if t_end > end + 1e-9 * max(1.0, abs(end)):
            held = float(self(end)[0][0])
            raise ValueError(f"road {self.name!r} is a table that ends at t = {end:g} s (its "
                             f"last sample), before t_end = {t_end:g} s; past it the road "
                             f"would hold xr = {held:g} m: extend the table to t_end or "
                             "shorten t_end")


@jit
def road_eval(t, ts, windows, sines, table_t, table_c):
    """xr(t), vr(t): the sum of the road's components active at the selection time ts.

    Parameters
    ----------
    t : float
        Time, s.
    ts : float
        The time that selects the active components (a time inside the current step, so that a
        step never mixes two windows).
    windows, sines, table_t, table_c : ndarray
        The road's arrays (:attr:`Road.arrays`; the fields of :class:`Road`).
    """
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


def bump_window(a: float, t0: float, t1: float, omega: float, name: str = "bump") -> Road:
    """One raised-cosine window xr = a (1 - cos(omega t)) on [t0, t1), t in s, a in m, omega
    in rad/s: the form of the paper's Case 2 (section 4). For a bump of a given height,
    length and speed use :func:`suspensionlab.road.bump`.

    Parameters
    ----------
    a : float
        Half the peak height, m (< 0 for a pothole).
    t0, t1 : float
        The window, s.
    omega : float
        Angular frequency, rad/s.
    name : str
        The road's name.
    """
    return Road(name, windows=np.array([[t0, t1, a, omega]], dtype=float))


def case(n: int) -> Road:
    """Road Cases 1-4 of the paper's section 4 (docs/model.md section 6).

    Parameters
    ----------
    n : int
        The Case, 1-4.
    """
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
    """xr = amplitude sin(omega (t - t0) + phase) on [t0, t1); amplitude in m, omega rad/s.

    Parameters
    ----------
    amplitude : float
        Amplitude, m.
    omega : float
        Angular frequency, rad/s, > 0.
    t0, t1 : float
        The sine is active on [t0, t1), s.
    phase : float
        Phase at t0, rad.
    """
    if not omega > 0:
        raise ValueError(f"sinusoid: omega must be > 0 rad/s (got {omega})")
    return Road(f"sine_{omega:g}rad_s", sines=np.array([[t0, t1, amplitude, omega, phase]]),
                description=f"sinusoid {amplitude:g} m at {omega:g} rad/s")


def from_samples(t: np.ndarray, xr: np.ndarray, name: str = "table") -> Road:
    """A road through samples (t_i, xr_i) (s, m), interpolated shape-preservingly.

    The interpolant is SciPy's :class:`~scipy.interpolate.PchipInterpolator` (monotone
    piecewise cubic Hermite, Fritsch-Carlson slopes). On every interval it is monotone between
    its two samples, so it never leaves the range of the data: a step in the table stays a
    step, where the natural cubic spline used before overshot (0.517 m from a table that never
    exceeds 0.05 m). It is C1: vr, the interpolant's own derivative, is continuous, and the
    acceleration jumps at the samples. Akima's ``makima`` was not chosen because it damps
    overshoot without forbidding it. The price is accuracy on smooth data: PCHIP flattens
    local extrema (slope 0 there), an error of order h^3 rather than the spline's h^4, so
    sample a smooth road finely (e.g. 20 or more samples per period). PCHIP's coefficients
    have the layout of the compiled ``road_eval`` (``table_c``: 4 x (n - 1), highest power
    first), so nothing compiled depends on the choice.

    Before the first sample the road holds xr_0; after the last it holds xr_n (vr = 0 there).
    :meth:`Road.end_time` is the last sample's time (see :meth:`Road.check_t_end`).

    Parameters
    ----------
    t : array of float
        Sample times, s: at least two, >= 0, strictly increasing, at least
        :data:`MIN_SPACING` apart. Numbers only: bools and strings are refused.
    xr : array of float
        Road height at each time, m, relative to the car's rest position; |xr| <=
        :data:`MAX_XR`.
    name : str
        The road's name.

    Raises
    ------
    ValueError
        One line naming the sample (by index) and the cause.
    """
    label = str(name)[:80]
    tv = _column(t, "t", label)
    xv = _column(xr, "xr", label)
    if tv.shape != xv.shape:
        raise ValueError(f"road table {label!r}: t has {tv.size} samples and xr {xv.size}; "
                         "they must be equal")
    return _table_road(tv, xv, label, f"road table {label!r}", lambda i: f"sample {i}",
                       f"table road {label} ({tv.size} samples)")


def _column(v: object, what: str, name: str) -> np.ndarray:
    """A 1-D float array from numbers only (a bool or a string is never a number)."""
    if isinstance(v, (list, tuple)) and any(isinstance(x, (bool, np.bool_, str, bytes))
                                            for x in v):
        raise ValueError(f"road table {name!r}: {what} must hold numbers only "
                         "(found a bool or a string)")
    try:
        arr = np.asarray(v)
    except (ValueError, TypeError):
        raise ValueError(f"road table {name!r}: {what} must be a 1-D array of numbers") \
            from None
    if arr.ndim != 1 or arr.dtype.kind not in "iuf":
        raise ValueError(f"road table {name!r}: {what} must be a 1-D array of numbers "
                         f"(got {arr.ndim}-D of dtype {arr.dtype})")
    with np.errstate(over="ignore"):  # a huge integer becomes inf, refused as non-finite
        return arr.astype(float)


def _table_road(t: np.ndarray, xr: np.ndarray, name: str, where: str,
                sample: Callable[[int], str], description: str) -> Road:
    """The table road through (t, xr); ``where`` names the table, ``sample(i)`` sample i."""
    from scipy.interpolate import PchipInterpolator

    if t.size < 2:
        raise ValueError(f"{where}: needs at least two rows of t, xr (found {t.size})")
    for col, arr in (("t", t), ("xr", xr)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise ValueError(f"{where}: {sample(int(bad[0]))}: {col} = {arr[bad[0]]} is not a "
                             "finite number")
    if t[0] < 0:
        raise ValueError(f"{where}: {sample(0)}: t = {float(t[0])!r} s; t must start at >= 0")
    bad = np.flatnonzero(t > MAX_TABLE_T)
    if bad.size:  # PCHIP over such spans overflows; no run is that long
        raise ValueError(f"{where}: {sample(int(bad[0]))}: t = {float(t[bad[0]])!r} s is beyond "
                         f"{MAX_TABLE_T:g} s ({MAX_TABLE_T / 86400:.3g} days); t is in seconds")
    dt = np.diff(t)
    bad = np.flatnonzero(dt < MIN_SPACING)
    if bad.size:
        k = int(bad[0]) + 1
        cause = ("t must be strictly increasing" if dt[k - 1] <= 0 else
                 f"samples must be at least {MIN_SPACING:g} s apart")
        raise ValueError(f"{where}: {sample(k)}: t = {float(t[k])!r} s after t = "
                         f"{float(t[k - 1])!r} s in {sample(k - 1)}; {cause}")
    bad = np.flatnonzero(np.abs(xr) > MAX_XR)
    if bad.size:
        raise ValueError(f"{where}: {sample(int(bad[0]))}: xr = {float(xr[bad[0]])!r} m is "
                         f"beyond +-{MAX_XR:g} m; xr is the road height in metres relative to "
                         "the car's rest position")
    c = np.ascontiguousarray(PchipInterpolator(t, xr, extrapolate=False).c, dtype=float)
    if not np.all(np.isfinite(c)):  # cannot happen within the checks above; kept as a guard
        raise ValueError(f"{where}: the interpolant is not finite (samples too close?)")
    return Road(name, table_t=np.ascontiguousarray(t), table_c=c, description=description)


# unambiguous (no nested or adjacent repeats), so a 100 000-digit cell is rejected in linear time
_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
_UNIT = re.compile(r"\s*[(\[][^)\]]*[)\]]\s*$")


def _is_number(cell: str) -> bool:
    return _NUMBER.fullmatch(cell.strip()) is not None


def _column_name(cell: str) -> str:
    """A header cell as a column name: case and a trailing unit ignored, ``t (s)`` -> ``t``."""
    cell = cell.strip()
    if len(cell) > 100:  # not t or xr; and the regex stays cheap on a huge cell
        return cell[:100]
    return _UNIT.sub("", cell).strip().lower()


def _read_text(path: Path, name: str) -> str:
    """The file as text: UTF-8 (with or without a byte-order mark), or a clear refusal."""
    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_CSV_BYTES + 1)
    except FileNotFoundError:
        raise ValueError(f"road file not found: {name}") from None
    except IsADirectoryError:
        raise ValueError(f"{name}: is a folder, not a road CSV file") from None
    except OSError as exc:
        raise ValueError(f"{name}: cannot read the road file ({exc.strerror or exc})") from None
    if len(raw) > MAX_CSV_BYTES:
        raise ValueError(f"{name}: larger than {MAX_CSV_BYTES} bytes; a road table is at most "
                         f"{MAX_CSV_BYTES // 2**20} MiB")
    if raw[:2] in (b"\xff\xfe", b"\xfe\xff") or b"\x00" in raw:
        kind = "UTF-16 text" if raw[:2] in (b"\xff\xfe", b"\xfe\xff") else "binary (NUL bytes)"
        raise ValueError(f"{name}: the road file is {kind}, not a UTF-8 CSV; save it as UTF-8 "
                         "text with columns t, xr")
    try:
        return raw.decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError as exc:
        row = raw[:exc.start].count(b"\n") + 1
        raise ValueError(f"{name}: row {row}: byte 0x{raw[exc.start]:02x} is not UTF-8 text; "
                         "save the road file as UTF-8 (or ASCII) CSV") from None


def from_csv(path: str | os.PathLike[str]) -> Road:
    """A road from a CSV file of times t (s) and heights xr (m), interpolated as
    :func:`from_samples` (PCHIP; it ends at the last row, :meth:`Road.end_time`).

    An optional first row of column names selects the columns: ``t`` and ``xr`` in any order
    (case and a unit in brackets ignored, e.g. ``xr (m),t (s)``; other columns are ignored).
    Without a header every row is exactly ``t, xr``. Blank lines and lines starting with
    ``#`` are skipped. The file is UTF-8 (a byte-order mark is accepted).

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file.

    Raises
    ------
    ValueError
        One line naming the file, the row (1-based, as lines are counted in an editor) and the
        cause, e.g. ``road.csv: row 7, column xr: 'abc' is not a number``.
    """
    if not isinstance(path, (str, os.PathLike)) or isinstance(path, bytes):
        raise ValueError(f"a road file must be a path (got {type(path).__name__})")
    path = Path(path)
    name = show_path(path)
    text = _read_text(path, name)
    reader = csv.reader(io.StringIO(text, newline=""))
    cols: tuple[int, int] | None = None
    width = 2
    ts: list[float] = []
    xs: list[float] = []
    rows: list[int] = []
    first = True
    try:
        for cells in reader:
            n = reader.line_num
            while cells and not cells[-1].strip():  # a trailing comma is no column
                cells.pop()
            if not cells or cells[0].lstrip().startswith("#"):
                continue
            if len(cells) == 1:
                raise ValueError(f"{name}: row {n} has one column ({show(cells[0], 40)}); a "
                                 "road table has two comma-separated columns, t (s) and xr (m)")
            if first:
                first = False
                if not any(_is_number(c) for c in cells):  # a header row
                    names = [_column_name(c) for c in cells]
                    for col in ("t", "xr"):
                        if names.count(col) != 1:
                            found = ", ".join(show(c, 30) for c in cells[:6])
                            raise ValueError(
                                f"{name}: row {n}: the header must name one column t and one "
                                f"xr (units optional, e.g. 't (s)'); found {found}")
                    cols, width = (names.index("t"), names.index("xr")), len(cells)
                    continue
            if cols is None and len(cells) != 2:
                raise ValueError(f"{name}: row {n} has {len(cells)} columns; without a header "
                                 "naming t and xr, every row is exactly t, xr")
            if len(cells) > width:
                raise ValueError(f"{name}: row {n} has {len(cells)} columns, the header "
                                 f"{width}")
            values = []
            for col, j in zip(("t", "xr"), cols or (0, 1)):
                cell = cells[j].strip() if j < len(cells) else ""
                if not cell:
                    raise ValueError(f"{name}: row {n}, column {col}: empty")
                if not _is_number(cell):
                    raise ValueError(f"{name}: row {n}, column {col}: {show(cell, 40)} is not "
                                     "a number")
                values.append(float(cell))
            ts.append(values[0])
            xs.append(values[1])
            rows.append(n)
    except csv.Error as err:
        raise ValueError(f"{name}: row {reader.line_num}: not a valid CSV row ({err})") \
            from None
    return _table_road(np.array(ts, dtype=float), np.array(xs, dtype=float), path.stem, name,
                       lambda i: f"row {rows[i]}",
                       f"table road {path.stem} ({len(ts)} samples from {path.name})")


def flat() -> Road:
    """A flat road."""
    return Road("flat", description="flat road")
