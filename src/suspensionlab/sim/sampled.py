"""Controllers closed the way an ECU closes them: sampled, late, limited, noisy, estimated.

:func:`simulate_sampled` runs any registered controller (the NAC and every arena baseline)
in a hardware loop (docs/hardware.md): a sample rate, a computation delay, a valve-current
limit, sensor noise, ADC and DAC quantisation and a state estimator, every one an option of
:class:`suspensionlab.hardware.Hardware` with a documented default (the defaults are the
ideal loop: 100 kHz, true state). At each sample the controller evaluates its compiled law
(the same one as the continuous closed loop) and integrates its own states over the period
with the measurements held (RK4 sub-steps of at most ``H_CTRL``); the plant sees the current
through a zero-order hold.

With the paper's gains the NAC loop has a lightly damped 8.1 krad/s mode that a zero-order
hold destabilises below about 80 kHz (docs/numerics.md, "Sampled-data NAC"): the valve current
then limit-cycles at amperes while the body barely moves. Every run is checked for it
(:func:`suspensionlab.scoring.metrics.detect_limit_cycle`, ``Result.limit_cycle``), and a run that
limit-cycles emits a RuntimeWarning.

:class:`DiscreteNAC` is the NAC as a controller a user can take out of the simulator:

>>> from suspensionlab.sim.sampled import DiscreteNAC
>>> ctrl = DiscreteNAC()
>>> u_mA = ctrl.step(dict(xs=0, vs=0, xu=0, vu=0, PL=0, Av=0, xr=0, vr=0), dt=1e-4)
"""

from __future__ import annotations

import math
import numbers
import warnings
from collections.abc import Mapping

import numpy as np
from numba import types as _nbt
from pydantic import ValidationError

from ..controllers import nac as cnac
from ..controllers.base import N_BASE_OUT
from ..hardware import Hardware
from ..hardware import estimator as _est
from ..hardware.ecu import (
    H_DAC,
    H_DELAY,
    H_KALMAN,
    H_PRED,
    H_SIGMA,
    H_UMAX,
    estimate,
    kalman_predict,
    pack_hardware,
    quantise,
    read_sensors,
    valve_model,
)
from ..hardware.estimator import N_EST
from ..hardware.predictor import predict_state
from ..hardware.preview import PV_BUF, pack_preview, preview_give, preview_reading, preview_start
from ..infra.checks import check_real
from ..model.gains import running
from ..model.layout import N_P_PV, PV_RATE, U_EXT, pack
from ..model.params import Params
from ..model.plant import N_PLANT, plant_rhs, tire_force, tire_outputs
from ..numerics import interrupt
from ..numerics.engine import DP5_TABLEAU, INTERRUPTED, OK, Compiled
from ..numerics.jit import jit, specialise, specialise_cfunc
from ..presets import resolve_params
from ..road.profile import Road, road_eval
from ..scoring.metrics import LIMIT_CYCLE_THRESHOLD_MA, detect_limit_cycle, road_input_end
from .checks import check_numbers, check_output_size, resolve_road, road_checks, run_params
from .results import Result, SimulationError, SimulationInterrupted, SolverStats
from .simulate import build_result, simulate_quarter
from .systems import get_system

MEASUREMENTS = ("xs", "vs", "xu", "vu", "PL", "Av", "xr", "vr")
N_CTRL = cnac.N_STATES  # xf, XL, 15 weights, beta_hat
N_STATES = N_PLANT + N_CTRL
BETA_HAT = N_PLANT + cnac.BETA_HAT
#: Largest RK4 sub-step of a controller's own states over a sample, s.
H_CTRL = 1e-3


def controller_substep(controller, design: Params) -> float:
    """The largest RK4 sub-step (s) of ``controller``'s own states over a sample:
    :data:`H_CTRL`, or less where the controller says its states are faster (its
    ``substep``, e.g. the H-infinity controller's fastest pole). RK4 is stable only for
    |lambda h| < 2.79 on the real axis (Hairer and Wanner, Solving ODEs II, section IV.2): a
    3.9-18.5 krad/s mode taken in 1 ms steps diverges in one sample, whatever the plant does.

    Parameters
    ----------
    controller : Controller
        The registered controller (:class:`suspensionlab.controllers.Controller`).
    design : Params
        The parameters its design is made for.

    Returns
    -------
    float
        The sub-step, s, at most :data:`H_CTRL`.
    """
    own = controller.substep(design) if controller.substep is not None else H_CTRL
    h = float(own)
    if not h > 0.0:  # NaN too; +inf: no limit of its own
        raise ValueError(f"{controller.name}: its substep must be a positive time, s "
                         f"(got {own!r})")
    return min(H_CTRL, h)
#: The columns the hardware loop adds to a system's outputs: the commanded current (before
#: delay, limit and DAC) and what the estimator told the controller.
HW_OUTPUTS = ("u_cmd", "xs_hat", "vs_hat", "xu_hat", "vu_hat", "PL_hat", "Av_hat", "xr_hat",
              "vr_hat")
