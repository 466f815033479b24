"""The hardware loop (suspensionlab.sim.sampled.simulate_sampled with the options of
suspensionlab.hardware): delay, current limit, converters, noise, estimator, every controller."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from suspensionlab.controllers import CONTROLLERS
from suspensionlab.hardware import Hardware, SensorNoise
from suspensionlab.hardware import estimator as est
from suspensionlab.hardware.ecu import quantise
from suspensionlab.model.params import Params
from suspensionlab.sim.results import SimulationError
from suspensionlab.sim.sampled import HW_OUTPUTS, simulate_sampled

# a NAC that the ideal 1 kHz loop does not destabilise (docs/hardware.md): small c_i, b3 scaled
CALM = dict(b3_scale=0.003, c1=5.0, c2=5.0, c3=0.3, c4=5.0)


def _run(system="nac", t_end=0.6, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # limit-cycle warnings are asserted
        return simulate_sampled(system, case=1, t_end=t_end, dt_out=1e-3, **kw)


@pytest.mark.parametrize("d", [1, 3])
def test_delay_shifts_the_response_by_the_delay(d):
    """From rest, the first current the valve receives comes d samples later, and equal."""
    a = _run(params=CALM, rate_hz=1000.0)
    b = _run(params=CALM, rate_hz=1000.0, delay_samples=d)
    ua, ub = a["u"], b["u"]
    k = int(np.flatnonzero(np.abs(ua) > 0)[0])
    assert k > 0 and np.all(ub[:k + d] == 0.0)
    assert ub[k + d] == ua[k]
    # the valve gets exactly what the controller commanded d samples before
    assert np.array_equal(b["u"][d:], b["u_cmd"][:-d])
    assert np.all(b["u"][:d] == 0.0)
    # the plant meets the current d samples later: its valve opens later
    ia = int(np.flatnonzero(np.abs(a["Av"]) > 0)[0])
    ib = int(np.flatnonzero(np.abs(b["Av"]) > 0)[0])
    assert ib - ia == d


@settings(max_examples=12, deadline=None)
@given(u_max=st.floats(0.2, 20.0), bits=st.sampled_from([None, 8, 12]),
       system=st.sampled_from(["nac", "lqr", "skyhook"]))
def test_current_limit_is_never_exceeded(u_max, bits, system):
    r = _run(system, t_end=0.7, rate_hz=1000.0, u_max_mA=u_max, dac_bits=bits)
    u = r["u"]
    assert r.diagnostics["u_peak_sampled_mA"] <= u_max * (1 + 1e-12)
    assert np.max(np.abs(u)) <= u_max * (1 + 1e-12)
    if bits is not None:  # every value on the DAC's grid
        q = 2 * u_max / 2 ** bits
        assert np.allclose(u / q, np.round(u / q), atol=1e-6)


def test_noise_is_seeded_and_reproducible():
    hw = Hardware.ecu(1000.0, params=Params(**CALM))
    a = _run(params=CALM, hardware=hw, seed=7)
    b = _run(params=CALM, hardware=hw, seed=7)
    c = _run(params=CALM, hardware=hw, seed=8)
    assert np.array_equal(a["u"], b["u"]) and np.array_equal(a["xs"], b["xs"])
    assert not np.array_equal(a["u"], c["u"])
    quiet = hw.model_copy(update={"noise": None})
    d = _run(params=CALM, hardware=quiet, seed=7)
    e = _run(params=CALM, hardware=quiet, seed=8)
    assert np.array_equal(d["u"], e["u"])  # without noise the seed changes nothing


def test_noise_level_is_the_sensors():
    """With the controller at rest (flat road), the travel the estimator sees scatters with
    the sensor's s.d.; the accelerometer's per-sample s.d. grows as sqrt(rate)."""
    n = SensorNoise()
    s1 = n.sigmas(1000.0)
    s4 = n.sigmas(4000.0)
    assert s4[1] == pytest.approx(2 * s1[1]) and s4[0] == s1[0]
    assert s1[1] == pytest.approx(200e-6 * 9.80665 * math.sqrt(500.0))


@settings(max_examples=30, deadline=None)
@given(v=st.floats(-1e3, 1e3), bits=st.integers(4, 16), half=st.floats(0.1, 100.0))
def test_quantiser_is_mid_tread_and_saturates(v, bits, half):
    q = 2 * half / 2 ** bits
    y = quantise(v, q, half)
    assert -half - 1e-12 <= y <= half - q + 1e-9 * half
    assert y / q == pytest.approx(round(y / q), abs=1e-9)
    if -half <= v <= half - q:
        assert abs(y - v) <= q / 2 * (1 + 1e-9)
    assert quantise(v, 0.0, half) == v


@pytest.mark.parametrize("bits", [4, 6, 8])
def test_a_converter_has_two_to_the_bits_codes(bits):
    codes = {quantise(v, 2.0 / 2 ** bits, 1.0) for v in np.linspace(-1.5, 1.5, 20001)}
    assert len(codes) == 2 ** bits


@settings(max_examples=10, deadline=None)
@given(rate=st.sampled_from([500.0, 1000.0, 2000.0, 10000.0]),
       noisy=st.booleans(), bits=st.sampled_from([None, 12]))
def test_kalman_filter_is_stable(rate, noisy, bits):
    hw = Hardware(rate_hz=rate, estimator="kalman", noise="realistic" if noisy else None,
                  adc_bits=bits)
    d = est.design(Params(), hw)
    assert np.max(np.abs(d.error_poles())) < 1.0


def test_kalman_estimates_track_the_true_state():
    """On Case 1, the velocities and the travel the controller gets follow the truth."""
    r = _run(params=CALM, t_end=2.0, hardware=Hardware(rate_hz=1000.0, estimator="kalman",
                                                      noise="realistic", adc_bits=12))
    for name in ("vs", "vu"):
        err = np.sqrt(np.mean((r[name] - r[f"{name}_hat"]) ** 2))
        assert err < 0.3 * np.sqrt(np.mean(r[name] ** 2)), name
    st_hat = r["xs_hat"] - r["xu_hat"]
    assert np.max(np.abs(st_hat - r["ST"])) < 2e-3
    # PL is the pressure transducers' reading, Av the valve model's prediction
    assert np.max(np.abs(r["Av_hat"] - r["Av"])) < 0.02 * np.max(np.abs(r["Av"])) + 1e-12


def test_ideal_estimator_hands_the_controller_the_true_state():
    r = _run(params=CALM, rate_hz=1000.0)
    for name in ("xs", "vs", "xu", "vu", "PL", "Av"):
        assert np.array_equal(r[name], r[f"{name}_hat"])


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_every_controller_runs_in_the_ecu_loop(name):
    if name == "hinf":
        pytest.importorskip("slycot")
    try:
        r = _run(name, t_end=0.4, hardware="ecu-1kHz")
    except SimulationError as exc:  # a loop may diverge; it must say when and where
        assert "diverged at t =" in str(exc)
        return
    assert r.system == f"{name}_sampled"
    for c in ("xs", "u", "ST", "F_contact", *HW_OUTPUTS):
        assert c in r.columns
    assert np.max(np.abs(r["u"])) <= r.diagnostics["hardware"]["u_max_mA"] * (1 + 1e-12)


def test_passive_in_the_loop_is_the_passive_run():
    r = _run("passive", hardware="ecu-1kHz")
    assert r.system == "passive" and r.diagnostics["u_peak_sampled_mA"] == 0.0


def test_plant_params_change_the_plant_not_the_design():
    heavy = Params(**CALM).replace(ms=290.0 * 1.15)
    a = _run(params=CALM, rate_hz=1000.0)
    b = _run(params=CALM, plant_params=heavy, rate_hz=1000.0)
    assert not np.allclose(a["xs"], b["xs"])
    assert b.params.ms == pytest.approx(333.5)
    assert b.diagnostics["design_params"].ms == 290.0


@pytest.mark.parametrize("kw, field", [
    (dict(rate_hz=-1.0), "rate_hz"), (dict(rate_hz=float("nan")), "rate_hz"),
    (dict(delay_samples=True), "delay_samples"), (dict(delay_samples=1.5), "delay_samples"),
    (dict(u_max_mA=0.0), "u_max_mA"), (dict(noise=True), "noise"),
    (dict(noise="loud"), "noise"), (dict(adc_bits=2), "adc_bits"),
    (dict(estimator="magic"), "estimator"), (dict(hardware="ecu-3kHz"), "ecu-3kHz"),
    (dict(seed=-1), "seed"), (dict(seed=True), "seed"),
])
def test_bad_hardware_options_are_refused_by_name(kw, field):
    with pytest.raises((ValueError, TypeError), match=field):
        simulate_sampled("nac", case=1, t_end=0.01, **kw)


def test_system_name_comes_first():
    with pytest.raises(TypeError, match="case=1"):
        simulate_sampled(1)


def test_a_slow_ecu_is_recorded_between_its_samples():
    """At 500 Hz the default grid is 1 ms (ISO 2631 weighting needs 800 Hz): the records at
    the samples are those of the 2 ms grid, and the plant moves in between."""
    from suspensionlab.scoring.scores import scores

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        fine = simulate_sampled("lqr", case=1, t_end=1.2, hardware=Hardware.ecu(500.0))
        coarse = simulate_sampled("lqr", case=1, t_end=1.2, hardware=Hardware.ecu(500.0),
                                  dt_out=2e-3)
    assert np.allclose(np.diff(fine.t), 1e-3)
    for c in ("xs", "xu", "PL", "Av", "u", "u_cmd", "vs_hat"):
        assert np.array_equal(fine[c][::2], coarse[c]), c
    assert np.all(fine["u"][1::2] == fine["u"][0:-1:2])  # held between samples
    assert not np.array_equal(fine["xs"][1::2], fine["xs"][0:-1:2])
    assert math.isfinite(scores(fine)["aw_rms"])
    with pytest.raises(ValueError, match="whole fraction"):
        simulate_sampled("lqr", case=1, t_end=0.1, hardware=Hardware.ecu(500.0),
                         dt_out=0.75e-3)


def test_cli_run_on_an_ecu():
    from typer.testing import CliRunner

    from suspensionlab.apps.cli import app

    r = CliRunner().invoke(app, ["run", "--case", "1", "--t-end", "1.2", "--system", "lqr",
                                 "--params", "lqr-1kHz", "--hardware", "ecu-1kHz"])
    assert r.exit_code == 0, r.output
    assert "limit cycle" in r.output and "zoh 0.001 s" in r.output
    bad = CliRunner().invoke(app, ["run", "--case", "1", "--hardware", "ecu-3kHz"])
    assert bad.exit_code == 2 and "ecu-3kHz" in bad.output


def test_a_small_sustained_oscillation_of_a_rated_valve_is_a_limit_cycle():
    """The first study's pick keeps a 51 Hz, ~0.7 mA oscillation after Case 1 in the 1 kHz
    ECU: under the unrated 1 mA floor, but 18 % of the 3.73 mA rating: flagged."""
    from suspensionlab.sim.sampled import limit_cycle_threshold_mA

    assert limit_cycle_threshold_mA(3.73) == pytest.approx(0.1865)
    assert limit_cycle_threshold_mA(None) == 1.0
    first_pick = dict(c1=0.0357398, c2=10.1308, c3=0.0402802, c4=1.39956, b3_scale=9.4995e-4,
                      kappa_st=0.140477, kappa_Rh=2.71455, delta0=13.6001, Gamma2=0.00571274,
                      Gamma3=0.00164808, Gamma4=0.0925253)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        r = simulate_sampled("nac", case=1, params=first_pick, hardware="ecu-1kHz")
    lc = r.limit_cycle
    assert lc and 0.19 < lc.rms_late_mA < 1.0 and 45 < lc.frequency_hz < 56


@pytest.mark.parametrize("kw, match", [
    (dict(rate_hz=1000.0, noise="realistic"), "ideal estimator"),
    (dict(rate_hz=1000.0, adc_bits=12), "ideal estimator"),
    (dict(rate_hz=1000.0, dac_bits=12), "dac_bits needs u_max_mA"),
])
def test_options_that_would_be_ignored_are_refused(kw, match):
    with pytest.raises(ValueError, match=match):
        simulate_sampled("lqr", case=1, t_end=0.01, **kw)
    hw = Hardware.ecu(1000.0).model_copy(update={"estimator": "ideal"})  # not validated
    with pytest.raises(ValueError, match="ideal estimator"):
        simulate_sampled("lqr", case=1, t_end=0.01, hardware=hw)


def test_default_grid_keeps_iso_weighting_at_every_rate():
    from suspensionlab.scoring.scores import scores

    for rate in (1550.0, 700.0):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            r = simulate_sampled("lqr", case=1, t_end=1.2, rate_hz=rate, params="lqr-1kHz")
        assert np.max(np.diff(r.t)) <= 1.0 / 800.0 * (1 + 1e-9)  # output grid of 800 Hz or more
        assert np.isfinite(scores(r)["aw_rms"])


def test_cli_hardware_refuses_what_it_would_ignore():
    from typer.testing import CliRunner

    from suspensionlab.apps.cli import app

    for args in (["--hardware", "ecu-1kHz", "--method", "rk4", "--dt", "1e-5"],
                 ["--seed", "3"]):
        r = CliRunner().invoke(app, ["run", "--case", "1", *args])
        assert r.exit_code == 2, (args, r.output)


def test_discrete_nac_refuses_a_step_longer_than_a_second():
    from suspensionlab.sim.sampled import DiscreteNAC

    with pytest.raises(ValueError, match="at most 1 s"):
        DiscreteNAC().step(dict(xs=0, vs=0, xu=0, vu=0, PL=0, Av=0, xr=0, vr=0), dt=1e9)
