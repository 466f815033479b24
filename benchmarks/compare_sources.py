"""One version's DP5(4) against another's DP5(4), ROS34PW2 and auto, in one run.

    python benchmarks/compare_sources.py OLD_SRC NEW_SRC [--same-method]

With ``--same-method``, each method of NEW against the same method of OLD. OLD_SRC and NEW_SRC
are the ``src`` folders of two checkouts (``git worktree add ../old
<commit>``). Each figure is taken in its own process (``PYTHONPATH`` selects the version, each
version has its own compile cache in a temporary folder), interleaved, so the ratios are
measured on the same machine state: NAC Cases 1 and 2, 3 s, warm, best of 7, and
``simulate_batch`` of 200 variants on every core (one timing each, after a warm-up batch).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile

SNIP = r"""
import json, sys, time
import numpy as np
import suspensionlab
from suspensionlab import simulate, simulate_batch
case, method, what = int(sys.argv[1]), sys.argv[2], sys.argv[3]
if what == "single":
    simulate("nac", case=case, method=method)
    best = 1e9
    for _ in range(7):
        t0 = time.perf_counter()
        simulate("nac", case=case, method=method)
        best = min(best, time.perf_counter() - t0)
    value = best
else:
    n = 200
    v = [{"Ku": float(k), "ms": float(m)}
         for k, m in zip(np.linspace(2.75e-6, 3.3e-6, n), np.linspace(260, 320, n))]
    simulate_batch("nac", v[:2], case=case, method=method)
    t0 = time.perf_counter()
    simulate_batch("nac", v, case=case, method=method)
    value = n / (time.perf_counter() - t0)
print(json.dumps({"value": value, "file": suspensionlab.__file__}))
"""
METHODS = ("dopri5", "rosenbrock", "auto")


def run(src: str, cache: str, case: int, method: str, what: str) -> float:
    """One figure (seconds of a warm run, or variants per second) of the version in src."""
    env = dict(os.environ, PYTHONPATH=src, SUSPENSIONLAB_CACHE_DIR=cache)
    out = subprocess.run([sys.executable, "-c", SNIP, str(case), method, what], env=env,
                         capture_output=True, text=True)
    if out.returncode:
        raise SystemExit(f"{src}: {out.stderr[-2000:]}")
    res = json.loads(out.stdout.strip().splitlines()[-1])
    if not res["file"].startswith(src):
        raise SystemExit(f"{src} was not the version imported ({res['file']})")
    return float(res["value"])


def main() -> None:
    same = "--same-method" in sys.argv[1:]
    srcs = [a for a in sys.argv[1:] if a != "--same-method"]
    if len(srcs) != 2 or not all(os.path.isdir(os.path.join(d, "suspensionlab")) for d in srcs):
        raise SystemExit(__doc__)
    old_src, new_src = (os.path.abspath(d) for d in srcs)
    with tempfile.TemporaryDirectory(prefix="suspensionlab-compare-") as tmp:
        caches = [os.path.join(tmp, name) for name in ("old", "new")]
        for d in caches:
            os.makedirs(d, mode=0o700)
        compare(old_src, new_src, caches, same)


def compare(old_src: str, new_src: str, caches: list[str], same: bool = False) -> None:
    """Print the table: each row the old DP5(4), then the new version's three methods; with
    ``same``, each method of the new version against the same method of the old one (a
    change that must not change speed, such as a move of modules)."""
    for what in ("single", "batch"):
        for case in (1, 2):
            if same:
                for m in METHODS:
                    old, new = run(old_src, caches[0], case, m, what), run(new_src, caches[1],
                                                                            case, m, what)
                    unit = (f"{old * 1e3:.1f} ms -> {new * 1e3:.1f} ms ({old / new:.3f}x)"
                            if what == "single" else f"{old:.1f}/s -> {new:.1f}/s "
                            f"({new / old:.3f}x)")
                    print(f"Case {case}, {'3 s' if what == 'single' else 'batch of 200'}, "
                          f"{m}: {unit}", flush=True)
                continue
            old = run(old_src, caches[0], case, "dopri5", what)
            new = {m: run(new_src, caches[1], case, m, what) for m in METHODS}
            if what == "single":
                cells = [f"{m} {new[m] * 1e3:.1f} ms ({old / new[m]:.2f}x)" for m in METHODS]
                print(f"Case {case}, 3 s: old dopri5 {old * 1e3:.1f} ms; new "
                      + ", ".join(cells), flush=True)
            else:
                cells = [f"{m} {new[m]:.1f}/s ({new[m] / old:.2f}x)" for m in METHODS]
                print(f"Case {case}, batch of 200: old dopri5 {old:.1f}/s; new "
                      + ", ".join(cells), flush=True)


if __name__ == "__main__":
    main()
