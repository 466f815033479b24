"""A linearly implicit, L-stable integrator for the stiff closed loops: the Rosenbrock-W method
ROS34PW2, compiled per system like the engine's DP5(4).

ROS34PW2 (J. Rang and L. Angermann, "New Rosenbrock W-methods of order 3 for partial
differential algebraic equations of index 1", BIT Numer. Math. 45:761-787, 2005, table of
ROS34PW2; the same coefficients as PETSc's ``TSROSWRA34PW2``) has four stages, order 3 with an
embedded order-2 estimate, is L-stable and stiffly accurate, and is a *W-method*: its order
holds for any matrix W in place of the Jacobian. That is what makes it cheap here:

- W is a forward-difference Jacobian restricted to a block of states (``jidx``; all states or
  only the hydraulic ones), refreshed every ``jac_every`` accepted steps and after a rejected
  step. An old or partial W costs accuracy only through the error estimate (smaller steps),
  never the order.
- The time derivative term (gamma_i h f_t) is left out: for the autonomous form with t as a
  state this is a W whose t-column is zero, which a W-method allows.
- The stages are in the transformed form of Hairer and Wanner (Solving ODEs II, section IV.7,
  eq. 7.25): (I / (h gamma) - W) u_i = f(t + alpha_i h, x + sum a_ij u_j) + sum c_ij u_j / h,
  so W is never multiplied by a vector; one LU (partial pivoting, written out below) per step.

The contracts are the engine's (:mod:`suspensionlab.numerics.engine`): steps land exactly on the
road's breakpoints, are at most ``h_max``, the state is written on the output grid (here by the
cubic Hermite interpolant of x and f at both ends of the step, third order like the method), and the
statuses are OK, NONFINITE, UNDERFLOW and TOO_MANY. All scratch is allocated before the loop.

``simulate(method="rosenbrock")`` and ``simulate_batch(method="rosenbrock")`` use
:func:`kernel`. ``method="auto"`` uses :func:`hybrid`: DP5(4) that switches to ROS34PW2 where
it is held at its stability limit (Hairer's DOPRI5 stiffness test, i.e. where the loop's
fastest mode makes the explicit method pay) and back where the implicit steps fall inside
DP5's stability region (docs/numerics.md has the measurements).
"""

from __future__ import annotations

import math

import numpy as np

from . import engine as _eng
from .engine import (
    INTERRUPTED,
    NONFINITE,
    OK,
    POLL_MASK,
    TOO_MANY,
    UNDERFLOW,
    dp5_dense,
    dp5_error,
)
from .jit import jit, specialise

RHS = None  # bound per system by `specialise`

# ROS34PW2 (Rang and Angermann 2005): gamma, alpha (stage times), Gamma and b, b_hat in the
# standard form; a, c, m and e = m - m_hat below are the transformed form (HW IV.7.25),
# a = A Gamma^-1, C = diag(1/gamma) - Gamma^-1, m = b Gamma^-1, computed once at import.
_GAMMA = 4.3586652150845900e-01
_A_STD = np.array([[0.0, 0.0, 0.0, 0.0],
                   [8.7173304301691801e-01, 0.0, 0.0, 0.0],
                   [8.4457060015369423e-01, -1.1299064236484185e-01, 0.0, 0.0],
                   [0.0, 0.0, 1.0, 0.0]])
_G_STD = np.array([[_GAMMA, 0.0, 0.0, 0.0],
                   [-8.7173304301691801e-01, _GAMMA, 0.0, 0.0],
                   [-9.0338057013044082e-01, 5.4180672388095326e-02, _GAMMA, 0.0],
                   [2.4212380706095346e-01, -1.2232505839045147e+00, 5.4526025533510214e-01,
                    _GAMMA]])
_B_STD = np.array([2.4212380706095346e-01, -1.2232505839045147e+00, 1.5452602553351020e+00,
                   _GAMMA])
_BHAT_STD = np.array([3.7810903145819369e-01, -9.6042292212423178e-02, 0.5,
                      2.1793326075422950e-01])


