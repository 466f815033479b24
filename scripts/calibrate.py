"""Calibrate the parameters the paper leaves out (kappa_st, kappa_Rh, mu_beta) against the
paper's claims (MODEL.md section 7), by an exhaustive grid over the fast simulator.

Run:  python scripts/calibrate.py [--quick]

The score of a candidate counts the claims it breaks (each a hard requirement) and, among those
that break none, prefers compensation closest to the paper's NAC figures. The grid, the scores
and the winner are printed; the winner is what src/suspensionlab/params.py ships as
``calibrated``. Reproducible: no randomness, fixed grid.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import time

from suspensionlab import simulate
from suspensionlab.results import SimulationError

PAPER_NAC_COMP = {1: [80.0], 2: [75.0, 88.0], 3: [72.0], 4: [75.5]}


def evaluate(kst: float, krh: float, mub: float, max_steps: int = 150_000) -> dict:
    prm = {"kappa_st": kst, "kappa_Rh": krh, "mu_beta": mub}
    out = {"kappa_st": kst, "kappa_Rh": krh, "mu_beta": mub, "broken": [], "err": 0.0}
    for case in (1, 2, 3, 4):
        try:
            r = simulate("nac", case=case, params=prm, max_steps=max_steps)
        except SimulationError as exc:
            out["broken"].append(f"case{case}: did not finish ({str(exc)[:60]})")
            continue
        m = r.metrics
        out[f"case{case}"] = {k: m[k] for k in ("compensation_pct_windows", "st_min", "st_max",
                                                "rh_max", "pl_max_abs", "u_max_abs")}
        out[f"case{case}"]["liftoff"] = m["liftoff_intervals"]
        if case == 3 and m["st_min"] <= r.params.ST_C:
            out["broken"].append("case3: ST reaches ST_C")
        if case == 4 and m["st_max"] >= r.params.ST_E:
            out["broken"].append("case4: ST reaches ST_E")
        if case == 2:
            long = [iv for iv in m["liftoff_intervals"] if iv[1] - iv[0] > 0.010]
            if long:
                out["broken"].append(f"case2: liftoff longer than 10 ms {long}")
        for c in m["compensation_pct_windows"]:
            if not 60.0 <= c <= 90.0:
                out["broken"].append(f"case{case}: compensation {c:.1f} % outside 60-90 %")
        if m["pl_max_abs"] >= r.params.Ps:
            out["broken"].append(f"case{case}: |PL| reaches Ps")
        for c, ref in zip(m["compensation_pct_windows"], PAPER_NAC_COMP[case]):
            out["err"] += (c - ref) ** 2
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="a 3 x 3 x 1 grid")
    ap.add_argument("--json", help="write every candidate's evaluation here")
    a = ap.parse_args(argv)
    if a.quick:
        grid = list(itertools.product([1.0, 5.0, 20.0], [1.0, 5.0, 20.0], [1e-3]))
    else:
        grid = list(itertools.product([1, 2, 3, 4, 5, 6, 8, 10, 20],
                                      [0, 0.5, 1, 1.5, 2, 3, 5, 10],
                                      [1e-3]))
    t0 = time.perf_counter()
    rows = []
    for kst, krh, mub in grid:
        r = evaluate(float(kst), float(krh), float(mub))
        rows.append(r)
        print(f"kappa_st={kst:<6g} kappa_Rh={krh:<6g} mu_beta={mub:<7g} broken={len(r['broken'])}"
              f" err={r['err']:.1f}  {'; '.join(r['broken'])[:150]}", flush=True)
    best = min(rows, key=lambda r: (len(r["broken"]), r["err"]))
    print(f"\n{len(rows)} candidates in {time.perf_counter() - t0:.0f} s")
    print("best:", json.dumps({k: best[k] for k in ("kappa_st", "kappa_Rh", "mu_beta",
                                                    "broken", "err")}))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
