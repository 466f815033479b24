"""LQR full-state feedback on the electrohydraulic quarter car, designed with python-control.

Design model: eqs. 1-10 linearised at static equilibrium (PL = 0, Av = 0), with the state
z = (xs - xu, vs, xu - xr, vu, PL, Av) so that the road enters only through vr::

    d(xs - xu)/dt = vs - vu
    ms dvs/dt = -Ks (xs - xu) - (Cs + sigma_f) (vs - vu) + Ap PL
    d(xu - xr)/dt = vu - vr
    mu dvu/dt =  Ks (xs - xu) + (Cs + sigma_f) (vs - vu) - Ap PL - Kt (xu - xr) - Ct (vu - vr)
    Vt / (2 beta_e) dPL/dt = Kq Av - Ap (vs - vu) - Ctp PL,   Kq = Cd sqrt(Ps / rho)
    tau_v dAv/dt = -Av + Ku_nom u

The Coulomb and Stribeck friction (eq. 5) has no linearisation at zero velocity and is left
out (the viscous sigma_f stays). The cost, by Bryson's rule with stated maxima::

    J = int (a_s / a_max)^2 + (ST / st_max)^2 + ((xu - xr) / tire_max)^2 + (u / u_ref)^2 dt

with a_s = dvs/dt = C_a z, so Q = C^T diag(1/max^2) C and R = 1/u_ref^2. The law is
u = -K z (mA). Measured: all six plant states and xr (the tire deflection needs the road: an
idealisation that every LQR comparison in the literature makes).
"""

from __future__ import annotations

import math

import numpy as np

from ..model.layout import LIN_K, pack
from ..model.params import ParameterError, Params
from ..numerics.jit import jit
from .base import Controller, Law
from .registry import register

N_STATES = 0
N_WORK = 0
STATE_NAMES: tuple[str, ...] = ()
SIGNAL_NAMES: tuple[str, ...] = ()
MEASURES = ("xs", "vs", "xu", "vu", "PL", "Av", "xr")


