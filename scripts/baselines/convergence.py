"""Issue 20 item 10: how the best objective of each baseline tuning study converges with the
number of trials (the evidence for the trial budget of scripts/baselines/*.toml).

    python scripts/baselines/convergence.py tune_baselines      # the folder of run_all.sh

For each study (tune_<controller>_<budget>/trials.csv): the best Wk r.m.s. / passive among
the feasible trials with a tire load no worse than passive (the rule of the presets:
scripts/hardware_study.py pick), and among all feasible trials, after n trials, with the
trial that first reached the final best.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

CHECKPOINTS = (20, 40, 60, 80, 100, 150, 200, 250, 300, 400, 500, 600)


def best_after(df: pd.DataFrame, n: int, holding: bool) -> float:
    d = df[(df.number < n) & df.feasible.astype(bool)]
    if holding:
        d = d[d.tire_load_rms <= 1.0]
    return float(d.aw_rms.min()) if len(d) else np.nan


def main(root: str) -> None:
    rows = []
    for f in sorted(Path(root).glob("tune_*/trials.csv")):
        df = pd.read_csv(f)
        df = df[df.state == "COMPLETE"]
        n = len(df)
        for holding in (True, False):
            best = best_after(df, n + 1, holding)
            first = (int(df[(df.aw_rms == best) & df.feasible.astype(bool)].number.min())
                     if np.isfinite(best) else None)
            cells = {f"n={c}": best_after(df, c, holding) for c in CHECKPOINTS if c <= n}
            rows.append({"study": f.parent.name.removeprefix("tune_"), "trials": n,
                         "rule": "tire <= passive" if holding else "feasible",
                         "feasible": int(df.feasible.sum()), "best": best,
                         "reached at trial": first, **cells})
    out = pd.DataFrame(rows)
    with pd.option_context("display.width", 200, "display.max_columns", 30):
        print(out.to_string(index=False, float_format=lambda v: f"{v:.4g}"))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "tune_baselines")
