"""Speed of the engine. Prints figures; asserts nothing (speed is not a test).

    python benchmarks/bench.py [--quick]

Then the arena's leagues (default, and 5 seeds of ISO roads) and batch throughput. For each
system, a 3-s run of Case 1 (and Case 2): the cold time (a fresh process that imports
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


def batch_throughput(n: int) -> None:
    """simulate_batch: NAC variants per second on every core (Case 1, 3 s each)."""
    import numpy as np

    from suspensionlab import simulate_batch

    variants = [{"Ku": float(k), "ms": float(m)}
                for k, m in zip(np.linspace(2.75e-6, 3.3e-6, n), np.linspace(260, 320, n))]
    for system in ("passive", "nac"):
        simulate_batch(system, variants[:2], case=1)  # compile / load, not timed
        t0 = time.perf_counter()
        simulate_batch(system, variants, case=1)
        dt = time.perf_counter() - t0
        print(f"simulate_batch {system:8} {n} variants: {dt:.2f} s, {n / dt:.0f} variants/s",
              flush=True)


def reproduce_time(quick: bool) -> None:
    """Wall time of `suspensionlab reproduce` in a fresh process (cache warm, then empty)."""
    with tempfile.TemporaryDirectory() as d:
        for label, cache in (("cached", None), ("empty cache", os.path.join(d, "cache"))):
            env = dict(os.environ)
            if cache:
                env["SUSPENSIONLAB_CACHE_DIR"] = cache
            cmd = [sys.executable, "-m", "suspensionlab", "reproduce", "--out",
                   os.path.join(d, "rep")] + (["--quick"] if quick else [])
            t0 = time.perf_counter()
            subprocess.run(cmd, env=env, check=True, capture_output=True)
            print(f"reproduce{' --quick' if quick else ''} ({label}): "
                  f"{time.perf_counter() - t0:.1f} s", flush=True)


def league_time() -> None:
    """Wall time of the arena's default league (continuous, hand gains; and the command
    line's: tuned gains in the 1 kHz ECU loop) and of a 5-seed ISO 8608 league (2 workers)."""
    from suspensionlab import compare
    from suspensionlab.studies.compare.run import (
        DEFAULT_CONTROLLERS,
        TUNED_LOOP,
        default_controllers,
    )

    for label, roads, seeds, kw in (
            ("default league", None, 1, {}),
            ("default league, tuned gains in the 1 kHz ECU loop", None, 1,
             {"gains": "tuned", "hardware": TUNED_LOOP}),
            ("5-seed ISO league (A-D at 20 m/s, 100 m)",
             [f"iso:{c}@20:len=100" for c in "ABCD"], 5, {})):
        t0 = time.perf_counter()
        kw = kw if roads is None else {"roads": roads, **kw}
        # the command line's ECU league leaves out the controllers with no tuned gains
        who = default_controllers(kw.get("hardware"))
        df = compare(who if kw else DEFAULT_CONTROLLERS, seeds=seeds, workers=2, **kw)
        dt = time.perf_counter() - t0
        print(f"compare, {label}: {len(df)} runs in {dt:.1f} s ({len(df) / dt:.1f} runs/s)",
              flush=True)


def robustness_throughput(n: int = 16) -> None:
    """Monte Carlo robustness (suspensionlab.studies.robustness): plant variants per second on 2
    workers, each variant on Cases 1-4 (3 s each) at the 1 kHz ECU, per controller."""
    from suspensionlab.model.params import Params
    from suspensionlab.studies import robustness

    roads = ["case1", "case2", "case3", "case4"]
    for label, system in (("paper-gain NAC", "nac"), ("LQR", "lqr"), ("passive", "passive")):
        entry = [(label, system, Params())]
        robustness.run(entry, ["case1"], n=2, t_end=0.2, workers=1)  # compile / load
        t0 = time.perf_counter()
        df = robustness.run(entry, roads, n=n, seed=0, workers=2)
        dt = time.perf_counter() - t0
        print(f"robustness {label:15} {n} variants x {len(roads)} roads (ecu-1kHz): "
              f"{dt:.1f} s, {n / dt:.2f} variants/s ({len(df) / dt:.1f} runs/s; 1000 "
              f"variants: {1000 / (n / dt) / 60:.0f} min)", flush=True)


