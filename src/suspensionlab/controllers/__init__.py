"""The controller registry: every controller the simulator can close the loop with.

Adding a controller is one module in this package (its compiled law, states, signals,
parameters, source and gain choice) and one entry in :data:`CONTROLLERS`.
"""

from __future__ import annotations

import numpy as np

from ..model.layout import C_GND, C_SKY, K_A, K_P, KU_NOM, LIN_K, pack
from ..model.params import Params
from . import hinf as _hinf
from . import lqr as _lqr
from . import nac as _nac
from . import skyhook as _sky
from .base import BASE_OUTPUTS, MEASURABLE, Controller, Law

__all__ = ["CONTROLLERS", "Controller", "Law", "BASE_OUTPUTS", "MEASURABLE", "get"]

PAPER = ("Al Aela, Kenne, Angue Mintsa, A Novel Adaptive and Nonlinear Electrohydraulic Active "
         "Suspension Control System with Zero Dynamic Tire Liftoff, Machines 8(3):38, 2020, "
         "doi:10.3390/machines8030038")

_NAC_LAW = Law("nac", _nac.MEASURES, _nac.law, _nac.signals, _nac.N_WORK, _nac.project)


def _nac_x0(prm: Params) -> np.ndarray:
    lo, hi = prm.beta_bounds
    return _nac.initial_state(0.5 * (lo + hi))  # beta_hat mid-range (assumed)


def _nac_scale(prm: Params) -> np.ndarray:
    s = np.full(_nac.N_STATES, 1e-3)
    s[_nac.XF] = 0.01
    s[_nac.BETA_HAT] = 1e-3 * prm.beta_bounds[1]
    return s


def _nac_family(name: str, description: str, filtered: bool, fixed: dict,
                gains: str) -> Controller:
    return Controller(name, description, _NAC_LAW, _nac.STATE_NAMES, _nac.SIGNAL_NAMES,
                      lambda prm: pack(prm, filtered=filtered), _nac_x0, _nac_scale,
                      source=PAPER + ", eqs. 11-50 (the model documentation, sections 3-5)",
                      gains=gains, fixed=fixed)


_PAPER_GAINS = ("c1..c4, Gamma_i, sigma_i, delta0, m1..m4, n1, n2 from the paper's Table 2; "
                "kappa_st, kappa_Rh calibrated to the paper's claims (scripts/calibrate.py)")

CONTROLLERS: dict[str, Controller] = {
    "nac": _nac_family("nac", "NAC: nonlinear filter + landing tire + adaptive RBF "
                       "backstepping", True, {}, _PAPER_GAINS),
    "annc": _nac_family("annc", "ANNC: the same adaptive backstepping without the filter "
                        "(y = xs)", False, {}, _PAPER_GAINS),
    "nac_noadapt": _nac_family(
        "nac_noadapt", "NAC without adaptation (Gamma_i = 0: the networks stay at zero)", True,
        {"Gamma2": 0.0, "Gamma3": 0.0, "Gamma4": 0.0}, _PAPER_GAINS + "; Gamma_i = 0"),
    "nac_nolanding": _nac_family(
        "nac_nolanding", "NAC without the landing tire (kappa_Rh = 0)", True,
        {"kappa_Rh": 0.0}, _PAPER_GAINS + "; kappa_Rh = 0"),
    "lk": _nac_family(
        "lk", "Lin-Kanellakopoulos nonlinear-filter backstepping: the travel-dependent filter, "
        "no landing tire, no RBF networks, beta fixed at its nominal value", True,
        {"kappa_Rh": 0.0, "Gamma2": 0.0, "Gamma3": 0.0, "Gamma4": 0.0, "mu_beta": 0.0},
        "the NAC's c_i, delta0, m_i and kappa_st, so that the comparison isolates what the "
        "landing tire and the networks add (Lin and Kanellakopoulos, IEEE Control Systems "
        "17(3):45-59, 1997)"),
}


_SKY_LAW = Law("skyhook", _sky.MEASURES, _sky.law, _sky.signals, _sky.N_WORK)
_LQR_LAW = Law("lqr", _lqr.MEASURES, _lqr.law, _lqr.signals, _lqr.N_WORK)


