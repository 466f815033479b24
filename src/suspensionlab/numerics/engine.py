"""Integrators: an adaptive Dormand-Prince 5(4) and a fixed-step RK4, compiled per system,
and a SciPy ``solve_ivp`` reference that evaluates the same equations in plain Python.

Every integrator lands exactly on the road's breakpoints (never steps across a window edge),
limits its step to ``max_step`` (a bump that starts from rest is otherwise stepped over: at
rest the error estimate is zero) and writes the state on the user's uniform output grid
through the Dormand-Prince continuous extension (4th order). The status codes are:
0 finished, 1 non-finite or diverged state (beyond ``xlim``), 2 step size underflow,
3 too many steps, 4 interrupted (the optional ``stop`` flag,
:mod:`suspensionlab.numerics.interrupt`).
"""

from __future__ import annotations

import math

import numpy as np

from .jit import jit, pure, specialise

OK, NONFINITE, UNDERFLOW, TOO_MANY, INTERRUPTED = 0, 1, 2, 3, 4
#: Accepted steps between two looks at the ``stop`` flag (a power of two minus one: a mask);
#: ~10 ms of a closed-loop DP5(4) run, and nothing measurable in its cost.
POLL_MASK = 4095

# The templates below call these globals; `Compiled` binds them to one system's compiled
# right-hand side and output function (`_jit.specialise`), one cached copy per system.
RHS = None
OUTPUTS = None

# Dormand-Prince 5(4) tableau
_C2, _C3, _C4, _C5 = 1 / 5, 3 / 10, 4 / 5, 8 / 9
_A21 = 1 / 5
_A31, _A32 = 3 / 40, 9 / 40
_A41, _A42, _A43 = 44 / 45, -56 / 15, 32 / 9
_A51, _A52, _A53, _A54 = 19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729
_A61, _A62, _A63, _A64, _A65 = 9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656
_B1, _B3, _B4, _B5, _B6 = 35 / 384, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84
# error coefficients b - b_hat
_E1, _E3, _E4, _E5, _E6, _E7 = (71 / 57600, -71 / 16695, 71 / 1920, -17253 / 339200,
                                22 / 525, -1 / 40)