def stiff_integrator(n_batch: int = 400, repeats: int = 5) -> None:
    """Issue 11's table, as ratios in one run: ROS34PW2 (method="rosenbrock") and DP5(4)
    switching to it (method="auto") against DP5(4) on NAC Cases 1 and 2 (3 s, warm, best of
    ``repeats``), with the steps, the time per step
    and the worst relative metric error against a DP5 rtol 1e-10 reference; then
    simulate_batch throughput of both on Case 2 (``n_batch`` variants) and Case 1. The rows
    include a loop ten and a hundred times stiffer (Vt / 10, Vt / 100; the latter 1 s, its
    DP5 reference alone takes minutes over 3 s)."""
    import numpy as np

    from suspensionlab import simulate, simulate_batch

    def worst(m, ref):
        e = {k: abs(m[k] - v) / max(abs(v), 1e-12) for k, v in ref.items()
             if isinstance(v, float) and np.isfinite(v)}
        k = max(e, key=e.get)
        return f"{e[k]:.1e} ({k})"

    print(f"{'run':34} {'steps':>7} {'warm':>9} {'per step':>9} {'vs dp5':>7}  worst error")
    for label, kw in (("NAC Case 1", dict(case=1)), ("NAC Case 2", dict(case=2)),
                      ("NAC Case 1, Vt / 10", dict(case=1, params={"Vt": 135.4e-7})),
                      ("NAC Case 1, Vt / 100, 1 s", dict(case=1, params={"Vt": 135.4e-8},
                                                         t_end=1.0))):
        ref = simulate("nac", rtol=1e-10, max_steps=10**8, **kw).metrics
        base = None
        for method in ("dopri5", "rosenbrock", "auto"):
            res = simulate("nac", method=method, max_steps=10**8, **kw)
            t = best_of(lambda m=method, k=kw: simulate("nac", method=m, max_steps=10**8, **k),
                        repeats)
            base = t if base is None else base
            steps = res.stats.accepted_steps
            print(f"{label + ', ' + method:34} {steps:>7} {t * 1e3:>7.1f}ms "
                  f"{t / steps * 1e6:>7.2f}us {base / t:>6.2f}x  {worst(res.metrics, ref)}",
                  flush=True)
    variants = [{"Ku": float(k), "ms": float(m)} for k, m in
                zip(np.linspace(2.75e-6, 3.3e-6, n_batch), np.linspace(260, 320, n_batch))]
    for case in (2, 1):
        rate = {}
        for method in ("dopri5", "rosenbrock", "auto"):
            simulate_batch("nac", variants[:2], case=case, method=method)  # compile / load
            t0 = time.perf_counter()
            simulate_batch("nac", variants, case=case, method=method)
            rate[method] = n_batch / (time.perf_counter() - t0)
        print(f"simulate_batch NAC Case {case}, {n_batch} variants: dopri5 "
              f"{rate['dopri5']:.0f}/s, rosenbrock {rate['rosenbrock']:.0f}/s "
              f"({rate['rosenbrock'] / rate['dopri5']:.2f}x), auto {rate['auto']:.0f}/s "
              f"({rate['auto'] / rate['dopri5']:.2f}x)", flush=True)


