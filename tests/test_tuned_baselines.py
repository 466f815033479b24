"""Issue 20 item 10: every baseline tuned with the NAC's tuner, roads and constraints, shipped
as presets with provenance; the league runs each at its tuned gains by default and says so;
the hand-picked gains stay available."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from suspensionlab import presets, simulate
from suspensionlab.model.params import Params
from suspensionlab.scoring.scores import scores
from suspensionlab.studies.compare import league as L
from suspensionlab.studies.compare import run as R
from suspensionlab.studies.compare.verdict import ratio_table
from suspensionlab.studies.tune.spec import SpecError, load_spec

ROOT = Path(__file__).resolve().parents[1]
NAC_SPEC = ROOT / "scripts" / "hardware" / "nac_1kHz.toml"
SPECS = sorted((ROOT / "scripts" / "baselines").glob("*.toml"))


def test_a_spec_for_every_baseline_and_budget():
    names = {p.stem for p in SPECS}
    assert names == {f"{c}_{b}" for c in ("skyhook", "groundhook", "hybrid", "lqr", "hinf")
                     for b in ("ideal", "rated")}


@pytest.mark.parametrize("path", SPECS, ids=lambda p: p.stem)
def test_baseline_specs_use_the_nac_studys_roads_loop_and_constraints(path):
    controller, budget = path.stem.rsplit("_", 1)
    if controller == "hinf" and importlib.util.find_spec("slycot") is None:
        with pytest.raises(SpecError, match="slycot"):  # refused up front without the extra
            load_spec(path)
        pytest.skip("hinf needs the optional extra suspensionlab[hinf] (slycot)")
    nac, spec = load_spec(NAC_SPEC), load_spec(path)
    assert spec.study.controller == controller and spec.study.sampler == nac.study.sampler
    assert spec.roads == nac.roads and spec.objectives == nac.objectives
    assert spec.hardware["profile"] == nac.hardware["profile"] == "ecu"
    assert spec.hardware["rate_hz"] == nac.hardware["rate_hz"]
    want = nac.constraints.model_copy(update={"current": False} if budget == "ideal" else {})
    assert spec.constraints == want
    assert spec.hardware["u_max_mA"] == ("rated" if budget == "rated" else "none")
    assert 1 <= len(spec.parameters) <= 4


TUNED = sorted({p for p in R.TUNED_PRESETS.values() if p in presets.names()})


def test_the_default_leagues_baselines_have_tuned_presets():
    for c in ("skyhook", "groundhook", "hybrid", "lqr"):
        for b in ("ideal", "rated"):
            assert R.tuned_preset(c, b) == f"{c}-{b}"
    assert R.tuned_preset("lqr", "rated") == "lqr-rated"  # 600 trials: better than lqr-1kHz
    assert R.tuned_preset("nac", "rated") == "hardware-1kHz"
    assert R.tuned_preset("annc", "rated") is None  # no study: hand-picked


@pytest.mark.parametrize("name", [n for n in TUNED if n != "hardware-1kHz"])
def test_each_tuned_preset_is_a_trial_of_its_study_with_provenance(name):
    if name.startswith("hinf"):  # its spec needs slycot to load (.ci/run's hinf pass runs it)
        pytest.importorskip("slycot")
    doc = presets.provenance(name)
    for key in ("spec", "spec_text", "seed", "study", "trial", "objectives", "constraints",
                "trials_complete", "sessions", "commit", "date"):
        assert key in doc, key
    spec = load_spec(ROOT / doc["spec"])
    assert (ROOT / doc["spec"]).read_text() == doc["spec_text"]
    prm = presets.load(name)
    for k, r in spec.parameters.items():  # exactly the tuned gains, inside their ranges
        assert r.low <= getattr(prm, k) <= r.high
    gains = R.preset_gains(name)
    assert set(gains) == set(spec.parameters)
    assert doc["sessions"] and all({"commit", "date", "python", "dependencies", "extras"}
                                   <= set(s) for s in doc["sessions"])
    assert doc["trials_complete"] >= 80


def test_tuned_is_the_default_and_hand_stays_available():
    jobs = R.plan(["skyhook", "annc"], ["case1"], budgets="rated", gains="tuned")
    assert {j.controller: j.preset for j in jobs} == {"skyhook": "skyhook-rated", "annc": None}
    assert all(j.preset is None for j in R.plan(["skyhook"], ["case1"], gains="hand"))
    with pytest.raises(ValueError, match="gains must be one of tuned, hand"):
        R.plan(["skyhook"], ["case1"], gains="best")


def test_a_tuned_run_uses_the_presets_gains_over_the_league_params():
    job = R.Job("skyhook", "case1", 0, "ideal", 1.0, preset="skyhook-rated")
    row = R.run_job(job, Params())
    ref = simulate("skyhook", case=1, t_end=1.0, dt_out=1e-3,
                   params=Params().replace(**R.preset_gains("skyhook-rated"), u_max_mA=None))
    hand = R.run_job(R.Job("skyhook", "case1", 0, "ideal", 1.0), Params())
    assert row["gains"] == "skyhook-rated" and hand["gains"] == "hand"
    assert row["aw_rms"] == pytest.approx(scores(ref)["aw_rms"], rel=1e-12)
    assert row["aw_rms"] != pytest.approx(hand["aw_rms"], rel=1e-3)


def test_the_league_says_which_gains_each_controller_ran_at():
    df = R.compare(["passive", "skyhook", "annc"], ["case1"], budgets="rated", workers=1,
                   gains="tuned", t_end=1.0)
    assert list(df.gains) == ["hand", "skyhook-rated", "hand"]
    md = L.league_document(df, L.league(df), ratio_table(df), {})
    assert "## Gains" in md and "**tuned gains**" in md
    assert "| skyhook | - | `skyhook-rated` |" in md and "| annc | - | hand-picked |" in md
    assert "--gains hand" in md
    doc = json.loads(json.dumps(presets.provenance("skyhook-rated")))
    assert doc["spec"] == "scripts/baselines/skyhook_rated.toml"


def test_the_default_ecu_league_is_the_controllers_with_tuned_gains():
    """In the ECU loop the command line's default league leaves out the controllers with no
    gains tuned for it (at their continuous-loop gains lk and annc limit-cycle at amperes),
    and says so; the continuous loop keeps the whole default league."""
    assert R.default_controllers(None) == R.DEFAULT_CONTROLLERS
    ecu = R.default_controllers(R.TUNED_LOOP)
    assert ecu == ("passive", "skyhook", "groundhook", "hybrid", "lqr", "nac")
    assert all(R.tuned_preset(c, b) for c in ecu[1:] for b in R.BUDGETS)
