"""`suspensionlab tune`: the spec, one trial's evaluation, the constraints, the Pareto set,
the study driver and its resume after SIGKILL (docs/tune.md)."""

from __future__ import annotations

import copy
import os
import signal
import sqlite3
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st

from suspensionlab.model.params import Params, load_params
from suspensionlab.model.valve import rated_current_mA
from suspensionlab.sim.results import SimulationError
from suspensionlab.studies.tune import study as tune
from suspensionlab.studies.tune.spec import SpecError, spec_from_dict

ROOT = Path(__file__).resolve().parents[1]
ISO = "iso:C@20:len=20"

#: a tiny study: 2 gains, 2 short roads at 1 kHz through the ECU loop
TINY = {
    "study": {"name": "tiny", "controller": "nac", "trials": 4, "sampler": "nsga2",
              "population": 4, "seed": 0},
    "parameters": {"c1": {"low": 1.0, "high": 400.0, "log": True},
                   "kappa_st": {"low": 0.1, "high": 20.0, "log": True}},
    "roads": {"specs": ["case1", ISO], "seeds": [0], "t_end": {"case1": 1.0, ISO: 1.0}},
    "hardware": {"profile": "ecu", "rate_hz": 1000.0, "u_max_mA": "rated"},
}

TINY_TOML = f"""
[study]
name = "tiny"
controller = "nac"
trials = {{trials}}
population = 8
seed = 0

[parameters.c1]
low = 1.0
high = 400.0
log = true

[parameters.kappa_st]
low = 0.1
high = 20.0
log = true

[roads]
specs = ["case1", "{ISO}"]
seeds = [0]
[roads.t_end]
case1 = {{t_end}}
"{ISO}" = {{t_end}}

[hardware]
profile = "ecu"
rate_hz = 1000.0
u_max_mA = "rated"
"""


def tiny(**changes) -> dict:
    d = copy.deepcopy(TINY)
    for path, value in changes.items():
        *head, last = path.split("__")
        node = d
        for k in head:
            node = node.setdefault(k, {})
        if value is _DELETE:
            node.pop(last)
        else:
            node[last] = value
    return d


_DELETE = object()


def write_spec(tmp_path: Path, trials: int = 4, t_end: float = 1.0, name="tiny.toml") -> Path:
    p = tmp_path / name
    p.write_text(TINY_TOML.format(trials=trials, t_end=t_end))
    return p


# --- the spec ----------------------------------------------------------------------------------

@pytest.mark.parametrize("changes, where", [
    ({"parameters__c1__low": 0.0}, "spec.parameters.c1.low: must be > 0 for a log range"),
    ({"parameters__c1__high": 0.5}, "spec.parameters.c1.high: must be > low"),
    ({"parameters__c1__low": -5.0, "parameters__c1__log": False},
     "spec.parameters.c1.low: not a valid c1"),
    ({"parameters__Gamma2": {"low": 1.0, "high": 2e6}}, "spec.parameters.Gamma2.high"),
    ({"parameters__c9": {"low": 1.0, "high": 2.0}}, "spec.parameters.c9: unknown parameter"),
    ({"parameters__u_max_mA": {"low": 1.0, "high": 2.0}}, "spec.parameters.u_max_mA: cannot"),
    ({"parameters__design_gains": {"low": 1.0, "high": 2.0}},
     "spec.parameters.design_gains: cannot be tuned"),
    ({"parameters__c1__step": 1.0}, "spec.parameters.c1.step: unknown key"),
    ({"parameters__c1__log": "yes"}, "spec.parameters.c1.log"),
    ({"parameters__c1__low": True}, "spec.parameters.c1.low"),
    ({"study__controller": "nac2"}, "spec.study.controller: unknown controller"),
    ({"study__sampler": "cmaes"}, "spec.study.sampler"),
    ({"study__sampler": "tpe"}, "spec.study.population: only the nsga2"),
    ({"study__trials": 0}, "spec.study.trials"),
    ({"study__trials": "4"}, "spec.study.trials"),
    ({"study__name": "a b"}, "spec.study.name"),
    ({"study__name": _DELETE}, "spec.study.name: required key missing"),
    ({"roads__specs": ["case9"]}, "spec.roads.specs[0]: road spec 'case9'"),
    ({"roads__specs": ["case1", "case1"]}, "spec.roads.specs[1]: 'case1' given twice"),
    ({"roads__seeds": [0, 0]}, "spec.roads.seeds: a seed repeats"),
    ({"roads__t_end": {"case2": 1.0}}, "spec.roads.t_end.case2: not one of roads.specs"),
    ({"roads__t_end": {"case1": 0.0}}, "spec.roads.t_end.case1: must be in [1, 600]"),
    ({"roads__t_end": {ISO: 1.5}}, "spec.roads.t_end.iso:C@20:len=20: 1.5 s runs past the end"),
    ({"roads__no_liftoff": ["case3"]}, "spec.roads.no_liftoff[0]: 'case3' is not one of"),
    ({"objectives": {"keys": ["comfort"]}}, "spec.objectives.keys[0]: unknown score"),
    ({"objectives": {"keys": ["aw_rms", "aw_rms"]}}, "spec.objectives.keys: a score repeats"),
    ({"objectives": {"roads": ["case4"]}}, "spec.objectives.roads[0]"),
    ({"constraints": {"pl": 1}}, "spec.constraints.pl"),
    ({"constraints": {"current_limit_mA": "max"}}, "spec.constraints.current_limit_mA"),
    ({"hardware__rate_hz": -1.0}, "spec.hardware.rate_hz"),
    ({"hardware__delay_samples": 1.5}, "spec.hardware.delay_samples"),
    ({"hardware__profile": "ecu-9kHz"}, "spec.hardware.profile"),
    ({"hardware__adc": 12}, "spec.hardware.adc: unknown key"),
    ({"hardware__noise": "loud"}, "spec.hardware.noise"),
    ({"extra": {}}, "spec.extra: unknown key"),
])
def test_bad_spec_names_the_field(changes, where):
    with pytest.raises(SpecError) as e:
        spec_from_dict(tiny(**changes))
    msg = str(e.value)
    assert where in msg and "\n" not in msg


