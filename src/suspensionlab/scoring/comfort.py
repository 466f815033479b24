"""ISO 2631-1:1997 whole-body vibration evaluation (docs/comfort.md).

The frequency weightings of ISO 2631-1 Annex A, as ISO 8041-1:2017 defines them, are the
product of four analogue sections (s = j 2 pi f, w_i = 2 pi f_i):

- band-limiting high pass  Hh = s^2 / (s^2 + w1 s / Q1 + w1^2),       Q1 = 1/sqrt(2)
- band-limiting low pass   Hl = w2^2 / (s^2 + w2 s / Q2 + w2^2),      Q2 = 1/sqrt(2)
- a-v transition           Ht = (1 + s / w3) / (1 + s / (Q4 w4) + s^2 / w4^2)
- upward step              Hs = (s^2 + w5 s / Q5 + w5^2) / (s^2 + w6 s / Q6 + w6^2)

times a gain K (:data:`PARAMETERS`). Hs is 0.5 = (f5/f6)^2 below f5 and 1 above f6, so Wk is
about 0.5 at 1 Hz and 1.05 at 6.3 Hz: the absolute level is checked against the ISO 8041-1
Annex B table in the tests, not only the shape.

Each section is realised as one second-order section of a causal IIR filter by the bilinear
transform, prewarped at the section's own pole frequency (f1, f2, f4, f6), and the record is
filtered from rest with :func:`scipy.signal.sosfilt` (the ISO 8041-1 signal-burst tables are
computed that way). Near Nyquist a zero-delay digital filter cannot follow the analogue
magnitude and phase, so sample rates below ``8 x f2`` (800 Hz for the whole-body weightings)
are refused: below about 7.2 x f2 the realised Wk leaves the ISO 8041-1 Table 5 tolerances.

The evaluation quantities of ISO 2631-1 clause 6, on the weighted acceleration aw(t) over the
record of duration T = N / fs:

- weighted r.m.s. aw = (1/T integral aw^2 dt)^(1/2)                          (6.1)
- crest factor max|aw| / aw                                                   (6.2.1)
- running r.m.s. with integration time tau (linear, or exponential), and its
  maximum, the maximum transient vibration value MTVV                       (6.3.1)
- vibration dose value VDV = (integral aw^4 dt)^(1/4) in m/s^1.75            (6.3.2)
- the basic method is normally sufficient for crest factors <= 9 (6.2.1); the additional
  methods matter once MTVV / aw > 1.5 or VDV / (aw T^(1/4)) > 1.75 (6.3.3).

Every function takes the acceleration ``a`` (m/s^2, 1-D) and its sample rate ``fs`` (Hz);
``weighting`` is one of :data:`NAMES` or ``None`` for the unweighted signal.

>>> import numpy as np
>>> from suspensionlab.scoring.comfort import evaluate, weighting
>>> round(float(abs(weighting("Wk", 10 ** 0.8))), 3)  # ISO 8041-1 Table B.8, band 6.31 Hz
1.054
>>> t = np.arange(20_000) / 1000.0                      # 20 s at 1 kHz
>>> r = evaluate(np.sin(2 * np.pi * 10 ** 0.8 * t), 1000.0)
>>> round(r["aw_rms"], 3), r["basic_method_sufficient"]  # 1.054 / sqrt(2) after the transient
(0.745, True)
"""

from __future__ import annotations

import math
import numbers
from functools import lru_cache
from typing import Any, Literal, NamedTuple

import numpy as np
from scipy import signal

__all__ = ["NAMES", "PARAMETERS", "WeightingParameters", "MIN_FS_FACTOR", "CREST_FACTOR_LIMIT",
           "MTVV_RATIO_LIMIT", "VDV_RATIO_LIMIT", "weighting", "weighting_sos",
           "min_sample_rate", "weight", "wk", "weighted_rms", "vdv", "running_rms", "mtvv",
           "crest_factor", "evaluate"]

_INF = math.inf
_SQRT_HALF = 1.0 / math.sqrt(2.0)