# continuous extension (Shampine 1986, as in Hairer's DOPRI5 / SciPy's RK45): coefficients of
# theta, theta^2, theta^3, theta^4 for each stage
DP5_TABLEAU = np.array([
    [1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
    [0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0.0, 127303824393 / 49829197408, -318862633887 / 49829197408,
     701980252875 / 199316789632],
    [0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
])


def dp5_stages(t, hs, ts, x, k1, p, road, wk, y, y6, k2, k3, k4, k5, k6, k7, xn):
    """Stages 2-7 of DP5(4) from k1 = f(t, x): k2..k7, the fifth-order solution xn and, in
    y6, the sixth stage's argument (y6 may be y)."""
    n = x.shape[0]
    for i in range(n):
        y[i] = x[i] + hs * _A21 * k1[i]
    RHS(t + _C2 * hs, ts, y, p, road, k2, wk)
    for i in range(n):
        y[i] = x[i] + hs * (_A31 * k1[i] + _A32 * k2[i])
    RHS(t + _C3 * hs, ts, y, p, road, k3, wk)
    for i in range(n):
        y[i] = x[i] + hs * (_A41 * k1[i] + _A42 * k2[i] + _A43 * k3[i])
    RHS(t + _C4 * hs, ts, y, p, road, k4, wk)
    for i in range(n):
        y[i] = x[i] + hs * (_A51 * k1[i] + _A52 * k2[i] + _A53 * k3[i] + _A54 * k4[i])
    RHS(t + _C5 * hs, ts, y, p, road, k5, wk)
    for i in range(n):
        y6[i] = x[i] + hs * (_A61 * k1[i] + _A62 * k2[i] + _A63 * k3[i] + _A64 * k4[i]
                             + _A65 * k5[i])
    RHS(t + hs, ts, y6, p, road, k6, wk)
    for i in range(n):
        xn[i] = x[i] + hs * (_B1 * k1[i] + _B3 * k3[i] + _B4 * k4[i] + _B5 * k5[i]
                             + _B6 * k6[i])
    RHS(t + hs, ts, xn, p, road, k7, wk)


@jit(inline="always")
def dp5_error(hs, x, xn, k1, k3, k4, k5, k6, k7, atol, rtol, xlim):
    """(The embedded error's norm, whether xn is inside xlim and finite) of a DP5(4) step."""
    n = x.shape[0]
    err = 0.0
    finite = True
    for i in range(n):
        if not abs(xn[i]) <= xlim[i]:  # also catches NaN
            finite = False
        sc = atol[i] + rtol * max(abs(x[i]), abs(xn[i]))
        e = hs * (_E1 * k1[i] + _E3 * k3[i] + _E4 * k4[i] + _E5 * k5[i] + _E6 * k6[i]
                  + _E7 * k7[i]) / sc
        err += e * e
    return math.sqrt(err / n), finite


@jit(inline="always")
def dp5_dense(out, i_out, t_out, t, hs, x, k1, k3, k4, k5, k6, k7, P):
    """The output grid points in (t, t + hs] from DP5's 4th-order continuous extension
    (coefficients P); returns the next grid index."""
    n = x.shape[0]
    while i_out < t_out.shape[0] and t_out[i_out] <= t + hs:
        th = (t_out[i_out] - t) / hs
        th2 = th * th
        q0 = th
        for i in range(n):
            acc = 0.0
            acc += k1[i] * (P[0, 0] * q0 + P[0, 1] * th2 + P[0, 2] * th2 * th
                            + P[0, 3] * th2 * th2)
            acc += k3[i] * (P[2, 1] * th2 + P[2, 2] * th2 * th + P[2, 3] * th2 * th2)
            acc += k4[i] * (P[3, 1] * th2 + P[3, 2] * th2 * th + P[3, 3] * th2 * th2)
            acc += k5[i] * (P[4, 1] * th2 + P[4, 2] * th2 * th + P[4, 3] * th2 * th2)
            acc += k6[i] * (P[5, 1] * th2 + P[5, 2] * th2 * th + P[5, 3] * th2 * th2)
            acc += k7[i] * (P[6, 1] * th2 + P[6, 2] * th2 * th + P[6, 3] * th2 * th2)
            out[i_out, i] = x[i] + hs * acc
        i_out += 1
    return i_out


DP5_STAGES = None  # dp5_stages bound to the system's RHS (`bind_dopri5`)


def _dopri5(x0, p, road, t_out, bps, rtol, atol, xlim, h_max, h_min, max_steps, P, n_work,
            stop=None):
    """Adaptive DP5(4) from t_out[0] to t_out[-1]; returns (X_out, status, t, x, stats).
    ``stop`` (int64[1], optional): when another thread sets it non-zero the run returns
    INTERRUPTED at the next poll, with the time reached, and sets it to 2 (seen)."""
    n = x0.shape[0]
    n_out = t_out.shape[0]
    out = np.empty((n_out, n))
    for i in range(n):  # not out[0] = x0: a row assignment compiles a shape-mismatch error
        out[0, i] = x0[i]
    stats = np.zeros(3, dtype=np.int64)  # accepted steps, rejected steps, rhs evaluations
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
    xn = np.empty(n)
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
    while t < t_end:
        t_stop = bps[i_bp] if i_bp < bps.shape[0] else t_end
        if need_k1:
            RHS(t, t + 0.5 * min(h, t_stop - t), x, p, road, k1, wk)
            stats[2] += 1
            need_k1 = False
        hs = min(h, h_max)
        land = False
        if t + hs >= t_stop - 1e-12 * max(1.0, abs(t_stop)):
            hs = t_stop - t
            land = True
        ts = t + 0.5 * hs
        DP5_STAGES(t, hs, ts, x, k1, p, road, wk, y, y, k2, k3, k4, k5, k6, k7, xn)
        stats[2] += 6
        err, finite = dp5_error(hs, x, xn, k1, k3, k4, k5, k6, k7, atol, rtol, xlim)
        if not finite or not math.isfinite(err):
            if hs > h_min:
                h = 0.1 * hs
                stats[1] += 1
                continue
            return out[:i_out], NONFINITE, t, xn, stats
        if err <= 1.0:
            i_out = dp5_dense(out, i_out, t_out, t, hs, x, k1, k3, k4, k5, k6, k7, P)
            t = t_stop if land else t + hs
            for i in range(n):
                x[i] = xn[i]
                k1[i] = k7[i]
            stats[0] += 1
            steps += 1
            if land:
                i_bp += 1
                need_k1 = True  # the road's formula changes here
                h = min(h, 1e-3)  # restart gently: the road acceleration may jump here
            # PI step control (Hairer's DOPRI5, beta = 0.04): fewer rejections where the
            # step is limited by stability (the closed loop's 8 krad/s mode) not accuracy
            fac = 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * err ** -0.17
                                                         * err_prev ** 0.04))
            err_prev = max(err, 1e-4)
            if not land:
                h = hs * fac
            elif fac < 1.0:
                h = h * fac
            if steps >= max_steps:
                return out[:i_out], TOO_MANY, t, x, stats
            if stop is not None and (steps & POLL_MASK) == 0 and stop[0] != 0:
                stop[0] = 2
                return out[:i_out], INTERRUPTED, t, x, stats
        else:
            stats[1] += 1
            h = hs * max(0.2, 0.9 * err ** -0.2)
            if h < h_min:
                return out[:i_out], UNDERFLOW, t, x, stats
    while i_out < n_out:  # grid points that coincide with t_end
        for i in range(n):
            out[i_out, i] = x[i]
        i_out += 1
    return out, OK, t, x, stats