def test_controller_fixed_parameter_is_refused():
    with pytest.raises(SpecError, match="spec.parameters.kappa_Rh: the controller"):
        spec_from_dict(tiny(study__controller="nac_nolanding",
                            parameters__kappa_Rh={"low": 0.1, "high": 2.0}))


def test_work_too_large_is_refused_with_its_size():
    d = tiny(study__trials=100_000, roads__specs=["case1"], roads__t_end={"case1": 600.0})
    with pytest.raises(SpecError, match=r"spec.study.trials: 100000 trials x 600 simulated"):
        spec_from_dict(d)


def test_too_many_samples_is_refused_with_its_size():
    d = tiny(study__trials=100_000, hardware={},  # Hardware(): the ideal loop at 100 kHz
             roads__t_end={"case1": 2.0, ISO: 1.0})
    with pytest.raises(SpecError, match=r"spec.study.trials: 100000 trials x 3 simulated s x "
                                        r"100000 Hz is 3e\+10 controller samples"):
        spec_from_dict(d)


_NUMERIC = [n for n, f in Params.model_fields.items() if f.annotation is float]
#: fields bound by a relation to another field (Ku_min <= Ku_max, ST_C < m2 <= 0 <= m3 < ST_E)
_RELATED = ("Ku_min", "Ku_max", "ST_C", "ST_E", "m2", "m3")


def _bounds(name: str) -> tuple[float | None, float | None]:
    lo = hi = None
    for m in Params.model_fields[name].metadata:
        for attr in ("ge", "gt"):
            if getattr(m, attr, None) is not None:
                lo = float(getattr(m, attr))
        for attr in ("le", "lt"):
            if getattr(m, attr, None) is not None:
                hi = float(getattr(m, attr))
    return lo, hi


@given(name=st.sampled_from(_NUMERIC), side=st.sampled_from(["low", "high"]),
       factor=st.sampled_from([1e-3, 1.0, 1e3]))
