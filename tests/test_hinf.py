"""The H-infinity controller: its design is what python-control's hinfsyn computes (and is
checked), the simulator's linearised loop is that design's closed loop, the loop is robust to
the friction the design model leaves out, and it runs the arena's roads.

slycot (GPL) is an optional extra: every test that designs skips without it, except the one
that checks the error a user without slycot gets."""

import sys

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment
from typer.testing import CliRunner

from suspensionlab import Params, simulate
from suspensionlab.controllers import CONTROLLERS, hinf
from suspensionlab.model.params import ParameterError


@pytest.fixture
def no_slycot(monkeypatch):
    """An environment without slycot (and with no cached design)."""
    monkeypatch.setitem(sys.modules, "slycot", None)  # `import slycot` raises ImportError
    monkeypatch.setattr(hinf, "_CACHE", {})


def test_without_slycot_simulate_says_how_to_install_it(no_slycot):
    with pytest.raises(ValueError) as err:
        simulate("hinf", case=1, t_end=0.5)
    msg = str(err.value)
    assert 'pip install "suspensionlab[hinf]"' in msg and "\n" not in msg
    assert isinstance(err.value, ImportError)


def test_without_slycot_the_cli_fails_with_one_line(no_slycot):
    from suspensionlab.apps.cli import app

    r = CliRunner().invoke(app, ["run", "--system", "hinf", "--case", "1", "--t-end", "0.5"])
    assert r.exit_code == 2
    err = r.stderr.strip()
    assert len(err.splitlines()) == 1 and 'pip install "suspensionlab[hinf]"' in err


def test_registered_with_what_a_car_measures():
    c = CONTROLLERS["hinf"]
    assert c.measures == ("xs", "vs", "xu", "PL")  # travel xs - xu, vs, PL: no vu, Av, road
    assert len(c.state_names) == hinf.N_STATES


@pytest.mark.parametrize("field, bad", [("hinf_noise", True), ("hinf_noise", 0.0),
                                        ("hinf_accel_hz", "20"), ("hinf_road_velocity", -1.0),
                                        ("hinf_flow_uncertainty", 1.0)])
def test_design_weights_are_validated(field, bad):
    with pytest.raises(ParameterError, match=field):
        Params(**{field: bad})


# --------------------------------------------------------------------- with slycot

@pytest.fixture(scope="module")
def control():
    pytest.importorskip("slycot")
    import control

    return control


@pytest.fixture(scope="module")
def design(control):
    return hinf.design(Params())


def test_design_is_hinfsyns_and_its_closed_loop_has_that_gamma(control, design):
    P = hinf.generalised_plant(Params())
    _, _, gamma, _ = control.hinfsyn(P, hinf.N_M, 1)
    assert design.source == "hinfsyn" and design.gamma == pytest.approx(gamma, rel=1e-12)
    for K in (design.K_opt, design.K):  # hinfsyn's, then the compiled
        cl = P.lft(K)  # positive feedback u = K y, python-control's convention for hinfsyn
        assert np.all(np.linalg.eigvals(cl.A).real < 0)
        # The optimal K has a pole near -5e11 rad/s, so its closed loop's A has a condition
        # number near 5e13 and SLICOT AB13DD's norm (peak at DC, -C A^-1 B) carries a rounding
        # error up to eps cond(A), about 1 %: it reads 0.9248 for gamma 0.9231 (the DC gain in
        # 50-digit arithmetic is gamma to 1e-9). The compiled (residualised) loop has cond(A)
        # near 1e6, so its norm is gamma to 1e-3.
        rtol = max(1e-3, np.finfo(float).eps * np.linalg.cond(cl.A))
        assert control.linfnorm(cl)[0] == pytest.approx(gamma, rel=rtol)
    # one pole at infinity residualised: order 6, padded to the compiled 7
    assert design.K_opt.nstates == 7 and design.K.nstates == 6
    assert np.max(np.abs(design.K_opt.poles())) > 1e3 * hinf.FAST
    assert np.max(np.abs(design.K.poles())) < hinf.FAST


def test_uncertainty_block_has_norm_below_one(design):
    """Small gain: the loop is stable for every friction law in the sector and every
    flow-gain factor in 1 +- hinf_flow_uncertainty."""
    assert design.norm_uncertain < 1.0


def _matched(a, b):
    """Largest relative distance between the eigenvalues a and their best matches in b."""
    cost = np.abs(a[:, None] - b[None, :]) / np.maximum(np.abs(a[:, None]), 1.0)
    i, j = linear_sum_assignment(cost)
    return cost[i, j].max()


def test_simulator_linearised_loop_has_the_designs_eigenvalues(control):
    """The compiled loop (finite differences of its right-hand side) and the design's closed
    loop P.lft(K) have the same eigenvalues, but for the acceleration weight's pole (the
    weight is only in the design) and the padding state's (only in the compiled controller).
    Friction off (no linearisation at rest; the design's centre damping is then the model's)
    and the plant's valve gain at the nominal one the design uses."""
    from suspensionlab.sim.analysis import jacobian

    prm = Params(Fc0=0.0, Fs0=0.0, Ku=3.025e-6)
    d = hinf.design(prm)
    ev_design = np.linalg.eigvals(d.P.lft(d.K).A)
    w_a = -2 * np.pi * prm.hinf_accel_hz
    k = np.argmin(np.abs(ev_design - w_a))
    assert abs(ev_design[k] - w_a) < 1e-6 * abs(w_a)
    ev_design = np.append(np.delete(ev_design, k), [hinf.PAD_POLE] * (7 - d.K.nstates))
    J = jacobian("hinf", prm)
    T = np.eye(J.shape[0])
    T[0, 2] = -1.0  # z0 = xs - xu; on a flat road xu - xr = xu
    ev_sim = np.linalg.eigvals(T @ J @ np.linalg.inv(T))
    assert ev_sim.size == ev_design.size == 13
    assert _matched(ev_design, ev_sim) < 1e-4
    assert np.all(ev_sim.real < 0)


