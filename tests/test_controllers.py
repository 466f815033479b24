"""The NAC and ANNC: structure, zero dynamics, the sampled-data controller, errata evidence."""

import re

import numpy as np
import pytest

from suspensionlab import simulate
from suspensionlab.model.params import Params
from suspensionlab.model.zero_dynamics import linearise, simulate_zero_dynamics
from suspensionlab.road import case, flat
from suspensionlab.sim.analysis import closed_loop_eigenvalues, fastest_mode
from suspensionlab.sim.sampled import DiscreteNAC, simulate_sampled


def test_annc_has_no_filter_and_nac_tracks_it(cases):
    annc = cases["annc", 1]
    nac = cases["nac", 1]
    assert np.all(annc.xf == 0) and np.all(annc.rho_f == 0)
    # NAC output y = xs - xf is small: the sprung mass follows the filter
    assert np.max(np.abs(nac.z1)) < 0.10 * np.max(np.abs(nac.xs))
    # the filter widens its band where psi or phi act (eq. 15)
    assert nac.rho_f.max() > nac.params.delta0 * 1.5 and nac.rho_f.min() == pytest.approx(
        nac.params.delta0, rel=1e-6)


def test_controller_signals_present(cases):
    r = cases["nac", 2]
    for name in ("u", "PL", "z1", "z2", "z3", "z4", "beta_hat", "W2_norm", "W3_norm",
                 "W4_norm", "rho_f", "xf", "XL"):
        assert name in r.columns and np.all(np.isfinite(r[name])), name
    assert np.max(r.W4_norm) > 0  # the networks adapt
    lo, hi = r.params.beta_bounds
    assert np.all((r.beta_hat >= lo - 1e-9) & (r.beta_hat <= hi + 1e-9))  # projection (50)


def test_zero_dynamics_linearisation():
    zd = linearise()
    assert zd.stable
    # Lyapunov equation A^T P + P A = -Q, P symmetric positive definite
    assert np.allclose(zd.A.T @ zd.P + zd.P @ zd.A, -zd.Q, atol=1e-9)
    assert np.all(np.linalg.eigvalsh(0.5 * (zd.P + zd.P.T)) > 0)
    # the filter pole is -delta0 and the landing-tire pole -Kt/Ct
    ev = np.sort(zd.eigenvalues.real)
    prm = Params()
    assert ev[0] == pytest.approx(-prm.Kt / prm.Ct)
    assert np.any(np.isclose(zd.eigenvalues, -prm.delta0, rtol=0.01))


def test_zero_dynamics_bounded_under_case2():
    t, Z = simulate_zero_dynamics(case(2), t_end=3.0)
    assert np.all(np.isfinite(Z))
    assert np.max(np.abs(Z[:, 1])) < 0.2  # xu bounded
    prm = Params()
    xr, vr = case(2)(t)
    x9 = (prm.Kt * (Z[:, 1] - xr) + prm.Ct * (Z[:, 2] - vr)) / prm.W / prm.kappa_w
    assert np.max(np.abs(x9)) < 10  # X9 = Rh / kappa_w (algebraic) bounded too
    assert np.max(np.abs(Z[-1])) < 0.01 * np.max(np.abs(Z))  # and decaying after the road


def test_discrete_controller_reset_and_errors():
    c = DiscreteNAC()
    meas = dict(xs=0.0, vs=0.0, xu=0.0, vu=0.0, PL=0.0, Av=0.0, xr=0.0, vr=0.0)
    assert c.step(meas, 1e-4) == 0.0
    c.step({**meas, "xu": 0.01, "vu": 0.3}, 1e-4)
    assert not np.allclose(c.state[2:], 0.0) or c.state[0] != 0.0
    c.reset()
    assert c.state[0] == 0.0 and c.step(meas, 1e-4) == 0.0
    with pytest.raises(ValueError, match="missing"):
        c.step({"xs": 0.0}, 1e-4)
    with pytest.raises(ValueError, match="dt"):
        c.step(meas, -1.0)


def test_sampled_loop_converges_to_continuous():
    """Halving the sample period halves the deviation from the continuous loop (ZOH is
    first order)."""
    ref = simulate("nac", case=1, t_end=0.7, rtol=1e-9)
    errs = []
    for rate in (1e5, 2e5):
        r = simulate_sampled(case=1, t_end=0.7, rate_hz=rate, dt_out=1e-3)
        k = np.minimum(np.searchsorted(ref.t, r.t - 1e-12), ref.t.size - 1)
        errs.append(np.max(np.abs(r.xs - ref.xs[k])))
    assert errs[1] < 0.7 * errs[0]
    assert errs[1] < 1e-3 * np.max(np.abs(ref.xs))


