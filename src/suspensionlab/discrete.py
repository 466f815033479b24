"""The NAC as a sampled-data controller a user can take out of the simulator.

>>> from suspensionlab.discrete import DiscreteNAC
>>> ctrl = DiscreteNAC()
>>> u_mA = ctrl.step(dict(xs=0, vs=0, xu=0, vu=0, PL=0, Av=0, xr=0, vr=0), dt=1e-4)

At each sample the controller evaluates the same compiled control law as the continuous
closed loop (eqs. 26-50) on the measurements, returns the current u (mA), then integrates its
own states (filter xf, landing tire XL, RBF weights, beta_hat) over the sample period with the
measurements and u held (RK4 sub-steps of at most 1e-4 s). The plant sees u through a
zero-order hold.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from ._jit import jit
from .backstepping import control_law
from .engine import _P, OK, Compiled
from .landing_tire import road_holding_ratio
from .layout import N_NODES, U_EXT, pack
from .nac import BETA_HAT, N_STATES, W0, clipped_beta, controller_rates, scaled_state
from .params import Params
from .plant import N_PLANT, plant_rhs, tire_force
from .road import Road, road_eval
from .road import case as road_case
from .simulate import build_result, resolve_params
from .systems import get_system

MEASUREMENTS = ("xs", "vs", "xu", "vu", "PL", "Av", "xr", "vr")
N_CTRL = N_STATES - N_PLANT  # xf, XL, 15 weights, beta_hat


@jit
def _law(x, xr, vr, p, dx, X, h, g):
    f_dt = tire_force(x[2], x[3], xr, vr, p)
    scaled_state(x, road_holding_ratio(f_dt, p), p, X)
    cl = control_law(X, x[W0:W0 + 3 * N_NODES], clipped_beta(x[BETA_HAT], p), p, h, g)
    controller_rates(x, X, cl, h, p, dx)
    return cl[0]


@jit
def controller_step(xc, meas, p, dt):
    """One sample: u (mA) from the measurements and the controller state xc, then xc advanced
    by dt with both held. xc is updated in place; returns u."""
    x = np.empty(N_STATES)
    x[:N_PLANT] = meas[:N_PLANT]
    x[N_PLANT:] = xc
    xr = meas[6]
    vr = meas[7]
    X = np.empty(9)
    h = np.empty(N_NODES)
    g = np.empty(3 * N_NODES)
    k1 = np.zeros(N_STATES)
    k2 = np.zeros(N_STATES)
    k3 = np.zeros(N_STATES)
    k4 = np.zeros(N_STATES)
    y = x.copy()
    u = _law(x, xr, vr, p, k1, X, h, g)
    n_sub = max(1, int(math.ceil(dt / 1e-4)))
    hs = dt / n_sub
    for _ in range(n_sub):
        _law(x, xr, vr, p, k1, X, h, g)
        for i in range(N_PLANT, N_STATES):
            y[i] = x[i] + 0.5 * hs * k1[i]
        _law(y, xr, vr, p, k2, X, h, g)
        for i in range(N_PLANT, N_STATES):
            y[i] = x[i] + 0.5 * hs * k2[i]
        _law(y, xr, vr, p, k3, X, h, g)
        for i in range(N_PLANT, N_STATES):
            y[i] = x[i] + hs * k3[i]
        _law(y, xr, vr, p, k4, X, h, g)
        for i in range(N_PLANT, N_STATES):
            x[i] += hs * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) / 6.0
    # the beta_hat law is projected: keep the state inside its bounds
    x[BETA_HAT] = clipped_beta(x[BETA_HAT], p)
    xc[:] = x[N_PLANT:]
    return u


@jit
def open_loop_rhs(t, ts, x, p, road, dx, wk):
    """The plant alone (eqs. 1-10) driven by the held current p[U_EXT] (mA)."""
    xr, vr = road_eval(t, ts, road[0], road[1], road[2], road[3])
    plant_rhs(x, p[U_EXT], tire_force(x[2], x[3], xr, vr, p), p, dx)


_OPEN_LOOP = Compiled("open_loop", open_loop_rhs)  # the sampled loop's outputs are the NAC's


class DiscreteNAC:
    """The NAC (or, with ``filtered=False``, the ANNC) as a discrete-time controller."""

    def __init__(self, params: Params | dict | None = None, filtered: bool = True):
        self.params = resolve_params(params)
        self.filtered = filtered
        self._p = pack(self.params, filtered=filtered)
        self.reset()

    def reset(self) -> None:
        """Back to rest: filter and landing tire at 0, zero weights, beta_hat mid-range."""
        lo, hi = self.params.beta_bounds
        self.state = np.zeros(N_CTRL)
        self.state[BETA_HAT - N_PLANT] = 0.5 * (lo + hi)

    def step(self, measurements: Mapping[str, float] | np.ndarray, dt: float) -> float:
        """The valve current u (mA) for this sample; advances the controller by dt (s).

        measurements: xs, vs (m, m/s), xu, vu, PL (Pa), Av (m^2), xr, vr, by name or in
        that order.
        """
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a finite number > 0 s (got {dt!r})")
        if isinstance(measurements, Mapping):
            missing = [m for m in MEASUREMENTS if m not in measurements]
            if missing:
                raise ValueError(f"measurements missing: {', '.join(missing)}")
            meas = np.array([float(measurements[m]) for m in MEASUREMENTS])
        else:
            meas = np.asarray(measurements, dtype=float)
            if meas.shape != (8,):
                raise ValueError("measurements must be 8 values: " + ", ".join(MEASUREMENTS))
        if not np.all(np.isfinite(meas)):
            raise ValueError("measurements must be finite")
        return float(controller_step(self.state, meas, self._p, float(dt)))


def simulate_sampled(case: int | None = 1, road: Road | None = None, t_end: float = 3.0,
                     sample_period: float = 1e-4, params: Params | dict | None = None,
                     filtered: bool = True, rtol: float = 1e-7, dt_out: float | None = None):
    """The plant under the DiscreteNAC with a zero-order hold on u, sampled every
    ``sample_period`` s. Returns a Result (system "nac_sampled"/"annc_sampled") on the
    sample grid (or every ``dt_out`` s, a multiple of the period)."""
    from .results import SimulationError, SolverStats

    prm = resolve_params(params)
    rd = road if road is not None else road_case(case or 1)
    ctrl = DiscreteNAC(prm, filtered=filtered)
    p = ctrl._p.copy()
    n = int(round(t_end / sample_period))
    every = 1 if dt_out is None else max(1, int(round(dt_out / sample_period)))
    sysm = get_system("nac" if filtered else "annc")
    atol, xlim = (v[:N_PLANT] for v in sysm.tolerances(prm, rtol))
    ra = rd.arrays
    x = np.zeros(N_PLANT)
    xs_all = np.empty((n // every + 1, N_STATES))
    k_out = 0
    steps = 0
    for k in range(n):
        t0 = k * sample_period
        xr, vr = rd(t0)
        meas = np.concatenate((x, [xr[0], vr[0]]))
        if k % every == 0:
            xs_all[k_out, :N_PLANT] = x
            xs_all[k_out, N_PLANT:] = ctrl.state
            k_out += 1
        p[U_EXT] = ctrl.step(meas, sample_period)
        t_seg = np.array([t0, t0 + sample_period])
        bps = rd.breakpoints(t_seg[1])
        X, status, tf, xf, st = _OPEN_LOOP.dopri5(x, p, ra, t_seg, bps[bps > t0], rtol, atol,
                                                  xlim, sample_period, 1e-14, 10**6, _P, 1)
        steps += int(st[0])
        if status != OK or not np.all(np.abs(ctrl.state) < 1e12):
            raise SimulationError("sampled loop diverged", float(tf),
                                  dict(zip(sysm.state_names[:N_PLANT], map(float, xf))))
        x = X[-1].copy()
    xs_all[k_out, :N_PLANT] = x
    xs_all[k_out, N_PLANT:] = ctrl.state
    t_out = np.arange(k_out + 1) * sample_period * every
    X_full = xs_all[:k_out + 1]
    pp = pack(prm, filtered=filtered)
    Y = sysm.compiled.outputs_on_grid(t_out, X_full, pp, ra, len(sysm.output_names))
    res = build_result(sysm, rd, prm, t_out, X_full, Y,
                       SolverStats(f"zoh {sample_period:g} s", "numba", steps, 0, 0))
    return res