def _transformed():
    gi = np.linalg.inv(_G_STD)
    a = _A_STD @ gi
    c = np.diag(1.0 / np.diag(_G_STD)) - gi
    m = _B_STD @ gi
    e = m - _BHAT_STD @ gi
    return a, c, m, e


_a, _c, _m, _e = _transformed()
_AL2, _AL3 = float(_A_STD[1].sum()), float(_A_STD[2].sum())
_A21 = float(_a[1, 0])
_A31, _A32 = float(_a[2, 0]), float(_a[2, 1])
_A41, _A42, _A43 = float(_a[3, 0]), float(_a[3, 1]), float(_a[3, 2])
_C21 = float(_c[1, 0])
_C31, _C32 = float(_c[2, 0]), float(_c[2, 1])
_C41, _C42, _C43 = float(_c[3, 0]), float(_c[3, 1]), float(_c[3, 2])
_E1, _E2, _E3, _E4 = (float(v) for v in _e)
# stiffly accurate: m = last row of a plus m_4 = 1, so x_new = y_4 + u_4
assert abs(_m[3] - 1.0) < 1e-14 and np.allclose(_m[:3], _a[3, :3], atol=1e-14)


@jit
def lu_factor(M, piv, m):
    """LU with partial pivoting of M[:m, :m] in place (L unit lower, U upper); piv the row
    swaps. Returns False if a pivot is exactly zero."""
    for k in range(m):
        ip = k
        big = abs(M[k, k])
        for i in range(k + 1, m):
            if abs(M[i, k]) > big:
                big = abs(M[i, k])
                ip = i
        piv[k] = ip
        if big == 0.0:
            return False
        if ip != k:
            for j in range(m):
                tmp = M[k, j]
                M[k, j] = M[ip, j]
                M[ip, j] = tmp
        inv = 1.0 / M[k, k]
        for i in range(k + 1, m):
            lik = M[i, k] * inv
            M[i, k] = lik
            if lik != 0.0:
                for j in range(k + 1, m):
                    M[i, j] -= lik * M[k, j]
    return True


@jit
def lu_solve(M, piv, m, b):
    """Solve (LU) z = b in place for the factors of :func:`lu_factor`."""
    for k in range(m):
        ip = piv[k]
        if ip != k:
            tmp = b[k]
            b[k] = b[ip]
            b[ip] = tmp
    for i in range(1, m):
        s = b[i]
        for j in range(i):
            s -= M[i, j] * b[j]
        b[i] = s
    for i in range(m - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, m):
            s -= M[i, j] * b[j]
        b[i] = s / M[i, i]


@jit
def _stage_solve(r, u, hg, jidx, M, piv, z):
    """u = (I / (h gamma) - W)^-1 r, with W zero outside the block jidx x jidx."""
    n = r.shape[0]
    m = jidx.shape[0]
    for i in range(n):
        u[i] = hg * r[i]
    for k in range(m):
        z[k] = r[jidx[k]]
    lu_solve(M, piv, m, z)
    for k in range(m):
        u[jidx[k]] = z[k]


def _fd_jacobian(t, ts, x, f0, p, road, wk, atol, rtol, jidx, y, fk, J):
    """W = forward differences of RHS at (t, x) on the block jidx (its rows and columns), with
    f0 = f(t, x); y and fk are scratch. Returns the right-hand sides it spent."""
    n = x.shape[0]
    m = jidx.shape[0]
    for kc in range(m):
        jc = jidx[kc]
        d = 1.4901161193847656e-08 * max(abs(x[jc]), atol[jc] / rtol)
        for i in range(n):
            y[i] = x[i]
        y[jc] = x[jc] + d
        d = y[jc] - x[jc]  # the step actually representable
        RHS(t, ts, y, p, road, fk, wk)
        for kr in range(m):
            J[kr, kc] = (fk[jidx[kr]] - f0[jidx[kr]]) / d
    return m