def stiff_accuracy(cases: tuple[int, ...] = (1, 2, 3, 4)) -> None:
    """Issue 11's accuracy rule on NAC Cases 1-4 (3 s, rtol 1e-6): every metric's relative
    error against DP5(4) at rtol 1e-10, for DP5(4), ROS34PW2 and auto. "mech." is the worst
    of the mechanical metrics (all but the peaks of valve current and load pressure, which
    amplify state errors by the controller's gains); "worse" counts the metrics where the
    method's relative error exceeds both DP5's at rtol 1e-6 and a floor of 1e-9 (below which
    a metric is exact for any reading)."""
    import numpy as np

    from suspensionlab import simulate

    peaks = ("u_max_abs", "pl_max_abs")

    def errors(m, ref):
        return {k: abs(m[k] - v) / max(abs(v), 1e-12) for k, v in ref.items()
                if isinstance(v, float) and np.isfinite(v)}

    print(f"{'case':>4} {'method':>10} {'steps':>6} {'rhs':>7}  {'worst':>18}  {'mech.':>8} "
          f"{'worse':>5}")
    for case in cases:
        ref = simulate("nac", case=case, rtol=1e-10, max_steps=10**8).metrics
        base = None
        for method in ("dopri5", "rosenbrock", "auto"):
            res = simulate("nac", case=case, method=method)
            e = errors(res.metrics, ref)
            base = e if base is None else base
            k = max(e, key=e.get)
            mech = max(v for key, v in e.items() if key not in peaks)
            worse = sum(e[key] > max(base[key], 1e-9) for key in e)
            print(f"{case:>4} {method:>10} {res.stats.accepted_steps:>6} "
                  f"{res.stats.rhs_evaluations:>7}  {e[k]:.1e} ({k:>9})  {mech:.1e} "
                  f"{worse:>2}/{len(e)}", flush=True)


def tune_throughput(trials: int = 16) -> None:
    """`suspensionlab tune` (suspensionlab.studies.tune): trials per second on 2 workers of the
    tiny study (examples/tune_tiny.toml: 2 gains, 2 roads of 1 s at the 1 kHz ECU), with and
    without the start-up (study creation, worker pool); then one trial of the hardware study
    (examples/tune_hardware.toml: 6 runs, 22 simulated s) on one core."""
    from pathlib import Path

    from suspensionlab.studies import tune

    ex = Path(__file__).resolve().parents[1] / "examples"
    spec = tune.load_spec(ex / "tune_tiny.toml")
    spec = spec.model_copy(update={"study": spec.study.model_copy(update={"trials": trials})})
    with tempfile.TemporaryDirectory() as d:
        tune.run(spec.model_copy(update={"study": spec.study.model_copy(
            update={"trials": 2})}), Path(d) / "warm", workers=1)  # compile / load
        marks = []
        t0 = time.perf_counter()
        tune.run(spec, Path(d) / "study", workers=2,
                 progress=lambda done, n: marks.append((done, time.perf_counter())))
        dt = time.perf_counter() - t0
    first = next(t for n, t in marks if n > 0)
    steady = (trials - marks[[n for n, _ in marks].index(next(n for n, _ in marks if n > 0))][0]
              ) / (marks[-1][1] - first)
    print(f"tune, tiny study, {trials} trials on 2 workers: {dt:.1f} s, {trials / dt:.2f} "
          f"trials/s ({steady:.2f} trials/s after the first batch)", flush=True)
    hw = tune.load_spec(ex / "tune_hardware.toml")
    from suspensionlab.model.params import Params

    p = {n: getattr(Params(), n) for n in hw.parameters}
    tune.evaluate(hw, p)  # the passive references are cached in the process after this
    t = best_of(lambda: tune.evaluate(hw, p), 2)
    print(f"tune, hardware study: one trial ({len(hw.runs())} runs) {t:.2f} s on one core; "
          f"{hw.study.trials} trials on 2 workers: about {hw.study.trials * t / 2 / 60:.0f} "
          "min", flush=True)


def hardware_loop_time() -> None:
    """Time per sample of the ECU loop (discrete.simulate_sampled), warm, Case 1, 3 s."""
    import warnings

    from suspensionlab.model.params import Params
    from suspensionlab.sim.sampled import simulate_sampled

    calm = Params(b3_scale=0.003, c1=5.0, c2=5.0, c3=0.3, c4=5.0)
    for system, prm in (("nac", calm), ("nac", Params()), ("lqr", Params(lqr_u_ref_mA=1.0))):
        for hw in ("ecu-1kHz", "ideal"):
            kw = dict(hardware=hw, params=prm, case=1, t_end=3.0)
            if hw == "ideal":
                kw["rate_hz"] = 1000.0
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                simulate_sampled(system, **kw)
                t = best_of(lambda s=system, kw=kw: simulate_sampled(s, **kw), 3)
                r = simulate_sampled(system, **kw)
            lc = "limit cycle" if r.limit_cycle else "no limit cycle"
            print(f"hardware loop {system} ({'paper gains' if prm == Params() else 'retuned'})"
                  f", {hw} at 1 kHz, Case 1 3 s: {t * 1e3:.1f} ms ({t / 3000 * 1e6:.1f} us per "
                  f"sample, {r.stats.accepted_steps} plant steps, {lc})", flush=True)


