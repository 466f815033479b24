"""`suspensionlab reproduce --quick`: the report, its files, its schema, its determinism, and
report.md as a Markdown renderer (markdown-it, CommonMark with tables) reads it."""

import base64
import json
import os
import re

import jsonschema
import pytest
from test_report_render import MDI, dangling_links, tables

from suspensionlab import simulate
from suspensionlab.apps.report import SCHEMA_PATH, write_report
from suspensionlab.model.params import Params
from suspensionlab.studies.paper.claims import evaluate_claims
from suspensionlab.studies.paper.experiments import SWEEP_AMPLITUDE

FIGS = [5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17]


def _counted(out):
    """write_report with its progress lines counted against the total it announced."""
    steps, totals = [], []
    doc = write_report(out, quick=True, progress=steps.append, total=totals.append)
    assert len(totals) == 1 and totals[0] == len(steps), (totals, len(steps))
    assert sum(s.startswith("figure ") for s in steps) == 13 and "NAC on hardware" in steps
    return doc, steps


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep") / "report"
    doc, _ = _counted(out)
    return out, doc


def test_every_file_exists(quick_report):
    out, _ = quick_report
    for n in FIGS:
        for ext in ("png", "svg"):
            f = out / "figures" / f"figure{n:02d}.{ext}"
            assert f.is_file() and f.stat().st_size > 1000, f
    for f in ("report.md", "report.html", "metrics.json"):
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
    assert 'id="e14"' in html  # the errata, embedded, with the anchors the tables link to
    assert dangling_links(html) == []
    assert not re.findall(r'href="(?!#|https://)[^"]*"', html)  # nothing outside the file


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
    _, steps = _counted(out2)  # warm: nothing is compiled, and no line says so
    assert "kernels compiled (or loaded from the cache)" not in steps
    # the numbers are identical; the provenance records when each ran (issue 20 item 5)
    a, b = (json.loads((o / "metrics.json").read_text()) for o in (out, out2))
    assert a.pop("provenance")["date"] and b.pop("provenance")["date"]
    assert a == b


@pytest.mark.parametrize("where", [
    pytest.param("suspensionlab.figures.run.fig_frequency",  # in a worker, drawing a figure
                 marks=pytest.mark.skipif(  # the patch reaches a worker only by fork
                     os.environ.get("SUSPENSIONLAB_START_METHOD", "fork") != "fork",
                     reason="workers not forked")),
    "suspensionlab.apps.report.compare_readings",  # in this process, after the pool
])
def test_interrupted_run_leaves_no_half_report(tmp_path, monkeypatch, where):
    from suspensionlab.infra import outdir

    out = tmp_path / "rep"
    out.mkdir()
    (out / "report.md").write_text("previous report")
    outdir.seal(out, "reproduce")  # a previous report (the only kind reproduce replaces)

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(where, boom)
    with pytest.raises(KeyboardInterrupt):
        write_report(out, quick=True)
    assert (out / "report.md").read_text() == "previous report"  # untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]  # no temporary left


def test_report_md_tables_render(quick_report):
    """Every table of report.md is a table to markdown-it, with its columns, and a cell with
    '|' in it reads back as written."""
    out, doc = quick_report
    md = (out / "report.md").read_text()
    found = tables(md)
    # every run of '|' lines outside code fences is one table
    runs, inside, fence = 0, False, False
    for line in md.splitlines():
        fence ^= line.startswith("```")
        is_row = not fence and line.startswith("|")
        runs += is_row and not inside
        inside = is_row
    assert len(found) == runs >= 12
    for t in found:
        assert len({len(r) for r in t}) == 1, t[0]
    by_head = {tuple(t[0]): t for t in found}
    claims = by_head["id", "claim", "paper", "ours", "criterion", "verdict"]
    assert [r[0] for r in claims[1:]] == [c["id"] for c in doc["claims"]]
    assert len(by_head["parameter", "value", "unit", "label", "description", "errata"]) - 1 \
        == len(Params().table())
    cases = [t for t in found if t[0] == ["system", "quantity", "ours", "paper"]]
    assert len(cases) == 4
    assert "compensation (1 - max|xs|/max|xr|)" in {r[1] for r in cases[0]}


def test_report_links_stay_in_the_report(quick_report):
    out, _ = quick_report
    md = (out / "report.md").read_text()
    html = MDI.render(md)
    assert dangling_links(html) == []
    targets = re.findall(r'href="([^"]+)"', html)
    assert {"#e1", "#e14", "#e23", "#model", "#errata", "#claims"} <= set(targets)
    assert all(t.startswith(("#", "figures/", "https://")) for t in targets), targets
    for path in ("docs/errata.md", "docs/claims.md", "docs/model.md", "errata.md#"):
        assert path not in md, path


def test_report_wording(quick_report):
    """The report as a control engineer reads it (issue 8, item 9)."""
    out, doc = quick_report
    md = (out / "report.md").read_text()
    first = md.split("\n\n")[1]
    assert "Zero Dynamic Tire Liftoff" in first and "10.3390/machines8030038" in first
    assert "Al Aela" in first and "*Machines*" in first
    assert not re.search(r"Case (\d): Case \1", md)
    assert not re.search(r"-\d+ % below W", md)
    ratio = doc["runs"]["nac/case2"]["metrics"]["tire_load_ratio_max"]
    assert ratio > 1 and f"{ratio:.3f} ({100 * (ratio - 1):.0f} % above W)" in md
    assert "| `P_relief` | none: no relief valve |" in md
    assert "| `u_max_mA` | none: unsaturated, as in the paper |" in md
    assert "| `rbf_centers` | none: from rbf_range |" in md
    assert "| None |" not in md
    assert "Figures 1-4 are diagrams" in md
    assert "| ref. [37] | the paper's reference 37: J. Rath" in md
    assert "high-gain observer" in md
    assert "F_contact" in md and "unclipped" in md
    crit = {c["id"]: c["criterion"] for c in doc["claims"]}
    assert crit["C1-tire-osc"].startswith("direction only")
    assert "| C1-tire-osc |" in md and crit["C1-tire-osc"] in md
    nac_comp = next(c for c in doc["claims"] if c["id"] == "X-nac-comp")
    assert "Case 2 bump, Case 2 pothole" in nac_comp["claim"]
    assert len(nac_comp["ours"].split(",")) == 5


