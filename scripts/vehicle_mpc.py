"""The MPC on the full car, with and without wheelbase preview, against the passive car, the
per-corner NAC and the warp-free NAC (docs/vehicle.md section 14, docs/predictive.md "The full
car: wheelbase preview").

    nice -n 10 python scripts/vehicle_mpc.py [--seeds 0,1,2] [--t-end-iso 3]

Every controlled car has the rated valve current (3.73 mA) at every corner; the MPC runs its
default ``mpc_*`` gains. Roads: a 4 cm x 1 m and a 5 cm x 2 m pothole at 15 m/s under the left
wheels, and ISO
8608 class C at 20 m/s (60 m) with isotropic left/right coherence, one run per seed. Printed:
one markdown row per road and system, ratios to the passive car on the same road and seed
(the ISO rows: the mean over the seeds of the ratios).

- Wk: the seat's vertical acceleration, ISO 2631-1 Wk r.m.s. (vehicle_scores ``aw_rms``);
  Wk rear: the same at the rear-left body point (x = -b, y = +t_r / 2);
- tire F: the r.m.s. dynamic tire load / W over the front and over the rear wheels;
- travel use: max |ST| / limit over the four corners (absolute, 1 = a stop), and the rear
  corners' peak |ST| as a ratio;
- warp: the r.m.s. of the warp coordinate w . ST of the travels (ratio) and of the actuator
  forces w . Ap PL (N; the passive car has none).
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from suspensionlab import simulate
from suspensionlab.model.valve import rated_current_mA
from suspensionlab.vehicle.comfort import vehicle_comfort, vehicle_scores
from suspensionlab.vehicle.modal import warp
from suspensionlab.vehicle.params import CORNERS, FullCarParams
from suspensionlab.vehicle.road4 import full_road

POTHOLE = "pothole:0.04x1.0@15:t0=0.1:wheels=left"
DEEP = "pothole:0.05x2.0@15:t0=0.1:wheels=left"  # the passive car's left wheels leave the road
ISO = "iso:C@20:len=60"
SYSTEMS = ("passive", "nac", "nac_modal", "mpc", "mpc_wheelbase")


def corner(r, name: str) -> np.ndarray:
    return np.stack([r[f"{name}_{w}"] for w in CORNERS], -1)


def row(r, fc: FullCarParams) -> dict[str, float]:
    """The figures of one run (module docstring), absolute."""
    sc = vehicle_scores(r)
    pos = fc.positions
    rear_wk = vehicle_comfort(r, x=-fc.b, y=fc.track_r / 2)["aw_rms"]
    tl = {w: sc[f"tire_load_rms_{w}"] for w in CORNERS}
    f = warp(corner(r, "PL") * np.array([p.Ap for p in fc.corners]), pos)
    return {"wk": sc["aw_rms"], "wk_rear": rear_wk,
            "tire_front": float(np.sqrt((tl["fl"] ** 2 + tl["fr"] ** 2) / 2)),
            "tire_rear": float(np.sqrt((tl["rl"] ** 2 + tl["rr"] ** 2) / 2)),
            "travel_use": sc["travel_use"],
            "st_rear": max(sc["st_peak_rl"], sc["st_peak_rr"]),
            "warp_st": float(np.sqrt(np.mean(warp(corner(r, "ST"), pos) ** 2))),
            "warp_f": float(np.sqrt(np.mean(f ** 2))), "lifted": sc["liftoff_wheels"]}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--t-end-pothole", type=float, default=1.5)
    ap.add_argument("--t-end-iso", type=float, default=3.0)
    ap.add_argument("--systems", default=",".join(SYSTEMS))
    a = ap.parse_args()
    base = FullCarParams()
    u = rated_current_mA(base.fl)
    rated = base.replace(**{w: {"u_max_mA": u} for w in CORNERS})
    systems = a.systems.split(",")
    warnings.simplefilter("ignore", RuntimeWarning)
    print(f"rated {u:.3g} mA per corner; ratios to passive (ISO: mean over seeds {a.seeds})")
    print("| road | system | Wk seat | Wk rear | tire F front | tire F rear | travel use "
          "(abs.) | peak travel rear | warp of travel | r.m.s. warp force (N) | wheels lifted "
          "| CPU s |")
    print("|---" * 12 + "|")
    roads = [("pothole 4 cm x 1 m @ 15 m/s, left wheels", [(POTHOLE, 0)], a.t_end_pothole),
             ("pothole 5 cm x 2 m @ 15 m/s, left wheels", [(DEEP, 0)], a.t_end_pothole),
             ("ISO C @ 20 m/s, 60 m, isotropic left/right",
              [(ISO, int(s)) for s in a.seeds.split(",")], a.t_end_iso)]
    for label, runs, t_end in roads:
        res: dict[str, list[dict[str, float]]] = {s: [] for s in ["passive", *systems]}
        cpu = dict.fromkeys(res, 0.0)
        for spec, seed in runs:
            rd = full_road(spec, seed)
            for s in res:
                t = time.process_time()
                r = simulate(s, vehicle="full", road=rd, t_end=t_end,
                             params=base if s == "passive" else rated, max_steps=5_000_000)
                cpu[s] += time.process_time() - t
                res[s].append(row(r, rated))
        for s in systems:
            def ratio(k: str, s: str = s, res: dict = res) -> float:
                return float(np.mean([m[k] / p[k] for m, p in zip(res[s], res["passive"])]))

            m = res[s]
            wf = np.mean([x["warp_f"] for x in m])
            print(f"| {label} | {s} | {ratio('wk'):.3f} | {ratio('wk_rear'):.3f} | "
                  f"{ratio('tire_front'):.3f} | {ratio('tire_rear'):.3f} | "
                  f"{max(x['travel_use'] for x in m):.3f} | {ratio('st_rear'):.3f} | "
                  f"{ratio('warp_st'):.3f} | {wf:.4g} | {max(x['lifted'] for x in m)} | "
                  f"{cpu[s]:.0f} |", flush=True)


if __name__ == "__main__":
    main()