@jit(inline="always")
def _factor(J, hg, M, piv, m):
    """M = I / (h gamma) - W on the block and its LU (:func:`lu_factor`); False if singular."""
    for kr in range(m):
        for kc in range(m):
            M[kr, kc] = -J[kr, kc]
        M[kr, kr] += 1.0 / hg
    return lu_factor(M, piv, m)


def _ros_stages(t, hs, ts, x, f0, p, road, wk, hg, jidx, M, piv, z, y, r, f2, f3, f4, u1, u2,
                u3, u4):
    """The four stages u1..u4 of ROS34PW2 in the transformed form (HW IV.7.25) from
    f0 = f(t, x) and the factorised M; f2..f4 receive the stage derivatives (one buffer may
    serve all three) and y the fourth stage's argument y4 (x_new = y4 + u4)."""
    n = x.shape[0]
    _stage_solve(f0, u1, hg, jidx, M, piv, z)
    for i in range(n):
        y[i] = x[i] + _A21 * u1[i]
    RHS(t + _AL2 * hs, ts, y, p, road, f2, wk)
    for i in range(n):
        r[i] = f2[i] + (_C21 * u1[i]) / hs
    _stage_solve(r, u2, hg, jidx, M, piv, z)
    for i in range(n):
        y[i] = x[i] + _A31 * u1[i] + _A32 * u2[i]
    RHS(t + _AL3 * hs, ts, y, p, road, f3, wk)
    for i in range(n):
        r[i] = f3[i] + (_C31 * u1[i] + _C32 * u2[i]) / hs
    _stage_solve(r, u3, hg, jidx, M, piv, z)
    for i in range(n):  # alpha_4 = 1
        y[i] = x[i] + _A41 * u1[i] + _A42 * u2[i] + _A43 * u3[i]
    RHS(t + hs, ts, y, p, road, f4, wk)
    for i in range(n):
        r[i] = f4[i] + (_C41 * u1[i] + _C42 * u2[i] + _C43 * u3[i]) / hs
    _stage_solve(r, u4, hg, jidx, M, piv, z)


@jit(inline="always")
def _ros_error(x, y, u1, u2, u3, u4, xn, atol, rtol, xlim, tol):
    """x_new = y4 + u4 (stiffly accurate) into xn; returns (the embedded estimate's norm at
    tol times the tolerances, whether x_new is inside xlim and finite)."""
    n = x.shape[0]
    err = 0.0
    finite = True
    for i in range(n):
        xn[i] = y[i] + u4[i]
        if not abs(xn[i]) <= xlim[i]:  # also catches NaN
            finite = False
        sc = tol * (atol[i] + rtol * max(abs(x[i]), abs(xn[i])))
        e = (_E1 * u1[i] + _E2 * u2[i] + _E3 * u3[i] + _E4 * u4[i]) / sc
        err += e * e
    return math.sqrt(err / n), finite


@jit(inline="always")
def _hermite_fill(out, i_out, t_out, t, hs, x, f0, xn, f1):
    """The output grid points in (t, t + hs] from the cubic Hermite interpolant of (x, f0) at
    t and (xn, f1) at t + hs; returns the next grid index."""
    n = x.shape[0]
    while i_out < t_out.shape[0] and t_out[i_out] <= t + hs:
        th = (t_out[i_out] - t) / hs
        h00 = (1.0 + 2.0 * th) * (1.0 - th) * (1.0 - th)
        h10 = th * (1.0 - th) * (1.0 - th) * hs
        h01 = th * th * (3.0 - 2.0 * th)
        h11 = th * th * (th - 1.0) * hs
        for i in range(n):
            out[i_out, i] = h00 * x[i] + h10 * f0[i] + h01 * xn[i] + h11 * f1[i]
        i_out += 1
    return i_out


FD_JACOBIAN = None  # _fd_jacobian and _ros_stages bound to the system's RHS by `bind`
ROS_STAGES = None


