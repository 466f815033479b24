"""What a cold command compiles: every Numba compile (and on-disk cache load) of one command,
in the command's process and in every worker it forks, with its own (exclusive) CPU time.

    python benchmarks/compile_profile.py [--keep-cache] -- reproduce --quick
    python benchmarks/compile_profile.py -- run --case 1 --system passive

The command runs in this process (``suspensionlab.apps.cli``), with an empty
``SUSPENSIONLAB_CACHE_DIR`` and ``NUMBA_CACHE_DIR`` unless ``--keep-cache``; pool workers are
forked from it, so they carry the wrapper too (``SUSPENSIONLAB_START_METHOD`` must stay
``fork``). ``Dispatcher.compile`` is wrapped: a call that compiles (a cache miss) is timed with
the thread's CPU clock, minus the compiles nested in it (a callee compiled for its caller),
and the on-disk cache's save; a call served by the cache is counted as a load. Printed: one
line per compiled specialisation (process, exclusive CPU s, inclusive, name, argument types),
then the totals per process and per kernel family (the name without its digest).
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import re
import sys
import tempfile
import time


def install(log_dir: str) -> None:
    """Wrap ``Dispatcher.compile`` and ``CFunc.compile`` so that every compile and cache load
    is appended, one JSON line, to ``log_dir/<pid>.jsonl``."""
    from numba.core.dispatcher import Dispatcher

    orig = Dispatcher.compile
    stack: list[list] = []  # per nesting level: [CPU s of the compiles nested in it, name]

    def compile(self, sig):
        misses = sum(self._cache_misses.values())
        hits = sum(self._cache_hits.values())
        parent = stack[-1][1] if stack else ""
        stack.append([0.0, self.py_func.__qualname__])
        t0, w0 = time.thread_time(), time.perf_counter()
        try:
            return orig(self, sig)
        finally:
            incl, wall = time.thread_time() - t0, time.perf_counter() - w0
            nested = stack.pop()[0]
            if stack:
                stack[-1][0] += incl
            kind = ("compile" if sum(self._cache_misses.values()) > misses else
                    "load" if sum(self._cache_hits.values()) > hits else "known")
            if kind != "known":
                rec = {"pid": os.getpid(), "kind": kind, "name": self.py_func.__qualname__,
                       "module": self.py_func.__module__, "sig": str(sig),
                       "excl_cpu": incl - nested, "incl_cpu": incl, "wall": wall,
                       "depth": len(stack), "parent": parent}
                with open(os.path.join(log_dir, f"{os.getpid()}.jsonl"), "a") as f:
                    f.write(json.dumps(rec) + "\n")

    Dispatcher.compile = compile
    from numba.core.ccallback import CFunc

    orig_c = CFunc.compile

    def compile_c(self):
        parent = stack[-1][1] if stack else ""
        stack.append([0.0, self._pyfunc.__qualname__])
        t0, w0 = time.thread_time(), time.perf_counter()
        try:
            return orig_c(self)
        finally:
            incl, wall = time.thread_time() - t0, time.perf_counter() - w0
            nested = stack.pop()[0]
            if stack:
                stack[-1][0] += incl
            hit = bool(getattr(self, "_cache_hits", 0))
            rec = {"pid": os.getpid(), "kind": "load" if hit else "compile",
                   "name": self._pyfunc.__qualname__ + " (cfunc)",
                   "module": self._pyfunc.__module__, "sig": str(self._sig),
                   "excl_cpu": incl - nested, "incl_cpu": incl, "wall": wall,
                   "depth": len(stack), "parent": parent}
            with open(os.path.join(log_dir, f"{os.getpid()}.jsonl"), "a") as f:
                f.write(json.dumps(rec) + "\n")

    CFunc.compile = compile_c


def family(name: str) -> str:
    """A specialisation's kernel name without the digest of its bindings."""
    return re.sub(r"_[0-9a-f]{12}( \(cfunc\))?$", r"\1", name)


