"""The hardware study of docs/hardware.md: pick the presets from the tuning studies, show them
at 500 Hz, 1 kHz and 2 kHz, sweep their robustness, and linearise them.

    suspensionlab tune scripts/hardware/nac_1kHz.toml --out tune_nac --workers 2
    suspensionlab tune scripts/hardware/lqr_1kHz.toml --out tune_lqr --workers 2
    python scripts/hardware_study.py pick --study tune_nac --spec scripts/hardware/nac_1kHz.toml \
        --preset hardware-1kHz
    python scripts/hardware_study.py pick --study tune_lqr --spec scripts/hardware/lqr_1kHz.toml \
        --preset lqr-1kHz
    python scripts/hardware_study.py evaluate          # the loop at 500 / 1000 / 2000 Hz
    python scripts/hardware_study.py robustness -n 1000
    python scripts/hardware_study.py analysis

``pick`` writes ``src/suspensionlab/presets/<preset>.toml`` and its provenance
``<preset>.json``; it refuses to overwrite an existing preset unless ``--replace`` is given.
The choice rule: among the feasible trials (every constraint met), the lowest Wk r.m.s. with
a tire load no worse than passive; if none has that, the lowest Wk r.m.s.; if no trial is
feasible, the trial with the fewest violated constraints, then the smallest total violation.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
PRESETS = ROOT / "src" / "suspensionlab" / "presets"
CONSTRAINTS = ("current", "pl", "travel", "liftoff", "limit_cycle", "diverged")


def _g(v: float) -> str:
    return f"{v:.3g}"


def _commit() -> str:
    try:
        return subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def choose(df: pd.DataFrame) -> tuple[pd.Series, str]:
    """The trial the module docstring's rule picks, and why."""
    done = df[df.state == "COMPLETE"].copy()
    cons = [f"c_{c}" for c in CONSTRAINTS if f"c_{c}" in done]
    done["n_violated"] = (done[cons] > 0).sum(axis=1)
    done["violation"] = done[cons].clip(lower=0).sum(axis=1)
    feas = done[done.n_violated == 0]
    if len(feas):
        kind = feas[feas.tire_load_rms <= 1.0]
        if len(kind):
            return kind.sort_values("aw_rms").iloc[0], ("feasible, tire load <= passive, "
                                                        "lowest Wk r.m.s.")
        return feas.sort_values("aw_rms").iloc[0], "feasible, lowest Wk r.m.s."
    best = done.sort_values(["n_violated", "violation", "aw_rms"]).iloc[0]
    return best, "no feasible trial: fewest violated constraints, then least violation"


def pick(args) -> None:
    from suspensionlab.model.params import Params
    from suspensionlab.studies.tune.spec import hardware_for, load_spec

    study = Path(args.study)
    spec = load_spec(args.spec)
    df = pd.read_csv(study / "trials.csv")
    row, why = choose(df)
    params = {k: float(row[k]) for k in spec.parameters}
    toml = PRESETS / f"{args.preset}.toml"
    if toml.exists() and not args.replace:
        sys.exit(f"{toml} exists; give --replace to overwrite it")
    cons = {c: float(row[f"c_{c}"]) for c in CONSTRAINTS if f"c_{c}" in row}
    lines = [f"# suspensionlab preset {args.preset}: chosen by scripts/hardware_study.py pick",
             f"# from the tuning study {study.name} (trial {int(row['number'])}; rule: {why}).",
             "# Provenance (spec, seed, objectives, constraints): "
             f"{args.preset}.json next to this file; the study: docs/hardware.md.",
             ""]
    lines += [f"{k} = {v!r}" for k, v in params.items()]
    toml.write_text("\n".join(lines) + "\n")
    prov = {"preset": args.preset, "study": study.name, "trial": int(row["number"]),
            "rule": why, "objectives": {k: float(row[k]) for k in
                                        ("aw_rms", "tire_load_rms", "travel_use") if k in row},
            "constraints": cons, "feasible": bool(all(v <= 0 for v in cons.values())),
            "trials_complete": int((df.state == "COMPLETE").sum()),
            "trials_feasible": int(df.feasible.sum()) if "feasible" in df else None,
            "spec": str(Path(args.spec).resolve().relative_to(ROOT)),
            "spec_text": Path(args.spec).read_text(), "seed": spec.study.seed,
            "commit": _commit(),
            "date": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d"),
            "params": params,
            "hardware": hardware_for(spec, Params()).model_dump(),
            "figures": ["docs/img/hardware_pareto_" + study.name + ".png"]}
    (PRESETS / f"{args.preset}.json").write_text(json.dumps(prov, indent=1) + "\n")
    img = ROOT / prov["figures"][0]
    img.write_bytes((study / "pareto.png").read_bytes())
    print(f"wrote {toml.relative_to(ROOT)} ({why}): trial {int(row['number'])}, "
          f"objectives {prov['objectives']}, constraints {cons}")


