"""The warp-free full-car NAC (``nac_modal``) against the per-corner NAC and the passive car
on a one-sided pothole and an ISO road with left/right coherence (docs/robust.md).

    python scripts/vehicle_modal.py [--gains paper|hardware-1kHz] [--t-end-iso 3]

Every controlled car has the rated valve current (3.73 mA) at every corner, as in
docs/vehicle.md section 7; the warp coordinate is w . v with w the unit null vector of J^T
(vehicle/modal.py). Prints one markdown row per road and system.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from suspensionlab import presets, simulate
from suspensionlab.model.valve import rated_current_mA
from suspensionlab.vehicle.comfort import vehicle_scores
from suspensionlab.vehicle.modal import warp
from suspensionlab.vehicle.params import CORNERS, FullCarParams
from suspensionlab.vehicle.road4 import full_road

ROADS = {"pothole 4 cm x 1 m @ 15 m/s, left wheels": "pothole:0.04x1.0@15:t0=0.1:wheels=left",
         "ISO C @ 20 m/s, 60 m, isotropic left/right": "iso:C@20:len=60"}


def corner(r, name: str) -> np.ndarray:
    return np.stack([r[f"{name}_{w}"] for w in CORNERS], -1)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--gains", default="paper", help="paper or a preset name")
    ap.add_argument("--t-end-pothole", type=float, default=1.5)
    ap.add_argument("--t-end-iso", type=float, default=3.0)
    ap.add_argument("--systems", default="passive,nac,nac_modal")
    a = ap.parse_args()
    prm = None if a.gains == "paper" else presets.load(a.gains)
    base = FullCarParams() if prm is None else FullCarParams().replace(
        **{w: prm for w in CORNERS})
    u = rated_current_mA(base.fl)
    rated = base.replace(**{w: {"u_max_mA": u} for w in CORNERS})
    pos = base.positions
    warnings.simplefilter("ignore", RuntimeWarning)
    print(f"gains {a.gains}, rated {u:.3g} mA per corner")
    print("| road | system | seat Wk (m/s^2) | roll acc. Wk (rad/s^2) | pitch acc. Wk (rad/s^2)"
          " | wheels lifted | travel use | max tire load r.m.s. / W | max abs warp, target xf"
          " (mm) | max abs warp, actuator force Ap PL (N) | r.m.s. warp force (N) | max abs "
          "warp, travel (mm) | steps | s |")
    print("|---" * 14 + "|")
    for label, spec in ROADS.items():
        rd = full_road(spec, 0)
        t_end = a.t_end_iso if spec.startswith("iso") else a.t_end_pothole
        for s in a.systems.split(","):
            t = time.time()
            try:
                r = simulate(s, vehicle="full", road=rd, t_end=t_end,
                             params=base if s == "passive" else rated, max_steps=5_000_000)
            except Exception as exc:  # noqa: BLE001 - a diverged run is a row too
                print(f"| {label} | {s} | failed: {' '.join(str(exc).split())[:120]} |")
                continue
            sc = vehicle_scores(r)
            tl = max(sc[f"tire_load_rms_{w}"] for w in CORNERS) if \
                "tire_load_rms_fl" in sc else sc["tire_load_rms"]
            if s == "passive":
                wxf = wf = wfr = "-"
            else:
                wxf = f"{1e3 * np.abs(warp(corner(r, 'xf'), pos)).max():.3g}"
                f = warp(corner(r, "PL") * base.fl.Ap, pos)
                wf, wfr = f"{np.abs(f).max():.4g}", f"{np.sqrt(np.mean(f ** 2)):.4g}"
            wst = 1e3 * np.abs(warp(corner(r, "ST"), pos)).max()
            print(f"| {label} | {s} | {sc['aw_rms']:.3g} | {sc['aw_roll']:.3g} | "
                  f"{sc['aw_pitch']:.3g} | {sc['liftoff_wheels']} | {sc['travel_use']:.3g} | "
                  f"{tl:.3g} | {wxf} | {wf} | {wfr} | {wst:.3g} | {r.stats.accepted_steps} "
                  f"| {time.time() - t:.0f} |", flush=True)


if __name__ == "__main__":
    main()
