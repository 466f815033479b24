"""Issue 20 items 6-9: the league answers the question (ratios to passive with 95 % intervals,
a ranking, the Pareto set, a verdict), flags limit breaches in every table, draws figures a
reader can use, and runs ISO roads long enough to resolve the body mode."""

from __future__ import annotations

import base64
import inspect
import math
import re
import warnings

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from suspensionlab.model.params import Params
from suspensionlab.model.valve import rated_current_mA
from suspensionlab.studies.compare import league as L
from suspensionlab.studies.compare import run as R
from suspensionlab.studies.compare.verdict import (
    ratio_table,
    record_resolution,
    verdict,
    welch_segment,
)

RATING = rated_current_mA(Params())


def _runs(spec: dict[str, list[dict]], road="iso:C@20:len=1200", budget="rated"):
    """Rows of compare(): controller -> one dict of scores per seed."""
    rows = []
    for c, seeds in spec.items():
        for s, sc in enumerate(seeds):
            base = {"aw_rms": 1.0, "vdv": 1.0, "tire_load_rms": 0.2, "st_peak": 0.03,
                    "travel_use": 0.5, "u_peak_mA": 0.0, "pl_peak_ratio": 0.1,
                    "liftoff_time_s": 0.0}
            rows.append({"controller": c, "road": road, "seed": s, "budget": budget,
                         "t_end_s": 60.0, "status": "ok", "detail": "", **base, **sc})
    df = pd.DataFrame(rows)
    for k in L.SCORE_KEYS:
        if k not in df:
            df[k] = 0.0
    return df


# --- ratios, intervals, ranking, Pareto --------------------------------------------------------

@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(0.5, 2.0), min_size=2, max_size=6),
       st.lists(st.floats(0.1, 3.0), min_size=6, max_size=6))
def test_ratio_is_paired_per_seed_with_a_student_t_interval(base, factor):
    from scipy import stats

    n = len(base)
    df = _runs({"passive": [{"aw_rms": b} for b in base],
                "lqr": [{"aw_rms": b * f} for b, f in zip(base, factor)]})
    rt = ratio_table(df, RATING).set_index("controller")
    r = np.array(factor[:n])  # the per-seed ratios, computed independently
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        lo, hi = stats.t.interval(0.95, n - 1, loc=r.mean(), scale=stats.sem(r))
    assert rt.loc["lqr", "aw_rms_ratio"] == pytest.approx(r.mean(), rel=1e-12)
    if np.ptp(r) > 1e-9:
        assert rt.loc["lqr", "aw_rms_lo"] == pytest.approx(lo, rel=1e-9)
        assert rt.loc["lqr", "aw_rms_hi"] == pytest.approx(hi, rel=1e-9)
    assert rt.loc["passive", "aw_rms_ratio"] == pytest.approx(1.0)


def test_one_seed_has_no_interval():
    rt = ratio_table(_runs({"passive": [{}], "skyhook": [{"aw_rms": 0.9}]}), RATING)
    row = rt[rt.controller == "skyhook"].iloc[0]
    assert row.aw_rms_ratio == pytest.approx(0.9) and math.isnan(row.aw_rms_lo)
    md = "\n".join(L.ratio_markdown(rt, "rated", "iso:C@20:len=1200"))
    assert "| 0.9 |" in md and "[" not in md.split("\n")[2]


def test_ranking_and_pareto_set():
    df = _runs({"passive": [{}] * 2,
                "a": [{"aw_rms": 0.5, "tire_load_rms": 0.3}] * 2,      # comfort, worse holding
                "b": [{"aw_rms": 0.8, "tire_load_rms": 0.18}] * 2,     # both better: Pareto
                "c": [{"aw_rms": 0.9, "tire_load_rms": 0.25}] * 2,     # dominated by b
                "d": [{"aw_rms": 0.2, "travel_use": 1.3}] * 2})        # best, but breaches
    rt = ratio_table(df, RATING).set_index("controller")
    assert rt["rank"].to_dict() == {"a": 1, "b": 2, "c": 3, "passive": 4, "d": 5}
    assert not rt.loc["d", "admissible"] and rt.loc["d", "breach_travel"]
    assert {c for c in rt.index if rt.loc[c, "pareto"]} == {"a", "b"}
    text = verdict(ratio_table(df, RATING), RATING)
    assert "most comfortable controller within the limits is **a**" in text
    assert "0.50 x passive" in text and "1.50 x passive" in text  # tire-load cost of a
    assert "Pareto set is a, b" in text and "d (travel 1.30 x limit" in text


