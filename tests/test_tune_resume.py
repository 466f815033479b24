"""Issue 20 item 11: a resumed tuning study asks exactly the trials an uninterrupted one
asks, and the summary of a study without a feasible trial says so without naming files that
were not written."""

from __future__ import annotations

import pytest

from suspensionlab.studies.tune import study as tune
from suspensionlab.studies.tune.spec import spec_from_dict

ISO = "iso:C@20:len=20"


def _spec(trials: int, workers_note: str = "") -> object:
    return spec_from_dict({
        "study": {"name": "resume", "controller": "skyhook", "trials": trials,
                  "sampler": "nsga2", "population": 4, "seed": 3},
        "parameters": {"c_sky": {"low": 100.0, "high": 20000.0, "log": True},
                       "k_p": {"low": 300.0, "high": 10000.0, "log": True}},
        "roads": {"specs": ["case1", ISO], "seeds": [0], "t_end": {"case1": 1.0, ISO: 1.0}},
        "hardware": {"profile": "ecu", "rate_hz": 1000.0, "u_max_mA": "rated"},
    })


def _drawn(df) -> list[tuple[int, float, float]]:
    return [(int(r.number), float(r.c_sky), float(r.k_p)) for _, r in df.iterrows()]


@pytest.mark.parametrize("workers", [1, 2])
def test_a_killed_and_resumed_study_equals_an_uninterrupted_one(tmp_path, monkeypatch, workers):
    n = 11  # three generations of 4: the resume falls inside NSGA-II's second generation
    kw = {"workers": workers, "scheduler": "inprocess"}
    whole = tune.run(_spec(n), tmp_path / "whole", **kw)
    calls = {"n": 0}
    real = tune._evaluate_job

    def dies_at_the_seventh(spec_json, params):
        calls["n"] += 1
        if calls["n"] == 7:
            raise RuntimeError("killed")  # leaves the batch RUNNING, as a kill would
        return real(spec_json, params)

    monkeypatch.setattr(tune, "_evaluate_job", dies_at_the_seventh)
    with pytest.raises(tune.TuneFailed):
        tune.run(_spec(n), tmp_path / "resumed", **kw)
    monkeypatch.undo()
    resumed = tune.run(_spec(n), tmp_path / "resumed", **kw)
    assert _drawn(resumed) == _drawn(whole)
    assert list(resumed.aw_rms) == list(whole.aw_rms)


def test_raising_the_trial_count_continues_the_same_sequence(tmp_path):
    whole = tune.run(_spec(9), tmp_path / "whole", workers=1)
    tune.run(_spec(5), tmp_path / "step", workers=1)
    stepped = tune.run(_spec(9), tmp_path / "step", workers=1)
    assert _drawn(stepped) == _drawn(whole)


def test_the_summary_of_a_study_without_a_feasible_trial_says_why(tmp_path):
    from typer.testing import CliRunner

    from suspensionlab.apps.cli import app

    spec = tmp_path / "tiny.toml"  # the shipped tiny example's NAC: nothing feasible in 4
    spec.write_text(open("examples/tune_tiny.toml").read().replace("trials = 6", "trials = 4"))
    out = tmp_path / "study"
    r = CliRunner().invoke(app, ["tune", str(spec), "--out", str(out), "--workers", "1"])
    assert r.exit_code == 0, r.output
    text = " ".join(r.output.split())
    assert "0 feasible" in text and not (out / "params").exists()
    assert "params/" not in text.replace("No params/ written", "")  # never a missing folder
    assert "Nearest to feasible: trial" in text and "--export" in text
    md = (out / "summary.md").read_text()
    assert "nearest to feasible" in md and "| number | n_violated | violates |" in md