class WeightingParameters(NamedTuple):
    """The ISO 8041-1 Table 3 parameters of one weighting (Hz, dimensionless).

    Parameters
    ----------
    f1 : float
        Corner of the band-limiting high-pass, Hz.
    f2 : float
        Corner of the band-limiting low-pass, Hz.
    f3, f4 : float
        The acceleration-velocity transition, Hz (infinite: the factor is dropped).
    q4 : float
        Its quality factor.
    f5, f6 : float
        The upward step, Hz (infinite: the factor is dropped).
    q5, q6 : float
        Its quality factors.
    k : float
        The gain (dimensionless).
    """

    f1: float
    f2: float
    f3: float
    f4: float
    q4: float
    f5: float
    q5: float
    f6: float
    q6: float
    k: float


#: ISO 8041 Table 3, as reproduced in the Larson Davis HVM200 Reference Manual, Table 3.1
#: ("source: ISO 8041"). Every value is checked by the tests against the ISO 8041-1:2017
#: Annex B tables (factor to 4 significant figures, phase to its printed rounding).
#: Infinite f3..f6 drop the factor; Q1 = Q2 = 1/sqrt(2) (Butterworth) throughout. The
#: hand-arm Wh (ISO 5349) is not a whole-body weighting and is left out.
PARAMETERS: dict[str, WeightingParameters] = {
    "Wb": WeightingParameters(0.4, 100.0, 16.0, 16.0, 0.55, 2.5, 0.9, 4.0, 0.95, 1.024),
    "Wc": WeightingParameters(0.4, 100.0, 8.0, 8.0, 0.63, _INF, 1.0, _INF, 1.0, 1.0),
    "Wd": WeightingParameters(0.4, 100.0, 2.0, 2.0, 0.63, _INF, 1.0, _INF, 1.0, 1.0),
    "We": WeightingParameters(0.4, 100.0, 1.0, 1.0, 0.63, _INF, 1.0, _INF, 1.0, 1.0),
    "Wf": WeightingParameters(0.08, 0.63, _INF, 0.25, 0.86, 0.0625, 0.80, 0.10, 0.80, 1.0),
    "Wj": WeightingParameters(0.4, 100.0, _INF, _INF, 1.0, 3.75, 0.91, 5.32, 0.91, 1.0),
    "Wk": WeightingParameters(0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91, 1.0),
    "Wm": WeightingParameters(10.0 ** -0.1, 100.0, 1.0 / (0.028 * 2.0 * math.pi),
                              1.0 / (0.028 * 2.0 * math.pi), 0.5, _INF, 1.0, _INF, 1.0, 1.0),
}
#: The weighting names accepted (``None`` means unweighted).
NAMES: tuple[str, ...] = tuple(PARAMETERS)

#: The lowest sample rate accepted is MIN_FS_FACTOR x f2 (800 Hz for the whole-body weightings,
#: 5.04 Hz for Wf). Measured (docs/comfort.md): the realised weightings meet ISO 8041-1 Table 5
#: from 7.2-7.6 f2 up; at 8 f2 Wk uses 60 % of the magnitude and 79 % of the phase tolerance.
MIN_FS_FACTOR = 8.0

#: ISO 2631-1 6.2.1: the basic method is normally sufficient for crest factors <= 9.
CREST_FACTOR_LIMIT = 9.0
#: ISO 2631-1 6.3.3: the additional methods matter once MTVV / aw exceeds 1.5 ...
MTVV_RATIO_LIMIT = 1.5
#: ... or VDV / (aw T^(1/4)) exceeds 1.75.
VDV_RATIO_LIMIT = 1.75


# --------------------------------------------------------------------------- validation

def _name(name: object) -> str | None:
    if name is None:
        return None
    if not isinstance(name, str):
        raise ValueError(f"weighting must be one of {', '.join(NAMES)} or None "
                         f"(got {name!r} of type {type(name).__name__})")
    if name not in PARAMETERS:
        raise ValueError(f"weighting must be one of {', '.join(NAMES)} or None (got {name!r})")
    return name