def test_range_outside_the_field_bounds_is_refused(name, side, factor):
    """A range end beyond the field's own bounds is refused naming that end; the other end
    (the field's default) is fine."""
    lo, hi = _bounds(name)
    default = float(Params.model_fields[name].default)
    edge = hi if side == "high" else lo
    if edge is None:
        return
    beyond = edge + (abs(edge) * factor + 1e-3) * (1 if side == "high" else -1)
    rng = {"low": default, "high": beyond} if side == "high" else {"low": beyond,
                                                                   "high": default}
    d = tiny()
    d["parameters"] = {name: rng}
    with pytest.raises(SpecError) as e:
        spec_from_dict(d)
    assert f"spec.parameters.{name}.{side}: not a valid {name}" in str(e.value)
    if name in _RELATED:
        return
    if hi is not None and default < hi:
        inside = {"low": default, "high": default + 1e-3 * (hi - default)}
    elif hi is None:
        inside = {"low": default, "high": default + 1e-3 * (abs(default) + 1.0)}
    else:
        inside = {"low": default - 1e-3 * (default - lo), "high": default}
    d["parameters"] = {name: inside}
    spec_from_dict(d)  # a range inside the bounds loads (relations aside: none here)


@given(value=st.one_of(st.booleans(), st.text(max_size=5), st.floats(allow_nan=False),
                       st.integers(max_value=0), st.integers(min_value=100_001)))
def test_bad_trials_named(value):
    with pytest.raises(SpecError, match=r"^spec\.study\.trials"):
        spec_from_dict(tiny(study__trials=value))


def test_defaults_and_runs():
    spec = spec_from_dict(tiny(roads__seeds=[3, 4]))
    assert spec.objective_keys == ["aw_rms", "tire_load_rms", "travel_use"]
    assert spec.objective_roads == [ISO]          # the ISO roads by default
    assert spec.no_liftoff_roads == ["case1"]     # the paper's Cases 1, 3, 4 given
    assert spec.runs() == [("case1", 3), (ISO, 3), (ISO, 4)]
    assert spec.constraint_names == ["current", "pl", "travel", "liftoff", "limit_cycle",
                                     "diverged"]
    full = spec_from_dict(tiny(roads__specs=["case1", "case2", "iso:C@20:len=100"],
                               roads__t_end={}))
    assert [full.t_end(r) for r in full.roads.specs] == [3.0, 3.0, 5.0]  # arena's defaults


def test_example_specs_load():
    tiny_spec = tune.load_spec(ROOT / "examples" / "tune_tiny.toml")
    assert tiny_spec.study.trials <= 10
    hw = tune.load_spec(ROOT / "examples" / "tune_hardware.toml")
    assert hw.study.controller == "nac"
    assert set(hw.parameters) == {"c1", "c2", "c3", "c4", "kappa_st", "kappa_Rh", "Gamma2",
                                  "Gamma3", "Gamma4", "sigma2", "sigma3", "sigma4", "delta0"}
    assert all(r.log for r in hw.parameters.values())
    assert hw.no_liftoff_roads == ["case1", "case3", "case4"]
    h = tune.hardware_for(hw, Params())
    assert h.rate_hz == 1000.0 and h.delay_samples == 1
    assert h.u_max_mA == pytest.approx(rated_current_mA(Params()))


