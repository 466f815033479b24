"""The compiled full car: a rigid body (heave, pitch, roll) on four electrohydraulic corners
(docs/vehicle.md, sections 1-4).

Axes (ISO 8855): x forward, y left, z up, origin at the body's centre of gravity; pitch theta
about y and roll phi about x, right-handed, small angles. The body point above corner i at
(x_i, y_i) moves by (docs/vehicle.md eq. V1)::

    z_i = z - x_i theta + y_i phi        (theta > 0: nose down; phi > 0: left side up)

Every corner is the quarter car of eqs. 1-10 with its sprung-mass coordinates (xs, vs) the
body point's (z_i, dz_i/dt): :func:`suspensionlab.model.plant.plant_rhs` gives the corner's wheel,
pressure and valve rates and its body-side force ``F_i = ms_i dvs_i/dt = -F_su - F_f + Ap PL``
(eq. 1's right-hand side), and the body sums them (eqs. V2-V4)::

    M z''          =  sum F_i
    Iyy theta''    = -sum x_i F_i
    Ixx phi''      =  sum y_i F_i

Displacements are from static equilibrium (the corners' preloads balance the body's weight in
force and moment: :class:`~suspensionlab.vehicle.params.FullCarParams` enforces it), so gravity
does not appear, as in the quarter car.

State vector (SI): z, dz/dt, theta, dtheta/dt, phi, dphi/dt (0-5); per corner i (fl, fr, rl,
rr) xu, vu, PL, Av (6 + 4 i ...); then the controllers' states, corner by corner (22 + NC i).
The passive car has xu, vu per corner only (14 states).

Parameter vector: a header (body mass, inertias, corner positions, the modal skyhook's force
distribution and gains), then each corner's own packed quarter-car vector (the layout of
:mod:`suspensionlab.model.layout`, with its controller's entries), so that every compiled
quarter-car function and every law runs on a corner unchanged.
"""

from __future__ import annotations

import numpy as np

from ..controllers.base import N_MEAS, measure
from ..controllers.skyhook import track_force
from ..model.layout import AP, MS, MU, N_P_EXT, U_EXT, W_STATIC
from ..model.plant import (
    contact_force,
    plant_rhs,
    saturate_current,
    suspension_force,
    tire_force,
)
from ..numerics.jit import jit, specialise
from ..road.profile import road_eval

# body states
Z, VZ, TH, WTH, PH, WPH = range(6)
N_BODY = 6
N_CORNER = 4  # xu, vu, PL, Av per corner (active)
N_CORNER_PASSIVE = 2  # xu, vu
N_ACTIVE = N_BODY + 4 * N_CORNER  # 22

# header of the parameter vector
FC_M, FC_IYY, FC_IXX = 0, 1, 2
FC_X = 3  # 4 corner x positions, m
FC_Y = 7  # 4 corner y positions, m
FC_DIST = 11  # 4 x 3 distribution of modal forces (heave, pitch, roll) to corner forces
FC_CMOD = 23  # c_heave, c_pitch, c_roll
FC_STRIDE = 26  # entries of one corner's slot (N_PC, or more for a predictive design)
FC_DELAY = 27  # front-to-rear axle delay wheelbase / speed, s (0: none; vehicle/wheelbase.py)
FC_HEADER = 32
N_PC = N_P_EXT  # entries of one corner's slot for every design that fits the quarter car's
N_FC_P = FC_HEADER + 4 * N_PC

BODY_OUTPUTS = ("heave_acc", "pitch_acc", "roll_acc")
# per corner, before the controller's signals
CORNER_OUTPUTS = ("xs", "vs", "xr", "vr", "F_Dt", "F_contact", "Rh", "ST", "as", "u")
N_CO = len(CORNER_OUTPUTS)
PASSIVE_CORNER_OUTPUTS = CORNER_OUTPUTS[:-1]
N_PCO = len(PASSIVE_CORNER_OUTPUTS)

# bound per system by `specialise`
CORNER_U = None
CORNER_SIGNALS = None
LAW = None
SIGNALS = None
MEASURED = np.ones(N_MEAS)
NC = 0  # controller states per corner
N_SIG = 0  # controller signals per corner
N_CTRL_WORK = 1
CORE = None
N_WK = 1
PREVIEW = None  # (t, i, p, pc, road): writes corner i's preview block (no_preview: none)


