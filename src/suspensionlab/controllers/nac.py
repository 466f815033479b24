"""The NAC (filtered) and the ANNC (unfiltered) as controllers: nonlinear filter + landing tire
+ adaptive RBF backstepping (paper section 3; docs/model.md sections 3-5).

Controller states (18): xf, XL (m) | W2 (5), W3 (5), W4 (5) | beta_hat. The filter flag of the
parameter vector selects NAC (1) or ANNC (0). The law measures the whole plant state and the
road (xr, vr): the landing tire needs the dynamic tire force F_Dt of eq. 4 (X9 = Rh / kappa_w,
eq. 14), and F_Dt needs the road.

The ablations of the arena are this law with some parameters fixed (see the registry):
no adaptation (Gamma_i = 0), no landing tire (kappa_Rh = 0), and the Lin-Kanellakopoulos
nonlinear-filter backstepping (filter only: kappa_Rh = 0, no networks, beta fixed).
"""

from __future__ import annotations

import numpy as np

from ..model.backstepping import control_law
from ..model.landing_tire import landing_rate, road_holding_ratio, x9
from ..model.layout import (
    BETA_MAX,
    BETA_MIN,
    CH,
    CV,
    FILTERED,
    GAMMA2,
    MU_BETA,
    N_NODES,
    SIGMA2,
    pack,
)
from ..model.params import Params
from ..model.plant import tire_force
from ..numerics.jit import jit
from .base import Controller, Law
from .registry import register

# controller-state indices (relative to the controller's own states)
XF, XL, W0, BETA_HAT = 0, 1, 2, 17
N_STATES = 18
N_WORK = 9 + N_NODES + 3 * N_NODES  # X, h(zeta), d log h / d X1..X3
STATE_NAMES = ("xf", "XL", *(f"W{i}_{j}" for i in (2, 3, 4) for j in range(1, 6)), "beta_hat")
SIGNAL_NAMES = ("X9", "vf", "rho_f", "z1", "z2", "z3", "z4", "alpha1", "alpha2", "alpha3",
                "W2_norm", "W3_norm", "W4_norm")
MEASURES = ("xs", "vs", "xu", "vu", "PL", "Av", "xr", "vr")


@jit(inline="always")
def scaled_state(y, xc, rh, p, X):
    """X1..X9 of eq. 18 from the measurements y, the controller state and Rh.

    X = (xs, vs, Ch PL, Cv Av, xf, xu, vu, XL, Rh / kappa_w) (eqs. 14, 18).

    Parameters
    ----------
    y : ndarray, shape (8,)
        The measurements xs, vs, xu, vu, PL, Av, xr, vr (m, m/s, m, m/s, Pa, m^2, m, m/s).
    xc : ndarray, shape (18,)
        The controller's states xf, XL (m), W2, W3, W4 (5 each), beta_hat.
    rh : float
        The signed road-holding ratio Rh = -F_Dt / W (eq. 11).
    p : ndarray
        The parameter vector (:mod:`suspensionlab.model.layout`).
    X : ndarray, shape (9,)
        Written: the scaled state X1..X9.
    """
    X[0] = y[0]
    X[1] = y[1]
    X[2] = p[CH] * y[4]
    X[3] = p[CV] * y[5]
    X[4] = xc[XF]
    X[5] = y[2]
    X[6] = y[3]
    X[7] = xc[XL]
    X[8] = x9(rh, p)


@jit(inline="always")
def clipped_beta(bh, p):
    """beta_hat inside its projection bounds [beta_min, beta_max] (eq. 50).

    Parameters
    ----------
    bh : float
        The estimate beta_hat of the input gain beta = Cv Ku / tau_v (eq. 20), 1/(mA s).
    p : ndarray
        The parameter vector (:mod:`suspensionlab.model.layout`).

    Returns
    -------
    float
        ``bh`` clipped to [beta_min, beta_max].
    """
    return min(max(bh, p[BETA_MIN]), p[BETA_MAX])


@jit
def project(xc, p):
    """beta_hat back inside its bounds after a discrete update (the law of eq. 50 is projected
    in continuous time; a sampled step can overshoot the bound by one step's worth).

    Parameters
    ----------
    xc : ndarray, shape (18,)
        The controller's states; ``xc[BETA_HAT]`` is clipped in place.
    p : ndarray
        The parameter vector (:mod:`suspensionlab.model.layout`).
    """
    xc[BETA_HAT] = clipped_beta(xc[BETA_HAT], p)


