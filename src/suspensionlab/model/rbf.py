"""Gaussian radial-basis-function networks (paper eqs. 21-23).

h_j(zeta) = exp(-sum_k (zeta_k - c_jk)^2 / (2 b_k^2)),  j = 1..5, k = 1..9     (22)
f_hat = W^T h(zeta)                                                          (23)

The backstepping needs, besides W^T h, its gradient and Hessian in the first three inputs
(X1, X2, X3): dh_j/dzeta_k = h_j g_jk with g_jk = -(zeta_k - c_jk) / b_k^2, and
d2h_j/dzeta_k dzeta_l = h_j (g_jk g_jl - delta_kl / b_k^2).
"""

from __future__ import annotations

import numpy as np

from ..numerics.jit import jit
from .layout import N_INPUTS, N_NODES, RBF_B, RBF_C


@jit(inline="always")
def basis(zeta, p, h, g):
    """Fill h[j] = h_j(zeta) (eq. 22) and g[3 j + k] = d log h_j / d zeta_k for k < 3."""
    for j in range(N_NODES):
        s = 0.0 * zeta[0]
        for k in range(N_INPUTS):
            b = p[RBF_B + k]
            d = zeta[k] - p[RBF_C + j * N_INPUTS + k]
            s += d * d / (2.0 * b * b)
            if k < 3:
                g[3 * j + k] = -d / (b * b)
        h[j] = np.exp(-s)


@jit(inline="always")
def weighted(w, off, h, g, p):
    """W^T h, its gradient (3) and Hessian (6: 11, 12, 13, 22, 23, 33) in X1..X3."""
    n = 0.0 * h[0]
    g1 = 0.0 * h[0]
    g2 = 0.0 * h[0]
    g3 = 0.0 * h[0]
    h11 = 0.0 * h[0]
    h12 = 0.0 * h[0]
    h13 = 0.0 * h[0]
    h22 = 0.0 * h[0]
    h23 = 0.0 * h[0]
    h33 = 0.0 * h[0]
    ib1 = 1.0 / (p[RBF_B] * p[RBF_B])
    ib2 = 1.0 / (p[RBF_B + 1] * p[RBF_B + 1])
    ib3 = 1.0 / (p[RBF_B + 2] * p[RBF_B + 2])
    for j in range(N_NODES):
        wh = w[off + j] * h[j]
        a1 = g[3 * j]
        a2 = g[3 * j + 1]
        a3 = g[3 * j + 2]
        n += wh
        g1 += wh * a1
        g2 += wh * a2
        g3 += wh * a3
        h11 += wh * (a1 * a1 - ib1)
        h12 += wh * a1 * a2
        h13 += wh * a1 * a3
        h22 += wh * (a2 * a2 - ib2)
        h23 += wh * a2 * a3
        h33 += wh * (a3 * a3 - ib3)
    return n, g1, g2, g3, h11, h12, h13, h22, h23, h33


@jit(inline="always")
def output(w, off, h):
    """W^T h (eq. 23) for the weights w[off:off+5]."""
    n = 0.0 * h[0]
    for j in range(N_NODES):
        n += w[off + j] * h[j]
    return n
