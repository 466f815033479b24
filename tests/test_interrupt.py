"""Ctrl-C inside a long compiled run (issue 20, item 16): the loop notices it and returns
with the time reached; the process neither ignores it until the end nor dies with SIGSEGV.

Each run is a child process sent SIGINT once its compiled loop is running (its kernels are
compiled and loaded before it says "go"). Before the fix the child ran on to t_end and then
exited -11 (a KeyboardInterrupt raised inside Numba's boxing of the returned arrays)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

WARM_AND_GO = r"""
import json, sys
from suspensionlab import SimulationInterrupted, simulate, simulate_batch
from suspensionlab.sim.sampled import simulate_sampled
what = sys.argv[1]
def go(t_end):
    if what == "quarter":
        return simulate("nac", case=2, t_end=t_end)
    if what == "batch":
        return simulate_batch("nac", [{}, {"ms": 300.0}], case=2, t_end=t_end, dt_out=1e-2,
                              max_steps=10**7, threads=1)
    return simulate_sampled("nac", case=2, t_end=t_end, hardware="ecu-1kHz", dt_out=1e-2)
go(0.01)
print("go", flush=True)
try:
    go(float(sys.argv[2]))
    print(json.dumps({"finished": True}))
except SimulationInterrupted as exc:
    print(json.dumps({"t": exc.t, "t_end": exc.t_end, "msg": str(exc), "status": exc.status,
                      "state": sorted(exc.state), "kbi": isinstance(exc, KeyboardInterrupt)}))
"""


def _interrupt(args: list[str], delay_s: float = 2.0) -> subprocess.CompletedProcess:
    """Run ``python args``, send SIGINT ``delay_s`` after it prints "go"."""
    env = dict(os.environ, PYTHONFAULTHANDLER="1")
    p = subprocess.Popen([sys.executable, *args], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=env,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        line = p.stdout.readline()
        assert line.strip() == "go", (line, p.stderr.read()[-2000:])
        time.sleep(delay_s)
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=600)
    finally:
        if p.poll() is None:
            p.kill()
    return subprocess.CompletedProcess(p.args, p.returncode, out, err)


# long enough to be running 2 s after "go" on a fast machine (the ECU loop: ~0.1 s per
# 10 simulated s on an idle core)
@pytest.mark.parametrize("what, t_end", [("quarter", 600.0), ("sampled", 3000.0),
                                         ("batch", 600.0)])
def test_ctrl_c_stops_a_compiled_run_with_the_time_reached(what, t_end):
    res = _interrupt(["-c", WARM_AND_GO, what, str(t_end)])
    assert res.returncode == 0, (res.returncode, res.stderr[-3000:])
    got = json.loads(res.stdout.strip().splitlines()[-1])
    assert not got.get("finished"), "the run ignored Ctrl-C and ran to t_end"
    assert 0.0 < got["t"] < t_end and got["t_end"] == pytest.approx(t_end)
    assert got["status"] == "interrupted" and got["kbi"]
    assert "interrupted at t = " in got["msg"] and (got["state"] or what == "batch")


CLI = r"""
import sys
from suspensionlab import simulate
from suspensionlab.apps.cli import app
simulate("nac", case=2, t_end=0.01)
print("go", flush=True)
app(sys.argv[1:])
"""


def test_cli_run_prints_one_line_and_exits_130():
    res = _interrupt(["-c", CLI, "run", "--case", "2", "--system", "nac", "--t-end", "600"])
    assert res.returncode == 130, (res.returncode, res.stderr[-3000:])
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "interrupted at t = " in lines[0], res.stderr
    assert "of 600 s" in lines[0]


def test_a_run_that_is_not_interrupted_is_unchanged():
    """The flag is only polled: the kernel called with and without it gives the same bits."""
    import numpy as np

    from suspensionlab import Params
    from suspensionlab.numerics import interrupt
    from suspensionlab.numerics.engine import DP5_TABLEAU, OK
    from suspensionlab.sim.checks import output_grid, resolve_road
    from suspensionlab.sim.systems import get_system

    sysm = get_system("nac")
    prm = sysm.effective(Params())
    rd = resolve_road(2, None)
    atol, xlim = sysm.tolerances(prm, 1e-6)
    t_out = output_grid(1.0, 1e-3)
    args = (sysm.initial_state(prm), sysm.pack(prm), rd.arrays, t_out,
            rd.breakpoints(float(t_out[-1])), 1e-6, atol, xlim, 1e-2, 1e-12, 10**7,
            DP5_TABLEAU, sysm.n_work)
    a = sysm.compiled.dopri5(*args)
    b = interrupt.call(sysm.compiled.dopri5, *args)
    assert a[1] == b[1] == OK and np.array_equal(a[0], b[0]) and np.array_equal(a[4], b[4])
