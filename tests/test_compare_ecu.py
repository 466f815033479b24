"""The league in the ECU loop (issue 20 item 10, "Fair baselines"): each tuned preset judged
in the loop it was tuned in (the 1 kHz ECU), every budget mapped onto the ECU as the tuning
specs map theirs, and a preset run outside its loop named, in the Gains table and on stderr."""

from __future__ import annotations

import importlib.util
import math
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from suspensionlab import compare, simulate
from suspensionlab.apps.cli import app
from suspensionlab.hardware import PROFILES, Hardware
from suspensionlab.model.params import Params
from suspensionlab.model.valve import rated_current_mA
from suspensionlab.road.events import parse_road_spec
from suspensionlab.scoring.scores import SCORE_KEYS, scores
from suspensionlab.sim.sampled import simulate_sampled
from suspensionlab.sim.systems import SYSTEMS
from suspensionlab.studies.compare import league as L
from suspensionlab.studies.compare import run as R
from suspensionlab.studies.compare.verdict import ratio_table, verdict
from suspensionlab.studies.tune.spec import hardware_for, load_spec

ROOT = Path(__file__).resolve().parents[1]


def _lines(text: str) -> list[str]:
    return [ln for ln in text.splitlines() if ln.strip()]


def _tuned(name: str, budget: str, prm: Params | None = None) -> Params:
    prm = (prm or Params()).replace(**R.preset_gains(name))
    return prm.replace(u_max_mA=rated_current_mA(prm) if budget == "rated" else None)


@pytest.mark.parametrize("budget", ["ideal", "rated"])
def test_each_budget_is_the_ecu_of_the_tuning_specs(budget):
    """rated: the valve's rated current and the 12-bit DAC; ideal: no limit, no DAC; made by
    the function that makes a spec's loop, so the league's ECU is the tuner's, field by field."""
    prm = _tuned(f"skyhook-{budget}", budget)
    hw = R.league_hardware("ecu-1kHz", budget, prm)
    spec = load_spec(ROOT / "scripts" / "baselines" / f"skyhook_{budget}.toml")
    assert hw == hardware_for(spec, prm)
    assert (hw.u_max_mA, hw.dac_bits) == ((rated_current_mA(prm), 12) if budget == "rated"
                                          else (None, None))
    assert (hw.rate_hz, hw.delay_samples, hw.adc_bits, hw.estimator) == (1000.0, 1, 12,
                                                                        "kalman")
    assert R.league_hardware(None, budget, prm) is None  # the continuous loop
    assert R.league_hardware("ideal", budget, prm) is None


@pytest.mark.parametrize("controller,road,seed,budget", [
    ("lqr", "case1", 0, "rated"),
    ("skyhook", "iso:C@20:len=30", 2, "ideal"),  # the road's seed seeds the sensor noise
])
def test_an_ecu_row_is_simulate_sampled_in_that_hardware(controller, road, seed, budget):
    preset = R.tuned_preset(controller, budget)
    job = R.Job(controller, road, seed, budget, 1.2, preset=preset, hardware="ecu-1kHz")
    row = R.run_job(job, Params())
    assert row["status"] == "ok" and row["loop"] == "ecu-1kHz"
    assert row["gains"] == (preset or "hand")
    prm = _tuned(preset, budget) if preset else Params().replace(
        u_max_mA=rated_current_mA(Params()) if budget == "rated" else None)
    hw = Hardware.ecu(1000.0, params=prm, **({} if budget == "rated" else
                                             {"u_max_mA": None, "dac_bits": None}))
    with warnings.catch_warnings():  # a limit cycle is the scores' business here
        warnings.simplefilter("ignore", RuntimeWarning)
        res = simulate_sampled(controller, road=parse_road_spec(road).build(seed), t_end=1.2,
                               params=prm, hardware=hw, seed=seed)
    ref = scores(res)
    for k in SCORE_KEYS:
        if math.isnan(ref[k]):
            assert math.isnan(row[k]), k
        else:
            assert row[k] == pytest.approx(ref[k], rel=1e-12, abs=1e-12), k
    # another noise seed is another run: the seed is used, not ignored
    other = R.run_job(R.Job(controller, road, seed + 1, budget, 1.2, preset=preset,
                            hardware="ecu-1kHz"), Params())
    assert other["aw_rms"] != row["aw_rms"]
    # and the continuous loop is another loop
    cont = R.run_job(R.Job(controller, road, seed, budget, 1.2, preset=preset), Params())
    assert cont["loop"] == "continuous" and cont["aw_rms"] != pytest.approx(row["aw_rms"],
                                                                            rel=1e-6)


