"""A delay-compensating predictor for the ECU loop (``Hardware(predictor=True)``).

With a computation delay of d samples (``delay_samples``), the current the law computes from
the sample at t_k reaches the valve at t_{k+d}: the law acts on a state d T old. The classic
cure is a predictor over the known delay (the Smith predictor's idea, Smith 1957; in state
space the "finite spectrum assignment" of Manitius and Olbrot 1979, IEEE TAC 24(4):541-552):
the law gets the state predicted at t_{k+d},

    x_hat(t_{k+d}) = x_hat(t_k) + integral over [t_k, t_{k+d}] of f(x, u, road) dt,

where f is the plant model (eqs. 1-10, :func:`suspensionlab.model.plant.plant_rhs`) with the
**design** parameters (the ECU does not know the true plant), and u is the valve current
of each sample in [t_k, t_{k+d}) -- the currents the ECU computed at t_{k-d} .. t_{k-1} and
already sent, so they are known exactly. The road is extrapolated at its estimated velocity
(xr + vr (t - t_k), vr held: the road is not known ahead). The integration is classical RK4
with steps of at most :data:`H_PRED` (the open-loop plant's fastest mode is about 180 rad/s
with the nominal parameters, so h lambda <= 0.05).

With the true model, the true state and a road known over the delay, the prediction is the
state the valve meets, and the delayed loop with the predictor is the delay-free loop
shifted by d samples (tests/test_robust_nac.py checks both against an independent
integration).
"""

from __future__ import annotations

import math

import numpy as np

from ..model.layout import pack
from ..model.plant import N_PLANT, plant_rhs, tire_force
from ..numerics.jit import jit

#: Largest RK4 step of the prediction, s.
H_PRED = 2.5e-4


@jit
def predict_state(y, buf, k, d, ts, p):
    """Advance the ECU's estimate y (xs, vs, xu, vu, PL, Av, xr, vr; SI) in place by d samples
    of period ts on the design plant p with the currents in the delay line (module docstring).

    Parameters
    ----------
    y : ndarray
        The 8 values the controller reads at t_k; overwritten with their prediction at
        t_{k+d}.
    buf : ndarray
        The delay line of d + 1 currents (mA): the current computed at sample j is
        ``buf[j % (d + 1)]``.
    k : int
        This sample's index.
    d : int
        The delay, samples (0: nothing to do).
    ts : float
        The sample period, s.
    p : ndarray
        The design plant's parameter vector (:func:`suspensionlab.model.layout.pack`).
    """
    if d <= 0:
        return
    x = np.empty(N_PLANT)
    xt = np.empty(N_PLANT)
    k1 = np.empty(N_PLANT)
    k2 = np.empty(N_PLANT)
    k3 = np.empty(N_PLANT)
    k4 = np.empty(N_PLANT)
    for i in range(N_PLANT):
        x[i] = y[i]
    xr0 = y[6]
    vr = y[7]
    n_sub = max(1, int(math.ceil(ts / H_PRED - 1e-9)))
    h = ts / n_sub
    tau = 0.0
    for j in range(d):
        kj = k - d + j  # the sample whose current the valve holds over this period
        u = buf[kj % (d + 1)] if kj >= 0 else 0.0
        for _ in range(n_sub):
            xr = xr0 + vr * tau
            plant_rhs(x, u, tire_force(x[2], x[3], xr, vr, p), p, k1)
            for i in range(N_PLANT):
                xt[i] = x[i] + 0.5 * h * k1[i]
            xr = xr0 + vr * (tau + 0.5 * h)
            plant_rhs(xt, u, tire_force(xt[2], xt[3], xr, vr, p), p, k2)
            for i in range(N_PLANT):
                xt[i] = x[i] + 0.5 * h * k2[i]
            plant_rhs(xt, u, tire_force(xt[2], xt[3], xr, vr, p), p, k3)
            for i in range(N_PLANT):
                xt[i] = x[i] + h * k3[i]
            xr = xr0 + vr * (tau + h)
            plant_rhs(xt, u, tire_force(xt[2], xt[3], xr, vr, p), p, k4)
            for i in range(N_PLANT):
                x[i] += h * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) / 6.0
            tau += h
    for i in range(N_PLANT):
        y[i] = x[i]
    y[6] = xr0 + vr * tau


def predict(y: np.ndarray, currents_mA: np.ndarray, ts: float, params) -> np.ndarray:
    """The prediction of :func:`predict_state` from Python: ``y`` (xs, vs, xu, vu, PL, Av,
    xr, vr; SI) advanced over ``len(currents_mA)`` samples of period ``ts`` (s), the valve
    holding ``currents_mA[j]`` (mA) over the j-th, on the plant of ``params``.

    Parameters
    ----------
    y : array_like, shape (8,)
        The state and road at t_k.
    currents_mA : array_like, shape (d,)
        The currents the valve holds over the next d samples, mA.
    ts : float
        The sample period, s (> 0).
    params : Params
        The (design) plant.

    Returns
    -------
    ndarray, shape (8,)
        The prediction at t_{k+d}.
    """
    y = np.array(y, dtype=float).copy()
    u = np.asarray(currents_mA, dtype=float).ravel()
    if y.shape != (8,):
        raise ValueError(f"y must hold 8 values xs, vs, xu, vu, PL, Av, xr, vr (got shape "
                         f"{y.shape})")
    if not (isinstance(ts, (int, float)) and not isinstance(ts, bool) and ts > 0):
        raise ValueError(f"ts must be a sample period > 0 s (got {ts!r})")
    d = u.size
    buf = np.zeros(d + 1)
    for j in range(d):  # the delay line at sample k = d: the currents of samples 0 .. d-1
        buf[j % (d + 1)] = u[j]
    predict_state(y, buf, d, d, float(ts), pack(params))
    return y