def report(log_dir: str, main_pid: int) -> None:
    """Print the compiles and loads logged in ``log_dir``."""
    recs = []
    for fn in sorted(os.listdir(log_dir)):
        with open(os.path.join(log_dir, fn)) as f:
            recs += [json.loads(line) for line in f]
    comp = [r for r in recs if r["kind"] == "compile"]
    loads = [r for r in recs if r["kind"] == "load"]
    pids = sorted({r["pid"] for r in recs}, key=lambda p: (p != main_pid, p))
    label = {p: "main" if p == main_pid else f"w{i}" for i, p in enumerate(pids)}
    print(f"{len(comp)} compiles, {sum(r['excl_cpu'] for r in comp):.1f} CPU s; "
          f"{len(loads)} cache loads, {sum(r['excl_cpu'] for r in loads):.1f} CPU s")
    print("proc  excl s  incl s  name  [signature]")
    for r in sorted(comp, key=lambda r: -r["excl_cpu"]):
        sig = r["sig"] if len(r["sig"]) < 70 else r["sig"][:67] + "..."
        print(f"{label[r['pid']]:>4} {r['excl_cpu']:7.2f} {r['incl_cpu']:7.2f}  "
              f"{'  ' * r['depth']}{r['module'].rsplit('.', 1)[-1]}.{r['name']}  {sig}")
    print("\nper process: compiles, CPU s / loads, CPU s")
    for p in pids:
        c = [r for r in comp if r["pid"] == p]
        ld = [r for r in loads if r["pid"] == p]
        print(f"{label[p]:>4}: {len(c):3d} compiles {sum(r['excl_cpu'] for r in c):6.1f} s   "
              f"{len(ld):3d} loads {sum(r['excl_cpu'] for r in ld):5.1f} s")
    fam: dict[str, list[float]] = collections.defaultdict(list)
    for r in comp:
        fam[f"{r['module'].rsplit('.', 1)[-1]}.{family(r['name'])}"].append(r["excl_cpu"])
    print("\nper kernel family: specialisations, CPU s")
    for k, v in sorted(fam.items(), key=lambda kv: -sum(kv[1])):
        print(f"{sum(v):7.2f} s  {len(v):3d}x  {k}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--keep-cache", action="store_true",
                    help="use the current SUSPENSIONLAB_CACHE_DIR (a warm run)")
    ap.add_argument("command", nargs=argparse.REMAINDER,
                    help="the suspensionlab command and its arguments (after --)")
    a = ap.parse_args()
    cmd = [c for c in a.command if c != "--"] or ["reproduce", "--quick"]
    tmp = tempfile.mkdtemp(prefix="suspensionlab-profile-")
    if not a.keep_cache:
        os.environ["SUSPENSIONLAB_CACHE_DIR"] = f"{tmp}/cache"
        os.environ["NUMBA_CACHE_DIR"] = f"{tmp}/numba"
    if cmd[0] == "reproduce" and "--out" not in cmd:
        cmd += ["--out", f"{tmp}/out"]
    log_dir = f"{tmp}/log"
    os.mkdir(log_dir)
    install(log_dir)
    from suspensionlab.apps import cli

    t0, c0 = time.perf_counter(), os.times()
    code = 0
    try:
        cli.app(cmd, prog_name="suspensionlab", standalone_mode=False)
    except SystemExit as exc:
        code = exc.code or 0
    c1 = os.times()
    cpu = (c1.user - c0.user) + (c1.system - c0.system) + (
        c1.children_user - c0.children_user) + (c1.children_system - c0.children_system)
    print(f"\n{' '.join(cmd)}: exit {code}, wall {time.perf_counter() - t0:.1f} s, CPU "
          f"{cpu:.1f} s (load {os.getloadavg()[0]:.1f})\n", file=sys.stderr)
    report(log_dir, os.getpid())


if __name__ == "__main__":
    main()
