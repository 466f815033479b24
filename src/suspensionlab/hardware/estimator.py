"""State estimation of the hardware loop: what the ECU knows of the states it cannot measure.

The controllers of :mod:`suspensionlab.controllers` are written on the full state
y = (xs, vs, xu, vu, PL, Av, xr, vr). An ECU measures four signals (module
:mod:`suspensionlab.hardware.options`): the travel ST, the body and wheel accelerations as,
au and the load pressure PL. The rest is estimated:

- **xs, vs, xu, vu, xr, vr: a steady-state Kalman filter** on the linear quarter car
  (eqs. 1-4 without the friction of eq. 5 and with a linear tire), driven by the measured
  actuator force F = Ap PL, with the road as a shaping filter::

      d xr / dt = vr - a_r xr          (a_r = 2 pi 0.1 Hz: a leak)
      d vr / dt = -b_r vr + w          (b_r = 2 pi 30 Hz, w white)

  The absolute level of car and road is not observable from travel and accelerations (a
  car on a long ramp reads the same as on the flat), so the leak a_r makes every absolute
  position an estimate relative to the road's mean over about 1.6 s; the body and wheel
  velocities, the travel and the tire deflection, which the controllers act on, are
  observable. The intensity of w is set so that vr has, below b_r, the one-sided PSD of an
  ISO 8608 road of class C at 20 m/s: (2 pi n0)^2 Gd(n0) V with Gd(n0) = 256e-6 m^3,
  n0 = 0.1 cycle/m. Process noise of 50 N on each mass stands for the friction and the
  tire nonlinearity the model leaves out. The measurement noise is the sensors' (plus the
  ADC's q^2 / 12), floored at a small value so that a noise-free set-up still has a
  well-posed filter.
- **Av: the valve model** (eq. 10) integrated exactly over each sample with the current the
  ECU itself sent: Av_{k+1} = e^(-T/tau_v) Av_k + (1 - e^(-T/tau_v)) Ku_nom u_k. The ECU
  knows u_k; it knows the valve gain only to within [Ku_min, Ku_max], and uses the nominal Ku
  of its design parameters.

The filter is discretised exactly (zero-order hold on F, Van Loan for the process noise) at
the sample period and solved with :func:`scipy.linalg.solve_discrete_are`; the compiled loop
applies it in the "current estimator" form (predict with the last F, correct with this
sample's readings).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..model.params import Params
from .options import ADC_RANGES, Hardware

N_EST = 6  # xs, vs, xu, vu, xr, vr
N_MEAS_KF = 3  # ST, as, au
LEAK_HZ = 0.1
ROAD_BANDWIDTH_HZ = 30.0
ROAD_GD_N0 = 256e-6  # m^3, ISO 8608 class C (geometric mean)
ROAD_SPEED = 20.0  # m/s
FORCE_NOISE_N = 50.0
_FLOOR = (1e-6, 1e-3, 1e-2)  # smallest measurement s.d. of ST (m), as, au (m/s^2)


@dataclass(frozen=True)
class KalmanDesign:
    """The steady-state filter at one sample period: z+ = z- + K (m - C z- - D F) and
    z-_{next} = Ad z+ + Bd F, for z = (xs, vs, xu, vu, xr, vr), m = (ST, as, au).

    Parameters
    ----------
    Ad : ndarray, shape (6, 6)
        The discrete state matrix over one sample period.
    Bd : ndarray, shape (6,)
        The discrete input vector of the force F (N).
    C : ndarray, shape (3, 6)
        The readings ST (m), as, au (m/s^2) from z.
    D : ndarray, shape (3,)
        Their direct feed of F.
    K : ndarray, shape (6, 3)
        The steady-state Kalman gain.
    valve_decay : float
        exp(-T / tau_v): the valve state's decay over one period T (eq. 10).
    ku_nominal : float
        The valve gain the ECU assumes, m^2/mA (:func:`ku_nominal`).
    """

    Ad: np.ndarray
    Bd: np.ndarray
    C: np.ndarray
    D: np.ndarray
    K: np.ndarray
    valve_decay: float
    ku_nominal: float

    def packed(self) -> np.ndarray:
        """Ad, Bd, C, D, K, the valve decay and gain in one vector for the compiled loop."""
        return np.concatenate((self.Ad.ravel(), self.Bd, self.C.ravel(), self.D,
                               self.K.ravel(), [self.valve_decay, self.ku_nominal]))

    def error_poles(self) -> np.ndarray:
        """Eigenvalues of the estimation error dynamics (I - K C) Ad: inside the unit circle
        for a working filter."""
        return np.linalg.eigvals((np.eye(N_EST) - self.K @ self.C) @ self.Ad)


def ku_nominal(prm: Params) -> float:
    """The valve gain the ECU assumes (m^2/mA): the middle of [Ku_min, Ku_max], as the
    skyhook family's force loop (:mod:`suspensionlab.controllers.skyhook`).

    Parameters
    ----------
    prm : Params
        The design parameters (those the ECU assumes).
    """
    return 0.5 * (prm.Ku_min + prm.Ku_max)


def continuous_model(prm: Params) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C, D) of the estimator's linear quarter car (module docstring), input F (N).

    Parameters
    ----------
    prm : Params
        The design parameters (those the ECU assumes).
    """
    ms, mu, ks, cs, kt, ct = prm.ms, prm.mu, prm.Ks, prm.Cs, prm.Kt, prm.Ct
    a_r = 2 * math.pi * LEAK_HZ
    b_r = 2 * math.pi * ROAD_BANDWIDTH_HZ
    A = np.zeros((N_EST, N_EST))
    A[0, 1] = 1.0
    A[1, :4] = [-ks / ms, -cs / ms, ks / ms, cs / ms]
    A[2, 3] = 1.0
    A[3, :] = [ks / mu, cs / mu, -(ks + kt) / mu, -(cs + ct) / mu, kt / mu, ct / mu]
    A[4, 4], A[4, 5] = -a_r, 1.0
    A[5, 5] = -b_r
    B = np.array([0.0, 1.0 / ms, 0.0, -1.0 / mu, 0.0, 0.0])
    C = np.vstack([[1.0, 0.0, -1.0, 0.0, 0.0, 0.0], A[1], A[3]])
    D = np.array([0.0, B[1], B[3]])
    return A, B, C, D


