"""Cold start (issue 20, item 13): a command compiles only the kernels it runs, the ECU loop is
compiled once for every controller, and the controller callbacks it takes compute exactly what
the compiled controller step computes (docs/numerics.md, "Cold start")."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numba
import numpy as np
import pytest

from suspensionlab.model.params import Params
from suspensionlab.sim import sampled
from suspensionlab.sim.sampled import controller_callbacks, controller_stepper, simulate_sampled
from suspensionlab.sim.systems import get_system
from suspensionlab.studies.paper.experiments import DEFAULT_WARM, WARM_GROUPS, warm_up


@numba.njit
def _through(f, t, y, xc, p, ts, h, dxc, wk, k2, k3, k4, xt):
    """Call a sample-step callback from compiled code, as the ECU loop does."""
    return f(t, y, xc, p, ts, h, dxc, wk, k2, k3, k4, xt)


@pytest.mark.parametrize("system", ["nac", "lqr"])
def test_step_callback_is_the_compiled_step(system):
    """One controller sample through the C callback gives the same current and the same
    advanced controller state, bit for bit, as the compiled step (same law, projection and
    RK4 sub-steps: a callback bound to the wrong law or without the projection differs)."""
    sysm = get_system(system)
    law = sysm.controller.law
    prm = Params()
    p = sysm.pack(prm)
    xc0 = np.ascontiguousarray(sysm.initial_state(prm)[sampled.N_PLANT:])
    xc0 = xc0 + 0.01 * np.arange(xc0.size)  # away from rest: the rates are not all zero
    y = np.array([0.01, -0.2, 0.002, 0.5, 2e5, 1e-6, 0.005, 0.3])
    n, nw = xc0.size, max(1, law.n_work)
    cb = controller_callbacks(law)[2]
    got = []
    for step in (controller_stepper(law), lambda *a: _through(cb, *a)):
        xc = xc0.copy()
        u = step(0.1, y.copy(), xc, p, 1e-3, sampled.H_CTRL, np.zeros(n), np.zeros(nw),
                 np.zeros(n),
                 np.zeros(n), np.zeros(n), np.zeros(n))
        got.append((u, xc))
    assert got[0][0] == got[1][0] and np.isfinite(got[0][0])
    assert np.array_equal(got[0][1], got[1][1])
    if n:
        assert not np.array_equal(got[0][1], xc0)  # the step did advance the state


def test_ecu_loop_compiled_once_for_every_controller():
    """The NAC and the LQR in the 1 kHz ECU loop share one compiled loop (the controller
    comes as callbacks), and still behave as two different controllers."""
    a = simulate_sampled("lqr", case=1, t_end=0.05, hardware="ecu-1kHz")
    b = simulate_sampled("nac", case=1, t_end=0.05, hardware="ecu-1kHz")
    assert len(sampled._HW_LOOP.overloads) == 1
    assert not np.array_equal(a["u"], b["u"])


def test_warm_up_refuses_an_unknown_group_first(monkeypatch):
    """Refused before any group runs: no simulation (and so no compile) happens."""
    from suspensionlab.studies.paper import experiments

    ran = []
    monkeypatch.setattr(experiments, "simulate", lambda *a, **k: ran.append(a))
    monkeypatch.setattr(experiments, "simulate_sampled", lambda *a, **k: ran.append(a))
    with pytest.raises(ValueError, match="unknown group 'ecu_nope'"):
        warm_up(("closed_loop", "ecu_nope"))
    assert ran == []
    warm_up(("closed_loop",))
    assert ran  # the patch sees a group that runs
    assert set(DEFAULT_WARM) <= set(WARM_GROUPS)


def _families(cache: Path) -> list[str]:
    """The compiled specialisations saved in a cache folder, as module.kernel names (without
    the digest of their bindings and the source line)."""
    out = []
    for f in cache.rglob("*.nbi"):
        name = re.sub(r"-\d+\.py\d+\.nbi$", "", f.name)
        out.append(re.sub(r"_[0-9a-f]{12}$", "", name))
    return sorted(out)


def test_run_passive_compiles_only_the_passive_kernels(tmp_path):
    """``run --case 1 --system passive`` from an empty cache compiles the passive system's
    integrator, outputs and the plant pieces they call, nine specialisations, and nothing of
    the closed loop, the ECU loop or another integrator."""
    env = dict(os.environ, SUSPENSIONLAB_CACHE_DIR=str(tmp_path / "cache"))
    out = subprocess.run([sys.executable, "-m", "suspensionlab", "run", "--case", "1",
                          "--system", "passive"], env=env, capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert _families(tmp_path / "cache") == [
        "engine.dopri5_passive", "engine.outputs_passive", "passive.outputs", "passive.rhs",
        "plant.contact_force", "plant.suspension_force", "plant.tire_force",
        "plant.tire_outputs", "profile.road_eval"]
    assert len(list((tmp_path / "cache").rglob("*.nbc"))) == 9  # one signature each


_HW_COMPARE = """
from suspensionlab.model.params import Params
from suspensionlab.studies import onhardware as H
entries = [H.Entry("passive", "passive", Params()), H.Entry("lqr", "lqr", Params()),
           H.Entry("lq preview", "lqr_preview", Params(), hardware=H.PREVIEW)]
df = H.compare(entries, roads=("case1",), workers=2)
assert (df.status == "ok").all(), df
"""


def test_a_cold_hardware_comparison_compiles_the_ecu_loop_once(tmp_path):
    """Two workers, two ECU controllers, an empty cache: the ECU loop and its plant
    integrator are compiled by one worker only (the other waits for the compile and loads
    it), where both used to compile them at the same time (issue 20, item 13). Numba says
    so: it logs every save to its on-disk cache with NUMBA_DEBUG_CACHE."""
    env = dict(os.environ, SUSPENSIONLAB_CACHE_DIR=str(tmp_path / "cache"),
               NUMBA_DEBUG_CACHE="1")
    out = subprocess.run([sys.executable, "-c", _HW_COMPARE], env=env, capture_output=True,
                         text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-2000:]
    saved = [ln for ln in out.stdout.splitlines() if "data saved to" in ln]
    for kernel in ("sampled.hw_loop", "engine.dopri5_open_loop", "lqr.law"):
        n = sum(kernel in ln for ln in saved)
        assert n == 1, (kernel, n, saved)
