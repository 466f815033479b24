"""The Rosenbrock-W integrator ROS34PW2 (suspensionlab.numerics.rosenbrock): order, stiffness, the
engine's contracts (breakpoints, statuses, dense output), agreement with DP5(4), the batch,
and method="auto". DP5(4) stays the reference."""

from __future__ import annotations

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from suspensionlab import SimulationError, simulate, simulate_batch
from suspensionlab.model.params import Params
from suspensionlab.numerics import rosenbrock
from suspensionlab.numerics.engine import (
    DP5_TABLEAU,
    NONFINITE,
    OK,
    TOO_MANY,
    UNDERFLOW,
    _dopri5,
    bind_dopri5,
)

ROAD = (np.zeros((0, 4)), np.zeros((0, 5)), np.zeros(0), np.zeros((4, 0)))
NOBP = np.zeros(0)


@numba.njit
def _problems(t, ts, x, p, road, dx, wk):
    """The test problems, chosen by p[1] (one compiled copy of each integrator for all):

    0. non-stiff, nonlinear, non-autonomous: x0' = -x1 x0 + cos t, x1' = x0^2 - 0.5 x1;
    1. Prothero-Robinson x' = lambda (x - sin t) + cos t, lambda = p[0]: x = sin t;
    2. x' = 1 from t = 0.3 on, chosen at the step's midpoint ts as the road is: (t - 0.3)+;
    3. x' jumps from 0 to 1 at t = 0.3 inside a step (no breakpoint there);
    4. x' = x^2, x(0) = 1: x = 1 / (1 - t) leaves every bound before t = 1;
    5. Van der Pol in Hairer and Wanner's scaling (Solving ODEs II, IV.10, VDPOL), eps = p[0]:
       x0' = x1, x1' = ((1 - x0^2) x1 - x0) / eps.
    """
    k = p[1]
    if k == 0.0:
        dx[0] = -x[1] * x[0] + np.cos(t)
        dx[1] = x[0] * x[0] - 0.5 * x[1]
    elif k == 1.0:
        dx[0] = p[0] * (x[0] - np.sin(t)) + np.cos(t)
    elif k == 2.0:
        dx[0] = 1.0 if ts >= 0.3 else 0.0
    elif k == 3.0:
        dx[0] = 1.0 if t >= 0.3 else 0.0
    elif k == 5.0:
        dx[0] = x[1]
        dx[1] = ((1.0 - x[0] * x[0]) * x[1] - x[0]) / p[0]
    else:
        dx[0] = x[0] * x[0]


ROS = rosenbrock.bind(rosenbrock._ros34pw2, "problems", _problems, cache=False)
DP5 = bind_dopri5(_dopri5, "problems", _problems, cache=False)
SMOOTH, PR, SWITCH, JUMP, BLOWUP, VDPOL = (np.array([0.0, float(k)]) for k in range(6))


def _ros(p, x0, t_out, bps=NOBP, rtol=1e-1, atol=None, xlim=None, h_max=1.0,
         h_min=1e-12, max_steps=10**7, jidx=None, jac_every=1):
    x0 = np.asarray(x0, dtype=float)
    n = x0.size
    atol = np.full(n, 1e3) if atol is None else atol
    xlim = np.full(n, 1e300) if xlim is None else xlim
    jidx = np.arange(n) if jidx is None else np.asarray(jidx, dtype=np.int64)
    return ROS(x0, p, ROAD, t_out, bps, rtol, atol, xlim, h_max, h_min, max_steps, jidx,
             jac_every, 1)


@pytest.mark.parametrize("jidx", [[0, 1], []], ids=["W=Jacobian", "W=0"])
def test_third_order_with_any_w(jidx):
    """Fixed steps (h_max, loose tolerance): the error at t = 2 falls as h^3, with the
    forward-difference Jacobian and with W = 0 (an explicit method then), which only a
    W-method keeps at order 3: a wrong coefficient drops the order."""
    t_out = np.array([0.0, 2.0])
    ref = DP5(np.array([1.0, 0.0]), SMOOTH, ROAD, t_out, NOBP, 1e-13,
                                  np.full(2, 1e-15), np.full(2, 1e300), 1e-3, 1e-14, 10**8,
                                  DP5_TABLEAU, 1)[0][-1]
    errs = []
    hs = [0.1, 0.05, 0.025, 0.0125]
    for h in hs:
        X, status, *_ = _ros(SMOOTH, [1.0, 0.0], t_out, h_max=h, jidx=jidx)
        assert status == OK
        errs.append(np.max(np.abs(X[-1] - ref)))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 2.7) and np.all(orders < 3.5), orders


