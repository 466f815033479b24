"""Cold start: `suspensionlab reproduce` from an empty compile cache, one version against
another, interleaved in one run.

    python benchmarks/cold_start.py OLD_SRC NEW_SRC [--rounds N] [--quick]

OLD_SRC and NEW_SRC are the ``src`` folders of two checkouts (``git worktree add ../old
<commit>``); ``PYTHONPATH`` selects the version. Every run gets a fresh, empty
``SUSPENSIONLAB_CACHE_DIR`` and ``NUMBA_CACHE_DIR`` and a fresh output folder, and runs with no
terminal attached (stdout and stderr are pipes, as in CI). The rounds alternate old, new, so
both see the same machine state. Printed per run and as medians: wall time, and the CPU time
(user + sys) of the command and every worker process it waited for: on a shared machine the
CPU time is the steadier figure, the wall time is what a user waits. Each round also says
whether the two versions wrote the same ``metrics.json``, byte for byte once its
``provenance`` record (commit, date: different by nature) is taken out.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time


def results(metrics: bytes) -> bytes:
    """``metrics.json`` without its provenance record, as the report writes it."""
    doc = json.loads(metrics)
    doc.pop("provenance", None)
    return (json.dumps(doc, indent=1, sort_keys=True) + "\n").encode()


def one(src: str, quick: bool) -> tuple[float, float, bytes]:
    """(wall s, CPU s, metrics.json) of one cold ``reproduce`` of the version in ``src``."""
    with tempfile.TemporaryDirectory(prefix="suspensionlab-cold-") as tmp:
        env = dict(os.environ, PYTHONPATH=src, SUSPENSIONLAB_CACHE_DIR=f"{tmp}/cache",
                   NUMBA_CACHE_DIR=f"{tmp}/numba")
        cmd = [sys.executable, "-m", "suspensionlab", "reproduce", "--out", f"{tmp}/out"]
        if quick:
            cmd.append("--quick")
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        out = subprocess.run(cmd, env=env, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if out.returncode:
            raise SystemExit(f"{src}: exit {out.returncode}: {out.stderr[-2000:]}")
        check = subprocess.run([sys.executable, "-c", "import suspensionlab; "
                                "print(suspensionlab.__file__)"], env=env,
                               capture_output=True, text=True).stdout.strip()
        if not check.startswith(src):
            raise SystemExit(f"{src} was not the version imported ({check})")
        metrics = results(open(f"{tmp}/out/metrics.json", "rb").read())
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, metrics


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old_src")
    ap.add_argument("new_src")
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--quick", action="store_true", help="reproduce --quick")
    a = ap.parse_args()
    srcs = {"old": os.path.abspath(a.old_src), "new": os.path.abspath(a.new_src)}
    got: dict[str, list[tuple[float, float]]] = {"old": [], "new": []}
    print(f"cold reproduce{' --quick' if a.quick else ''}, {a.rounds} round(s), "
          f"{os.cpu_count()} CPUs, load {os.getloadavg()[0]:.1f}", flush=True)
    for r in range(a.rounds):
        written = {}
        for name in ("old", "new"):
            wall, cpu, written[name] = one(srcs[name], a.quick)
            got[name].append((wall, cpu))
            print(f"round {r + 1} {name}: wall {wall:6.1f} s  CPU (user+sys) {cpu:6.1f} s  "
                  f"(load {os.getloadavg()[0]:.1f})", flush=True)
        print(f"round {r + 1}: metrics.json byte-identical (without provenance): "
              f"{'yes' if written['old'] == written['new'] else 'NO'}", flush=True)
    med = {k: (statistics.median(w for w, _ in v), statistics.median(c for _, c in v))
           for k, v in got.items()}
    for k in ("old", "new"):
        print(f"median {k}: wall {med[k][0]:.1f} s, CPU {med[k][1]:.1f} s")
    print(f"new / old: wall {med['new'][0] / med['old'][0]:.2f}, "
          f"CPU {med['new'][1] / med['old'][1]:.2f}")


if __name__ == "__main__":
    main()