N_HW_OUT = len(HW_OUTPUTS)

# bound per controller law by `specialise`
LAW = None
SIGNALS = None
PROJECT = None
MEASURED = np.ones(8)
CTRL_STEP = None


def _ctrl_step_template(t, y, xc, p, ts, h_max, dxc, wk, k2, k3, k4, xt):
    """One sample of a controller: u (mA) = LAW(t, y, xc) and dxc its rates at the sample,
    then xc advanced by ts with y held (RK4 sub-steps of at most h_max, s:
    :func:`controller_substep`) and projected."""
    u = LAW(t, y, xc, p, dxc, wk)
    nx = xc.shape[0]
    if nx == 0:
        return u
    k1 = dxc.copy()
    n_sub = max(1, int(math.ceil(ts / h_max - 1e-9)))
    hs = ts / n_sub
    for s in range(n_sub):
        if s > 0:
            LAW(t, y, xc, p, k1, wk)
        for i in range(nx):
            xt[i] = xc[i] + 0.5 * hs * k1[i]
        LAW(t, y, xt, p, k2, wk)
        for i in range(nx):
            xt[i] = xc[i] + 0.5 * hs * k2[i]
        LAW(t, y, xt, p, k3, wk)
        for i in range(nx):
            xt[i] = xc[i] + hs * k3[i]
        LAW(t, y, xt, p, k4, wk)
        for i in range(nx):
            xc[i] += hs * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) / 6.0
    PROJECT(xc, p)
    return u


def _nac_step_template(xc, meas, p, dt):
    """One sample of the NAC on the measurements (xs, vs, xu, vu, PL, Av, xr, vr).

    Parameters
    ----------
    xc : ndarray
        The controller's states (filter, landing tire, RBF weights, beta_hat), advanced in place.
    meas : ndarray
        The measurements xs, vs, xu, vu, PL, Av, xr, vr (SI units).
    p : ndarray
        The compiled parameter vector (``pack(params)``).
    dt : float
        The sample period, s.
    """
    n = xc.shape[0]
    wk = np.empty(cnac.N_WORK)
    return CTRL_STEP(0.0, meas, xc, p, dt, H_CTRL, np.empty(n), wk, np.empty(n),
                     np.empty(n), np.empty(n), np.empty(n))


@jit
def open_loop_rhs(t, ts, x, p, road, dx, wk):
    """The plant alone (eqs. 1-10) driven by the held current p[U_EXT] (mA).

    Parameters
    ----------
    t : float
        Time, s.
    ts : float
        The time that selects the road's active components (inside the current step).
    x : ndarray
        The plant state xs, vs, xu, vu, PL, Av (SI units).
    p : ndarray
        The compiled parameter vector; ``p[U_EXT]`` is the held valve current, mA.
    road : tuple of ndarray
        The road's arrays (:attr:`Road.arrays`).
    dx : ndarray
        Written: dx/dt.
    wk : ndarray
        Work space (unused).
    """
    xr, vr = road_eval(t, ts, road[0], road[1], road[2], road[3])
    plant_rhs(x, p[U_EXT], tire_force(x[2], x[3], xr, vr, p), p, dx)


OPEN_LOOP = Compiled("open_loop", open_loop_rhs)  # the sampled loop's outputs are its own

#: The default sample rate of :func:`simulate_sampled`, Hz: above the ~80 kHz the loop needs.
DEFAULT_RATE_HZ = 100e3
#: The most samples one sampled run may take (about 10 us each).
MAX_SAMPLES = 100_000_000

PLANT_DOPRI = None  # bound by specialise to the open-loop plant's DP5(4)