@jit(inline="always")
def controller_rates(xc, X, cl, h, p, dxc):
    """Rates of the controller's states: filter (15), landing tire (13), weight laws with
    sigma-modification (35, 49) and the projected beta_hat law (50).

    Parameters
    ----------
    xc : ndarray, shape (18,)
        The controller's states xf, XL (m), W2, W3, W4 (5 each), beta_hat.
    X : ndarray, shape (9,)
        The scaled state X1..X9 (eq. 18).
    cl : tuple of float
        The control-law tuple of :func:`~suspensionlab.model.backstepping.control_law`:
        u (mA), z1..z4, alpha1..alpha3, dalpha1_c..dalpha3_c, rho_f, dX5/dt.
    h : ndarray, shape (5,)
        The RBF basis h(zeta) (eq. 22).
    p : ndarray
        The parameter vector (:mod:`suspensionlab.model.layout`).
    dxc : ndarray, shape (18,)
        Written: d xc / dt.
    """
    u = cl[0]
    dxc[XF] = cl[12]
    dxc[XL] = landing_rate(xc[XL], X[8], p)
    for i in range(3):
        gam = p[GAMMA2 + i]
        sig = p[SIGMA2 + i]
        z = cl[2 + i]
        for j in range(N_NODES):
            k = W0 + i * N_NODES + j
            dxc[k] = gam * (z * h[j] - sig * xc[k])
    rate = p[MU_BETA] * cl[4] * u
    if (xc[BETA_HAT] >= p[BETA_MAX] and rate > 0.0) or (
            xc[BETA_HAT] <= p[BETA_MIN] and rate < 0.0):
        rate = 0.0
    dxc[BETA_HAT] = rate


@jit(inline="always")
def evaluate(y, xc, p, wk):
    """The control-law tuple of :func:`~suspensionlab.model.backstepping.control_law` and the
    scaled state X at the measurements y; wk holds X, h(zeta) and the RBF gradients.

    Parameters
    ----------
    y : ndarray, shape (8,)
        The measurements xs, vs, xu, vu, PL, Av, xr, vr (m, m/s, m, m/s, Pa, m^2, m, m/s).
    xc : ndarray, shape (18,)
        The controller's states xf, XL (m), W2, W3, W4 (5 each), beta_hat.
    p : ndarray
        The parameter vector (:mod:`suspensionlab.model.layout`).
    wk : ndarray, shape (N_WORK,)
        Scratch: X (9), h(zeta) (5) and d log h / d X1..X3 (15) are written there.

    Returns
    -------
    cl : tuple of float
        u (mA, eq. 48), z1..z4, alpha1..alpha3, dalpha1_c..dalpha3_c, rho_f, dX5/dt.
    X : ndarray, shape (9,)
        The scaled state (eq. 18), a view of ``wk``.
    h : ndarray, shape (5,)
        h(zeta) (eq. 22), a view of ``wk``.
    """
    X = wk[0:9]
    h = wk[9:14]
    g = wk[14:29]
    rh = road_holding_ratio(tire_force(y[2], y[3], y[6], y[7], p), p)
    scaled_state(y, xc, rh, p, X)
    cl = control_law(X, xc[W0:W0 + 3 * N_NODES], clipped_beta(xc[BETA_HAT], p), p, h, g)
    return cl, X, h


@jit
def law(t, y, xc, p, dxc, wk):
    """u (mA) of eq. 48 and the controller's rates.

    Parameters
    ----------
    t : float
        Time, s (unused: the law is time-invariant).
    y : ndarray, shape (8,)
        The measurements xs, vs, xu, vu, PL, Av, xr, vr (m, m/s, m, m/s, Pa, m^2, m, m/s).
    xc : ndarray, shape (18,)
        The controller's states xf, XL (m), W2, W3, W4 (5 each), beta_hat.
    p : ndarray
        The parameter vector (:mod:`suspensionlab.model.layout`).
    dxc : ndarray, shape (18,)
        Written: d xc / dt (eqs. 13, 15, 35, 49, 50).
    wk : ndarray, shape (N_WORK,)
        Scratch (:func:`evaluate`).

    Returns
    -------
    float
        The valve current u, mA.
    """
    cl, X, h = evaluate(y, xc, p, wk)
    controller_rates(xc, X, cl, h, p, dxc)
    return cl[0]


@jit
def signals(t, y, xc, dxc, p, wk, out):
    """X9, vf, rho_f, z1..z4, alpha1..alpha3 and the weight norms, in SIGNAL_NAMES order.

    Parameters
    ----------
    t : float
        Time, s (unused).
    y : ndarray, shape (8,)
        The measurements xs, vs, xu, vu, PL, Av, xr, vr (m, m/s, m, m/s, Pa, m^2, m, m/s).
    xc : ndarray, shape (18,)
        The controller's states xf, XL (m), W2, W3, W4 (5 each), beta_hat.
    dxc : ndarray, shape (18,)
        d xc / dt as :func:`law` wrote it (vf = dxf/dt is read from it).
    p : ndarray
        The parameter vector (:mod:`suspensionlab.model.layout`).
    wk : ndarray, shape (N_WORK,)
        Scratch (:func:`evaluate`).
    out : ndarray, shape (13,)
        Written: X9 (eq. 14), vf (m/s), rho_f (1/s, eq. 15; 0 for the ANNC), z1..z4,
        alpha1..alpha3 and the norms of W2, W3, W4.
    """
    cl, X, h = evaluate(y, xc, p, wk)
    out[0] = X[8]
    out[1] = dxc[XF]
    out[2] = cl[11] if p[FILTERED] > 0.5 else 0.0
    for i in range(7):
        out[3 + i] = cl[1 + i]
    for i in range(3):
        s = 0.0
        for j in range(N_NODES):
            s += xc[W0 + i * N_NODES + j] ** 2
        out[10 + i] = np.sqrt(s)