@jit
def corner_slot(p, i):
    """Corner i's packed quarter-car vector: its slot of p[FC_STRIDE] entries after the header.

    Parameters
    ----------
    p : ndarray
        The full car's parameter vector (header, then the corners').
    i : int
        The corner, 0-3 (fl, fr, rl, rr).
    """
    s = int(p[FC_STRIDE])
    return p[FC_HEADER + i * s:FC_HEADER + (i + 1) * s]


@jit
def no_preview(t, i, p, pc, road):
    """No road preview: the corners' controllers read none (every system but the wheelbase
    preview's, vehicle/wheelbase.py).

    Parameters
    ----------
    t : float
        Time, s.
    i : int
        The corner, 0-3 (fl, fr, rl, rr).
    p : ndarray
        The full car's parameter vector (header, then the corners').
    pc : ndarray
        The corner's packed quarter-car parameter vector.
    road : tuple
        The four wheels' road arrays.
    """
    return


@jit
def body_point(x, p, i):
    """Displacement and velocity (m, m/s) of the body point above corner i (eq. V1).

    Parameters
    ----------
    x : ndarray
        The full car's state (module docstring), SI units.
    p : ndarray
        The full car's parameter vector (header, then the corners').
    i : int
        The corner, 0-3 (fl, fr, rl, rr).
    """
    xi = p[FC_X + i]
    yi = p[FC_Y + i]
    return (x[Z] - xi * x[TH] + yi * x[PH], x[VZ] - xi * x[WTH] + yi * x[WPH])


@jit
def body_rates(x, p, fz, mth, mph, dx):
    """Body rows of dx from the summed corner forces (eqs. V2-V4).

    Parameters
    ----------
    x : ndarray
        The full car's state (module docstring), SI units.
    p : ndarray
        The full car's parameter vector (header, then the corners').
    fz : float
        The summed corner forces on the body, N.
    mth, mph : float
        Their pitch and roll moments, N m.
    dx : ndarray
        Written: the body rows of dx/dt.
    """
    dx[Z] = x[VZ]
    dx[VZ] = fz / p[FC_M]
    dx[TH] = x[WTH]
    dx[WTH] = mth / p[FC_IYY]
    dx[PH] = x[WPH]
    dx[WPH] = mph / p[FC_IXX]


@jit
def corner_accelerations(dx, p, out, stride):
    """Body accelerations (out[0:3]) and each corner's body-point acceleration ``as``.

    Parameters
    ----------
    dx : ndarray
        The full car's dx/dt.
    p : ndarray
        The full car's parameter vector (header, then the corners').
    out : ndarray
        Written: heave, pitch and roll accelerations, then each corner's ``as`` (m/s^2).
    stride : int
        Outputs per corner.
    """
    out[0] = dx[VZ]
    out[1] = dx[WTH]
    out[2] = dx[WPH]
    for i in range(4):
        out[3 + i * stride + 8] = dx[VZ] - p[FC_X + i] * dx[WTH] + p[FC_Y + i] * dx[WPH]


