"""The sampled-data loop: a default rate that is clean, the limit-cycle test, its arguments."""

import warnings

import numpy as np
import pytest

from suspensionlab import simulate
from suspensionlab.scoring.metrics import LIMIT_CYCLE_THRESHOLD_MA, detect_limit_cycle
from suspensionlab.sim.sampled import DEFAULT_RATE_HZ, DiscreteNAC, simulate_sampled


def test_default_rate_does_not_limit_cycle():
    """The old default (10 kHz) gave a peak current of 3 142 mA against 1.8 mA for the
    continuous loop, with no warning; the default is now 100 kHz, above the ~80 kHz the loop
    needs."""
    assert DEFAULT_RATE_HZ == 100e3
    cont = simulate("nac", case=1, t_end=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # neither a RuntimeWarning nor a DeprecationWarning
        r = simulate_sampled(case=1, t_end=1.0)
    assert r.system == "nac_sampled" and r.diagnostics["rate_hz"] == 100e3
    assert r.metrics["u_max_abs"] == pytest.approx(cont.metrics["u_max_abs"], rel=0.01)
    assert not r.limit_cycle and r.limit_cycle.assessed
    assert np.max(np.abs(r.xs - cont.xs)) < 1e-6


def test_limit_cycle_is_flagged_and_warned():
    with pytest.warns(RuntimeWarning, match=r"50000 Hz limit-cycles: valve current RMS"):
        r = simulate_sampled(case=1, t_end=1.0, rate_hz=50e3)
    lc = r.limit_cycle
    assert lc and lc.detected and lc.rms_late_mA > 100
    # on the full-rate u: the loop's lightly damped 8.1 krad/s mode (1.29 kHz)
    assert lc.frequency_hz == pytest.approx(8.1e3 / (2 * np.pi), rel=0.03)
    assert "limit cycle" in repr(r)


def test_limit_cycle_detector_on_signals():
    t = np.arange(0, 2.0, 1e-3)
    quiet = t >= 1.0
    sustained = np.where(quiet, 50.0 * np.sin(2 * np.pi * 1288.0 * t), 0.0)
    lc = detect_limit_cycle(t, sustained, 1.0)  # 1.29 kHz on a 1 kHz grid: aliased, same RMS
    assert lc.detected and lc.rms_late_mA == pytest.approx(50 / np.sqrt(2), rel=0.05)
    decaying = np.where(quiet, 50.0 * np.exp(-(t - 1.0) / 0.05) * np.sin(2 * np.pi * 9 * t),
                        0.0)
    assert not detect_limit_cycle(t, decaying, 1.0)
    small = 0.5 * LIMIT_CYCLE_THRESHOLD_MA * np.sin(2 * np.pi * 30 * t)
    assert not detect_limit_cycle(t, small, 1.0)
    offset = np.full_like(t, 500.0)  # a steady current is not an oscillation
    assert not detect_limit_cycle(t, offset, 1.0)
    short = detect_limit_cycle(t, sustained, 1.99)
    assert not short and not short.assessed and "not assessed" in short.describe()


def test_continuous_loops_do_not_limit_cycle(cases):
    for (system, c), r in cases.items():
        assert not r.limit_cycle, (system, c, r.limit_cycle.describe())


def test_sample_period_is_a_deprecated_alias():
    with pytest.warns(DeprecationWarning, match="rate_hz"):
        a = simulate_sampled(case=1, t_end=0.1, sample_period=1e-5)
    b = simulate_sampled(case=1, t_end=0.1, rate_hz=1e5)
    assert np.array_equal(a.xs, b.xs)
    with pytest.raises(ValueError, match="not both"), pytest.warns(DeprecationWarning):
        simulate_sampled(case=1, t_end=0.1, sample_period=1e-5, rate_hz=1e5)


@pytest.mark.parametrize("kwargs,exc,match", [
    ({"rate_hz": True}, TypeError, "rate_hz"),
    ({"rate_hz": "100e3"}, TypeError, "rate_hz"),
    ({"rate_hz": 0.0}, ValueError, "rate_hz"),
    ({"rate_hz": float("inf")}, ValueError, "rate_hz"),
    ({"case": 2.7}, TypeError, "case"),
    ({"case": 1, "road": object()}, ValueError, "either case= or road="),
    ({"t_end": True}, TypeError, "t_end"),
    ({"dt_out": 1.5e-5}, ValueError, "whole multiple of the sample period"),
    ({"filtered": "yes"}, TypeError, "filtered"),
    ({"t_end": 1e4}, ValueError, "samples, more than"),
])
def test_sampled_arguments_refused(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        simulate_sampled(**kwargs)


def test_discrete_controller_refuses_bools_and_strings():
    c = DiscreteNAC()
    meas = dict(xs=0.0, vs=0.0, xu=0.0, vu=0.0, PL=0.0, Av=0.0, xr=0.0, vr=0.0)
    with pytest.raises(TypeError, match="dt"):
        c.step(meas, True)
    with pytest.raises(TypeError, match="measurement xs"):
        c.step({**meas, "xs": True}, 1e-4)
    with pytest.raises(ValueError, match="8 numbers"):
        c.step(np.array(["a"] * 8), 1e-4)
    assert c.step(np.zeros(8, dtype=np.int64), np.float32(1e-4)) == 0.0