def _hw_loop_template(x0, xc, p_plant, p_ctrl, road, bps, n, every, sub, ts, rtol, atol,
                      xlim, xclim, P, hw, kf, seed, n_sig, n_work, pvh, p_pred, law_c,
                      signals_c, step_c, measured, h_ctrl, stop=None):
    """The ECU loop (docs/hardware.md, "The loop"), n samples of period ts. At each sample
    t_k: read the sensors of the true plant, estimate, compute and step the controller,
    limit and convert the current, delay it, then integrate the plant over [t_k, t_k+1]
    with the applied current held (zero-order hold). Records the states and outputs every
    ``every`` samples and at the end, or, with ``sub`` > 1 (then every = 1), ``sub`` times
    per sample (between samples the controller's view is held); returns (states, outputs,
    applied u per sample,
    commanded u per sample, status, samples done, t, plant state, plant steps). With the
    delay predictor on, the estimate is predicted over the delay on the design plant
    ``p_pred`` before the law reads it. The controller comes as arguments, C callbacks of
    its law, signals and sample step (:func:`controller_callbacks`), its measured mask and
    the largest sub-step of its own states ``h_ctrl`` (:func:`controller_substep`): the loop
    is compiled once for every law. ``stop`` (optional,
    :mod:`suspensionlab.numerics.interrupt`): set non-zero by another thread, the loop returns
    status INTERRUPTED at the next of every 1024 samples."""
    n_xc = xc.shape[0]
    n_rec = (n // every) * sub + 1
    rec = np.empty((n_rec, N_PLANT + n_xc))
    out = np.empty((n_rec, N_BASE_OUT + n_sig + N_HW_OUT))
    u_all = np.empty(n)
    ucmd_all = np.empty(n)
    x = x0.copy()
    dx = np.zeros(N_PLANT)
    m = np.zeros(4)
    y = np.empty(8)
    yc = np.empty(8)
    z = np.zeros(N_EST)
    dxc = np.zeros(n_xc)
    wk = np.empty(max(1, n_work))
    k2 = np.empty(n_xc)
    k3 = np.empty(n_xc)
    k4 = np.empty(n_xc)
    xt = np.empty(n_xc)
    t_seg = np.empty(sub + 1)
    d = int(hw[H_DELAY])
    buf = np.zeros(d + 1)
    av_hat = 0.0
    u_app = 0.0
    steps = 0
    i_bp = 0
    k_out = 0
    # the road preview: a sensor ahead, read by a controller that declares it (PV_RATE)
    has_pv = pvh[0] > 0.5 and p_ctrl.shape[0] >= N_P_PV and p_ctrl[PV_RATE] > 0.0
    pbuf = np.zeros(PV_BUF)
    plast = np.zeros(2)
    if hw[H_SIGMA] + hw[H_SIGMA + 1] + hw[H_SIGMA + 2] + hw[H_SIGMA + 3] > 0.0 or (
            has_pv and pvh[2] + pvh[4] > 0.0):
        np.random.seed(seed)
    if has_pv:
        preview_start(ts, road, pvh, pbuf, plast)
    w, s, tx, tc = road
    for k in range(n + 1):
        t0 = k * ts
        xr, vr = road_eval(t0, t0, w, s, tx, tc)
        f_dt = tire_force(x[2], x[3], xr, vr, p_plant)
        plant_rhs(x, u_app, f_dt, p_plant, dx)
        read_sensors(x, dx, hw, m)
        f_act = estimate(x, xr, vr, m, z, av_hat, hw, kf, p_ctrl, y)
        if hw[H_PRED] > 0.5:
            predict_state(y, buf, k, d, ts, p_pred)
        for i in range(8):
            yc[i] = y[i] if measured[i] > 0.5 else np.nan
        if has_pv:
            preview_reading(k, ts, road, pvh, pbuf, plast)
            preview_give(k, ts, pvh, pbuf, plast, p_ctrl)
        recording = k % every == 0 or k == n
        if recording:
            for i in range(N_PLANT):  # element by element: see the integrators (engine)
                rec[k_out, i] = x[i]
            for i in range(n_xc):
                rec[k_out, N_PLANT + i] = xc[i]
            o = out[k_out]
            tire_outputs(x, xr, vr, f_dt, p_plant, o)
            o[6] = dx[1]
            law_c(t0, yc, xc, p_ctrl, dxc, wk)
            signals_c(t0, yc, xc, dxc, p_ctrl, wk, o[N_BASE_OUT:N_BASE_OUT + n_sig])
            for i in range(8):
                o[N_BASE_OUT + n_sig + 1 + i] = y[i]
        # at k = n the controller still acts (the record shows what the valve gets from
        # t_end on), but nothing is integrated any more
        u = step_c(t0, yc, xc, p_ctrl, ts, h_ctrl, dxc, wk, k2, k3, k4, xt)
        ok = math.isfinite(u)
        for i in range(n_xc):
            if not abs(xc[i]) <= xclim[i]:
                ok = False
        u_lim = min(max(u, -hw[H_UMAX]), hw[H_UMAX]) if ok else 0.0
        u_lim = quantise(u_lim, hw[H_DAC], hw[H_UMAX])
        buf[k % (d + 1)] = u_lim
        u_app = buf[(k - d) % (d + 1)] if k >= d else 0.0
        if recording:
            out[k_out, 7] = u_app
            out[k_out, N_BASE_OUT + n_sig] = u
            k_out += 1
        if k == n:
            break
        ucmd_all[k] = u
        u_all[k] = u_app
        if not ok:
            return rec[:k_out], out[:k_out], u_all[:k + 1], ucmd_all[:k + 1], 1, k, t0, x, steps
        if stop is not None and (k & 1023) == 0 and stop[0] != 0:
            stop[0] = 2
            return (rec[:k_out], out[:k_out], u_all[:k + 1], ucmd_all[:k + 1], INTERRUPTED, k,
                    t0, x, steps)
        if hw[H_KALMAN] > 0.5:
            kalman_predict(z, f_act, kf)
            av_hat = valve_model(av_hat, u_app, kf)
        p_plant[U_EXT] = u_app
        for jj in range(sub):
            t_seg[jj] = t0 + jj * (ts / sub)
        t_seg[sub] = (k + 1) * ts
        while i_bp < bps.shape[0] and bps[i_bp] <= t0:
            i_bp += 1
        j = i_bp
        while j < bps.shape[0] and bps[j] < t_seg[sub]:
            j += 1
        X, status, tf, xf, st = PLANT_DOPRI(x, p_plant, road, t_seg, bps[i_bp:j], rtol, atol,
                                            xlim, ts, 1e-14, 10**6, P, 1)
        steps += st[0]
        if status != OK:
            return rec[:k_out], out[:k_out], u_all[:k + 1], ucmd_all[:k + 1], 1, k, tf, xf, steps
        k_sample = k_out - 1
        for jj in range(1, sub):  # records between samples: the plant moves, the ECU waits
            tj = t_seg[jj]
            for i in range(N_PLANT):
                rec[k_out, i] = X[jj, i]
            for i in range(n_xc):
                rec[k_out, N_PLANT + i] = xc[i]
            o = out[k_out]
            for i in range(out.shape[1]):
                o[i] = out[k_sample, i]
            xr, vr = road_eval(tj, tj, w, s, tx, tc)
            f_dt = tire_force(X[jj, 2], X[jj, 3], xr, vr, p_plant)
            plant_rhs(X[jj], u_app, f_dt, p_plant, dx)
            tire_outputs(X[jj], xr, vr, f_dt, p_plant, o)
            o[6] = dx[1]
            o[7] = u_app
            k_out += 1
        for i in range(N_PLANT):
            x[i] = X[sub, i]
    return rec[:k_out], out[:k_out], u_all, ucmd_all, 0, n, n * ts, x, steps


_CTRL_STEPS: dict[object, object] = {}


def _bindings(law) -> dict:
    return dict(LAW=law.law, SIGNALS=law.signals, PROJECT=law.project, MEASURED=law.mask)


def controller_stepper(law):
    """``step(t, y, xc, p, ts, h_max, dxc, wk, k2, k3, k4, xt) -> u``: one sample of a controller
    law (:func:`_ctrl_step_template`), compiled and cached per law (a law registered again
    under the same name gets its own).

    Parameters
    ----------
    law : Law
        The controller law (:class:`suspensionlab.controllers.Law`).
    """
    if law not in _CTRL_STEPS:  # keyed by the law: one registered again gets its own
        _CTRL_STEPS[law] = specialise(_ctrl_step_template, f"ctrl_step_{law.name}",
                                           **_bindings(law))
    return _CTRL_STEPS[law]


def _law_template(t, y, xc, p, dxc, wk):
    """The bound law, as a C callback (:func:`controller_callbacks`)."""
    return LAW(t, y, xc, p, dxc, wk)


def _signals_template(t, y, xc, dxc, p, wk, out):
    """The bound law's signals, as a C callback; returns 0 (:func:`controller_callbacks`)."""
    SIGNALS(t, y, xc, dxc, p, wk, out)
    return 0.0


_V = _nbt.float64[::1]
_F = _nbt.float64
#: The C signatures of a law, its signals and its sample step in the ECU loop (every array a
#: contiguous float64 vector; the law's current, mA, a float64).
LAW_SIGNATURE = _F(_F, _V, _V, _V, _V, _V)
SIGNALS_SIGNATURE = _F(_F, _V, _V, _V, _V, _V, _V)
STEP_SIGNATURE = _F(_F, _V, _V, _V, _F, _F, _V, _V, _V, _V, _V, _V)
_CALLBACKS: dict[object, tuple] = {}


def controller_callbacks(law) -> tuple:
    """(law, signals, sample step) of a controller law as C callbacks (first-class functions
    of :data:`LAW_SIGNATURE`, :data:`SIGNALS_SIGNATURE`, :data:`STEP_SIGNATURE`), compiled
    and cached per law: the ECU loop takes them as arguments, so that it is compiled once
    for every law (its law-specific part is these three; docs/numerics.md, "Cold start").

    Parameters
    ----------
    law : Law
        The controller law (:class:`suspensionlab.controllers.Law`).

    Returns
    -------
    tuple of numba CFunc
        The law, signals and sample-step callbacks.
    """
    if law not in _CALLBACKS:  # keyed by the law: one registered again gets its own
        b = _bindings(law)
        _CALLBACKS[law] = (
            specialise_cfunc(_law_template, f"law_c_{law.name}", LAW_SIGNATURE, LAW=b["LAW"]),
            specialise_cfunc(_signals_template, f"signals_c_{law.name}", SIGNALS_SIGNATURE,
                             SIGNALS=b["SIGNALS"]),
            specialise_cfunc(_ctrl_step_template, f"ctrl_step_c_{law.name}", STEP_SIGNATURE,
                             **b))
    return _CALLBACKS[law]


#: The ECU loop (:func:`_hw_loop_template`), one compiled kernel for every controller law.
_HW_LOOP = specialise(_hw_loop_template, "hw_loop", PLANT_DOPRI=OPEN_LOOP.dopri5)


controller_step = specialise(
    _nac_step_template, "nac_step",
    CTRL_STEP=specialise(_ctrl_step_template, "ctrl_step_nac", LAW=cnac.law,
                         PROJECT=cnac.project))
controller_step.__doc__ = """One NAC sample: u (mA) from the measurements and the controller
state xc, then xc advanced by dt with both held. xc is updated in place; returns u."""


def _measurement(name: str, v) -> float:
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
        raise TypeError(f"measurement {name} must be a number (got {type(v).__name__} "
                        f"{str(v)[:40]!r})")
    return float(v)


class DiscreteNAC:
    """The NAC (or, with ``filtered=False``, the ANNC) as a discrete-time controller.

    Parameters
    ----------
    params : Params, dict of overrides or path to a TOML file, optional
        The controller's parameters (default: the calibrated defaults).
    filtered : bool
        True: the NAC (with the nonlinear filter, docs/model.md section 4); False: the ANNC.
    """

    def __init__(self, params: Params | dict | None = None, filtered: bool = True):
        if not isinstance(filtered, (bool, np.bool_)):
            raise TypeError(f"filtered must be True (NAC) or False (ANNC) (got {filtered!r})")
        self.params = resolve_params(params)
        self.filtered = bool(filtered)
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

        Parameters
        ----------
        measurements : mapping of str to float, or array of 8 floats
            xs, vs (m, m/s), xu, vu (m, m/s), PL (Pa), Av (m^2), xr, vr (m, m/s), by name or in
            that order.
        dt : float
            The sample period, s, in (0, 1].
        """
        dt = check_real("dt", dt, "s")
        if dt > 1.0:
            raise ValueError(f"dt must be at most 1 s, one sample of a controller (got {dt:g})")
        if isinstance(measurements, Mapping):
            missing = [m for m in MEASUREMENTS if m not in measurements]
            if missing:
                raise ValueError(f"measurements missing: {', '.join(missing)}")
            meas = np.array([_measurement(m, measurements[m]) for m in MEASUREMENTS])
        else:
            arr = np.asarray(measurements)
            if arr.shape != (8,) or arr.dtype.kind not in "iuf":
                raise ValueError("measurements must be 8 numbers: " + ", ".join(MEASUREMENTS))
            meas = arr.astype(float)
        if not np.all(np.isfinite(meas)):
            raise ValueError("measurements must be finite")
        return float(controller_step(self.state, meas, self._p, dt))


_UNSET = object()
#: With a rated valve, a current that keeps oscillating after the road by more than this
#: share of the rating (r.m.s.) is a limit cycle; the 1 mA floor of
#: :data:`suspensionlab.scoring.metrics.LIMIT_CYCLE_THRESHOLD_MA` is 27 % of a 3.73 mA rating.
LIMIT_CYCLE_SHARE_OF_RATING = 0.05


def limit_cycle_threshold_mA(u_max_mA: float | None) -> float:
    """The r.m.s. current (mA) above which a sampled run's current limit-cycles: 5 % of the
    rating, at most the unrated 1 mA.

    Parameters
    ----------
    u_max_mA : float or None
        The valve's current rating, mA (None: unrated).
    """

    if u_max_mA is None:
        return LIMIT_CYCLE_THRESHOLD_MA
    return min(LIMIT_CYCLE_THRESHOLD_MA, LIMIT_CYCLE_SHARE_OF_RATING * float(u_max_mA))


def check_design_rate(name: str, p_ctrl: np.ndarray, rate_hz: float) -> None:
    """Refuse a sampled-data design (the preview LQR, the MPCs: docs/predictive.md) run at
    another rate than the one it was discretised for.

    Parameters
    ----------
    name : str
        The controller's name (for the message).
    p_ctrl : ndarray
        Its packed parameter vector (the design rate at ``layout.PV_RATE``; 0: a continuous
        design, which runs at any rate).
    rate_hz : float
        The loop's rate, Hz.

    Raises
    ------
    ValueError
        The rates differ.
    """
    if p_ctrl.shape[0] >= N_P_PV and p_ctrl[PV_RATE] > 0.0 and abs(
            p_ctrl[PV_RATE] - rate_hz) > 1e-9 * rate_hz:
        raise ValueError(f"{name} is designed for a {p_ctrl[PV_RATE]:g} Hz ECU and the "
                         f"loop runs at rate_hz = {rate_hz:g} Hz: set its design rate gain "
                         f"to {rate_hz:g} (docs/predictive.md)")


def design_at_rate(system: str, params: Params, rate_hz: float) -> Params:
    """The design parameters of ``system`` at an ECU rate: a controller designed in discrete
    time (a gain named ``*_rate_hz``, as ``mpc_rate_hz``) is designed at ``rate_hz``, so that
    :func:`check_design_rate` lets it run; any other controller (and passive) is unchanged.

    Parameters
    ----------
    system : str
        The system ("passive" or a controller name).
    params : Params
        Its design parameters.
    rate_hz : float
        The ECU's rate, Hz.
    """
    sysm = get_system(system)
    if not sysm.is_controller:
        return params
    gains = sysm.controller.gains
    rates = [g for g in (gains.names() if gains is not None else ()) if g.endswith("_rate_hz")]
    if not rates:
        return params
    return params.replace(**{f"{sysm.name}.{g}": float(rate_hz) for g in rates})


def resolve_hardware(hardware, prm: Params, **keywords) -> Hardware:
    """The Hardware of a run: the profile or object given, with the keywords that are not
    None applied over it.

    Parameters
    ----------
    hardware : Hardware, str, dict or None
        A :class:`~suspensionlab.hardware.Hardware`, a profile name, a dict of its fields, or
        None (the defaults).
    prm : Params
        The parameters of the run (a profile may depend on them).
    **keywords
        Hardware fields to change; those left unset keep the value of ``hardware``.
    """
    if hardware is None:
        hw = Hardware()
    elif isinstance(hardware, Hardware):
        hw = hardware
    elif isinstance(hardware, str):
        hw = Hardware.profile(hardware, prm)
    elif isinstance(hardware, Mapping):
        hw = Hardware(**hardware)
    else:
        raise TypeError(f"hardware must be a Hardware, a profile name or a dict of its fields "
                        f"(got {type(hardware).__name__})")
    changes = {k: v for k, v in keywords.items() if v is not _UNSET}
    # validated again: a model_copy(update=...) of a Hardware is not
    return Hardware(**{**hw.model_dump(), **changes})


def simulate_sampled(system: str = "nac", case: int | None = None, road: Road | None = None,
                     t_end: float = 3.0, sample_period: float | None = None,
                     params: Params | dict | None = None, filtered: bool | None = None,
                     rtol: float = 1e-7, dt_out: float | None = None, *,
                     rate_hz=_UNSET, delay_samples=_UNSET, u_max_mA=_UNSET, noise=_UNSET,
                     adc_bits=_UNSET, dac_bits=_UNSET, estimator=_UNSET, predictor=_UNSET,
                     preview_m=_UNSET, preview_noise=_UNSET,
                     hardware: Hardware | str | Mapping | None = None, seed: int = 0,
                     plant_params: Params | dict | None = None) -> Result:
    """The plant under a controller closed the way an ECU would (docs/hardware.md).

    At each sample t_k the ECU reads its sensors (travel, body and wheel accelerations,
    load pressure; noise and ADC), estimates the states it does not measure (Kalman filter,
    valve model) or, with the ideal estimator, reads the true state; the controller computes
    u and steps its own states over the period; the current is limited, converted by the
    DAC and, after ``delay_samples``, held on the valve until the next sample (zero-order
    hold) while the plant (eqs. 1-10) is integrated by DP5(4).

    Parameters
    ----------
    system : str
        Any controller of :data:`suspensionlab.controllers.CONTROLLERS` ("nac", "lqr",
        "skyhook", ...) or "passive" (no controller: the continuous passive run).
    case : int, optional
        Road Case 1-4 (with neither ``case`` nor ``road``, Case 1).
    road : Road, optional
        Any road of :mod:`suspensionlab.road` (not together with ``case``).
    t_end : float
        Final time, s; the run ends at the last output time at or before it, never after
        (a t_end shorter than one sample period is refused).
    sample_period : float, optional
        Deprecated: the sample period, s; use ``rate_hz`` (= 1 / sample_period).
    params : Params or dict of overrides, optional
        The parameters the controller is designed with (and, without ``plant_params``, the
        plant's).
    filtered : bool, optional
        Old spelling of the system: with ``system="nac"``, False gives the ANNC.
    rtol : float
        Relative tolerance of the plant's integration between samples.
    dt_out : float, optional
        Output grid spacing, s, a whole multiple or a whole fraction of the sample period
        (default: the largest multiple up to 1 ms; below 1 kHz, the fraction just under
        1 ms, so that ISO 2631 weighting, which needs 800 Hz, works on every rate). Between
        samples the plant moves and the controller's view is held.
    rate_hz, delay_samples, u_max_mA, noise, adc_bits, dac_bits, estimator, predictor
        The hardware options (:class:`suspensionlab.hardware.Hardware`, whose defaults are
        the ideal loop: 100 kHz, no delay, no limit, no noise, no quantisation, true state).
        Each one given overrides ``hardware``.
    preview_m, preview_noise
        The road preview sensor's distance (m) and reading noise (m, 1 s.d.); its rate,
        bias, dropouts and speed are the fields ``preview_*`` of ``hardware``
        (:mod:`suspensionlab.hardware.preview`). Only a controller that reads the preview
        (``lqr_preview``, ``mpc_preview``) uses it.
    hardware : Hardware, str or dict, optional
        A set of options: a :class:`~suspensionlab.hardware.Hardware`, a profile name
        ("ideal", "ecu-500Hz", "ecu-1kHz", "ecu-2kHz": :meth:`Hardware.ecu`) or a dict of
        its fields.
    seed : int
        Seed of the sensor and preview noise (the same seed gives the same run).
    plant_params : Params or dict of overrides, optional
        The true plant, when it differs from the design (a robustness study).

    Returns
    -------
    Result
        System "<system>_sampled" on the output grid, with the system's columns ("u" is the
        current the valve received) and :data:`HW_OUTPUTS`. ``res.limit_cycle`` holds the
        limit-cycle test (:func:`suspensionlab.scoring.metrics.detect_limit_cycle`) on the applied
        current at every sample; ``res.diagnostics`` has "hardware" (the options),
        "rate_hz", "u_peak_sampled_mA" and "u_cmd_peak_mA" (peaks over every sample).

    Raises
    ------
    TypeError, ValueError
        An argument of the wrong type or out of range (the message names it), or a run of
        more than ``MAX_SAMPLES`` samples.
    SimulationError
        The sampled loop diverged (the time and the plant state are in the message).

    Warns
    -----
    RuntimeWarning
        The valve current limit-cycles after the road input is over.
    DeprecationWarning
        ``sample_period`` was given.
    """
    from dataclasses import replace


    if isinstance(system, numbers.Number):
        raise TypeError(f"simulate_sampled: the first argument is the system name (\"nac\", "
                        f"\"lqr\", ...), not {system!r}; give the road as case={system!r}")
    sysm = get_system(system)
    if filtered is not None:
        if not isinstance(filtered, (bool, np.bool_)):
            raise TypeError(f"filtered must be True (NAC) or False (ANNC) (got {filtered!r})")
        if sysm.name not in ("nac", "annc"):
            raise ValueError(f"filtered applies to the NAC only (system {sysm.name!r})")
        sysm = get_system("nac" if filtered else "annc")
    if sample_period is not None:
        warnings.warn("simulate_sampled: sample_period is deprecated; give rate_hz "
                      "(= 1 / sample_period)", DeprecationWarning, stacklevel=2)
        if rate_hz is not _UNSET:
            raise ValueError("give rate_hz or the deprecated sample_period, not both")
        rate_hz = 1.0 / check_real("sample_period", sample_period, "s")
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, numbers.Integral) or not (
            0 <= seed < 2**32):
        raise ValueError(f"seed must be an integer in [0, 2**32) (got {seed!r})")
    prm = run_params(sysm, params)  # checked, with the values the controller fixes
    with running(sysm.name):
        plant_prm = prm if plant_params is None else resolve_params(plant_params)
    try:
        hw = resolve_hardware(hardware, prm, rate_hz=rate_hz, delay_samples=delay_samples,
                       u_max_mA=u_max_mA, noise=noise, adc_bits=adc_bits, dac_bits=dac_bits,
                       estimator=estimator, predictor=predictor, preview_m=preview_m,
                       preview_noise=preview_noise)
    except ValidationError as exc:
        kind = TypeError if exc.errors()[0]["type"].endswith("_type") else ValueError
        raise kind("simulate_sampled: " + _first_error(exc)) from None
    rate = float(hw.rate_hz)
    period = 1.0 / rate
    t_end, _, rtol, _, _ = check_numbers(t_end, min(1e-3, t_end) if dt_out is None
                                          else dt_out, rtol, 1.0)
    sub = 1
    if dt_out is None:  # the largest multiple of the period up to 1 ms, or 1 ms / an integer
        every = max(1, int(1e-3 / period * (1 + 1e-9)))
        if period > 1e-3 * (1 + 1e-9):
            sub = int(math.ceil(period / 1e-3 - 1e-9))
    else:
        ratio = check_real("dt_out", dt_out, "s") / period
        every = int(round(ratio))
        if ratio < 1:
            sub, every = int(round(1 / ratio)), 1
            if abs(1 / ratio - sub) > 1e-6 / ratio:
                raise ValueError(f"dt_out ({dt_out:g} s) must be a whole multiple or a whole "
                                 f"fraction of the sample period ({period:g} s = 1 / rate_hz)")
        elif abs(ratio - every) > 1e-6 * ratio:
            raise ValueError(f"dt_out ({dt_out:g} s) must be a whole multiple of the sample "
                             f"period ({period:g} s = 1 / rate_hz)")
    # the compiled loop divides by both (NumPy's error model would not catch a zero)
    assert every >= 1 and sub >= 1, (every, sub)
    if t_end < period * (1 - 1e-9):  # one sample would simulate a whole period past t_end
        raise ValueError(f"t_end ({t_end:g} s) is shorter than one sample period ({period:g} s "
                         f"= 1 / rate_hz, {rate:g} Hz): lengthen t_end or raise rate_hz")
    # the run ends at the last output sample at or before t_end (never beyond it)
    n_out = max(1, int(math.floor(t_end / (period * every) * (1 + 1e-9))))
    n = n_out * every
    if n > MAX_SAMPLES:
        raise ValueError(f"t_end x rate_hz = {t_end:g} s x {rate:g} Hz is {n:.3g} samples, "
                         f"more than the {MAX_SAMPLES:.0e} a sampled run may take: shorten "
                         "t_end or lower rate_hz")
    rd = resolve_road(case, road)
    hw_info = hw.model_dump()
    if not sysm.is_controller:  # nothing to sample: the passive suspension itself
        res = simulate_quarter("passive", road=rd, t_end=n * period, params=plant_prm,
                       dt_out=every * period / sub, rtol=rtol)
        # no controller, nothing sampled: the hardware options do not apply
        res.diagnostics.update(hardware=None, rate_hz=None, u_peak_sampled_mA=0.0,
                               u_cmd_peak_mA=0.0)
        return res
    road_checks(rd, plant_prm, t_end)  # warns where a unit was likely typed wrong
    law = sysm.controller.law
    out_sys = replace(sysm, output_names=sysm.output_names + HW_OUTPUTS)
    check_output_size(n * period, every * period / sub,
                      out_sys.n_states + len(out_sys.output_names))
    design = prm
    limit = hw.u_max_mA if hw.u_max_mA is not None else design.u_max_mA
    if limit is not None and hw.u_max_mA is None:
        hw = Hardware(**{**hw_info, "u_max_mA": limit})
    p_ctrl = sysm.pack(design)
    pvh = pack_preview(hw)
    check_design_rate(sysm.name, p_ctrl, rate)
    p_plant = pack(plant_prm.replace(u_max_mA=limit) if limit != plant_prm.u_max_mA
                   else plant_prm)
    kfd = (_est.design(design, hw) if hw.estimator == "kalman" else _est.no_filter(design, hw))
    hwv = pack_hardware(hw, hw.noise.sigmas(rate) if hw.noise is not None else (0.0,) * 4)
    x0 = sysm.initial_state(design)
    xc = np.ascontiguousarray(x0[N_PLANT:])
    atol, xlim = sysm.tolerances(plant_prm, rtol)
    ra = rd.arrays
    bps = rd.breakpoints(n * period)
    rec, Y, u_all, ucmd_all, status, k_done, tf, xf, steps = interrupt.call(
        _HW_LOOP, np.zeros(N_PLANT), xc, p_plant, p_ctrl, ra, bps, n, every, sub, period,
        rtol, np.ascontiguousarray(atol[:N_PLANT]), np.ascontiguousarray(xlim[:N_PLANT]),
        np.ascontiguousarray(xlim[N_PLANT:]), DP5_TABLEAU, hwv, kfd.packed(), int(seed),
        len(sysm.output_names) - N_BASE_OUT, max(1, law.n_work), pvh,
        pack(design.replace(u_max_mA=limit) if limit != design.u_max_mA else design),
        *controller_callbacks(law), np.ascontiguousarray(law.mask, dtype=np.float64),
        controller_substep(sysm.controller, design))
    if status == INTERRUPTED:
        raise SimulationInterrupted(f"{sysm.name} sampled at {rate:g} Hz on {rd.name}",
                                    float(tf), n * period,
                                    dict(zip(sysm.state_names[:N_PLANT], map(float, xf))))
    if status != OK:
        raise SimulationError(f"{sysm.name} sampled at {rate:g} Hz ({hw.describe()}) diverged",
                              float(tf), dict(zip(sysm.state_names[:N_PLANT],
                                                  map(float, xf))),
                              hint=("the law returned NaN or inf at the first sample: does it "
                                    "compute with a signal it does not declare in measures "
                                    "(those reach it as NaN)?" if float(tf) == 0.0 else
                                    "a loop designed in continuous time may need a faster "
                                    "rate or slower gains (docs/hardware.md)"))
    t_out = np.arange(n_out * sub + 1) * (period * every / sub)
    lc = detect_limit_cycle(np.arange(n) * period, u_all,
                            road_input_end(rd.breakpoints(np.inf)),
                            threshold_mA=limit_cycle_threshold_mA(limit))
    res = build_result(out_sys, rd, prm if plant_params is None else plant_prm, t_out, rec, Y,
                       SolverStats(f"zoh {period:g} s", "numba", int(steps), 0, 0),
                       diagnostics={"limit_cycle": lc, "rate_hz": rate, "hardware": hw_info,
                                    "u_peak_sampled_mA": float(np.max(np.abs(u_all))),
                                    "u_cmd_peak_mA": float(np.max(np.abs(ucmd_all))),
                                    "seed": int(seed)},
                       system_name=f"{sysm.name}_sampled")
    if plant_params is not None:
        res.diagnostics["design_params"] = design
    if lc.detected:
        advice = ("with the paper's gains the NAC needs about 80 kHz (docs/numerics.md)"
                  if sysm.name in ("nac", "annc") and design.b3_scale == 1.0 else
                  "a faster rate or slower gains may cure it (docs/hardware.md)")
        warnings.warn(f"simulate_sampled: {sysm.name} sampled at {rate:g} Hz limit-cycles: "
                      f"{lc.numbers()}; {advice}", RuntimeWarning, stacklevel=2)
    return res


def _first_error(exc) -> str:
    e = exc.errors()[0]
    loc = ".".join(str(x) for x in e["loc"]) or "hardware"
    return f"{loc}: {e['msg']} (got {e.get('input')!r})"
