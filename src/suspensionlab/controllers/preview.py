"""``lqr_preview``: the optimal discrete LQ preview controller (Tomizuka 1976; Hac 1992).

Design model: the LQR's (controllers/lqr.py, eqs. 1-10 linearised at rest), z = (xs - xu,
vs, xu - xr, vu, PL, Av), discretised exactly at the ECU's sample period T with a zero-order
hold on the current u and on the road velocity vr (exact for a road whose height is
piecewise linear between samples, which is what the preview buffer gives)::

    z_{k+1} = Ad z_k + Bd u_k + Ed w_k,      w_k = vr over [t_k, t_k+1)

Cost: the LQR's (Bryson's rule on body acceleration, travel, tire deflection and current)
sampled, J = sum_k T (z_k' Q z_k + R u_k^2), with this controller's own maxima (gains
``pv_*``). With the road known over the next n samples (the preview sensor, hardware option
``preview_m``) and taken at its zero mean beyond, the optimal law is (Tomizuka, ASME J. Dyn.
Syst. Meas. Control 98:309-315, 1976, for the discrete case; Hac, Vehicle System Dynamics
21:167-195, 1992, for suspensions)::

    u_k = -Kx z_k - sum_{j<n} Kw_j w_{k+j}
    Kx  = (R T + Bd' P Bd)^-1 Bd' P Ad                 (P: the LQR's discrete Riccati solution)
    Kw_j = (R T + Bd' P Bd)^-1 Bd' (Ad - Bd Kx)'^j P Ed

The feedback Kx is python-control's ``dlqr``; the preview gains do not depend on n (the
n-sample preview law is the first n terms of the infinite one), so one design serves every
``preview_m``. ``tests/test_predictive.py`` checks them against the Riccati solution of the
state augmented with the preview delay chain (w_k .. w_{k+n-1}, a shift register).
Without a preview sensor (n = 0) the law is the discrete LQR.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..model.gains import GainSet, gain, gain_values
from ..model.layout import N_P_PV, PV0, PV_MAX, PV_N, PV_RATE, pack
from ..model.params import ParameterError, Params
from ..numerics.jit import jit
from .base import Controller, Law
from .lqr import MEASURES, METHOD, linear_model
from .registry import register

NAME = "lqr_preview"
KX = N_P_PV  # 6 feedback gains, mA per SI unit of z
KW = KX + 6  # PV_MAX preview gains, mA per m/s
N_P_LQP = KW + PV_MAX


class LQPreviewGains(GainSet):
    """The maxima of Bryson's rule (as the LQR's ``lqr_*``, defaults: the ``lqr-1kHz``
    preset's) and the design rate."""

    pv_accel_max: float = gain(4.93, "m/s^2", 1e-3, 1e3,
                               "acceptable body acceleration (Bryson's rule)")
    pv_travel_max: float = gain(0.0356, "m", 1e-4, 1.0, "acceptable suspension travel")
    pv_tire_max: float = gain(0.0211, "m", 1e-5, 1.0, "acceptable dynamic tire deflection")
    pv_u_ref_mA: float = gain(1.89, "mA", 1e-3, 1e4, "acceptable valve current")
    pv_rate_hz: float = gain(1000.0, "Hz", 10.0, 1e5,
                             "the ECU rate the discrete design is made for (= rate_hz)")


