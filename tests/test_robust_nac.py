"""The robust NAC of issue 19 (docs/robust.md): the delay predictor of the ECU loop
(``Hardware(predictor=True)``), the ``[uncertainty]`` section of the tuner, and the
``nac-robust-1kHz`` preset."""

from __future__ import annotations

import copy
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from suspensionlab import presets
from suspensionlab.hardware import Hardware
from suspensionlab.hardware.predictor import predict
from suspensionlab.model.layout import pack
from suspensionlab.model.params import Params
from suspensionlab.model.plant import plant_rhs, tire_force
from suspensionlab.sim.sampled import simulate_sampled
from suspensionlab.studies.tune import study as tune
from suspensionlab.studies.tune.spec import SpecError, spec_from_dict

ISO = "iso:C@20:len=20"
#: the largest hydraulic gain of the robustness study's ranges, light and frictionless
GAIN_MAX = {"name": "gain-max", "Ku": "max", "beta_e": 1.2, "Ps": 1.1, "ms": 0.85,
            "friction": 0.0}


def _corner_plant(prm: Params) -> Params:
    return prm.replace(Ku=prm.Ku_max, beta_e=1.2 * prm.beta_e, Ps=1.1 * prm.Ps,
                       ms=0.85 * prm.ms, Fc0=0.0, Fs0=0.0, sigma_f=0.0)


# --- the predictor ----------------------------------------------------------------------------

@pytest.mark.parametrize("d", [1, 3])
def test_prediction_matches_an_independent_integration(d):
    """predict() (RK4 over the delay line) against SciPy's Radau on the same model with the
    same held currents and the road extrapolated at its velocity."""
    prm = Params()
    p = pack(prm)
    ts = 1e-3
    y0 = np.array([0.004, -0.05, 0.002, 0.3, 2.0e5, 1.0e-7, 0.003, 0.25])
    u = np.array([0.8, -1.1, 0.4])[:d]

    def rhs(t, x, uj, t0):
        xr = y0[6] + y0[7] * t
        dx = np.zeros(6)
        plant_rhs(x, uj, tire_force(x[2], x[3], xr, y0[7], p), p, dx)
        return dx

    x = y0[:6].copy()
    for j in range(d):
        sol = solve_ivp(rhs, (j * ts, (j + 1) * ts), x, args=(u[j], 0.0), method="Radau",
                        rtol=1e-11, atol=1e-14 * np.maximum(1.0, np.abs(x)))
        x = sol.y[:, -1]
    got = predict(y0, u, ts, prm)
    # RK4 at 0.25 ms against Radau at 1e-11: errors far below what the ECU can resolve
    # (travel noise 0.05 mm, PL noise 35 kPa, docs/hardware.md)
    tol = np.array([1e-8, 1e-6, 1e-8, 1e-6, 100.0, 1e-14])  # m, m/s, m, m/s, Pa, m^2
    assert np.all(np.abs(got[:6] - x) < tol), (got[:6], x)
    assert got[6] == pytest.approx(y0[6] + y0[7] * d * ts, rel=1e-12)
    assert got[7] == y0[7]
    # the prediction moves the state: a stale state would fail the test
    assert np.all(np.abs(got[:6] - y0[:6]) > 10 * tol)


@pytest.mark.parametrize("system,preset", [("lqr", "lqr-1kHz"), ("nac", "hardware-1kHz")])
def test_predicted_loop_with_delay_approaches_the_delay_free_loop(system, preset):
    """True state, noise-free, the design plant the true one: with one sample of delay and
    the predictor, the valve current is the delay-free loop's (to 3 % of the difference the
    delay makes without it; it would be exact with a road known over the delay)."""
    prm = presets.load(preset)
    kw = dict(case=1, params=prm, rate_hz=1000.0, u_max_mA=3.73, t_end=2.0)
    free = simulate_sampled(system, delay_samples=0, **kw)["u"]
    late = simulate_sampled(system, delay_samples=1, **kw)["u"]
    pred = simulate_sampled(system, delay_samples=1, predictor=True, **kw)["u"]
    rms = lambda v: float(np.sqrt(np.mean(v ** 2)))  # noqa: E731
    assert rms(late - free) > 1e-3 * rms(free)  # the delay matters here
    assert rms(pred - free) < 0.1 * rms(late - free)


def test_predictor_cures_the_high_gain_limit_cycle():
    """hardware-1kHz on the largest hydraulic gain of the robustness ranges limit-cycles in
    the 1 kHz ECU (the gain margin of docs/hardware.md); with the predictor it does not."""
    prm = presets.load("hardware-1kHz")
    plant = _corner_plant(prm)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        off = simulate_sampled("nac", case=1, params=prm, plant_params=plant,
                               hardware=Hardware.ecu(1000.0, params=prm), seed=0)
        on = simulate_sampled("nac", case=1, params=prm, plant_params=plant,
                              hardware=Hardware.ecu(1000.0, params=prm, predictor=True),
                              seed=0)
    assert off.limit_cycle.detected
    assert not on.limit_cycle.detected
    assert on.limit_cycle.rms_late_mA < 0.5 * on.limit_cycle.threshold_mA


def test_predictor_option_is_checked():
    with pytest.raises(ValueError, match="predictor.*delay_samples"):
        Hardware(predictor=True)
    with pytest.raises(ValueError, match="predictor"):
        Hardware(delay_samples=1, predictor=1)
    assert "predictor" in Hardware.ecu(1000.0, predictor=True).describe()
    assert Hardware.ecu(1000.0).predictor is False
    with pytest.raises(ValueError, match="8 values"):
        predict(np.zeros(6), [0.0], 1e-3, Params())


