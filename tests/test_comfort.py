"""Tests of suspensionlab.scoring.comfort: ISO 2631-1 whole-body vibration evaluation
(docs/comfort.md).

In order of importance: the weightings against the ISO 8041-1:2017 Annex B tables (magnitude
and phase, analogue and digital, within Table 5), the r.m.s., VDV and MTVV against the
ISO 8041-1 saw-tooth burst results (Table 8) and closed forms, properties, and errors.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import signal

from suspensionlab.scoring import comfort

# --------------------------------------------------------------------------- standard data
# ISO 8041-1:2017 Annex B, Tables B.1-B.9: the design-goal weighting factor (4 significant
# figures) and phase (degrees, one continuous branch) at the one-third-octave bands n, centre
# 10^(n/10) Hz. Data from the standard, transcribed from the test data of the MIT-licensed
# phonometry project (github.com/jmrplens/phonometry @ a758a5a, tests/reference_data/vibration.py:
# ISO8041_1_ANNEX_B_FACTORS and ISO8041_1_ANNEX_B_PHASES_DEG), which transcribes the printed
# tables. name: (first band n, factors, phases in degrees).
ANNEX_B: dict[str, tuple[int, tuple[float, ...], tuple[float, ...]]] = {
    "Wb": (-10,
           (0.02494, 0.03941, 0.06198, 0.09645, 0.1464, 0.2113, 0.28, 0.3347, 0.3666,
            0.3808, 0.3853, 0.3864, 0.3916, 0.4168, 0.496, 0.6653, 0.885, 1.026, 1.054,
            1.026, 0.9745, 0.9042, 0.8144, 0.7088, 0.5973, 0.4906, 0.395, 0.3118, 0.2389,
            0.1734, 0.1154, 0.06929, 0.03818, 0.01999, 0.0102, 0.005154, 0.002591),
           (160.0, 154.5, 147.4, 138.1, 126.0, 110.7, 93.14, 75.73, 60.94, 49.84, 42.42,
            38.51, 38.27, 41.76, 46.57, 45.79, 34.64, 17.75, 1.77, -11.94, -24.56, -37.1,
            -49.93, -62.89, -75.75, -88.55, -101.7, -116.0, -132.2, -150.9, -171.3, -191.3,
            -208.5, -222.2, -232.8, -240.8, -247.1)),
    "Wc": (-10,
           (0.06238, 0.09858, 0.1551, 0.2415, 0.3669, 0.5302, 0.7042, 0.8442, 0.9292,
            0.9716, 0.991, 1.0, 1.006, 1.012, 1.017, 1.023, 1.024, 1.013, 0.9739, 0.8941,
            0.7762, 0.6425, 0.5166, 0.4098, 0.3236, 0.2549, 0.2002, 0.1557, 0.1182, 0.08538,
            0.05665, 0.03394, 0.01868, 0.009772, 0.004987, 0.002518, 0.001266),
           (158.8, 153.1, 145.6, 135.8, 123.0, 107.0, 88.38, 69.65, 53.11, 39.64, 28.88,
            20.11, 12.66, 5.957, -0.5318, -7.327, -15.0, -24.1, -34.91, -47.06, -59.37,
            -70.7, -80.61, -89.43, -97.78, -106.4, -115.9, -127.3, -141.2, -158.0, -177.0,
            -195.8, -212.1, -225.1, -235.0, -242.6, -248.5)),
    "Wd": (-10,
           (0.06242, 0.09867, 0.1553, 0.242, 0.3682, 0.533, 0.7097, 0.854, 0.9443, 0.9914,
            1.011, 1.007, 0.9707, 0.8913, 0.7733, 0.6398, 0.5143, 0.4081, 0.3226, 0.255,
            0.2017, 0.1597, 0.1266, 0.1004, 0.07958, 0.06299, 0.04965, 0.03872, 0.02946,
            0.0213, 0.01414, 0.008478, 0.004668, 0.002442, 0.001246, 0.0006293, 0.0003164),
           (157.6, 151.5, 143.6, 133.2, 119.8, 102.8, 83.11, 62.84, 44.21, 27.86, 13.09,
            -1.131, -15.55, -30.06, -43.71, -55.44, -64.89, -72.34, -78.34, -83.39, -87.9,
            -92.2, -96.59, -101.3, -106.8, -113.3, -121.3, -131.4, -144.4, -160.6, -179.0,
            -197.4, -213.4, -226.1, -235.8, -243.3, -249.0)),
    "We": (-10,
           (0.06252, 0.09893, 0.156, 0.2435, 0.3715, 0.5394, 0.7198, 0.8635, 0.9389, 0.9423,
            0.8798, 0.7683, 0.6372, 0.5127, 0.407, 0.3218, 0.2543, 0.2012, 0.1594, 0.1263,
            0.1002, 0.07954, 0.06314, 0.05011, 0.03975, 0.03147, 0.02481, 0.01935, 0.01473,
            0.01065, 0.007071, 0.004239, 0.002334, 0.001221, 0.0006232, 0.0003147,
            0.0001582),
           (155.9, 149.3, 140.8, 129.7, 115.1, 96.68, 74.87, 51.65, 29.04, 7.786, -11.85,
            -29.24, -43.67, -55.05, -63.83, -70.66, -76.11, -80.61, -84.51, -88.06, -91.49,
            -94.99, -98.77, -103.1, -108.1, -114.3, -122.1, -132.1, -145.0, -161.0, -179.3,
            -197.7, -213.6, -226.2, -236.0, -243.4, -249.1)),
    "Wf": (-17,
           (0.02407, 0.03803, 0.06021, 0.09619, 0.1575, 0.2675, 0.4537, 0.6951, 0.9, 1.004,
            0.9928, 0.8501, 0.6149, 0.3884, 0.2225, 0.1157, 0.05434, 0.02352, 0.009705,
            0.003916, 0.001566),
           (160.9, 156.2, 150.6, 143.7, 134.8, 121.4, 99.53, 68.36, 32.06, -5.596, -44.61,
            -85.43, -125.5, -162.1, -195.6, -226.8, -254.6, -277.7, -295.8, -309.8,
            -320.6)),
    "Wj": (-10,
           (0.03099, 0.04897, 0.07703, 0.1199, 0.1821, 0.263, 0.3489, 0.4176, 0.4585,
            0.4776, 0.4844, 0.4851, 0.4832, 0.4819, 0.4889, 0.5246, 0.6251, 0.7948, 0.947,
            1.016, 1.03, 1.026, 1.019, 1.012, 1.006, 1.0, 0.9911, 0.972, 0.9304, 0.8465,
            0.7075, 0.5338, 0.37, 0.2437, 0.1565, 0.09951, 0.06297),
           (159.8, 154.2, 147.0, 137.6, 125.3, 109.9, 92.06, 74.31, 59.02, 47.18, 38.57,
            32.71, 29.31, 28.42, 30.41, 35.14, 39.31, 36.78, 27.42, 17.07, 8.688, 2.043,
            -3.729, -9.33, -15.31, -22.16, -30.43, -40.78, -53.9, -70.15, -88.68, -107.1,
            -123.2, -135.9, -145.7, -153.2, -158.9)),
    "Wk": (-10,
           (0.03121, 0.04931, 0.07756, 0.1207, 0.1832, 0.2644, 0.3504, 0.4188, 0.4588,
            0.4767, 0.4825, 0.4846, 0.4935, 0.5308, 0.6335, 0.8071, 0.9648, 1.039, 1.054,
            1.037, 0.9884, 0.8989, 0.7743, 0.6373, 0.5103, 0.4031, 0.316, 0.2451, 0.1857,
            0.1339, 0.08873, 0.05311, 0.02922, 0.01528, 0.007795, 0.003935, 0.001978),
           (159.8, 154.3, 147.1, 137.7, 125.4, 109.9, 92.2, 74.54, 59.44, 47.96, 40.06,
            35.55, 34.48, 36.45, 37.98, 32.73, 20.35, 6.309, -6.841, -19.73, -33.3, -47.62,
            -61.84, -75.03, -87.02, -98.35, -109.9, -122.7, -137.6, -155.2, -174.8, -194.1,
            -210.7, -224.0, -234.2, -241.9, -247.9)),
    "Wm": (-10,
           (0.01584, 0.0251, 0.03976, 0.06293, 0.09941, 0.1563, 0.243, 0.3684, 0.5304,
            0.7003, 0.8329, 0.9071, 0.9342, 0.9319, 0.9101, 0.8721, 0.8184, 0.7498, 0.6692,
            0.5819, 0.4941, 0.4114, 0.3375, 0.2738, 0.2203, 0.176, 0.1396, 0.1093, 0.08336,
            0.06036, 0.04013, 0.02407, 0.01326, 0.006937, 0.003541, 0.001788, 0.000899),
           (168.7, 165.7, 161.9, 157.1, 150.8, 142.8, 132.2, 118.6, 101.3, 81.4, 61.03,
            42.49, 26.56, 12.83, 0.5459, -10.89, -21.86, -32.52, -42.85, -52.73, -62.07,
            -70.84, -79.15, -87.25, -95.45, -104.2, -114.0, -125.7, -139.8, -156.9, -176.1,
            -195.1, -211.5, -224.6, -234.7, -242.3, -248.3)),}

# ISO 8041-1:2017 Table 4: transition frequencies ft1..ft4 as exponents k of 10^(k/10) Hz
# (the band numbers n of Annex B), and Table 5: magnitude tolerance (upper, lower) in the
# central region ft2 <= f <= ft3, the skirts ft1 < f < ft2 and ft3 < f < ft4, the tails
# (-100 %: no lower limit), and the characteristic phase deviation of Formula (6): 6 degrees
# central, 12 degrees in the skirts, none in the tails (same source as ANNEX_B).
TABLE_4 = {"Wb": (-6, -2, 18, 22), "Wc": (-6, -2, 18, 22), "Wd": (-6, -2, 18, 22),
           "We": (-6, -2, 18, 22), "Wf": (-13, -9, -4, 0), "Wj": (-6, -2, 18, 22),
           "Wk": (-6, -2, 18, 22), "Wm": (-3, 1, 18, 22)}
CENTRAL, SKIRT, TAIL = (0.12, -0.11, 6.0), (0.26, -0.21, 12.0), (0.26, -1.0, math.inf)

# ISO 8041-1:2017 Table 1: the weighting factor at the reference frequency, 100 rad/s
# (2.5 rad/s for Wf; the printed indication 0.03888 m/s^2 at 0.1 m/s^2).
TABLE_1 = {"Wb": 0.8126, "Wc": 0.5145, "Wd": 0.1261, "We": 0.06287, "Wj": 1.019,
           "Wk": 0.7718, "Wf": 0.3888}

# ISO 8041-1:2017 Table 6 (whole-body saw-tooth burst: 100 rad/s, amplitude 1 m/s^2, bursts of
# 1-16 cycles from an upward zero crossing at 1, 11, ..., 51 s, or continuous from t = 0; 60 s
# record) and Table 8 (results: r.m.s., VDV, MTVV linear, MTVV exponential, tau = 1 s;
# tolerances 10 %, 12 %, 10 %, 10 %). Same source as ANNEX_B (phonometry's transcription in
# src/phonometry/vibration/human/signal_burst.py, _TABLE_8_ROWS). None = continuous.
TABLE_8: dict[str, dict[int | None, tuple[float, float, float, float]]] = {
    "band-limiting": {1: (0.0433, 0.498, 0.137, 0.135), 2: (0.0612, 0.593, 0.193, 0.188),
                      4: (0.0865, 0.705, 0.274, 0.258), 8: (0.122, 0.838, 0.387, 0.344),
                      16: (0.173, 0.996, 0.547, 0.437), None: (0.546, 1.77, 0.547, 0.549)},
    "Wb": {1: (0.0314, 0.342, 0.0991, 0.0968), 2: (0.0435, 0.403, 0.137, 0.132),
           4: (0.0614, 0.482, 0.194, 0.182), 8: (0.0867, 0.575, 0.274, 0.243),
           16: (0.123, 0.685, 0.387, 0.309), None: (0.387, 1.22, 0.388, 0.388)},
    "Wc": {1: (0.0222, 0.244, 0.0703, 0.0684), 2: (0.0292, 0.275, 0.0923, 0.0885),
           4: (0.0397, 0.318, 0.126, 0.117), 8: (0.055, 0.374, 0.174, 0.153),
           16: (0.077, 0.445, 0.243, 0.192), None: (0.24, 0.788, 0.243, 0.242)},
    "Wd": {1: (0.00669, 0.0779, 0.0212, 0.0197), 2: (0.00906, 0.0852, 0.0286, 0.0264),
           4: (0.0116, 0.0923, 0.0366, 0.033), 8: (0.0148, 0.101, 0.0469, 0.04),
           16: (0.0197, 0.115, 0.0611, 0.0481), None: (0.059, 0.197, 0.0611, 0.0594)},
    "We": {1: (0.00342, 0.0409, 0.0108, 0.00992), 2: (0.00478, 0.0452, 0.0151, 0.0135),
           4: (0.00637, 0.0493, 0.0201, 0.0176), 8: (0.00816, 0.0535, 0.0255, 0.0214),
           16: (0.0102, 0.0592, 0.0311, 0.0244), None: (0.0295, 0.0987, 0.0311, 0.0297)},
    "Wj": {1: (0.0435, 0.517, 0.138, 0.135), 2: (0.0616, 0.609, 0.195, 0.189),
           4: (0.0874, 0.723, 0.277, 0.261), 8: (0.124, 0.859, 0.392, 0.349),
           16: (0.175, 1.02, 0.554, 0.443), None: (0.554, 1.81, 0.555, 0.557)},
    "Wk": {1: (0.0299, 0.323, 0.0944, 0.0922), 2: (0.0411, 0.38, 0.13, 0.125),
           4: (0.0577, 0.455, 0.182, 0.171), 8: (0.0814, 0.543, 0.257, 0.228),
           16: (0.115, 0.648, 0.363, 0.289), None: (0.362, 1.15, 0.364, 0.363)},
    "Wm": {1: (0.0149, 0.165, 0.0472, 0.0456), 2: (0.0197, 0.185, 0.0623, 0.0594),
           4: (0.0264, 0.211, 0.0836, 0.0775), 8: (0.0363, 0.247, 0.115, 0.101),
           16: (0.0507, 0.294, 0.16, 0.126), None: (0.158, 0.52, 0.16, 0.159)},
}
TABLE_8_TOL = (0.10, 0.12, 0.10, 0.10)

# ISO 8041-1:2017 Tables 10 and 11: after a steady sinusoid is switched off, the time the
# running r.m.s. takes to fall to 10 % of its value, (tau, printed time, tolerance) in s, for
# linear (Table 10) and exponential (Table 11) averaging, and the Table 11 decay rate
# (tau, lower, upper) in dB/s. Same source as ANNEX_B (reference_data/vibration.py).
TABLE_10 = ((0.125, 0.124, 0.005), (1.0, 0.99, 0.05), (8.0, 7.92, 0.2))
TABLE_11 = ((0.125, 0.58, 0.03), (1.0, 4.61, 0.25), (8.0, 36.8, 2.0))
TABLE_11_RATE = ((0.125, 31.0, 40.0), (1.0, 3.8, 4.9), (8.0, 0.48, 0.62))

NOMINAL_WBV = (-3, 19)  # ISO 8041-1 Table 1 nominal range 0.5-80 Hz, as bands n = -3 ... 19


def bands(name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    n0, factors, phases = ANNEX_B[name]
    n = np.arange(n0, n0 + len(factors))
    return n, 10.0 ** (n / 10.0), np.array(factors), np.array(phases)


def table_5_violations(name: str, n: np.ndarray, f: np.ndarray, measured: np.ndarray,
                       design: np.ndarray) -> list[str]:
    """Where a measured response leaves ISO 8041-1 Table 5 (magnitude and Formula (6))."""
    t1, t2, t3, t4 = TABLE_4[name]
    central = (n >= t2) & (n <= t3)
    skirt = ((n > t1) & (n < t2)) | ((n > t3) & (n < t4))
    tol = np.where(central[:, None], CENTRAL, np.where(skirt[:, None], SKIRT, TAIL))
    dev = np.abs(measured) / np.abs(design) - 1.0
    bad = [f"band {k}: magnitude {100 * d:+.1f} %" for k, d, (up, lo, _) in zip(n, dev, tol)
           if not lo <= d <= up]
    dphi = np.degrees(np.unwrap(np.angle(measured / design)))
    # Formula (6), attributed to the lower band of each pair (Formula (H.3))
    cpd = np.abs((f[:-1] * dphi[1:] - f[1:] * dphi[:-1]) / (f[1:] - f[:-1]))
    bad += [f"bands {k}-{k + 1}: characteristic phase deviation {c:.1f} deg"
            for k, c, lim in zip(n[:-1], cpd, tol[:-1, 2]) if c > lim]
    return bad


def digital(name: str, fs: float, f: np.ndarray) -> np.ndarray:
    return signal.sosfreqz(comfort.weighting_sos(name, fs), worN=f, fs=fs)[1]


def sine_gain(name: str, fs: float, f0: float, settle: float = 20.0) -> complex:
    """The steady-state complex gain of weight() on a unit sine, by least squares."""
    t = np.arange(int(round((settle + 20.0) * fs))) / fs
    y = comfort.weight(np.sin(2 * np.pi * f0 * t), fs, name)
    tail = t >= settle
    basis = np.column_stack([np.sin(2 * np.pi * f0 * t[tail]), np.cos(2 * np.pi * f0 * t[tail])])
    (re, im), *_ = np.linalg.lstsq(basis, y[tail], rcond=None)
    return complex(re, im)


def sawtooth_burst(fs: float, cycles: int | None) -> np.ndarray:
    """ISO 8041-1 Table 6 / Figure 3, whole body: 100 rad/s saw-tooth, 1 m/s^2, 60 s."""
    f0 = 100.0 / (2 * np.pi)
    t = np.arange(int(round(60.0 * fs))) / fs
    saw = lambda u: 2.0 * np.mod(f0 * u + 0.5, 1.0) - 1.0  # noqa: E731 - rising from 0
    if cycles is None:
        return saw(t)
    x = np.zeros_like(t)
    for t0 in np.arange(1.0, 60.0, 10.0):
        on = (t >= t0) & (t < t0 + cycles / f0)
        x[on] = saw(t[on] - t0)
    return x


# --------------------------------------------------------------------------- 1. weightings

@pytest.mark.parametrize("name", comfort.NAMES)
def test_analogue_weighting_is_the_annex_b_table(name):
    """Every constant of PARAMETERS reproduces its Annex B table to the printed figures."""
    n, f, factors, phases = bands(name)
    h = comfort.weighting(name, f)
    half_unit = 0.5 * 10.0 ** (np.floor(np.log10(factors)) - 3)  # 4 significant figures
    assert np.all(np.abs(np.abs(h) - factors) <= half_unit * (1 + 1e-6))
    # the tables print one continuous branch, starting near +160 degrees at the first band
    assert np.max(np.abs(np.degrees(np.unwrap(np.angle(h))) - phases)) <= 0.05 + 1e-9


def test_wk_absolute_level():
    """|Wk| is about 1 (0 dB) at 4-8 Hz and 0.48 at 1 Hz: not 2x, and not only the shape."""
    wk = lambda f: abs(comfort.weighting("Wk", f))  # noqa: E731
    assert wk(10 ** 0.8) == pytest.approx(1.054, abs=5e-4)   # Table B.8, 6.31 Hz
    assert all(0.96 < wk(10 ** (n / 10)) < 1.06 for n in (6, 7, 8, 9))  # 3.98-7.94 Hz
    assert wk(1.0) == pytest.approx(0.4825, abs=5e-5)         # the step's (f5/f6)^2 = 0.5
    assert float(np.max(np.abs(comfort.weighting("Wk", np.geomspace(0.1, 400, 4000))))) < 1.06
    # the digital filter too: a 1 m/s^2 sine at 6.31 Hz comes out at 1.054 m/s^2
    assert abs(sine_gain("Wk", 1000.0, 10 ** 0.8)) == pytest.approx(1.054, abs=2e-3)
    assert abs(sine_gain("Wk", 1000.0, 1.0)) == pytest.approx(0.4825, abs=1e-3)


def test_the_table_5_check_catches_a_weighting_twice_too_high():
    n, f, _, _ = bands("Wk")
    h = comfort.weighting("Wk", f)
    assert table_5_violations("Wk", n, f, h, h) == []
    assert len(table_5_violations("Wk", n, f, 2.0 * h, h)) == len(n)
    # Formula (6) ignores a constant delay (phase linear in f) but not a curved phase error
    delay = np.exp(-2j * np.pi * f * 0.001)  # 1 ms: 143 deg at 398 Hz
    assert table_5_violations("Wk", n, f, h * delay, h) == []
    assert table_5_violations("Wk", n, f, h * np.exp(1j * np.radians(f**2 / 500)), h)


@pytest.mark.parametrize("name", sorted(TABLE_1))
def test_table_1_reference_factor(name):
    f_ref = (2.5 if name == "Wf" else 100.0) / (2 * np.pi)
    printed = TABLE_1[name]
    assert abs(comfort.weighting(name, f_ref)) == pytest.approx(printed, abs=5e-4 * printed)


@pytest.mark.parametrize("multiple", [8, 10, 16, 50, 480])
@pytest.mark.parametrize("name", comfort.NAMES)
def test_digital_weighting_within_iso_8041_table_5(name, multiple):
    """The realised filter (sosfreqz) at fs = multiple x f2, every band below Nyquist."""
    fs = multiple * comfort.PARAMETERS[name].f2
    n, f, _, _ = bands(name)
    keep = f < fs / 2
    n, f = n[keep], f[keep]
    assert table_5_violations(name, n, f, digital(name, fs, f), comfort.weighting(name, f)) == []


@pytest.mark.parametrize(("fs", "max_db", "max_deg"),
                         [(800.0, 0.20, 2.0), (1000.0, 0.13, 1.3), (2000.0, 0.035, 0.35)])
@pytest.mark.parametrize("name", ["Wk", "We", "Wd"])
def test_digital_error_in_the_nominal_band(name, fs, max_db, max_deg):
    """0.5-80 Hz: the discretisation error docs/comfort.md states (0.12 dB, 1.2 deg at 1 kHz)."""
    n, f, _, _ = bands(name)
    f = f[(n >= NOMINAL_WBV[0]) & (n <= NOMINAL_WBV[1])]
    ratio = digital(name, fs, f) / comfort.weighting(name, f)
    assert np.max(np.abs(20 * np.log10(np.abs(ratio)))) < max_db
    assert np.max(np.abs(np.degrees(np.angle(ratio)))) < max_deg


def test_minimum_sample_rate_is_where_the_tolerances_end():
    """Below 8 f2 the bilinear design leaves Table 5 (7 f2 fails), so it is refused."""
    n, f, _, _ = bands("Wk")
    for fs in (500.0, 700.0):
        keep = f < fs / 2
        h = signal.sosfreqz(comfort._sos("Wk", fs), worN=f[keep], fs=fs)[1]
        assert table_5_violations("Wk", n[keep], f[keep], h, comfort.weighting("Wk", f[keep]))
    assert comfort.min_sample_rate("Wk") == 800.0
    assert comfort.min_sample_rate("Wf") == pytest.approx(5.04)
    assert comfort.min_sample_rate(None) == 0.0
    x = np.zeros(5000)
    comfort.wk(x, 800.0)
    comfort.weight(x, 5.04, "Wf")
    with pytest.raises(ValueError, match=r"fs = 799.9 Hz is below the minimum 800 Hz for Wk"):
        comfort.wk(x, 799.9)
    with pytest.raises(ValueError, match="minimum 5.04 Hz for Wf"):
        comfort.weight(x, 5.0, "Wf")


@pytest.mark.parametrize("fs", [800.0, 1000.0, 1234.5, 4000.0])
def test_sine_through_weight_has_the_filter_gain(fs):
    """A pure sine through weight(): steady-state amplitude and phase = sosfreqz, and the
    analogue (Annex B) weighting within the measured discretisation error."""
    for name, f0 in [("Wk", 0.5), ("Wk", 10 ** 0.8), ("Wk", 16.0), ("Wk", 63.1), ("We", 1.0),
                     ("We", 8.0)]:
        g = sine_gain(name, fs, f0)
        assert abs(g / digital(name, fs, np.array([f0]))[0] - 1) < 1e-7
        assert abs(g / comfort.weighting(name, f0) - 1) < 0.04  # 0.19 dB, 1.8 deg at 800 Hz


def test_weighting_is_causal_and_starts_from_rest():
    """The impulse response is zero before the impulse (not a zero-phase filtfilt), and the
    first output sample is b0 of the cascade (filter state zero at t = 0)."""
    x = np.zeros(30000)
    x[1000] = 1.0
    y = comfort.wk(x, 1000.0)
    assert np.all(y[:1000] == 0.0)
    sos = comfort.weighting_sos("Wk", 1000.0)
    assert y[1000] == pytest.approx(np.prod(sos[:, 0]), rel=1e-12)
    assert np.sum(y) == pytest.approx(0.0, abs=1e-9)  # no DC gain: the 0.4 Hz high pass


# --------------------------------------------------------------------------- 2. rms, VDV, MTVV

@pytest.mark.parametrize("name", list(TABLE_8))
def test_iso_8041_table_8_sawtooth_bursts(name):
    """r.m.s., VDV and both MTVVs of the saw-tooth bursts at the simulator's 1 kHz, within the
    standard's tolerances and within 1 % (3 % for the We and Wd rows, docs/comfort.md)."""
    fs = 1000.0
    tight = 0.03 if name in ("We", "Wd") else 0.01
    for cycles, printed in TABLE_8[name].items():
        x = sawtooth_burst(fs, cycles)
        if name == "band-limiting":
            r = comfort.evaluate(signal.sosfilt(comfort._sos("Wk", fs, True), x), fs, None)
        else:
            r = comfort.evaluate(x, fs, name)
        got = np.array([r["aw_rms"], r["vdv"], r["mtvv"], r["mtvv_exp"]])
        dev = np.abs(got / np.array(printed) - 1)
        assert np.all(dev <= TABLE_8_TOL), (cycles, dev)
        assert np.all(dev <= tight), (cycles, dev)