def _ros34pw2(x0, p, road, t_out, bps, rtol, atol, xlim, h_max, h_min, max_steps, jidx,
              jac_every, n_work, stop=None):
    """Adaptive ROS34PW2 from t_out[0] to t_out[-1]; returns (X_out, status, t, x, stats),
    stats = (accepted, rejected, rhs evaluations, Jacobians, LU factorisations); ``stop`` as
    in the engine's DP5(4)."""
    n = x0.shape[0]
    m = jidx.shape[0]
    n_out = t_out.shape[0]
    out = np.empty((n_out, n))
    for i in range(n):  # not out[0] = x0: a row assignment compiles a shape-mismatch error
        out[0, i] = x0[i]
    stats = np.zeros(5, dtype=np.int64)
    wk = np.empty(n_work)
    x = x0.copy()
    f0 = np.empty(n)
    f1 = np.empty(n)
    fk = np.empty(n)
    r = np.empty(n)
    y = np.empty(n)
    xn = np.empty(n)
    u1 = np.empty(n)
    u2 = np.empty(n)
    u3 = np.empty(n)
    u4 = np.empty(n)
    J = np.zeros((m, m))
    M = np.empty((m, m))
    piv = np.zeros(m, dtype=np.int64)
    z = np.empty(m)
    t = t_out[0]
    t_end = t_out[n_out - 1]
    i_out = 1
    i_bp = 0
    while i_bp < bps.shape[0] and bps[i_bp] <= t:
        i_bp += 1
    h = min(1e-4, h_max)
    need_f0 = True
    need_j = True
    since_j = 0
    h_lu = -1.0  # the step of the current factorisation (none yet)
    steps = 0
    while t < t_end:
        t_stop = bps[i_bp] if i_bp < bps.shape[0] else t_end
        hs = min(h, h_max)
        if h_lu <= hs <= 1.2 * h_lu:
            hs = h_lu  # keep the factorisation (RADAU5's rule): a slightly shorter step
        land = False
        if t + hs >= t_stop - 1e-12 * max(1.0, abs(t_stop)):
            hs = t_stop - t
            land = True
        ts = t + 0.5 * hs
        if need_f0:
            RHS(t, ts, x, p, road, f0, wk)
            stats[2] += 1
            need_f0 = False
        if need_j:
            stats[2] += FD_JACOBIAN(t, ts, x, f0, p, road, wk, atol, rtol, jidx, y, fk, J)
            stats[3] += 1
            need_j = False
            since_j = 0
            h_lu = -1.0
        hg = hs * _GAMMA
        if hs != h_lu:
            stats[4] += 1
            h_lu = hs
            if not _factor(J, hg, M, piv, m):
                stats[1] += 1
                h = 0.5 * hs
                h_lu = -1.0
                if h < h_min:
                    return out[:i_out], UNDERFLOW, t, x, stats
                continue
        ROS_STAGES(t, hs, ts, x, f0, p, road, wk, hg, jidx, M, piv, z, y, r, fk, fk, fk, u1, u2,
                   u3, u4)
        stats[2] += 3
        err, finite = _ros_error(x, y, u1, u2, u3, u4, xn, atol, rtol, xlim, 1.0)
        if not finite or not math.isfinite(err):
            if hs > h_min:
                h = 0.1 * hs
                stats[1] += 1
                need_j = since_j > 0
                continue
            return out[:i_out], NONFINITE, t, xn, stats
        if err <= 1.0:
            RHS(t + hs, ts, xn, p, road, f1, wk)  # the next step's f0 (and the dense output)
            stats[2] += 1
            i_out = _hermite_fill(out, i_out, t_out, t, hs, x, f0, xn, f1)
            t = t_stop if land else t + hs
            for i in range(n):
                x[i] = xn[i]
                f0[i] = f1[i]
            stats[0] += 1
            steps += 1
            since_j += 1
            if since_j >= jac_every:
                need_j = True
            fac = 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * err ** (-1.0 / 3.0)))
            if land:
                i_bp += 1
                need_f0 = True  # the road's formula changes here
                need_j = True
                h = min(h, 1e-3)  # restart gently: the road acceleration may jump here
                if fac < 1.0:
                    h = h * fac
            else:
                h = hs * fac
            if steps >= max_steps:
                return out[:i_out], TOO_MANY, t, x, stats
            if stop is not None and (steps & POLL_MASK) == 0 and stop[0] != 0:
                stop[0] = 2
                return out[:i_out], INTERRUPTED, t, x, stats
        else:
            stats[1] += 1
            h = hs * max(0.2, 0.9 * err ** (-1.0 / 3.0))
            if since_j > 0:
                need_j = True  # an old W may be why: refresh it first
            if h < h_min:
                return out[:i_out], UNDERFLOW, t, x, stats
    while i_out < n_out:  # grid points that coincide with t_end
        for i in range(n):
            out[i_out, i] = x[i]
        i_out += 1
    return out, OK, t, x, stats