def evaluate(args) -> None:
    from suspensionlab.studies import onhardware as H

    entries = H.default_entries()
    df = H.compare(entries, rates_hz=H.RATES_HZ, workers=args.workers)
    cols = ["entry", "rate_hz", "road", "status", "aw_rms_vs_passive",
            "tire_load_rms_vs_passive", "travel_use", "liftoff_time_s", "u_peak_sampled_mA",
            "limit_cycle", "st_min", "st_max"]
    print(df[df.system != "passive"][cols].to_string(index=False, float_format=_g))
    for e in entries:
        if e.system == "passive":
            continue
        for rate in H.RATES_HZ:
            print(f"\n{e.label} at {rate:g} Hz")
            for t in H.targets(df, e.label, rate):
                print(f"  {t['id']:14s} {'holds' if t['holds'] else 'FAILS':6s} {t['measured']}")
    df.to_csv(args.csv, index=False)


def robustness(args) -> None:
    import pandas as pd

    from suspensionlab.hardware import Hardware
    from suspensionlab.studies import onhardware as H
    from suspensionlab.studies import robustness as R

    roads = ["case1", "case3", "case4"]  # the no-liftoff Cases of the paper
    frames = []
    for e in H.default_entries():
        if e.system == "passive" or e.label == "LQR arena weights":
            continue
        # each entry on its own ECU: the robust NAC with its predictor, a preview controller
        # with its preview sensor
        hw = Hardware.ecu(1000.0, params=e.params, predictor=e.predictor, **e.hardware)
        print(e.label, file=sys.stderr)
        frames.append(R.run([(e.label, e.system, e.params)], roads, n=args.n, seed=0,
                            hardware=hw, workers=args.workers,
                            progress=lambda i, n: print(f"\r{i}/{n}", end="", file=sys.stderr)))
        print(file=sys.stderr)
    df = pd.concat(frames, ignore_index=True)
    df.to_csv(args.csv, index=False)
    print(R.summary(df).to_string(index=False, float_format=_g))


def analysis(args) -> None:
    from suspensionlab import presets, simulate
    from suspensionlab.model.params import Params
    from suspensionlab.sim.analysis import fastest_mode

    for label, prm in [("paper gains", Params()), ("hardware-1kHz",
                                                   presets.load("hardware-1kHz"))]:
        w, z = fastest_mode("nac", prm)
        steps = {c: simulate("nac", case=c, params=prm).stats.accepted_steps for c in (1, 2)}
        # DP5(4)'s stability limit on the imaginary axis is about 3.3 / |lambda|
        floor = 3.0 * w / 3.3
        print(f"{label}: fastest mode {w:.4g} rad/s ({w / 2 / np.pi:.4g} Hz), damping {z:.3g};"
              f" DP5 steps Case 1 {steps[1]}, Case 2 {steps[2]} (stability floor about "
              f"{floor:.0f} per 3 s)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("pick")
    p.add_argument("--study", required=True, help="the tune --out directory")
    p.add_argument("--spec", required=True, help="the tuning spec it ran")
    p.add_argument("--preset", required=True)
    p.add_argument("--replace", action="store_true")
    p = sub.add_parser("evaluate")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--csv", default="hardware_evaluate.csv")
    p = sub.add_parser("robustness")
    p.add_argument("-n", type=int, default=1000)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--csv", default="hardware_robustness.csv")
    sub.add_parser("analysis")
    a = ap.parse_args()
    {"pick": pick, "evaluate": evaluate, "robustness": robustness, "analysis": analysis}[
        a.cmd](a)


if __name__ == "__main__":
    main()