def test_stiff_problem_with_known_solution():
    """Prothero-Robinson with lambda = -1e6: ROS34PW2 follows sin t to 1e-6 in a few dozen
    steps; DP5(4) needs its stability limit, t |lambda| / 3.3, more than 1000 times as many."""
    t_out = np.linspace(0.0, 2.0, 21)
    p = np.array([-1e6, PR[1]])
    X, status, _, _, stats = _ros(p, [0.0], t_out, rtol=1e-6,
                                  atol=np.array([1e-6]), h_max=1.0)
    assert status == OK
    assert np.max(np.abs(X[:, 0] - np.sin(t_out))) < 1e-5
    Xd, sd, *_, dstats = DP5(np.zeros(1), p, ROAD, t_out, NOBP, 1e-6, np.array([1e-6]),
                                np.full(1, 1e300), 1.0, 1e-12, 10**8, DP5_TABLEAU, 1)
    assert sd == OK and np.max(np.abs(Xd[:, 0] - np.sin(t_out))) < 1e-5
    assert dstats[0] > 1000 * stats[0], (dstats[0], stats[0])


def test_van_der_pol_stiff():
    """Van der Pol with eps = 1e-6 over [0, 2] (one relaxation cycle, with its fast jumps):
    ROS34PW2 as shipped (a W every JAC_EVERY steps and after a rejection) at rtol 1e-6 matches
    SciPy's Radau at rtol 1e-11 to 1e-4 on the whole grid and ends within 1e-5 of it
    (measured 8.6e-7 and 1.7e-6) in 3 106 steps, under a hundredth of the steps DP5(4) needs
    at its stability limit |h lambda| ~ 3.3, |lambda| up to ~1 / eps (1.16 million)."""
    from scipy.integrate import solve_ivp

    eps = 1e-6
    t_out = np.linspace(0.0, 2.0, 201)
    x0 = np.array([2.0, -2.0 / 3.0])

    def f(t, x):
        return [x[1], ((1.0 - x[0] ** 2) * x[1] - x[0]) / eps]

    def jac(t, x):
        return [[0.0, 1.0], [(-2.0 * x[0] * x[1] - 1.0) / eps, (1.0 - x[0] ** 2) / eps]]

    ref = solve_ivp(f, (0.0, 2.0), x0, method="Radau", t_eval=t_out, rtol=1e-11,
                    atol=1e-11, jac=jac).y.T
    p = np.array([eps, VDPOL[1]])
    atol = np.full(2, 1e-6)
    X, status, _, _, stats = _ros(p, x0, t_out, rtol=1e-6, atol=atol, h_max=1.0,
                                  jac_every=rosenbrock.JAC_EVERY)
    assert status == OK
    assert np.max(np.abs(X[:, 0] - ref[:, 0])) < 1e-4
    assert np.max(np.abs(X[-1] - ref[-1])) < 1e-5
    Xd, sd, *_, dstats = DP5(x0, p, ROAD, t_out, NOBP, 1e-6, atol, np.full(2, 1e300), 1.0,
                             1e-12, 10**8, DP5_TABLEAU, 1)
    assert sd == OK and np.max(np.abs(Xd[:, 0] - ref[:, 0])) < 1e-3
    assert dstats[0] > 100 * stats[0], (dstats[0], stats[0])


def test_breakpoints_landed_exactly_and_dense_output():
    """A right-hand side that switches on at the breakpoint 0.3: with a 10 s max step the
    result is (t - 0.3)+ to rounding on the whole output grid (a step across 0.3 would smear
    the corner); without the breakpoint it is not."""
    t_out = np.linspace(0.0, 1.0, 101)
    X, status, t, x, _ = _ros(SWITCH, [0.0], t_out, bps=np.array([0.3]), h_max=10.0)
    assert status == OK and t == 1.0
    assert np.max(np.abs(X[:, 0] - np.maximum(t_out - 0.3, 0.0))) < 1e-12
    X2, *_ = _ros(SWITCH, [0.0], t_out, h_max=10.0)
    assert np.max(np.abs(X2[:, 0] - np.maximum(t_out - 0.3, 0.0))) > 1e-3


