"""Cold start: `suspensionlab reproduce` from an empty compile cache, one version against
another, interleaved in one run.

    python benchmarks/cold_start.py OLD_SRC NEW_SRC [--rounds N] [--quick] [--warm]

OLD_SRC and NEW_SRC are the ``src`` folders of two checkouts (``git worktree add ../old
<commit>``); ``PYTHONPATH`` selects the version. Every run gets a fresh, empty
``SUSPENSIONLAB_CACHE_DIR`` and ``NUMBA_CACHE_DIR`` and a fresh output folder, and runs with no
terminal attached (stdout and stderr are pipes, as in CI). The rounds alternate old, new, so
both see the same machine state. Printed per run and as medians: wall time, and the CPU time
(user + sys) of the command and every worker process it waited for: on a shared machine the
CPU time is the steadier figure, the wall time is what a user waits. Each round also says
whether the two versions wrote the same ``metrics.json``, byte for byte once its
``provenance`` record (commit, date: different by nature) is taken out.

``--warm`` times warm runs instead: each version's cache is filled once by a first run (not
timed), then every round reuses it, as a user's second ``reproduce`` does.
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


def one(src: str, quick: bool, cache: str | None = None) -> tuple[float, float, bytes]:
    """(wall s, CPU s, metrics.json) of one ``reproduce`` of the version in ``src``: cold, or
    with the compile cache in ``cache`` (kept)."""
    with tempfile.TemporaryDirectory(prefix="suspensionlab-cold-") as tmp:
        where = cache or tmp
        env = dict(os.environ, PYTHONPATH=src, SUSPENSIONLAB_CACHE_DIR=f"{where}/cache",
                   NUMBA_CACHE_DIR=f"{where}/numba")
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
    ap.add_argument("--warm", action="store_true",
                    help="warm runs: each version's cache filled once first (not timed)")
    a = ap.parse_args()
    srcs = {"old": os.path.abspath(a.old_src), "new": os.path.abspath(a.new_src)}
    got: dict[str, list[tuple[float, float]]] = {"old": [], "new": []}
    print(f"{'warm' if a.warm else 'cold'} reproduce{' --quick' if a.quick else ''}, "
          f"{a.rounds} round(s), {os.cpu_count()} CPUs, load {os.getloadavg()[0]:.1f}",
          flush=True)
    with tempfile.TemporaryDirectory(prefix="suspensionlab-warm-") as keep:
        caches = {name: f"{keep}/{name}" for name in srcs} if a.warm else {}
        for name, cache in caches.items():
            one(srcs[name], a.quick, cache)
        rounds(a, srcs, got, caches)
    med = {k: (statistics.median(w for w, _ in v), statistics.median(c for _, c in v))
           for k, v in got.items()}
    for k in ("old", "new"):
        print(f"median {k}: wall {med[k][0]:.1f} s, CPU {med[k][1]:.1f} s")
    print(f"new / old: wall {med['new'][0] / med['old'][0]:.2f}, "
          f"CPU {med['new'][1] / med['old'][1]:.2f}")


def rounds(a: argparse.Namespace, srcs: dict[str, str],
           got: dict[str, list[tuple[float, float]]], caches: dict[str, str]) -> None:
    """The timed runs, alternating old and new."""
    for r in range(a.rounds):
        written = {}
        for name in ("old", "new"):
            wall, cpu, written[name] = one(srcs[name], a.quick, caches.get(name))
            got[name].append((wall, cpu))
            print(f"round {r + 1} {name}: wall {wall:6.1f} s  CPU (user+sys) {cpu:6.1f} s  "
                  f"(load {os.getloadavg()[0]:.1f})", flush=True)
        print(f"round {r + 1}: metrics.json byte-identical (without provenance): "
              f"{'yes' if written['old'] == written['new'] else 'NO'}", flush=True)


if __name__ == "__main__":
    main()
