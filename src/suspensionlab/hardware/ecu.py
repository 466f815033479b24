"""The compiled pieces of the ECU: sensors, converters, estimator (docs/hardware.md).

The hardware vector ``hw`` (:func:`pack_hardware`) holds, in order: the per-sample noise
s.d. of (ST, as, au, PL), the ADC step and half-range of each of those four channels (step 0:
no quantisation), the DAC step (mA; 0: none), the current limit (mA), the estimator (0 ideal,
1 Kalman), the delay (samples) and the delay predictor (0 off, 1 on). The Kalman arrays come from
:func:`suspensionlab.hardware.estimator.design` packed in one vector ``kf``.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.layout import AP
from ..numerics.jit import jit
from .estimator import N_EST, N_MEAS_KF
from .options import ADC_RANGES, Hardware

H_SIGMA, H_Q, H_RANGE, H_DAC, H_UMAX, H_KALMAN, H_DELAY = 0, 4, 8, 12, 13, 14, 15
H_PRED = 16  # 1: predict the estimate over the delay (hardware.predictor)
N_HW = 17
# offsets in the packed Kalman vector
K_AD = 0
K_BD = K_AD + N_EST * N_EST
K_C = K_BD + N_EST
K_D = K_C + N_MEAS_KF * N_EST
K_K = K_D + N_MEAS_KF
K_VALVE = K_K + N_EST * N_MEAS_KF  # e^(-T / tau_v)
K_KU = K_VALVE + 1  # the valve gain the ECU assumes, m^2/mA
N_KF = K_KU + 1


def pack_hardware(hw: Hardware, sigmas: tuple[float, float, float, float]) -> np.ndarray:
    """The vector the compiled loop reads (module docstring).

    Parameters
    ----------
    hw : Hardware
        The hardware options.
    sigmas : tuple of 4 float
        Per-sample s.d. of the readings ST (m), as, au (m/s^2), PL (Pa)
        (:meth:`SensorNoise.sigmas`).
    """
    v = np.zeros(N_HW)
    if hw.noise is not None and hw.estimator == "kalman":
        v[H_SIGMA:H_SIGMA + 4] = sigmas
    if hw.adc_bits is not None and hw.estimator == "kalman":
        v[H_Q:H_Q + 4] = [2.0 * r / 2.0 ** hw.adc_bits for r in ADC_RANGES]
    v[H_RANGE:H_RANGE + 4] = ADC_RANGES
    v[H_UMAX] = math.inf if hw.u_max_mA is None else hw.u_max_mA
    if hw.dac_bits is not None and hw.u_max_mA is not None:
        v[H_DAC] = 2.0 * hw.u_max_mA / 2.0 ** hw.dac_bits
    v[H_KALMAN] = 1.0 if hw.estimator == "kalman" else 0.0
    v[H_DELAY] = hw.delay_samples
    v[H_PRED] = 1.0 if hw.predictor else 0.0
    return v


@jit
def quantise(v, q, half_range):
    """A mid-tread converter of step q over +-half_range (q = 0: the value itself): 2^bits
    codes from -half_range to half_range - q, as a two's-complement converter has.

    Parameters
    ----------
    v : float
        The value, in the converter's unit.
    q : float
        The step (one code), same unit; <= 0: no converter.
    half_range : float
        The converter's half range, same unit.
    """
    if q <= 0.0:
        return v
    v = min(max(v, -half_range), half_range - q)
    return q * math.floor(v / q + 0.5)


@jit
def read_sensors(x, dx, hw, m):
    """The readings m = (ST, as, au, PL) of the true plant state x and its rates dx, with
    noise (drawn from Numba's generator, seeded by the loop) and the ADC.

    Parameters
    ----------
    x : ndarray
        The true plant state xs, vs, xu, vu, PL, Av (SI units).
    dx : ndarray
        Its rates (dvs/dt and dvu/dt are the accelerations the accelerometers read).
    hw : ndarray
        The packed hardware vector (:func:`pack_hardware`).
    m : ndarray
        Written: the readings ST (m), as, au (m/s^2), PL (Pa).
    """
    m[0] = x[0] - x[2]
    m[1] = dx[1]
    m[2] = dx[3]
    m[3] = x[4]
    for i in range(4):
        s = hw[H_SIGMA + i]
        if s > 0.0:
            m[i] += s * np.random.standard_normal()
        m[i] = quantise(m[i], hw[H_Q + i], hw[H_RANGE + i])


@jit
def kalman_correct(z, m, f, kf):
    """z <- z + K (m - C z - D f): the correction with this sample's readings (ST, as, au).

    Parameters
    ----------
    z : ndarray
        The estimate (xs, vs, xu, vu, xr, vr), SI units; updated in place.
    m : ndarray
        The readings ST (m), as, au (m/s^2) (a PL reading after them is not used).
    f : float
        The actuator force Ap PL, N.
    kf : ndarray
        The packed filter (:meth:`KalmanDesign.packed`).
    """
    r = np.empty(N_MEAS_KF)
    for i in range(N_MEAS_KF):
        s = m[i] - kf[K_D + i] * f
        for j in range(N_EST):
            s -= kf[K_C + i * N_EST + j] * z[j]
        r[i] = s
    for j in range(N_EST):
        s = 0.0
        for i in range(N_MEAS_KF):
            s += kf[K_K + j * N_MEAS_KF + i] * r[i]
        z[j] += s


@jit
def kalman_predict(z, f, kf):
    """z <- Ad z + Bd f: the prediction to the next sample with the force f (N) held.

    Parameters
    ----------
    z : ndarray
        The estimate (xs, vs, xu, vu, xr, vr), SI units; updated in place.
    f : float
        The actuator force Ap PL held over the sample, N.
    kf : ndarray
        The packed filter (:meth:`KalmanDesign.packed`).
    """
    zn = np.empty(N_EST)
    for i in range(N_EST):
        s = kf[K_BD + i] * f
        for j in range(N_EST):
            s += kf[K_AD + i * N_EST + j] * z[j]
        zn[i] = s
    for i in range(N_EST):  # not z[:] = zn: that compiles NumPy's shape-mismatch error
        z[i] = zn[i]


@jit
def estimate(x, xr, vr, m, z, av_hat, hw, kf, p, y):
    """y = (xs, vs, xu, vu, PL, Av, xr, vr) as the controller gets them: the truth for the
    ideal estimator; else the Kalman state corrected with the readings m, the measured PL
    and the valve model's Av. Returns the actuator force Ap PL (N) that drives the filter.

    Parameters
    ----------
    x : ndarray
        The true plant state xs, vs, xu, vu, PL, Av (SI units).
    xr, vr : float
        The true road height (m) and velocity (m/s).
    m : ndarray
        This sample's readings ST (m), as, au (m/s^2), PL (Pa) (:func:`read_sensors`).
    z : ndarray
        The estimate (xs, vs, xu, vu, xr, vr), SI units; updated in place.
    av_hat : float
        The valve opening the valve model predicts, m^2 (:func:`valve_model`).
    hw : ndarray
        The packed hardware vector (:func:`pack_hardware`).
    kf : ndarray
        The packed filter (:meth:`KalmanDesign.packed`).
    p : ndarray
        The compiled parameter vector of the plant.
    y : ndarray
        Written: the 8 values the controller reads.
    """
    if hw[H_KALMAN] < 0.5:
        for i in range(6):
            y[i] = x[i]
        y[6] = xr
        y[7] = vr
        return p[AP] * x[4]
    f = p[AP] * m[3]
    kalman_correct(z, m, f, kf)
    for i in range(4):
        y[i] = z[i]
    y[4] = m[3]
    y[5] = av_hat
    y[6] = z[4]
    y[7] = z[5]
    return f


@jit
def valve_model(av_hat, u, kf):
    """The valve state the ECU predicts for the next sample (eq. 10, exact for u held).

    Parameters
    ----------
    av_hat : float
        The valve opening predicted for this sample, m^2.
    u : float
        The valve current applied over the sample, mA.
    kf : ndarray
        The packed filter (:meth:`KalmanDesign.packed`).
    """
    a = kf[K_VALVE]
    return a * av_hat + (1.0 - a) * kf[K_KU] * u


@jit
def sos_step(sos, zi, v):
    """One sample of v through second-order sections sos (scipy's (n, 6) layout), direct form
    II transposed with state zi (n, 2), updated in place: the ISO 2631 weightings streamed
    sample by sample (the gym rewards); no sections: v itself.

    Parameters
    ----------
    sos : ndarray, shape (n, 6)
        Second-order sections b0, b1, b2, a0, a1, a2 (scipy's layout, a0 = 1).
    zi : ndarray, shape (n, 2)
        The filter's state, updated in place.
    v : float
        The input sample.
    """
    for j in range(sos.shape[0]):
        b0, b1, b2, a1, a2 = sos[j, 0], sos[j, 1], sos[j, 2], sos[j, 4], sos[j, 5]
        y = b0 * v + zi[j, 0]
        zi[j, 0] = b1 * v - a1 * y + zi[j, 1]
        zi[j, 1] = b2 * v - a2 * y
        v = y
    return v
