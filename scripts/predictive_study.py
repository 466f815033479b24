"""The verdicts of docs/predictive.md: MPC without and with preview in the 1 kHz ECU.

    nice -n 10 python scripts/predictive_study.py verdicts --out docs/predictive_verdicts.csv
    nice -n 10 python scripts/predictive_study.py plants --n 1000 --out docs/predictive_plants.csv
    nice -n 10 python scripts/predictive_study.py front --out docs/predictive_front.csv

``verdicts``: Cases 1, 3, 4 and ISO 8608 A-D at 10, 20, 30 m/s (seeds 0..4 on the ISO roads),
each controller against the passive car on the same road and seed, in the ECU of
``Hardware.ecu(1000)`` (one sample of delay, the rated current, sensor noise, 12-bit
converters, the Kalman estimator), with the preview sensor at 0.25 s x the road's speed for
``mpc_preview`` and ``lqr_preview``. ``plants``: constraint violations (travel outside
ST_C..ST_E, liftoff) of the controllers designed on the nominal plant over n true plants
(:func:`suspensionlab.studies.robustness.variants`, seed 0) on Cases 3 and 4, with Wilson
intervals. ``front``: the cost weights' trade-off (Wk against tire load) on ISO C at 20 m/s.
One worker; every row is written as it comes (the CSV is replaced whole each time).
``tables --out VERDICTS.csv[,MORE.csv...] --plants PLANTS.csv`` prints the Markdown tables of
the doc (several verdict CSVs are read as one; a (system, road, seed) row given twice is an
error). ``--systems`` picks the verdicts' rows: the controllers ``lqr_preview``, ``mpc``,
``mpc_preview`` with the gains below, or the presets ``nac-robust-1kHz`` (the NAC with the
delay predictor, the loop it was tuned in: docs/robust.md), ``hardware-1kHz`` (the NAC) and
``lqr-1kHz`` (the LQR) in the same ECU. ``--first-seed`` starts the ISO seeds there (to add
seeds to an earlier run). ``tunefront --out STUDY/trials.csv --wk-target 0.7`` summarises a
``suspensionlab tune`` study of the MPC (scripts/predictive/*.toml): its feasible
(Wk, tire load) front, the target region, the constraints violated.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import time
import warnings

import pandas as pd
from matplotlib.figure import Figure

from suspensionlab import presets
from suspensionlab.hardware import Hardware
from suspensionlab.road import parse_road_spec
from suspensionlab.scoring.scores import scores
from suspensionlab.sim.results import SimulationError
from suspensionlab.sim.sampled import simulate_sampled
from suspensionlab.studies.robustness import variants, wilson

PREVIEW_S = 0.25
#: The gains the verdicts use (the front's pick, docs/predictive.md).
GAINS = {"mpc": {"mpc.mpc_tire_max": 0.004, "mpc.mpc_accel_max": 1.0},
         "mpc_preview": {"mpc_preview.mpc_tire_max": 0.004,
                         "mpc_preview.mpc_accel_max": 1.0}}


#: The presets of the verdict table: (controller, delay predictor), each in the ECU it was
#: tuned for (the robust NAC with the predictor: docs/robust.md; the others without).
PRESET_ROWS = {"nac-robust-1kHz": ("nac", True), "hardware-1kHz": ("nac", False),
               "lqr-1kHz": ("lqr", False)}
#: The verdicts' default rows, in the order of the doc's table.
SYSTEMS = ("lqr_preview", "mpc", "mpc_preview")


def _run(system: str, road: str, seed: int, plant=None, params=None) -> dict:
    rd = parse_road_spec(road).build(seed)
    speed = float(road.split("@")[1].split(":")[0]) if "@" in road else 20.0
    pv = dict(preview_m=PREVIEW_S * speed, preview_speed_mps=speed) \
        if system.endswith("preview") else {}
    controller, predictor = PRESET_ROWS.get(system, (system, False))
    if system in PRESET_ROWS:
        prm = presets.load(system)
        hw = Hardware.ecu(1000.0, params=prm, predictor=predictor)
    else:
        prm = params if params is not None else GAINS.get(system)
        hw = Hardware.ecu(1000.0, **pv)
    t_end = 10.0 if road.startswith("iso") else 3.0
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            res = simulate_sampled(controller, road=rd, t_end=t_end, hardware=hw, seed=seed,
                                   params=prm, plant_params=plant)
    except SimulationError as exc:
        return {"status": "diverged", "detail": str(exc)[:120]}
    s = scores(res)
    p = res.params
    s.update(status="ok", st_min=float(res["ST"].min()), st_max=float(res["ST"].max()),
             travel_violation=bool(res["ST"].min() <= p.ST_C or res["ST"].max() >= p.ST_E),
             liftoff=bool(res["F_contact"].min() <= 0.0))
    return s


def _write(rows: list[dict], out: str) -> None:
    d = os.path.dirname(os.path.abspath(out))
    fd, tmp = tempfile.mkstemp(dir=d, suffix=".tmp")
    os.close(fd)
    pd.DataFrame(rows).to_csv(tmp, index=False)
    os.replace(tmp, out)


def verdicts(out: str, seeds: int, roads: list[str], systems: tuple[str, ...] = SYSTEMS,
             first_seed: int = 0) -> None:
    rows = []
    for road in roads:
        iso = road.startswith("iso")
        if not iso and first_seed > 0:  # the Cases run seed 0 only: done by the first run
            continue
        for seed in range(first_seed, seeds) if iso else (0,):
            ref = _run("passive", road, seed)
            for system in systems:
                t = time.time()
                s = _run(system, road, seed)
                row = {"system": system, "road": road, "seed": seed,
                       "aw_ratio": s.get("aw_rms", math.nan) / ref["aw_rms"],
                       "tire_ratio": s.get("tire_load_rms", math.nan) / ref["tire_load_rms"],
                       "travel_violation": s.get("travel_violation"),
                       "liftoff": s.get("liftoff"), "status": s["status"],
                       "seconds": time.time() - t}
                rows.append(row)
                print(row, flush=True)
                _write(rows, out)


def plants(out: str, n: int, start: int = 0) -> None:
    rows = []
    for i, plant in enumerate(variants(n, seed=0)):
        if i < start:  # a continued study: the first plants are in another CSV
            continue
        for system in ("mpc", "mpc_preview"):
            for road in ("case3", "case4"):
                s = _run(system, road, 0, plant=plant)
                rows.append({"plant": i, "system": system, "road": road,
                             "violation": bool(s.get("travel_violation", True)
                                               or s.get("liftoff", True)),
                             "status": s["status"]})
        if i % 10 == 0:
            _write(rows, out)
            df = pd.DataFrame(rows)
            for system, g in df.groupby("system"):
                k = int(g.groupby("plant")["violation"].any().sum())
                lo, hi = wilson(k, g["plant"].nunique())
                print(f"{i + 1} plants, {system}: {k} with a violation, Wilson 95 % "
                      f"[{float(lo):.3%}, {float(hi):.3%}]", flush=True)
    _write(rows, out)


def front(out: str, systems: list[str]) -> None:
    rows = []
    ref = _run("passive", "iso:C@20", 0)
    for system in systems:
        for tire in (0.003, 0.004, 0.005, 0.006, 0.008):
            for acc in (0.5, 1.0, 2.0):
                prm = {f"{system}.mpc_tire_max": tire, f"{system}.mpc_accel_max": acc}
                s = _run(system, "iso:C@20", 0, params=prm)
                row = {"system": system, "tire_max": tire, "accel_max": acc,
                       "aw_ratio": s["aw_rms"] / ref["aw_rms"],
                       "tire_ratio": s["tire_load_rms"] / ref["tire_load_rms"],
                       "travel_use": s["travel_use"]}
                rows.append(row)
                print(row, flush=True)
                _write(rows, out)


#: The robust NAC's violations over the robustness study's 1 000 plants in its loop
#: (docs/robust.md, "Verdicts": ``robust_study.py robustness --preset nac-robust-1kHz
#: --predictor -n 1000``): plants that limit-cycle, plants; and its P(liftoff) there.
ROBUST_PLANTS = (0, 1000)
ROBUST_LIFTOFF = "P(liftoff) 0.58 [0.55, 0.61] on Cases 1, 3, 4"
#: The issue's targets: controller -> (label, Wk / passive at most, tire load at most).
TARGETS = {"mpc": ("MPC, no preview", 0.7, 1.0),
           "mpc_preview": ("MPC, 0.25 s preview", 0.5, 1.0),
           "nac-robust-1kHz": ("robust NAC (+ predictor)", None, 1.0)}


def read_verdicts(csvs: str) -> pd.DataFrame:
    """The verdict CSVs (comma-separated paths) as one frame, ``group`` added (the Cases
    pooled); a (system, road, seed) row in two files is refused."""
    df = pd.concat([pd.read_csv(f) for f in csvs.split(",")], ignore_index=True)
    dup = df.duplicated(["system", "road", "seed"])
    if dup.any():
        r = df[dup].iloc[0]
        raise SystemExit(f"verdicts: {r.system} on {r.road} seed {r.seed} is in two CSVs")
    df["group"] = ["Cases 1, 3, 4" if r.startswith("case") else r for r in df.road]
    return df


def _violations(d: pd.DataFrame) -> int:
    return int((d.travel_violation.astype(bool) | d.liftoff.astype(bool)).sum())


def _met(d: pd.DataFrame, wk_max: float | None, tire_max: float) -> str:
    """Whether every run of ``d`` is inside the target ("-": no run)."""
    if d.empty:
        return "-"
    ok = d.tire_ratio.max() <= tire_max and (wk_max is None or d.aw_ratio.max() <= wk_max)
    return "yes" if ok else "no"


def tables(verdicts_csv: str, plants_csv: str | None) -> None:
    """Markdown tables of docs/predictive.md from the CSVs."""
    df = read_verdicts(verdicts_csv)
    order = [s for s in SYSTEMS + tuple(PRESET_ROWS) if s in set(df.system)]
    order += sorted(set(df.system) - set(order))
    groups = list(dict.fromkeys(df.group))
    print("| controller | roads | runs | Wk r.m.s. / passive (mean, max) | r.m.s. tire load / "
          "passive (mean, max) | travel or liftoff violations |")
    print("|---|---|---|---|---|---|")
    for g in groups:
        for system in order:
            d = df[(df.group == g) & (df.system == system)]
            if d.empty:
                continue
            print(f"| `{system}` | {g} | {len(d)} | {d.aw_ratio.mean():.2f}, "
                  f"{d.aw_ratio.max():.2f} | {d.tire_ratio.mean():.2f}, "
                  f"{d.tire_ratio.max():.2f} | {_violations(d)} of {len(d)} |")
    pl = pd.concat([pd.read_csv(f) for f in plants_csv.split(",")]) if plants_csv else None
    print()
    print("| controller | target: Wk, tire load | Wk / passive, ISO C 20 m/s (mean, max) | "
          "tire load / passive, ISO C 20 m/s (mean, max) | Wk, tire load, Cases 1, 3, 4 "
          "(mean) | violations over 1000 plants (Wilson 95 %) | met: ISO C 20 m/s; Cases |")
    print("|---|---|---|---|---|---|---|")
    for system, (label, wk_max, tire_max) in TARGETS.items():
        c = df[(df.system == system) & (df.road == "iso:C@20")]
        k = df[(df.system == system) & (df.group == "Cases 1, 3, 4")]
        if c.empty:
            continue
        if system in PRESET_ROWS:
            lc, n_pl = ROBUST_PLANTS
            lo, hi = wilson(lc, n_pl)
            viol = (f"limit cycle {lc} of {n_pl} [{float(lo):.2%}, {float(hi):.2%}]; "
                    f"{ROBUST_LIFTOFF}")
        elif pl is not None and system in set(pl.system):
            g = pl[pl.system == system]
            n_pl = g["plant"].nunique()
            kv = int(g.groupby("plant")["violation"].any().sum())
            lo, hi = wilson(kv, n_pl)
            viol = f"{kv} of {n_pl} [{float(lo):.2%}, {float(hi):.2%}]"
        else:
            viol = "-"
        target = f"<= {wk_max}, <= {tire_max}" if wk_max else f"best, <= {tire_max}"
        print(f"| {label} (`{system}`) | {target} | {c.aw_ratio.mean():.2f}, "
              f"{c.aw_ratio.max():.2f} | {c.tire_ratio.mean():.2f}, {c.tire_ratio.max():.2f} | "
              f"{k.aw_ratio.mean():.2f}, {k.tire_ratio.mean():.2f} | {viol} | "
              f"{_met(c, wk_max, tire_max)}; {_met(k, wk_max, tire_max)} |")
    if pl is not None:
        print()
        print("| controller | plants | plants with a violation (Case 3 or 4) | Wilson 95 % |")
        print("|---|---|---|---|")
        for system, g in pl.groupby("system"):
            n_pl = g["plant"].nunique()
            k = int(g.groupby("plant")["violation"].any().sum())
            lo, hi = wilson(k, n_pl)
            print(f"| `{system}` | {n_pl} | {k} | [{float(lo):.1%}, {float(hi):.1%}] |")


def tune_front(trials_csv: str, wk_target: float, tire_target: float = 1.0) -> None:
    """The tuner's trade-off from a study's trials.csv (``suspensionlab tune``): the trials
    on the (Wk, tire load) front among the feasible ones, whether one reaches the target
    region, and the constraints the others violate (``c_*`` > 0)."""
    df = pd.read_csv(trials_csv)
    df = df[df.state == "COMPLETE"]
    cons = [c for c in df.columns if c.startswith("c_")]
    gains = [c for c in df.columns if c.startswith("mpc_")]
    # a trial that drew an earlier one's parameters reuses its result: one point
    feas = df[df.feasible.astype(bool) & df.same_as.isna()].sort_values("aw_rms")
    front = feas[[not ((feas.aw_rms <= r.aw_rms) & (feas.tire_load_rms <= r.tire_load_rms)
                       & ((feas.aw_rms < r.aw_rms) | (feas.tire_load_rms < r.tire_load_rms))
                       ).any() for r in feas.itertuples()]]
    print(f"{len(df)} trials ({int(df.same_as.notna().sum())} reusing an earlier one's "
          f"result), {int(df.feasible.astype(bool).sum())} feasible, {len(front)} on the "
          "feasible (Wk, tire load) front")
    print()
    print("| trial | Wk / passive | tire load / passive | travel use / passive | "
          + " | ".join(gains) + " |")
    print("|---" * (4 + len(gains)) + "|")
    for r in front.itertuples():
        print(f"| {r.number} | {r.aw_rms:.3f} | {r.tire_load_rms:.3f} | {r.travel_use:.3f} | "
              + " | ".join(f"{getattr(r, g):.4g}" for g in gains) + " |")
    inside = feas[(feas.aw_rms <= wk_target) & (feas.tire_load_rms <= tire_target)]
    held = feas[feas.tire_load_rms <= tire_target]
    best = held.aw_rms.min() if len(held) else math.nan
    print()
    print(f"feasible trials with Wk <= {wk_target} and tire load <= {tire_target}: "
          f"{len(inside)}; the lowest Wk at tire load <= {tire_target}: {best:.3f}")
    for name, d in (("all trials", df), (f"trials with Wk <= {wk_target}",
                                          df[df.aw_rms <= wk_target])):
        bad = {c[2:]: int((d[c] > 0).sum()) for c in cons}
        only = {c[2:]: int(((d[c] > 0) & (d[cons].gt(0).sum(axis=1) == 1)).sum())
                for c in cons}
        said = ", ".join(f"{k} {v} (alone {only[k]})" for k, v in bad.items() if v)
        print(f"{name} ({len(d)}): violated {said or 'none'}")


def front_figure(png: str, studies: list[str], grid_csv: str) -> None:
    """Wk against tire load (ratios to passive, ISO C at 20 m/s) of the tuner's trials of
    each study (``SYSTEM=trials.csv``), feasible filled, with the grid front of ``front``
    and the target boxes."""
    grid = pd.read_csv(grid_csv)
    fig = Figure(figsize=(5.2 * len(studies), 4.4))  # no pyplot: no backend is chosen
    axes = fig.subplots(1, len(studies), squeeze=False)
    for ax, item in zip(axes[0], studies, strict=True):
        system, path = item.split("=", 1)
        df = pd.read_csv(path)
        df = df[(df.state == "COMPLETE") & (df.aw_rms < 10)]
        ok = df.feasible.astype(bool)
        ax.scatter(df.aw_rms[ok], df.tire_load_rms[ok], s=18, label="tuner, feasible")
        ax.scatter(df.aw_rms[~ok], df.tire_load_rms[~ok], s=18, facecolors="none",
                   edgecolors="0.5", label="tuner, infeasible")
        g = grid[grid.system == system]
        ax.scatter(g.aw_ratio, g.tire_ratio, marker="x", color="C3",
                   label="grid (mpc_tire_max, mpc_accel_max), seed 0")
        wk = TARGETS[system][1]
        ax.axhline(1.0, color="k", lw=0.6)
        ax.axvline(wk, color="k", lw=0.6, ls="--")
        ax.fill_between([0, wk], 0, 1.0, color="C2", alpha=0.12, label="target region")
        ax.set(xlabel="Wk r.m.s. / passive", ylabel="r.m.s. tire load / passive",
               title=f"{system}: {len(df)} trials, {int(ok.sum())} feasible",
               xlim=(0, min(3.0, df.aw_rms.max() * 1.05)), ylim=(0.4, 1.6))
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(png, dpi=110)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("verdicts", "plants", "front", "tables", "tunefront"))
    ap.add_argument("--png", default=None, help="tunefront: the figure of SYSTEM=trials.csv,...")
    ap.add_argument("--front", default="docs/predictive_data/front.csv",
                    help="tunefront: the grid front drawn in the figure")
    ap.add_argument("--wk-target", type=float, default=0.7,
                    help="tunefront: the comfort target (Wk / passive)")
    ap.add_argument("--out", default=None, help="the CSV (tables: the verdicts CSV to read)")
    ap.add_argument("--plants", default=None, help="tables: the plants CSV to read")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--systems", default=None,
                    help="front: the controllers (default mpc,mpc_preview); verdicts: the rows "
                    f"(default {','.join(SYSTEMS)}; also {','.join(PRESET_ROWS)})")
    ap.add_argument("--first-seed", type=int, default=0,
                    help="verdicts: the first ISO seed (the Cases run only when it is 0)")
    ap.add_argument("--start", type=int, default=0, help="plants: the first plant to run")
    ap.add_argument("--roads", default="case1,case3,case4,iso:C@20,iso:A@20,iso:B@20,"
                    "iso:D@20,iso:C@10,iso:C@30")
    a = ap.parse_args()
    systems = a.systems.split(",") if a.systems else None
    if a.what == "verdicts":
        verdicts(a.out, a.seeds, a.roads.split(","), tuple(systems or SYSTEMS), a.first_seed)
    elif a.what == "plants":
        plants(a.out, a.n, a.start)
    elif a.what == "front":
        front(a.out, systems or ["mpc", "mpc_preview"])
    elif a.what == "tunefront":
        for item in a.out.split(","):  # SYSTEM=trials.csv: that system's target
            system, _, path = item.rpartition("=")
            print(f"\n{system or path}:")
            tune_front(path, TARGETS[system][1] if system else a.wk_target)
        if a.png:
            front_figure(a.png, a.out.split(","), a.front)
    else:
        tables(a.out, a.plants)


if __name__ == "__main__":
    main()
