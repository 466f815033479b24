"""ISO 8608 random road profiles (docs/roads.md).

ISO 8608 describes a road by the one-sided power spectral density of its elevation in distance,

    Gd(n) = Gd(n0) (n / n0)^-w,   n0 = 0.1 cycles/m, waviness w = 2,

with Gd in m^3 (m^2 per cycle/m) and eight classes A-H whose geometric means Gd(n0) grow by 4x
from 16e-6 m^3 (class A). A profile is synthesised as a harmonic sum with random phases,

    z(x) = sum_i a_i cos(2 pi n_i x + phi_i),   a_i = sqrt(2 * integral of Gd over bin i),

with N equal bins of width dn = (n_max - n_min) / N, n_i the bin centres and phi_i uniform on
[0, 2 pi) from NumPy's PCG64 seeded with ``seed`` (or given). a_i^2 / 2 = Gd(n_i) dn to first
order, and the bin integral makes sum a_i^2 / 2 equal the integral of Gd over the band exactly.

:func:`profile` gives z(x) in distance (a full car delays its rear axle by wheelbase / speed);
:func:`iso8608` turns it into a time road ``Road`` at a speed. This module imports
:mod:`suspensionlab.road` only inside functions, so ``road.py`` may import it at any point.
"""

from __future__ import annotations

import math

import numpy as np

from ..infra.checks import check_count, check_range
from .profile import Road

#: Reference spatial frequency (cycles/m).
N0 = 0.1
#: The band ISO 8608 reports: the eight octaves centred on 1/64 ... 2 cycles/m, from
#: 2^-6 / sqrt(2) = 0.011 to 2 sqrt(2) = 2.83 cycles/m (wavelengths 90 m to 0.35 m).
N_MIN = 0.011
N_MAX = 2.83
#: The classes and the geometric mean of Gd(n0) for each (m^3): 16e-6 * 4^k.
CLASSES = "ABCDEFGH"
GD0 = {c: 16e-6 * 4.0**k for k, c in enumerate(CLASSES)}
#: Default samples per shortest wavelength 1 / n_max: the road's spline then errs by at most
#: 1e-4 of the top component's amplitude in z and 1.5e-3 of its slope (docs/roads.md).
SAMPLES_PER_WAVELENGTH = 32
#: Fewest default components (short roads still get a dense, Gaussian-looking spectrum).
MIN_COMPONENTS = 256
#: Work refused up front: samples, components, and components x samples.
MAX_SAMPLES = 4_000_000
MAX_COMPONENTS = 1_000_000
MAX_WORK = 2_000_000_000
#: Speeds above this (m/s) are refused: 100 m/s is 360 km/h (a km/h value given as m/s?).
MAX_SPEED = 100.0

_BLOCK = 1024  # synthesis block: samples per block and components per chunk


# --------------------------------------------------------------------------- validation


def speed_value(name: str, value: object) -> float:
    """A vehicle speed in m/s: 0 < v <= 100 (a larger value is likely km/h).

    Parameters
    ----------
    name : str
        The argument's name, for the message.
    value : object
        The speed, m/s.
    """
    v = check_range(name, value, gt=0.0)
    if v > MAX_SPEED:
        raise ValueError(f"{name} must be <= {MAX_SPEED:g} m/s (got {v:g}; 100 m/s is 360 km/h: "
                         "give the speed in m/s)")
    return v


def class_name(value: object) -> str:
    """The class letter A-H of ``value`` (case-insensitive), or a one-line error.

    Parameters
    ----------
    value : object
        A class letter (str, any case, surrounding spaces ignored).
    """
    if isinstance(value, str) and value.strip().upper() in GD0:
        return value.strip().upper()
    raise ValueError(f"ISO 8608 road class must be one of A-H (got {value!r})")


# --------------------------------------------------------------------------- the spectrum

def gd0(cls: str) -> float:
    """Gd(n0) of a class (m^3): the geometric mean of the class, 16e-6 * 4^k for A, B, ..."""
    return GD0[class_name(cls)]


def class_bounds(cls: str) -> tuple[float, float]:
    """Lower and upper limits of Gd(n0) for a class (m^3): half and twice its geometric mean.

    ISO 8608 gives class A no lower limit and class H no upper limit: 0 and inf here.
    """
    c = class_name(cls)
    g = GD0[c]
    return (0.0 if c == "A" else g / 2.0, math.inf if c == "H" else 2.0 * g)


