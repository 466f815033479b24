"""`suspensionlab reproduce --quick`: the report, its files, its schema, its determinism."""

import base64
import json
import re

import jsonschema
import numpy as np
import pytest

from suspensionlab import report as report_mod
from suspensionlab.claims import evaluate_claims
from suspensionlab.experiments import SWEEP_AMPLITUDE
from suspensionlab.params import Params
from suspensionlab.report import SCHEMA_PATH, write_report
from suspensionlab.simulate import simulate

FIGS = [5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17]


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep") / "report"
    doc = write_report(out, quick=True)
    return out, doc


def test_every_file_exists(quick_report):
    out, _ = quick_report
    for n in FIGS:
        for ext in ("png", "svg"):
            f = out / "figures" / f"figure{n:02d}.{ext}"
            assert f.is_file() and f.stat().st_size > 1000, f
    for f in ("report.md", "report.html", "metrics.json", "errata.md"):
        assert (out / f).is_file(), f
    runs = sorted(p.name for p in (out / "runs").glob("*.parquet"))
    assert len(runs) == 12
    import pandas as pd

    df = pd.read_parquet(out / "runs" / "nac_case2.parquet")
    assert {"t", "xs", "ST", "F_Dt", "u", "z4", "beta_hat"} <= set(df.columns)


def test_html_is_self_contained(quick_report):
    out, _ = quick_report
    html = (out / "report.html").read_text()
    srcs = re.findall(r'<img [^>]*src="([^"]+)"', html)
    assert len(srcs) == len(FIGS)
    for s in srcs:
        assert s.startswith("data:image/png;base64,")
        assert base64.b64decode(s.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    for n in FIGS:
        assert f'id="figure{n}"' in html
    assert 'id="e14"' in html  # the errata appendix, with anchors the tables link to
    for link in re.findall(r'href="errata\.md#(e\d+)"', html):
        assert f'id="{link}"' in html


def test_metrics_json_validates(quick_report):
    out, _ = quick_report
    doc = json.loads((out / "metrics.json").read_text())
    jsonschema.validate(doc, json.loads(SCHEMA_PATH.read_text()))
    assert doc["runs"]["nac/case2"]["metrics"]["liftoff_intervals"]


def test_claims_table_has_every_claim(quick_report):
    out, doc = quick_report
    ids = {c["id"] for c in doc["claims"]}
    assert {"T3-pos", "T3-vel", "C1-tire", "C1-tire-osc", "C1-comp", "C1-vs-passive", "C1-st",
            "C1-st-osc", "C2-nac-contact", "C2-annc-lift", "C2-passive-lift", "C2-comp",
            "C2-st-osc", "C3-nac", "C3-annc", "C4-nac", "C4-annc"} <= ids
    md = (out / "report.md").read_text()
    for c in doc["claims"]:
        assert f"| {c['id']} |" in md


def test_sweep_passive_matches_transfer_function(quick_report):
    """Figure 12's sweep, passive: |a_s / x_r| against the hand-derived linear transfer
    function of eqs. 1-4, to 2 %."""
    _, doc = quick_report
    prm = Params()
    ms, mu, ks, cs, kt, ct = prm.ms, prm.mu, prm.Ks, prm.Cs, prm.Kt, prm.Ct
    n = 0
    for row in doc["sweep"]:
        if row["system"] != "passive" or row["liftoff"]:
            continue
        s = 1j * row["omega"]
        # body and wheel: (ms s^2 + cs s + ks) Xs = (cs s + ks) Xu, wheel on the tire
        zs = ms * s**2 + cs * s + ks
        zu = mu * s**2 + (cs + ct) * s + ks + kt
        g = (cs * s + ks) * (ct * s + kt) / (zs * zu - (cs * s + ks) ** 2)
        expected = abs(s**2 * g) * SWEEP_AMPLITUDE
        assert row["accel_amplitude"] == pytest.approx(expected, rel=0.02), row["omega"]
        n += 1
    assert n >= 10


def test_quick_grid_keeps_every_verdict():
    """--quick uses a 2 ms output grid; no claim may change its verdict against 1 ms."""
    def verdicts(dt):
        runs = {(s, c): simulate(s, case=c, dt_out=dt) for s in ("nac", "annc", "passive")
                for c in (1, 2, 3, 4)}
        return {r["id"]: r["holds"] for r in evaluate_claims(runs)}

    assert verdicts(2e-3) == verdicts(1e-3)


def test_twice_gives_identical_metrics(quick_report, tmp_path):
    out, _ = quick_report
    out2 = tmp_path / "again"
    write_report(out2, quick=True)
    assert (out / "metrics.json").read_bytes() == (out2 / "metrics.json").read_bytes()


def test_interrupted_run_leaves_no_half_report(tmp_path, monkeypatch):
    out = tmp_path / "rep"
    out.mkdir()
    (out / "marker").write_text("previous report")

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr("suspensionlab.figures.fig_frequency", boom)
    with pytest.raises(KeyboardInterrupt):
        write_report(out, quick=True)
    assert (out / "marker").read_text() == "previous report"  # untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]  # no temporary left


def test_errata_rendering():
    html = report_mod.errata_html("# T\n\n**E1. x** y\n\n- a\n- b")
    assert '<p id="e1">' in html and "<li>a</li>" in html
    assert np.isfinite(1.0)