def initial_state(beta_hat0: float) -> np.ndarray:
    """Filter and landing tire at rest, zero weights, beta_hat at its initial estimate.

    Parameters
    ----------
    beta_hat0 : float
        The initial estimate beta_hat(0) of beta = Cv Ku / tau_v (eq. 20), 1/(mA s).

    Returns
    -------
    ndarray, shape (18,)
        The controller's states xf, XL, W2, W3, W4, beta_hat.
    """
    xc = np.zeros(N_STATES)
    xc[BETA_HAT] = beta_hat0
    return xc


# --- registration: the NAC family (one law, five controllers) ---------------------------------

PAPER = ("Al Aela, Kenne, Angue Mintsa, A Novel Adaptive and Nonlinear Electrohydraulic Active "
         "Suspension Control System with Zero Dynamic Tire Liftoff, Machines 8(3):38, 2020, "
         "doi:10.3390/machines8030038")
PAPER_GAINS = ("c1..c4, Gamma_i, sigma_i, delta0, m1..m4, n1, n2 from the paper's Table 2; "
               "kappa_st, kappa_Rh calibrated to the paper's claims (scripts/calibrate.py)")
LAW = Law("nac", MEASURES, law, signals, N_WORK, project)


def start(prm: Params) -> np.ndarray:
    """The controller states at rest: beta_hat mid-range (assumed).

    Parameters
    ----------
    prm : Params
        The parameters; beta_hat(0) = (beta_min + beta_max) / 2 of
        :attr:`~suspensionlab.model.params.Params.beta_bounds`.

    Returns
    -------
    ndarray, shape (18,)
        The controller's states (:func:`initial_state`).
    """
    lo, hi = prm.beta_bounds
    return initial_state(0.5 * (lo + hi))


def scale(prm: Params) -> np.ndarray:
    """Typical magnitudes of the controller states (tolerances, divergence limits).

    Parameters
    ----------
    prm : Params
        The parameters (beta_max sets the scale of beta_hat).

    Returns
    -------
    ndarray, shape (18,)
        0.01 m for xf, 1e-3 for XL (m) and the weights, 1e-3 beta_max for beta_hat.
    """
    s = np.full(N_STATES, 1e-3)
    s[XF] = 0.01
    s[BETA_HAT] = 1e-3 * prm.beta_bounds[1]
    return s


def _family(name: str, description: str, filtered: bool, fixed: dict, tuning: str) -> None:
    register(Controller(name, description, LAW, STATE_NAMES, SIGNAL_NAMES,
                        lambda prm: pack(prm, filtered=filtered), start, scale,
                        source=PAPER + ", eqs. 11-50 (the model documentation, sections 3-5)",
                        tuning=tuning, fixed=fixed,
                        # every member integrates the landing tire's state, whose rate
                        # (eq. 13) divides by Ct, kappa_Rh = 0 or not
                        needs_tire_damping=True),
             builtin=True)


_family("nac", "NAC: nonlinear filter + landing tire + adaptive RBF backstepping", True, {},
        PAPER_GAINS)
_family("annc", "ANNC: the same adaptive backstepping without the filter (y = xs)", False, {},
        PAPER_GAINS)
_family("nac_noadapt", "NAC without adaptation (Gamma_i = 0: the networks stay at zero)", True,
        {"Gamma2": 0.0, "Gamma3": 0.0, "Gamma4": 0.0}, PAPER_GAINS + "; Gamma_i = 0")
_family("nac_nolanding", "NAC without the landing tire (kappa_Rh = 0)", True,
        {"kappa_Rh": 0.0}, PAPER_GAINS + "; kappa_Rh = 0")
_family("lk", "Lin-Kanellakopoulos nonlinear-filter backstepping: the travel-dependent filter, "
        "no landing tire, no RBF networks, beta fixed at its nominal value", True,
        {"kappa_Rh": 0.0, "Gamma2": 0.0, "Gamma3": 0.0, "Gamma4": 0.0, "mu_beta": 0.0},
        "the NAC's c_i, delta0, m_i and kappa_st, so that the comparison isolates what the "
        "landing tire and the networks add (Lin and Kanellakopoulos, IEEE Control Systems "
        "17(3):45-59, 1997)")