def _waviness(w: object) -> float:
    return check_range("waviness w", w, gt=0.0, le=5.0)


def psd(n: np.ndarray | float, road_class: str, w: float = 2.0) -> np.ndarray:
    """ISO 8608 displacement PSD Gd(n) = Gd(n0) (n / n0)^-w (m^3 = m^2 / (cycles/m)).

    Parameters
    ----------
    n : array_like
        Spatial frequencies (cycles/m), finite and > 0.
    road_class : str
        "A" ... "H" (case-insensitive).
    w : float
        Waviness, 0 < w <= 5 (ISO 8608: 2).

    Returns
    -------
    numpy.ndarray
        Gd(n), one-sided, the shape of ``n``.
    """
    g = gd0(road_class)
    w = _waviness(w)
    nn = np.asarray(n, dtype=float)
    if nn.size == 0 or not np.all(np.isfinite(nn)) or not np.all(nn > 0):
        raise ValueError("spatial frequency n must be finite and > 0 cycles/m")
    return g * (nn / N0) ** (-w)


def band_integral(road_class: str, n_lo: np.ndarray | float, n_hi: np.ndarray | float,
                  w: float = 2.0) -> np.ndarray:
    """The integral of Gd(n) from n_lo to n_hi (m^2): the variance a band holds.

    Parameters
    ----------
    road_class : str
        ISO 8608 class letter, A-H.
    n_lo, n_hi : float or ndarray
        The band's edges, cycles/m.
    w : float
        Waviness, the PSD's exponent: Gd(n) = Gd(n0) (n / n0)^-w (ISO 8608: 2).
    """
    g = gd0(road_class)
    w = _waviness(w)
    lo = np.asarray(n_lo, dtype=float)
    hi = np.asarray(n_hi, dtype=float)
    if abs(w - 1.0) < 1e-12:
        return g * N0 * np.log(hi / lo)
    return g * N0**w * (hi ** (1.0 - w) - lo ** (1.0 - w)) / (1.0 - w)


def _band(n_min: object, n_max: object) -> tuple[float, float]:
    lo = check_range("n_min", n_min, gt=0.0)
    hi = check_range("n_max", n_max, gt=0.0, le=1000.0)
    if not hi > lo:
        raise ValueError(f"need n_min < n_max (got n_min = {lo:g}, n_max = {hi:g} cycles/m)")
    return lo, hi


def default_components(length: float, n_min: float = N_MIN, n_max: float = N_MAX) -> int:
    """The default number of components: bins no wider than 1 / length, at least 256.

    dn <= 1 / length keeps the sum from repeating within the road (its beat period is 1 / dn)
    and puts at least one component in every frequency bin a record of that length resolves.

    Parameters
    ----------
    length : float
        Length of the road, m.
    n_min, n_max : float
        The band of spatial frequencies, cycles/m.
    """
    return max(MIN_COMPONENTS, math.ceil((n_max - n_min) * length - 1e-9))


