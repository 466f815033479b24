"""The MPC's solve time per sample against the 1 ms budget of a 1 kHz ECU (docs/predictive.md).

    python benchmarks/mpc_solve_time.py [--road iso:C@20] [--out docs/img/mpc_solve_time.png]

Runs ``mpc`` and ``mpc_preview`` (0.25 s of preview) in the 1 kHz ECU on the road, then
times the compiled law (the QP's set-up and DAQP's solve) once per recorded sample on the
states and previews that run saw, each call timed on its own by the thread's CPU clock
(``--wall``: the wall clock; the Python call overhead, about 1 us, is included: an upper
bound). Prints p50, p99 and the maximum and draws the histogram.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from suspensionlab.hardware import Hardware
from suspensionlab.model.layout import PV0, PV_MAX, PV_N
from suspensionlab.road import parse_road_spec, road_eval
from suspensionlab.sim.sampled import simulate_sampled
from suspensionlab.sim.systems import get_system

#: The clock: this thread's CPU time (a shared machine's preemption left out); --wall for
#: the wall clock.
CLOCK = time.thread_time_ns
COLS = ("xs_hat", "vs_hat", "xu_hat", "vu_hat", "PL_hat", "Av_hat", "xr_hat", "vr_hat")


def times_us(system: str, road: str, t_end: float) -> np.ndarray:
    rd = parse_road_spec(road).build(0)
    speed = float(road.split("@")[1]) if "@" in road else 20.0
    pv = system.endswith("preview")
    hw = Hardware.ecu(1000.0, **({"preview_m": 0.25 * speed, "preview_speed_mps": speed}
                                 if pv else {}))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = simulate_sampled(system, road=rd, t_end=t_end, hardware=hw)
    sysm = get_system(system)
    law = sysm.controller.law.law
    p = sysm.pack(res.params)
    Y = np.column_stack([res[c] for c in COLS])
    t = res["t"]
    n_pv = hw.preview_samples()
    ts = 1.0 / hw.rate_hz
    out = np.empty(len(t))
    wk = np.zeros(2)
    xc = np.zeros(0)
    for i, (ti, y) in enumerate(zip(t, Y)):
        if pv:  # the ideal preview of the same road (what the sensor reads, noise-free)
            h = np.array([road_eval(ti + j * ts, ti + j * ts, *rd.arrays)[0]
                          for j in range(n_pv + 1)])
            p[PV_N] = n_pv
            p[PV0:PV0 + n_pv] = np.diff(h) / ts
            p[PV0 + n_pv:PV0 + PV_MAX] = 0.0
        y = np.ascontiguousarray(y)
        wk[:] = 0.0  # no reuse of the previous solve
        t0 = CLOCK()
        law(ti, y, xc, p, xc, wk)
        out[i] = (CLOCK() - t0) / 1e3
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--road", default="iso:C@20")
    ap.add_argument("--t-end", type=float, default=5.0)
    ap.add_argument("--out", default=None, help="PNG of the histogram")
    ap.add_argument("--wall", action="store_true", help="time by the wall clock")
    a = ap.parse_args()
    global CLOCK
    if a.wall:
        CLOCK = time.perf_counter_ns
    data = {}
    for system in ("mpc", "mpc_preview"):
        us = times_us(system, a.road, a.t_end)
        data[system] = us
        print(f"{system:12s} {a.road}: {us.size} samples, p50 {np.percentile(us, 50):.1f} us, "
              f"p99 {np.percentile(us, 99):.1f} us, max {us.max():.1f} us "
              f"(budget 1000 us; {np.mean(us > 1000):.2%} over)")
    if a.out:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6, 3.2))
        bins = np.geomspace(1, 2000, 80)
        for system, us in data.items():
            ax.hist(us, bins=bins, alpha=0.6, label=f"{system}: p50 {np.percentile(us, 50):.0f}"
                    f" us, p99 {np.percentile(us, 99):.0f} us")
        ax.axvline(1000, color="k", ls="--", label="1 ms budget")
        ax.set_xscale("log")
        ax.set_xlabel("time of one MPC sample (QP set-up and DAQP solve), us")
        ax.set_ylabel("samples")
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(a.out, dpi=120)
        print("wrote", a.out)


if __name__ == "__main__":
    main()
