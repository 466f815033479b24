"""The electrohydraulic quarter car (paper eqs. 1-10; docs/model.md sections 1-2).

States of the plant (SI): xs, vs (sprung mass), xu, vu (unsprung mass), PL (load pressure, Pa),
Av (spool valve area, m^2). The valve current u is in mA.
"""

from __future__ import annotations

import math

from ..numerics.jit import jit
from .layout import (
    AP,
    BETA_E,
    CD,
    CS,
    CSF,
    CT,
    CTP,
    DP_EPS,
    FC0,
    FS0,
    K_RELIEF,
    KS,
    KT,
    KU,
    MS,
    MU,
    P_RELIEF,
    PS,
    RHO,
    SIGMA_F,
    TAU_V,
    TIRE_LINEAR,
    U_MAX,
    V_EPS,
    VT,
    W_STATIC,
)

# plant state indices
XS, VS, XU, VU, PL, AV = range(6)
N_PLANT = 6


@jit
def suspension_force(xs, vs, xu, vu, p):
    """F_su = Ks (xs - xu) + Cs (vs - vu), N (eq. 3, damper on the relative velocity)."""
    return p[KS] * (xs - xu) + p[CS] * (vs - vu)


@jit
def friction_force(dv, p):
    """Actuator friction (eq. 5): sigma dv + sgn(dv) [Fc0 + Fs0 exp(-|dv|/Csf)], N.

    sgn is smoothed as tanh(dv / v_eps) so that the integrator does not chatter.
    """
    return p[SIGMA_F] * dv + math.tanh(dv / p[V_EPS]) * (
        p[FC0] + p[FS0] * math.exp(-abs(dv) / p[CSF]))


@jit
def tire_force(xu, vu, xr, vr, p):
    """Dynamic tire force F_Dt = -Kt (xu - xr) - Ct (vu - vr), N (eq. 4), unclipped."""
    return -p[KT] * (xu - xr) - p[CT] * (vu - vr)


@jit
def contact_force(f_dt, p):
    """Tire force on the wheel (eq. 2): max(F_Dt, -W) for the unilateral contact (errata
    E4, the default), F_Dt itself for ``tire_contact = "linear"`` (the tire may pull)."""
    if p[TIRE_LINEAR] > 0.5:
        return f_dt
    return max(f_dt, -p[W_STATIC])


@jit
def tire_outputs(x, xr, vr, f_dt, p, out):
    """The outputs every system reports, out[0:6]: xr, vr (m, m/s), F_Dt (eq. 4, unclipped,
    N), the contact force W + tire force (eq. 2, N), Rh = -F_Dt / W (eq. 11) and ST = xs - xu
    (eq. 8, m)."""
    out[0] = xr
    out[1] = vr
    out[2] = f_dt
    out[3] = p[W_STATIC] + contact_force(f_dt, p)
    out[4] = -f_dt / p[W_STATIC]
    out[5] = x[0] - x[2]


@jit
def valve_flow(av, pl, p):
    """Servovalve flow Q, m^3/s (eq. 9) as a sign-preserving turbulent orifice.

    dP = Ps - PL sgn(Av); Q = Cd Av sgn(dP) sqrt(|dP| / rho), with sgn(dP) sqrt(|dP|)
    smoothed as dP / (dP^2 + dp_eps^2)^(1/4).
    """
    s = 1.0 if av > 0.0 else (-1.0 if av < 0.0 else 0.0)
    dp = p[PS] - pl * s
    return p[CD] * av * dp / math.sqrt(math.sqrt(dp * dp + p[DP_EPS] * p[DP_EPS]) * p[RHO])


@jit
def relief_flow(pl, p):
    """Cross-port relief flow above the cracking pressure (plant option, docs/model.md s. 1)."""
    excess = abs(pl) - p[P_RELIEF]
    if excess <= 0.0:
        return 0.0
    return p[K_RELIEF] * excess * (1.0 if pl > 0.0 else -1.0)


@jit
def saturate_current(u, p):
    """Valve current limit u_max_mA (plant option; the paper does not saturate)."""
    return min(max(u, -p[U_MAX]), p[U_MAX])


@jit
def plant_rhs(x, u, f_dt, p, dx):
    """Right-hand side of the six plant states for valve current u (mA) and the dynamic tire
    force f_dt of eq. 4 (computed once by the caller, who needs it for Rh too); writes dx[0:6].

    Sprung mass (1):   ms dvs/dt = -F_su - F_f + Ap PL
    Unsprung mass (2): mu dvu/dt =  F_su + F_f - Ap PL + max(F_Dt, -W)
    Pressure (9):      Vt/(2 beta_e) dPL/dt = Q - Ap (vs - vu) - Ctp PL  (- relief flow)
    Valve (10):        tau_v dAv/dt = -Av + Ku u
    """
    xs = x[XS]
    vs = x[VS]
    xu = x[XU]
    vu = x[VU]
    pl = x[PL]
    av = x[AV]
    f_su = suspension_force(xs, vs, xu, vu, p)
    f_f = friction_force(vs - vu, p)
    f_c = contact_force(f_dt, p)
    f_act = p[AP] * pl
    dx[XS] = vs
    dx[VS] = (-f_su - f_f + f_act) / p[MS]
    dx[XU] = vu
    dx[VU] = (f_su + f_f - f_act + f_c) / p[MU]
    q = valve_flow(av, pl, p) - relief_flow(pl, p)
    dx[PL] = 2.0 * p[BETA_E] / p[VT] * (q - p[AP] * (vs - vu) - p[CTP] * pl)
    dx[AV] = (-av + p[KU] * saturate_current(u, p)) / p[TAU_V]
