"""Zero dynamics of the NAC (paper section 3.3, eqs. 58-73).

With the output held at y = X1 - X5 = 0 the sprung mass rides on the filter output: X1 = X5,
X2 = dX5/dt = -rho_f (X5 - X6) (eqs. 59-61), and the actuator supplies whatever force that
takes. What remains is the wheel, the filter and the landing tire (X5, X6, X7, X8, with
X9 = Rh / kappa_w algebraic, see errata E10). Momentum of the two masses gives the wheel
equation (64) from first principles:

    mu dX7/dt = -ms dX2/dt + F_tire,  dX2/dt = d/dt[-rho_f (X5 - X6)]

(errata E21: the printed eq. 64 has the opposite sign on the ms term and a garbled tire term).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_continuous_lyapunov

from ..numerics.jit import pure
from ..road.profile import Road, flat, road_eval
from .filter import phi, psi_derivs
from .landing_tire import landing_rate
from .layout import DELTA0, KAPPA_RH, KAPPA_ST, KAPPA_W, MS, MU, N1, N2, W_STATIC, pack
from .params import Params
from .plant import contact_force, tire_force

STATE_NAMES = ("xf", "xu", "vu", "XL")


@dataclass(frozen=True)
class ZeroDynamics:
    """Linearised zero dynamics at static equilibrium (eq. 67) and its Lyapunov matrix."""

    A: np.ndarray
    eigenvalues: np.ndarray
    P: np.ndarray
    Q: np.ndarray
    states: tuple[str, ...] = STATE_NAMES

    @property
    def stable(self) -> bool:
        return bool(np.all(self.eigenvalues.real < 0))


def zero_dynamics_rhs(t: float, z: np.ndarray, p: np.ndarray, road_arrays) -> np.ndarray:
    """Nonlinear zero dynamics dz/dt, z = (xf, xu, vu, XL) (eqs. 63-65, corrected).

    Plain Python over the same filter, tire and landing-tire functions the engine compiles.
    """
    xf, xu, vu, xl = z
    xr, vr = _road_eval(t, t, *road_arrays)
    f_dt = _tire_force(xu, vu, xr, vr, p)
    x9 = -f_dt / p[W_STATIC] / p[KAPPA_W]
    e = xf - xu  # = ST, because X1 = X5 on the zero dynamics
    psi0, psi1, _, _ = _psi_derivs(e, p)
    r = (xl + p[N2]) / p[N1]
    rho = p[DELTA0] + p[KAPPA_ST] * psi0 + p[KAPPA_RH] * _phi(xl, p)
    dxf = -rho * e  # (63)
    dxl = _landing_rate(xl, x9, p)  # (65)
    drho = p[KAPPA_ST] * psi1 * (dxf - vu) + p[KAPPA_RH] * 4.0 * r**3 / p[N1] * dxl
    a_s = -drho * e - rho * (dxf - vu)  # dX2/dt, derivative of eq. 61
    dvu = (-p[MS] * a_s + _contact_force(f_dt, p)) / p[MU]  # (64), corrected
    return np.array([dxf, vu, dvu, dxl])


_road_eval = pure(road_eval)
_tire_force = pure(tire_force)
_contact_force = pure(contact_force)
_psi_derivs = pure(psi_derivs)
_phi = pure(phi)
_landing_rate = pure(landing_rate)


def linearise(params: Params | None = None, Q: np.ndarray | None = None) -> ZeroDynamics:
    """Linearise the zero dynamics at static equilibrium (eq. 67) and solve
    A^T P + P A = -Q for P (eqs. 68-69), with SciPy's Bartels-Stewart solver.

    The Jacobian is computed by complex-step differentiation of :func:`zero_dynamics_rhs`
    (exact to rounding); Q defaults to the identity.
    """
    prm = params or Params()
    p = pack(prm, filtered=True)
    road = flat().arrays
    n = len(STATE_NAMES)
    A = np.empty((n, n))
    h = 1e-30
    for k in range(n):
        z = np.zeros(n, dtype=complex)
        z[k] = 1j * h
        A[:, k] = zero_dynamics_rhs(0.0, z, p, road).imag / h
    Q = np.eye(n) if Q is None else np.asarray(Q, dtype=float)
    P = solve_continuous_lyapunov(A.T, -Q)
    return ZeroDynamics(A, np.linalg.eigvals(A), P, Q)


def simulate_zero_dynamics(road: Road, t_end: float = 3.0, params: Params | None = None,
                           dt_out: float = 1e-3, rtol: float = 1e-8):
    """Integrate the nonlinear zero dynamics under a road; returns (t, z) with z (n, 4)."""
    from scipy.integrate import solve_ivp

    prm = params or Params()
    p = pack(prm, filtered=True)
    ra = road.arrays
    t_out = np.arange(0.0, t_end + 0.5 * dt_out, dt_out)
    edges = np.concatenate(([0.0], road.breakpoints(t_end), [t_out[-1]]))
    z = np.zeros(4)
    Z = np.empty((t_out.size, 4))
    for a, b in zip(edges[:-1], edges[1:]):
        sol = solve_ivp(lambda t, y: zero_dynamics_rhs(t, y, p, ra), (a, b), z, rtol=rtol,
                        atol=1e-12, max_step=1e-3, dense_output=True, method="LSODA")
        m = (t_out >= a) & (t_out <= b)
        Z[m] = sol.sol(t_out[m]).T
        z = sol.y[:, -1]
    return t_out, Z