def _sky_pack(prm: Params) -> np.ndarray:
    p = pack(prm)
    p[C_SKY], p[C_GND], p[K_P], p[K_A] = prm.c_sky, prm.c_gnd, prm.k_p, prm.k_a
    p[KU_NOM] = 0.5 * (prm.Ku_min + prm.Ku_max)
    return p


def _sky_family(name: str, description: str, fixed: dict, gains: str) -> Controller:
    return Controller(name, description, _SKY_LAW, _sky.STATE_NAMES, _sky.SIGNAL_NAMES,
                      _sky_pack, _sky.initial_state, _sky.state_scale,
                      source="Karnopp, Crosby, Harwood, J. Eng. Ind. 96(2):619-626, 1974 "
                      "(skyhook); Valasek et al., Vehicle System Dynamics 28 suppl., 1997 "
                      "(groundhook); force tracking after Alleyne and Hedrick, IEEE TCST "
                      "3(1):94-101, 1995",
                      gains=gains, fixed=fixed)


_LQR_CACHE: dict[Params, np.ndarray] = {}


def _lqr_pack(prm: Params) -> np.ndarray:
    p = pack(prm)
    if prm not in _LQR_CACHE:
        if len(_LQR_CACHE) > 256:
            _LQR_CACHE.clear()
        _LQR_CACHE[prm] = _lqr.design(prm)
    p[LIN_K:LIN_K + 6] = _LQR_CACHE[prm]
    return p


_SKY_GAINS = ("c_sky, c_gnd: fractions of the body and wheel modes' critical damping; k_p, "
              "k_a: the inner loops an order faster than the body mode (params)")

CONTROLLERS.update({
    "skyhook": _sky_family("skyhook", "skyhook damper -c_sky vs realised through PL "
                           "(Alleyne-Hedrick force tracking)", {"c_gnd": 0.0}, _SKY_GAINS),
    "groundhook": _sky_family("groundhook", "groundhook damper +c_gnd vu realised through PL",
                              {"c_sky": 0.0}, _SKY_GAINS),
    "hybrid": _sky_family("hybrid", "hybrid skyhook-groundhook -c_sky vs + c_gnd vu realised "
                          "through PL", {}, _SKY_GAINS),
    "lqr": Controller("lqr", "LQR full-state feedback on the linearised electrohydraulic "
                      "plant (python-control)", _LQR_LAW, _lqr.STATE_NAMES, _lqr.SIGNAL_NAMES,
                      _lqr_pack, _lqr.initial_state, _lqr.state_scale,
                      source="Hrovat, Automatica 33(10):1781-1817, 1997 (LQR active "
                      "suspension survey); design model: eqs. 1-10 linearised at rest",
                      gains="Bryson's rule on body acceleration, travel, tire deflection and "
                      "current (lqr_* params)"),
})


# H-infinity: optional (its design needs slycot, GPL: pip install "suspensionlab[hinf]")
CONTROLLERS.update({
    "hinf": Controller("hinf", "H-infinity output feedback (travel, vs, PL) on the "
                       "linearised electrohydraulic plant (python-control hinfsyn)",
                       Law("hinf", _hinf.MEASURES, _hinf.law, _hinf.signals, _hinf.N_WORK),
                       _hinf.STATE_NAMES, _hinf.SIGNAL_NAMES, _hinf.pack, _hinf.initial_state,
                       _hinf.state_scale,
                       source="Zhou, Doyle, Glover, Robust and Optimal Control, Prentice Hall "
                       "1996 (central H-infinity controller); SLICOT SB10AD via slycot; design "
                       "model: eqs. 1-10 linearised at rest (the LQR's)",
                       gains="hinfsyn's optimal controller (checked) for the LQR's Bryson "
                       "maxima (lqr_* params), a 20 Hz low-pass on the acceleration, the road "
                       "and sensor-noise scales and a friction-sector and flow-gain uncertainty "
                       "(hinf_* params; chosen on the arena's roads); order 6"),
})


def get(name: str) -> Controller:
    """The registered controller ``name``; a clear error for an unknown one."""
    if not isinstance(name, str):
        raise TypeError(f"controller name must be a string (got {type(name).__name__})")
    try:
        return CONTROLLERS[name.lower()]
    except KeyError:
        raise ValueError(f"unknown controller {name!r}; choose one of "
                         f"{', '.join(sorted(CONTROLLERS))}") from None
