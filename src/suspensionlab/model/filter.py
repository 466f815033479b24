"""Nonlinear control filter (paper eqs. 15-17; docs/model.md section 4).

dxf/dt = -rho_f (xf - xu),   rho_f = delta0 + kappa_st psi(ST) + kappa_Rh phi(XL)   (15)

psi(ST) (16) is zero on the dead band m2 <= ST <= m3 and grows as the fourth power outside it,
so psi and its first three derivatives are continuous (the exact Lemma-1 terms of the
backstepping need psi up to its third derivative). phi(XL) (17) is applied always: XL relaxes
to 0 outside the landing band, which keeps rho_f continuous (errata E11, E12). rho_f itself
is formed where psi's derivatives are needed too: the control law (backstepping.py) and the
zero dynamics.
"""

from __future__ import annotations

from ..numerics.jit import jit
from .layout import M1, M2, M3, M4, N1, N2


@jit(inline="always")
def psi_derivs(st, p):
    """psi(ST) of eq. 16 and its first three derivatives with respect to ST (m)."""
    if st.real < p[M2]:
        s = 1.0 / p[M1]
        r = (st - p[M2]) * s
    elif st.real > p[M3]:
        s = 1.0 / p[M4]
        r = (st - p[M3]) * s
    else:
        return 0.0 * st, 0.0 * st, 0.0 * st, 0.0 * st
    r2 = r * r
    return r2 * r2, 4.0 * r2 * r * s, 12.0 * r2 * s * s, 24.0 * r * s * s * s


@jit(inline="always")
def phi(xl, p):
    """phi(XL) = ((XL + n2) / n1)^4 (eq. 17)."""
    r = (xl + p[N2]) / p[N1]
    r2 = r * r
    return r2 * r2