def measurement_sigmas(hw: Hardware) -> np.ndarray:
    """Per-sample s.d. of (ST, as, au) the filter assumes: sensor noise and ADC steps.

    Parameters
    ----------
    hw : Hardware
        The loop's hardware options (noise, ADC bits, sample rate).
    """
    s = np.zeros(N_MEAS_KF)
    if hw.noise is not None:
        s[:] = hw.noise.sigmas(hw.rate_hz)[:3]
    if hw.adc_bits is not None:
        q = 2.0 * np.array(ADC_RANGES[:3]) / 2.0 ** hw.adc_bits
        s = np.sqrt(s ** 2 + q ** 2 / 12.0)
    return np.maximum(s, _FLOOR)


_DESIGNS: dict[tuple[str, str], KalmanDesign] = {}


def design(prm: Params, hw: Hardware) -> KalmanDesign:
    """The steady-state Kalman filter for the design parameters ``prm`` at ``hw``'s period
    (cached: a Monte Carlo sweep designs it once per design, not once per run).

    Parameters
    ----------
    prm : Params
        The design parameters (those the ECU assumes).
    hw : Hardware
        The loop's hardware options (its sample rate sets the period).
    """
    key = (prm.model_dump_json(), hw.model_dump_json())
    if key not in _DESIGNS:
        if len(_DESIGNS) > 256:
            _DESIGNS.clear()
        _DESIGNS[key] = _design(prm, hw)
    return _DESIGNS[key]


def _design(prm: Params, hw: Hardware) -> KalmanDesign:
    A, B, C, D = continuous_model(prm)
    T = 1.0 / hw.rate_hz
    n = N_EST
    # zero-order hold on F: expm of [[A, B], [0, 0]] T
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n] = A, B
    E = sla.expm(M * T)
    Ad, Bd = E[:n, :n], E[:n, n]
    # process noise intensities: w on vr (ISO class C), forces on both masses
    b_r = 2 * math.pi * ROAD_BANDWIDTH_HZ
    s_vr = (2 * math.pi * 0.1) ** 2 * ROAD_GD_N0 * ROAD_SPEED  # one-sided PSD of vr, m^2/s
    Wc = np.zeros((n, n))
    Wc[5, 5] = 0.5 * s_vr * b_r ** 2  # two-sided intensity giving that PSD below b_r
    Wc[1, 1] = (FORCE_NOISE_N / prm.ms) ** 2 * T
    Wc[3, 3] = (FORCE_NOISE_N / prm.mu) ** 2 * T
    # Van Loan: Qd = int_0^T e^(A s) Wc e^(A' s) ds
    V = np.zeros((2 * n, 2 * n))
    V[:n, :n], V[:n, n:], V[n:, n:] = -A, Wc, A.T
    EV = sla.expm(V * T)
    Qd = EV[n:, n:].T @ EV[:n, n:]
    Qd = 0.5 * (Qd + Qd.T) + 1e-18 * np.eye(n)
    R = np.diag(measurement_sigmas(hw) ** 2)
    P = sla.solve_discrete_are(Ad.T, C.T, Qd, R)
    K = P @ C.T @ np.linalg.inv(C @ P @ C.T + R)
    return KalmanDesign(Ad, Bd, C, D, K, math.exp(-T / prm.tau_v), ku_nominal(prm))


def no_filter(prm: Params, hw: Hardware) -> KalmanDesign:
    """The arrays for the ideal estimator: zero gains (the loop reads the true state), the
    valve decay at ``hw``'s period.

    Parameters
    ----------
    prm : Params
        The design parameters (those the ECU assumes).
    hw : Hardware
        The loop's hardware options (its sample rate sets the period).
    """
    z = np.zeros
    return KalmanDesign(z((N_EST, N_EST)), z(N_EST), z((N_MEAS_KF, N_EST)), z(N_MEAS_KF),
                        z((N_EST, N_MEAS_KF)), math.exp(-1.0 / (hw.rate_hz * prm.tau_v)),
                        ku_nominal(prm))
