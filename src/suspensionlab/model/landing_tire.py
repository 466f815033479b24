"""Dynamic landing tire (paper eqs. 12-14; docs/model.md section 3).

The scaled road-holding ratio X9 = Rh / kappa_w (eq. 14) is computed algebraically from the
signed road-holding ratio Rh = -F_Dt / W (eq. 11) rather than integrated (errata E10). The
landing position XL obeys eq. 13 with the stable sign of the zero-dynamics form (65):

  dXL/dt = -(Kt/Ct) (XL - kappa_w Xus (min(X9, 1/kappa_w) - 1))   for X9 >= 1
  dXL/dt = -(Kt/Ct) XL                                           for X9 <  1
"""

from __future__ import annotations

from ..numerics.jit import jit
from .layout import CT, KAPPA_W, KT, W_STATIC, XUS


@jit(inline="always")
def road_holding_ratio(f_dt, p):
    """Signed road-holding ratio Rh = -F_Dt / W (eq. 11); Rh >= 1 is liftoff."""
    return -f_dt / p[W_STATIC]


@jit(inline="always")
def x9(rh, p):
    """Scaled road-holding ratio X9 = Rh / kappa_w (eq. 14)."""
    return rh / p[KAPPA_W]


@jit(inline="always")
def landing_rate(xl, x9v, p):
    """dXL/dt of eq. 13 (stable sign of eq. 65; relaxes to 0 outside the band), m/s."""
    k = p[KT] / p[CT]
    if x9v >= 1.0:
        target = p[KAPPA_W] * p[XUS] * (min(x9v, 1.0 / p[KAPPA_W]) - 1.0)
        return -k * (xl - target)
    return -k * xl
