"""Speed of the engine. Prints figures; asserts nothing (speed is not a test).

    python benchmarks/bench.py [--quick]

For each system, a 3-s run of Case 1 (and Case 2): the cold time (a fresh process that imports
the package and runs once; with the on-disk cache empty, and with it warm), the warm time in
this process (best of N), the same run on the SciPy reference backend, and their ratio.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

COLD = """
import time; t0 = time.perf_counter()
from suspensionlab import simulate
simulate({system!r}, case={case})
print(time.perf_counter() - t0)
"""


def cold(system: str, case: int, cache_dir: str) -> float:
    env = dict(os.environ, SUSPENSIONLAB_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", COLD.format(system=system, case=case)],
                         env=env, capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def best_of(fn, n: int) -> float:
    best = float("inf")
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer repeats, no SciPy on Case 2")
    a = ap.parse_args()
    from suspensionlab import simulate

    n = 3 if a.quick else 10
    print(f"{'system':8} {'case':>4} {'steps':>7} {'cold,empty':>11} {'cold,cached':>12} "
          f"{'warm':>9} {'per step':>9} {'scipy':>8} {'ratio':>7}")
    for system in ("passive", "nac", "annc"):
        for case in (1, 2):
            with tempfile.TemporaryDirectory() as d:
                c_empty = cold(system, case, d)
                c_warm = cold(system, case, d)
            res = simulate(system, case=case)
            warm = best_of(lambda s=system, c=case: simulate(s, case=c), n)
            if a.quick and case == 2:
                sp = float("nan")
            else:
                sp = best_of(lambda s=system, c=case: simulate(s, case=c, backend="scipy"), 1)
            steps = res.stats.accepted_steps
            print(f"{system:8} {case:>4} {steps:>7} {c_empty:>10.2f}s {c_warm:>11.2f}s "
                  f"{warm * 1e3:>7.2f}ms {warm / steps * 1e6:>7.2f}us {sp:>7.2f}s "
                  f"{sp / warm:>7.0f}", flush=True)


if __name__ == "__main__":
    main()