@pytest.mark.parametrize("row", range(3))
def test_running_rms_decay_iso_8041_tables_10_and_11(row):
    """A 15.9 Hz sine switched off: the linear running r.m.s. falls to 10 % in 0.99 tau, the
    exponential one in ln(100) tau = 4.61 tau, at 20 / (tau ln 10) dB/s. Unweighted, which
    isolates the averaging; through Wk too for tau >= 1 s (at 0.125 s the ringing of the Wk
    filter after the switch-off adds 15-50 ms, docs/comfort.md)."""
    fs = 1000.0
    tau = TABLE_10[row][0]
    on = 6.0 * tau + 3.0
    t = np.arange(int(round((on + 6.0 * tau + 1.0) * fs))) / fs
    x = np.where(t < on, np.sin(100.0 * t), 0.0)
    k = int(round(on * fs)) - 1  # the last sample of the steady sine
    for name in (None, "Wk") if tau >= 1 else (None,):
        for method, (_, printed, tol) in (("linear", TABLE_10[row]),
                                          ("exponential", TABLE_11[row])):
            r = comfort.running_rms(x, fs, name, tau=tau, method=method)
            below = np.flatnonzero(r[k:] < 0.1 * r[k])[0]
            assert abs(below / fs - printed) <= tol, (name, method, below / fs)
    r = comfort.running_rms(x, fs, None, tau=tau, method="exponential")
    _, lo, hi = TABLE_11_RATE[row]
    span = slice(k + int(0.5 * tau * fs), k + int(2.5 * tau * fs))
    rate = -np.polyfit(t[span], 20 * np.log10(r[span]), 1)[0]
    assert lo <= rate <= hi