def linear_model(prm) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, E) of the design model: dz/dt = A z + B u + E vr.

    Eqs. 1-10 linearised at rest (module doc), z = (xs - xu, vs, xu - xr, vu, PL, Av) in
    m, m/s, m, m/s, Pa, m^2; u in mA; vr in m/s.

    Parameters
    ----------
    prm : Params
        The plant's parameters (SI; the valve gain's nominal value is the mean of
        Ku_min..Ku_max, m^2/mA).

    Returns
    -------
    A : ndarray, shape (6, 6)
        The state matrix.
    B : ndarray, shape (6, 1)
        The input column of the valve current u (mA).
    E : ndarray, shape (6, 1)
        The input column of the road velocity vr (m/s).
    """
    ms, mu = prm.ms, prm.mu
    c = prm.Cs + prm.sigma_f
    kq = prm.Cd * math.sqrt(prm.Ps / prm.rho)
    h = 2.0 * prm.beta_e / prm.Vt
    ku = 0.5 * (prm.Ku_min + prm.Ku_max)
    A = np.array([
        [0.0, 1.0, 0.0, -1.0, 0.0, 0.0],
        [-prm.Ks / ms, -c / ms, 0.0, c / ms, prm.Ap / ms, 0.0],
        [0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
        [prm.Ks / mu, c / mu, -prm.Kt / mu, -(c + prm.Ct) / mu, -prm.Ap / mu, 0.0],
        [0.0, -h * prm.Ap, 0.0, h * prm.Ap, -h * prm.Ctp, h * kq],
        [0.0, 0.0, 0.0, 0.0, 0.0, -1.0 / prm.tau_v],
    ])
    B = np.array([[0.0], [0.0], [0.0], [0.0], [0.0], [ku / prm.tau_v]])
    E = np.array([[0.0], [0.0], [-1.0], [prm.Ct / mu], [0.0], [0.0]])
    return A, B, E


def weights(prm) -> tuple[np.ndarray, np.ndarray]:
    """Q and R of the cost (Bryson's rule with the maxima lqr_* of the parameters).

    Parameters
    ----------
    prm : Params
        The parameters: the plant's and the maxima ``lqr_accel_max`` (m/s^2),
        ``lqr_travel_max`` (m), ``lqr_tire_max`` (m) and ``lqr_u_ref_mA`` (mA).

    Returns
    -------
    Q : ndarray, shape (6, 6)
        The state weight C^T diag(1 / max^2) C of body acceleration, travel and tire
        deflection.
    R : ndarray, shape (1, 1)
        The input weight 1 / u_ref^2, 1/mA^2.
    """
    A, _, _ = linear_model(prm)
    C = np.vstack([A[1], np.eye(6)[0], np.eye(6)[2]])  # a_s, ST, tire deflection
    Q = C.T @ np.diag([prm.lqr_accel_max ** -2, prm.lqr_travel_max ** -2,
                       prm.lqr_tire_max ** -2]) @ C
    R = np.array([[prm.lqr_u_ref_mA ** -2]])
    return Q, R


METHOD = "scipy"
"""python-control's Riccati solver for the LQR: always SciPy's (never slycot's), so that a
result does not depend on what else is installed."""


def design(prm) -> np.ndarray:
    """The LQR gain K (1 x 6, mA per SI unit of z) by python-control's ``lqr``.

    Parameters
    ----------
    prm : Params
        The parameters (the plant's and the ``lqr_*`` maxima, see :func:`weights`).

    Returns
    -------
    ndarray, shape (6,)
        K of the law u = -K z, z = (xs - xu, vs, xu - xr, vu, PL, Av).

    Raises
    ------
    ParameterError
        The Riccati equation has no solution for these parameters, or its gains are not
        finite.
    """
    import control


    A, B, _ = linear_model(prm)
    Q, R = weights(prm)
    Q = 0.5 * (Q + Q.T)  # symmetric to the last bit (python-control checks it exactly)
    try:
        # SciPy's solver, whether or not slycot is installed: python-control would pick
        # SLICOT's SB02MD when it is, and the gains then differ in the 4th digit (issue 20)
        K, _, _ = control.lqr(A, B, Q, R, method=METHOD)
    except Exception as exc:  # noqa: BLE001 - a failed Riccati solve is one sentence
        raise ParameterError(f"lqr: no LQR design for these parameters ({type(exc).__name__}: "
                             f"{str(exc).splitlines()[0][:160]}); check the lqr_* maxima "
                             "and the plant parameters") from None
    K = np.asarray(K, dtype=float).ravel()
    if not np.all(np.isfinite(K)):
        raise ParameterError("lqr: the LQR design gave non-finite gains for these parameters")
    return K


@jit
def law(t, y, xc, p, dxc, wk):
    """u = -K z, z = (xs - xu, vs, xu - xr, vu, PL, Av), mA.

    Parameters
    ----------
    t : float
        Time, s (unused).
    y : ndarray, shape (8,)
        The measurements xs, vs, xu, vu, PL, Av, xr, vr (SI); vr is not measured (NaN).
    xc : ndarray, shape (0,)
        The controller's states (none).
    p : ndarray
        The parameter vector (:func:`parameter_pack`): K at ``p[LIN_K:LIN_K + 6]``.
    dxc : ndarray, shape (0,)
        Their derivatives (none to write).
    wk : ndarray
        Scratch (unused).

    Returns
    -------
    float
        The valve current u, mA.
    """
    return -(p[LIN_K] * (y[0] - y[2]) + p[LIN_K + 1] * y[1] + p[LIN_K + 2] * (y[2] - y[6])
             + p[LIN_K + 3] * y[3] + p[LIN_K + 4] * y[4] + p[LIN_K + 5] * y[5])


@jit
def signals(t, y, xc, dxc, p, wk, out):
    """The LQR has no signals of its own: writes nothing.

    Parameters
    ----------
    t : float
        Time, s.
    y : ndarray, shape (8,)
        The measurements xs, vs, xu, vu, PL, Av, xr, vr (SI).
    xc : ndarray, shape (0,)
        The controller's states (none).
    dxc : ndarray, shape (0,)
        Their derivatives (none).
    p : ndarray
        The parameter vector.
    wk : ndarray
        Scratch.
    out : ndarray, shape (0,)
        The controller's signals (none).
    """
    return None


def initial_state(prm) -> np.ndarray:
    """The controller's states at rest: it has none.

    Parameters
    ----------
    prm : Params
        The parameters (unused).

    Returns
    -------
    ndarray, shape (0,)
        An empty state.
    """
    return np.zeros(0)


def state_scale(prm) -> np.ndarray:
    """Typical magnitudes of the controller's states: it has none.

    Parameters
    ----------
    prm : Params
        The parameters (unused).

    Returns
    -------
    ndarray, shape (0,)
        An empty scale.
    """
    return np.zeros(0)


# --- registration ----------------------------------------------------------------------------

_DESIGNS: dict[Params, np.ndarray] = {}


def parameter_pack(prm: Params) -> np.ndarray:
    """The plant's vector with the LQR gain K of ``prm`` (designed once per parameter set).

    Parameters
    ----------
    prm : Params
        The parameters (:func:`design`).

    Returns
    -------
    ndarray
        The parameter vector (:func:`suspensionlab.model.layout.pack`) with K at
        ``p[LIN_K:LIN_K + 6]``.

    Raises
    ------
    ParameterError
        No LQR design for these parameters (:func:`design`).
    """
    p = pack(prm)
    if prm not in _DESIGNS:
        if len(_DESIGNS) > 256:
            _DESIGNS.clear()
        _DESIGNS[prm] = design(prm)
    p[LIN_K:LIN_K + 6] = _DESIGNS[prm]
    return p


register(Controller("lqr", "LQR full-state feedback on the linearised electrohydraulic plant "
                    "(python-control)", Law("lqr", MEASURES, law, signals, N_WORK), STATE_NAMES,
                    SIGNAL_NAMES, parameter_pack, initial_state, state_scale,
                    source="Hrovat, Automatica 33(10):1781-1817, 1997 (LQR active suspension "
                    "survey); design model: eqs. 1-10 linearised at rest",
                    tuning="Bryson's rule on body acceleration, travel, tire deflection and "
                    "current (lqr_* params)"), builtin=True)
