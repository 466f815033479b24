"""``mpc`` and ``mpc_preview``: constrained linear MPC on the linearised electrohydraulic plant.

Design model: the LQ preview controller's (controllers/preview.py): the LQR's model
(eqs. 1-10 linearised at rest) discretised at the ECU's period T, with the road velocity
over the next PV_MAX samples as a shift register, xi = (z, w_0 .. w_{PV_MAX-1}).

**Pre-stabilised, dual-mode formulation** (Rossiter, Kouvaritakis and Rice, Automatica
34(1):65-73, 1998; Scokaert and Rawlings, IEEE TAC 43(8):1163-1169, 1998). The current is
the LQ preview law plus a correction v the QP chooses::

    u_k = -Kx z_k - sum_j Kw_j w_{k+j} + v_k

With P the Riccati solution of the augmented problem and v = 0 beyond the horizon, the
infinite-horizon cost of the LQ preview design is exactly J = xi' P xi + r_bar sum_k v_k^2
(r_bar = R T + Bd' P Bd): the cross terms vanish because the law is optimal. So the QP's
cost is diagonal in v, its unconstrained optimum is v = 0 (the MPC *is* the LQ preview
controller while no constraint is near), and the constraints alone make it act. v is
blocked (piecewise constant on blocks of 1, 1, 2, 4, ... samples over ``HORIZON_S``), and the
constraints are imposed at ``N_CHECK`` times spread geometrically over the horizon (and the
current at the present sample):

- travel ST_C <= xs - xu <= ST_E (times ``mpc_margin``);
- dynamic tire load F_Dt = -Kt (xu - xr) - Ct (vu - vr) >= -W (times ``mpc_margin``): no
  liftoff;
- |PL| <= Ps (times ``mpc_margin``);
- |u| <= u_max (the rated current, hard).

The state constraints are soft: one slack per constraint family (travel up, travel down,
tire, PL up, PL down) with a linear and a quadratic penalty (an exact penalty: a slack is
non-zero only where the hard problem has no solution), so the QP always has one; the current
bound is hard, and always feasible because v is free. Rows are scaled by their limit.

Solved by DAQP (controllers/qp.py) inside the compiled law, once per call. ``mpc`` takes the
future road as zero (no preview); ``mpc_preview`` reads the preview the ECU writes into its
vector (hardware option ``preview_m``, :mod:`suspensionlab.hardware.preview`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.gains import GainSet, gain, gain_values
from ..model.layout import N_P_PV, PV0, PV_MAX, PV_N, PV_RATE, pack
from ..model.params import Params
from ..model.valve import rated_current_mA
from ..numerics.jit import jit
from .base import Controller, Law
from .lqr import MEASURES
from .preview import PreviewDesign, preview_design
from .qp import QP_INF, check_solver, solve_qp
from .registry import register

#: The prediction horizon, s: the 0.25 s preview and the body's half-period after a bump.
HORIZON_S = 0.3
#: Times (geometrically spread over the horizon) at which the constraints are imposed.
N_CHECK = 24
#: Constraint families with a slack: travel up, travel down, tire load, PL up, PL down.
N_SLACK = 5
#: Exact-penalty weights of a slack (per unit of the limit): linear, quadratic.
RHO_LINEAR = 1e5
RHO_QUADRATIC = 1e7
N_XI = 6 + PV_MAX
#: Scratch of the law: v_0, exit flag, then the last call's t, y[0:7], u and preview length.
N_WORK = 12

# the vector: KX, KW (the LQ preview law), then the QP's data
KX = N_P_PV
KW = KX + 6
PV_ON = KW + PV_MAX  # 1.0: read the preview (mpc_preview)
Q_N = PV_ON + 1  # variables
Q_ROWS = Q_N + 1  # general constraints
Q_SLACK0 = Q_ROWS + 1  # the first slack's index among the variables (= number of blocks)
Q_H = Q_SLACK0 + 1


class MPCGains(GainSet):
    """The MPC's cost (Bryson's rule, as the LQR's) and constraint margin."""

    mpc_accel_max: float = gain(1.0, "m/s^2", 1e-3, 1e3,
                                "acceptable body acceleration (Bryson's rule)")
    mpc_travel_max: float = gain(0.1, "m", 1e-4, 1.0,
                                 "acceptable suspension travel in the cost (the limits are "
                                 "constraints)")
    mpc_tire_max: float = gain(0.03, "m", 1e-5, 1.0, "acceptable dynamic tire deflection")
    mpc_u_ref_mA: float = gain(1.0, "mA", 1e-3, 1e4, "acceptable valve current")
    mpc_rate_hz: float = gain(1000.0, "Hz", 10.0, 1e5,
                              "the ECU rate the discrete design is made for (= rate_hz)")
    mpc_margin: float = gain(0.9, "-", 0.1, 1.0,
                             "share of the travel, tire-load and pressure limits planned for")