def test_unweighted_sine_closed_forms():
    """A sine of amplitude A over whole periods: rms = A/sqrt2, VDV = A (3T/8)^(1/4),
    MTVV = A/sqrt2 (the 0.2 s period divides tau), crest factor sqrt2."""
    fs, amp, f0, dur = 1000.0, 2.5, 5.0, 4.0
    x = amp * np.sin(2 * np.pi * f0 * np.arange(int(dur * fs)) / fs)
    r = comfort.evaluate(x, fs, None)
    assert r["aw_rms"] == pytest.approx(amp / math.sqrt(2), rel=1e-12)
    assert r["vdv"] == pytest.approx(amp * (3 * dur / 8) ** 0.25, rel=1e-12)
    assert r["mtvv"] == pytest.approx(amp / math.sqrt(2), rel=1e-12)
    assert r["crest_factor"] == pytest.approx(math.sqrt(2), rel=1e-12)
    assert r["vdv_ratio"] == pytest.approx(math.sqrt(2) * 0.375 ** 0.25, rel=1e-12)
    assert r["mtvv_ratio"] == pytest.approx(1.0, rel=1e-12)
    assert r["basic_method_sufficient"] is True
    assert comfort.weighted_rms(x, fs, None) == r["aw_rms"]
    assert comfort.vdv(x, fs, None) == r["vdv"]
    assert comfort.mtvv(x, fs, None) == r["mtvv"]