def test_every_breach_is_flagged_in_every_table():
    df = _runs({"passive": [{}],
                "t": [{"travel_use": 1.2}], "p": [{"pl_peak_ratio": 1.4}],
                "i": [{"u_peak_mA": 2 * RATING}], "a": [{"liftoff_time_s": 0.05}],
                "ok": [{"travel_use": 1.0, "pl_peak_ratio": 1.0, "u_peak_mA": RATING}]},
               budget="ideal")
    lg = L.league(df, RATING)
    rt = ratio_table(df, RATING)
    want = {"t": "travel 1.20 x limit", "p": "|PL| 1.40 x Ps",
            "i": f"current {2 * RATING:.3g} mA > rating", "a": "0.05 s in the air"}
    absolute = L.league_markdown(lg)
    ranked = "\n".join(L.ratio_markdown(rt, "ideal", "iso:C@20:len=1200"))
    for table in (absolute, ranked):
        rows = {ln.split("|")[2 if table is absolute else 2].strip().strip("*"): ln
                for ln in table.splitlines() if ln.startswith("| ")}
        for c, words in want.items():
            assert words.replace("|", "\\|") in rows[c], (c, rows[c])
            assert "!" in rows[c]
        assert rows["ok"].rstrip(" |").endswith("none") and "!" not in rows["ok"]


def test_no_passive_no_verdict():
    assert "no passive runs" in verdict(ratio_table(_runs({"lqr": [{}]}), RATING))


# --- item 9: long roads and their resolution ---------------------------------------------------

def test_default_iso_roads_run_60_s_over_several_seeds():
    from suspensionlab.apps import cli
    from suspensionlab.road.events import parse_road_spec

    sig = inspect.signature(cli.compare)
    roads = sig.parameters["roads"].default.default.split(",")
    assert roads == list(R.DEFAULT_ROADS)
    iso = [parse_road_spec(r) for r in roads if r.startswith("iso")]
    assert iso and all(sp.default_t_end() >= 60 for sp in iso)
    assert sig.parameters["seeds"].default.default == R.DEFAULT_SEEDS >= 3
    assert sig.parameters["gains"].default.default == "tuned"


def test_the_resolution_of_a_60_s_record():
    q = record_resolution(60.0, 1000.0)
    assert q["segment_s"] == 16 and q["df_hz"] == pytest.approx(1 / 16)
    f_b = math.sqrt(Params().Ks / Params().ms) / (2 * math.pi)
    assert q["body_bins"] == pytest.approx(f_b * 16) and q["body_bins"] > 10
    assert q["averages"] == 6  # (60001 - 16000) // 8000 + 1
    short = record_resolution(5.0, 1000.0)
    assert short["df_hz"] > 0.3 and short["body_bins"] < 4
    assert welch_segment(100, 1000.0) == 100


# --- a real league: md, html, figures ----------------------------------------------------------

@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("lg") / "league"
    df = R.compare(["passive", "skyhook", "lqr"], ["case1", "iso:C@20:len=60"], seeds=2,
                   workers=1, gains="hand")
    L.write_league(df, out)
    return out, df


def test_league_md_has_the_verdict_ratios_pareto_resolution_and_provenance(written):
    out, df = written
    md = (out / "league.md").read_text()
    for part in ("**Provenance.** suspensionlab", "## Verdict", "most comfortable controller",
                 "## What the records resolve", "## Ranking, ratios to passive",
                 "Wk r.m.s. / passive [95 %]", "Pareto", "limit breaches", "## Gains",
                 "## Absolute scores", "numpy ", "scipy ", "numba ", "control ", "extras: hinf"):
        assert part in md, part
    assert re.search(r"\| 1 \| \*\*\w+\*\* \|", md)  # a ranked, bold Pareto row
    for fig in ("relative_ideal", "comfort_vs_holding", "psd", "transmissibility"):
        assert f"](figures/{fig}.png)" in md and (out / "figures" / f"{fig}.png").is_file()