@dataclass(frozen=True)
class MPCDesign:
    """The MPC's data (module docstring).

    Attributes
    ----------
    lq : PreviewDesign
        The pre-stabilising LQ preview design.
    blocks : ndarray of int
        The lengths of the blocks of v, samples.
    checks : ndarray of int
        The samples ahead at which the state constraints are imposed.
    H : ndarray, shape (n, n)
        The QP's Hessian over (v blocks, slacks).
    f : ndarray, shape (n,)
        Its linear term.
    G : ndarray, shape (rows, n)
        The constraint rows over (v blocks, slacks): G theta <= b - M xi.
    M : ndarray, shape (rows, 6 + PV_MAX)
        Their dependence on the augmented state xi.
    b : ndarray, shape (rows,)
        Their bounds (scaled: the margin, or 1 for the current).
    u_max : float
        The current bound, mA.
    """

    lq: PreviewDesign
    blocks: np.ndarray
    checks: np.ndarray
    H: np.ndarray
    f: np.ndarray
    G: np.ndarray
    M: np.ndarray
    b: np.ndarray
    u_max: float

    @property
    def n(self) -> int:
        """Number of QP variables."""
        return self.H.shape[0]

    def qp(self, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The QP at the augmented state xi: (H, f, G, h) of min 0.5 t'Ht + f't, G t <= h,
        slacks >= 0 (rows of G after the first len(h)), for a reference solver.

        Parameters
        ----------
        xi : ndarray, shape (6 + PV_MAX,)
            z = (xs - xu, vs, xu - xr, vu, PL, Av) and the previewed road velocities.
        """
        h = self.b - self.M @ xi
        nb = self.blocks.size
        S = np.zeros((N_SLACK, self.n))
        S[:, nb:] = -np.eye(N_SLACK)
        return self.H, self.f, np.vstack([self.G, S]), np.concatenate([h, np.zeros(N_SLACK)])


def blocking(n_horizon: int) -> np.ndarray:
    """Block lengths 1, 1, 2, 4, ... summing to n_horizon (the last one cut).

    Parameters
    ----------
    n_horizon : int
        The horizon, samples.
    """
    out = [1]
    while sum(out) < n_horizon:
        out.append(min(out[-1] * 2 if len(out) > 1 else 1, n_horizon - sum(out)))
    return np.array(out, dtype=int)


def mpc_design(prm: Params, g: MPCGains) -> MPCDesign:
    """The MPC's matrices (module docstring) for the parameters and gains.

    Parameters
    ----------
    prm : Params
        The plant's parameters (the limits ST_C, ST_E, W, Ps and the rated current: the
        valve's rating, or ``u_max_mA`` where set).
    g : MPCGains
        The cost and margin.

    Returns
    -------
    MPCDesign
    """
    lq = preview_design(prm, g.mpc_accel_max, g.mpc_travel_max, g.mpc_tire_max,
                        g.mpc_u_ref_mA, g.mpc_rate_hz, PV_MAX, who="mpc")
    ts = lq.ts
    nh = max(2, int(round(HORIZON_S / ts)))
    blocks = blocking(nh)
    nb = blocks.size
    block_of = np.repeat(np.arange(nb), blocks)
    checks = np.unique(np.round(np.geomspace(1, nh, N_CHECK)).astype(int))
    # the closed loop under the LQ preview law: xi+ = Phi xi + Gam v
    Phi = np.zeros((N_XI, N_XI))
    Phi[:6, :6] = lq.Ad - np.outer(lq.Bd, lq.Kx)
    Phi[:6, 6:] = -np.outer(lq.Bd, lq.Kw)
    Phi[:6, 6] += lq.Ed
    Phi[6:-1, 7:] = np.eye(PV_MAX - 1)
    Kaug = np.concatenate([lq.Kx, lq.Kw])
    # rows of [I 0] Phi^i (state) and Kaug Phi^i (law), i = 0 .. nh
    X = np.empty((nh + 1, 6, N_XI))
    Ku = np.empty((nh + 1, N_XI))
    X[0] = np.eye(6, N_XI)
    Ku[0] = Kaug
    for i in range(nh):
        X[i + 1] = X[i] @ Phi
        Ku[i + 1] = Ku[i] @ Phi
    resp_x = X[:, :, :6] @ lq.Bd  # (nh + 1, 6): [I 0] Phi^m Gam
    resp_u = Ku[:, :6] @ lq.Bd  # Kaug Phi^m Gam
    kt, ct, W = prm.Kt, prm.Ct, prm.W
    c_tire = np.zeros(6)
    c_tire[2], c_tire[3] = kt, ct  # -F_Dt = Kt (xu - xr) + Ct (vu - vr)
    fam = [(np.eye(6)[0] / prm.ST_E, 0), (np.eye(6)[0] / prm.ST_C, 1),  # ST_C < 0
           (c_tire / W, 2), (np.eye(6)[4] / prm.Ps, 3), (-np.eye(6)[4] / prm.Ps, 4)]
    u_max = float(prm.u_max_mA) if prm.u_max_mA is not None else rated_current_mA(prm)
    n = nb + N_SLACK
    G_rows, M_rows, b_rows = [], [], []

    def v_rows(i: int, resp: np.ndarray) -> np.ndarray:
        # sum over l < i of resp[i - 1 - l] v_{block(l)}
        r = np.zeros(n)
        if i > 0:
            np.add.at(r, block_of[:i], resp[i - 1::-1][:i])
        return r

    for i in checks:
        for c, s in fam:
            gr = v_rows(i, resp_x @ c)
            gr[nb + s] = -1.0
            mr = c @ X[i]
            if s == 2 and i < PV_MAX:  # the tire's damper sees the road velocity w_i
                mr = mr.copy()
                mr[6 + i] -= ct / W
            G_rows.append(gr)
            M_rows.append(mr)
            b_rows.append(g.mpc_margin)
    for i in np.concatenate([[0], checks[checks < nh]]):
        gr = -v_rows(i, resp_u)
        gr[block_of[i]] += 1.0
        for sign in (1.0, -1.0):
            G_rows.append(sign * gr / u_max)
            M_rows.append(-sign * Ku[i] / u_max)
            b_rows.append(1.0)
    H = np.zeros((n, n))
    H[np.arange(nb), np.arange(nb)] = 2.0 * blocks  # r_bar sum v^2, divided by r_bar
    H[np.arange(nb, n), np.arange(nb, n)] = 2.0 * RHO_QUADRATIC
    f = np.concatenate([np.zeros(nb), np.full(N_SLACK, RHO_LINEAR)])
    return MPCDesign(lq, blocks, checks, H, f, np.array(G_rows), np.array(M_rows),
                     np.array(b_rows), u_max)


def layout(d: MPCDesign) -> dict[str, int]:
    """Where the QP's arrays sit in the vector (after ``Q_H``): H, f, G, M, b.

    Parameters
    ----------
    d : MPCDesign
        The design.
    """
    n, rows = d.n, d.b.size
    o = {"H": Q_H}
    o["f"] = o["H"] + n * n
    o["G"] = o["f"] + n
    o["M"] = o["G"] + rows * n
    o["b"] = o["M"] + rows * N_XI
    o["end"] = o["b"] + rows
    return o


@jit
def mpc_solve(y, p, theta):
    """The MPC's QP at the measurements y, solved by DAQP; theta is written.

    Parameters
    ----------
    y : ndarray, shape (8,)
        xs, vs, xu, vu, PL, Av, xr, (vr) (SI).
    p : ndarray
        The MPC's vector (:func:`parameter_pack`).
    theta : ndarray
        Written: the v blocks (mA) and the slacks.

    Returns
    -------
    u_lq, flag : float, int
        The LQ preview law's current (mA) and DAQP's exit flag.
    """
    n = int(p[Q_N])
    rows = int(p[Q_ROWS])
    nb = int(p[Q_SLACK0])
    o_h = Q_H
    o_f = o_h + n * n
    o_g = o_f + n
    o_m = o_g + rows * n
    o_b = o_m + rows * (6 + PV_MAX)
    xi = np.zeros(6 + PV_MAX)
    xi[0] = y[0] - y[2]
    xi[1] = y[1]
    xi[2] = y[2] - y[6]
    xi[3] = y[3]
    xi[4] = y[4]
    xi[5] = y[5]
    n_pv = 0
    if p[PV_ON] > 0.5:
        n_pv = min(int(p[PV_N]), PV_MAX)
        for j in range(n_pv):
            xi[6 + j] = p[PV0 + j]
    u_lq = 0.0
    for j in range(6 + n_pv):
        u_lq -= p[KX + j] * xi[j]  # KW follows KX
    m = n + rows
    bu = np.empty(m)
    bl = np.empty(m)
    for j in range(nb):
        bu[j] = QP_INF
        bl[j] = -QP_INF
    for j in range(nb, n):
        bu[j] = QP_INF
        bl[j] = 0.0
    for r in range(rows):
        s = p[o_b + r]
        base = o_m + r * (6 + PV_MAX)
        for j in range(6 + n_pv):
            s -= p[base + j] * xi[j]
        bu[n + r] = s
        bl[n + r] = -QP_INF
    flag = solve_qp(n, n, p[o_h:o_f], p[o_f:o_g], p[o_g:o_m], bu, bl, theta)
    return u_lq, flag


@jit
def law(t, y, xc, p, dxc, wk):
    """u = the LQ preview law + the QP's first correction v_0, mA (module docstring); the
    LQ preview law alone if the QP fails. wk[0] = v_0 (mA), wk[1] = DAQP's exit flag; a
    second call at the same time and measurements (the ECU loop's record, then its step)
    returns the first one's current without solving again.

    Parameters
    ----------
    t : float
        Time, s (unused).
    y : ndarray, shape (8,)
        The measurements xs, vs, xu, vu, PL, Av, xr, vr (SI); vr is not measured (NaN).
    xc : ndarray, shape (0,)
        The controller's states (none).
    p : ndarray
        The MPC's vector (:func:`parameter_pack`).
    dxc : ndarray, shape (0,)
        Their derivatives (none to write).
    wk : ndarray, shape (N_WORK,)
        Written: v_0, the exit flag, then the time, measurements and current of this call.

    Returns
    -------
    float
        The valve current u, mA.
    """
    same = wk[2] == t and wk[11] == p[PV_N]
    for i in range(7):
        same = same and wk[3 + i] == y[i]
    if same:
        return wk[10]
    theta = np.zeros(int(p[Q_N]))
    u_lq, flag = mpc_solve(y, p, theta)
    v0 = theta[0] if (flag == 1 or flag == 2) else 0.0
    wk[0] = v0
    wk[1] = flag
    wk[2] = t
    for i in range(7):
        wk[3 + i] = y[i]
    wk[10] = u_lq + v0
    wk[11] = p[PV_N]
    return u_lq + v0


@jit
def signals(t, y, xc, dxc, p, wk, out):
    """The QP's correction v_0 (mA) and DAQP's exit flag, as the law left them in wk.

    Parameters
    ----------
    t : float
        Time, s.
    y : ndarray, shape (8,)
        The measurements.
    xc : ndarray, shape (0,)
        The controller's states (none).
    dxc : ndarray, shape (0,)
        Their derivatives (none).
    p : ndarray
        The parameter vector.
    wk : ndarray, shape (N_WORK,)
        The law's scratch.
    out : ndarray, shape (2,)
        Written: mpc_v (mA), mpc_flag.
    """
    out[0] = wk[0]
    out[1] = wk[1]


def _no_state(prm) -> np.ndarray:
    """No controller states.

    Parameters
    ----------
    prm : Params
        The parameters (unused).
    """
    return np.zeros(0)


_DESIGNS: dict[tuple[str, Params], MPCDesign] = {}


def design_of(name: str, prm: Params) -> MPCDesign:
    """The design of controller ``name`` (``mpc`` or ``mpc_preview``) for ``prm`` (cached).

    Parameters
    ----------
    name : str
        The controller, whose ``mpc_*`` gains are read from ``prm``.
    prm : Params
        The parameters of the run.
    """
    key = (name, prm)
    if not _DESIGNS:  # once per process, at the first design (not at import: cold start)
        check_solver()
    if key not in _DESIGNS:
        if len(_DESIGNS) > 16:
            _DESIGNS.clear()
        _DESIGNS[key] = mpc_design(prm, gain_values(MPCGains, name, prm.gains))
    return _DESIGNS[key]


def packer(name: str, reads_preview: bool):
    """The ``pack`` of controller ``name``: the plant's vector, the preview block, the LQ
    preview law and the QP's data (:func:`layout`).

    Parameters
    ----------
    name : str
        ``mpc`` or ``mpc_preview``.
    reads_preview : bool
        Whether the law reads the preview block.
    """

    def parameter_pack(prm: Params) -> np.ndarray:
        d = design_of(name, prm)
        o = layout(d)
        p = np.zeros(o["end"])
        base = pack(prm)
        p[:base.size] = base
        p[PV_RATE] = 1.0 / d.lq.ts
        p[KX:KX + 6] = d.lq.Kx
        p[KW:KW + PV_MAX] = d.lq.Kw
        p[PV_ON] = 1.0 if reads_preview else 0.0
        p[Q_N], p[Q_ROWS], p[Q_SLACK0] = d.n, d.b.size, d.blocks.size
        p[o["H"]:o["f"]] = d.H.ravel()
        p[o["f"]:o["G"]] = d.f
        p[o["G"]:o["M"]] = d.G.ravel()
        p[o["M"]:o["b"]] = d.M.ravel()
        p[o["b"]:o["end"]] = d.b
        return p

    parameter_pack.__doc__ = f"""The vector of ``{name}`` (:func:`packer`).

        Parameters
        ----------
        prm : Params
            The parameters of the run.
        """
    return parameter_pack


for _name, _pv, _what in (("mpc", False, "constrained linear MPC (travel, tire load, PL, "
                           "rated current) around an LQR, solved by DAQP at every sample"),
                          ("mpc_preview", True, "constrained linear MPC with road preview "
                           "around the LQ preview law, solved by DAQP at every sample")):
    register(Controller(_name, _what, Law(_name, MEASURES, law, signals, N_WORK), (),
                        ("mpc_v", "mpc_flag"), packer(_name, _pv), _no_state, _no_state,
                        source="Rossiter et al., Automatica 34(1):65-73, 1998 (pre-stabilised "
                        "MPC); Tomizuka 1976 (preview); DAQP: Arnstrom et al., IEEE TAC 2022",
                        tuning="Bryson's rule (mpc_* gains) for the cost; the paper's limits "
                        "as constraints", gains=MPCGains), builtin=True)
