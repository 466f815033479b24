"""The robust NAC of docs/robust.md: its 1 000-plant robustness and its comfort on ISO roads.

    python scripts/robust_study.py robustness --preset nac-robust-1kHz --predictor -n 1000
    python scripts/robust_study.py comfort --seeds 5

``robustness``: the preset (design) on ``n`` true plants of
:func:`suspensionlab.studies.robustness.variants` (seed 0) in the 1 kHz ECU (with the delay
predictor if ``--predictor``), on the no-liftoff Cases 1, 3 and 4; prints the probabilities
with their Wilson 95 % intervals and writes the runs to ``--csv``.
``comfort``: Wk r.m.s. and r.m.s. tire load as ratios to passive on ISO 8608 class C at
20 m/s (100 m) over ``--seeds`` seeds (the same road and noise seed for every entry), each
entry in its 1 kHz ECU; also at ISO A, B, D and at 10 and 30 m/s with ``--all-roads``.
"""

from __future__ import annotations

import argparse
import sys
import warnings

import numpy as np

from suspensionlab import presets, simulate
from suspensionlab.hardware import Hardware
from suspensionlab.road.events import parse_road_spec
from suspensionlab.scoring.scores import scores
from suspensionlab.sim.sampled import simulate_sampled
from suspensionlab.studies import robustness as R

ENTRIES = (("hardware-1kHz", False), ("hardware-1kHz", True), ("nac-robust-1kHz", True),
           ("nac-robust-1kHz", False))


def robustness(a) -> None:
    prm = presets.load(a.preset)
    hw = Hardware.ecu(1000.0, params=prm, predictor=a.predictor)
    label = f"{a.preset}{' + predictor' if a.predictor else ''}"
    df = R.run([(label, "nac", prm)], ["case1", "case3", "case4"], n=a.n, seed=0,
               hardware=hw, workers=a.workers,
               progress=lambda i, n: print(f"\r{i}/{n}", end="", file=sys.stderr))
    print(file=sys.stderr)
    if a.csv:
        df.to_csv(a.csv, index=False)
    s = R.summary(df)
    for _, r in s.iterrows():
        cells = [f"{r['road']}"]
        for ev in ("limit_cycle", "liftoff", "travel_limit", "divergence"):
            cells.append(f"{ev} {int(r[f'n_{ev}'])}/{int(r[f'm_{ev}'])} = {r[f'p_{ev}']:.3g} "
                         f"[{r[f'p_{ev}_lo']:.3g}, {r[f'p_{ev}_hi']:.3g}]")
        print(label, " | ".join(cells))


def comfort(a) -> None:
    roads = ["iso:C@20:len=100"]
    if a.all_roads:
        roads += ["iso:A@20:len=100", "iso:B@20:len=100", "iso:D@20:len=100",
                  "iso:C@10:len=50", "iso:C@30:len=150"]
    warnings.simplefilter("ignore", RuntimeWarning)
    print("| road | controller | Wk r.m.s. / passive | r.m.s. tire load / passive | "
          "travel use | time in the air (s) |")
    print("|---|---|---|---|---|---|")
    for road in roads:
        sp = parse_road_spec(road)
        for name, pred in a.entries:
            if name not in presets.names():
                continue
            prm = presets.load(name)
            hw = Hardware.ecu(1000.0, params=prm, predictor=pred)
            wk, tl, tu, air = [], [], [], []
            for seed in range(a.seeds):
                rd = sp.build(seed)
                t_end = sp.default_t_end()
                base = scores(simulate("passive", road=rd, t_end=t_end, dt_out=1e-3))
                s = scores(simulate_sampled("nac", road=rd, t_end=t_end, params=prm,
                                            hardware=hw, seed=seed))
                wk.append(s["aw_rms"] / base["aw_rms"])
                tl.append(s["tire_load_rms"] / base["tire_load_rms"])
                tu.append(s["travel_use"])
                air.append(s["liftoff_time_s"])
            print(f"| {road} | {name}{' + predictor' if pred else ''} | "
                  f"{np.mean(wk):.3f} ({min(wk):.3f}-{max(wk):.3f}) | "
                  f"{np.mean(tl):.3f} ({min(tl):.3f}-{max(tl):.3f}) | {max(tu):.3f} | "
                  f"{max(air):.3g} |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("robustness")
    p.add_argument("--preset", default="nac-robust-1kHz")
    p.add_argument("--predictor", action="store_true")
    p.add_argument("-n", type=int, default=1000)
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--csv", default="")
    p = sub.add_parser("comfort")
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--all-roads", action="store_true")
    p.add_argument("--entries", default=",".join(f"{n}:{int(p)}" for n, p in ENTRIES),
                   help="preset:predictor (1/0), comma-separated")
    a = ap.parse_args()
    if a.cmd == "comfort":
        a.entries = [(e.split(":")[0], e.split(":")[1] == "1") for e in a.entries.split(",")]
    {"robustness": robustness, "comfort": comfort}[a.cmd](a)


if __name__ == "__main__":
    main()
