"""Adaptive RBF-network backstepping (paper eqs. 26-50, corrected per docs/model.md section 5).

Scaled states X = (X1..X9) = (xs, vs, Ch PL, Cv Av, xf, xu, vu, XL, Rh/kappa_w). Design model
(19) with the known nominal input gains b2, b3 (errata E14; b2 = b3 = 1 is the printed design):

  z1 = X1 - X5                                     (26)
  alpha1 = dX5/dt - c1 z1, dX5/dt = -rho_f (X5 - X6)    (30, corrected)
  z_i = X_i - alpha_{i-1}, i = 2, 3, 4             (32, 38, 44, corrected)
  alpha2 = (-z1 - c2 z2 - W2^T h + dalpha1_c) / b2          (36)
  alpha3 = (-b2 z2 - c3 z3 - W3^T h + dalpha2_c) / b3       (42)
  u = (-b3 z3 - c4 z4 - W4^T h + dalpha3_c) / beta_hat      (48, with -c4 z4 of eq. 51)

Lemma 1: dalpha_{i-1}_c = sum_{k<i} (d alpha_{i-1} / d X_k) F_k with F = (X2, b2 X3, b3 X4),
every other argument held fixed. The partial derivatives are written out below by hand (the
chain rule through psi up to psi''' and the RBF gradient and Hessian in X1..X3); the test suite
checks them against complex-step differentiation.

For the unfiltered ANNC the filter flag f = 0 removes the filter (X5 = 0, y = xs).
"""

from __future__ import annotations

from ..numerics.jit import jit
from .filter import phi, psi_derivs
from .layout import B2, B3, C1, C2, C3, C4, DELTA0, FILTERED, KAPPA_RH, KAPPA_ST
from .rbf import basis, output, weighted


@jit(inline="always")
def control_law(X, w, beta_hat, p, h, g):
    """The backstepping chain at the scaled state X (9) with weights w (15: W2, W3, W4).

    h (5) and g (15) are work buffers of X's dtype; on return h holds h(zeta).
    Returns (u [mA], z1, z2, z3, z4, alpha1, alpha2, alpha3, dalpha1_c, dalpha2_c,
    dalpha3_c, rho_f, dX5/dt).
    """
    f = p[FILTERED]
    b2 = p[B2]
    b3 = p[B3]
    c1 = p[C1]
    c2 = p[C2]
    c3 = p[C3]
    c4 = p[C4]
    x1 = X[0]
    x2 = X[1]
    x3 = X[2]
    x4 = X[3]
    x5 = X[4]
    x6 = X[5]
    # filter, eq. 15 (for the ANNC, f = 0: no filter)
    psi0, psi1, psi2, psi3 = psi_derivs(x1 - x6, p)
    kst = f * p[KAPPA_ST]
    rho = p[DELTA0] + kst * psi0 + f * p[KAPPA_RH] * phi(X[7], p)
    e = x5 - x6
    dx5 = -f * rho * e
    # step 1
    z1 = x1 - x5
    alpha1 = dx5 - c1 * z1
    a11 = -kst * psi1 * e - c1  # d alpha1 / d X1
    da11 = -kst * psi2 * e  # d2 alpha1 / d X1^2
    d1 = a11 * x2
    z2 = x2 - alpha1
    # networks, eq. 22-23
    basis(X, p, h, g)
    n2, g21, g22, g23, h211, h212, h213, h222, h223, h233 = weighted(w, 0, h, g, p)
    n3, g31, g32, g33, _, _, _, _, _, _ = weighted(w, 5, h, g, p)
    n4 = output(w, 10, h)
    # step 2
    alpha2 = (-z1 - c2 * z2 - n2 + d1) / b2
    a21 = (-1.0 + c2 * a11 - g21 - kst * psi2 * e * x2) / b2
    a22 = (-c2 - g22 + a11) / b2
    a23 = -g23 / b2
    d2 = a21 * x2 + a22 * b2 * x3
    z3 = x3 - alpha2
    # second derivatives of alpha2 in X1..X3
    a21_1 = (c2 * da11 - h211 - kst * psi3 * e * x2) / b2
    a21_2 = (-h212 - kst * psi2 * e) / b2
    a21_3 = -h213 / b2
    a22_1 = (-h212 + da11) / b2
    a22_2 = -h222 / b2
    a22_3 = -h223 / b2
    dd2_1 = a21_1 * x2 + a22_1 * b2 * x3
    dd2_2 = a21_2 * x2 + a21 + a22_2 * b2 * x3
    dd2_3 = a21_3 * x2 + a22_3 * b2 * x3 + a22 * b2
    # step 3
    alpha3 = (-b2 * z2 - c3 * z3 - n3 + d2) / b3
    a31 = (b2 * a11 + c3 * a21 - g31 + dd2_1) / b3
    a32 = (-b2 + c3 * a22 - g32 + dd2_2) / b3
    a33 = (-c3 * (1.0 - a23) - g33 + dd2_3) / b3
    d3 = a31 * x2 + a32 * b2 * x3 + a33 * b3 * x4
    z4 = x4 - alpha3
    # step 4
    u = (-b3 * z3 - c4 * z4 - n4 + d3) / beta_hat
    return u, z1, z2, z3, z4, alpha1, alpha2, alpha3, d1, d2, d3, rho, dx5
