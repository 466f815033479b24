"""Road preview, LQ preview and constrained MPC (docs/predictive.md).

- the preview LQR's gains against the Riccati solution of the state augmented with the
  preview delay chain (an independent computation: SciPy's solver on the big system);
- the MPC's QP, as DAQP solves it inside the compiled law, against Clarabel (an interior
  point solver) on sampled states, to 1e-6;
- the constraints honoured in closed loop on the paper's Cases in the 1 kHz ECU;
- the preview sensor: what the ECU hands the controller is the road ahead; noise and
  dropouts seeded and reproducible; bad options refused with their name.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

from suspensionlab.controllers import mpc as cmpc
from suspensionlab.controllers.preview import preview_design
from suspensionlab.hardware import Hardware
from suspensionlab.hardware.preview import (
    PV_BUF,
    pack_preview,
    preview_give,
    preview_reading,
    preview_start,
)
from suspensionlab.model.layout import PV0, PV_N
from suspensionlab.model.params import Params
from suspensionlab.road import case, road_eval
from suspensionlab.sim.sampled import simulate_sampled
from suspensionlab.sim.systems import get_system


def test_preview_gains_are_the_augmented_riccati_solution():
    prm = Params()
    n = 25
    d = preview_design(prm, 4.93, 0.0356, 0.0211, 1.89, 1000.0, n_preview=n)
    # the augmented plant: z and the delay chain w_k .. w_{k+n-1} (a shift register)
    N = 6 + n
    Phi = np.zeros((N, N))
    Phi[:6, :6] = d.Ad
    Phi[:6, 6] = d.Ed
    Phi[6:-1, 7:] = np.eye(n - 1)
    Gam = np.zeros((N, 1))
    Gam[:6, 0] = d.Bd
    Q = np.zeros((N, N))
    Q[:6, :6] = d.Qd
    R = np.array([[d.Rd]])
    P = sla.solve_discrete_are(Phi, Gam, Q, R)
    K = np.linalg.solve(R + Gam.T @ P @ Gam, Gam.T @ P @ Phi).ravel()
    np.testing.assert_allclose(d.Kx, K[:6], rtol=1e-6)
    np.testing.assert_allclose(d.Kw[:n], K[6:], rtol=1e-5, atol=1e-6 * np.abs(K[6:]).max())
    np.testing.assert_allclose(d.P, P[:6, :6], rtol=1e-6)
    # the preview gains of a shorter preview are the first ones of the longer (no n in them)
    d10 = preview_design(prm, 4.93, 0.0356, 0.0211, 1.89, 1000.0, n_preview=10)
    np.testing.assert_array_equal(d10.Kw, d.Kw[:10])


def _clarabel(H, f, G, h):
    import clarabel

    s = clarabel.DefaultSettings()
    s.verbose = False
    s.tol_gap_abs = s.tol_gap_rel = s.tol_feas = 1e-12
    solver = clarabel.DefaultSolver(sp.csc_matrix(np.triu(H)), f, sp.csc_matrix(G), h,
                                    [clarabel.NonnegativeConeT(h.size)], s)
    sol = solver.solve()
    assert str(sol.status) == "Solved", sol.status
    return np.array(sol.x)


@pytest.mark.parametrize("name", ["mpc", "mpc_preview"])
def test_mpc_qp_matches_a_reference_solver(name):
    pytest.importorskip("clarabel")
    prm = Params()
    d = cmpc.design_of(name, prm)
    p = get_system(name).pack(prm)
    rng = np.random.default_rng(19)
    active = 0
    for _ in range(8):
        # states near the limits: travel, body and wheel velocity, pressure, spool, road
        z = np.array([rng.uniform(-0.05, 0.07), rng.normal(0, 0.4), rng.normal(0, 0.01),
                      rng.normal(0, 1.0), rng.normal(0, 2e6), rng.normal(0, 1e-7)])
        n_pv = int(rng.integers(0, 300)) if name == "mpc_preview" else 0
        w = rng.normal(0, 0.3, n_pv)
        p[PV_N] = n_pv
        p[PV0:PV0 + n_pv] = w
        y = np.array([z[0], z[1], 0.0, z[3], z[4], z[5], -z[2], 0.0])
        theta = np.zeros(d.n)
        _, flag = cmpc.mpc_solve(y, p, theta)
        assert flag in (1, 2)
        xi = np.zeros(cmpc.N_XI)
        xi[:6] = z
        xi[6:6 + n_pv] = w
        ref = _clarabel(*d.qp(xi))
        np.testing.assert_allclose(theta, ref, atol=1e-6, rtol=0)
        active += bool(np.abs(theta).max() > 1e-3)
    assert active >= 3  # the constraints acted: not the trivial v = 0


@pytest.mark.parametrize("name,c", [("mpc", 3), ("mpc", 4), ("mpc_preview", 3),
                                    ("mpc_preview", 4)])
def test_mpc_honours_the_constraints_in_the_1khz_ecu(name, c):
    prm = Params()
    kw = {"preview_m": 5.0} if name == "mpc_preview" else {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = simulate_sampled(name, case=c, t_end=2.0, hardware="ecu-1kHz", seed=0, **kw)
    assert prm.ST_C < res["ST"].min() and res["ST"].max() < prm.ST_E
    assert res["F_contact"].min() > 0.0  # no liftoff
    assert np.abs(res["u"]).max() <= Hardware.ecu(1000.0).u_max_mA * (1 + 1e-9)
    assert set(np.unique(res["mpc_flag"])) <= {1.0, 2.0}


def test_the_preview_is_the_road_ahead():
    hw = Hardware(rate_hz=1000.0, preview_m=2.0, preview_speed_mps=20.0)
    pv = pack_preview(hw)
    assert pv[0] == 100  # 2 m at 20 m/s: 0.1 s, 100 samples
    rd = case(3)
    ts = 1e-3
    buf, last, p = np.zeros(PV_BUF), np.zeros(2), np.zeros(PV0 + 400)
    preview_start(ts, rd.arrays, pv, buf, last)
    for k in range(0, 1500):
        preview_reading(k, ts, rd.arrays, pv, buf, last)
        preview_give(k, ts, pv, buf, last, p)
        if k % 250 == 0:
            t = (k + np.arange(101)) * ts
            h = np.array([road_eval(tt, tt, *rd.arrays)[0] for tt in t])
            np.testing.assert_allclose(p[PV0:PV0 + 100], np.diff(h) / ts, atol=1e-9)
            assert p[PV_N] == 100


def test_a_slower_preview_sensor_interpolates_and_a_bias_cancels():
    hw = Hardware(rate_hz=1000.0, preview_m=2.0, preview_rate_hz=200.0, preview_bias_m=0.01)
    pv = pack_preview(hw)
    rd = case(3)
    buf, last, p = np.zeros(PV_BUF), np.zeros(2), np.zeros(PV0 + 400)
    preview_start(1e-3, rd.arrays, pv, buf, last)
    err = 0.0
    for k in range(1200):
        preview_reading(k, 1e-3, rd.arrays, pv, buf, last)
        preview_give(k, 1e-3, pv, buf, last, p)
        t = (k + np.arange(101)) * 1e-3
        h = np.array([road_eval(tt, tt, *rd.arrays)[0] for tt in t])
        # up to the newest reading (past it the buffer holds it): interpolated, bias gone
        known = int(last[0]) - k
        seen = np.cumsum(p[PV0:PV0 + known]) * 1e-3
        err = max(err, np.abs(seen - (h[1:known + 1] - h[0])).max())
    assert 0.0 < err < 2e-4  # m: linear interpolation between 5 ms readings of Case 3


def test_preview_noise_is_seeded_and_reproducible():
    kw = dict(case=3, t_end=1.2, hardware="ecu-1kHz", preview_m=4.0, preview_noise=0.003)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        a = simulate_sampled("lqr_preview", seed=3, **kw)
        b = simulate_sampled("lqr_preview", seed=3, **kw)
        c = simulate_sampled("lqr_preview", seed=4, **kw)
        clean = simulate_sampled("lqr_preview", seed=3, **{**kw, "preview_noise": 0.0})
    np.testing.assert_array_equal(a["u"], b["u"])
    np.testing.assert_array_equal(a["u_preview"], b["u_preview"])
    assert not np.array_equal(a["u_preview"], c["u_preview"])
    assert not np.array_equal(a["u_preview"], clean["u_preview"])
    assert np.abs(clean["u_preview"]).max() > 0.05  # mA: the preview acts


def test_preview_options_are_checked():
    with pytest.raises(ValueError, match="preview_m > 0"):
        Hardware(preview_noise=0.001)
    with pytest.raises(ValueError, match="preview_rate_hz"):
        Hardware(rate_hz=1000.0, preview_m=2.0, preview_rate_hz=300.0)
    with pytest.raises(ValueError, match="at most"):
        pack_preview(Hardware(rate_hz=1000.0, preview_m=30.0))
    with pytest.raises(ValueError, match="preview_m"):
        simulate_sampled("lqr_preview", case=3, t_end=0.1, hardware="ecu-1kHz",
                         preview_m=-1.0)
    with pytest.raises(ValueError, match="designed for a 1000 Hz ECU"):
        simulate_sampled("lqr_preview", case=3, t_end=0.1, hardware="ecu-500Hz",
                         preview_m=2.0)


def test_every_sampled_entry_point_refuses_a_design_at_another_rate():
    """A design discretised for 1 kHz is refused at 500 Hz by simulate_sampled and by the
    gym policy alike; the environments have no preview sensor and refuse one; the delay
    predictor and the preview cannot be combined (the state would lead its road)."""
    from suspensionlab.gym import ControllerPolicy
    from suspensionlab.gym.quarter import QuarterCarEnv

    with pytest.raises(ValueError, match="designed for a 1000 Hz ECU"):
        simulate_sampled("mpc", case=3, t_end=0.1, hardware="ecu-500Hz")
    with pytest.raises(ValueError, match="designed for a 1000 Hz ECU"):
        ControllerPolicy("mpc", QuarterCarEnv(road="case3", hardware="ecu-500Hz"))
    with pytest.raises(ValueError, match="no road preview sensor"):
        QuarterCarEnv(road="case3", hardware=Hardware.ecu(1000.0, preview_m=5.0))
    with pytest.raises(ValueError, match="predictor and preview_m cannot be combined"):
        Hardware.ecu(1000.0, predictor=True, preview_m=5.0)