def test_failure_statuses():
    """Every status of the engine: OK, NONFINITE (x = 1/(1-t) beyond xlim), UNDERFLOW (a
    jump in x' where x = 0 and atol = 1e-20: the error test fails down to h_min), TOO_MANY."""
    t_out = np.array([0.0, 0.5])
    assert _ros(BLOWUP, [1.0], t_out, rtol=1e-6, atol=np.array([1e-6]))[1] == OK
    t_out = np.array([0.0, 2.0])
    out = _ros(BLOWUP, [1.0], t_out, rtol=1e-6, atol=np.array([1e-6]),
               xlim=np.array([100.0]))
    assert out[1] == NONFINITE and 0.98 < out[2] < 1.0
    out = _ros(JUMP, [0.0], t_out, rtol=1e-6, atol=np.array([1e-20]), h_min=1e-9)
    assert out[1] == UNDERFLOW and 0.29 < out[2] <= 0.3
    out = _ros(BLOWUP, [1.0], t_out, rtol=1e-6, atol=np.array([1e-6]), max_steps=5)
    assert out[1] == TOO_MANY and out[4][0] == 5


def test_simulate_failures_raise():
    with pytest.raises(SimulationError, match="too many steps"):
        simulate("nac", case=1, t_end=1.0, method="rosenbrock", max_steps=150)
    with pytest.raises(ValueError, match="method must be one of"):
        simulate("nac", case=1, method="ros34")


def _hybrid_and_dp5(system, case, t_end, params=None):
    from suspensionlab.sim.checks import output_grid, resolve_road
    from suspensionlab.sim.systems import get_system

    sysm = get_system(system)
    prm = sysm.effective(Params().replace(**(params or {})))
    rd = resolve_road(case, None)
    atol, xlim = sysm.tolerances(prm, 1e-6)
    t_out = output_grid(t_end, 1e-3)
    args = (sysm.initial_state(prm), sysm.pack(prm), rd.arrays, t_out,
            rd.breakpoints(float(t_out[-1])), 1e-6, atol, xlim, 1e-2, 1e-12, 10**7, DP5_TABLEAU,
            sysm.n_work)
    # with a stop flag, as simulate calls them (the same compiled variant: no extra compile)
    return (rosenbrock.hybrid(sysm.compiled)(*args, np.zeros(1, np.int64)),
            sysm.compiled.dopri5(*args, np.zeros(1, np.int64)))


def test_switching_kernel():
    """The DP5(4) <-> ROS34PW2 kernel of auto: on the passive suspension (never stiff) it never
    switches and is bit-identical to DP5(4); on the NAC with Vt / 100 (8.1e5 rad/s) it
    switches to ROS34PW2, agrees with DP5(4) and takes far fewer steps."""
    (Xh, sh, _, _, st_h), (Xd, sd, _, _, st_d) = _hybrid_and_dp5("passive", 2, 3.0)
    assert sh == sd == OK and st_h[5] == 0 and st_h[0] == st_d[0]
    assert np.array_equal(Xh, Xd)
    (Xh, sh, _, _, st_h), (Xd, sd, _, _, st_d) = _hybrid_and_dp5("nac", 1, 0.7,
                                                                 {"Vt": 135.4e-8})
    assert sh == sd == OK and st_h[5] >= 1 and st_h[6] > 0
    assert st_d[0] > 4 * st_h[0], (st_d[0], st_h[0])
    assert np.max(np.abs(Xh[:, 0] - Xd[:, 0])) < 1e-7  # xs, m (peak about 2 cm)