def test_tone_burst_mtvv_closed_forms():
    """A 0.4 s burst (2 periods at 5 Hz) in 5 s: linear MTVV = A sqrt(d / 2 tau) exactly, the
    exponential one the maximum of the exact solution of d(ms)/dt = (aw^2 - ms)/tau."""
    fs, amp, f0, d, tau = 1000.0, 3.0, 5.0, 0.4, 1.0
    t = np.arange(int(5 * fs)) / fs
    x = np.where((t >= 1.0) & (t < 1.0 + d), amp * np.sin(2 * np.pi * f0 * (t - 1.0)), 0.0)
    assert comfort.mtvv(x, fs, None) == pytest.approx(amp * math.sqrt(d / (2 * tau)), rel=1e-12)
    assert comfort.weighted_rms(x, fs, None) == pytest.approx(amp * math.sqrt(d / 10), rel=1e-12)
    assert comfort.vdv(x, fs, None) == pytest.approx(amp * (3 * d / 8) ** 0.25, rel=1e-12)
    u = np.linspace(0.0, d, 20001)
    w = 2 * (2 * np.pi * f0)
    osc = np.real((np.exp(1j * w * u) - np.exp(-u / tau)) / (1j * w + 1 / tau))
    ms = amp**2 / 2 * (1 - np.exp(-u / tau)) - amp**2 / (2 * tau) * osc
    expected = math.sqrt(ms.max())
    assert comfort.mtvv(x, fs, None, method="exponential") == pytest.approx(expected, rel=5e-3)
    assert comfort.mtvv(x, fs, None, tau=0.125) > comfort.mtvv(x, fs, None)