def _jacobian_with(prm_design, **plant):
    """d(dx/dt)/dx at rest of the loop closed by the design for ``prm_design``, on a plant
    whose parameter vector has the entries ``plant`` (layout names) changed."""
    from suspensionlab.model import layout
    from suspensionlab.sim.analysis import jacobian
    from suspensionlab.sim.systems import get_system

    s = get_system("hinf")
    p = s.pack(prm_design)
    for name, value in plant.items():
        p[getattr(layout, name)] = value
    return jacobian("hinf", prm_design, p=p)


@pytest.mark.parametrize("plant", [{}, {"FC0": 0.0, "FS0": 0.0}, {"FC0": 10.0, "FS0": 5.0},
                                   {"KU": 2.72e-6}, {"KU": 3.33e-6}])
def test_one_design_is_stable_across_the_friction_sector_and_the_valve_gains(control, plant):
    """The default design, on plants at rest from no friction to the full smoothed Coulomb
    friction (a 6000 N s/m damper at rest, the top of the sector the design is robust to),
    and with the valve gain at either end of Ku_min..Ku_max."""
    prm = Params()
    assert (prm.Fc0 + prm.Fs0) / prm.v_eps > 5 * prm.Cs  # the friction matters at rest
    assert np.all(np.linalg.eigvals(_jacobian_with(prm, **plant)).real < 0)


def test_bisection_fallback_finds_hinfsyns_gamma(control, design, monkeypatch):
    """Where hinfsyn's answer fails its check (here: a gamma its controller does not
    achieve), the design bisects gamma with SB10FD and checks every candidate."""
    real = control.hinfsyn

    def misreporting(P, nmeas, ncon):
        K, CL, gamma, rcond = real(P, nmeas, ncon)
        return K, CL, 0.5 * gamma, rcond

    monkeypatch.setattr(control, "hinfsyn", misreporting)
    P = hinf.generalised_plant(Params())
    K, gamma, achieved, source = hinf.synthesise(P)
    assert source == "bisection"
    assert design.gamma <= gamma <= design.gamma * (1 + 2 * hinf.GAMMA_RTOL)
    assert achieved <= gamma and control.linfnorm(P.lft(K))[0] == pytest.approx(achieved)


def test_runs_the_cases_and_an_iso_road_better_than_passive(control):
    from suspensionlab import compare
    from suspensionlab.model.valve import RATED_CURRENT_MA

    roads = ["case1", "case2", "case3", "case4", "iso:C@20:len=50"]
    df = compare(["passive", "hinf"], roads, budgets="ideal", workers=1)
    assert (df.status == "ok").all()
    p = df[df.controller == "passive"].set_index("road")
    h = df[df.controller == "hinf"].set_index("road")
    assert np.all(np.isfinite(h.aw_rms)) and np.all(h.u_peak_mA > 0)
    assert np.all(h.aw_rms < 0.5 * p.aw_rms)  # comfort: at least twice passive's, every road
    rated = compare(["hinf"], ["case2"], budgets="rated", workers=1)
    assert (rated.status == "ok").all() and rated.u_peak_mA[0] <= RATED_CURRENT_MA + 1e-9


def test_in_the_ecu_loop_its_fast_poles_are_integrated_stably():
    """The design has poles at 3.9 and 18.5 krad/s. Taken in one 1 ms RK4 step (|lambda h| =
    18.5, RK4 is stable below 2.79) the controller diverged on its own within a sample at
    rest, and every H-infinity trial of the tuning studies (240) was 'diverged at t = 0.001
    s'. The ECU loop now sub-steps its states at 1 / |lambda_max|, and the run is the
    continuous loop's as the rate grows."""
    pytest.importorskip("slycot")
    from suspensionlab.controllers import get
    from suspensionlab.sim import sampled

    prm = Params()
    d = hinf.cached_design(prm)
    lam = np.max(np.abs(np.linalg.eigvals(d.Ac)))
    assert lam * sampled.H_CTRL > 2.79  # the default step would be unstable
    h = sampled.controller_substep(get("hinf"), prm)
    assert h == pytest.approx(1.0 / lam) and lam * h <= 1.0
    assert sampled.controller_substep(get("nac"), prm) == sampled.H_CTRL  # unchanged
    with pytest.warns(RuntimeWarning, match="limit-cycles"):  # real: delay and saturation
        ecu = sampled.simulate_sampled("hinf", case=1, t_end=1.0, hardware="ecu-1kHz")
    assert ecu.t[-1] == pytest.approx(1.0) and np.all(np.isfinite(ecu["xs"]))
    cont = simulate("hinf", case=1, t_end=1.0, dt_out=1e-3)
    fast = sampled.simulate_sampled("hinf", case=1, t_end=1.0, rate_hz=20000.0, dt_out=1e-3)
    n = min(fast.t.size, cont.t.size)
    err = np.max(np.abs(fast["xs"][:n] - cont["xs"][:n]))
    assert err < 0.05 * np.max(np.abs(cont["xs"]))