JAC_EVERY = 20
"""Accepted steps between two Jacobians (a W-method tolerates an old one; a rejected step or
a breakpoint refreshes it first)."""

ROS = None  # bound per system by `specialise`


def _kernel(x0, p, road, t_out, bps, rtol, atol, xlim, h_max, h_min, max_steps, Pm, n_work,
            stop=None):
    """ROS34PW2 with the DP5(4) kernel's signature (``Pm`` unused), W over every state: the
    one entry point of single runs and of the batch, so the two are bit-identical."""
    jidx = np.arange(x0.shape[0])
    return ROS(x0, p, road, t_out, bps, rtol, atol, xlim, h_max, h_min, max_steps, jidx,
               JAC_EVERY, n_work, stop)


_ROS: dict[object, object] = {}
_KERNEL: dict[object, object] = {}


def bind(template, name: str, rhs, cache: bool = True):
    """``template`` (:func:`_ros34pw2` or :func:`_hybrid`) compiled with RHS, and the step
    helpers it calls, bound to the compiled right-hand side ``rhs``; ``cache=False`` for a
    right-hand side outside the package (a test's)."""
    steps = dict(
        FD_JACOBIAN=specialise(_fd_jacobian, f"fd_jacobian_{name}", cache=cache, RHS=rhs),
        ROS_STAGES=specialise(_ros_stages, f"ros_stages_{name}", cache=cache, inline=True,
                              RHS=rhs))
    return _eng.bind_dopri5(template, name, rhs, cache, **steps)


def compiled(comp):
    """The ROS34PW2 integrator of one system (an engine ``Compiled``), compiled once:
    ``(x0, p, road, t_out, bps, rtol, atol, xlim, h_max, h_min, max_steps, jidx, jac_every,
    n_work)``."""
    if comp not in _ROS:
        _ROS[comp] = bind(_ros34pw2, comp.name, comp.rhs)
    return _ROS[comp]


def kernel(comp):
    """ROS34PW2 of one system with the signature of the engine's ``dopri5``."""
    if comp not in _KERNEL:  # keyed by the system's compiled loop, not its name
        _KERNEL[comp] = specialise(_kernel, f"ros_kernel_{comp.name}",
                                        ROS=compiled(comp))
    return _KERNEL[comp]


# ---------------------------------------------------------------------------------------
# method="auto": DP5(4) with stiffness switching to ROS34PW2 and back
# ---------------------------------------------------------------------------------------
DP5_STAGES = None  # the engine's DP5(4) stages bound to the system's RHS (`bind`)

STIFF_HL = 3.25
"""DP5(4) -> ROS34PW2 when h |lambda| (Hairer's DOPRI5 estimate) exceeds this on
``STIFF_COUNT`` accepted steps without 6 in a row below it (DOPRI5's own test, which counts
15; 8 was measured more accurate and as fast on Cases 1 and 2)."""
STIFF_COUNT = 8
BACK_HL = 2.0
"""ROS34PW2 -> DP5(4) when its next step times its |lambda| estimate is below this on
``BACK_COUNT`` accepted steps in a row: DP5(4) could take that step stably, at half the cost."""
BACK_COUNT = 20
ROS_TOL = 1.0
"""ROS34PW2 runs at ROS_TOL times the tolerances inside the switching kernel (0.1 was
measured: more accurate on Case 1, but no faster than DP5(4) alone)."""


