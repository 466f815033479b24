"""The tuner on the MPC (docs/predictive.md, "The tuner's front"; docs/tune.md): the specs of
scripts/predictive/, a spec's road preview, the MPC's shared gain names, and the verdict tables
of scripts/predictive_study.py over several CSVs. No study runs here."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pandas as pd
import pytest

from suspensionlab.controllers.mpc import MPCGains
from suspensionlab.model.params import Params, load_params
from suspensionlab.studies.tune import study as tune
from suspensionlab.studies.tune.pareto import param_file_text
from suspensionlab.studies.tune.spec import SpecError, spec_from_dict

ROOT = Path(__file__).resolve().parents[1]
SPECS = {"mpc": ROOT / "scripts" / "predictive" / "mpc_1kHz.toml",
         "mpc_preview": ROOT / "scripts" / "predictive" / "mpc_preview_1kHz.toml"}
ISO = "iso:C@20:len=20"


def tiny(controller: str = "mpc_preview", **hardware) -> dict:
    """One gain, one 1-s road, the 1 kHz ECU with a 0.25 s preview."""
    hw = {"profile": "ecu", "rate_hz": 1000.0, "u_max_mA": "rated", "preview_m": 5.0,
          "preview_speed_mps": 20.0, **hardware}
    return {"study": {"name": "tiny-mpc", "controller": controller, "trials": 2,
                      "sampler": "nsga2", "population": 2, "seed": 0},
            "parameters": {"mpc_tire_max": {"low": 0.002, "high": 0.02, "log": True}},
            "roads": {"specs": [ISO], "seeds": [0], "t_end": {ISO: 1.0}},
            "hardware": hw}


@pytest.mark.parametrize("controller", sorted(SPECS))
def test_mpc_specs_are_the_nac_study_with_the_mpc_gains(controller):
    spec = tune.load_spec(SPECS[controller])
    nac = tune.load_spec(ROOT / "scripts" / "hardware" / "nac_1kHz.toml")
    assert spec.study.controller == controller
    # the NAC's study: same roads, objectives, constraints and loop
    assert spec.roads == nac.roads
    assert spec.objectives == nac.objectives and spec.constraints == nac.constraints
    # every cost gain and the margin; the design rate stays the loop's (a mismatch is refused)
    assert set(spec.parameters) == set(MPCGains.model_fields) - {"mpc_rate_hz"}
    hw, hw_nac = tune.hardware_for(spec, Params()), tune.hardware_for(nac, Params())
    dump, dump_nac = hw.model_dump(), hw_nac.model_dump()
    preview = {k for k in dump if k.startswith("preview_")}
    assert {k: dump[k] for k in dump if k not in preview} == \
        {k: dump_nac[k] for k in dump_nac if k not in preview}
    if controller == "mpc_preview":  # the target's 0.25 s at the roads' 20 m/s
        assert hw.preview_m / hw.preview_speed_mps == pytest.approx(0.25)
        assert hw.preview_samples() == 250
    else:
        assert hw.preview_m == 0.0


def test_a_spec_sets_the_preview_and_a_bad_one_is_refused():
    spec = spec_from_dict(tiny())
    assert tune.hardware_for(spec, Params()).preview_samples() == 250
    with pytest.raises(SpecError, match=r"hardware\.preview_m: .*less than or equal to 50"):
        spec_from_dict(tiny(preview_m=60.0))
    # 10 m at 20 m/s is 500 samples, more than the 400 a preview controller takes: refused
    # at load, not in every trial
    with pytest.raises(SpecError, match=r"hardware\.preview_m: .*give at most 8 m"):
        spec_from_dict(tiny(preview_m=10.0))
    with pytest.raises(SpecError, match=r"hardware\.preview_m: .*shorter than one sample"):
        spec_from_dict(tiny(preview_m=0.001))


def test_a_bare_shared_gain_tunes_the_tuned_controller():
    """``mpc_tire_max`` is a gain of ``mpc`` and of ``mpc_preview``: in a spec for
    ``mpc_preview`` it must reach ``mpc_preview``'s design (given to ``mpc`` instead, the
    trial would not change with it)."""
    spec = spec_from_dict(tiny())
    a = tune.evaluate(spec, {"mpc_tire_max": 0.002})
    b = tune.evaluate(spec, {"mpc_tire_max": 0.02})
    assert a["reason"] == "" and b["reason"] == ""
    assert [r["status"] for r in a["runs"]] == ["ok"]
    # a stiffer tire-deflection weight (smaller maximum) holds the wheel: less tire load
    assert a["objectives"]["tire_load_rms"] < b["objectives"]["tire_load_rms"]
    assert a["objectives"]["aw_rms"] != b["objectives"]["aw_rms"]


def test_the_parameter_file_names_a_shared_gain_qualified(tmp_path):
    spec = spec_from_dict(tiny())
    row = {"number": 3, "aw_rms": 0.6, "tire_load_rms": 0.9, "travel_use": 0.5,
           "feasible": True, "mpc_tire_max": 0.006,
           **{f"c_{c}": -0.1 for c in spec.constraint_names}}
    text = param_file_text(spec, row)
    assert '"mpc_preview.mpc_tire_max" = 0.006' in text
    p = tmp_path / "trial_3.toml"
    p.write_text(text)
    assert dict(load_params(p).gains) == {"mpc_preview.mpc_tire_max": 0.006}
    # a gain of one controller only stays bare (the baselines' files are unchanged)
    lqr = spec_from_dict({**tiny("lqr"), "parameters": {
        "lqr_accel_max": {"low": 0.1, "high": 10.0, "log": True}},
        "hardware": {"profile": "ecu", "rate_hz": 1000.0, "u_max_mA": "rated"}})
    assert "\nlqr_accel_max = 2.0\n" in param_file_text(
        lqr, {**row, "lqr_accel_max": 2.0})


# --- the verdict tables of scripts/predictive_study.py ---------------------------------------

def _study_script():
    path = ROOT / "scripts" / "predictive_study.py"
    spec = importlib.util.spec_from_file_location("predictive_study", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _rows(system: str, road: str, seeds, aw: float, tire: float) -> list[dict]:
    return [{"system": system, "road": road, "seed": s, "aw_ratio": aw + 0.01 * s,
             "tire_ratio": tire, "travel_violation": False, "liftoff": s == 4,
             "status": "ok", "seconds": 1.0} for s in seeds]


def test_tables_join_five_seeds_from_two_csvs(tmp_path, capsys):
    ps = _study_script()
    first = _rows("mpc", "iso:C@20", range(5), 0.73, 1.08) + \
        _rows("mpc", "iso:A@20", range(2), 0.67, 1.12) + _rows("mpc", "case1", [0], 0.7, 0.9)
    more = _rows("mpc", "iso:A@20", range(2, 5), 0.67, 1.12) + \
        _rows("nac-robust-1kHz", "iso:C@20", range(5), 1.58, 0.95)
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    pd.DataFrame(first).to_csv(a, index=False)
    pd.DataFrame(more).to_csv(b, index=False)
    ps.tables(f"{a},{b}", None)
    out = capsys.readouterr().out
    # ISO A: two seeds from one file, three from the other: one row of five runs
    assert "| `mpc` | iso:A@20 | 5 | 0.69, 0.71 | 1.12, 1.12 | 1 of 5 |" in out
    assert "| `mpc` | iso:C@20 | 5 | 0.75, 0.77 |" in out
    # the target table: the MPC misses Wk <= 0.7; the robust NAC's limit cycle from robust.md
    assert "| MPC, no preview (`mpc`) | <= 0.7, <= 1.0 | 0.75, 0.77 | 1.08, 1.08 |" in out
    line = next(x for x in out.splitlines() if x.startswith("| robust NAC"))
    assert "limit cycle 0 of 1000 [0.00%, 0.38%]" in line and line.endswith("| yes; - |")
    # every run must be inside the target: the MPC's Case 1 is (0.70, 0.90), ISO C is not
    assert "| 0.70, 0.90 | - | no; yes |" in out
    assert math.isclose(ps.wilson(0, 1000)[1], 0.0038, abs_tol=5e-5)
    # a run in both files is refused, not counted twice
    pd.DataFrame(more + _rows("mpc", "iso:C@20", [4], 0.7, 1.0)).to_csv(b, index=False)
    with pytest.raises(SystemExit, match="mpc on iso:C@20 seed 4 is in two CSVs"):
        ps.tables(f"{a},{b}", None)
