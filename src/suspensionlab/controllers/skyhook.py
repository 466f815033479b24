"""Skyhook, groundhook and hybrid force references, realised through the electrohydraulic
actuator by an inner Lyapunov force-tracking loop on the load pressure PL.

Force reference on the sprung mass (Karnopp, Crosby, Harwood 1974 skyhook; Valasek et al.
1997 groundhook; hybrid = both terms)::

    F_ref = -c_sky vs + c_gnd vu                                            (N)

Inner loop, after Alleyne and Hedrick, "Nonlinear adaptive control of active suspensions",
IEEE Trans. Control Systems Technology 3(1):94-101, 1995: with the pressure error
e_P = PL - F_ref / Ap and V = e_P^2 / 2, the flow that gives dV/dt = -2 k_p V follows from the
pressure equation (9) (dF_ref/dt neglected, as Alleyne and Hedrick do: it needs the body
acceleration)::

    Q_d = Ap (vs - vu) + Ctp PL - Vt / (2 beta_e) k_p e_P                    (m^3/s)

the spool area from the orifice (9) inverted, with the pressure drop across the metering
edge floored at 1 % of Ps so that the inverse stays finite at saturation::

    Av_d = Q_d / (Cd sqrt(max(Ps - sgn(Q_d) PL, 0.01 Ps) / rho))          (m^2)

and the current from the first-order valve (10), which drives the spool-area error to zero at
the rate 1/tau_v + k_a with the nominal valve gain Ku_nom = (Ku_min + Ku_max) / 2::

    u = (Av_d + k_a tau_v (Av_d - Av)) / Ku_nom                            (mA)

Measured: vs, vu (integrated accelerometers), PL (pressure transducers), Av (spool LVDT);
vs - vu enters the flow compensation. No controller states.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.layout import (
    AP,
    BETA_E,
    C_GND,
    C_SKY,
    CD,
    CTP,
    K_A,
    K_P,
    KU_NOM,
    PS,
    RHO,
    TAU_V,
    VT,
    pack,
)
from ..model.params import Params
from ..numerics.jit import jit
from .base import Controller, Law
from .registry import register

N_STATES = 0
N_WORK = 0
STATE_NAMES: tuple[str, ...] = ()
SIGNAL_NAMES = ("F_ref", "F_act")
MEASURES = ("vs", "vu", "PL", "Av")


@jit
def force_reference(vs, vu, p):
    """F_ref = -c_sky vs + c_gnd vu, N (the force reference on the sprung mass).

    Parameters
    ----------
    vs : float
        Sprung-mass (body) velocity, m/s.
    vu : float
        Unsprung-mass (wheel) velocity, m/s.
    p : ndarray
        The parameter vector (:func:`parameter_pack`: the plant's entries and the gains
        c_sky, c_gnd, k_p, k_a, Ku_nom).

    Returns
    -------
    float
        F_ref, N.
    """
    return -p[C_SKY] * vs + p[C_GND] * vu


@jit
def track_force(f_ref, vs, vu, pl, av, p):
    """Valve current (mA) that makes Ap PL track f_ref (Alleyne-Hedrick, see module doc).

    The desired flow from the pressure equation (9), the spool area from the orifice (9)
    inverted, the current from the valve (10).

    Parameters
    ----------
    f_ref : float
        The force reference, N.
    vs : float
        Body velocity, m/s.
    vu : float
        Wheel velocity, m/s.
    pl : float
        Load pressure PL, Pa.
    av : float
        Spool area Av, m^2.
    p : ndarray
        The parameter vector (:func:`parameter_pack`: the plant's entries and the gains
        c_sky, c_gnd, k_p, k_a, Ku_nom).

    Returns
    -------
    float
        The valve current u, mA.
    """
    e_p = pl - f_ref / p[AP]
    q_d = p[AP] * (vs - vu) + p[CTP] * pl - p[VT] / (2.0 * p[BETA_E]) * p[K_P] * e_p
    s = 1.0 if q_d >= 0.0 else -1.0
    dp = max(p[PS] - s * pl, 0.01 * p[PS])
    av_d = q_d / (p[CD] * math.sqrt(dp / p[RHO]))
    return (av_d + p[K_A] * p[TAU_V] * (av_d - av)) / p[KU_NOM]


@jit
def law(t, y, xc, p, dxc, wk):
    """u (mA): the force reference tracked through PL.

    Parameters
    ----------
    t : float
        Time, s (unused).
    y : ndarray, shape (8,)
        The measurements xs, vs, xu, vu, PL, Av, xr, vr (SI); vs, vu, PL, Av are read, the
        others are NaN.
    xc : ndarray, shape (0,)
        The controller's states (none).
    p : ndarray
        The parameter vector (:func:`parameter_pack`: the plant's entries and the gains
        c_sky, c_gnd, k_p, k_a, Ku_nom).
    dxc : ndarray, shape (0,)
        Their derivatives (none to write).
    wk : ndarray
        Scratch (unused).

    Returns
    -------
    float
        The valve current u, mA.
    """
    return track_force(force_reference(y[1], y[3], p), y[1], y[3], y[4], y[5], p)


@jit
def signals(t, y, xc, dxc, p, wk, out):
    """F_ref and the actuator's pressure force Ap PL, N.

    Parameters
    ----------
    t : float
        Time, s (unused).
    y : ndarray, shape (8,)
        The measurements xs, vs, xu, vu, PL, Av, xr, vr (SI); vs, vu, PL, Av are read, the
        others are NaN.
    xc : ndarray, shape (0,)
        The controller's states (none).
    dxc : ndarray, shape (0,)
        Their derivatives (none).
    p : ndarray
        The parameter vector (:func:`parameter_pack`: the plant's entries and the gains
        c_sky, c_gnd, k_p, k_a, Ku_nom).
    wk : ndarray
        Scratch (unused).
    out : ndarray, shape (2,)
        Written: F_ref and Ap PL, N.
    """
    out[0] = force_reference(y[1], y[3], p)
    out[1] = p[AP] * y[4]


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


# --- registration: skyhook, groundhook, hybrid -----------------------------------------------

SOURCE = ("Karnopp, Crosby, Harwood, J. Eng. Ind. 96(2):619-626, 1974 (skyhook); Valasek et "
          "al., Vehicle System Dynamics 28 suppl., 1997 (groundhook); force tracking after "
          "Alleyne and Hedrick, IEEE TCST 3(1):94-101, 1995")
TUNING = ("c_sky, c_gnd: fractions of the body and wheel modes' critical damping; k_p, k_a: the "
          "inner loops an order faster than the body mode (params)")
LAW = Law("skyhook", MEASURES, law, signals, N_WORK)


def parameter_pack(prm: Params) -> np.ndarray:
    """The plant's vector with the skyhook gains (Params fields c_sky, c_gnd, k_p, k_a).

    Parameters
    ----------
    prm : Params
        The parameters: c_sky, c_gnd (N s/m), k_p (1/s), k_a (1/s) and the valve-gain range
        Ku_min..Ku_max, whose mean is the nominal gain Ku_nom.

    Returns
    -------
    ndarray
        The parameter vector (:func:`suspensionlab.model.layout.pack`) with those entries.
    """
    p = pack(prm)
    p[C_SKY], p[C_GND], p[K_P], p[K_A] = prm.c_sky, prm.c_gnd, prm.k_p, prm.k_a
    p[KU_NOM] = 0.5 * (prm.Ku_min + prm.Ku_max)
    return p


def _family(name: str, description: str, fixed: dict) -> None:
    register(Controller(name, description, LAW, STATE_NAMES, SIGNAL_NAMES, parameter_pack,
                        initial_state, state_scale, source=SOURCE, tuning=TUNING, fixed=fixed),
             builtin=True)


_family("skyhook", "skyhook damper -c_sky vs realised through PL (Alleyne-Hedrick force "
        "tracking)", {"c_gnd": 0.0})
_family("groundhook", "groundhook damper +c_gnd vu realised through PL", {"c_sky": 0.0})
_family("hybrid", "hybrid skyhook-groundhook -c_sky vs + c_gnd vu realised through PL", {})
