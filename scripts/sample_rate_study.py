"""At what sample period does the sampled-data NAC (zero-order hold) stay stable?

    python scripts/sample_rate_study.py [--t-end 1.0]

Runs Case 1 with DiscreteNAC at 1 kHz ... 400 kHz and prints, for each rate, the largest
deviation of xs from the continuous closed loop, the peak valve current (the continuous
loop's is printed first) and whether the run limit-cycles: the RuntimeWarning that
``simulate_sampled`` emits for such a run is caught and reported in the table, with the RMS
of the valve current after the road input (``Result.limit_cycle``). The figures are quoted
in docs/numerics.md.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from suspensionlab import simulate
from suspensionlab.sim.results import SimulationError
from suspensionlab.sim.sampled import simulate_sampled


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--t-end", type=float, default=1.0)
    a = ap.parse_args()
    ref = simulate("nac", case=1, t_end=a.t_end, rtol=1e-9)
    print(f"continuous loop: peak u {ref.metrics['u_max_abs']:.3g} mA")
    print(f"{'rate':>9} {'period':>9} {'max|dxs| (m)':>13} {'peak u (mA)':>12} {'wall':>7}"
          "  limit cycle (valve current RMS after the road)")
    for ts in (1e-3, 2e-4, 1e-4, 5e-5, 2e-5, 1.25e-5, 1e-5, 5e-6, 2.5e-6):
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings(record=True) as caught:
                # a limit-cycling rate warns; record it here so the table says so
                warnings.simplefilter("always", RuntimeWarning)
                r = simulate_sampled(case=1, t_end=a.t_end, rate_hz=1 / ts, dt_out=1e-3)
            k = np.minimum(np.searchsorted(ref.t, r.t - 1e-12), ref.t.size - 1)
            dev = f"{np.max(np.abs(r.xs - ref.xs[k])):.3g}"
            u = f"{r.metrics['u_max_abs']:.3g}"
            lc = r.limit_cycle
            warned = any(issubclass(w.category, RuntimeWarning) for w in caught)
            if not lc.assessed:
                cycle = "not assessed (t_end too short after the road)"
            else:
                cycle = (f"{'YES' if warned else 'no'} ({lc.rms_late_mA:.3g} mA, threshold "
                         f"{lc.threshold_mA:g})")
        except SimulationError as exc:
            dev, u, cycle = "diverged", "-", str(exc).splitlines()[0][:60]
        print(f"{1 / ts / 1e3:>7.0f}k {ts:>9.2e} {dev:>13} {u:>12} "
              f"{time.perf_counter() - t0:>6.1f}s  {cycle}", flush=True)

if __name__ == "__main__":
    main()