def test_spec_file_errors_name_the_file(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text("[study\n")
    with pytest.raises(SpecError, match="s.toml: not valid TOML"):
        tune.load_spec(p)
    with pytest.raises(SpecError, match="tuning spec not found"):
        tune.load_spec(tmp_path / "missing.toml")


# --- one trial ---------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def spec():
    return spec_from_dict(tiny())


def test_evaluation_is_deterministic(spec):
    a = tune.evaluate(spec, {"c1": 20.0, "kappa_st": 3.0})
    b = tune.evaluate(spec, {"c1": 20.0, "kappa_st": 3.0})
    c = tune.evaluate(spec, {"c1": 60.0, "kappa_st": 3.0})
    assert a["objectives"] == b["objectives"] and a["constraints"] == b["constraints"]
    assert a["objectives"] != c["objectives"]
    assert set(a["objectives"]) == set(spec.objective_keys)
    assert set(a["constraints"]) == set(spec.constraint_names)
    assert [(r["road"], r["seed"], r["status"]) for r in a["runs"]] == [
        ("case1", 0, "ok"), (ISO, 0, "ok")]
    # the ratio objectives are the run's score over the passive car's on the same road
    iso = a["runs"][1]
    assert a["objectives"]["aw_rms"] == pytest.approx(iso["aw_rms"] / iso["aw_rms_passive"])
    assert a["feasible"] == all(v <= 0 for v in a["constraints"].values())


def _patched(monkeypatch, transform):
    """The hardware loop with its Result changed by ``transform`` (a crafted result)."""
    Hardware, real = tune._api()

    def fake(*args, **kw):
        return transform(real(*args, **kw))

    monkeypatch.setattr(tune, "_api", lambda: (Hardware, fake))


def test_current_above_the_rating_is_infeasible(spec, monkeypatch):
    rated = rated_current_mA(Params())

    def peak(factor):
        def tr(res):
            res.diagnostics["u_peak_sampled_mA"] = factor * rated
            return res
        return tr

    _patched(monkeypatch, peak(2.0))
    hot = tune.evaluate(spec, {"c1": 20.0, "kappa_st": 3.0})
    assert hot["constraints"]["current"] == pytest.approx(1.0)
    assert not hot["feasible"]
    _patched(monkeypatch, peak(0.5))
    cool = tune.evaluate(spec, {"c1": 20.0, "kappa_st": 3.0})
    assert cool["constraints"]["current"] == pytest.approx(-0.5)


def test_diverged_run_is_an_infeasible_trial(spec, monkeypatch):
    def boom(res):
        raise SimulationError("the loop sampled at 1000 Hz diverged", 0.31, {"xs": 1e9})

    _patched(monkeypatch, boom)
    r = tune.evaluate(spec, {"c1": 20.0, "kappa_st": 3.0})
    assert not r["feasible"] and r["constraints"]["diverged"] == 1.0
    assert "case1 (seed 0) diverged" in r["reason"]
    assert all(v == tune.PENALTY for v in r["objectives"].values())
    assert [x["status"] for x in r["runs"]] == ["diverged", "skipped"]


def test_constraint_values_on_crafted_runs(spec):
    ok = {"status": "ok", "u_peak_sampled_mA": 1.0, "u_cmd_peak_mA": 10.0,
          "pl_peak_ratio": 0.5, "travel_use": 0.4, "liftoff_time_s": 0.0,
          "limit_cycle": False, "lc_rms_late_mA": 0.1, "lc_threshold_mA": 1.0}
    runs = [{**ok, "road": "case1"}, {**ok, "road": ISO, "liftoff_time_s": 0.2}]
    c = tune.constraint_values(spec, runs, limit_mA=2.0)
    assert c == {"current": -0.5, "pl": -0.5, "travel": -0.6, "liftoff": 0.0,
                 "limit_cycle": 0.0, "diverged": 0.0}  # ISO liftoff is allowed
    runs[0].update(liftoff_time_s=0.03, limit_cycle=True, lc_rms_late_mA=5.0,
                   lc_cmd_rms_late_mA=80.0, travel_use=1.2, pl_peak_ratio=1.1)
    runs[1].update(lc_cmd_rms_late_mA=900.0)  # no limit cycle detected there: not counted
    c = tune.constraint_values(spec, runs, limit_mA=2.0)
    assert c["liftoff"] == pytest.approx(0.03) and c["limit_cycle"] == 80.0
    assert c["travel"] == pytest.approx(0.2) and c["pl"] == pytest.approx(0.1)
    cmd = spec_from_dict(tiny(constraints={"current_of": "commanded"}))
    assert tune.constraint_values(cmd, runs, limit_mA=2.0)["current"] == 4.0


# --- the Pareto set ----------------------------------------------------------------------------

@given(st.lists(st.tuples(st.integers(0, 5), st.integers(0, 5), st.booleans()),
                min_size=1, max_size=25))
def test_pareto_set_is_non_dominated_and_complete(rows):
    df = pd.DataFrame({"number": range(len(rows)), "state": "COMPLETE",
                       "a": [float(r[0]) for r in rows], "b": [float(r[1]) for r in rows],
                       "feasible": [r[2] for r in rows]})
    front = tune.pareto(df, ["a", "b"])
    feas = df[df.feasible]
    y = front[["a", "b"]].to_numpy()

    def dominates(p, q):
        return bool(np.all(p <= q) and np.any(p < q))

    assert front.feasible.all()
    for i in range(len(y)):
        assert not any(dominates(y[j], y[i]) for j in range(len(y)))
    kept = set(front.number)
    for _, r in feas.iterrows():  # every feasible point left out is dominated by the front
        if r.number not in kept:
            assert any(dominates(p, r[["a", "b"]].to_numpy(dtype=float)) for p in y)


# --- the study ---------------------------------------------------------------------------------

def _db(out: Path) -> list[tuple]:
    con = sqlite3.connect(out / "study.db", timeout=10)
    try:
        return con.execute("SELECT number, state FROM trials ORDER BY number").fetchall()
    finally:
        con.close()


def _params(out: Path) -> dict[int, tuple]:
    con = sqlite3.connect(out / "study.db", timeout=10)
    try:
        rows = con.execute("SELECT t.number, p.param_name, p.param_value FROM trials t JOIN "
                           "trial_params p ON p.trial_id = t.trial_id").fetchall()
    finally:
        con.close()
    out_: dict[int, dict] = {}
    for n, name, v in rows:
        out_.setdefault(n, {})[name] = v
    return {n: tuple(sorted(d.items())) for n, d in out_.items()}


def test_run_writes_outputs_and_resumes_a_running_trial(tmp_path):
    import optuna

    spec = spec_from_dict(tiny(study__trials=2))
    out = tmp_path / "study"
    df = tune.run(spec, out, workers=1)
    assert list(df.number) == [0, 1] and (df.state == "COMPLETE").all()
    # the study is reproducible: the same spec draws and scores the same trials
    again = tune.run(spec, tmp_path / "again", scheduler="inprocess")
    pd.testing.assert_frame_equal(again, df)
    # a trial a killed run left RUNNING: asked, its params drawn, never told
    st_ = optuna.load_study(study_name="tiny", storage=f"sqlite:///{out / 'study.db'}")
    orphan = st_.ask()
    p = {n: orphan.suggest_float(n, r.low, r.high, log=r.log)
         for n, r in spec.parameters.items()}
    more = spec_from_dict(tiny(study__trials=3))  # only trials may change on a resume
    df = tune.run(more, out, workers=1)
    assert list(df.number) == [0, 1, 2] and (df.state == "COMPLETE").all()
    assert {k: df.iloc[2][k] for k in p} == p  # told under its own number, same params
    assert dict(_db(out)) == {0: "COMPLETE", 1: "COMPLETE", 2: "COMPLETE"}
    # the outputs parse
    trials = pd.read_csv(out / "trials.csv")
    assert list(trials.number) == [0, 1, 2]
    assert {"feasible", "aw_rms", "c_current", "c_limit_cycle", "c1", "kappa_st"} <= set(trials)
    front = pd.read_csv(out / "pareto.csv")
    assert set(front.number) <= set(trials[trials.feasible].number)
    assert (out / "pareto.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = (out / "summary.md").read_text()
    assert "## Pareto front" in md and "## Constraints" in md
    assert "<table>" in (out / "summary.html").read_text()
    for n in front.number:
        prm = load_params(out / "params" / f"trial_{n}.toml")
        assert prm.c1 == pytest.approx(float(trials.set_index("number").c1[n]))
    # another spec in the same directory is refused, naming what differs
    with pytest.raises(SpecError, match=r"spec.study.seed differs"):
        tune.run(spec_from_dict(tiny(study__seed=1)), out, workers=1)
    # an export of any trial, and of one that does not exist
    path = tune.export(more, out, 1)
    text = path.read_text()
    assert "study 'tiny', seed 0, trial 1" in text
    assert load_params(path).kappa_st == pytest.approx(float(trials.kappa_st[1]))
    with pytest.raises(ValueError, match="no COMPLETE trial 7"):
        tune.export(more, out, 7)


def test_a_crash_stops_the_study_and_the_rerun_completes_it(tmp_path, monkeypatch):
    spec = spec_from_dict(tiny(study__trials=2))
    out = tmp_path / "study"

    def crash(spec_json, params):
        raise ZeroDivisionError("a bug in a law")

    monkeypatch.setattr(tune, "_evaluate_job", crash)
    with pytest.raises(tune.TuneFailed, match="ZeroDivisionError: a bug in a law.*rerun"):
        tune.run(spec, out, workers=1)
    assert dict(_db(out)) == {0: "RUNNING"}
    monkeypatch.undo()
    df = tune.run(spec, out, workers=1)
    assert list(df.number) == [0, 1] and (df.state == "COMPLETE").all()


def test_second_driver_on_a_study_is_refused(tmp_path):
    import fcntl

    from suspensionlab.infra.outdir import OutputDirError

    spec = spec_from_dict(tiny(study__trials=1))
    out = tune.outdir.claim(tmp_path / "s", "tune")
    tune.outdir.record(out, ["study.lock"])
    fd = os.open(out / "study.lock", os.O_RDWR | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        with pytest.raises(OutputDirError, match="another `suspensionlab tune` is running"):
            tune.run(spec, out, workers=1)
    finally:
        os.close(fd)


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "suspensionlab", "tune", *args]


def test_resume_after_sigkill(tmp_path):
    """Kill the CLI once >= 2 trials are COMPLETE; the rerun ends with exactly `trials`
    COMPLETE trials, unique numbers, distinct parameters, nothing RUNNING."""
    trials = 6
    spec_path = write_spec(tmp_path, trials=trials, t_end=1.0)
    out = tmp_path / "study"
    proc = subprocess.Popen(_cli(str(spec_path), "--out", str(out), "--workers", "2"),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    at_kill = []
    try:
        while proc.poll() is None:
            try:
                rows = _db(out) if (out / "study.db").exists() else []
            except sqlite3.OperationalError:  # the schema is being created
                rows = []
            if sum(s == "COMPLETE" for _, s in rows) >= 2:
                os.kill(proc.pid, signal.SIGKILL)
                at_kill = rows
                break
            time.sleep(0.02)
        proc.wait(60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read().decode()[-500:]
    done_at_kill = sum(s == "COMPLETE" for _, s in at_kill)
    assert 2 <= done_at_kill < trials
    params_at_kill = _params(out)
    r = subprocess.run(_cli(str(spec_path), "--out", str(out), "--workers", "2"),
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    rows = _db(out)
    numbers = [n for n, _ in rows]
    assert len(numbers) == len(set(numbers)) == trials
    assert [s for _, s in rows] == ["COMPLETE"] * trials  # nothing RUNNING, nothing lost
    params = _params(out)
    # all of the first generation (population 8): random draws, distinct unless a resumed
    # run replayed its first draws or evaluated a trial twice under two numbers
    assert len(set(params.values())) == trials
    for n, p in params_at_kill.items():  # a trial killed mid-evaluation kept its params
        assert params[n] == p
    df = pd.read_csv(out / "trials.csv")
    assert sorted(df.number) == list(range(trials)) and (df.state == "COMPLETE").all()


def invoke(*args: str):
    from typer.testing import CliRunner

    from suspensionlab.apps.cli import app

    return CliRunner().invoke(app, list(args))


def test_cli_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(TINY_TOML.format(trials=4, t_end=1.0).replace("low = 1.0", "low = 0.0"))
    r = invoke("tune", str(bad), "--out", str(tmp_path / "new"))
    assert r.exit_code == 2
    assert r.stderr.strip().count("\n") == 0
    assert "spec.parameters.c1.low: must be > 0 for a log range" in r.stderr
    assert not (tmp_path / "new").exists()  # refused before anything is created
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "mine.txt").write_text("keep")
    r = invoke("tune", str(write_spec(tmp_path)), "--out", str(foreign))
    assert r.exit_code == 2 and "is not a suspensionlab tune output" in r.stderr
    assert sorted(os.listdir(foreign)) == ["mine.txt"]
    r = invoke("tune", str(write_spec(tmp_path)), "--out", str(tmp_path / "none"),
               "--export", "0")
    assert r.exit_code == 2 and "holds no study" in r.stderr
    r = invoke("tune", str(write_spec(tmp_path)), "--out", str(tmp_path / "w"),
               "--workers", "0")
    assert r.exit_code == 2 and "--workers must be >= 1" in r.stderr


def test_cli_run_and_export(tmp_path):
    spec_path = write_spec(tmp_path, trials=2)
    out = tmp_path / "study"
    r = invoke("tune", str(spec_path), "--out", str(out), "--workers", "1")
    assert r.exit_code == 0, r.stderr
    assert "suspensionlab tune tiny: 2 trials" in r.stdout
    r = invoke("tune", str(spec_path), "--out", str(out), "--export", "1")
    assert r.exit_code == 0, r.stderr
    doc = tomllib.loads((out / "params" / "trial_1.toml").read_text())
    assert set(doc) == {"c1", "kappa_st"}
    r = invoke("run", "--case", "1", "--params", str(out / "params" / "trial_1.toml"),
               "--json")
    assert r.exit_code == 0, r.stderr
    r = invoke("tune", str(spec_path), "--out", str(out), "--export", "5")
    assert r.exit_code == 2 and "no COMPLETE trial 5" in r.stderr