def test_league_html_is_self_contained_with_figures_embedded_and_linked(written):
    out, _ = written
    page = (out / "league.html").read_text()
    imgs = re.findall(r'<img src="([^"]+)"', page)
    assert len(imgs) >= 4 and all(s.startswith("data:image/png;base64,") for s in imgs)
    assert base64.b64decode(imgs[0].split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    assert 'href="figures/psd.png"' in page and "<table>" in page and "Verdict" in page


# --- item 8: figures ---------------------------------------------------------------------------

def _colours(fig) -> dict[str, str]:
    from matplotlib.colors import to_hex

    seen: dict[str, set] = {}
    for ax in fig.axes:
        for h in ax.get_lines():
            if not h.get_label().startswith("_"):
                seen.setdefault(h.get_label(), set()).add(to_hex(h.get_color()))
        for c in ax.containers:
            lab = c.get_label()
            if not lab.startswith("_") and len(c.patches):
                seen.setdefault(lab, set()).add(to_hex(c.patches[0].get_facecolor()))
        for t in ax.texts:
            seen.setdefault(t.get_text(), set()).add(to_hex(t.get_color()))
    return seen


def test_one_colour_per_controller_across_the_figures(written):
    import matplotlib.pyplot as plt

    from suspensionlab.figures.style import controller_colour, controller_label

    out, df = written
    lg, rt = L.league(df), ratio_table(df)
    spec = L.spectral_runs(["passive", "skyhook", "lqr"], "iso:C@20:len=60")
    figs = [L.fig_relative(lg, "ideal", rt), L.fig_relative(lg, "rated", rt),
            L.fig_psd(spec, "iso"), L.fig_transmissibility(spec, "iso"),
            L.fig_comfort_vs_holding(lg, rt)]
    from matplotlib.colors import to_hex

    for c in ("skyhook", "lqr"):
        want = to_hex(controller_colour(c))
        for fig in figs:
            got = _colours(fig).get(controller_label(c))
            assert got == {want}, (c, fig.axes[0].get_title(), got)
    for fig in figs:
        plt.close(fig)


def test_labels_are_words_with_units_and_w_is_only_watts(written):
    import matplotlib.pyplot as plt

    out, df = written
    lg, rt = L.league(df), ratio_table(df)
    spec = L.spectral_runs(["passive", "lqr"], "iso:C@20:len=60")
    for fig in (L.fig_relative(lg, "ideal", rt), L.fig_psd(spec, "iso"),
                L.fig_transmissibility(spec, "iso"), L.fig_comfort_vs_holding(lg, rt)):
        for ax in fig.axes:
            for lab in (ax.get_xlabel(), ax.get_ylabel()):
                assert not re.search(r"\b(aw_rms|tire_load_rms|st_peak|vdv|u_peak_mA)\b", lab)
                assert "/ W" not in lab and "/ W\n" not in lab, lab
        plt.close(fig)
    from suspensionlab.scoring.scores import SCORE_LABELS

    assert "/ W" not in SCORE_LABELS["tire_load_rms"]
    assert "(W)" not in SCORE_LABELS["hydraulic_power_W"]


def test_budget_labels_never_overprint():
    """The old map wrote "name (ideal)" and "name (rated)" on the same spot when both budgets
    scored alike: every label must have its own room."""
    import matplotlib.pyplot as plt

    same = {"aw_rms": 0.9, "tire_load_rms": 0.21}
    df = pd.concat([_runs({"passive": [{}], "skyhook": [same], "hybrid": [same],
                           "groundhook": [{"aw_rms": 0.901, "tire_load_rms": 0.2101}]},
                          budget=b) for b in ("ideal", "rated")], ignore_index=True)
    fig = L.fig_comfort_vs_holding(L.league(df), ratio_table(df))
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    for ax in fig.axes:
        boxes = [t.get_window_extent(r) for t in ax.texts]
        assert len(boxes) == 4
        for i in range(len(boxes)):
            for j in range(i):
                assert not boxes[i].overlaps(boxes[j]), (ax.texts[i].get_text(),
                                                         ax.texts[j].get_text())
    plt.close(fig)
