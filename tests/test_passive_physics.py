"""Physics of the plant and the passive quarter car, against independent computations."""

import control
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from suspensionlab import simulate
from suspensionlab.model.params import Params
from suspensionlab.road import case, flat, sinusoid
from suspensionlab.studies.paper.experiments import steady_amplitude


@pytest.mark.parametrize("system", ["passive", "nac", "annc"])
def test_static_equilibrium(system):
    res = simulate(system, road=flat(), t_end=3.0)
    for name in ("xs", "vs", "xu", "vu", "PL", "Av", "ST", "F_Dt", "Rh", "u", "as"):
        assert np.max(np.abs(res[name])) <= 1e-12, name
    assert np.allclose(res.F_contact, res.params.W)  # the tire carries the static load


def _energy(res, prm):
    return (0.5 * prm.ms * res.vs**2 + 0.5 * prm.mu * res.vu**2
            + 0.5 * prm.Ks * (res.xs - res.xu) ** 2 + 0.5 * prm.Kt * res.xu**2)


@given(st.floats(-0.01, 0.01), st.floats(-0.005, 0.005), st.floats(-0.3, 0.3))
def test_undamped_passive_conserves_energy(xs0, xu0, vu0):
    prm = Params().replace(Cs=0.0, Ct=0.0)
    # pure relative error control, so that tiny motions are held to the same standard
    res = simulate("passive", road=flat(), t_end=3.0, params=prm, rtol=1e-10,
                   atol_scale=1e-16, x0={"xs": xs0, "xu": xu0, "vu": vu0})
    assert not res.metrics["liftoff_intervals"]  # small motion: linear, no liftoff
    e = _energy(res, prm)
    if e[0] < 1e-9:
        return
    assert np.max(np.abs(e - e[0])) / e[0] < 1e-6


def test_damping_dissipates():
    prm = Params()
    res = simulate("passive", road=flat(), t_end=3.0, params=prm, x0={"xs": 0.01})
    e = _energy(res, prm)
    assert np.all(np.diff(e) <= 1e-12) and e[-1] < 0.05 * e[0]


def _linear_passive(prm):
    """State space x = (xs, vs, xu, vu), inputs (xr, vr), output xs; hand-derived eqs. 1-4."""
    ms, mu, ks, cs, kt, ct = prm.ms, prm.mu, prm.Ks, prm.Cs, prm.Kt, prm.Ct
    A = np.array([[0, 1, 0, 0],
                  [-ks / ms, -cs / ms, ks / ms, cs / ms],
                  [0, 0, 0, 1],
                  [ks / mu, cs / mu, -(ks + kt) / mu, -(cs + ct) / mu]])
    B = np.array([[0, 0], [0, 0], [0, 0], [kt / mu, ct / mu]])
    return control.ss(A, B, np.array([[1, 0, 0, 0]]), np.zeros((1, 2)))


@pytest.mark.parametrize("omega", [3.0, 8.0, 20.0, 50.0, 70.0, 120.0])
def test_frequency_response_matches_python_control(omega):
    prm = Params()
    sys = _linear_passive(prm)
    # road xr = a sin(w t), vr = a w cos(w t): G(jw) = G_xr(jw) + jw G_vr(jw)
    g = sys[0, 0](1j * omega) + 1j * omega * sys[0, 1](1j * omega)
    a = 1e-3
    t_end = 10.0
    res = simulate("passive", road=sinusoid(a, omega), t_end=t_end, rtol=1e-9, dt_out=2e-4)
    t_fit = t_end - max(2.0, 6 * 2 * np.pi / omega)
    amp = steady_amplitude(res.t, res.xs, omega, t_fit) / a
    assert amp == pytest.approx(abs(g), rel=0.01)


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_numba_and_scipy_agree_passive(n):
    a = simulate("passive", case=n, rtol=1e-10)
    b = simulate("passive", case=n, rtol=1e-10, backend="scipy")
    for k in ("max_abs_xs", "st_min", "st_max"):
        assert a.metrics[k] == pytest.approx(b.metrics[k], rel=1e-6), k
    assert np.max(np.abs(a.ST - b.ST)) < 1e-6 * np.max(np.abs(b.ST))


@pytest.mark.parametrize("system,n", [("nac", 1), ("nac", 2), ("nac", 3), ("nac", 4),
                                      ("annc", 3)])
def test_numba_and_scipy_agree_closed_loop(system, n):
    a = simulate(system, case=n, rtol=1e-8)
    b = simulate(system, case=n, rtol=1e-8, backend="scipy")
    for k in ("max_abs_xs", "st_min", "st_max"):
        assert a.metrics[k] == pytest.approx(b.metrics[k], rel=1e-6), k
    assert np.max(np.abs(a.ST - b.ST)) < 1e-6 * np.max(np.abs(b.ST))


MECHANICAL = ("max_abs_xs", "st_min", "st_max", "rh_max", "tire_load_ratio_max", "rms_accel",
              "st_oscillation", "compensation_pct")


@pytest.mark.parametrize("system", ["passive", "nac", "annc"])
@pytest.mark.parametrize("n", [1, 3, 4])
def test_convergence_halving_rtol(system, n):
    """Promise (docs/numerics.md): at rtol the mechanical metrics are converged to 1e-4
    relative, the valve current and pressure peaks to 1e-2."""
    a = simulate(system, case=n, rtol=1e-6).metrics
    b = simulate(system, case=n, rtol=5e-7).metrics
    for k in MECHANICAL:
        assert a[k] == pytest.approx(b[k], rel=1e-4, abs=1e-9), k
    for k in ("u_max_abs", "pl_max_abs"):
        assert a[k] == pytest.approx(b[k], rel=1e-2, abs=1e-9), k


def test_rk4_converges_at_fourth_order():
    ref = simulate("passive", case=2, rtol=1e-11, dt_out=1e-3).xs
    errs = []
    for dt in (1e-3, 5e-4):
        r = simulate("passive", case=2, method="rk4", dt=dt, dt_out=1e-3)
        errs.append(np.max(np.abs(r.xs - ref)))
    # the contact kink lowers the observed order a little below 4
    assert errs[0] / errs[1] > 6.0


def test_liftoff_detected():
    res = simulate("passive", case=2)
    lo = res.metrics["liftoff_intervals"]
    assert lo and all(b > a for a, b in lo)
    # the paper reports passive over W at 0.57-0.61 s
    assert any(a < 0.61 and b > 0.57 for a, b in lo)
    assert (res.F_contact[(res.t > lo[0][0] + 1e-3) & (res.t < lo[0][1] - 1e-3)] == 0).all()
    assert simulate("passive", road=flat()).metrics["liftoff_intervals"] == []


def test_breakpoints_respected_without_max_step():
    """A bump that starts from rest: the solver must land on its start, whatever max_step."""
    a = simulate("passive", case=1, max_step=10.0).metrics["max_abs_xs"]
    b = simulate("passive", case=1).metrics["max_abs_xs"]
    assert a == pytest.approx(b, rel=1e-4) and a > 0.01


def test_road_case_and_road_exclusive():
    with pytest.raises(ValueError, match="either"):
        simulate("passive", case=1, road=case(2))
