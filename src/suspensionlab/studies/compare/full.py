"""The arena on the full car: ``suspensionlab compare --vehicle full`` (docs/vehicle.md,
section 11).

Road specs are the quarter car's (:func:`suspensionlab.events.parse_road_spec`) with one
more option for events and Cases, the wheels they fall under:

- ``iso:C@20:len=100``: ISO 8608 left and right tracks, isotropic coherence, the rear
  wheels wheelbase / speed later (:func:`suspensionlab.vehicle.road4.iso`);
- ``pothole:0.04x1.0@15:wheels=fl``: under the left front wheel only (its rear wheel, if
  in the set, wheelbase / speed later); ``:wheels=`` takes a set of
  :data:`~suspensionlab.vehicle.road4.WHEEL_SETS` (``all``, ``left``, ``right``, ``front``,
  ``rear``, ``fl`` ...) or wheels joined by ``+`` (``fl+rr``); ``:side=left`` is
  ``:wheels=left``. Without it an event or a Case is under all four wheels (in phase for a
  Case, which has no speed).

A full-car run is scored by :func:`suspensionlab.vehicle.comfort.vehicle_scores`; the budget
sets every corner's current limit. A run that diverges, needs more than
:data:`STEPS_PER_S` integration steps per simulated second (the decentralised NAC's warp
oscillation on one-sided inputs, docs/vehicle.md section 7) or is refused up front is a row
with its status, not a crash.
"""

from __future__ import annotations

import re
from typing import Any

from ...model.valve import rated_current_mA
from ...road.events import parse_road_spec
from ...sim.results import SimulationError
from ...vehicle.comfort import empty_vehicle_scores, vehicle_scores
from ...vehicle.params import CORNERS, resolve_fullcar_params
from ...vehicle.road4 import WHEEL_SETS, Road4, from_spec
from ...vehicle.simulate import simulate_full

#: The step budget of a full-car arena run, per simulated second: a healthy NAC car needs
#: about 3 600 (10 s of Case 1 in phase: 35 548 steps), skyhook about 1 500; a run that needs
#: more than this is reported as diverged ("too many steps").
STEPS_PER_S = 20_000
_WHEELS = re.compile(r":(wheels|side)=([A-Za-z+]+)$", re.IGNORECASE)


def split_wheels(text: str) -> tuple[str, str | tuple[str, ...] | None]:
    """(the quarter-car spec, the wheels) of a full-car road spec; wheels None: not given.

    >>> split_wheels("pothole:0.04x1.0@15:wheels=fl")
    ('pothole:0.04x1.0@15', 'fl')
    >>> split_wheels("bump:0.05x2.5@20:wheels=fl+rr")
    ('bump:0.05x2.5@20', ('fl', 'rr'))
    >>> split_wheels("iso:C@20")
    ('iso:C@20', None)

    Parameters
    ----------
    text : str
        A full-car road spec: a quarter-car spec, optionally ending in ``:wheels=...``.
    """
    if not isinstance(text, str):
        raise ValueError(f"road spec must be a string (got {text!r})")
    m = _WHEELS.search(text.strip())
    if m is None:
        if re.search(r":(wheels|side)=", text, re.IGNORECASE):
            raise ValueError(f"road {text!r}: :wheels= (or :side=) must be the last option and "
                             f"name {', '.join(WHEEL_SETS)} or wheels joined by '+'")
        return text.strip(), None
    key, val = m.group(1).lower(), m.group(2).lower()
    base = text.strip()[:m.start()]
    if key == "side" and val not in ("left", "right"):
        raise ValueError(f"road {text!r}: side must be left or right (got {val!r})")
    if val in WHEEL_SETS:
        return base, val
    wheels = tuple(val.split("+"))
    bad = [w for w in wheels if w not in CORNERS]
    if bad or len(set(wheels)) != len(wheels):
        raise ValueError(f"road {text!r}: wheels must be one of {', '.join(WHEEL_SETS)} or "
                         f"distinct wheels of {', '.join(CORNERS)} joined by '+' (got {val!r})")
    return base, wheels


def parse_full_spec(text: str):
    """The quarter-car RoadSpec of a full-car road spec (validated; see :func:`split_wheels`);
    ``:wheels=`` on an ISO road is refused (its two tracks cover all four wheels).

    Parameters
    ----------
    text : str
        A full-car road spec: a quarter-car spec, optionally ending in ``:wheels=...``.
    """

    base, wheels = split_wheels(text)
    sp = parse_road_spec(base)
    if wheels is not None and sp.kind == "iso":
        raise ValueError(f"road {text!r}: an ISO 8608 road has left and right tracks under all "
                         "four wheels; :wheels= applies to events and Cases")
    return sp


def full_road(text: str, seed: int, wheelbase: float = 2.6, track: float = 1.5) -> Road4:
    """The four-wheel road of a full-car road spec with the seed of a seeded road.

    Parameters
    ----------
    text : str
        A full-car road spec: a quarter-car spec, optionally ending in ``:wheels=...``.
    seed : int
        The seed of a seeded road whose spec gives none.
    wheelbase : float
        a + b, m.
    track : float
        Distance between the left and right wheels, m.
    """
    base, wheels = split_wheels(text)
    parse_full_spec(text)
    return from_spec(base, wheels="all" if wheels is None else wheels, track=track,
                     wheelbase=wheelbase, seed=seed)


def run_full_job(job, params=None) -> dict[str, Any]:
    """One full-car arena run (:class:`suspensionlab.arena.Job` with ``vehicle="full"``):
    a row with the job, its status, :func:`~.comfort.vehicle_scores` and its step count.

    Parameters
    ----------
    job : Job
        The run (``vehicle="full"``).
    params : FullCarParams, Params or dict, optional
        The car (default: the default car); the job's budget sets every corner's current limit.
    """

    fc = resolve_fullcar_params(params)
    # the budget owns every corner's current limit
    fc = fc.replace(**{w: p.replace(u_max_mA=rated_current_mA(p) if job.budget == "rated"
                                    else None) for w, p in zip(CORNERS, fc.corners)})
    row: dict[str, Any] = {"controller": job.controller, "road": job.road, "seed": job.seed,
                           "budget": job.budget, "t_end_s": job.t_end, "status": "ok",
                           "detail": "", "vehicle": "full"}
    rd = full_road(job.road, job.seed, fc.wheelbase, 0.5 * (fc.track_f + fc.track_r))
    try:
        res = simulate_full(job.controller, road=rd, t_end=job.t_end, params=fc, dt_out=1e-3,
                            max_steps=max(50_000, int(STEPS_PER_S * job.t_end)))
    except SimulationError as exc:
        row.update(status="diverged", detail=str(exc)[:300], steps=float("nan"),
                   **empty_vehicle_scores())
        return row
    except ValueError as exc:
        row.update(status="refused", detail=str(exc)[:300], steps=float("nan"),
                   **empty_vehicle_scores())
        return row
    row.update(vehicle_scores(res), steps=res.stats.accepted_steps)
    return row
