"""The full car over a one-sided pothole: writes docs/img/vehicle_pothole.png.

    python scripts/vehicle_pothole.py [--out docs/img/vehicle_pothole.png]

A 4 cm deep, 1 m long pothole at 15 m/s under the left front wheel (its rear wheel 2.6 m /
15 m/s = 0.17 s later), t0 = 0.1 s, on the default car (docs/vehicle.md): passive, skyhook
(per corner; on this car modal skyhook is the same), the NAC at every corner with the arena's
rated current budget, and the NAC unlimited as far as it gets (t = 0.3 s: its warp
oscillation, docs/vehicle.md section 7, then takes the integrator's steps below 1 us).
Prints the vehicle scores of each run (quoted in docs/vehicle.md).
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

from suspensionlab import simulate
from suspensionlab.figures import save_both
from suspensionlab.figures.vehicle import fig_corner_motion, warp
from suspensionlab.model.valve import rated_current_mA
from suspensionlab.vehicle.comfort import vehicle_scores
from suspensionlab.vehicle.params import CORNERS, FullCarParams
from suspensionlab.vehicle.road4 import full_road

SPEC = "pothole:0.04x1.0@15:t0=0.1:wheels=left"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, default=Path("docs/img/vehicle_pothole.png"))
    ap.add_argument("--t-end", type=float, default=1.5)
    a = ap.parse_args()
    fc = FullCarParams()
    u = rated_current_mA(fc.fl)
    rated = fc.replace(**{w: {"u_max_mA": u} for w in CORNERS})
    rd = full_road(SPEC, 0)
    warnings.simplefilter("ignore", RuntimeWarning)  # the road's end: it is flat after it
    runs = {
        "passive": simulate("passive", vehicle="full", road=rd, t_end=a.t_end, params=fc),
        "skyhook": simulate("skyhook", vehicle="full", road=rd, t_end=a.t_end, params=fc),
        f"NAC, rated {u:.2f} mA": simulate("nac", vehicle="full", road=rd, t_end=a.t_end,
                                           params=rated, max_steps=2_000_000),
        "NAC, unlimited (to 0.3 s)": simulate("nac", vehicle="full", road=rd, t_end=0.3,
                                              params=fc, max_steps=2_000_000),
    }
    keys = ("aw_rms", "vtv", "aw_roll", "aw_pitch", "roll_peak", "pitch_peak",
            "liftoff_wheels", "travel_use", "tire_load_min_fl", "tire_load_min_fr",
            "tire_load_min_rl", "tire_load_min_rr", "u_peak_mA")
    print("run | steps | max |warp PL| / Ps | " + " | ".join(keys))
    for k, r in runs.items():
        s = vehicle_scores(r)
        wp = float(abs(warp(r)).max()) / fc.fl.Ps
        print(f"{k} | {r.stats.accepted_steps} | {wp:.3g} | "
              + " | ".join(f"{s[x]:.4g}" for x in keys))
    fig = fig_corner_motion(runs, "Full car, 4 cm pothole under the left wheels at 15 m/s "
                                  "(rear 0.17 s later)")
    a.out.parent.mkdir(parents=True, exist_ok=True)
    png, _ = save_both(fig, a.out.with_suffix(""))
    print(f"wrote {png}")


if __name__ == "__main__":
    main()