def components(road_class: str, n_min: float = N_MIN, n_max: float = N_MAX,
               n_components: int = 1000, w: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies n_i (cycles/m) and amplitudes a_i (m) of the harmonic sum.

    N equal bins of [n_min, n_max]; n_i is the centre of bin i and a_i = sqrt(2 G_i), G_i the
    integral of Gd over the bin, so sum a_i^2 / 2 is the band's variance exactly.

    Parameters
    ----------
    road_class : str
        ISO 8608 class letter, A-H.
    n_min, n_max : float
        The band of spatial frequencies, cycles/m.
    n_components : int
        The number N of equal bins (components), >= 1.
    w : float
        Waviness, the PSD's exponent: Gd(n) = Gd(n0) (n / n0)^-w (ISO 8608: 2).
    """
    lo, hi = _band(n_min, n_max)
    n = check_count("n_components", n_components, ge=1)
    if n > MAX_COMPONENTS:
        raise ValueError(f"n_components = {n} is too many (at most {MAX_COMPONENTS})")
    edges = np.linspace(lo, hi, n + 1)
    centres = 0.5 * (edges[:-1] + edges[1:])
    amps = np.sqrt(2.0 * band_integral(road_class, edges[:-1], edges[1:], w))
    return centres, amps


# --------------------------------------------------------------------------- synthesis

def _phases(seed: object, phases: object, n: int | None) -> np.ndarray:
    s = check_count("seed", seed)
    if phases is None:
        return np.random.Generator(np.random.PCG64(s)).uniform(0.0, 2.0 * math.pi, n)
    if isinstance(phases, (str, bytes)):
        raise ValueError("phases must be an array of numbers (radians), not a string")
    try:
        ph = np.asarray(phases)
    except (TypeError, ValueError):
        raise ValueError("phases must be a 1-D array of numbers (radians)") from None
    if ph.dtype == bool or not np.issubdtype(ph.dtype, np.number) or np.iscomplexobj(ph):
        raise ValueError(f"phases must be real numbers in radians (got dtype {ph.dtype})")
    ph = ph.astype(float)
    if ph.ndim != 1 or ph.size == 0:
        raise ValueError(f"phases must be a non-empty 1-D array (got shape {ph.shape})")
    if n is not None and ph.size != n:
        raise ValueError(f"phases has {ph.size} values but n_components = {n}; give one "
                         "phase per component")
    bad = np.flatnonzero(~np.isfinite(ph))
    if bad.size:
        raise ValueError(f"phases[{bad[0]}] is not finite ({ph[bad[0]]})")
    return ph


def synthesize(n: np.ndarray, a: np.ndarray, phi: np.ndarray, h: float, m: int) -> np.ndarray:
    """z at x_j = j h, j < m, as blocked complex matrix products.

    x_j = (b B + r) h: e^{i 2 pi n x_j} = e^{i 2 pi n b B h} e^{i 2 pi n r h}, so the sum is
    (blocks x components) @ (components x B), with every phase computed directly (no
    recurrence, so no drift along the road).

    Parameters
    ----------
    n : ndarray
        The components' spatial frequencies, cycles/m.
    a : ndarray
        Their amplitudes, m.
    phi : ndarray
        Their phases, rad.
    h : float
        Sample spacing, m.
    m : int
        Number of samples.
    """
    bsz = min(_BLOCK, math.isqrt(m - 1) + 1)  # ~sqrt(m): as few exponentials as possible
    nb = -(-m // bsz)
    r = np.arange(bsz) * h
    xb = np.arange(nb) * (bsz * h)
    z = np.zeros(nb * bsz)
    for k in range(0, n.size, _BLOCK):
        nk, ak, pk = n[k:k + _BLOCK], a[k:k + _BLOCK], phi[k:k + _BLOCK]
        e = np.exp(2j * math.pi * np.outer(nk, r))
        c = ak * np.exp(1j * (2.0 * math.pi * np.outer(xb, nk) + pk))
        z += (c @ e).real.ravel()
    return z[:m]


def slope(n: np.ndarray, a: np.ndarray, phi: np.ndarray, x: float) -> float:
    """dz/dx of the harmonic sum at one x (m/m).

    Parameters
    ----------
    n : ndarray
        The components' spatial frequencies, cycles/m.
    a : ndarray
        Their amplitudes, m.
    phi : ndarray
        Their phases, rad.
    x : float
        Position along the road, m.
    """
    return float(-np.sum(a * 2.0 * math.pi * n * np.sin(2.0 * math.pi * n * x + phi)))


def plan_profile(road_class: str, length: object, seed: object, n_min: object, n_max: object,
          n_components: object, dx: object, phases: object, w: object):
    """Validate everything once, refuse oversized work, return the synthesis inputs.

    Parameters
    ----------
    road_class, length, seed, n_min, n_max, n_components, dx, phases, w
        The arguments of :func:`profile`, as given (checked here).
    """
    road_class = class_name(road_class)
    lo, hi = _band(n_min, n_max)
    w = _waviness(w)
    length = check_range("length (m)", length, gt=0.0)
    dx_max = 1.0 / (4.0 * hi)
    dx = (1.0 / (SAMPLES_PER_WAVELENGTH * hi) if dx is None
          else check_range("dx (m)", dx, gt=0.0, le=dx_max))
    s = check_count("seed", seed)
    given = None
    if phases is not None:  # the caller's array: check it before sizing anything on it
        given = _phases(s, phases, None if n_components is None
                        else check_count("n_components", n_components, ge=1))
    n_comp = (given.size if given is not None
              else default_components(length, lo, hi) if n_components is None
              else check_count("n_components", n_components, ge=1))
    m_float = length / dx + 1.0
    if m_float > MAX_SAMPLES:
        raise ValueError(f"the profile needs {m_float:.4g} samples (length {length:g} m / dx "
                         f"{dx:g} m); at most {MAX_SAMPLES}: shorten the road or raise dx")
    m = max(2, math.ceil(length / dx - 1e-9) + 1)
    if n_comp > MAX_COMPONENTS:
        raise ValueError(f"n_components = {n_comp} is too many (at most {MAX_COMPONENTS})")
    if n_comp * m > MAX_WORK:
        raise ValueError(f"{n_comp} components x {m} samples = {n_comp * m:.3g} terms is too "
                         f"much work (at most {MAX_WORK:.3g}): use fewer components or a "
                         "shorter road")
    ph = given if given is not None else _phases(s, None, n_comp)
    nf, amp = components(road_class, lo, hi, n_comp, w)
    h = length / (m - 1)
    return nf, amp, ph, h, m


def profile(road_class: str, length: float, seed: int = 0, n_min: float = N_MIN,
            n_max: float = N_MAX, n_components: int | None = None, dx: float | None = None,
            phases: np.ndarray | None = None, w: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """An ISO 8608 road profile in distance: the harmonic sum on a uniform grid.

    Parameters
    ----------
    road_class : str
        "A" ... "H" (case-insensitive); Gd(n0) is the class's geometric mean.
    length : float
        Road length (m), > 0.
    seed : int
        Seed (>= 0) of NumPy's PCG64 that draws the phases; unused when ``phases`` is given.
    n_min, n_max : float
        The band (cycles/m); default the ISO 8608 band 0.011-2.83 cycles/m.
    n_components : int, optional
        Number of equal-width bins; default ``default_components(length)`` =
        max(256, ceil((n_max - n_min) length)), or ``len(phases)``.
    dx : float, optional
        Sample spacing (m), at most 1 / (4 n_max); default 1 / (32 n_max) (0.0110 m). The
        grid is x = 0 ... length, so the spacing used is length / ceil(length / dx) <= dx.
    phases : array_like, optional
        One phase (rad) per component, finite; replaces the seeded draw.
    w : float
        Waviness (ISO 8608: 2).

    Returns
    -------
    x, z : numpy.ndarray
        Distance (m) from 0 to ``length`` and elevation (m).
    """
    nf, amp, ph, h, m = plan_profile(road_class, length, seed, n_min, n_max, n_components, dx,
                              phases, w)
    z = synthesize(nf, amp, ph, h, m)
    return np.arange(m) * h, z


def iso8608(road_class: str, speed: float, length: float, seed: int = 0,
            n_min: float = N_MIN, n_max: float = N_MAX, n_components: int | None = None,
            dx: float | None = None, phases: np.ndarray | None = None, w: float = 2.0,
            t0: float = 0.0) -> Road:
    """An ISO 8608 random road driven at ``speed``: xr(t) = z(speed (t - t0)) - z(0).

    The profile of :func:`profile` (same arguments, same z) is sampled every ``dx`` and
    stored as a C2 cubic spline table in time, clamped to the exact end slopes; vr is the
    spline's derivative. With the default dx its error is below 1e-4 of the top component's
    amplitude in xr and 1.5e-3 of its velocity amplitude in vr (docs/roads.md). The table is
    built here rather than by ``road.from_samples`` so that its accuracy does not depend on
    that function's interpolant (a shape-preserving PCHIP errs by ~1 % in vr on such data).
    The road is flat (xr = vr = 0) before t0 and holds its last value after
    t0 + length / speed; z(0) is subtracted so that xr starts at 0 (vr starts at
    speed * dz/dx(0): the wheel rolls from flat ground onto the profile's slope).

    Parameters
    ----------
    road_class, length, seed, n_min, n_max, n_components, dx, phases, w
        As in :func:`profile`.
    speed : float
        Vehicle speed (m/s), 0 < speed <= 100.
    t0 : float
        When the wheel reaches x = 0 (s), >= 0. A rear axle a wheelbase L behind sees the same
        road with t0 + L / speed.

    Returns
    -------
    Road
        A table road named e.g. ``iso8608-C-20mps-200m-seed0``.
    """
    from scipy.interpolate import CubicSpline


    cls = class_name(road_class)
    v = speed_value("speed (m/s)", speed)
    t0 = check_range("t0 (s)", t0, ge=0.0, le=1e6)
    nf, amp, ph, h, m = plan_profile(cls, length, seed, n_min, n_max, n_components, dx, phases, w)
    z = synthesize(nf, amp, ph, h, m)
    t = t0 + np.arange(m) * (h / v)
    if not np.all(np.diff(t) > 0):
        raise ValueError(f"t0 = {t0:g} s is too large for a time step of {h / v:.3g} s")
    # C2 cubic spline through the exact samples, clamped to the exact end slopes (vr = v dz/dx)
    ends = ((1, v * slope(nf, amp, ph, 0.0)), (1, v * slope(nf, amp, ph, (m - 1) * h)))
    spline = CubicSpline(t, z - z[0], bc_type=ends)
    length = float(length)
    tag = "phases" if phases is not None else f"seed{int(seed)}"
    name = f"iso8608-{cls}-{v:g}mps-{length:g}m-{tag}"
    desc = (f"ISO 8608 class {cls} (Gd(n0) = {GD0[cls]:.4g} m^3, w = {float(w):g}) at "
            f"{v:g} m/s over {length:g} m ({t0:g}-{t[-1]:g} s), "
            + ("explicit phases" if phases is not None else f"seed {int(seed)}")
            + f", {nf.size} components in {float(n_min):g}-{float(n_max):g} cycles/m, "
              f"dx = {h:.4g} m")
    return Road(name, table_t=t, table_c=np.ascontiguousarray(spline.c), description=desc)


# --------------------------------------------------------------------------- classification

def classify(x: np.ndarray, z: np.ndarray, n_min: float = N_MIN, n_max: float = N_MAX,
             w: float = 2.0) -> tuple[str, float]:
    """The ISO 8608 class of a measured or generated profile, and its fitted Gd(n0) (m^3).

    The Welch PSD of z (Hann segments of a quarter of the record, half overlap) is averaged in
    one-third-octave bands inside [n_min, n_max] (and above 2 / segment length); Gd(n0) is the
    log-mean of G_band (n_band / n0)^w, the least-squares fit of a line of slope -w on log
    axes. The class is the one whose limits contain that Gd(n0). On generated profiles the fit
    reads 1.04-1.06 x the class's Gd(n0) (docs/roads.md).

    Parameters
    ----------
    x : ndarray
        Positions along the road, m, uniformly spaced and increasing (>= 64 samples).
    z : ndarray
        Heights at ``x``, m.
    n_min, n_max : float
        The band of spatial frequencies, cycles/m.
    w : float
        Waviness, the PSD's exponent: Gd(n) = Gd(n0) (n / n0)^-w (ISO 8608: 2).
    """
    from scipy.signal import welch

    lo, hi = _band(n_min, n_max)
    w = _waviness(w)
    xx = np.asarray(x, dtype=float)
    zz = np.asarray(z, dtype=float)
    if xx.ndim != 1 or xx.shape != zz.shape or xx.size < 64:
        raise ValueError("classify: need x and z of equal length, 1-D, >= 64 samples")
    if not (np.all(np.isfinite(xx)) and np.all(np.isfinite(zz))):
        raise ValueError("classify: non-finite value in x or z")
    d = np.diff(xx)
    h = float(np.mean(d))
    if not h > 0 or np.max(np.abs(d - h)) > 1e-6 * h:
        raise ValueError("classify: x must be uniformly spaced and increasing")
    seg = 2 ** int(math.floor(math.log2(xx.size / 4))) if xx.size >= 256 else xx.size
    f, p = welch(zz, fs=1.0 / h, nperseg=seg, detrend="constant")
    lo = max(lo, 2.0 / (seg * h))
    hi = min(hi, 0.4 / h)
    if not hi > lo * 2 ** (1 / 3):
        raise ValueError(f"classify: the record ({xx[-1] - xx[0]:g} m at dx {h:g} m) does not "
                         f"resolve the band {n_min:g}-{n_max:g} cycles/m")
    est = []
    edge = lo
    while edge * 2 ** (1 / 3) <= hi * (1 + 1e-12):
        top = edge * 2 ** (1 / 3)
        sel = (f >= edge) & (f < top)
        if np.any(sel):
            nc = math.sqrt(edge * top)
            est.append(float(np.mean(p[sel])) * (nc / N0) ** w)
        edge = top
    # log-mean; a band with no content at all (a flat record) makes Gd(n0) = 0: class A
    g = math.exp(float(np.mean(np.log(est)))) if min(est) > 0 else 0.0
    for c in CLASSES:
        low, up = class_bounds(c)
        if low <= g < up:
            return c, g
    return "H", g  # unreachable: the bounds cover [0, inf)
