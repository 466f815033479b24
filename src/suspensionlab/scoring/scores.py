"""The arena's scores of one run: what a ride engineer reads off a road test.

Every score is computed over the whole record of a :class:`~suspensionlab.sim.results.Result`
(from rest at t = 0 to t_end), on its uniform output grid:

Comfort (ISO 2631-1, :mod:`suspensionlab.scoring.comfort`) of the body acceleration ``as`` (m/s^2):
    ``aw_rms`` (Wk-weighted r.m.s., m/s^2), ``vdv`` (m/s^1.75), ``mtvv`` (1 s running r.m.s.,
    m/s^2; NaN for a record shorter than 1 s), ``crest_factor`` (-), and the unweighted
    ``rms_accel`` of the metric dict.
Road holding:
    ``tire_load_rms`` = RMS(F_contact - W) / W (-), the dynamic tire load that the road
    actually sees (the contact force, eq. 2, never below zero);
    ``liftoff_share`` = the share of the record with the wheel off the road (F_contact = 0);
    ``liftoff_time_s`` = the time in the air (s).
Travel (eq. 8):
    ``st_peak`` = max |ST| (m), ``st_rms`` (m) and ``travel_use`` = max(ST_max / ST_E,
    ST_min / ST_C): 1 means a travel limit was reached.
Energy (the servovalve and the pump):
    ``u_rms_mA``, ``u_peak_mA`` (valve current), ``pl_peak_ratio`` = max |PL| / Ps, and
    ``hydraulic_power_W`` = mean of Ps |Q|, the mean power drawn from the constant-pressure
    supply (every flow of the four-way valve comes from Ps, whatever the load does with it;
    Q of eq. 9 at the recorded Av, PL).

The passive suspension has no actuator: its current, pressure and power are zero.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from . import comfort

SCORE_KEYS = ("aw_rms", "vdv", "mtvv", "crest_factor", "rms_accel", "tire_load_rms",
              "liftoff_share", "liftoff_time_s", "st_peak", "st_rms", "travel_use", "u_rms_mA",
              "u_peak_mA", "pl_peak_ratio", "hydraulic_power_W")
SCORE_UNITS = {"aw_rms": "m/s^2", "vdv": "m/s^1.75", "mtvv": "m/s^2", "crest_factor": "-",
               "rms_accel": "m/s^2", "tire_load_rms": "-", "liftoff_share": "-",
               "liftoff_time_s": "s", "st_peak": "m", "st_rms": "m", "travel_use": "-",
               "u_rms_mA": "mA", "u_peak_mA": "mA", "pl_peak_ratio": "-",
               "hydraulic_power_W": "W"}
#: lower is better for every score
SCORE_LABELS = {"aw_rms": "Wk r.m.s. (m/s^2)", "vdv": "VDV (m/s^1.75)", "mtvv": "MTVV (m/s^2)",
                "crest_factor": "crest factor", "rms_accel": "r.m.s. accel. (m/s^2)",
                "tire_load_rms": "r.m.s. tire load / static load",
                "liftoff_share": "share in the air",
                "liftoff_time_s": "time in the air (s)", "st_peak": "peak |ST| (m)",
                "st_rms": "r.m.s. ST (m)", "travel_use": "travel use",
                "u_rms_mA": "r.m.s. current (mA)", "u_peak_mA": "peak current (mA)",
                "pl_peak_ratio": "peak |PL| / Ps", "hydraulic_power_W": "supply power (watts)"}


def valve_flow(av: np.ndarray, pl: np.ndarray, prm) -> np.ndarray:
    """Q (m^3/s) of eq. 9 as the plant computes it (:func:`suspensionlab.model.plant.valve_flow`).

    Parameters
    ----------
    av : ndarray
        The valve opening Av, m^2.
    pl : ndarray
        The load pressure PL, Pa.
    prm : Params
        The parameters (Ps, Cd, rho, dp_eps).
    """
    s = np.sign(av)
    dp = prm.Ps - pl * s
    return prm.Cd * av * dp / np.sqrt(np.sqrt(dp * dp + prm.dp_eps ** 2) * prm.rho)


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def scores(res) -> dict[str, Any]:
    """The scores of one run (module docstring), a dict with :data:`SCORE_KEYS`.

    Parameters
    ----------
    res : Result
        The run (quarter car; a sampled run too).
    """
    t = res.t
    if t.size < 2:
        raise ValueError("scores need a record of at least two samples")
    fs = 1.0 / float(t[1] - t[0])
    prm = res.params
    try:
        c = comfort.evaluate(res["as"], fs, "Wk")
    except ValueError as exc:  # shorter than MTVV's 1-s window: the rest still applies
        if "integration time" not in str(exc):
            raise
        a = res["as"]
        c = {"aw_rms": comfort.weighted_rms(a, fs), "vdv": comfort.vdv(a, fs),
             "mtvv": math.nan, "crest_factor": comfort.crest_factor(a, fs)}
    W = prm.W
    dyn = res["F_contact"] - W
    air = res["F_contact"] <= 0.0
    st = res["ST"]
    u = res["u"]
    q = valve_flow(res["Av"], res["PL"], prm)
    st_max, st_min = float(np.max(st)), float(np.min(st))
    return {
        "aw_rms": float(c["aw_rms"]), "vdv": float(c["vdv"]), "mtvv": float(c["mtvv"]),
        "crest_factor": float(c["crest_factor"]), "rms_accel": _rms(res["as"]),
        "tire_load_rms": _rms(dyn) / W, "liftoff_share": float(np.mean(air)),
        "liftoff_time_s": float(sum(b - a for a, b in res.metrics["liftoff_intervals"])),
        "st_peak": float(np.max(np.abs(st))), "st_rms": _rms(st),
        "travel_use": max(st_max / prm.ST_E, st_min / prm.ST_C, 0.0),
        "u_rms_mA": _rms(u), "u_peak_mA": float(np.max(np.abs(u))),
        "pl_peak_ratio": float(np.max(np.abs(res["PL"]))) / prm.Ps,
        "hydraulic_power_W": prm.Ps * float(np.mean(np.abs(q))),
    }


def empty_scores() -> dict[str, float]:
    """NaN for every score: a run that did not finish."""
    return {k: math.nan for k in SCORE_KEYS}
