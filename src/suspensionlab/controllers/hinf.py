"""H-infinity output feedback on the electrohydraulic quarter car (python-control and slycot).

**Design model**: the LQR's (:func:`suspensionlab.controllers.lqr.linear_model`, eqs. 1-10
linearised at rest), state z = (xs - xu, vs, xu - xr, vu, PL, Av), input u (mA), road velocity
vr, with two of its nonlinearities as norm-bounded uncertainties:

- the actuator friction (eq. 5): F_f / dv lies in the sector [sigma_f, sigma_f + 2 r_F],
  r_F = (Fc0 + Fs0) / (2 v_eps) (tanh(x) <= x), so the design damping is the sector's centre
  Cs + sigma_f + r_F and F_f = centre dv + r_F Delta_F dv with |Delta_F| <= 1;
- the valve flow gain (eq. 9): Kq sqrt(1 - PL sgn(Av) / Ps) departs from Kq as PL builds
  up, Q = Kq Av (1 + dq Delta_Q), |Delta_Q| <= 1, dq = ``hinf_flow_uncertainty``.

**Generalised plant** (inputs w, u; outputs z, y)::

    w = (vr / v_ref, w_F / F_s, w_Q / Q_s, n_1, n_2, n_3),   u / u_ref
    z_a  = W_a(s) a_s / a_max,  W_a(s) = 1 / (1 + s / (2 pi f_a))    body acceleration
    z_st = (xs - xu) / st_max,  z_t = (xu - xr) / tire_max,  z_u = u / u_ref
    z_F  = r_F (vs - vu) / F_s,  z_Q = dq Kq Av / Q_s                  uncertainty outputs
    y_i  = m_i + e_i n_i,  m = (xs - xu, vs, PL),  e = noise x (1 cm, 0.1 m/s, 10 bar)

a_max, st_max, tire_max, u_ref are the LQR's Bryson maxima (``lqr_*`` params), so both
controllers trade the same quantities. The road velocity is the disturbance (an ISO 8608 road
of waviness 2 has a white velocity spectrum), one unit of it being v_ref =
``hinf_road_velocity``; each sensor has a white noise of ``hinf_noise`` times its scale; the
first-order low-pass W_a (f_a = ``hinf_accel_hz``) leaves the acceleration above f_a, where
Wk of ISO 2631 falls off, to the travel and tire terms. F_s and Q_s (:data:`FORCE_SCALE`,
:data:`FLOW_SCALE`) are the D-scales of the two uncertainty channels. If the uncertainty block
(w_F, w_Q -> z_F, z_Q) of the closed loop has a norm below 1, the loop is stable for every
friction law in the sector and every flow-gain factor in [1 - dq, 1 + dq], time-varying
included (small-gain theorem); 0.3 covers |PL| up to about Ps / 2 together with the valve-gain
spread Ku_min..Ku_max (the valve and flow gains multiply in the same loop).

Weights chosen (defaults): the LQR's Bryson maxima, f_a = 20 Hz, v_ref = 0.03 m/s, noise 3 %,
dq = 0.3, F_s = 1000 N, Q_s = Kq x 5e-7 m^2: the best comfort found, with the uncertainty
block's norm below 1, in a scan of f_a, v_ref, the noise and the D-scales on Cases 1 and 2
and an ISO C road (docs/arena.md, "H-infinity").

**Synthesis** (slycot, GPL, optional: ``pip install "suspensionlab[hinf]"``): python-control's
``hinfsyn`` (SLICOT SB10AD), checked: its controller must give a stable closed loop whose
H-infinity norm (python-control ``linfnorm``) is its gamma. SB10AD's own gamma iteration is
not reliable on this stiff plant (for some weights it reports a gamma far below the norm its
controller achieves); where the check fails, :func:`synthesise` bisects gamma with SLICOT
SB10FD (fixed gamma), a gamma counting only if its controller passes the same check. The
optimal controller has the generalised plant's order, 7, and one pole that runs off to
infinity (about -1e11 rad/s: the singularity of the optimal controller); the modes faster than
:data:`FAST` are replaced by their static gain (singular perturbation), which leaves order 6
and the closed-loop norm within 0.02 % of gamma (:func:`design` checks it within
:data:`NORM_TOL`). No further (balanced) reduction is needed. The compiled controller has
:data:`N_STATES` = 7 states at most; a reduced design is padded with states that nothing
excites (pole :data:`PAD_POLE`). The controller states are scaled to the size of the body
velocity under the road channel, so their tolerances are the plant's.

**The compiled law** is the linear dynamic controller::

    d xc / dt = Ac xc + Bc m,      u = Cc xc + Dc m          (mA; m in SI)

**Measured**: the suspension travel xs - xu (an LVDT across the strut: the law reads xs and
xu only as their difference), the body velocity vs (an integrated accelerometer) and PL
(pressure transducers); not the spool (the central controller does not use it: the spool is
driven by u alone, so its observer knows it), nor the wheel velocity, nor the road.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..model.layout import HINF, HINF_N_MAX, N_P_EXT
from ..model.layout import pack as _pack
from ..numerics.jit import jit
from .base import Controller, Law
from .lqr import linear_model
from .registry import register

N_STATES = 7  # at most the generalised plant's order (6 plant states + the accel. weight)
N_M = 3  # measurements used: xs - xu, vs, PL
N_WORK = 0
STATE_NAMES = tuple(f"xc{i}" for i in range(1, N_STATES + 1))
SIGNAL_NAMES: tuple[str, ...] = ()
MEASURES = ("xs", "vs", "xu", "PL")

# offsets of Ac (n x n), Bc (n x N_M), Cc (n), Dc (N_M) in the parameter vector, row-major
H_A = HINF
H_B = H_A + N_STATES * N_STATES
H_C = H_B + N_STATES * N_M
H_D = H_C + N_STATES
H_END = H_D + N_M
assert N_STATES <= HINF_N_MAX and H_END <= N_P_EXT

FAST = 1e6
"""rad/s: controller modes faster than this are replaced by their static gain."""
FORCE_SCALE = 1000.0
"""N: D-scale F_s of the friction channel."""
FLOW_SCALE = 1.0
"""D-scale Q_s of the flow channel, in units of Kq x the spool scale (5e-7 m^2)."""
GAMMA_RTOL = 0.01
"""Relative accuracy of gamma in the bisection."""
NORM_TOL = 0.05
"""The checks: hinfsyn's controller achieves its gamma within this fraction, and the
residualised one stays below (1 + NORM_TOL) gamma."""
STATE_SCALE = 0.1
"""Typical size of each (scaled) controller state: that of vs, m/s (systems.plant_scale)."""
PAD_POLE = -1.0
"""1/s: the pole of a state added to pad a reduced controller to N_STATES (never excited)."""

# typical scales of the design states z (SI) and of the measurements m (rows of z)
_SZ = np.array([0.01, 0.1, 0.01, 0.1, 1e6, 5e-7])
_MEAS_ROWS = (0, 1, 4)
INSTALL = 'pip install "suspensionlab[hinf]"'


class HinfUnavailable(ValueError, ImportError):
    """The H-infinity design needs slycot (GPL, an optional extra) and it is not installed."""


def require_slycot() -> None:
    """Raise :class:`HinfUnavailable` (one line, with the install command) without slycot."""
    try:
        import slycot  # noqa: F401
    except ImportError:
        raise HinfUnavailable("the hinf controller needs slycot (GPL, an optional extra): "
                              f"{INSTALL}") from None


@dataclass(frozen=True)
class Design:
    """An H-infinity design: the generalised plant (scaled units), hinfsyn's controller, the
    compiled one in the same units and in SI (measurements m -> u in mA), and the checks.

    Attributes
    ----------
    P : control.StateSpace
        The generalised plant (:func:`generalised_plant`): inputs (w, u / u_ref), outputs
        (z, y / e).
    K_opt : control.StateSpace
        The synthesised controller, scaled y -> u / u_ref (positive feedback u = K y).
    K : control.StateSpace
        The same with its fast modes residualised (:func:`residualise`): the compiled
        controller.
    gamma : float
        hinfsyn's gamma (or the bisection's).
    norm_opt : float
        The closed-loop H-infinity norm with ``K_opt`` (checked: about gamma, <= it).
    norm : float
        The closed-loop H-infinity norm with ``K`` (checked: <= (1 + NORM_TOL) gamma).
    norm_uncertain : float
        The norm of the uncertainty block (w_F, w_Q -> z_F, z_Q) with ``K``; below 1 the loop
        is robustly stable (small-gain theorem).
    source : str
        ``"hinfsyn"``, or ``"bisection"`` (SB10FD) where hinfsyn's result fails its check.
    Ac : ndarray, shape (N_STATES, N_STATES)
        The compiled controller's state matrix, 1/s (padded with poles :data:`PAD_POLE`).
    Bc : ndarray, shape (N_STATES, 3)
        Its input matrix from m = (xs - xu, vs, PL) in SI (m, m/s, Pa).
    Cc : ndarray, shape (N_STATES,)
        Its output row to u, mA per unit of (scaled) state.
    Dc : ndarray, shape (3,)
        Its feedthrough from m to u, mA per SI unit.
    """

    P: Any  # control.StateSpace: inputs (w, u / u_ref), outputs (z, y / e)
    K_opt: Any  # the synthesised controller, scaled y -> u / u_ref (positive feedback u = K y)
    K: Any  # the same with its fast modes residualised: the compiled controller
    gamma: float  # hinfsyn's gamma (or the bisection's)
    norm_opt: float  # closed-loop H-infinity norm with K_opt (checked: about gamma, <= it)
    norm: float  # closed-loop H-infinity norm with K (checked: <= (1 + NORM_TOL) gamma)
    norm_uncertain: float  # norm of the uncertainty block with K (< 1: robustly stable)
    source: str  # "hinfsyn", or "bisection" (SB10FD) where hinfsyn's result fails its check
    Ac: np.ndarray
    Bc: np.ndarray
    Cc: np.ndarray
    Dc: np.ndarray


def weights(prm) -> dict[str, float]:
    """The design weights and scales (see the module doc), SI and mA.

    Parameters
    ----------
    prm : Params
        The parameters: the plant's, the LQR's Bryson maxima (``lqr_*``) and the ``hinf_*``
        weights.

    Returns
    -------
    dict of str to float
        ``accel_max`` (m/s^2), ``travel_max`` (m), ``tire_max`` (m), ``u_ref`` (mA),
        ``accel_hz`` (Hz), ``road_velocity`` (m/s), ``noise`` and ``flow_uncertainty``
        (fractions) and ``friction_radius`` r_F = (Fc0 + Fs0) / (2 v_eps) (N s/m, eq. 5).
    """
    return dict(accel_max=prm.lqr_accel_max, travel_max=prm.lqr_travel_max,
                tire_max=prm.lqr_tire_max, u_ref=prm.lqr_u_ref_mA,
                accel_hz=prm.hinf_accel_hz, road_velocity=prm.hinf_road_velocity,
                noise=prm.hinf_noise, flow_uncertainty=prm.hinf_flow_uncertainty,
                friction_radius=(prm.Fc0 + prm.Fs0) / (2.0 * prm.v_eps))


def design_model(prm) -> tuple[np.ndarray, ...]:
    """(A, B, E, B_F, B_Q, Kq): the LQR's model with the friction sector's centre as extra
    damping, and the input columns of a force between the masses (N) and a flow into the
    cylinder (m^3/s).

    Parameters
    ----------
    prm : Params
        The parameters: the plant's, the LQR's Bryson maxima (``lqr_*``) and the ``hinf_*``
        weights.

    Returns
    -------
    A : ndarray, shape (6, 6)
        The state matrix of z = (xs - xu, vs, xu - xr, vu, PL, Av), damping Cs + sigma_f + r_F.
    B : ndarray, shape (6, 1)
        The input column of u, mA.
    E : ndarray, shape (6, 1)
        The input column of vr, m/s.
    B_F : ndarray, shape (6, 1)
        The input column of a friction force between the masses, N (eq. 5).
    B_Q : ndarray, shape (6, 1)
        The input column of a flow into the cylinder, m^3/s (eq. 9).
    Kq : float
        The valve's flow gain Cd sqrt(Ps / rho) at PL = 0, m/s.
    """

    A, B, E = linear_model(prm)
    A = A.copy()
    r_f = weights(prm)["friction_radius"]
    A[1, 1] -= r_f / prm.ms
    A[1, 3] += r_f / prm.ms
    A[3, 1] += r_f / prm.mu
    A[3, 3] -= r_f / prm.mu
    h = 2.0 * prm.beta_e / prm.Vt
    BF = np.array([[0.0], [1.0 / prm.ms], [0.0], [-1.0 / prm.mu], [0.0], [0.0]])
    BQ = np.array([[0.0], [0.0], [0.0], [0.0], [h], [0.0]])
    return A, B, E, BF, BQ, A[4, 5] / h


def noise_levels(prm) -> np.ndarray:
    """Sensor noise e_i (SI) of the measurements m = (xs - xu, vs, PL).

    Parameters
    ----------
    prm : Params
        The parameters (``hinf_noise``, the fraction of each measurement's scale).

    Returns
    -------
    ndarray, shape (3,)
        e in m, m/s, Pa: ``hinf_noise`` x (1 cm, 0.1 m/s, 10 bar).
    """
    return weights(prm)["noise"] * _SZ[list(_MEAS_ROWS)]


def generalised_plant(prm):
    """The generalised plant P (python-control StateSpace) in scaled units: states z / _SZ
    and the weight state; inputs w and u / u_ref, outputs z and y / e (module doc).

    Parameters
    ----------
    prm : Params
        The parameters: the plant's, the LQR's Bryson maxima (``lqr_*``) and the ``hinf_*``
        weights.

    Returns
    -------
    control.StateSpace
        P with 7 states, 7 inputs (the 6 of w, then u / u_ref) and 9 outputs (the 6 of z,
        then the 3 of y / e).
    """
    import control

    w = weights(prm)
    A, B, E, BF, BQ, kq = design_model(prm)
    S = np.diag(_SZ)
    Si = np.diag(1.0 / _SZ)
    e = noise_levels(prm)
    f_s = FORCE_SCALE
    q_s = FLOW_SCALE * kq * _SZ[5]
    wa = 2.0 * math.pi * w["accel_hz"]
    n, nw = 7, 3 + N_M
    Ag = np.zeros((n, n))
    Ag[:6, :6] = Si @ A @ S
    Ag[6, :6] = wa * (A[1] @ S) / w["accel_max"]  # dq/dt = wa (a_s / a_max - q), z_a = q
    Ag[6, 6] = -wa
    B1 = np.zeros((n, nw))
    B1[:6, 0] = (Si @ E)[:, 0] * w["road_velocity"]
    B1[:6, 1] = (Si @ BF)[:, 0] * f_s
    B1[6, 1] = wa * f_s / prm.ms / w["accel_max"]  # the force accelerates the body directly
    B1[:6, 2] = (Si @ BQ)[:, 0] * q_s
    B2 = np.zeros((n, 1))
    B2[:6] = Si @ B * w["u_ref"]
    C1 = np.zeros((6, n))
    C1[0, 6] = 1.0
    C1[1, :6] = S[0] / w["travel_max"]
    C1[2, :6] = S[2] / w["tire_max"]
    C1[4, :6] = w["friction_radius"] * (S[1] - S[3]) / f_s
    C1[5, :6] = w["flow_uncertainty"] * kq * S[5] / q_s
    D12 = np.zeros((6, 1))
    D12[3, 0] = 1.0
    C2 = np.zeros((N_M, n))
    C2[:, :6] = S[list(_MEAS_ROWS)] / e[:, None]
    D21 = np.hstack([np.zeros((N_M, 3)), np.eye(N_M)])
    return control.ss(Ag, np.hstack([B1, B2]), np.vstack([C1, C2]),
                      np.block([[np.zeros((6, nw)), D12], [D21, np.zeros((N_M, 1))]]))


def hinf_norm(sys) -> float:
    """H-infinity norm of a system (python-control ``linfnorm``), inf if it is unstable.

    Parameters
    ----------
    sys : control.StateSpace
        The system.

    Returns
    -------
    float
        Its H-infinity norm (relative tolerance 1e-8), or inf.
    """
    import control

    if sys.nstates and np.max(np.linalg.eigvals(sys.A).real) >= 0:
        return math.inf
    return float(control.linfnorm(sys, tol=1e-8)[0])


def residualise(K, fast: float = FAST):
    """K with its modes faster than ``fast`` (rad/s) replaced by their static gain
    (singular perturbation: exact at frequencies well below ``fast``).

    Parameters
    ----------
    K : control.StateSpace
        The controller.
    fast : float
        The threshold on the modes' magnitude, rad/s (default :data:`FAST`).

    Returns
    -------
    control.StateSpace
        The reduced controller (``K`` itself if no mode is faster than ``fast``).
    """
    import control
    from scipy import linalg

    T, Z, k = linalg.schur(K.A, output="real", sort=lambda re, im: abs(complex(re, im)) <= fast)
    if k == K.nstates:
        return K
    X = linalg.solve_sylvester(T[:k, :k], -T[k:, k:], -T[:k, k:])  # block-diagonalise
    n = K.nstates
    W = np.eye(n)
    W[:k, k:] = X
    Wi = np.eye(n)
    Wi[:k, k:] = -X
    Bm = Wi @ Z.T @ K.B
    Cm = K.C @ Z @ W
    D = K.D - Cm[:, k:] @ np.linalg.solve(T[k:, k:], Bm[k:])
    return control.ss(T[:k, :k], Bm[:k], Cm[:, :k], D)


def _fixed_gamma(P, gamma: float):
    """SLICOT SB10FD's (sub)optimal controller for a fixed gamma, or None if it finds none."""
    import control
    from slycot import sb10fd

    try:
        out = sb10fd(P.nstates, P.ninputs, P.noutputs, 1, N_M, gamma, P.A, P.B, P.C, P.D)
    except Exception:  # slycot's "not admissible" / "Riccati equation not solved" errors
        return None
    return control.ss(out[0], out[1], out[2], out[3])


def _achieved(P, K) -> float:
    """The closed-loop H-infinity norm with K (inf if the loop is unstable or K is None)."""
    return math.inf if K is None else hinf_norm(P.lft(K))


def synthesise(P) -> tuple[Any, float, float, str]:
    """(K, gamma, achieved norm, source): python-control's ``hinfsyn`` if its controller
    achieves the gamma it reports; otherwise a bisection on gamma with SB10FD in which a
    gamma counts only if its controller's closed loop is stable with a norm <= gamma.

    Parameters
    ----------
    P : control.StateSpace
        The generalised plant (:func:`generalised_plant`): 1 control input (the last) and
        3 measurements (the last outputs).

    Returns
    -------
    K : control.StateSpace
        The controller (positive feedback u = K y, scaled units).
    gamma : float
        The gamma it was synthesised for.
    achieved : float
        The closed-loop H-infinity norm with K.
    source : str
        ``"hinfsyn"`` or ``"bisection"``.

    Raises
    ------
    ValueError
        The bisection finds no controller either.
    """
    import control

    try:
        K, _, gamma, _ = control.hinfsyn(P, N_M, 1)
        achieved = _achieved(P, K)
        if abs(achieved - gamma) <= NORM_TOL * gamma:
            return K, float(gamma), achieved, "hinfsyn"
    except Exception:  # SB10AD's gamma iteration failed: bisect below
        pass

    def ok(g):
        K = _fixed_gamma(P, g)
        n = _achieved(P, K)
        return (K, n) if n <= g * (1.0 + 1e-9) else None

    hi, best = 1.0, ok(1.0)
    for _ in range(40):  # bracket: best = ok(hi), none at hi / 4
        if best is None:
            hi *= 4.0
            best = ok(hi)
        elif (r := ok(hi / 4.0)) is not None:
            hi, best = hi / 4.0, r
        else:
            break
    else:
        raise ValueError("hinf: no H-infinity controller found for these parameters; bring "
                         "the hinf_* and lqr_* weights closer to their defaults")
    lo = hi / 4.0
    while hi - lo > GAMMA_RTOL * hi:
        mid = 0.5 * (lo + hi)
        if (r := ok(mid)) is None:
            lo = mid
        else:
            hi, best = mid, r
    return best[0], hi, best[1], "bisection"


def design(prm) -> Design:
    """The H-infinity controller for ``prm`` (module doc); a one-line error if slycot is
    missing or if the design misses its checks.

    Parameters
    ----------
    prm : Params
        The parameters: the plant's, the LQR's Bryson maxima (``lqr_*``) and the ``hinf_*``
        weights.

    Returns
    -------
    Design
        The design, its checks and the compiled matrices (SI, u in mA).

    Raises
    ------
    HinfUnavailable
        slycot is not installed.
    ValueError
        No controller is found, or the design misses its checks.
    """
    require_slycot()
    import control
    from scipy import linalg

    P = generalised_plant(prm)
    K_opt, gamma, achieved, source = synthesise(P)
    K = residualise(K_opt)
    cl = P.lft(K)
    norm = hinf_norm(cl)
    if not (norm <= (1.0 + NORM_TOL) * gamma and K.nstates <= N_STATES):
        raise ValueError(f"hinf: the H-infinity design failed its check for these parameters "
                         f"(gamma {gamma:.4g}, closed-loop norm {achieved:.4g}, after "
                         f"residualisation {norm:.4g}); bring the hinf_* and lqr_* weights "
                         "closer to their defaults")
    unc = hinf_norm(control.ss(cl.A, cl.B[:, 1:3], cl.C[4:6], cl.D[4:6, 1:3]))
    # scale the controller states to the size of vs under the road channel (white vr)
    Bw = cl.B[:, :1]
    X = linalg.solve_continuous_lyapunov(cl.A, -Bw @ Bw.T)
    nz = P.nstates
    sd_vs = math.sqrt(X[1, 1]) * _SZ[1]
    sd = np.sqrt(np.maximum(np.diag(X)[nz:], 0.0))
    d = np.where(sd > 0, sd_vs / np.where(sd > 0, sd, 1.0), 1.0)  # xc_new = d xc
    w = weights(prm)
    e = noise_levels(prm)
    n = K.nstates
    Ac = np.diag(np.full(N_STATES, PAD_POLE))
    Bc = np.zeros((N_STATES, N_M))
    Cc = np.zeros(N_STATES)
    Ac[:n, :n] = d[:, None] * K.A / d[None, :]
    Bc[:n] = d[:, None] * K.B / e[None, :]
    Cc[:n] = w["u_ref"] * K.C.ravel() / d
    Dc = w["u_ref"] * K.D.ravel() / e
    return Design(P, K_opt, K, gamma, achieved, norm, unc, source, Ac, Bc, Cc, Dc)


_CACHE: dict[Any, Design] = {}


def cached_design(prm) -> Design:
    """:func:`design`, once per parameter set.

    Parameters
    ----------
    prm : Params
        The parameters (a hashable, immutable :class:`~suspensionlab.model.params.Params`).

    Returns
    -------
    Design
        The design, computed on the first call for ``prm``.
    """
    if prm not in _CACHE:
        if len(_CACHE) > 64:
            _CACHE.clear()
        _CACHE[prm] = design(prm)
    return _CACHE[prm]


def pack(prm) -> np.ndarray:
    """The parameter vector with the controller's matrices from ``HINF`` on.

    Parameters
    ----------
    prm : Params
        The parameters (:func:`cached_design`).

    Returns
    -------
    ndarray
        :func:`suspensionlab.model.layout.pack` with Ac, Bc (row-major), Cc and Dc of the
        design at ``p[HINF:]``.
    """
    d = cached_design(prm)
    p = _pack(prm)
    p[H_A:H_B] = d.Ac.ravel()
    p[H_B:H_C] = d.Bc.ravel()
    p[H_C:H_D] = d.Cc
    p[H_D:H_END] = d.Dc
    return p


@jit
def law(t, y, xc, p, dxc, wk):
    """u = Cc xc + Dc m, d xc / dt = Ac xc + Bc m, m = (xs - xu, vs, PL); mA.

    Parameters
    ----------
    t : float
        Time, s (unused).
    y : ndarray, shape (8,)
        The measurements xs, vs, xu, vu, PL, Av, xr, vr (SI); xs, vs, xu, PL are read, the
        others are NaN.
    xc : ndarray, shape (N_STATES,)
        The controller's (scaled) states.
    p : ndarray
        The parameter vector (:func:`pack`): Ac, Bc, Cc, Dc from ``HINF`` on.
    dxc : ndarray, shape (N_STATES,)
        Written: d xc / dt.
    wk : ndarray
        Scratch (unused).

    Returns
    -------
    float
        The valve current u, mA.
    """
    m0 = y[0] - y[2]
    m1 = y[1]
    m2 = y[4]
    u = p[H_D] * m0 + p[H_D + 1] * m1 + p[H_D + 2] * m2
    for i in range(N_STATES):
        u += p[H_C + i] * xc[i]
        b = H_B + N_M * i
        r = p[b] * m0 + p[b + 1] * m1 + p[b + 2] * m2
        a = H_A + N_STATES * i
        for j in range(N_STATES):
            r += p[a + j] * xc[j]
        dxc[i] = r
    return u


@jit
def signals(t, y, xc, dxc, p, wk, out):
    """The H-infinity controller has no signals of its own: writes nothing.

    Parameters
    ----------
    t : float
        Time, s.
    y : ndarray, shape (8,)
        The measurements xs, vs, xu, vu, PL, Av, xr, vr (SI).
    xc : ndarray, shape (N_STATES,)
        The controller's states.
    dxc : ndarray, shape (N_STATES,)
        Their derivatives.
    p : ndarray
        The parameter vector.
    wk : ndarray
        Scratch.
    out : ndarray, shape (0,)
        The controller's signals (none).
    """
    return None


def initial_state(prm) -> np.ndarray:
    """The controller's states at rest: zeros.

    Parameters
    ----------
    prm : Params
        The parameters (unused).

    Returns
    -------
    ndarray, shape (N_STATES,)
        Zeros.
    """
    return np.zeros(N_STATES)


def state_scale(prm) -> np.ndarray:
    """Typical magnitudes of the controller's states: :data:`STATE_SCALE` each (they are
    scaled to the size of vs, see :func:`design`).

    Parameters
    ----------
    prm : Params
        The parameters (unused).

    Returns
    -------
    ndarray, shape (N_STATES,)
        The scales.
    """
    return np.full(N_STATES, STATE_SCALE)


def substep(prm) -> float:
    """The largest RK4 step (s) for the controller's states in a sampled loop: 1 / |lambda|
    of its fastest pole (the design's own; 3.9 and 18.5 krad/s at the defaults), where RK4's
    error per step is below 1 % of the mode's decay and well inside its stability limit
    (|lambda h| < 2.79, Hairer and Wanner, Solving ODEs II, section IV.2).

    Parameters
    ----------
    prm : Params
        The parameters the design is made for.

    Returns
    -------
    float
        The step, s.
    """
    d = cached_design(prm)
    fastest = float(np.max(np.abs(np.linalg.eigvals(d.Ac)))) if d.Ac.size else 0.0
    return 1.0 / fastest if fastest > 0.0 else math.inf


# --- registration (its design needs slycot, GPL: pip install "suspensionlab[hinf]") ---------

register(Controller("hinf", "H-infinity output feedback (travel, vs, PL) on the linearised "
                    "electrohydraulic plant (python-control hinfsyn)",
                    Law("hinf", MEASURES, law, signals, N_WORK), STATE_NAMES, SIGNAL_NAMES, pack,
                    initial_state, state_scale,
                    source="Zhou, Doyle, Glover, Robust and Optimal Control, Prentice Hall 1996 "
                    "(central H-infinity controller); SLICOT SB10AD via slycot; design model: "
                    "eqs. 1-10 linearised at rest (the LQR's)",
                    tuning="hinfsyn's optimal controller (checked) for the LQR's Bryson maxima "
                    "(lqr_* params), a 20 Hz low-pass on the acceleration, the road and "
                    "sensor-noise scales and a friction-sector and flow-gain uncertainty (hinf_* "
                    "params; chosen on the arena's roads); order 6",
                    requires=require_slycot, substep=substep),
         builtin=True)