def test_passive_in_the_ecu_league_is_the_tuners_passive_reference():
    """Passive samples nothing: its row is the continuous run the tuner divides by."""
    row = R.run_job(R.Job("passive", "case2", 0, "rated", 1.0, hardware="ecu-1kHz"))
    ref = scores(simulate("passive", case=2, t_end=1.0, dt_out=1e-3,
                          params=Params().replace(u_max_mA=rated_current_mA(Params()))))
    assert row["loop"] == "ecu-1kHz" and row["aw_rms"] == ref["aw_rms"]


def test_the_cli_default_league_runs_the_tuned_presets_in_the_ecu_loop(tmp_path):
    r = CliRunner().invoke(app, ["compare", "--controllers", "passive,skyhook", "--roads",
                                 "case1", "--budgets", "rated", "--workers", "1", "--out",
                                 str(tmp_path / "lg")])
    assert r.exit_code == 0, r.output
    assert "warning" not in r.stderr  # every preset is judged at home
    runs = pd.read_csv(tmp_path / "lg" / "runs.csv")
    assert list(runs.loop) == ["ecu-1kHz", "ecu-1kHz"]
    assert list(runs.gains) == ["hand", "skyhook-rated"]
    md = (tmp_path / "lg" / "league.md").read_text()
    assert "in the 1 kHz ECU loop: one sample of delay, sensor noise, Kalman estimator" in md
    assert "### Budget: rated, in the 1 kHz ECU loop" in md
    assert "Not in the loop" not in md
    # the same run in Python, by compare(hardware=): the same numbers
    df = compare(["passive", "skyhook"], ["case1"], budgets="rated", workers=1,
                 gains="tuned", hardware="ecu-1kHz")
    assert np.allclose(df.aw_rms, runs.aw_rms, rtol=1e-12)


def test_the_cli_default_ecu_league_leaves_out_the_untuned_and_says_so(tmp_path):
    r = CliRunner().invoke(app, ["compare", "--roads", "case1", "--budgets", "rated",
                                 "--workers", "2", "--out", str(tmp_path / "lg")])
    assert r.exit_code == 0, r.output
    assert "note: lk, annc left out of the default league in the 1 kHz ECU loop" in r.stderr
    runs = pd.read_csv(tmp_path / "lg" / "runs.csv")
    assert sorted(runs.controller) == sorted(["passive", "skyhook", "groundhook", "hybrid",
                                              "lqr", "nac"])
    assert (runs.status == "ok").all(), runs[["controller", "status", "detail"]]
    assert set(runs.gains) == {"hand", "skyhook-rated", "groundhook-rated", "hybrid-rated",
                               "lqr-rated", "hardware-1kHz"}


def test_a_preset_run_outside_its_loop_is_named_and_warned(tmp_path):
    r = CliRunner().invoke(app, ["compare", "--controllers", "passive,skyhook", "--roads",
                                 "case1", "--budgets", "rated", "--workers", "1",
                                 "--hardware", "ideal", "--out", str(tmp_path / "lg")])
    assert r.exit_code == 0, r.output
    warn = [ln for ln in _lines(r.stderr) if ln.startswith("warning:")]
    assert len(warn) == 1
    assert "skyhook-rated" in warn[0] and "ecu-1kHz" in warn[0] and "continuous" in warn[0]
    md = (tmp_path / "lg" / "league.md").read_text()
    gains = md[md.index("## Gains"):md.index("## Ranking")]
    assert sum("**Not in the loop they were tuned in:**" in ln
               for ln in gains.splitlines()) == 1
    assert "skyhook-rated" in gains and "ecu-1kHz" in gains
    assert "in the continuous loop" in md and "1 kHz ECU loop: one sample" not in md.split(
        "## Gains")[0]
    # another ECU is another loop too; at home, nothing to say
    assert "ecu-1kHz" in R.mismatch_line(R.plan(["skyhook"], ["case1"], budgets="rated",
                                                gains="tuned", hardware="ecu-2kHz"))
    assert R.mismatch_line(R.plan(["skyhook", "nac", "lqr"], ["case1"], gains="tuned",
                                  hardware="ecu-1kHz")) == ""
    assert R.mismatch_line(R.plan(["skyhook"], ["case1"], gains="hand",
                                  hardware="ecu-2kHz")) == ""  # no preset, no claim