def _rk4(x0, p, road, t_out, bps, xlim, dt, max_steps, n_work, stop=None):
    """Classical RK4 with step dt, shortened to land on output times and breakpoints
    (``stop`` as in :func:`_dopri5`)."""
    n = x0.shape[0]
    n_out = t_out.shape[0]
    out = np.empty((n_out, n))
    for i in range(n):  # not out[0] = x0: a row assignment compiles a shape-mismatch error
        out[0, i] = x0[i]
    stats = np.zeros(3, dtype=np.int64)
    wk = np.empty(n_work)
    x = x0.copy()
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    y = np.empty(n)
    t = t_out[0]
    i_bp = 0
    while i_bp < bps.shape[0] and bps[i_bp] <= t:
        i_bp += 1
    for i_out in range(1, n_out):
        t_next = t_out[i_out]
        while t < t_next:
            t_stop = t_next
            if i_bp < bps.shape[0] and bps[i_bp] < t_stop:
                t_stop = bps[i_bp]
            hs = min(dt, t_stop - t)
            if t + hs >= t_stop - 1e-12 * max(1.0, abs(t_stop)):
                hs = t_stop - t
            ts = t + 0.5 * hs
            RHS(t, ts, x, p, road, k1, wk)
            for i in range(n):
                y[i] = x[i] + 0.5 * hs * k1[i]
            RHS(t + 0.5 * hs, ts, y, p, road, k2, wk)
            for i in range(n):
                y[i] = x[i] + 0.5 * hs * k2[i]
            RHS(t + 0.5 * hs, ts, y, p, road, k3, wk)
            for i in range(n):
                y[i] = x[i] + hs * k3[i]
            RHS(t + hs, ts, y, p, road, k4, wk)
            stats[2] += 4
            finite = True
            for i in range(n):
                x[i] += hs * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) / 6.0
                if not abs(x[i]) <= xlim[i]:
                    finite = False
            t = t_stop if t + hs >= t_stop - 1e-12 * max(1.0, abs(t_stop)) else t + hs
            if i_bp < bps.shape[0] and t >= bps[i_bp]:
                i_bp += 1
            stats[0] += 1
            if not finite:
                return out[:i_out], NONFINITE, t, x, stats
            if stats[0] >= max_steps:
                return out[:i_out], TOO_MANY, t, x, stats
            if stop is not None and (stats[0] & POLL_MASK) == 0 and stop[0] != 0:
                stop[0] = 2
                return out[:i_out], INTERRUPTED, t, x, stats
        for i in range(n):
            out[i_out, i] = x[i]
    return out, OK, t, x, stats