def discretise(prm: Params, ts: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Ad, Bd, Ed): the LQR's design model over one sample with u and vr held (exact ZOH).

    Parameters
    ----------
    prm : Params
        The plant's parameters (:func:`suspensionlab.controllers.lqr.linear_model`).
    ts : float
        The sample period, s.

    Returns
    -------
    Ad : ndarray, shape (6, 6)
    Bd : ndarray, shape (6,)
        mA^-1 in the units of z.
    Ed : ndarray, shape (6,)
        Per m/s of vr.
    """
    A, B, E = linear_model(prm)
    M = np.zeros((8, 8))
    M[:6, :6] = A
    M[:6, 6] = B[:, 0]
    M[:6, 7] = E[:, 0]
    Md = sla.expm(M * ts)
    return Md[:6, :6], Md[:6, 6].copy(), Md[:6, 7].copy()


def sampled_weights(prm: Params, accel_max: float, travel_max: float, tire_max: float,
                    u_ref_mA: float, ts: float) -> tuple[np.ndarray, float]:
    """Q T and R T of the sampled cost (Bryson's rule, as controllers/lqr.py's weights).

    Parameters
    ----------
    prm : Params
        The plant's parameters.
    accel_max, travel_max, tire_max, u_ref_mA : float
        The maxima: m/s^2, m, m, mA.
    ts : float
        The sample period, s.

    Returns
    -------
    Qd : ndarray, shape (6, 6)
    Rd : float
    """
    A, _, _ = linear_model(prm)
    C = np.vstack([A[1], np.eye(6)[0], np.eye(6)[2]])  # a_s, ST, tire deflection
    Q = C.T @ np.diag([accel_max ** -2, travel_max ** -2, tire_max ** -2]) @ C
    return 0.5 * (Q + Q.T) * ts, ts / u_ref_mA ** 2


@dataclass(frozen=True)
class PreviewDesign:
    """A discrete LQ preview design (module docstring).

    Attributes
    ----------
    ts : float
        Sample period, s.
    Ad, Bd, Ed : ndarray
        The discrete model (:func:`discretise`).
    Qd : ndarray, shape (6, 6)
    Rd : float
        The sampled cost's weights.
    P : ndarray, shape (6, 6)
        The discrete Riccati solution.
    Kx : ndarray, shape (6,)
        The feedback gains, mA per SI unit of z.
    Kw : ndarray, shape (n_preview,)
        The preview gains, mA per m/s of vr, j = 0 .. n_preview - 1.
    r_bar : float
        Rd + Bd' P Bd: the cost of one unit of current off the optimal law over one sample.
    """

    ts: float
    Ad: np.ndarray
    Bd: np.ndarray
    Ed: np.ndarray
    Qd: np.ndarray
    Rd: float
    P: np.ndarray
    Kx: np.ndarray
    Kw: np.ndarray
    r_bar: float


def preview_design(prm: Params, accel_max: float, travel_max: float, tire_max: float,
                   u_ref_mA: float, rate_hz: float, n_preview: int = PV_MAX,
                   who: str = NAME) -> PreviewDesign:
    """The LQ preview design by python-control's ``dlqr`` and the closed form of the preview
    gains (module docstring).

    Parameters
    ----------
    prm : Params
        The plant's parameters.
    accel_max, travel_max, tire_max, u_ref_mA : float
        The maxima of Bryson's rule: m/s^2, m, m, mA.
    rate_hz : float
        The ECU's sample rate, Hz.
    n_preview : int
        The number of preview gains.
    who : str
        The controller's name, for the error message.

    Returns
    -------
    PreviewDesign

    Raises
    ------
    ParameterError
        No Riccati solution for these parameters, or gains that are not finite.
    """
    import control

    ts = 1.0 / rate_hz
    Ad, Bd, Ed = discretise(prm, ts)
    Qd, Rd = sampled_weights(prm, accel_max, travel_max, tire_max, u_ref_mA, ts)
    try:
        K, P, _ = control.dlqr(Ad, Bd[:, None], Qd, np.array([[Rd]]), method=METHOD)
    except Exception as exc:  # noqa: BLE001 - a failed Riccati solve is one sentence
        raise ParameterError(f"{who}: no discrete LQ design for these parameters "
                             f"({type(exc).__name__}: {str(exc).splitlines()[0][:160]})"
                             ) from None
    Kx = np.asarray(K, dtype=float).ravel()
    P = np.asarray(P, dtype=float)
    r_bar = float(Rd + Bd @ P @ Bd)
    Acl = Ad - np.outer(Bd, Kx)
    Kw = np.empty(n_preview)
    g = P @ Ed  # (Acl')^j P Ed, j = 0, 1, ...
    for j in range(n_preview):
        Kw[j] = Bd @ g / r_bar
        g = Acl.T @ g
    if not (np.all(np.isfinite(Kx)) and np.all(np.isfinite(Kw))):
        raise ParameterError(f"{who}: the LQ preview design gave non-finite gains")
    return PreviewDesign(ts, Ad, Bd, Ed, Qd, Rd, P, Kx, Kw, r_bar)


@jit
def law(t, y, xc, p, dxc, wk):
    """u = -Kx z - sum_{j < n} Kw_j w_{k+j}, mA (module docstring).

    Parameters
    ----------
    t : float
        Time, s (unused).
    y : ndarray, shape (8,)
        The measurements xs, vs, xu, vu, PL, Av, xr, vr (SI); vr is not measured (NaN).
    xc : ndarray, shape (0,)
        The controller's states (none).
    p : ndarray
        The parameter vector: Kx at ``p[KX:KX + 6]``, the preview gains at
        ``p[KW:KW + PV_MAX]``, the previewed road velocities at ``p[PV0:PV0 + p[PV_N]]``.
    dxc : ndarray, shape (0,)
        Their derivatives (none to write).
    wk : ndarray
        Scratch (unused).

    Returns
    -------
    float
        The valve current u, mA.
    """
    u = -(p[KX] * (y[0] - y[2]) + p[KX + 1] * y[1] + p[KX + 2] * (y[2] - y[6])
          + p[KX + 3] * y[3] + p[KX + 4] * y[4] + p[KX + 5] * y[5])
    n = min(int(p[PV_N]), PV_MAX)
    for j in range(n):
        u -= p[KW + j] * p[PV0 + j]
    return u


@jit
def signals(t, y, xc, dxc, p, wk, out):
    """The preview's share of the current, mA (``u_preview``).

    Parameters
    ----------
    t : float
        Time, s.
    y : ndarray, shape (8,)
        The measurements.
    xc : ndarray, shape (0,)
        The controller's states (none).
    dxc : ndarray, shape (0,)
        Their derivatives (none).
    p : ndarray
        The parameter vector.
    wk : ndarray
        Scratch.
    out : ndarray, shape (1,)
        Written: u_preview, mA.
    """
    s = 0.0
    n = min(int(p[PV_N]), PV_MAX)
    for j in range(n):
        s -= p[KW + j] * p[PV0 + j]
    out[0] = s


def _no_state(prm) -> np.ndarray:
    """No controller states.

    Parameters
    ----------
    prm : Params
        The parameters (unused).
    """
    return np.zeros(0)


_DESIGNS: dict[Params, PreviewDesign] = {}


def design_of(prm: Params) -> PreviewDesign:
    """The design for ``prm`` with this controller's gains (cached per parameter set).

    Parameters
    ----------
    prm : Params
        The parameters of the run (the ``pv_*`` gains among them).
    """
    if prm not in _DESIGNS:
        if len(_DESIGNS) > 64:
            _DESIGNS.clear()
        g = gain_values(LQPreviewGains, NAME, prm.gains)
        _DESIGNS[prm] = preview_design(prm, g.pv_accel_max, g.pv_travel_max, g.pv_tire_max,
                                       g.pv_u_ref_mA, g.pv_rate_hz)
    return _DESIGNS[prm]


def parameter_pack(prm: Params) -> np.ndarray:
    """The plant's vector, the preview block (empty) and the gains Kx, Kw.

    Parameters
    ----------
    prm : Params
        The parameters (:func:`design_of`).

    Returns
    -------
    ndarray
        The parameter vector, of length ``N_P_LQP``.
    """
    d = design_of(prm)
    p = np.zeros(N_P_LQP)
    base = pack(prm)
    p[:base.size] = base
    p[PV_RATE] = 1.0 / d.ts
    p[KX:KX + 6] = d.Kx
    p[KW:KW + PV_MAX] = d.Kw
    return p


register(Controller(NAME, "LQ preview: the discrete LQR plus the optimal feedforward over "
                    "the previewed road (python-control)",
                    Law(NAME, MEASURES, law, signals, 0), (), ("u_preview",),
                    parameter_pack, _no_state, _no_state,
                    source="Tomizuka, ASME JDSMC 98:309-315, 1976; Hac, Vehicle System "
                    "Dynamics 21:167-195, 1992; design model: eqs. 1-10 linearised at rest",
                    tuning="Bryson's rule (pv_* gains, defaults: the lqr-1kHz preset's maxima)",
                    gains=LQPreviewGains), builtin=True)