def test_an_unknown_loop_is_refused_in_one_line_naming_the_choices():
    r = CliRunner().invoke(app, ["compare", "--controllers", "passive", "--roads", "case1",
                                 "--hardware", "ecu-3kHz"])
    assert r.exit_code == 2 and len(_lines(r.stderr)) == 1
    assert "--hardware" in r.stderr and "ecu-3kHz" in r.stderr
    assert all(p in r.stderr for p in PROFILES)
    with pytest.raises(ValueError, match="hardware must be one of ideal, ecu-500Hz"):
        compare(["passive"], ["case1"], hardware="1kHz", workers=1)
    with pytest.raises(ValueError, match="hardware must be one of"):
        R.plan(["passive"], ["case1"], hardware=1000)
    full = CliRunner().invoke(app, ["compare", "--vehicle", "full", "--controllers", "passive",
                                    "--roads", "case1", "--hardware", "ecu-1kHz"])
    assert full.exit_code == 2 and "--hardware" in full.stderr and "quarter car" in full.stderr
    with pytest.raises(ValueError, match="quarter car"):
        R.plan(["passive"], ["case1"], vehicle="full", hardware="ecu-1kHz")


def test_the_pythons_defaults_stay_hand_gains_in_the_continuous_loop():
    jobs = R.plan(["skyhook"], ["case1"])
    assert all(j.preset is None and j.hardware is None for j in jobs)
    assert R.plan(["skyhook"], ["case1"], hardware="IDEAL") == jobs  # ideal: continuous
    # Job keeps its positional fields; hardware is last, with a default
    assert R.Job("nac", "case1", 0, "rated", 1.0, "quarter", None, "ecu-1kHz").hardware == \
        "ecu-1kHz"
    assert R.Job("nac", "case1", 0, "rated", 1.0).hardware is None


def test_every_system_runs_in_the_ecu_loop_or_says_why():
    """No silent NaN: a row is ok with finite comfort scores, or diverged / refused with a
    reason."""
    # hinf needs slycot (GPL, optional): without it, compare refuses it up front
    # (tests/test_integrity.py); .ci/run runs this test again with the extra installed
    systems = sorted(s for s in SYSTEMS if s != "hinf" or importlib.util.find_spec("slycot"))
    df = compare(systems, ["case1"], budgets="rated", t_end=0.2, workers=1,
                 hardware="ecu-1kHz")
    assert len(df) == len(systems) and set(df.loop) == {"ecu-1kHz"}
    for _, r in df.iterrows():
        if r.status == "ok":
            assert np.isfinite(r.aw_rms) and np.isfinite(r.tire_load_rms), r.controller
        else:
            assert r.status in ("diverged", "refused") and len(str(r.detail)) > 10, \
                r.controller


def test_the_verdict_names_the_loop_beside_the_budget():
    df = compare(["passive", "skyhook"], ["case1"], budgets="rated", t_end=1.0, workers=1,
                 hardware="ecu-1kHz", gains="tuned")
    text = verdict(ratio_table(df))
    assert ("**Rated budget** (the valve current limited to its rating (3.73 mA), in the "
            "1 kHz ECU loop: one sample of delay, sensor noise, Kalman estimator)") in text
    cont = compare(["passive", "skyhook"], ["case1"], budgets="rated", t_end=1.0, workers=1)
    assert "3.73 mA), in the continuous loop)" in verdict(ratio_table(cont))
    md = L.league_document(cont, L.league(cont), ratio_table(cont), {})
    assert "**Loop.** Every run is in the continuous loop" in md
    assert "## Budget: rated, in the continuous loop" in md


@pytest.mark.parametrize("name", ["hardware-1kHz", "lqr-1kHz", "skyhook-rated",
                                  "nac-robust-1kHz"])
def test_each_preset_knows_its_loop(name):
    want = "ecu-1kHz-predictor" if name == "nac-robust-1kHz" else "ecu-1kHz"
    assert R.preset_loop(name) == want
    assert R.loop_words(want).startswith("the 1 kHz ECU loop: one sample of delay")
