"""Flat float64 layouts that carry parameters into the compiled code.

Numba reads module-level integers as compile-time constants, so indexing ``p[MS]`` costs
nothing. :func:`pack` is the one place a :class:`~suspensionlab.model.params.Params` becomes a
vector.
"""

from __future__ import annotations

import math

import numpy as np

from .gains import GAINS, MAX_GAINS
from .params import ParameterError, Params

# quarter car and actuator
MS, MU, KS, CS, KT, CT, G, PS, BETA_E, CD, VT, AP, CTP, RHO, TAU_V, KU = range(16)
SIGMA_F, FC0, FS0, CSF, V_EPS, DP_EPS, P_RELIEF, K_RELIEF, U_MAX = range(16, 25)
ST_C, ST_E, W_STATIC, XUS = range(25, 29)
# filter and landing tire
DELTA0, M1, M2, M3, M4, N1, N2, KAPPA_W, KAPPA_ST, KAPPA_RH = range(29, 39)
# backstepping
C1, C2, C3, C4, GAMMA2, GAMMA3, GAMMA4, SIGMA2, SIGMA3, SIGMA4 = range(39, 49)
MU_BETA, CH, CV, B2, B3, BETA_MIN, BETA_MAX, FILTERED = range(49, 57)
RBF_C = 57  # 5 x 9 centres, row-major (node, input)
RBF_B = RBF_C + 45  # 9 widths
N_NODES = 5
N_INPUTS = 9
N_P = RBF_B + N_INPUTS

BIG = 1e300  # stands for "no limit" inside compiled code


def rbf_centers_widths(prm: Params) -> tuple[np.ndarray, np.ndarray]:
    """RBF centres (5 x 9) and widths (9) in force (eq. 22; defaults documented in params)."""
    r = np.asarray(prm.rbf_range, dtype=float)
    centers = (np.linspace(-1.0, 1.0, N_NODES)[:, None] * r[None, :]
               if prm.rbf_centers is None else np.asarray(prm.rbf_centers, dtype=float))
    widths = r.copy() if prm.rbf_widths is None else np.asarray(prm.rbf_widths, dtype=float)
    return centers, widths


def pack(prm: Params, filtered: bool = True) -> np.ndarray:
    """The parameter vector of the compiled right-hand sides."""
    p = np.zeros(N_P_EXT)
    for idx, name in ((MS, "ms"), (MU, "mu"), (KS, "Ks"), (CS, "Cs"), (KT, "Kt"), (CT, "Ct"),
                      (G, "g"), (PS, "Ps"), (BETA_E, "beta_e"), (CD, "Cd"), (VT, "Vt"),
                      (AP, "Ap"), (CTP, "Ctp"), (RHO, "rho"), (TAU_V, "tau_v"), (KU, "Ku"),
                      (SIGMA_F, "sigma_f"), (FC0, "Fc0"), (FS0, "Fs0"), (CSF, "Csf"),
                      (V_EPS, "v_eps"), (DP_EPS, "dp_eps"), (K_RELIEF, "K_relief"),
                      (ST_C, "ST_C"), (ST_E, "ST_E"), (DELTA0, "delta0"), (M1, "m1"),
                      (M2, "m2"), (M3, "m3"), (M4, "m4"), (N1, "n1"), (N2, "n2"),
                      (KAPPA_W, "kappa_w"), (KAPPA_ST, "kappa_st"), (KAPPA_RH, "kappa_Rh"),
                      (C1, "c1"), (C2, "c2"), (C3, "c3"), (C4, "c4"), (GAMMA2, "Gamma2"),
                      (GAMMA3, "Gamma3"), (GAMMA4, "Gamma4"), (SIGMA2, "sigma2"),
                      (SIGMA3, "sigma3"), (SIGMA4, "sigma4"), (MU_BETA, "mu_beta"),
                      (CH, "Ch"), (CV, "Cv")):
        p[idx] = getattr(prm, name)
    p[P_RELIEF] = BIG if prm.P_relief is None else prm.P_relief
    p[U_MAX] = BIG if prm.u_max_mA is None else prm.u_max_mA
    p[W_STATIC] = prm.W
    p[XUS] = prm.Xus
    p[B2] = prm.b2
    p[B3] = prm.b3
    p[BETA_MIN], p[BETA_MAX] = prm.beta_bounds
    p[FILTERED] = 1.0 if filtered else 0.0
    p[TIRE_LINEAR] = 1.0 if prm.tire_contact == "linear" else 0.0
    centers, widths = rbf_centers_widths(prm)
    p[RBF_C:RBF_C + 45] = centers.ravel()
    p[RBF_B:RBF_B + N_INPUTS] = widths
    bad = [i for i in range(N_P) if not math.isfinite(p[i])]
    if bad:  # unreachable within the bounds of Params; a clear refusal if a bound is widened
        name, inputs = _DERIVED.get(bad[0], (f"entry {bad[0]}", "the parameters"))
        raise ParameterError(f"derived quantity {name} = {p[bad[0]]} is not finite; it comes "
                             f"from {inputs}: bring them closer to their defaults")
    return p


# derived entries of the vector and the fields they come from (for pack's message)
_DERIVED = {W_STATIC: ("W", "ms, mu, g"), XUS: ("Xus", "ms, mu, g, Kt"),
            B2: ("b2", "Ap, ms, Ch"), B3: ("b3", "beta_e, Cd, Ps, rho, Ch, Vt, Cv"),
            BETA_MIN: ("beta_min", "Cv, Ku_min, tau_v"),
            BETA_MAX: ("beta_max", "Cv, Ku_max, tau_v")}

U_EXT = N_P  # valve current (mA) held by a sampled-data controller, read by the open-loop plant
# gains of the baseline controllers (filled by their own pack, suspensionlab.controllers)
C_SKY, C_GND, K_P, K_A, KU_NOM = range(N_P + 1, N_P + 6)
LIN_K = N_P + 6  # 6 state-feedback gains of the LQR, mA per SI unit
TIRE_LINEAR = LIN_K + 6  # 1.0: tire_contact = "linear" (the tire may pull), 0.0: unilateral
# H-infinity controller (controllers/hinf.py): Ac (n x n), Bc (n x 4), Cc (n), Dc (4) of an
# order n <= HINF_N_MAX linear controller, row-major
HINF = TIRE_LINEAR + 1
HINF_N_MAX = 8
# then the running controller's own gains (suspensionlab.model.gains): p[GAINS:GAINS + n]
assert HINF + HINF_N_MAX * (HINF_N_MAX + 5) + 4 == GAINS, "gains.GAINS must follow HINF"
N_P_EXT = GAINS + MAX_GAINS

# The road preview (hardware option preview_m, docs/predictive.md): a controller that reads
# it packs a vector longer than N_P_EXT, and the ECU loop writes the previewed road there at
# every sample. p[PV_RATE] is the sample rate the controller was designed at (Hz; 0: it
# reads no preview), p[PV_N] the number of samples previewed now, p[PV0 + j] the road
# velocity vr (m/s) over sample k + j, j < p[PV_N] (zero beyond: the unknown road is taken
# at its zero mean).
PV_RATE = N_P_EXT
PV_N = N_P_EXT + 1
PV0 = N_P_EXT + 2
#: The most samples of road a controller can take as preview.
PV_MAX = 400
#: The first free entry after the preview block (a preview controller's own arrays follow).
N_P_PV = PV0 + PV_MAX
