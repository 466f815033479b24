"""The arena's full league (docs/arena.md): every controller on the paper's Cases 1-4 and on
ISO 8608 classes A-D at 10, 20 and 30 m/s with 5 seeds, under both valve-current budgets.

    python scripts/arena_study.py [--out arena_out] [--seeds 5] [--len 100] [--workers 2]

Writes the league (league.md/html/csv, runs.csv, figures/) into --out and prints the wall
time and the verdict lines docs/arena.md quotes.
"""

from __future__ import annotations

import argparse
import time

from suspensionlab import compare
from suspensionlab.studies.compare.league import league, relative_to_passive, write_league

CONTROLLERS = ("passive", "skyhook", "groundhook", "hybrid", "lqr", "lk", "nac_noadapt",
               "nac_nolanding", "nac", "annc")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="arena_out")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--len", type=float, default=100.0, help="ISO road length, m")
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    roads = ["case1", "case2", "case3", "case4"] + [
        f"iso:{c}@{v}:len={a.len:g}" for c in "ABCD" for v in (10, 20, 30)]
    t0 = time.perf_counter()
    df = compare(CONTROLLERS, roads, seeds=a.seeds, workers=a.workers)
    wall = time.perf_counter() - t0
    write_league(df, a.out)
    lg = league(df)
    print(f"{len(df)} runs in {wall:.1f} s ({len(df) / wall:.2f} runs/s, {a.workers} workers)")
    print("status:", df.status.value_counts().to_dict())
    for key in ("aw_rms", "tire_load_rms", "st_peak"):
        lg[f"{key}_rel"] = relative_to_passive(lg, key)
    iso = lg[lg.road.str.startswith("iso")]
    for budget in ("ideal", "rated"):
        sub = iso[iso.budget == budget].groupby("controller")[
            ["aw_rms_rel", "tire_load_rms_rel", "st_peak_rel", "u_peak_mA"]].mean()
        print(f"\nISO roads, budget {budget}: mean ratio to passive over classes and speeds")
        print(sub.round(3).to_string())
        cases = lg[(~lg.road.str.startswith("iso")) & (lg.budget == budget)]
        print(f"\nCases 1-4, budget {budget}: liftoff time (s) and travel use")
        print(cases.pivot(index="controller", columns="road",
                          values="liftoff_time_s").round(3).to_string())
        print(cases.pivot(index="controller", columns="road",
                          values="travel_use").round(3).to_string())


if __name__ == "__main__":
    main()