@given(st.integers(1, 12), st.integers(0, 2**31 - 1))
@settings(max_examples=30, deadline=None)
def test_lu_matches_numpy(n, seed):
    """The hand-written partial-pivot LU solves what numpy solves (random, pivoting needed)."""
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    A[0, 0] = 0.0  # forces a row swap
    b = rng.standard_normal(n)
    if abs(np.linalg.det(A)) < 1e-6:
        return
    M = A.copy()
    piv = np.zeros(n, dtype=np.int64)
    assert rosenbrock.lu_factor(M, piv, n)
    z = b.copy()
    rosenbrock.lu_solve(M, piv, n, z)
    np.testing.assert_allclose(z, np.linalg.solve(A, b), rtol=1e-8, atol=1e-8)


# every compiled loop once (the NAC family on all four cases), 0.8 s: the first bump
SYSTEM_CASES = [("passive", 2), ("nac", 1), ("nac", 2), ("nac", 3), ("nac", 4), ("annc", 2),
                ("lk", 1), ("skyhook", 2), ("lqr", 1)]


@pytest.mark.parametrize("method", ["rosenbrock", "auto"])
@pytest.mark.parametrize("system,case", SYSTEM_CASES)
def test_agrees_with_dp5(system, case, method):
    """At rtol 1e-8 ROS34PW2 (and auto: DP5(4) switching to it) and DP5(4) give the same
    metrics: mechanical ones to 1e-5 relative, the peaks of the valve current and the pressure
    (which amplify state errors by the controller's gains) to 1e-3."""
    kw = dict(case=case, t_end=0.8, rtol=1e-8)
    a = simulate(system, method=method, **kw)
    b = simulate(system, method="dopri5", **kw)
    assert a.stats.method == method
    for k, v in b.metrics.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            continue
        if np.isnan(v):  # e.g. no oscillation measure on a 1 s run of Case 2
            assert np.isnan(a.metrics[k]), k
            continue
        tol = 1e-3 if k in ("u_max_abs", "pl_max_abs") else 1e-5
        assert abs(a.metrics[k] - v) <= tol * max(abs(v), 1e-9), (k, a.metrics[k], v)
    np.testing.assert_allclose(a.signals["xs"], b.signals["xs"], rtol=0, atol=1e-7)


@pytest.mark.parametrize("method", ["rosenbrock", "auto"])
def test_batch_bit_identical_to_single_runs(method):
    variants = [{}, {"ms": 300.0}]
    df = simulate_batch("nac", variants, case=2, t_end=1.0, method=method)
    for v, (_, row) in zip(variants, df.iterrows()):
        res = simulate("nac", case=2, t_end=1.0, method=method, params=v)
        assert row["steps"] == res.stats.accepted_steps
        for k in ("max_abs_xs", "st_min", "st_max", "rms_accel", "u_max_abs", "pl_max_abs"):
            assert row[k] == res.metrics[k], k


def test_auto_goes_implicit_only_where_it_pays():
    """auto on the passive suspension (never stiff) is DP5(4) to the bit; over the NAC's Case 2
    bump (0.7 s) it hands the stretch where PL is pinned at Ps to ROS34PW2 and takes fewer
    than half DP5's steps, metrics within 1e-3; on a loop a hundred times stiffer (Vt / 100)
    DP5(4) needs more than 4 times its steps."""
    a = simulate("passive", case=2, method="auto")
    b = simulate("passive", case=2)
    assert a.stats.accepted_steps == b.stats.accepted_steps
    assert np.array_equal(a.signals["xs"], b.signals["xs"])
    a = simulate("nac", case=2, t_end=0.7, method="auto")
    b = simulate("nac", case=2, t_end=0.7)
    assert 2 * a.stats.accepted_steps < b.stats.accepted_steps
    for k in ("max_abs_xs", "st_min", "st_max", "u_max_abs", "pl_max_abs"):
        assert abs(a.metrics[k] - b.metrics[k]) <= 1e-3 * abs(b.metrics[k]), k
    stiff = {"Vt": 135.4e-8}
    a = simulate("nac", case=1, t_end=0.7, params=stiff, method="auto")
    b = simulate("nac", case=1, t_end=0.7, params=stiff, method="dopri5")
    assert b.stats.accepted_steps > 4 * a.stats.accepted_steps
    for k in ("max_abs_xs", "st_min", "st_max"):
        assert abs(a.metrics[k] - b.metrics[k]) <= 1e-4 * abs(b.metrics[k]), k
