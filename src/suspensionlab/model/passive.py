"""The passive quarter car: spring, damper and tire, no actuator and no actuator friction.

States: xs, vs, xu, vu (SI). Equations (1)-(4) with Ap PL = 0 and F_f = 0.
"""

from __future__ import annotations

from ..numerics.jit import jit
from ..road.profile import road_eval
from .layout import MS, MU
from .plant import contact_force, suspension_force, tire_force, tire_outputs

STATE_NAMES = ("xs", "vs", "xu", "vu")
OUTPUT_NAMES = ("xr", "vr", "F_Dt", "F_contact", "Rh", "ST", "as")
N_STATES = 4
N_WORK = 1


@jit
def rhs(t, ts, x, p, road, dx, wk):
    """dx/dt of the passive quarter car (eqs. 1-4 without actuator)."""
    xr, vr = road_eval(t, ts, road[0], road[1], road[2], road[3])
    f_su = suspension_force(x[0], x[1], x[2], x[3], p)
    f_c = contact_force(tire_force(x[2], x[3], xr, vr, p), p)
    dx[0] = x[1]
    dx[1] = -f_su / p[MS]
    dx[2] = x[3]
    dx[3] = (f_su + f_c) / p[MU]


@jit
def outputs(t, x, p, road, out):
    """Derived signals at time t: xr, vr, F_Dt, contact force W + F_tire, Rh (eq. 11), ST, as."""
    xr, vr = road_eval(t, t, road[0], road[1], road[2], road[3])
    f_dt = tire_force(x[2], x[3], xr, vr, p)
    f_su = suspension_force(x[0], x[1], x[2], x[3], p)
    tire_outputs(x, xr, vr, f_dt, p, out)
    out[6] = -f_su / p[MS]