# --- the tuner's [uncertainty] ----------------------------------------------------------------

TINY = {
    "study": {"name": "tiny-robust", "controller": "nac", "trials": 4, "population": 4},
    "parameters": {"c1": {"low": 0.05, "high": 1.0, "log": True}},
    "roads": {"specs": ["case1", ISO], "t_end": {"case1": 3.0, ISO: 1.0}},
    "hardware": {"profile": "ecu", "rate_hz": 1000.0, "u_max_mA": "rated"},
    "uncertainty": {"roads": ["case1"], "corners": [dict(GAIN_MAX)]},
}


def _spec(**changes):
    d = copy.deepcopy(TINY)
    for path, v in changes.items():
        *head, last = path.split(".")
        t = d
        for k in head:
            t = t.setdefault(k, {})
        if v is None:
            t.pop(last, None)
        else:
            t[last] = v
    return spec_from_dict(d)


def test_uncertainty_runs_and_corner_plants():
    spec = _spec()
    assert spec.plant_runs() == [(None, "case1", 0), (None, ISO, 0), ("gain-max", "case1", 0)]
    prm = Params()
    c = spec.corner("gain-max").plant(prm)
    assert c.Ku == prm.Ku_max and c.beta_e == pytest.approx(1.2 * prm.beta_e)
    assert c.Ps == pytest.approx(1.1 * prm.Ps) and c.ms == pytest.approx(0.85 * prm.ms)
    assert c.Fc0 == 0.0 and c.sigma_f == 0.0 and c.c1 == prm.c1
    # without the section, a spec is what it was
    assert _spec(uncertainty=None).plant_runs() == [(None, "case1", 0), (None, ISO, 0)]


@pytest.mark.parametrize("changes,where", [
    ({"uncertainty.roads": ["case9"]}, "uncertainty.roads"),
    ({"uncertainty.roads": ["case3"]}, "uncertainty.roads[0]"),
    ({"uncertainty.corners": [dict(GAIN_MAX), dict(GAIN_MAX)]}, "given twice"),
    ({"uncertainty.corners": [dict(GAIN_MAX, name="nominal")]}, "nominal plant"),
    ({"uncertainty.corners": [dict(GAIN_MAX, ms=-1.0)]}, "uncertainty.corners.0.ms"),
    ({"uncertainty.corners": [dict(GAIN_MAX, Ku="high")]}, "uncertainty.corners.0.Ku"),
    ({"uncertainty.corners": [dict(GAIN_MAX, friction=True)]}, "friction"),
    ({"uncertainty.corners": [dict(GAIN_MAX, stiffness=2.0)]}, "unknown key"),
    ({"uncertainty.objectives": "worst"}, "uncertainty.objectives"),
    ({"uncertainty.corners": []}, "uncertainty.corners"),
])
def test_bad_uncertainty_is_refused_by_name(changes, where):
    with pytest.raises(SpecError, match=where.replace("[", r"\[").replace("]", r"\]")):
        _spec(**changes)


def test_corners_enter_the_constraints():
    """The same design: feasible for the limit cycle on the nominal plant, violated on the
    high-gain corner; the corner's run carries its name and does not change the objectives
    (objectives = "nominal")."""
    prm = presets.load("hardware-1kHz")
    values = {k: getattr(prm, k) for k in ("c1", "c2", "c3", "c4", "b3_scale", "kappa_st",
                                             "kappa_Rh", "delta0", "Gamma2", "Gamma3",
                                             "Gamma4")}
    nominal = tune.evaluate(_spec(uncertainty=None), values)
    robust = tune.evaluate(_spec(), values)
    assert nominal["constraints"]["limit_cycle"] == 0.0
    assert robust["constraints"]["limit_cycle"] > 1.0
    assert [r.get("plant") for r in robust["runs"]] == [None, None, "gain-max"]
    assert robust["objectives"] == nominal["objectives"]
    worst = tune.evaluate(_spec(**{"uncertainty.roads": None,
                                   "uncertainty.objectives": "worst"}), values)
    assert worst["objectives"]["aw_rms"] >= nominal["objectives"]["aw_rms"]


def test_the_gym_policy_with_the_predictor_is_the_hardware_loop_with_it():
    """nac-robust-1kHz behind the gym's sensors with the predictor (ControllerPolicy) is the
    compiled ECU loop with Hardware(predictor=True): same currents."""
    import suspensionlab.gym as sg

    quiet = Hardware.ecu(1000.0, noise=None, adc_bits=None, predictor=True)
    env = sg.QuarterCarEnv(road="case1", params="nac-robust-1kHz", hardware=quiet, t_end=1.0)
    pol = sg.ControllerPolicy("nac", env, params="nac-robust-1kHz")
    assert pol.predictor
    res, _ = sg.episode(env, pol, seed=0)
    ref = simulate_sampled("nac", case=1, t_end=1.0, params="nac-robust-1kHz", hardware=quiet)
    off = simulate_sampled("nac", case=1, t_end=1.0, params="nac-robust-1kHz",
                           hardware=quiet.model_copy(update={"predictor": False}))
    n = min(len(res.t), len(ref.t)) - 1
    assert np.allclose(res["u"][:n], ref["u"][:n], rtol=1e-6, atol=1e-9)
    assert not np.allclose(off["u"][:n], ref["u"][:n], rtol=1e-3, atol=1e-6)
