"""ISO 8608 random roads: the spectrum, the synthesis, the time road (docs/roads.md)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.signal import welch

from suspensionlab.road import Road, iso

CLASSES = st.sampled_from(list("ABCDEFGHabcdefgh"))


def direct_sum(x, road_class, seed=0, n_components=None, length=None, phases=None, **kw):
    """The harmonic sum evaluated term by term (the reference for the blocked synthesis)."""
    n_comp = n_components or (len(phases) if phases is not None
                              else iso.default_components(length))
    n, a = iso.components(road_class, n_components=n_comp, **kw)
    if phases is None:
        phases = np.random.Generator(np.random.PCG64(seed)).uniform(0, 2 * np.pi, n_comp)
    arg = 2 * np.pi * np.outer(np.atleast_1d(x), n) + phases
    return (a * np.cos(arg)).sum(1), (-(a * 2 * np.pi * n) * np.sin(arg)).sum(1), n, a


# --------------------------------------------------------------------------- the spectrum

def test_class_values_and_limits():
    # ISO 8608 geometric means: A 16e-6 m^3, 4x per class; limits at half and twice
    expected = dict(zip("ABCDEFGH", (16e-6, 64e-6, 256e-6, 1024e-6, 4096e-6, 16384e-6,
                                     65536e-6, 262144e-6)))
    for c, g in expected.items():
        assert iso.gd0(c) == pytest.approx(g, rel=1e-15)
        assert iso.gd0(c.lower()) == iso.gd0(c)
        assert float(iso.psd(0.1, c)) == pytest.approx(g, rel=1e-15)
    assert iso.class_bounds("A") == (0.0, pytest.approx(32e-6))
    assert iso.class_bounds("C") == (pytest.approx(128e-6), pytest.approx(512e-6))
    assert iso.class_bounds("H") == (pytest.approx(131072e-6), math.inf)
    for lo, hi in zip("ABCDEFG", "BCDEFGH"):  # the classes tile the axis
        assert iso.class_bounds(lo)[1] == pytest.approx(iso.class_bounds(hi)[0])


def test_psd_slope_is_minus_w():
    n = np.array([0.011, 0.1, 1.0, 2.83])
    g = iso.psd(n, "C")
    assert g[2] == pytest.approx(256e-6 / 100)  # one decade up, w = 2: 100x down
    slope = np.diff(np.log(g)) / np.diff(np.log(n))
    assert np.allclose(slope, -2.0)
    assert np.allclose(np.diff(np.log(iso.psd(n, "C", w=3.0))) / np.diff(np.log(n)), -3.0)


def test_amplitudes_hold_the_band_variance_exactly():
    # sum a_i^2 / 2 = integral of Gd over the band = Gd(n0) n0^2 (1/n_min - 1/n_max) for w = 2
    exact = 256e-6 * 0.1**2 * (1 / 0.011 - 1 / 2.83)
    for n_comp in (1, 7, 564, 5000):
        n, a = iso.components("C", n_components=n_comp)
        assert np.sum(a**2) / 2 == pytest.approx(exact, rel=1e-12)
        assert np.all(np.diff(n) > 0) and n[0] > 0.011 and n[-1] < 2.83
    # each bin holds its own share: a_i^2 / 2 -> Gd(n_i) dn for narrow bins
    n, a = iso.components("C", n_components=5000)
    dn = (2.83 - 0.011) / 5000
    assert np.allclose(a**2 / 2, iso.psd(n, "C") * dn, rtol=1e-4)


def test_welch_psd_matches_gd_across_the_band():
    """Welch PSD (cycles/m, one-sided) averaged over 8 seeds, per octave of the ISO band.

    1000 m, 1000 components (bins of 0.0028 cycles/m, finer than Welch's 0.0031), Hann segments
    of 328 m. Measured over 6 groups of 8 seeds (docs/roads.md): octaves 0.022-0.088 within
    0.95-1.04 of Gd, 0.088-2.83 within 0.965-1.028. The lowest octave (0.011-0.022) is not
    resolved by the segments (0.87-0.91) and is checked through the amplitudes above.
    """
    spectra = []
    for seed in range(8):
        x, z = iso.profile("C", 1000.0, seed=seed, dx=0.08, n_components=1000)
        f, p = welch(z, fs=1 / (x[1] - x[0]), nperseg=4096)
        spectra.append(p)
    p = np.mean(spectra, axis=0)
    for k in range(1, 8):
        lo, hi = 0.011 * 2**k, 0.011 * 2 ** (k + 1)
        sel = (f >= lo) & (f < hi)
        ratio = p[sel].mean() / iso.psd(f[sel], "C").mean()
        tol = 0.12 if k < 3 else 0.06
        assert abs(ratio - 1) < tol, (lo, hi, ratio)
    # nothing outside the band: the PSD above n_max is rounding noise
    assert p[f > 3.5].max() < 1e-12 * iso.psd(2.83, "C")


def test_profile_rms_is_the_band_integral():
    var = iso.band_integral("C", 0.011, 2.83)
    # default components (bins of ~1/length): the sample RMS of one road is the band's
    for seed in range(3):
        _, z = iso.profile("C", 500.0, seed=seed)
        assert math.sqrt(np.mean(z**2)) == pytest.approx(math.sqrt(var), rel=5e-3)
    # any component count: the RMS over seeds (measured mean-square ratio 1.003 over 16 seeds)
    ms = [np.mean(iso.profile("C", 200.0, seed=s, n_components=300)[1] ** 2) for s in range(8)]
    assert np.mean(ms) == pytest.approx(var, rel=0.03)


def test_classes_scale_by_two_in_elevation():
    # same seed, next class: 4x the PSD, 2x every elevation
    _, zc = iso.profile("C", 50.0, seed=5)
    _, zd = iso.profile("d", 50.0, seed=5)
    assert np.allclose(zd, 2 * zc, rtol=1e-12, atol=0)


# --------------------------------------------------------------------------- synthesis

@settings(max_examples=20)
@given(CLASSES, st.floats(1.0, 40.0), st.integers(0, 2**40), st.integers(1, 400))
def test_blocked_synthesis_is_the_harmonic_sum(cls, length, seed, n_comp):
    x, z = iso.profile(cls, length, seed=seed, n_components=n_comp)
    ref, _, _, a = direct_sum(x, cls, seed=seed, n_components=n_comp)
    assert np.max(np.abs(z - ref)) <= 1e-12 * a.sum()
    assert x[0] == 0 and x[-1] == pytest.approx(length) and np.all(np.diff(x) > 0)


def test_grid_spacing_never_exceeds_dx():
    x, _ = iso.profile("C", 10.0, dx=0.03)
    h = np.diff(x)
    assert np.allclose(h, h[0]) and h[0] <= 0.03 and x[-1] == pytest.approx(10.0)
    x, _ = iso.profile("C", 10.0)
    assert np.diff(x).max() <= 1 / (32 * 2.83) * (1 + 1e-12)


@settings(max_examples=15)
@given(CLASSES, st.integers(0, 2**32), st.integers(0, 2**32))
def test_same_seed_same_road_other_seed_other_road(cls, s1, s2):
    _, a = iso.profile(cls, 20.0, seed=s1)
    _, b = iso.profile(cls, 20.0, seed=s1)
    assert np.array_equal(a, b)
    if s1 != s2:
        _, c = iso.profile(cls, 20.0, seed=s2)
        assert not np.allclose(a, c)


def test_explicit_phases_reproduce():
    n_comp = iso.default_components(30.0)
    drawn = np.random.Generator(np.random.PCG64(11)).uniform(0, 2 * np.pi, n_comp)
    x, z_seed = iso.profile("B", 30.0, seed=11)
    _, z_ph = iso.profile("B", 30.0, phases=drawn)
    assert np.array_equal(z_seed, z_ph)
    # arbitrary phases (a list, any finite values) give exactly the sum they define
    ph = list(np.linspace(-10, 10, 50))
    x, z = iso.profile("B", 30.0, phases=ph)
    ref, *_ = direct_sum(x, "B", phases=np.array(ph))
    assert np.max(np.abs(z - ref)) < 1e-14
    # one phase: one cosine, in the centre of the single bin
    x, z = iso.profile("B", 30.0, phases=[0.0])
    n, a = iso.components("B", n_components=1)
    assert np.allclose(z, a[0] * np.cos(2 * np.pi * n[0] * x))


def test_a_longer_road_starts_with_the_shorter_one():
    # fixed components and spacing: the profile does not depend on where it ends
    _, short = iso.profile("C", 10.0, seed=2, n_components=300, dx=0.01)
    _, long_ = iso.profile("C", 20.0, seed=2, n_components=300, dx=0.01)
    assert np.allclose(long_[:short.size], short, rtol=0, atol=1e-15)


# --------------------------------------------------------------------------- the time road

@settings(max_examples=20)
@given(CLASSES, st.floats(1.0, 40.0), st.floats(5.0, 40.0), st.integers(0, 2**32),
       st.floats(0.0, 2.0))
def test_time_road_is_the_profile_at_x_equal_v_t(cls, speed, length, seed, t0):
    road = iso.iso8608(cls, speed, length, seed=seed, t0=t0)
    assert isinstance(road, Road)
    t_end = t0 + length / speed
    t = np.random.default_rng(seed % 1000).uniform(t0, t_end, 300)
    xr, vr = road(t)
    z, dz, n, a = direct_sum(speed * (t - t0), cls, seed=seed, length=length)
    z00, *_ = direct_sum(0.0, cls, seed=seed, length=length)
    # spline error: < 1e-3 of the top component's amplitude, < 1e-2 of its velocity amplitude
    assert np.max(np.abs(xr - (z - z00[0]))) < 1e-3 * a[-1]
    assert np.max(np.abs(vr - speed * dz)) < 1e-2 * a[-1] * 2 * np.pi * n[-1] * speed
    # flat before t0, zero at t0, constant after the end
    if t0 > 1e-3:
        before, vb = road(np.array([0.0, t0 - 1e-4]))
        assert np.all(before == 0) and np.all(vb == 0)
    assert road(t0)[0][0] == 0.0
    t_last = road.table_t[-1]
    assert t_last == pytest.approx(t_end, rel=1e-12)
    after, va = road(np.array([t_last, t_last + 5.0]))
    assert after[0] == after[1] and np.all(va == 0)
    assert t0 in road.table_t and road.breakpoints(t_end + 1).size >= 1
    assert cls.upper() in road.name and f"seed{seed}" in road.name


def test_road_name_and_rear_axle_delay():
    front = iso.iso8608("C", 20.0, 100.0, seed=4)
    rear = iso.iso8608("C", 20.0, 100.0, seed=4, t0=2.5 / 20.0)  # wheelbase 2.5 m
    assert front.name == "iso8608-C-20mps-100m-seed4"
    assert "class C" in front.description and "20 m/s" in front.description
    t = np.linspace(0.2, 4.0, 200)
    assert np.allclose(rear(t)[0], front(t - 0.125)[0], atol=1e-12)


# --------------------------------------------------------------------------- classification

@settings(max_examples=10)
@given(st.sampled_from(list("ABCDEFGH")), st.integers(0, 1000))
def test_classify_recovers_the_class(cls, seed):
    x, z = iso.profile(cls, 300.0, seed=seed, dx=0.05, n_components=600)
    got, g = iso.classify(x, z)
    assert got == cls
    assert 0.8 < g / iso.gd0(cls) < 1.25  # measured 1.04-1.06: Welch leakage


def test_classify_rejects_bad_records():
    with pytest.raises(ValueError, match="uniformly spaced"):
        iso.classify(np.r_[0.0, np.cumsum(np.random.default_rng(0).uniform(0.01, 0.1, 99))],
                     np.zeros(100))
    with pytest.raises(ValueError, match=">= 64 samples"):
        iso.classify(np.arange(10.0), np.zeros(10))
    with pytest.raises(ValueError, match="non-finite"):
        iso.classify(np.arange(100.0), np.r_[np.zeros(99), np.nan])
    with pytest.raises(ValueError, match="does not resolve"):
        iso.classify(np.arange(64) * 0.01, np.ones(64))  # 0.64 m: nothing below 3 cycles/m
    assert iso.classify(np.arange(1000) * 0.05, np.ones(1000)) == ("A", 0.0)  # flat


# --------------------------------------------------------------------------- bad input

@pytest.mark.parametrize("kwargs, match", [
    (dict(road_class="I"), "one of A-H"),
    (dict(road_class="AB"), "one of A-H"),
    (dict(road_class=3), "one of A-H"),
    (dict(length=0.0), r"length \(m\) must be > 0"),
    (dict(length=-5.0), r"length \(m\) must be > 0"),
    (dict(length=math.inf), "finite"),
    (dict(length=True), "must be a number"),
    (dict(length="100"), "must be a number"),
    (dict(seed=-1), "seed must be >= 0"),
    (dict(seed=True), "seed must be an integer"),
    (dict(seed=1.0), "seed must be an integer"),
    (dict(n_min=0.0), "n_min must be > 0"),
    (dict(n_min=3.0), "n_min < n_max"),
    (dict(n_max=math.nan), "n_max must be finite"),
    (dict(n_components=0), "n_components must be >= 1"),
    (dict(n_components=True), "n_components must be an integer"),
    (dict(dx=0.2), r"dx \(m\) must be <="),
    (dict(dx=0.0), r"dx \(m\) must be > 0"),
    (dict(w=0.0), "waviness"),
    (dict(phases=[0.0, math.nan]), r"phases\[1\] is not finite"),
    (dict(phases=[[0.0, 1.0]]), "1-D"),
    (dict(phases=[]), "non-empty"),
    (dict(phases="0,1"), "not a string"),
    (dict(phases=[True, False]), "real numbers"),
    (dict(phases=[0.0, 1.0], n_components=3), "one phase per component"),
    (dict(length=1e6), "samples"),
    (dict(length=5000.0), "too much work"),
])
def test_profile_refuses_bad_input(kwargs, match):
    args = dict(road_class="C", length=50.0) | kwargs
    with pytest.raises(ValueError, match=match):
        iso.profile(**args)


@pytest.mark.parametrize("kwargs, match", [
    (dict(speed=0.0), r"speed \(m/s\) must be > 0"),
    (dict(speed=120.0), "give the speed in m/s"),
    (dict(speed=True), "must be a number"),
    (dict(t0=-1.0), r"t0 \(s\) must be >= 0"),
    (dict(road_class="x"), "one of A-H"),
])
def test_iso8608_refuses_bad_input(kwargs, match):
    args = dict(road_class="C", speed=20.0, length=20.0) | kwargs
    with pytest.raises(ValueError, match=match):
        iso.iso8608(**args)


@pytest.mark.parametrize("n", [0.0, -1.0, math.nan, []])
def test_psd_refuses_bad_frequencies(n):
    with pytest.raises(ValueError, match="n must be finite and > 0"):
        iso.psd(n, "C")


