"""Calibrate the parameters the paper leaves out (kappa_st, kappa_Rh, mu_beta) against the
paper's claims (docs/model.md section 7), by an exhaustive grid over the fast simulator.

Run:  python scripts/calibrate.py [--quick] [--json FILE]   # FILE: strict JSON, written atomically
      python scripts/calibrate.py --sensitivity   # the assumed parameters change no verdict

The score of a candidate counts the claims it breaks, each with a margin so that no verdict
hangs on the solver tolerance (Case 3 and 4 travel 1 mm inside the limits, compensation within
61-89 %, |PL| < 0.97 Ps off Case 2, finishing), then the total liftoff time in Case 2 (the
paper's NAC keeps contact but for instants, which this plant cannot reproduce: see
docs/errata.md and docs/claims.md), then the distance to the paper's NAC compensation figures.
The grid, the scores and the winner are printed; the winner is what
src/suspensionlab/params.py ships as ``calibrated``. Reproducible: no randomness, fixed grid.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
import time

from suspensionlab import simulate
from suspensionlab.infra.outdir import atomic_write
from suspensionlab.model.params import DEFAULT_RBF_RANGE
from suspensionlab.sim.results import SimulationError

PAPER_NAC_COMP = {1: [80.0], 2: [75.0, 88.0], 3: [72.0], 4: [75.5]}
# Margins that keep a verdict robust to the solver tolerance and the output grid
# (reproduce --quick must not flip a claim): 1 mm of travel, 3 % of Ps, 1 point of compensation.
ST_MARGIN = 1e-3
PL_MARGIN = 0.97
COMP_RANGE = (61.0, 89.0)


def evaluate(kst: float, krh: float, mub: float, max_steps: int = 300_000) -> dict:
    """Run the NAC on Cases 1-4 and list the claims (docs/model.md section 7) it breaks."""
    prm = {"kappa_st": kst, "kappa_Rh": krh, "mu_beta": mub}
    out = {"kappa_st": kst, "kappa_Rh": krh, "mu_beta": mub, "broken": [], "err": 0.0,
           "case2_liftoff_s": float("inf")}
    for case in (1, 2, 3, 4):
        try:
            r = simulate("nac", case=case, params=prm, max_steps=max_steps)
        except SimulationError as exc:
            out["broken"].append(f"case{case}: did not finish ({str(exc)[:60]})")
            continue
        m = r.metrics
        out[f"case{case}"] = {k: m[k] for k in ("st_min", "st_max", "rh_max", "pl_max_abs",
                                                "u_max_abs", "liftoff_intervals")}
        out[f"case{case}"]["compensation_pct_windows"] = r.compensation_windows
        if case == 3 and m["st_min"] <= r.params.ST_C + ST_MARGIN:
            out["broken"].append("case3: ST within 1 mm of ST_C")
        if case == 4 and m["st_max"] >= r.params.ST_E - ST_MARGIN:
            out["broken"].append("case4: ST within 1 mm of ST_E")
        if case == 2:
            # soft: the paper's NAC keeps contact but for instants; minimise the liftoff time
            out["case2_liftoff_s"] = sum(b - a for a, b in m["liftoff_intervals"])
        for c in r.compensation_windows:
            if not COMP_RANGE[0] <= c <= COMP_RANGE[1]:
                out["broken"].append(f"case{case}: compensation {c:.1f} % outside 61-89 %")
        if case != 2 and m["pl_max_abs"] >= PL_MARGIN * r.params.Ps:
            out["broken"].append(f"case{case}: |PL| above 0.97 Ps")
        for c, ref in zip(r.compensation_windows, PAPER_NAC_COMP[case]):
            out["err"] += (c - ref) ** 2
    return out


def rank(r: dict) -> tuple:
    """Fewest broken claims, then least Case-2 liftoff (5 ms bins), then closest compensation."""
    lift = r["case2_liftoff_s"]
    return (len(r["broken"]), round(lift / 0.005) if lift < 1e9 else 10**9, r["err"])


SENSITIVITY = {
    "RBF ranges x0.5": {"rbf_range": tuple(0.5 * r for r in DEFAULT_RBF_RANGE)},
    "RBF ranges x2": {"rbf_range": tuple(2.0 * r for r in DEFAULT_RBF_RANGE)},
    "Ku = Ku_min": {"Ku": 2.72e-6},
    "Ku = Ku_max": {"Ku": 3.33e-6},
    "no actuator friction": {"Fc0": 0.0, "Fs0": 0.0, "sigma_f": 0.0},
    "friction x5": {"Fc0": 100.0, "Fs0": 50.0, "sigma_f": 250.0},
    "mu_beta = 0": {"mu_beta": 0.0},
    "mu_beta = 0.1": {"mu_beta": 0.1},
}


def sensitivity() -> None:
    """Do the assumed parameters drive any verdict? Every claim under each variation."""
    from suspensionlab.studies.paper.claims import evaluate_claims

    def verdicts(extra):
        runs = {(s, c): simulate(s, case=c, params=extra)
                for s in ("nac", "annc", "passive") for c in (1, 2, 3, 4)}
        return runs, {r["id"]: r["holds"] for r in evaluate_claims(runs)}

    _, ref = verdicts({})
    print(f"defaults: {sum(ref.values())} of {len(ref)} claims hold")
    for name, extra in SENSITIVITY.items():
        runs, v = verdicts(extra)
        flips = [k for k in v if v[k] != ref[k]]
        lo = [round(b - a, 3) for a, b in runs["nac", 2].metrics["liftoff_intervals"]]
        print(f"{name:22} holds {sum(v.values())}/{len(v)}  flipped: {flips or 'none'}  "
              f"C3 min ST {runs['nac', 3].metrics['st_min']:.4f}  C4 max ST "
              f"{runs['nac', 4].metrics['st_max']:.4f}  C2 liftoffs {lo} s", flush=True)


def _finite(obj: object) -> object:
    """``obj`` with every non-finite float replaced by None, for strict JSON."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    return obj


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="a 3 x 3 x 1 grid")
    ap.add_argument("--json", help="write every candidate's evaluation here")
    ap.add_argument("--sensitivity", action="store_true",
                    help="instead: show that the assumed parameters change no verdict")
    a = ap.parse_args(argv)
    if a.sensitivity:
        sensitivity()
        return 0
    if a.quick:
        grid = list(itertools.product([1.0, 5.0, 20.0], [1.0, 5.0, 20.0], [1e-3]))
    else:
        grid = list(itertools.product([1, 2, 2.5, 3, 3.25, 3.5, 3.75, 4, 5, 6, 8],
                                      [0, 0.5, 1, 1.5, 2, 2.5, 3, 5, 10],
                                      [1e-3]))
    t0 = time.perf_counter()
    rows: list[dict] = []
    for kst, krh, mub in grid:
        r = evaluate(float(kst), float(krh), float(mub))
        rows.append(r)
        print(f"kappa_st={kst:<6g} kappa_Rh={krh:<6g} mu_beta={mub:<7g} broken={len(r['broken'])}"
              f" case2 liftoff={r['case2_liftoff_s'] * 1e3:.0f} ms err={r['err']:.1f}  "
              f"{'; '.join(r['broken'])[:120]}", flush=True)
    best = min(rows, key=rank)
    print(f"\n{len(rows)} candidates in {time.perf_counter() - t0:.0f} s")
    print("best:", json.dumps({k: best[k] for k in ("kappa_st", "kappa_Rh", "mu_beta",
                                                    "broken", "case2_liftoff_s", "err")}))
    if a.json:
        # atomically (an interrupted run never leaves a truncated file) and strict JSON
        # (RFC 8259 has no Infinity: a candidate that did not finish Case 2 gets null)
        atomic_write(a.json, lambda f: json.dump(_finite(rows), f, indent=1, allow_nan=False))
        print(f"wrote {a.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