def test_evaluate_matches_the_single_functions_and_states_the_guidance():
    fs = 1000.0
    rng = np.random.default_rng(7)
    x = rng.standard_normal(int(20 * fs))
    r = comfort.evaluate(x, fs)
    assert set(r) >= {"aw_rms", "vdv", "mtvv", "crest_factor", "mtvv_ratio", "vdv_ratio"}
    assert r["aw_rms"] == pytest.approx(comfort.weighted_rms(x, fs), rel=1e-14)
    assert r["vdv"] == pytest.approx(comfort.vdv(x, fs), rel=1e-14)
    assert r["mtvv"] == pytest.approx(comfort.mtvv(x, fs), rel=1e-14)
    assert r["mtvv_exp"] == pytest.approx(comfort.mtvv(x, fs, method="exponential"), rel=1e-14)
    assert r["crest_factor"] == pytest.approx(comfort.crest_factor(x, fs), rel=1e-14)
    assert r["mtvv_ratio"] == pytest.approx(r["mtvv"] / r["aw_rms"], rel=1e-14)
    assert r["vdv_ratio"] == pytest.approx(r["vdv"] / (r["aw_rms"] * 20 ** 0.25), rel=1e-14)
    assert r["duration_s"] == 20.0 and r["weighting"] == "Wk"
    assert r["basic_method_sufficient"] is True  # Gaussian noise: crest ~ 4, ratios ~ 1.1-1.3
    shock = x.copy()
    shock[10000:10050] += 400.0 * np.hanning(50)
    s = comfort.evaluate(shock, fs)
    assert s["crest_factor"] > 9 and not s["crest_factor_ok"]
    assert s["mtvv_ratio"] > 1.5 and not s["mtvv_ratio_ok"]
    assert s["vdv_ratio"] > 1.75 and not s["vdv_ratio_ok"]
    assert s["basic_method_sufficient"] is False
    z = comfort.evaluate(np.zeros(2000), fs)
    assert z["aw_rms"] == z["vdv"] == z["mtvv"] == 0.0
    assert math.isnan(z["crest_factor"]) and math.isnan(z["vdv_ratio"])
    assert z["basic_method_sufficient"] is True
    assert math.isnan(comfort.crest_factor(np.zeros(10), fs))


