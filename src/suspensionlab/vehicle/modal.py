"""The warp-free full-car NAC (``nac_modal``, docs/robust.md "Warp-free full car").

The per-corner NAC (``simulate("nac", vehicle="full")``) gives each corner its own target:
the filter state xf_i of eq. 15, d xf_i/dt = -rho_i (xf_i - xu_i), which follows that
corner's wheel. The four body points of a rigid body span only heave, pitch and roll
(eq. V1: z_i = z - x_i theta + y_i phi); a target vector with a component in the fourth
direction, the **warp** w (the null vector of J^T, J's rows (1, -x_i, y_i)), cannot be
followed by any body motion. On a one-sided input (a pothole under the left wheels) the
wheels warp, the four targets warp with them, and the four backstepping loops push against
each other through the body for as long as that component lasts: z1_i = z_i - xf_i has
w . z1 = -w . xf != 0 whatever the forces do.

``nac_modal`` splits the targets into the body's modes. The four filter rates are projected
onto the rigid-body subspace,

    d xf / dt = P r,   r_i = -rho_i (xf_i - xu_i),   P = J (J^T J)^-1 J^T = D J^T      (M1)

(D of eq. V7, :func:`suspensionlab.vehicle.fullcar.distribution`), so that xf, starting at
rest (0, in the subspace), stays a rigid-body motion of the body: its heave, pitch and roll
components xf_q = (J^T J)^-1 J^T xf follow the corners' filters projected on each mode, and its
warp w . xf is zero (to round-off) at every instant. Each corner's backstepping chain
(eqs. 26-48) then tracks its share (J xf_q)_i = xf_i of a target the body can follow: the
tracking errors z1 have no warp either, and the corners cannot fight in warp. Everything else
of the NAC (landing tire, networks, beta_hat, the backstepping's feed-forward terms, which use
the corner's own filter rate) is the corner's own.
"""

from __future__ import annotations

import numpy as np

from ..controllers import nac as cnac
from ..model.filter import phi, psi_derivs
from ..model.layout import DELTA0, FILTERED, KAPPA_RH, KAPPA_ST
from ..numerics.jit import jit, specialise
from .fullcar import (
    FC_DIST,
    FC_X,
    FC_Y,
    N_ACTIVE,
    N_BODY,
    N_CORNER,
    body_point,
    corner_slot,
)

#: The full-car system name of the warp-free NAC.
MODAL_NAC = "nac_modal"

# bound by `specialise`
LAW = None
SIGNALS = None
NC = cnac.N_STATES


@jit
def projection(p, i, j):
    """P[i, j] of eq. M1: the rigid-body projection of the corner vectors (dimensionless).

    Parameters
    ----------
    p : ndarray
        The full car's parameter vector (header, then the corners').
    i, j : int
        Corners, 0-3 (fl, fr, rl, rr).
    """
    d = FC_DIST + 3 * i
    return p[d] - p[d + 1] * p[FC_X + j] + p[d + 2] * p[FC_Y + j]


@jit
def filter_rate(x, p, j):
    """r_j = -rho_j (xf_j - xu_j) of eq. 15 at corner j (m/s), rho_j of its own travel and
    landing state.

    Parameters
    ----------
    x : ndarray
        The full car's state, SI units.
    p : ndarray
        The full car's parameter vector.
    j : int
        The corner, 0-3.
    """
    pc = corner_slot(p, j)
    k = N_BODY + N_CORNER * j
    c0 = N_ACTIVE + NC * j
    xs, _ = body_point(x, p, j)
    psi0, _, _, _ = psi_derivs(xs - x[k], pc)
    f = pc[FILTERED]
    rho = pc[DELTA0] + f * pc[KAPPA_ST] * psi0 + f * pc[KAPPA_RH] * phi(x[c0 + cnac.XL], pc)
    return -f * rho * (x[c0 + cnac.XF] - x[k])


def _modal_u_template(t, i, x, y, xc, p, pc, dxc, wk):
    """Valve current (mA) of corner i of the warp-free NAC (module docstring,
    eq. M1): the corner's NAC law, with the rate of its target xf_i replaced by the rigid-body
    projection of the four corners' filter rates.

    Parameters
    ----------
    t : float
        Time, s.
    i : int
        The corner, 0-3 (fl, fr, rl, rr).
    x : ndarray
        The full car's state (vehicle/fullcar.py), SI units.
    y : ndarray
        The corner's measurements xs, vs, xu, vu, PL, Av, xr, vr (SI units).
    xc : ndarray
        The corner's NAC states (controllers/nac.py).
    p : ndarray
        The full car's parameter vector (header, then the corners').
    pc : ndarray
        The corner's packed parameter vector.
    dxc : ndarray
        Written: the rates of ``xc``.
    wk : ndarray
        Work space.
    """
    u = LAW(t, y, xc, pc, dxc, wk)
    s = 0.0
    for j in range(4):
        s += projection(p, i, j) * filter_rate(x, p, j)
    dxc[cnac.XF] = s
    return u


modal_nac_u = specialise(_modal_u_template, "fc_u_nac_modal", LAW=cnac.law)


def _modal_signals_template(t, i, x, y, xc, dxc, p, pc, wk, out):
    """The NAC's signals (controllers/nac.py SIGNAL_NAMES) of corner i
    of the warp-free NAC.

    Parameters
    ----------
    t : float
        Time, s.
    i : int
        The corner, 0-3 (fl, fr, rl, rr).
    x : ndarray
        The full car's state (vehicle/fullcar.py), SI units.
    y : ndarray
        The corner's measurements xs, vs, xu, vu, PL, Av, xr, vr (SI units).
    xc : ndarray
        The corner's NAC states (controllers/nac.py).
    dxc : ndarray
        The rates of ``xc`` as the law wrote them.
    p : ndarray
        The full car's parameter vector (header, then the corners').
    pc : ndarray
        The corner's packed parameter vector.
    wk : ndarray
        Work space.
    out : ndarray
        Written: the corner's NAC signals.
    """
    SIGNALS(t, y, xc, dxc, pc, wk, out)


modal_nac_signals = specialise(_modal_signals_template, "fc_sig_nac_modal",
                               SIGNALS=cnac.signals)


def warp_vector(positions) -> np.ndarray:
    """The unit warp vector w (4,): the corner pattern no rigid-body motion makes (J^T w = 0,
    J's rows (1, -x_i, y_i)), signed so that w_fl > 0. For a rectangle (equal tracks), w =
    (1, -1, -1, 1) / 2.

    Parameters
    ----------
    positions : sequence of (float, float)
        The corners' (x_i, y_i) from the centre of gravity, m (fl, fr, rl, rr).
    """
    J = np.array([[1.0, -x, y] for x, y in positions])
    _, _, vt = np.linalg.svd(J.T)
    w = vt[-1]
    return w / np.linalg.norm(w) * (1.0 if w[0] > 0 else -1.0)


def warp(values, positions) -> np.ndarray:
    """The warp coordinate w . v of corner vectors (``values[..., 4]``, any unit: forces,
    travels, targets), along the last axis.

    Parameters
    ----------
    values : array_like, shape (..., 4)
        One value per corner (fl, fr, rl, rr).
    positions : sequence of (float, float)
        The corners' (x_i, y_i), m.
    """
    return np.asarray(values, dtype=float) @ warp_vector(positions)
