"""The arena on the full car: ``suspensionlab compare --vehicle full`` (docs/vehicle.md,
section 11).

Road specs are the quarter car's (:func:`suspensionlab.road.parse_road_spec`) with one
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

from typing import Any

from ...model.valve import rated_current_mA
from ...sim.results import SimulationError
from ...vehicle.comfort import empty_vehicle_scores, vehicle_scores
from ...vehicle.params import CORNERS, resolve_fullcar_params
from ...vehicle.road4 import full_road
from ...vehicle.simulate import simulate_full

#: The step budget of a full-car arena run, per simulated second: a healthy NAC car needs
#: about 3 600 (10 s of Case 1 in phase: 35 548 steps), skyhook about 1 500; a run that needs
#: more than this is reported as diverged ("too many steps").
STEPS_PER_S = 20_000


def run_full_job(job, params=None) -> dict[str, Any]:
    """One full-car arena run (a :class:`suspensionlab.studies.compare.run.Job` with
    ``vehicle="full"``): a row with the job, its status,
    :func:`~suspensionlab.vehicle.comfort.vehicle_scores` and its step count.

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
                           "detail": "", "vehicle": "full",
                           "loop": "continuous"}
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