def _real(label: str, value: object, unit: str) -> float:
    """A finite real number > 0 (never a bool, a string or an array)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ValueError(f"{label} must be a number in {unit} "
                         f"(got {value!r} of type {type(value).__name__})")
    v = float(value)
    if not math.isfinite(v) or v <= 0.0:
        raise ValueError(f"{label} must be a finite number > 0 {unit} (got {value!r})")
    return v


def min_sample_rate(name: str | None) -> float:
    """The lowest sample rate :func:`weight` accepts for a weighting.

    Parameters
    ----------
    name : str or None
        One of :data:`NAMES`, or None (unweighted).

    Returns
    -------
    float
        ``MIN_FS_FACTOR`` x the band-limiting upper frequency f2 in Hz (800 Hz for Wk,
        5.04 Hz for Wf); 0 for None.
    """
    nm = _name(name)
    return 0.0 if nm is None else MIN_FS_FACTOR * PARAMETERS[nm].f2


def _fs(fs: object, name: str | None) -> float:
    v = _real("fs", fs, "Hz")
    lo = min_sample_rate(name)
    if v < lo:
        raise ValueError(
            f"fs = {v:g} Hz is below the minimum {lo:g} Hz for {name} ({MIN_FS_FACTOR:g} x its "
            f"f2 = {PARAMETERS[name].f2:g} Hz; below it the digital weighting leaves the "
            f"ISO 8041-1 tolerances): resample the record to >= {lo:g} Hz first, e.g. with "
            f"scipy.signal.resample_poly")
    return v


def _signal(a: object) -> np.ndarray:
    """The acceleration record as a finite 1-D float64 array of at least 2 samples."""
    if isinstance(a, (str, bytes)):
        raise ValueError("a must be a 1-D array of accelerations in m/s^2, not a string")
    if isinstance(a, (list, tuple)) and any(isinstance(x, (bool, np.bool_, str, bytes))
                                            for x in a):
        raise ValueError("a must hold numbers (accelerations in m/s^2), not bools or strings")
    try:
        arr = np.asarray(a)
    except (TypeError, ValueError):  # e.g. ragged nested lists
        raise ValueError("a must be a 1-D array of accelerations in m/s^2") from None
    if arr.dtype.kind not in "iuf":
        raise ValueError(f"a must hold real numbers (accelerations in m/s^2), "
                         f"got dtype {arr.dtype}")
    if arr.ndim != 1:
        raise ValueError(f"a must be 1-D (got shape {arr.shape}); evaluate each axis "
                         f"separately")
    if arr.size < 2:
        raise ValueError(f"a is too short: {arr.size} sample(s), at least 2 are needed")
    arr = np.asarray(arr, dtype=np.float64)
    bad = ~np.isfinite(arr)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"a[{i}] = {arr[i]} is not finite: every sample must be a finite "
                         f"number")
    return arr


def _tau(tau: object, fs: float, n: int) -> int:
    """The running-r.m.s. window in samples, checked against the record length."""
    t = _real("tau", tau, "s")
    m = int(round(t * fs))
    if m < 1:
        raise ValueError(f"tau = {t:g} s is shorter than one sample at fs = {fs:g} Hz")
    if n < m:
        raise ValueError(f"a is too short: {n} samples ({n / fs:g} s) is less than one "
                         f"integration time tau = {t:g} s ({m} samples)")
    return m


# --------------------------------------------------------------------------- design

def _sections(name: str, band_limiting_only: bool = False
              ) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """The analogue sections (b, a) in descending powers of s, with their prewarp frequency."""
    p = PARAMETERS[name]
    w = [2.0 * math.pi * x for x in (p.f1, p.f2, p.f3, p.f4, p.f5, p.f6)]
    w1, w2, w3, w4, w5, w6 = w
    out = [(np.array([1.0, 0.0, 0.0]), np.array([1.0, w1 / _SQRT_HALF, w1 * w1]), p.f1),
           (np.array([w2 * w2]), np.array([1.0, w2 / _SQRT_HALF, w2 * w2]), p.f2)]
    if band_limiting_only:
        return out
    if math.isfinite(w4):
        num = np.array([w4 * w4 / w3, w4 * w4]) if math.isfinite(w3) else np.array([w4 * w4])
        out.append((num, np.array([1.0, w4 / p.q4, w4 * w4]), p.f4))
    if math.isfinite(w6):
        out.append((np.array([1.0, w5 / p.q5, w5 * w5]), np.array([1.0, w6 / p.q6, w6 * w6]),
                    p.f6))
    return out


def _analogue(name: str, f: np.ndarray, band_limiting_only: bool = False) -> np.ndarray:
    s = 2j * np.pi * f
    h = np.ones(f.shape, dtype=complex)
    for b, a, _ in _sections(name, band_limiting_only):
        h *= np.polyval(b, s) / np.polyval(a, s)
    return h if band_limiting_only else PARAMETERS[name].k * h


@lru_cache(maxsize=64)
def _sos(name: str, fs: float, band_limiting_only: bool = False) -> np.ndarray:
    rows = []
    for b, a, fw in _sections(name, band_limiting_only):
        # Prewarp: H(s r) with r = w / (2 fs tan(w / 2 fs)) puts the analogue value at fw
        # exactly onto the digital frequency fw.
        ww = 2.0 * math.pi * fw
        r = ww / (2.0 * fs * math.tan(ww / (2.0 * fs)))
        bz, az = signal.bilinear(b * r ** np.arange(b.size - 1, -1, -1),
                                 a * r ** np.arange(a.size - 1, -1, -1), fs)
        rows.append(np.concatenate([np.pad(bz, (3 - bz.size, 0)), az]))
    sos = np.array(rows)
    if not band_limiting_only:
        sos[0, :3] *= PARAMETERS[name].k
    return sos  # cached: never hand it out (weighting_sos returns a copy)


def weighting(name: str | None, f: Any) -> np.ndarray:
    """The complex frequency response of an ISO 8041-1 / ISO 2631 weighting (analogue).

    Parameters
    ----------
    name : str or None
        One of :data:`NAMES` ("Wk" vertical, "Wd" horizontal, "We" rotational, "Wc", "Wf",
        "Wb", "Wj", "Wm"); None gives 1.
    f : float or array_like
        Frequencies in Hz, finite and >= 0.

    Returns
    -------
    numpy.ndarray
        Complex response, the shape of ``f``; ``abs`` is the weighting factor and ``angle``
        the phase (ISO 8041-1 Annex B tabulates both).
    """
    nm = _name(name)
    if isinstance(f, (str, bytes, bool, np.bool_)):
        raise ValueError(f"f must be frequencies in Hz (got {f!r})")
    try:
        ff = np.asarray(f)
    except (TypeError, ValueError):
        raise ValueError("f must be real frequencies in Hz") from None
    if ff.dtype.kind not in "iuf":
        raise ValueError(f"f must be real frequencies in Hz (got dtype {ff.dtype})")
    ff = ff.astype(np.float64)
    bad = ~np.isfinite(ff) | (ff < 0)
    if bad.any():
        raise ValueError(f"f must be finite and >= 0 Hz (got {float(ff[bad].flat[0])!r})")
    if nm is None:
        return np.ones(ff.shape, dtype=complex)
    return _analogue(nm, ff)


def weighting_sos(name: str, fs: float) -> np.ndarray:
    """The digital realisation of a weighting as second-order sections.

    Parameters
    ----------
    name : str
        One of :data:`NAMES`.
    fs : float
        Sample rate in Hz, at least :func:`min_sample_rate`.

    Returns
    -------
    numpy.ndarray
        A (n_sections, 6) array (a copy) for :func:`scipy.signal.sosfilt`;
        :func:`scipy.signal.sosfreqz` of it is the response :func:`weight` applies.
    """
    nm = _name(name)
    if nm is None:
        raise ValueError("weighting_sos needs a weighting name: None is no filter")
    return _sos(nm, _fs(fs, nm)).copy()


# --------------------------------------------------------------------------- evaluation

def weight(a: Any, fs: float, name: str | None = "Wk") -> np.ndarray:
    """The frequency-weighted acceleration aw(t) of the record ``a`` sampled at ``fs`` Hz.

    A causal IIR filter started from rest (the record is taken to be preceded by zeros),
    so a record that starts with an offset carries the band-limiting transient of the
    0.4 Hz high pass (down to 1 % after about 2.6 s).

    Parameters
    ----------
    a : array_like
        Acceleration in m/s^2 (rad/s^2 for We), 1-D, finite, at least 2 samples.
    fs : float
        Sample rate in Hz, at least :func:`min_sample_rate` (800 Hz for Wk).
    name : str or None
        The weighting (:data:`NAMES`); None returns the record unweighted.

    Returns
    -------
    numpy.ndarray
        aw in the unit of ``a``, same length.
    """
    x = _signal(a)
    nm = _name(name)
    v = _fs(fs, nm)
    if nm is None:
        return x.copy()
    return signal.sosfilt(_sos(nm, v), x)


def wk(a: Any, fs: float) -> np.ndarray:
    """The Wk-weighted (vertical, ISO 2631-1) acceleration of ``a`` sampled at ``fs`` Hz.

    Shorthand for ``weight(a, fs, "Wk")``: ``a`` in m/s^2 (1-D), ``fs`` >= 800 Hz; returns
    aw in m/s^2, same length.

    Parameters
    ----------
    a : array_like
        The acceleration, m/s^2, 1-D.
    fs : float
        Its sample rate, Hz (>= 800 Hz, :func:`min_sample_rate`).
    """
    return weight(a, fs, "Wk")


def weighted_rms(a: Any, fs: float, weighting: str | None = "Wk") -> float:
    """The frequency-weighted r.m.s. acceleration aw (ISO 2631-1 6.1).

    aw = (1/T integral_0^T aw(t)^2 dt)^(1/2) with T = N / fs (rectangle rule).

    Parameters
    ----------
    a, fs
        As for :func:`weight`.
    weighting : str or None
        One of :data:`NAMES`, or None for the plain r.m.s.

    Returns
    -------
    float
        aw in m/s^2.
    """
    aw = weight(a, fs, weighting)
    return float(np.sqrt(np.mean(aw * aw)))


def vdv(a: Any, fs: float, weighting: str | None = "Wk") -> float:
    """The vibration dose value VDV = (integral_0^T aw^4 dt)^(1/4) (ISO 2631-1 6.3.2).

    Parameters
    ----------
    a, fs, weighting
        As for :func:`weighted_rms`.

    Returns
    -------
    float
        VDV in m/s^1.75 (rectangle rule, dt = 1/fs).
    """
    aw = weight(a, fs, weighting)
    aw2 = aw * aw
    return float((np.sum(aw2 * aw2) / float(fs)) ** 0.25)


def _linear_ms(aw2: np.ndarray, m: int) -> np.ndarray:
    """Mean of aw^2 over the last m samples, the record preceded by zeros."""
    c = np.concatenate([[0.0], np.cumsum(aw2)])
    lag = np.concatenate([np.zeros(m), c[: c.size - m]])
    # max(., 0): the difference of two cumulative sums may round a few ulps below zero
    return np.maximum(c[1:] - lag[1:], 0.0) / m


def _exponential_ms(aw2: np.ndarray, tau_samples: float) -> np.ndarray:
    """d(ms)/dt = (aw^2 - ms) / tau from ms = 0, exact for aw^2 held over each sample."""
    alpha = math.exp(-1.0 / tau_samples)
    return signal.lfilter([1.0 - alpha], [1.0, -alpha], aw2)


def running_rms(a: Any, fs: float, weighting: str | None = "Wk", tau: float = 1.0,
                method: Literal["linear", "exponential"] = "linear") -> np.ndarray:
    """The running r.m.s. aw(t0) of ISO 2631-1 6.3.1, one value per sample (m/s^2).

    ``method="linear"``: aw(t0) = (1/tau integral_{t0-tau}^{t0} aw^2 dt)^(1/2), the mean over
    the last round(tau fs) samples. ``"exponential"``: aw(t0) = (1/tau integral_{-inf}^{t0}
    aw^2 exp((t - t0)/tau) dt)^(1/2). The record is taken to be preceded by zeros (a meter
    switched on at t = 0), and must be at least ``tau`` long.

    Parameters
    ----------
    a, fs, weighting
        As for :func:`weighted_rms`.
    tau : float
        Integration time in s (1 s, "slow", is ISO 2631-1's recommendation for the MTVV).
    method : {"linear", "exponential"}
        The integration of ISO 2631-1 6.3.1.

    Returns
    -------
    numpy.ndarray
        aw(t0) in m/s^2 at every sample.
    """
    if method not in ("linear", "exponential"):
        raise ValueError(f"method must be 'linear' or 'exponential' (got {method!r})")
    aw = weight(a, fs, weighting)
    v = _fs(fs, _name(weighting))
    m = _tau(tau, v, aw.size)
    aw2 = aw * aw
    if method == "linear":
        return np.sqrt(_linear_ms(aw2, m))
    return np.sqrt(_exponential_ms(aw2, float(tau) * v))


def mtvv(a: Any, fs: float, weighting: str | None = "Wk", tau: float = 1.0,
         method: Literal["linear", "exponential"] = "linear") -> float:
    """The maximum transient vibration value MTVV = max_t0 aw(t0) (ISO 2631-1 6.3.1), m/s^2.

    Parameters
    ----------
    a, fs, weighting, tau, method
        As for :func:`running_rms` (linear integration over tau = 1 s by default).

    Returns
    -------
    float
        The maximum of :func:`running_rms`, m/s^2.
    """
    return float(np.max(running_rms(a, fs, weighting, tau, method)))


def crest_factor(a: Any, fs: float, weighting: str | None = "Wk") -> float:
    """The crest factor max|aw| / aw (ISO 2631-1 6.2.1).

    Parameters
    ----------
    a, fs, weighting
        As for :func:`weighted_rms`.

    Returns
    -------
    float
        The crest factor (dimensionless); NaN for an all-zero record.
    """
    aw = weight(a, fs, weighting)
    rms = float(np.sqrt(np.mean(aw * aw)))
    return float(np.max(np.abs(aw))) / rms if rms > 0.0 else math.nan


def evaluate(a: Any, fs: float, weighting: str | None = "Wk", tau: float = 1.0
             ) -> dict[str, Any]:
    """The ISO 2631-1 evaluation of one record, in one pass of the weighting filter.

    Parameters
    ----------
    a, fs, weighting
        As for :func:`weighted_rms`.
    tau : float
        Integration time of the running r.m.s. in s; the record must be at least this long.

    Returns
    -------
    dict
        ``aw_rms`` (m/s^2), ``vdv`` (m/s^1.75), ``mtvv`` (m/s^2, linear running r.m.s. with
        ``tau``), ``mtvv_exp`` (the exponential form), ``peak`` (max|aw|, m/s^2),
        ``crest_factor``, ``mtvv_ratio`` = MTVV / aw, ``vdv_ratio`` = VDV / (aw T^(1/4)),
        ``duration_s`` (T = N / fs), ``weighting``, and the guidance of ISO 2631-1:
        ``crest_factor_ok`` (<= 9, 6.2.1), ``mtvv_ratio_ok`` (<= 1.5) and ``vdv_ratio_ok``
        (<= 1.75, 6.3.3), ``basic_method_sufficient`` (all three). For an all-zero record
        the ratios are NaN and the checks pass.
    """
    x = _signal(a)
    nm = _name(weighting)
    v = _fs(fs, nm)
    m = _tau(tau, v, x.size)
    aw = x.copy() if nm is None else signal.sosfilt(_sos(nm, v), x)
    aw2 = aw * aw
    t = x.size / v
    rms = float(np.sqrt(np.mean(aw2)))
    dose = float((np.sum(aw2 * aw2) / v) ** 0.25)
    top = float(np.sqrt(np.max(_linear_ms(aw2, m))))
    top_exp = float(np.sqrt(np.max(_exponential_ms(aw2, float(tau) * v))))
    peak = float(np.max(np.abs(aw)))
    if rms > 0.0:
        cf, mr, vr = peak / rms, top / rms, dose / (rms * t ** 0.25)
    else:
        cf = mr = vr = math.nan
    ok_cf = not cf > CREST_FACTOR_LIMIT
    ok_m = not mr > MTVV_RATIO_LIMIT
    ok_v = not vr > VDV_RATIO_LIMIT
    return {"aw_rms": rms, "vdv": dose, "mtvv": top, "mtvv_exp": top_exp, "peak": peak,
            "crest_factor": cf, "mtvv_ratio": mr, "vdv_ratio": vr, "duration_s": t,
            "weighting": nm, "crest_factor_ok": ok_cf, "mtvv_ratio_ok": ok_m,
            "vdv_ratio_ok": ok_v, "basic_method_sufficient": ok_cf and ok_m and ok_v}