def _active_core(t, ts, x, p, road, dx, wk, out, outputs):
    """dx/dt of the full car closed by CORNER_U at every corner; with ``outputs`` also the
    derived signals (BODY_OUTPUTS, then per corner CORNER_OUTPUTS and the controller's)."""
    y = wk[0:N_MEAS]
    xq = wk[N_MEAS:N_MEAS + 6]
    dxq = wk[N_MEAS + 6:N_MEAS + 12]
    n_cw = (wk.shape[0] - N_MEAS - 12) // 4
    fz = 0.0
    mth = 0.0
    mph = 0.0
    stride = N_CO + N_SIG
    for i in range(4):
        pc = corner_slot(p, i)
        # each corner its own scratch: a law that keeps its last call there (the MPC's) must
        # not see another corner's
        cw = wk[N_MEAS + 12 + i * n_cw:N_MEAS + 12 + (i + 1) * n_cw]
        k = N_BODY + N_CORNER * i
        c0 = N_ACTIVE + NC * i
        xs, vs = body_point(x, p, i)
        xq[0] = xs
        xq[1] = vs
        xq[2] = x[k]
        xq[3] = x[k + 1]
        xq[4] = x[k + 2]
        xq[5] = x[k + 3]
        xr, vr, f_dt = measure(t, ts, xq, pc, road[i], MEASURED, y)
        PREVIEW(t, i, p, pc, road)
        u = CORNER_U(t, i, x, y, x[c0:c0 + NC], p, pc, dx[c0:c0 + NC], cw)
        plant_rhs(xq, u, f_dt, pc, dxq)
        f = pc[MS] * dxq[1]  # the corner's force on the body, N (eq. 1's right-hand side)
        fz += f
        mth -= p[FC_X + i] * f
        mph += p[FC_Y + i] * f
        dx[k] = dxq[2]
        dx[k + 1] = dxq[3]
        dx[k + 2] = dxq[4]
        dx[k + 3] = dxq[5]
        if outputs:
            o = 3 + i * stride
            corner_outputs(xs, vs, xq[2], xr, vr, f_dt, pc, out, o)
            out[o + 9] = saturate_current(u, pc)
            CORNER_SIGNALS(t, i, x, y, x[c0:c0 + NC], dx[c0:c0 + NC], p, pc, cw,
                           out[o + N_CO:o + N_CO + N_SIG])
    body_rates(x, p, fz, mth, mph, dx)
    if outputs:
        corner_accelerations(dx, p, out, stride)


@jit
def corner_outputs(xs, vs, xu, xr, vr, f_dt, pc, out, o):
    """A corner's outputs out[o:o+8]: its body point xs, vs (m, m/s), the road xr, vr, F_Dt
    (eq. 4, N), the contact force W + max(F_Dt, -W) (eq. 2, N), Rh = -F_Dt / W (eq. 11) and
    ST = xs - xu (eq. 8, m), as :func:`suspensionlab.model.plant.tire_outputs` for the quarter car.

    Parameters
    ----------
    xs, vs : float
        The body point above the corner, m and m/s.
    xu : float
        The wheel's travel, m.
    xr, vr : float
        The road under the wheel, m and m/s.
    f_dt : float
        The tire force of eq. 4, N (unclipped).
    pc : ndarray
        The corner's packed quarter-car parameter vector.
    out : ndarray
        Written: ``out[o:o + 8]``.
    o : int
        The corner's first output.
    """
    out[o] = xs
    out[o + 1] = vs
    out[o + 2] = xr
    out[o + 3] = vr
    out[o + 4] = f_dt
    out[o + 5] = pc[W_STATIC] + contact_force(f_dt, pc)
    out[o + 6] = -f_dt / pc[W_STATIC]
    out[o + 7] = xs - xu


def _passive_core(t, ts, x, p, road, dx, wk, out, outputs):
    """dx/dt of the passive full car (eqs. 1-4 without actuator at every corner)."""
    fz = 0.0
    mth = 0.0
    mph = 0.0
    for i in range(4):
        pc = corner_slot(p, i)
        k = N_BODY + N_CORNER_PASSIVE * i
        xs, vs = body_point(x, p, i)
        xr, vr = road_eval(t, ts, road[i][0], road[i][1], road[i][2], road[i][3])
        f_su = suspension_force(xs, vs, x[k], x[k + 1], pc)
        f_dt = tire_force(x[k], x[k + 1], xr, vr, pc)
        f = -f_su
        fz += f
        mth -= p[FC_X + i] * f
        mph += p[FC_Y + i] * f
        dx[k] = x[k + 1]
        dx[k + 1] = (f_su + contact_force(f_dt, pc)) / pc[MU]
        if outputs:
            o = 3 + i * N_PCO
            corner_outputs(xs, vs, x[k], xr, vr, f_dt, pc, out, o)
    body_rates(x, p, fz, mth, mph, dx)
    if outputs:
        corner_accelerations(dx, p, out, N_PCO)


def _rhs(t, ts, x, p, road, dx, wk):
    """The system's right-hand side (engine signature)."""
    CORE(t, ts, x, p, road, dx, wk, dx, False)


def _outputs(t, x, p, road, out):
    """The system's derived signals at time t (engine signature)."""
    # NaN, not np.empty's leftovers: a law that keeps its last call in its scratch (the
    # MPC's) must not take zeros for a call at t = 0 at rest
    wk = np.full(N_WK, np.nan)
    dx = np.empty(x.shape[0])
    CORE(t, t, x, p, road, dx, wk, out, True)