# --------------------------------------------------------------------------- 3. properties

FS = st.sampled_from([800.0, 1000.0, 1600.0])


def noise(seed: int, n: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.standard_normal(n) * rng.uniform(0.1, 5.0) + rng.uniform(-1, 1)


@given(seed=st.integers(0, 2**32 - 1), fs=FS, scale=st.floats(-1e3, 1e3).filter(
    lambda c: abs(c) > 1e-3), seconds=st.floats(1.0, 3.0))
def test_linear_in_amplitude(seed, fs, scale, seconds):
    x = noise(seed, int(seconds * fs))
    ref = scale * comfort.wk(x, fs)
    # round-off only (the 0.4 Hz poles sit 0.3 % inside the unit circle at 800 Hz)
    assert np.max(np.abs(comfort.wk(scale * x, fs) - ref)) <= 1e-10 * np.max(np.abs(ref))
    a, b = comfort.evaluate(x, fs), comfort.evaluate(scale * x, fs)
    for key in ("aw_rms", "vdv", "mtvv", "mtvv_exp", "peak"):
        assert b[key] == pytest.approx(abs(scale) * a[key], rel=1e-10)
    for key in ("crest_factor", "mtvv_ratio", "vdv_ratio"):
        assert b[key] == pytest.approx(a[key], rel=1e-10)


@given(seed=st.integers(0, 2**32 - 1), fs=FS, delay=st.integers(1, 3000),
       name=st.sampled_from((*comfort.NAMES, None)))
def test_delay_only_delays(seed, fs, delay, name):
    """Causal, from rest: zeros in front delay aw exactly, so VDV and MTVV are unchanged and
    rms^2 T is conserved."""
    x = noise(seed, int(1.5 * fs))
    y = np.concatenate([np.zeros(delay), x])
    assert np.array_equal(comfort.weight(y, fs, name)[delay:], comfort.weight(x, fs, name))
    a, b = comfort.evaluate(x, fs, name), comfort.evaluate(y, fs, name)
    assert b["vdv"] == pytest.approx(a["vdv"], rel=1e-12)
    assert b["mtvv"] == pytest.approx(a["mtvv"], rel=1e-9)
    assert b["aw_rms"] ** 2 * b["duration_s"] == pytest.approx(a["aw_rms"] ** 2 * a["duration_s"],
                                                               rel=1e-12)


@given(seed=st.integers(0, 2**32 - 1), shift=st.integers(0, 10**6), periods=st.integers(1, 4),
       harmonics=st.integers(1, 8))
def test_rms_and_vdv_invariant_to_a_shift_by_whole_periods(seed, shift, periods, harmonics):
    """A periodic record over whole periods: any time shift (circular) keeps rms and VDV."""
    fs, period = 1000.0, 0.25
    rng = np.random.default_rng(seed)
    t = np.arange(int(periods * period * fs)) / fs
    k = np.arange(1, harmonics + 1)[:, None]
    x = np.sum(rng.standard_normal((harmonics, 1)) * np.sin(2 * np.pi * k * t / period
                                                            + rng.uniform(0, 7, (harmonics, 1))),
               axis=0)
    y = np.roll(x, shift % x.size)
    assert comfort.weighted_rms(y, fs, None) == pytest.approx(comfort.weighted_rms(x, fs, None),
                                                              rel=1e-12)
    assert comfort.vdv(y, fs, None) == pytest.approx(comfort.vdv(x, fs, None), rel=1e-12)


def test_weighted_rms_and_vdv_invariant_to_a_shift_in_steady_state():
    """Weighted: once the filter has settled, a window of whole periods gives the same rms and
    VDV wherever it starts."""
    fs, period = 1000.0, 0.5
    t = np.arange(int(30 * fs)) / fs
    x = np.sin(2 * np.pi * t / period) + 0.3 * np.sin(6 * np.pi * t / period + 1) \
        + 0.2 * np.sin(22 * np.pi * t / period)
    aw = comfort.wk(x, fs)
    m = int(2 * period * fs)
    ref = aw[20000:20000 + m]
    for k in (1, 37, 250, 499):
        win = aw[20000 + k:20000 + k + m]
        assert comfort.weighted_rms(win, fs, None) == pytest.approx(
            comfort.weighted_rms(ref, fs, None), rel=1e-9)
        assert comfort.vdv(win, fs, None) == pytest.approx(comfort.vdv(ref, fs, None), rel=1e-9)


@given(seed=st.integers(0, 2**32 - 1), n1=st.integers(2, 3000), n2=st.integers(2, 3000),
       fs=st.floats(1.0, 1e4))
def test_vdv_fourth_power_adds_over_concatenated_records(seed, n1, n2, fs):
    x, y = noise(seed, n1), noise(seed + 1, n2)
    total = comfort.vdv(np.concatenate([x, y]), fs, None) ** 4
    assert total == pytest.approx(comfort.vdv(x, fs, None) ** 4 + comfort.vdv(y, fs, None) ** 4,
                                  rel=1e-11)


@given(seed=st.integers(0, 2**32 - 1), fs=FS, windows=st.integers(1, 4),
       name=st.sampled_from(["Wk", "We", "Wd", None]))
def test_mtvv_bounds(seed, fs, windows, name):
    """Any record: MTVV >= rms when it is a whole number of windows (the disjoint windows
    average to the rms), MTVV <= rms sqrt(T/tau), MTVV <= peak, VDV ratio and crest >= 1."""
    x = noise(seed, windows * int(fs))
    r = comfort.evaluate(x, fs, name)
    assert r["mtvv"] >= r["aw_rms"] * (1 - 1e-12)
    assert r["mtvv"] <= r["aw_rms"] * math.sqrt(windows) * (1 + 1e-12)
    assert r["mtvv"] <= r["peak"] * (1 + 1e-12) and r["mtvv_exp"] <= r["peak"] * (1 + 1e-12)
    assert r["vdv_ratio"] >= 1 - 1e-12 and r["crest_factor"] >= 1 - 1e-12


@given(seed=st.integers(0, 2**32 - 1), periods_per_tau=st.sampled_from([1, 2, 4, 5, 10, 20]),
       windows=st.integers(1, 3))
def test_mtvv_equals_rms_for_a_periodic_record(seed, periods_per_tau, windows):
    """Stationary: when the period divides tau every full window holds whole periods."""
    fs = 1000.0
    rng = np.random.default_rng(seed)
    t = np.arange(int(windows * fs)) / fs
    f0 = float(periods_per_tau)
    x = rng.uniform(0.5, 3) * np.sin(2 * np.pi * f0 * t) + rng.uniform(0, 1) * np.cos(
        6 * np.pi * f0 * t)
    assert comfort.mtvv(x, fs, None) == pytest.approx(comfort.weighted_rms(x, fs, None),
                                                      rel=1e-12)


# --------------------------------------------------------------------------- 4. errors

X = np.zeros(2000)
BAD_CALLS = [
    # (function, args, kwargs, argument named)
    (comfort.wk, (X, 0.0), {}, "fs"),
    (comfort.wk, (X, -1000.0), {}, "fs"),
    (comfort.wk, (X, math.nan), {}, "fs"),
    (comfort.wk, (X, math.inf), {}, "fs"),
    (comfort.wk, (X, True), {}, "fs"),
    (comfort.wk, (X, np.True_), {}, "fs"),
    (comfort.wk, (X, "1000"), {}, "fs"),
    (comfort.wk, (X, None), {}, "fs"),
    (comfort.wk, (X, [1000.0]), {}, "fs"),
    (comfort.wk, (X, 400.0), {}, "fs"),
    (comfort.weighted_rms, (X, 1000.0 + 0j), {}, "fs"),
    (comfort.wk, (np.zeros((2, 1000)), 1000.0), {}, "1-D"),
    (comfort.wk, (np.zeros(1), 1000.0), {}, "too short"),
    (comfort.wk, ([], 1000.0), {}, "too short"),
    (comfort.wk, (np.array([0.0, math.nan, 1.0]), 1000.0), {}, "a[1]"),
    (comfort.vdv, (np.array([0.0, 1.0, -math.inf]), 1000.0), {}, "a[2]"),
    (comfort.wk, ("0.1, 0.2", 1000.0), {}, "a must"),
    (comfort.wk, ([True, False, True], 1000.0), {}, "a must"),
    (comfort.wk, (np.array([True, False]), 1000.0), {}, "a must"),
    (comfort.wk, ([0.1, None], 1000.0), {}, "a must"),
    (comfort.wk, (np.array([1j, 2j]), 1000.0), {}, "a must"),
    (comfort.wk, ([[1.0, 2.0], [3.0]], 1000.0), {}, "a must"),
    (comfort.weighting, ("Wk", [[1.0, 2.0], [3.0]]), {}, "f must"),
    (comfort.weighted_rms, (X, 1000.0), {"weighting": "wk"}, "weighting"),
    (comfort.weighted_rms, (X, 1000.0), {"weighting": "Wh"}, "weighting"),
    (comfort.weighted_rms, (X, 1000.0), {"weighting": 3}, "weighting"),
    (comfort.weight, (X, 1000.0, "W_k"), {}, "weighting"),
    (comfort.mtvv, (X, 1000.0), {"tau": 0.0}, "tau"),
    (comfort.mtvv, (X, 1000.0), {"tau": -1.0}, "tau"),
    (comfort.mtvv, (X, 1000.0), {"tau": True}, "tau"),
    (comfort.mtvv, (X, 1000.0), {"tau": "1"}, "tau"),
    (comfort.mtvv, (X, 1000.0), {"tau": math.nan}, "tau"),
    (comfort.mtvv, (X, 1000.0), {"tau": 1e-4}, "tau"),
    (comfort.mtvv, (X, 1000.0), {"tau": 2.5}, "too short"),
    (comfort.evaluate, (np.zeros(999), 1000.0), {}, "too short"),
    (comfort.mtvv, (X, 1000.0), {"method": "lin"}, "method"),
    (comfort.running_rms, (X, 1000.0), {"method": None}, "method"),
    (comfort.weighting, ("Wk", -1.0), {}, "f must"),
    (comfort.weighting, ("Wk", [1.0, math.nan]), {}, "f must"),
    (comfort.weighting, ("Wk", "6.3"), {}, "f must"),
    (comfort.weighting, ("Wk", True), {}, "f must"),
    (comfort.weighting, ("wK", 1.0), {}, "weighting"),
    (comfort.weighting_sos, (None, 1000.0), {}, "weighting"),
    (comfort.weighting_sos, ("Wk", 100.0), {}, "fs"),
    (comfort.min_sample_rate, ("Wz",), {}, "weighting"),
]


@pytest.mark.parametrize(("func", "args", "kwargs", "named"), BAD_CALLS,
                         ids=[f"{c[0].__name__}-{i}" for i, c in enumerate(BAD_CALLS)])
def test_bad_input_is_one_clear_line(func, args, kwargs, named):
    with pytest.raises(ValueError) as info:
        func(*args, **kwargs)
    msg = str(info.value)
    assert named in msg and "\n" not in msg and len(msg) < 300


def test_inputs_that_are_numbers_are_accepted():
    x = list(np.sin(np.arange(2000) / 10.0))
    ref = comfort.wk(np.array(x), 1000.0)
    assert np.array_equal(comfort.wk(x, 1000), ref)                 # list, int fs
    assert np.array_equal(comfort.wk(np.array(x, np.float32).astype(float), np.float64(1000)),
                          comfort.wk(np.array(x, np.float32), 1000.0))
    assert comfort.wk(np.arange(2000), np.int64(1000)).dtype == np.float64
    assert comfort.weighting("Wk", 0.0) == 0.0 and comfort.weighting(None, [1.0, 2.0]).shape == (2,)
    out = comfort.weighting_sos("Wk", 1000.0)
    out[:] = 0.0  # a copy: the cached design is untouched
    assert np.array_equal(comfort.wk(np.array(x), 1000.0), ref)