def test_sampled_loop_limit_cycles_at_50khz():
    """The lightly damped 8.1 krad/s mode of the loop (errata E14) is destabilised by a ZOH at
    practical sample rates: at 50 kHz the current grows far beyond the continuous loop's."""
    cont = simulate("nac", case=1, t_end=0.7).metrics["u_max_abs"]
    r = simulate_sampled(case=1, t_end=0.7, rate_hz=50e3, dt_out=1e-3)
    assert r.metrics["u_max_abs"] > 20 * cont


def test_printed_design_gains():
    """Errata E14: with unit gains the loop has a 4.4e4 rad/s mode with damping < 0.01 and the
    ANNC is unstable; with the nominal gains the fastest mode is 8.1e3 rad/s."""
    printed = Params().replace(design_gains="printed")
    wn, zeta = fastest_mode("nac", printed)
    assert wn == pytest.approx(4.43e4, rel=0.01) and zeta < 0.01
    assert closed_loop_eigenvalues("annc", printed).real.max() > 0
    wn, zeta = fastest_mode("nac")
    assert wn == pytest.approx(8.1e3, rel=0.01) and 0.02 < zeta < 0.05
    assert closed_loop_eigenvalues("nac").real.max() <= 1e-9
    assert closed_loop_eigenvalues("annc").real.max() <= 1e-9


def test_printed_vt_is_unphysical():
    """Errata E1: the printed Vt puts a hydraulic mode at ~8e10 rad/s."""
    wn, _ = fastest_mode("nac", Params().replace(Vt=135.4e-13))
    assert wn > 1e10


def test_divergence_reports_time_and_state():
    from suspensionlab.sim.results import SimulationError

    # kappa_Rh = 200 (40 x the calibrated value) blows the loop up at the first landing
    with pytest.raises(SimulationError, match=r"diverged .*at t = 0\.5\d* s; state: xs="):
        simulate("nac", case=2, params={"kappa_Rh": 200.0}, max_steps=300_000)
    # Case 2 needs ~37 000 steps; the up-front estimate (sim.checks, 2 x the stability
    # limit) is 1.47e4: below it the run is refused before it starts, above it it stops
    with pytest.raises(ValueError, match=r"needs at least 1\.47e\+04 steps .* max_steps = 8000"):
        simulate("nac", case=2, max_steps=8_000)
    with pytest.raises(SimulationError,
                       match=r"too many steps \(max_steps = 20000\) at t = .* s; state: xs="):
        simulate("nac", case=2, max_steps=20_000)
    with pytest.raises(ValueError, match="Ct must be > 0"):
        simulate("nac", road=flat(), params={"Ct": 0.0})


def test_unfinishable_runs_refused_up_front():
    """The printed Vt (errata E1) would need ~7e10 explicit steps: refused at once, with the
    reason, instead of grinding through max_steps."""
    with pytest.raises(ValueError, match=r"fastest mode is 8\.\d+e\+10 rad/s"):
        simulate("nac", case=1, params={"Vt": 135.4e-13})
    with pytest.raises(ValueError, match=r"rk4 with dt = 0\.001 s is unstable"):
        simulate("nac", case=1, method="rk4", dt=1e-3)
    r = simulate("nac", case=1, method="rk4", dt=1e-4)  # inside the limit: runs
    assert r.metrics["compensation_pct"] == pytest.approx(
        simulate("nac", case=1).metrics["compensation_pct"], rel=1e-3)


def test_rk4_on_a_controller_needs_an_explicit_dt():
    """The stability check linearises the loop at rest, where dt = 1e-4 s passes; the loop is
    stiffer where the actuator saturates or the wheel lands, so rk4 without dt is refused."""
    with pytest.raises(ValueError, match=r"rk4.* needs an explicit dt.*at rest only"):
        simulate("nac", case=2, method="rk4")
    with pytest.raises(ValueError, match=r"dt is the step of method='rk4'"):
        simulate("nac", case=1, dt=1e-4)  # dopri5 would silently ignore it


def test_rk4_divergence_says_why_and_a_smaller_dt_works():
    from suspensionlab.sim.results import SimulationError

    with pytest.raises(SimulationError) as err:
        simulate("nac", case=2, method="rk4", dt=1e-4)
    msg = str(err.value)
    assert re.search(r"rk4 with dt = 0\.0001 s diverged at t = 0\.57\d* s", msg), msg
    assert "stiffens when the actuator saturates or the wheel lands" in msg
    assert "reduce dt or use dopri5" in msg and err.value.hint
    ref = simulate("nac", case=2)
    r = simulate("nac", case=2, method="rk4", dt=2e-5)  # measured: 3e-5 is the edge
    assert r.stats.method == "rk4" and r.stats.accepted_steps >= 150_000
    assert r.metrics["max_abs_xs"] == pytest.approx(ref.metrics["max_abs_xs"], rel=1e-3)
    assert len(r.metrics["liftoff_intervals"]) == len(ref.metrics["liftoff_intervals"])