def _law_u(t, i, x, y, xc, p, pc, dxc, wk):
    """A registered quarter-car law at corner i: it sees its corner only."""
    return LAW(t, y, xc, pc, dxc, wk)


def _law_signals(t, i, x, y, xc, dxc, p, pc, wk, out):
    SIGNALS(t, y, xc, dxc, pc, wk, out)


@jit
def modal_force_reference(x, p, i):
    """Corner i's share F_ref_i (N) of the modal skyhook forces (docs/vehicle.md eq. V7):
    Q = (-c_heave dz/dt, -c_pitch dtheta/dt, -c_roll dphi/dt), F_ref = D Q with
    D = J (J^T J)^-1, so that the corner forces realise exactly Q on the body.

    Parameters
    ----------
    x : ndarray
        The full car's state (module docstring), SI units.
    p : ndarray
        The full car's parameter vector (header, then the corners').
    i : int
        The corner, 0-3 (fl, fr, rl, rr).
    """
    qz = -p[FC_CMOD] * x[VZ]
    qt = -p[FC_CMOD + 1] * x[WTH]
    qp = -p[FC_CMOD + 2] * x[WPH]
    d = FC_DIST + 3 * i
    return p[d] * qz + p[d + 1] * qt + p[d + 2] * qp


@jit
def modal_sky_u(t, i, x, y, xc, p, pc, dxc, wk):
    """Valve current (mA) of corner i: its modal skyhook force tracked through PL by the
    quarter-car skyhook's inner loop (controllers/skyhook.py).

    Parameters
    ----------
    t : float
        Time, s.
    i : int
        The corner, 0-3 (fl, fr, rl, rr).
    x : ndarray
        The full car's state (module docstring), SI units.
    y : ndarray
        The corner's measurements xs, vs, xu, vu, PL, Av, xr, vr (SI units).
    xc : ndarray
        The corner's controller states (none here).
    p : ndarray
        The full car's parameter vector (header, then the corners').
    pc : ndarray
        The corner's packed quarter-car parameter vector.
    dxc : ndarray
        Written: the rates of ``xc``.
    wk : ndarray
        Work space.
    """
    return track_force(modal_force_reference(x, p, i), y[1], y[3], y[4], y[5], pc)


@jit
def modal_sky_signals(t, i, x, y, xc, dxc, p, pc, wk, out):
    """The modal skyhook's signals of corner i: its force reference F_ref_i (N) and the actuator
    force Ap PL (N).

    Parameters
    ----------
    t : float
        Time, s.
    i : int
        The corner, 0-3 (fl, fr, rl, rr).
    x : ndarray
        The full car's state (module docstring), SI units.
    y : ndarray
        The corner's measurements xs, vs, xu, vu, PL, Av, xr, vr (SI units).
    xc : ndarray
        The corner's controller states (none here).
    dxc : ndarray
        Written: the rates of ``xc``.
    p : ndarray
        The full car's parameter vector (header, then the corners').
    pc : ndarray
        The corner's packed quarter-car parameter vector.
    wk : ndarray
        Work space.
    out : ndarray
        Written: the corner's controller signals.
    """
    out[0] = modal_force_reference(x, p, i)
    out[1] = pc[AP] * y[4]


@jit
def held_u(t, i, x, y, xc, p, pc, dxc, wk):
    """Corner i's valve current (mA) held by a sampled-data controller (an agent of
    ``suspensionlab/FullCar-v0``): pc[U_EXT], the full car's open-loop plant.

    Parameters
    ----------
    t : float
        Time, s.
    i : int
        The corner, 0-3 (fl, fr, rl, rr).
    x : ndarray
        The full car's state (module docstring), SI units.
    y : ndarray
        The corner's measurements xs, vs, xu, vu, PL, Av, xr, vr (SI units).
    xc : ndarray
        The corner's controller states (none here).
    p : ndarray
        The full car's parameter vector (header, then the corners').
    pc : ndarray
        The corner's packed quarter-car parameter vector.
    dxc : ndarray
        Written: the rates of ``xc``.
    wk : ndarray
        Work space.
    """
    return pc[U_EXT]