def _gym_rates(name: str, make, policies, n_act: int, n: int) -> None:
    """Print steps/s of the env ``make()`` under each (label, policy), and of a SyncVectorEnv
    of 8 with a zero action."""
    import time

    import gymnasium as gym
    import numpy as np

    import suspensionlab.gym as sg

    env = make()
    for label, act in policies(env):
        sg.episode(env, act, seed=0)  # warm
        env.record = False
        obs, _ = env.reset(seed=0)
        if hasattr(act, "reset"):
            act.reset()
        t = time.perf_counter()
        for _ in range(n):
            obs = env.step(act(obs))[0]
        dt = time.perf_counter() - t
        print(f"gym {name}, {label}: {n / dt:,.0f} steps/s (one env, one core)", flush=True)
    envs = gym.vector.SyncVectorEnv([make for _ in range(8)])
    envs.reset(seed=0)
    a = np.zeros((8, n_act), np.float32)
    envs.step(a)
    t = time.perf_counter()
    for _ in range(n // 8):
        envs.step(a)
    dt = time.perf_counter() - t
    print(f"gym {name}, SyncVectorEnv x 8: {8 * (n // 8) / dt:,.0f} env steps/s", flush=True)


def gym_steps(n: int = 3000) -> None:
    """Steps per second of suspensionlab/QuarterCar-v0: alone (zero action), with the LQR
    policy behind the sensors, and vectorised (SyncVectorEnv of 8)."""
    import numpy as np

    import suspensionlab.gym as sg

    zero = np.zeros(1, np.float32)
    _gym_rates("QuarterCar-v0",
               lambda: sg.QuarterCarEnv(road="iso:C@20:len=100", t_end=n / 1000.0),
               lambda env: (("zero action", lambda o: zero),
                            ("LQR policy", sg.ControllerPolicy("lqr", env,
                                                               {"lqr_u_ref_mA": 1.0}))),
               1, n)


def fullcar_times(n: int = 2000) -> None:
    """A 10-s full-car NAC run (Case 1 in phase, every corner's NAC), the passive and
    skyhook cars on a one-sided pothole, and suspensionlab/FullCar-v0 steps per second:
    alone (zero action), with the per-corner skyhook policy behind the sensors, and
    vectorised (SyncVectorEnv of 8)."""
    import time

    import numpy as np

    import suspensionlab.gym as sg
    from suspensionlab import simulate
    from suspensionlab.studies.compare.full import full_road

    simulate("nac", vehicle="full", case=1, t_end=0.05)  # compiled (or loaded)
    t = time.perf_counter()
    r = simulate("nac", vehicle="full", case=1, t_end=10.0)
    print(f"full car NAC, Case 1 in phase, 10 s: {time.perf_counter() - t:.2f} s "
          f"({r.stats.accepted_steps} steps)", flush=True)
    rd = full_road("pothole:0.04x1.0@15:wheels=fl", 0)
    for s in ("passive", "skyhook", "skyhook_modal"):
        simulate(s, vehicle="full", road=rd, t_end=0.05)
        t = time.perf_counter()
        r = simulate(s, vehicle="full", road=rd, t_end=10.0)
        print(f"full car {s}, pothole under fl, 10 s: {time.perf_counter() - t:.3f} s "
              f"({r.stats.accepted_steps} steps)", flush=True)
    zero = np.zeros(4, np.float32)
    _gym_rates("FullCar-v0",
               lambda: sg.FullCarEnv(road="iso:C@20:len=100", t_end=n / 1000.0),
               lambda env: (("zero action", lambda o: zero),
                            ("skyhook policy", sg.FullCarPolicy("skyhook", env))),
               4, n)


if __name__ == "__main__":
    main()
    league_time()
    batch_throughput(128)
    reproduce_time(quick=False)
    reproduce_time(quick=True)
    robustness_throughput()
    stiff_integrator()
    stiff_accuracy()
    tune_throughput()
    hardware_loop_time()
    gym_steps()
    fullcar_times()
