"""Issue 20 item 10: ship the tuned baselines as presets with their provenance.

    sh scripts/baselines/run_all.sh tune_baselines               # the studies (resumable)
    python scripts/baselines/pick_presets.py tune_baselines [--replace]

For every study tune_<controller>_<budget>/ of the folder: the trial chosen by the rule of
scripts/hardware_study.py (feasible with a tire load no worse than passive, the lowest Wk
r.m.s.; else feasible, the lowest Wk r.m.s.; else the fewest violated constraints), written as
src/suspensionlab/presets/<controller>-<budget>.toml and its provenance <...>.json (the spec
and its text, the seed, the trial, the objectives and constraints, the counts, the sessions'
provenance from the study's provenance.json: commit, date, Python, numerical libraries,
extras) and the study's Pareto figure as docs/img/baselines/pareto_<controller>_<budget>.png.
The league (`suspensionlab compare`, --gains tuned) runs each baseline at these presets.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import importlib.util
import json
import sys
from pathlib import Path

import pandas as pd

from suspensionlab.model.params import Params
from suspensionlab.studies.tune.spec import hardware_for, load_spec

ROOT = Path(__file__).resolve().parents[2]
PRESETS = ROOT / "src" / "suspensionlab" / "presets"
IMG = ROOT / "docs" / "img" / "baselines"


def _hardware_study():
    spec = importlib.util.spec_from_file_location("hardware_study",
                                                  ROOT / "scripts" / "hardware_study.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root", help="the folder of the studies (run_all.sh's)")
    ap.add_argument("--replace", action="store_true")
    a = ap.parse_args()
    hs = _hardware_study()
    IMG.mkdir(parents=True, exist_ok=True)
    for study in sorted(Path(a.root).glob("tune_*_*")):
        if not (study / "trials.csv").is_file():
            continue
        controller, budget = study.name.removeprefix("tune_").rsplit("_", 1)
        spec_path = ROOT / "scripts" / "baselines" / f"{controller}_{budget}.toml"
        spec = load_spec(spec_path)
        df = pd.read_csv(study / "trials.csv", keep_default_na=False, na_values=[""])
        row, why = hs.choose(df)
        name = f"{controller}-{budget}"
        toml = PRESETS / f"{name}.toml"
        if toml.exists() and not a.replace:
            sys.exit(f"{toml} exists; give --replace to overwrite it")
        params = {k: float(row[k]) for k in spec.parameters}
        cons = {c: float(row[f"c_{c}"]) for c in hs.CONSTRAINTS if f"c_{c}" in row}
        feasible = bool(all(v <= 0 for v in cons.values()))
        lines = [f"# suspensionlab preset {name}: {controller} tuned for the {budget} current "
                 "budget (issue 20 item 10),",
                 f"# chosen by scripts/baselines/pick_presets.py from the study "
                 f"scripts/baselines/{controller}_{budget}.toml",
                 f"# (trial {int(row['number'])} of {int((df.state == 'COMPLETE').sum())}; "
                 f"rule: {why}; feasible: {feasible}).",
                 f"# Provenance: {name}.json next to this file; the studies: docs/baselines.md.",
                 ""]
        lines += [f"{k} = {v!r}" for k, v in params.items()]
        prov_file = study / "provenance.json"
        sessions = (json.loads(prov_file.read_text()).get("sessions", [])
                    if prov_file.is_file() else [])
        hw = hardware_for(spec, Params().replace(**params))
        doc = {"preset": name, "controller": controller, "budget": budget,
               "study": study.name, "trial": int(row["number"]), "rule": why,
               "objectives": {k: float(row[k]) for k in spec.objective_keys},
               "constraints": cons, "feasible": feasible,
               "trials_complete": int((df.state == "COMPLETE").sum()),
               "trials_feasible": int(df.feasible.astype(bool).sum()),
               "spec": str(spec_path.relative_to(ROOT)), "spec_text": spec_path.read_text(),
               "seed": spec.study.seed,
               "commit": sessions[-1].get("commit") if sessions else None,
               "date": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d"),
               "sessions": sessions, "params": params,
               **({"note": f"trials 0-{sessions[0]['trials_before'] - 1} were asked by a "
                           "driver that recorded no sessions yet (the first run of the study, "
                           "with the per-trial seeding of this branch); the sessions list the "
                           "runs after it"}
                  if sessions and sessions[0].get("trials_before", 0) > 0 else {}),
               "hardware": hw.model_dump() if hw is not None else None,
               "figures": [f"docs/img/baselines/pareto_{controller}_{budget}.png"]}
        toml.write_text("\n".join(lines) + "\n")
        (PRESETS / f"{name}.json").write_text(json.dumps(doc, indent=1) + "\n")
        (ROOT / doc["figures"][0]).write_bytes((study / "pareto.png").read_bytes())
        print(f"{name}: trial {doc['trial']} ({why}); objectives "
              + ", ".join(f"{k} {v:.3g}" for k, v in doc["objectives"].items()))


if __name__ == "__main__":
    main()