@jit
def no_signals(t, i, x, y, xc, dxc, p, pc, wk, out):
    """The open-loop plant has no controller signals.

    Parameters
    ----------
    t : float
        Time, s.
    i : int
        The corner, 0-3 (fl, fr, rl, rr).
    x : ndarray
        The full car's state (module docstring), SI units.
    y : ndarray
        The corner's measurements xs, vs, xu, vu, PL, Av, xr, vr (SI units).
    xc : ndarray
        The corner's controller states (none here).
    dxc : ndarray
        Written: the rates of ``xc``.
    p : ndarray
        The full car's parameter vector (header, then the corners').
    pc : ndarray
        The corner's packed quarter-car parameter vector.
    wk : ndarray
        Work space.
    out : ndarray
        Written: the corner's controller signals.
    """
    return


def open_loop_pair():
    """(rhs, outputs, n_wk) of the full car driven by the four held currents pc[U_EXT]."""
    return compiled_pair("open_loop", corner_u=held_u, corner_signals=no_signals,
                         mask=np.ones(N_MEAS), nc=0, n_sig=0, n_work=0)


_CACHE: dict[str, tuple] = {}


def compiled_pair(name: str, corner_u=None, corner_signals=None, law=None, signals=None,
                  mask=None, nc: int = 0, n_sig: int = 0, n_work: int = 0,
                  passive: bool = False, preview=None):
    """(rhs, outputs) of one full-car system, compiled and cached once per name and law.

    A registered law (``law``, ``signals``) is wrapped so that it sees its corner only; a
    full-car law (``corner_u``, ``corner_signals``) also gets the body state and header.

    Parameters
    ----------
    name : str
        The system's name (the cache key and the compiled functions' names).
    corner_u, corner_signals : compiled function, optional
        A full-car law at each corner: ``u = corner_u(t, i, x, y, xc, p, pc, dxc, wk)`` (mA) and
        its signals ``corner_signals(t, i, x, y, xc, dxc, p, pc, wk, out)``.
    law, signals : compiled function, optional
        A registered quarter-car law and its signals (:class:`suspensionlab.controllers.Law`),
        wrapped to see its corner only.
    mask : ndarray, optional
        Which measurements the law reads (the others are not computed).
    nc : int
        Controller states per corner.
    n_sig : int
        Controller signals per corner.
    n_work : int
        Work space the law needs.
    passive : bool
        The passive car (no actuator): the other arguments are ignored.
    preview : compiled function, optional
        ``preview(t, i, p, pc, road)``: writes corner i's road preview into its vector before
        its law runs (:func:`suspensionlab.vehicle.wheelbase.wheelbase_preview`); default
        :func:`no_preview`.
    """
    preview = no_preview if preview is None else preview
    key = (name, law, signals, corner_u, corner_signals, passive,
           None if mask is None else np.asarray(mask).tobytes(), nc, n_sig, n_work, preview)
    if key in _CACHE:
        return _CACHE[key]
    if passive:
        core = specialise(_passive_core, f"fc_core_{name}")
        n_wk = 1
    else:
        if law is not None:
            b = dict(LAW=law, SIGNALS=signals)
            corner_u = specialise(_law_u, f"fc_u_{name}", **b)
            corner_signals = specialise(_law_signals, f"fc_sig_{name}", **b)
        n_wk = N_MEAS + 12 + 4 * max(1, n_work)  # the corners' scratch, one each
        core = specialise(_active_core, f"fc_core_{name}", CORNER_U=corner_u,
                          CORNER_SIGNALS=corner_signals, MEASURED=mask, NC=nc, N_SIG=n_sig,
                          PREVIEW=preview)
    rhs = specialise(_rhs, f"fc_rhs_{name}", CORE=core)
    outputs = specialise(_outputs, f"fc_outputs_{name}", CORE=core, N_WK=n_wk)
    _CACHE[key] = (rhs, outputs, n_wk)
    return _CACHE[key]


def distribution(positions) -> np.ndarray:
    """D = J (J^T J)^-1 (4 x 3): corner forces realising the generalised body forces
    (heave N, pitch N m, roll N m) with the least sum of squares; J's rows (1, -x_i, y_i).

    Parameters
    ----------
    positions : sequence of (float, float)
        The corners' (x_i, y_i) from the centre of gravity, m.
    """
    J = np.array([[1.0, -x, y] for x, y in positions])
    return J @ np.linalg.inv(J.T @ J)