def _hybrid(x0, p, road, t_out, bps, rtol, atol, xlim, h_max, h_min, max_steps, P, n_work,
            stop=None):
    """DP5(4) that hands over to ROS34PW2 where it is held at its stability limit, and back
    where the implicit method's steps fall inside DP5's stability region. Returns (X_out,
    status, t, x, stats), stats = (accepted, rejected, rhs evaluations, Jacobians, LU,
    switches, ROS34PW2 steps)."""
    n = x0.shape[0]
    n_out = t_out.shape[0]
    out = np.empty((n_out, n))
    for i in range(n):  # not out[0] = x0: a row assignment compiles a shape-mismatch error
        out[0, i] = x0[i]
    stats = np.zeros(7, dtype=np.int64)
    wk = np.empty(n_work)
    x = x0.copy()
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    k5 = np.empty(n)
    k6 = np.empty(n)
    k7 = np.empty(n)
    y = np.empty(n)
    y6 = np.empty(n)
    xn = np.empty(n)
    r = np.empty(n)
    u1 = np.empty(n)
    u2 = np.empty(n)
    u3 = np.empty(n)
    u4 = np.empty(n)
    jidx = np.arange(n)
    J = np.zeros((n, n))
    M = np.empty((n, n))
    piv = np.zeros(n, dtype=np.int64)
    z = np.empty(n)
    t = t_out[0]
    t_end = t_out[n_out - 1]
    i_out = 1
    i_bp = 0
    while i_bp < bps.shape[0] and bps[i_bp] <= t:
        i_bp += 1
    h = min(1e-4, h_max)
    err_prev = 1e-4
    need_k1 = True
    steps = 0
    stiff = False
    iasti = 0
    nonsti = 0
    n_back = 0
    need_j = True
    since_j = 0
    h_lu = -1.0
    while t < t_end:
        t_stop = bps[i_bp] if i_bp < bps.shape[0] else t_end
        hs = min(h, h_max)
        if stiff and h_lu <= hs <= 1.2 * h_lu:
            hs = h_lu
        land = False
        if t + hs >= t_stop - 1e-12 * max(1.0, abs(t_stop)):
            hs = t_stop - t
            land = True
        ts = t + 0.5 * hs
        if need_k1:
            RHS(t, ts, x, p, road, k1, wk)
            stats[2] += 1
            need_k1 = False
        if not stiff:
            # ---- the engine's DP5(4) step, plus DOPRI5's stiffness estimate ----
            DP5_STAGES(t, hs, ts, x, k1, p, road, wk, y, y6, k2, k3, k4, k5, k6, k7, xn)
            stats[2] += 6
            err, finite = dp5_error(hs, x, xn, k1, k3, k4, k5, k6, k7, atol, rtol, xlim)
        else:
            # ---- ROS34PW2, as _ros34pw2 ----
            if need_j:
                stats[2] += FD_JACOBIAN(t, ts, x, k1, p, road, wk, atol, rtol, jidx, y, k2, J)
                stats[3] += 1
                need_j = False
                since_j = 0
                h_lu = -1.0
            hg = hs * _GAMMA
            if hs != h_lu:
                stats[4] += 1
                h_lu = hs
                if not _factor(J, hg, M, piv, n):
                    stats[1] += 1
                    h = 0.5 * hs
                    h_lu = -1.0
                    if h < h_min:
                        return out[:i_out], UNDERFLOW, t, x, stats
                    continue
            ROS_STAGES(t, hs, ts, x, k1, p, road, wk, hg, jidx, M, piv, z, y, r, k2, k3, k4, u1,
                       u2, u3, u4)
            stats[2] += 3
            err, finite = _ros_error(x, y, u1, u2, u3, u4, xn, atol, rtol, xlim, ROS_TOL)
        if not finite or not math.isfinite(err):
            if hs > h_min:
                h = 0.1 * hs
                stats[1] += 1
                need_j = stiff and since_j > 0
                continue
            return out[:i_out], NONFINITE, t, xn, stats
        if err <= 1.0:
            if stiff:
                RHS(t + hs, ts, xn, p, road, k7, wk)  # f(xn): next k1, dense output, |lambda|
                stats[2] += 1
                i_out = _hermite_fill(out, i_out, t_out, t, hs, x, k1, xn, k7)
                # |lambda| along the stiff correction u4 = xn - y4: |f(xn) - f(y4)| / |u4|
                num = 0.0
                den = 0.0
                for i in range(n):
                    sc = atol[i] + rtol * abs(xn[i])
                    num += ((k7[i] - k4[i]) / sc) ** 2
                    den += (u4[i] / sc) ** 2
                lam = math.sqrt(num / den) if den > 0.0 else 0.0
                fac = 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * err ** (-1.0 / 3.0)))
            else:
                i_out = dp5_dense(out, i_out, t_out, t, hs, x, k1, k3, k4, k5, k6, k7, P)
                # DOPRI5's stiffness test: h |lambda| ~ h |k7 - k6| / |xn - y6|
                num = 0.0
                den = 0.0
                for i in range(n):
                    num += (k7[i] - k6[i]) ** 2
                    den += (xn[i] - y6[i]) ** 2
                hl = hs * math.sqrt(num / den) if den > 0.0 else 0.0
                fac = 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * err ** -0.17
                                                             * err_prev ** 0.04))
                err_prev = max(err, 1e-4)
            t = t_stop if land else t + hs
            for i in range(n):
                x[i] = xn[i]
                k1[i] = k7[i]
            stats[0] += 1
            steps += 1
            if stiff:
                stats[6] += 1
                since_j += 1
                if since_j >= JAC_EVERY:
                    need_j = True
            if land:
                i_bp += 1
                need_k1 = True
                need_j = True
                h = min(h, 1e-3)
                if fac < 1.0:
                    h = h * fac
            else:
                h = hs * fac
            if stiff:
                if h * lam < BACK_HL:
                    n_back += 1
                    if n_back >= BACK_COUNT:
                        stiff = False
                        stats[5] += 1
                        iasti = 0
                        nonsti = 0
                        err_prev = 1e-4
                else:
                    n_back = 0
            else:
                if hl > STIFF_HL:
                    nonsti = 0
                    iasti += 1
                    if iasti >= STIFF_COUNT:
                        stiff = True
                        stats[5] += 1
                        need_j = True
                        n_back = 0
                        h_lu = -1.0
                else:
                    nonsti += 1
                    if nonsti == 6:
                        iasti = 0
            if steps >= max_steps:
                return out[:i_out], TOO_MANY, t, x, stats
            if stop is not None and (steps & POLL_MASK) == 0 and stop[0] != 0:
                stop[0] = 2
                return out[:i_out], INTERRUPTED, t, x, stats
        else:
            stats[1] += 1
            if stiff:
                h = hs * max(0.2, 0.9 * err ** (-1.0 / 3.0))
                if since_j > 0:
                    need_j = True
            else:
                h = hs * max(0.2, 0.9 * err ** -0.2)
            if h < h_min:
                return out[:i_out], UNDERFLOW, t, x, stats
    while i_out < n_out:
        for i in range(n):
            out[i_out, i] = x[i]
        i_out += 1
    return out, OK, t, x, stats


_HYB: dict[object, object] = {}


def hybrid(comp):
    """The switching DP5(4) / ROS34PW2 kernel of one system (``method="auto"``; the dopri5
    signature)."""
    if comp not in _HYB:
        _HYB[comp] = bind(_hybrid, comp.name, comp.rhs)
    return _HYB[comp]
