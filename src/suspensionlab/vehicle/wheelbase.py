"""Wheelbase preview on the full car: ``mpc_wheelbase`` (docs/predictive.md, "The full car:
wheelbase preview").

A rear wheel rolls over the road its front wheel rolled over wheelbase / speed earlier
(vehicle/road4.py, :func:`~suspensionlab.vehicle.road4.delayed`): the road under the rear
wheels is known before they reach it, with no look-ahead sensor ("wheelbase preview": Louam,
Wilson and Sharp, Vehicle System Dynamics 17(6):317-336, 1988). ``mpc_wheelbase`` runs
the constrained MPC of :mod:`suspensionlab.controllers.mpc` (the ``mpc_preview`` design and
its ``mpc_*`` gains) at every corner; at a rear corner its preview window is filled from the
front corner on the same side,

    w_j = (h_f(t + (j + 1) T - tau) - h_f(t + j T - tau)) / T,   j < n,
    n = min(floor(tau / T), PV_MAX),   tau = (a + b) / V                                (W1)

(h_f the front wheel's road height, T the design period 1 / ``mpc_rate_hz``, V the vehicle
speed), which is the rear road's velocity over the next n samples, the quantity the quarter
car's preview sensor gives (:mod:`suspensionlab.hardware.preview`). Every time read is at
most t: the window holds only road the front wheel has already crossed. The front corners
have no look-ahead sensor: their window is empty (n = 0), so they run ``mpc``.

Assumed, not measured: the front wheel's road is known exactly (a real ECU estimates it from
the front corner's wheel travel, wheel acceleration and tire model; that error is not
modelled) and the speed V is known and constant (the road's own, :attr:`Road4.speed_mps
<suspensionlab.vehicle.road4.Road4.speed_mps>`), as the preview literature assumes. The rear
wheels must track the front ones (no steer, no wheel-path offset).
"""

from __future__ import annotations

import math

from ..model.layout import PV0, PV_MAX, PV_N, PV_RATE
from ..numerics.jit import jit, specialise
from ..road.profile import road_eval
from .fullcar import FC_DELAY

#: The full-car system name of the MPC with wheelbase preview.
MPC_WHEELBASE = "mpc_wheelbase"
#: Its per-corner signals after the MPC's own: samples previewed, first previewed road
#: velocity (m/s).
WHEELBASE_SIGNALS = ("preview_n", "preview_w0")

# bound by `specialise`
LAW = None
SIGNALS = None
N_LAW_SIG = 0


@jit
def preview_samples(tau, rate_hz):
    """n of eq. W1: whole design samples inside the front-to-rear delay, at most PV_MAX.

    Parameters
    ----------
    tau : float
        The front-to-rear axle delay wheelbase / speed, s.
    rate_hz : float
        The design rate 1 / T of the corner's controller, Hz.
    """
    n = int(math.floor(tau * rate_hz + 1e-9))  # 1e-9: tau T^-1 an integer up to round-off
    return min(max(n, 0), PV_MAX)


@jit
def fill_window(t, tau, rate_hz, front, out):
    """Eq. W1: the next n road velocities (m/s) of the wheel tau behind ``front``, from
    ``front``'s road at times <= t only; returns n.

    Parameters
    ----------
    t : float
        Time, s.
    tau : float
        The front-to-rear axle delay, s.
    rate_hz : float
        The design rate 1 / T, Hz.
    front : tuple of ndarray
        The front wheel's road arrays (:attr:`Road.arrays
        <suspensionlab.road.profile.Road.arrays>`).
    out : ndarray
        Written: out[0:n], m/s.
    """
    n = preview_samples(tau, rate_hz)
    ts = 1.0 / rate_hz
    s = t - tau
    h_prev, _ = road_eval(s, s, front[0], front[1], front[2], front[3])
    for j in range(n):
        s = min(t + (j + 1) * ts - tau, t)  # causal: never past the front wheel's now
        h, _ = road_eval(s, s, front[0], front[1], front[2], front[3])
        out[j] = (h - h_prev) / ts
        h_prev = h
    return n


@jit
def wheelbase_preview(t, i, p, pc, road):
    """Corner i's preview block: eq. W1 from the front corner on its side at a rear corner
    (i = 2, 3), none at a front corner; written into its vector (``PV_N``, ``PV0 + j``), as
    the ECU writes the sensor's (:func:`suspensionlab.hardware.preview.preview_give`).

    Parameters
    ----------
    t : float
        Time, s.
    i : int
        The corner, 0-3 (fl, fr, rl, rr).
    p : ndarray
        The full car's parameter vector (the delay at ``FC_DELAY``).
    pc : ndarray
        The corner's packed vector (the design rate at ``PV_RATE``); its preview block is
        written.
    road : tuple
        The four wheels' road arrays.
    """
    if i < 2 or p[FC_DELAY] <= 0.0:
        pc[PV_N] = 0.0
        return
    n = fill_window(t, p[FC_DELAY], pc[PV_RATE], road[i - 2], pc[PV0:PV0 + PV_MAX])
    pc[PV_N] = float(n)


def _u_template(t, i, x, y, xc, p, pc, dxc, wk):
    """The corner's registered law on its own measurements and (preview-filled) vector."""
    return LAW(t, y, xc, pc, dxc, wk)


def _signals_template(t, i, x, y, xc, dxc, p, pc, wk, out):
    """The law's signals, then the preview's length and first road velocity (m/s)."""
    SIGNALS(t, y, xc, dxc, pc, wk, out)
    n = pc[PV_N]
    out[N_LAW_SIG] = n
    out[N_LAW_SIG + 1] = pc[PV0] if n > 0.5 else 0.0


def corner_functions(law, signals, n_law_signals: int):
    """(corner_u, corner_signals) of a preview-reading law on the wheelbase preview.

    Parameters
    ----------
    law, signals : compiled function
        The registered controller's law and signals (:class:`suspensionlab.controllers.Law`).
    n_law_signals : int
        How many signals the law has (the preview's two follow).
    """
    b = dict(LAW=law, SIGNALS=signals, N_LAW_SIG=n_law_signals)
    return (specialise(_u_template, "fc_u_wheelbase", **b),
            specialise(_signals_template, "fc_sig_wheelbase", **b))


__all__ = ["MPC_WHEELBASE", "WHEELBASE_SIGNALS", "fill_window", "preview_samples",
           "wheelbase_preview", "corner_functions"]