def _outputs_on_grid(t_out, X, p, road, n_outputs):
    """Evaluate the system's derived signals at every grid point."""
    Y = np.empty((t_out.shape[0], n_outputs))
    for i in range(t_out.shape[0]):
        OUTPUTS(t_out[i], X[i], p, road, Y[i])
    return Y


def bind_dopri5(template, name: str, rhs, cache: bool = True, **bindings):
    """``template`` (:func:`_dopri5`, or a kernel built on its step such as the switching
    kernel of :mod:`suspensionlab.numerics.rosenbrock`) compiled with RHS and the DP5(4) stages
    bound to ``rhs``; ``cache=False`` for a right-hand side outside the package (a test's)."""
    stages = specialise(dp5_stages, f"dp5_stages_{name}", cache=cache, inline=True, RHS=rhs)
    return specialise(template, f"{template.__name__.lstrip('_')}_{name}", cache=cache,
                      RHS=rhs, DP5_STAGES=stages, **bindings)


class Compiled:
    """The compiled integrators and output evaluator of one system."""

    def __init__(self, name: str, rhs, outputs=None):
        self.name = name
        self.rhs = rhs
        self.outputs = outputs
        self.dopri5 = bind_dopri5(_dopri5, name, rhs)
        self.rk4 = specialise(_rk4, f"rk4_{name}", RHS=rhs)
        self.outputs_on_grid = (None if outputs is None else
                                specialise(_outputs_on_grid, f"outputs_{name}", OUTPUTS=outputs))

    def scipy(self, x0, p, road, t_out, bps, rtol, atol, xlim, max_step, method="RK45",
              max_steps=10_000_000):
        """Reference: SciPy's solve_ivp on the plain-Python right-hand side, segment by segment
        between breakpoints (so no step crosses one).

        Returns (X_out, status, t, x, stats, detail) like the compiled integrators, with
        stats = (accepted steps, -1: rejections are not reported, rhs evaluations) and
        detail SciPy's message when it failed.
        """
        from scipy.integrate import solve_ivp

        f = pure(self.rhs)
        n = x0.shape[0]
        wk = np.empty(64)
        edges = np.concatenate(([t_out[0]], bps[(bps > t_out[0]) & (bps < t_out[-1])],
                                [t_out[-1]]))
        out = np.empty((t_out.size, n))
        out[0] = x0
        x = x0.copy()
        stats = np.array([0, -1, 0], dtype=np.int64)
        i_done = 1
        for a, b in zip(edges[:-1], edges[1:]):
            ts = 0.5 * (a + b)

            def fun(t, y, ts=ts):
                dy = np.empty(n)
                f(t, ts, y, p, road, dy, wk)
                return dy

            mask = (t_out >= a) & (t_out <= b)
            with np.errstate(all="ignore"):
                sol = solve_ivp(fun, (a, b), x, method=method, rtol=rtol, atol=atol,
                                max_step=max_step, dense_output=True)
            stats[0] += len(sol.t) - 1
            stats[2] += sol.nfev
            xe = sol.y[:, -1]
            if sol.status < 0 or not np.all(np.abs(xe) <= xlim):
                status = NONFINITE if not np.all(np.abs(xe) <= xlim) else UNDERFLOW
                return out[:i_done], status, float(sol.t[-1]), xe.copy(), stats, sol.message
            out[mask] = sol.sol(t_out[mask]).T
            i_done = int(np.count_nonzero(t_out <= b))
            x = xe.copy()
            if stats[0] >= max_steps:
                return out[:i_done], TOO_MANY, float(b), x, stats, ""
        return out, OK, float(t_out[-1]), x, stats, ""
