"""The road preview sensor of the ECU loop (hardware options ``preview_m``, ``preview_noise``).

A look-ahead sensor (a laser or camera line on the road, as in production preview
suspensions) reads the road height at ``preview_m`` ahead of the wheel, every
``rate_hz / preview_rate_hz`` ECU samples. At the vehicle speed V that point is reached
n = round(preview_m / V x rate_hz) samples later, so the ECU keeps the readings in a buffer
indexed by the sample at which the wheel gets there, interpolating linearly between readings
(a lost reading, probability ``preview_dropout``, is interpolated over; past the newest
reading the buffer holds it). Each reading carries the white noise ``preview_noise`` (m, 1
s.d.) and the constant ``preview_bias_m``. Before t = 0 the sensor has already been running
on the flat: the buffer starts with the readings of the road's first n samples.

The controller receives road velocities, not heights: vr_j = (h_{k+j+1} - h_{k+j}) / T for
j < n (T the sample period), the input of the design model (controllers/lqr.py), through
which a bias cancels. The noise is drawn from Numba's generator, which the loop seeds with
the run's ``seed``: the same seed gives the same readings.

The packed vector ``pv`` (:func:`pack_preview`): n (samples ahead), the ECU samples per
reading, the noise s.d. (m), the bias (m), the dropout probability.
"""

from __future__ import annotations

import numpy as np

from ..model.layout import PV0, PV_MAX, PV_N
from ..numerics.jit import jit
from ..road.profile import road_eval
from .options import Hardware

N_PVH = 5
#: Length of the ECU's preview buffer (PV_MAX + 1 readings are in use at a time).
PV_BUF = PV_MAX + 2


def pack_preview(hw: Hardware) -> np.ndarray:
    """The preview sensor's vector for the compiled loop (module docstring).

    Parameters
    ----------
    hw : Hardware
        The hardware options (``preview_*``).

    Returns
    -------
    ndarray, shape (5,)
        Samples ahead n, ECU samples per reading, noise s.d. (m), bias (m), dropout
        probability; n = 0: no preview sensor.

    Raises
    ------
    ValueError
        The preview spans more than :data:`~suspensionlab.model.layout.PV_MAX` samples, or
        ``preview_m`` is shorter than one sample.
    """
    n = hw.preview_samples()
    if hw.preview_m > 0 and n < 1:
        raise ValueError(f"preview_m ({hw.preview_m:g} m) is shorter than one sample at "
                         f"{hw.preview_speed_mps:g} m/s and {hw.rate_hz:g} Hz: give at least "
                         f"{hw.preview_speed_mps / hw.rate_hz:.3g} m")
    if n > PV_MAX:
        raise ValueError(f"preview_m ({hw.preview_m:g} m) spans {n} samples at "
                         f"{hw.preview_speed_mps:g} m/s and {hw.rate_hz:g} Hz, more than the "
                         f"{PV_MAX} a preview controller takes: give at most "
                         f"{PV_MAX * hw.preview_speed_mps / hw.rate_hz:.3g} m")
    every = 1 if hw.preview_rate_hz is None else int(round(hw.rate_hz / hw.preview_rate_hz))
    return np.array([float(n), float(every), float(hw.preview_noise),
                     float(hw.preview_bias_m), float(hw.preview_dropout)])


@jit
def preview_reading(k, ts, road, pv, buf, last):
    """The reading the sensor takes at sample k (if it reads then) of the road at sample
    k + n, written into the buffer with the samples since the last reading interpolated.

    Parameters
    ----------
    k : int
        The ECU sample (negative: the run-in before t = 0).
    ts : float
        The sample period, s.
    road : tuple of ndarray
        The road's arrays (:attr:`Road.arrays <suspensionlab.road.profile.Road.arrays>`).
    pv : ndarray
        The packed sensor (:func:`pack_preview`).
    buf : ndarray, shape (PV_BUF,)
        The buffer of heights (m), indexed by the sample modulo PV_BUF; updated in place.
    last : ndarray, shape (2,)
        The sample index and height (m) of the newest reading; updated in place.
    """
    n = int(pv[0])
    every = int(pv[1])
    if (k % every) != 0:
        return
    if pv[4] > 0.0 and np.random.random() < pv[4]:
        return  # dropout: the gap is interpolated at the next reading
    t = (k + n) * ts
    h, _ = road_eval(t, t, road[0], road[1], road[2], road[3])
    h += pv[3]
    if pv[2] > 0.0:
        h += pv[2] * np.random.standard_normal()
    i_new = k + n
    i_old = int(last[0])
    h_old = last[1]
    if i_new - i_old > PV_BUF - 1:  # a gap longer than the buffer: the oldest entries go
        i_old = i_new - (PV_BUF - 1)
    for i in range(i_old + 1, i_new + 1):
        a = (i - i_old) / (i_new - i_old)
        buf[i % PV_BUF] = h_old + a * (h - h_old)
    last[0] = i_new
    last[1] = h


@jit
def preview_start(ts, road, pv, buf, last):
    """The buffer as the sensor leaves it at t = 0, having run before: the readings of the
    road's samples 0 .. n (the car on the flat before that).

    Parameters
    ----------
    ts : float
        The sample period, s.
    road : tuple of ndarray
        The road's arrays.
    pv : ndarray
        The packed sensor (:func:`pack_preview`).
    buf : ndarray, shape (PV_BUF,)
        Written: the buffer of heights, m.
    last : ndarray, shape (2,)
        Written: the sample index and height of the newest reading.
    """
    n = int(pv[0])
    h0, _ = road_eval(0.0, 0.0, road[0], road[1], road[2], road[3])
    last[0] = -1.0
    last[1] = h0 + pv[3]
    buf[(-1) % PV_BUF] = last[1]
    for k in range(-n - 1, 0):
        preview_reading(k, ts, road, pv, buf, last)


@jit
def preview_give(k, ts, pv, buf, last, p):
    """Write what the controller gets at sample k into its vector: p[PV_N] = n and
    p[PV0 + j] = (h_{k+j+1} - h_{k+j}) / ts, j < n (m/s).

    Parameters
    ----------
    k : int
        The ECU sample.
    ts : float
        The sample period, s.
    pv : ndarray
        The packed sensor (:func:`pack_preview`).
    buf : ndarray, shape (PV_BUF,)
        The buffer of heights, m.
    last : ndarray, shape (2,)
        The sample index and height of the newest reading.
    p : ndarray
        The controller's parameter vector (its preview block is written).
    """
    n = int(pv[0])
    i_last = int(last[0])
    h_prev = buf[k % PV_BUF] if k <= i_last else last[1]
    for j in range(n):
        i = k + j + 1
        h = buf[i % PV_BUF] if i <= i_last else last[1]
        p[PV0 + j] = (h - h_prev) / ts
        h_prev = h
    p[PV_N] = n