def test_errata_e1_text_matches_what_the_engine_does():
    """Errata E1 (issue 8, item 14): the printed Vt is accepted as a parameter, the passive
    suspension runs with it, and a controller run is refused before it starts with the mode
    and the step count the errata quote."""
    from suspensionlab.apps.report import packaged_doc

    e1 = " ".join(packaged_doc("errata").split('<a id="e2">')[0].split('<a id="e1">')[1].split())
    prm = Params().replace(Vt=135.4e-13)
    assert next(r for r in prm.table() if r["name"] == "Vt")["label"] == "overridden"
    assert simulate("passive", case=1, params=prm).metrics["compensation_pct"] == pytest.approx(
        simulate("passive", case=1).metrics["compensation_pct"])
    for system in ("nac", "annc"):
        with pytest.raises(ValueError) as err:
            simulate(system, case=1, params=prm)
        msg = str(err.value).replace("e+", "e")
        mode = re.search(r"fastest mode is (\S+) rad/s", msg).group(1)
        steps = re.search(r"at least (\S+) steps", msg).group(1)
        assert f"{mode} rad/s" in e1 and f"{steps} steps" in e1, (msg, e1)
        assert "max_steps = 10000000" in msg and "`max_steps` = 1e7" in e1


# --- the two tire-contact readings (errata E4) -----------------------------------------------

def test_tire_readings_section(quick_report):
    """The section, its verdict table (both columns filled for every claim, in the order of
    the Claims table), the Case 2 interval table and the computed verdict."""
    out, doc = quick_report
    md = (out / "report.md").read_text()
    html = (out / "report.html").read_text()
    assert '## <a id="tire-readings"></a>Tire contact: the two readings' in md
    assert 'id="tire-readings"' in html
    by_head = {tuple(t[0]): t for t in tables(md)}
    verdicts = by_head["id", "unilateral verdict", "linear verdict"]
    assert [r[0] for r in verdicts[1:]] == [c["id"] for c in doc["claims"]]
    for row in verdicts[1:]:
        assert row[1] in ("holds", "does not hold") and row[2] in ("holds", "does not hold"), row
    tr = doc["tire_readings"]
    for row, c in zip(verdicts[1:], tr["claims"]):
        assert row[1:] == ["holds" if c[r] else "does not hold" for r in ("unilateral", "linear")]
    case2 = next(t for h, t in by_head.items() if h[:3] == ("system", "quantity",
                                                            "paper (printed)"))
    systems = {r[0] for r in case2[1:]}
    assert {"passive", "ANNC", "NAC"} <= systems
    printed = {r[0]: r[2] for r in case2[1:]}
    assert printed["ANNC"] == "0.56-0.61, 0.68-0.72, 2.12-2.18, 2.24-2.26"
    assert printed["passive"] == "0.57-0.61" and printed["NAC"] == "0.68 (instant), 2.12-2.13"
    assert tr["better"] in ("unilateral", "linear", "tie")
    assert "**Verdict.** " + tr["verdict"] in md
    tot = tr["case2"]["totals"]["liftoff_intervals"]
    for rd in ("unilateral", "linear"):
        assert f"{tot[rd]['mismatch_s'] * 1e3:.0f} ms ({rd})" in tr["verdict"]


def test_default_reading_drives_the_headline(quick_report):
    """The Claims table, its headline count, the runs and the figures stay under the default
    (unilateral) reading; the linear runs enter only the two-readings section."""
    out, doc = quick_report
    tr = doc["tire_readings"]
    assert doc["params"]["tire_contact"]["value"] == "unilateral" == tr["default"]
    assert [c["unilateral"] for c in tr["claims"]] == [c["holds"] for c in doc["claims"]]
    assert [c["ours_unilateral"] for c in tr["claims"]] == [c["ours"] for c in doc["claims"]]
    held = sum(c["holds"] for c in doc["claims"])
    assert held == tr["held"]["unilateral"]
    md = (out / "report.md").read_text()
    assert f"{held} of {len(doc['claims'])} claims hold" in md.split("\n\n")[1]
    rows = {(r["system"], r["quantity"]): r for r in tr["case2"]["rows"]}
    for s in ("nac", "annc", "passive"):
        m = doc["runs"][f"{s}/case2"]["metrics"]
        assert rows[s, "liftoff_intervals"]["unilateral"]["intervals"] == m["liftoff_intervals"]
    annc = rows["annc", "liftoff_intervals"]
    assert annc["linear"]["intervals"] != annc["unilateral"]["intervals"]  # another plant


def test_schema_requires_tire_readings(quick_report):
    out, _ = quick_report
    doc = json.loads((out / "metrics.json").read_text())
    schema = json.loads(SCHEMA_PATH.read_text())
    jsonschema.validate(doc, schema)
    missing = {k: v for k, v in doc.items() if k != "tire_readings"}
    with pytest.raises(jsonschema.ValidationError, match="tire_readings"):
        jsonschema.validate(missing, schema)
    bad = json.loads(json.dumps(doc))
    del bad["tire_readings"]["claims"][0]["linear"]
    with pytest.raises(jsonschema.ValidationError, match="linear"):
        jsonschema.validate(bad, schema)
