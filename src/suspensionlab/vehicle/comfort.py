"""ISO 2631-1 on the vehicle, and the full car's arena scores (docs/vehicle.md, section 10).

Comfort is evaluated at a seat point on the body, the driver's by default
(:data:`SEAT_X`, :data:`SEAT_Y`: x forward and y left of the CG, ISO 8855 axes as
:mod:`suspensionlab.vehicle.fullcar`). The rigid body gives the seat point's vertical motion
by eq. V1 of docs/vehicle.md, differentiated twice::

    z_seat = z - x theta + y phi,      a_z = d2z/dt2 - x d2theta/dt2 + y d2phi/dt2    (m/s^2)

ISO 2631-1:1997, for a seated person (clause 8.2.2, comfort; weightings of clause 6.4 and
Annex A, :mod:`suspensionlab.scoring.comfort`): the vertical seat-surface acceleration is weighted
with Wk; the rotational accelerations on the seat surface (rad/s^2) with We: roll (r_x, about
x) and pitch (r_y, about y). The vibration total value combines the axes by the
root-sum-of-squares of clause 6.5 (formula (9)) with the multiplying factors k of clause
8.2.2 for the seat surface::

    a_v = (k_z^2 a_wz^2 + k_rx^2 a_wrx^2 + k_ry^2 a_wry^2)^(1/2),
    k_z = 1,  k_rx = 0.63 m/rad,  k_ry = 0.40 m/rad   (k_rz = 0.20 m/rad: no yaw here)

(:data:`K_FACTORS`; the x and y seat-surface translations, k = 1, are zero on this model: the
body has no longitudinal or lateral degree of freedom and the seat point is taken at the CG's
height, so pitch and roll move it vertically only.)

:func:`vehicle_scores` gives one full-car run the quarter car's arena score names
(:data:`suspensionlab.scoring.scores.SCORE_KEYS`, so that the league tables work unchanged) with a
vehicle meaning, and the vehicle's own keys (:data:`VEHICLE_KEYS`):

- comfort (``aw_rms``, ``vdv``, ``mtvv``, ``crest_factor``, ``rms_accel``): the seat point's
  vertical acceleration, Wk (as the quarter car's body acceleration);
- road holding, travel and energy: the worst corner (max over the four) of the quarter car's
  score; ``hydraulic_power_W`` is the sum of the four corners (the car's supply);
- ``vtv`` (a_v above, m/s^2), ``aw_roll``, ``aw_pitch`` (We r.m.s., rad/s^2), the peak and
  r.m.s. pitch and roll angles (rad) and rates (rad/s), ``liftoff_wheels`` (how many wheels
  left the road);
- per wheel (suffix ``_fl`` ... ``_rr``, :data:`CORNER_KEYS`): the quarter car's road-holding,
  travel and current scores, and ``tire_load_min`` = min F_contact / W (0: the wheel left
  the road).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..scoring import comfort
from ..scoring.scores import SCORE_KEYS, valve_flow
from .params import CORNERS

#: The default seat point (the driver of a left-hand-drive car), m from the CG: x forward,
#: y left. Assumed (a mid-size car, docs/vehicle.md section 10): the driver's hip point sits
#: about 1.1 m behind the front axle (a = 1.3 m) and 0.37 m left of the centre line.
SEAT_X = 0.2
SEAT_Y = 0.37

#: ISO 2631-1:1997 clause 8.2.2 multiplying factors for comfort, seat surface of a seated
#: person: translational x, y, z 1 (-), rotational r_x (roll) 0.63, r_y (pitch) 0.40,
#: r_z (yaw) 0.20 (m/rad).
K_FACTORS = {"x": 1.0, "y": 1.0, "z": 1.0, "rx": 0.63, "ry": 0.40, "rz": 0.20}

#: the per-wheel scores (each with the suffixes _fl, _fr, _rl, _rr)
CORNER_KEYS = ("tire_load_rms", "tire_load_min", "liftoff_share", "liftoff_time_s", "st_peak",
               "travel_use", "u_rms_mA", "u_peak_mA")
#: the vehicle's own scores (after SCORE_KEYS)
VEHICLE_KEYS = ("vtv", "aw_roll", "aw_pitch", "roll_peak", "pitch_peak", "roll_rms",
                "pitch_rms", "roll_rate_peak", "pitch_rate_peak", "roll_rate_rms",
                "pitch_rate_rms", "heave_peak", "liftoff_wheels")
VEHICLE_UNITS = {"vtv": "m/s^2", "aw_roll": "rad/s^2", "aw_pitch": "rad/s^2",
                 "roll_peak": "rad", "pitch_peak": "rad", "roll_rms": "rad",
                 "pitch_rms": "rad", "roll_rate_peak": "rad/s", "pitch_rate_peak": "rad/s",
                 "roll_rate_rms": "rad/s", "pitch_rate_rms": "rad/s", "heave_peak": "m",
                 "liftoff_wheels": "-"}
#: every key :func:`vehicle_scores` returns, in order
FULL_SCORE_KEYS = (SCORE_KEYS + VEHICLE_KEYS
                   + tuple(f"{k}_{w}" for w in CORNERS for k in CORNER_KEYS))
# how a quarter-car score of the four corners becomes the car's
_SUMMED = ("hydraulic_power_W",)


def _point(name: str, value: object) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.floating)):
        raise ValueError(f"{name} must be a number of metres (got {value!r})")
    v = float(value)
    if not (np.isfinite(v) and abs(v) <= 10.0):
        raise ValueError(f"{name} must be within +-10 m of the CG (got {value!r})")
    return v


def check_seat(seat: object) -> tuple[float, float]:
    """A seat point (x, y), m from the CG, checked: two finite numbers within +-10 m (a bool,
    a string or NaN is refused with the coordinate's name).

    Parameters
    ----------
    seat : (float, float)
        x forward and y left of the centre of gravity, m.

    Returns
    -------
    (float, float)
        The point.
    """
    if isinstance(seat, (str, bytes)) or not hasattr(seat, "__len__") or len(seat) != 2:
        raise ValueError(f"seat must be (x, y), two numbers of metres from the CG (got "
                         f"{seat!r})")
    return _point("seat x", seat[0]), _point("seat y", seat[1])


def seat_acceleration(res, x: float = SEAT_X, y: float = SEAT_Y) -> np.ndarray:
    """Vertical acceleration (m/s^2) of the body point (x, y) m from the CG (eq. V1):
    heave_acc - x pitch_acc + y roll_acc.

    >>> import numpy as np
    >>> r = {"heave_acc": np.ones(2), "pitch_acc": np.ones(2), "roll_acc": np.zeros(2)}
    >>> seat_acceleration(r, 0.5, 0.0).tolist()
    [0.5, 0.5]

    Parameters
    ----------
    res : FullCarResult or dict
        The run (or a dict of its signals: ``heave_acc``, ``pitch_acc``, ``roll_acc``, ...).
    x, y : float
        The seat's position from the centre of gravity, m (x forward, y left).
    """
    xs, ys = _point("seat x", x), _point("seat y", y)
    return res["heave_acc"] - xs * res["pitch_acc"] + ys * res["roll_acc"]


def vibration_total_value(aw: dict[str, float]) -> float:
    """a_v (m/s^2) of ISO 2631-1 formula (9) with the seat-surface factors of clause 8.2.2:
    ``aw`` maps axes of :data:`K_FACTORS` ("z", "rx", ...) to their weighted r.m.s. values
    (m/s^2 for x, y, z; rad/s^2 for rx, ry, rz).

    >>> round(vibration_total_value({"z": 0.3, "rx": 0.5, "ry": 0.5}), 4)
    0.4788

    Parameters
    ----------
    aw : dict of str to float
        Weighted r.m.s. value per axis of :data:`K_FACTORS`: m/s^2 for "x", "y", "z", rad/s^2
        for "rx", "ry", "rz".
    """
    total = 0.0
    for axis, a in aw.items():
        if axis not in K_FACTORS:
            raise ValueError(f"axis must be one of {', '.join(K_FACTORS)} (got {axis!r})")
        total += (K_FACTORS[axis] * float(a)) ** 2
    return float(np.sqrt(total))


def vehicle_comfort(res, x: float = SEAT_X, y: float = SEAT_Y) -> dict[str, float]:
    """ISO 2631-1 at the seat point (x, y) of one full-car run (module docstring).

    Parameters
    ----------
    res : FullCarResult or dict
        The run (or a dict of its signals: ``heave_acc``, ``pitch_acc``, ``roll_acc``, ...).
    x, y : float
        The seat's position from the centre of gravity, m (x forward, y left).

    Returns
    -------
    dict
        ``aw_rms``, ``vdv``, ``mtvv`` (NaN on a record shorter than its 1 s integration
        time), ``crest_factor`` (Wk, seat vertical), ``rms_accel``
        (unweighted seat vertical), ``aw_roll``, ``aw_pitch`` (We, rad/s^2) and ``vtv``.
    """
    t = res["t"] if isinstance(res, dict) else res.t
    if t.size < 2:
        raise ValueError("comfort needs a record of at least two samples")
    fs = 1.0 / float(t[1] - t[0])
    a_z = seat_acceleration(res, x, y)
    if t.size >= round(fs):
        c = comfort.evaluate(a_z, fs, "Wk")
    else:  # MTVV needs one 1-s integration time (ISO 2631-1 6.3.1): NaN on a shorter record
        c = {"aw_rms": comfort.weighted_rms(a_z, fs, "Wk"), "vdv": comfort.vdv(a_z, fs, "Wk"),
             "mtvv": float("nan"), "crest_factor": comfort.crest_factor(a_z, fs, "Wk")}
    roll = comfort.weighted_rms(res["roll_acc"], fs, "We")
    pitch = comfort.weighted_rms(res["pitch_acc"], fs, "We")
    return {"aw_rms": float(c["aw_rms"]), "vdv": float(c["vdv"]), "mtvv": float(c["mtvv"]),
            "crest_factor": float(c["crest_factor"]),
            "rms_accel": float(np.sqrt(np.mean(a_z ** 2))), "aw_roll": float(roll),
            "aw_pitch": float(pitch),
            "vtv": vibration_total_value({"z": c["aw_rms"], "rx": roll, "ry": pitch})}


def _rms(v: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(v))))


def _corner_scores(res, wheel: str) -> dict[str, float]:
    """The quarter car's road-holding, travel and energy scores (same formulas as
    :mod:`suspensionlab.scoring.scores`) of one corner, and tire_load_min."""
    prm = res.params.corners[CORNERS.index(wheel)]
    s = res.corner(wheel)
    W = prm.W
    fc = s["F_contact"]
    st = s["ST"]
    q = valve_flow(s["Av"], s["PL"], prm)
    air = res.corner_metrics(wheel)["liftoff_intervals"]
    return {"tire_load_rms": _rms(fc - W) / W, "tire_load_min": float(np.min(fc)) / W,
            "liftoff_share": float(np.mean(fc <= 0.0)),
            "liftoff_time_s": float(sum(b - a for a, b in air)),
            "st_peak": float(np.max(np.abs(st))), "st_rms": _rms(st),
            "travel_use": max(float(np.max(st)) / prm.ST_E, float(np.min(st)) / prm.ST_C, 0.0),
            "u_rms_mA": _rms(s["u"]), "u_peak_mA": float(np.max(np.abs(s["u"]))),
            "pl_peak_ratio": float(np.max(np.abs(s["PL"]))) / prm.Ps,
            "hydraulic_power_W": prm.Ps * float(np.mean(np.abs(q)))}


def vehicle_scores(res, x: float = SEAT_X, y: float = SEAT_Y) -> dict[str, Any]:
    """The scores of one full-car run (a :class:`~.result.FullCarResult`), a dict with
    :data:`FULL_SCORE_KEYS` (module docstring); the seat at (x, y) m from the CG.

    Parameters
    ----------
    res : FullCarResult
        The run.
    x, y : float
        The seat's position from the centre of gravity, m (x forward, y left).
    """
    out: dict[str, Any] = {}
    cm = vehicle_comfort(res, x, y)
    per = {w: _corner_scores(res, w) for w in CORNERS}
    for k in SCORE_KEYS:
        if k in cm:
            out[k] = cm[k]
        elif k in _SUMMED:
            out[k] = float(sum(per[w][k] for w in CORNERS))
        else:
            out[k] = float(max(per[w][k] for w in CORNERS))
    out["vtv"], out["aw_roll"], out["aw_pitch"] = cm["vtv"], cm["aw_roll"], cm["aw_pitch"]
    for b in ("roll", "pitch"):
        out[f"{b}_peak"] = float(np.max(np.abs(res[b])))
        out[f"{b}_rms"] = _rms(res[b])
        out[f"{b}_rate_peak"] = float(np.max(np.abs(res[f"{b}_rate"])))
        out[f"{b}_rate_rms"] = _rms(res[f"{b}_rate"])
    out["heave_peak"] = float(np.max(np.abs(res["heave"])))
    out["liftoff_wheels"] = int(sum(per[w]["liftoff_time_s"] > 0 or per[w]["tire_load_min"]
                                    <= 0.0 for w in CORNERS))
    for w in CORNERS:
        for k in CORNER_KEYS:
            out[f"{k}_{w}"] = per[w][k]
    return out


def empty_vehicle_scores() -> dict[str, float]:
    """NaN for every full-car score: a run that did not finish."""
    return {k: float("nan") for k in FULL_SCORE_KEYS}


__all__ = ["SEAT_X", "SEAT_Y", "K_FACTORS", "CORNER_KEYS", "VEHICLE_KEYS", "FULL_SCORE_KEYS",
           "check_seat", "seat_acceleration", "vibration_total_value", "vehicle_comfort",
           "vehicle_scores", "empty_vehicle_scores"]
