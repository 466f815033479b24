"""Four-wheel roads (suspensionlab.vehicle.road4): delays, sides, ISO tracks and coherence."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from suspensionlab.road import case, flat, from_samples, sinusoid
from suspensionlab.road.events import bump, pothole, step
from suspensionlab.road.iso import iso8608
from suspensionlab.vehicle import road4

_ROADS = {"case1": case(1), "case2": case(2), "case4": case(4),
          "bump": bump(0.05, 2.5, 20.0), "step": step(0.02, 10.0),
          "sine": sinusoid(0.01, 5.0, t0=0.2, t1=2.0),
          "table": from_samples(np.linspace(0.1, 2.0, 40),
                                0.01 * np.sin(np.linspace(0.0, 6.0, 40)))}


@given(st.sampled_from(sorted(_ROADS)), st.floats(0.0, 1.5))
def test_delayed_road_is_the_road_later(name, d):
    r = _ROADS[name]
    rd = road4.delayed(r, d)
    t = np.linspace(0.0, 3.0, 601)
    x0, v0 = r(t)
    x1, v1 = rd(t + d)
    np.testing.assert_allclose(x1, x0, atol=1e-12)
    np.testing.assert_allclose(v1, v0, atol=1e-9 * max(1.0, np.max(np.abs(v0))))
    np.testing.assert_allclose(rd.breakpoints(10.0), r.breakpoints(10.0 - d) + d, atol=1e-12)
    if d > 0:  # before the delay the road has not started
        np.testing.assert_allclose(rd(np.linspace(0, 0.999 * d, 11))[0], r(0.0)[0][0])


def test_delayed_refuses_bad_delays():
    for bad in (-0.1, float("nan"), True, "0.1"):
        with pytest.raises(ValueError, match="delay"):
            road4.delayed(case(1), bad)


def test_on_wheels_puts_the_road_only_where_asked_and_delays_the_rear():
    p = pothole(0.04, 1.0, 15.0)
    r = road4.on_wheels(p, "fl")
    assert [x.name for x in r.roads[1:]] == ["flat"] * 3 and r["fl"] is p
    left = road4.on_wheels(p, "left", speed=13.0, wheelbase=2.6)
    t = np.linspace(0.0, 2.0, 401)
    np.testing.assert_allclose(left["rl"](t + 0.2)[0], p(t)[0], atol=1e-15)
    assert np.all(left["fr"](t)[0] == 0) and np.all(left["rr"](t)[0] == 0)
    both = road4.on_wheels(p, ["fl", "rr"], speed=13.0)
    assert both["rr"].name != "flat" and both["rl"].name == "flat"
    # breakpoints of every wheel, so the integrator lands on the rear event's edges too
    assert np.all(np.isin(np.round(left["rl"].breakpoints(5.0), 12),
                          np.round(left.breakpoints(5.0), 12)))
    with pytest.raises(ValueError, match="wheels must be one of"):
        road4.on_wheels(p, "middle")
    with pytest.raises(ValueError, match="unknown wheel"):
        road4.on_wheels(p, ["fl", "xx"])
    with pytest.raises(ValueError, match="speed"):
        road4.on_wheels(p, "left", speed=0.0)


def test_case4_and_in_phase():
    r = road4.case4(2, "all")
    t = np.linspace(0, 3, 301)
    for x in r.roads:
        np.testing.assert_array_equal(x(t)[0], case(2)(t)[0])
    assert all(x is case(1) or x.name == "case1" for x in road4.in_phase(case(1)).roads)
    with pytest.raises(ValueError, match="four Road"):
        road4.Road4("bad", (flat(),) * 3)


def test_iso_left_track_is_the_quarter_car_iso_road_and_rear_is_delayed():
    r = road4.iso("C", 20.0, 100.0, seed=3, wheelbase=2.6)
    q = iso8608("C", 20.0, 100.0, seed=3)
    t = np.linspace(0.0, 4.8, 2000)
    np.testing.assert_allclose(r["fl"](t)[0], q(t)[0], atol=1e-15)
    np.testing.assert_allclose(r["rl"](t + 0.13)[0], q(t)[0], atol=1e-12)
    np.testing.assert_allclose(r["rr"](t + 0.13)[0], r["fr"](t)[0], atol=1e-12)
    full = road4.iso("C", 20.0, 100.0, seed=3, coherence="full")
    np.testing.assert_allclose(full["fr"](t)[0], q(t)[0], atol=1e-12)
    ind = road4.iso("C", 20.0, 100.0, seed=3, coherence="independent")
    assert abs(np.corrcoef(ind["fr"](t)[0], q(t)[0])[0, 1]) < 0.5
    assert np.std(ind["fr"](t)[0]) == pytest.approx(np.std(q(t)[0]), rel=0.5)
    for bad in ("partial", 1.5, -0.1):
        with pytest.raises(ValueError, match="coherence"):
            road4.iso("C", 20.0, 100.0, coherence=bad)


def test_isotropic_ratio_is_the_integral_of_the_isotropic_spectrum():
    """rho(n) against the defining integral, computed numerically here."""
    from scipy.integrate import quad

    b = 1.5
    for n in (0.02, 0.1, 0.3, 1.0):
        def s2(m, n=n):  # the 2-D isotropic spectrum along m for w = 2
            return (n * n + m * m) ** -1.5
        num = quad(s2, 0, np.inf, weight="cos", wvar=2 * math.pi * b)[0]
        den = quad(s2, 0, np.inf)[0]
        assert float(road4.isotropic_ratio(n, b)) == pytest.approx(num / den, rel=1e-6)
    r = road4.isotropic_ratio(np.linspace(0.0, 3.0, 50), b)
    assert r[0] == 1.0 and np.all(np.diff(r) < 0) and r[-1] < 1e-5


def test_isotropic_tracks_have_the_model_s_cross_spectrum():
    """The synthesised left and right tracks' band-averaged cross-to-auto spectral ratio
    follows rho(n) (long road, Welch estimates in distance)."""
    from scipy.signal import csd, welch

    v, length = 20.0, 2000.0
    r = road4.iso("C", v, length, seed=11, coherence="isotropic", track=1.5)
    dx = 0.05
    x = np.arange(0.0, length - 1.0, dx)
    zl, zr = r["fl"](x / v)[0], r["fr"](x / v)[0]
    f, gll = welch(zl, fs=1 / dx, nperseg=4096)
    _, grr = welch(zr, fs=1 / dx, nperseg=4096)
    _, glr = csd(zl, zr, fs=1 / dx, nperseg=4096)
    for lo, hi in ((0.05, 0.12), (0.12, 0.3), (0.3, 0.8)):
        band = (f >= lo) & (f < hi)
        est = np.sum(glr[band].real) / np.sqrt(np.sum(gll[band]) * np.sum(grr[band]))
        # the estimate weights rho by the spectrum over the band: so does the model value
        model = np.sum(road4.isotropic_ratio(f[band], 1.5) * gll[band]) / np.sum(gll[band])
        assert est == pytest.approx(model, abs=0.05), (lo, hi)


def test_from_spec():
    r = road4.from_spec("pothole:0.04x1.0@13", wheels="left", wheelbase=2.6)
    t = np.linspace(0, 2, 201)
    np.testing.assert_allclose(r["rl"](t + 0.2)[0], r["fl"](t)[0], atol=1e-15)
    i = road4.from_spec("iso:B@20:len=50", seed=4, coherence=0.5)
    assert i["fl"].name.startswith("iso8608-B-20mps-50m-seed4")
    c = road4.from_spec("case3", wheels="fr")
    assert c["fr"].name == "case3" and c["fl"].name == "flat"
    with pytest.raises(ValueError, match="road spec"):
        road4.from_spec("hole:3")
