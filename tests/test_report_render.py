"""The report as a reader gets it, without running the experiments: its Markdown checked by a
real renderer (markdown-it, CommonMark with tables), its links, the documents it embeds (also
from a regular, non-editable install), the figures' legends and the CLI summary's width."""

import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from markdown_it import MarkdownIt

from suspensionlab.apps import report as R
from suspensionlab.figures import run as F
from suspensionlab.model.params import Params
from suspensionlab.road import case as road_case
from suspensionlab.sim.results import Result, SolverStats

ROOT = Path(__file__).resolve().parents[1]
MDI = MarkdownIt("commonmark").enable("table")


def tables(md: str) -> list[list[list[str]]]:
    """Every table markdown-it finds: rows (header first) of cell texts."""
    out, rows, row, cell = [], None, None, None
    for tok in MDI.parse(md):
        if tok.type == "table_open":
            rows = []
        elif tok.type == "tr_open":
            row = []
        elif tok.type in ("th_open", "td_open"):
            cell = ""
        elif tok.type == "inline" and cell is not None:
            cell = "".join(c.content for c in tok.children if c.type in ("text", "code_inline"))
        elif tok.type in ("th_close", "td_close"):
            row.append(cell)
            cell = None
        elif tok.type == "tr_close":
            rows.append(row)
        elif tok.type == "table_close":
            out.append(rows)
    return out


def dangling_links(html: str) -> list[str]:
    ids = re.findall(r'\bid="([^"]+)"', html)
    assert len(ids) == len(set(ids)), "duplicate ids"
    return [h for h in re.findall(r'href="#([^"]*)"', html) if h not in ids]


def docs() -> dict[str, str]:
    return {name: R.packaged_doc(name) for name, _, _ in R.EMBEDDED_DOCS}


def reference_doc() -> R.Doc:
    d = R.Doc()
    R.add_reference_sections(d, docs())
    return d


# --- tables ---------------------------------------------------------------------------------

def test_table_rows_are_one_block_and_pipes_escaped():
    d = R.Doc()
    d.p("before")
    d.table(["system", "quantity", "ours"],
            [["NAC", "compensation (1 - max|xs|/max|xr|)", "83.2 %"],
             ["ANNC", "peak |F_Dt| / W", "0.494"]])
    d.p("after")
    md = d.markdown()
    assert "|\n\n|" not in md  # a blank line between rows ends a table
    (t,) = tables(md)
    assert t == [["system", "quantity", "ours"],
                 ["NAC", "compensation (1 - max|xs|/max|xr|)", "83.2 %"],
                 ["ANNC", "peak |F_Dt| / W", "0.494"]]


@given(st.lists(st.lists(st.text(alphabet="abcXYZ019 |/-%().,=+:;", max_size=12),
                         min_size=3, max_size=3), min_size=1, max_size=5))
def test_any_cell_text_round_trips(rows):
    d = R.Doc()
    d.table(["a", "b|c", "d"], rows)
    (t,) = tables(d.markdown())
    assert t[0] == ["a", "b|c", "d"]
    assert t[1:] == [[" ".join(c.split()) for c in r] for r in rows]


def test_headings_carry_their_anchor_in_both_renderings(tmp_path):
    d = R.Doc()
    d.h(2, "Claims", "claims")
    d.p("see [the claims](#claims)")
    assert dangling_links(MDI.render(d.markdown())) == []
    assert dangling_links(d.html(tmp_path, "t")) == []
    d.p("and [nothing](#nowhere)")
    assert dangling_links(d.html(tmp_path, "t")) == ["nowhere"]


def test_contents_list_every_section_and_its_links_resolve(tmp_path):
    """The table of contents (issue 20, item 15) names every anchored level-2 section, those
    added after it and the embedded documents' included, in order, in both renderings."""
    d = R.Doc()
    d.h(1, "Report")
    d.toc()
    d.h(2, "Figures", "figures")
    d.h(3, "Figure 5", "figure5")
    d.h(2, "Claims", "claims")
    R.add_reference_sections(d, {n: R.packaged_doc(n) for n in ("model", "errata", "claims")})
    md = d.markdown()
    contents = md.split("**Contents**", 1)[1].split("\n\n", 2)[1]
    links = re.findall(r"^- \[[^]]+\]\(#([^)]+)\)$", contents, flags=re.M)
    assert links[:2] == ["figures", "claims"] and "figure5" not in links
    assert {"model", "errata", "claims-doc"} <= set(links)
    assert len(links) == len(contents.strip().splitlines())
    for html in (MDI.render(md), d.html(tmp_path, "t")):
        assert dangling_links(html) == []
    assert d.html(tmp_path, "t").count('<li><a href="#') == len(links)


# --- the embedded documents -----------------------------------------------------------------

def test_every_errata_entry_has_its_anchor():
    md = R.packaged_doc("errata")
    heads = re.findall(r"^### (.*)$", md, flags=re.M)
    ids = [re.match(r'<a id="(e\d+)"></a>E(\d+)\. ', h) for h in heads]
    assert all(ids), [h for h, m in zip(heads, ids) if not m]
    assert [m.group(1) for m in ids] == [f"e{m.group(2)}" for m in ids]
    assert [int(m.group(2)) for m in ids] == list(range(1, len(ids) + 1))
    assert [e for e, _ in R.errata_entries(md)] == [f"E{i}" for i in range(1, len(ids) + 1)]


def test_reference_sections_links_stay_inside_the_report(tmp_path):
    """Model, errata and claims embedded: every #link resolves in report.md (rendered by
    markdown-it) and in report.html, and none points at a .md file an installed user lacks."""
    d = reference_doc()
    for html in (MDI.render(d.markdown()), d.html(tmp_path, "t")):
        assert dangling_links(html) == []
        assert not [h for h in re.findall(r'href="([^"#]+)', html) if not h.startswith("http")]
        ids = set(re.findall(r'\bid="([^"]+)"', html))
        assert {f"e{i}" for i in range(1, 27)} <= ids
        assert {f"model-{i}" for i in range(1, 8)} | {"model", "errata", "claims-doc",
                                                        "evidence-labels"} <= ids
        assert {e.lower() for e in R.ERRATA_LINKS.values()} <= ids  # Table 2's links
    # the documents' own tables render as tables
    assert len(tables(d.markdown())) >= 3


def test_claims_doc_results_copy_is_left_out():
    title, body = R.embed_doc(R.packaged_doc("claims"), ("Results",))
    assert "Results (full" not in body and "claims-case2" in body
    assert title.startswith("The paper's claims")


def test_docs_name_the_paper_and_never_cite_model_md():
    for name in ("model", "errata", "claims"):
        text = R.packaged_doc(name)
        assert "10.3390/machines8030038" in text, name
        assert "Zero Dynamic Tire Liftoff" in text, name
    for path in [*ROOT.glob("docs/*.md"), *ROOT.glob("src/suspensionlab/**/*.py")]:
        text = path.read_text()
        assert "MODEL.md" not in text and "shared/" not in text, path


def test_model_sections_cited_by_the_code_exist():
    model = R.packaged_doc("model")
    numbers = set(re.findall(r'^## <a id="model-(\d)"></a>(\d)\. ', model, flags=re.M))
    assert {(str(i), str(i)) for i in range(1, 8)} == numbers
    assert '<a id="evidence-labels"></a>Evidence labels' in model
    cited = set()
    for path in ROOT.glob("src/suspensionlab/**/*.py"):
        cited |= {int(n) for n in re.findall(r"docs/model\.md,? s(?:ection|\.) (\d)",
                                             path.read_text())}
        cited |= {int(n) for m in re.findall(r"docs/model\.md sections? ([\d, and-]+)",
                                             path.read_text())
                  for n in re.findall(r"\d", m)}
    assert cited and cited <= set(range(1, 8))


def test_errata_e1_says_what_the_printed_vt_does():
    e1 = R.packaged_doc("errata").split('<a id="e2">')[0].split('<a id="e1">')[1]
    assert "stays selectable" not in e1
    for words in ("accepted", "refused before it starts", "1.47e11 steps", "max_steps",
                  "passive suspension does not use Vt"):
        assert words in " ".join(e1.split()), words


def test_packaged_doc_missing_is_a_clear_error(monkeypatch, tmp_path):
    from importlib import resources

    monkeypatch.setattr(resources, "files", lambda pkg: tmp_path)
    monkeypatch.setattr(R, "__file__", str(tmp_path / "a" / "b" / "c" / "report.py"))
    with pytest.raises(FileNotFoundError, match="errata.md is missing.*reinstall"):
        R.packaged_doc("errata")


# --- packaging ------------------------------------------------------------------------------

def test_pyproject_packages_cover_src_and_ship_the_docs():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    found = {".".join(p.relative_to(ROOT / "src").parts)
             for p in (p.parent for p in (ROOT / "src").rglob("__init__.py"))}
    assert set(cfg["packages"]) == found | {"suspensionlab._docs"}
    assert cfg["package-dir"]["suspensionlab._docs"] == "docs"
    assert "*.md" in cfg["package-data"]["suspensionlab._docs"]
    for name, _, _ in R.EMBEDDED_DOCS:
        assert (ROOT / "docs" / f"{name}.md").is_file()


@pytest.mark.install
def test_regular_install_embeds_the_docs(tmp_path):
    """pip install (not editable) into a folder, run from another folder: the report's
    closing sections hold the errata and the model, read from the installed package."""
    src = tmp_path / "src_copy"
    src.mkdir()
    shutil.copy(ROOT / "pyproject.toml", src)
    shutil.copy(ROOT / "README.md", src)
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info")
    shutil.copytree(ROOT / "src", src / "src", ignore=ignore)
    shutil.copytree(ROOT / "docs", src / "docs", ignore=ignore)
    site = tmp_path / "site"
    pip = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--no-compile",
                          "--quiet", "--target", str(site), str(src)],
                         capture_output=True, text=True)
    if pip.returncode and "satisfies the requirement setuptools" in pip.stderr:
        pytest.skip("no package index to build the wheel from")
    assert pip.returncode == 0, pip.stderr[-2000:]
    assert (site / "suspensionlab" / "_docs" / "errata.md").is_file()
    run_dir = tmp_path / "elsewhere"
    run_dir.mkdir()
    code = (
        "import importlib.resources as r, pathlib, suspensionlab.apps.report as R\n"
        f"site = pathlib.Path({str(site)!r})\n"
        "assert pathlib.Path(R.__file__).is_relative_to(site), R.__file__\n"
        "assert pathlib.Path(str(r.files('suspensionlab._docs'))).is_relative_to(site)\n"
        "d = R.Doc()\n"
        "R.add_reference_sections(d, {n: R.packaged_doc(n) for n, _, _ in R.EMBEDDED_DOCS})\n"
        "print(d.markdown())\n")
    env = {**os.environ, "PYTHONPATH": str(site)}
    out = subprocess.run([sys.executable, "-c", code], cwd=run_dir, env=env,
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    md = out.stdout
    assert '<a id="e14"></a>E14. Design model input gains' in md
    assert '<a id="model-5"></a>5. Adaptive RBF-network backstepping' in md
    assert "The negative result: Case 2" in md


# --- figures --------------------------------------------------------------------------------

def _fake(system: str, case: int, lift: bool = False) -> Result:
    """A Result with smooth made-up signals (no simulation): enough for the figures."""
    prm = Params()
    road = road_case(case)
    t = np.linspace(0.0, 3.0, 1501)
    xr, _ = road(t)
    bump = np.exp(-((t - 0.6) / 0.05) ** 2)
    st_ = np.where(t < 1.0, prm.ST_E * 0.99 * bump, 0.0)  # right up to ST_E
    f_dt = -prm.W * (1.6 if lift else 0.6) * bump
    sig = {"t": t, "xs": 0.3 * xr, "vs": 0 * t, "xu": xr, "vu": 0 * t, "PL": 0 * t, "Av": 0 * t,
           "xr": xr, "vr": 0 * t, "F_Dt": f_dt, "F_contact": prm.W + np.maximum(f_dt, -prm.W),
           "Rh": -f_dt / prm.W, "ST": st_, "u": 0 * t, "as": 0 * t, "xf": 0.3 * xr,
           "vf": 0 * t}
    return Result(system, road, prm, sig, SolverStats("dopri5", "numba", 1, 0, 7))


def _legend_clear_of_axes(fig) -> None:
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes:
        leg = ax.get_legend()
        if leg is not None:
            assert not leg.get_window_extent(renderer).overlaps(
                ax.get_window_extent(renderer)), "legend drawn over the axes"


def test_legends_never_cover_the_travel_limits():
    runs = {(s, 3): _fake(s, 3) for s in ("passive", "annc", "nac")}
    for fig in (F.fig_travel(runs, 3), F.fig_position(runs, 3), F.fig_tire_force(runs, 3),
                F.fig_tracking(runs["nac", 3])):
        _legend_clear_of_axes(fig)
        F.plt.close(fig)


def test_run_plot_legends_clear_of_the_axes(tmp_path, monkeypatch):
    seen = []
    monkeypatch.setattr(F, "_save", lambda fig, path: seen.append(fig) or Path(path))
    F.plot_run(_fake("nac", 3), tmp_path / "run.png")
    (fig,) = seen
    _legend_clear_of_axes(fig)
    F.plt.close(fig)


def test_tire_force_figure_names_its_bands_and_both_forces():
    runs = {(s, 2): _fake(s, 2, lift=True) for s in ("passive", "annc", "nac")}
    assert runs["nac", 2].metrics["liftoff_intervals"]
    fig = F.fig_tire_force(runs, 2)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any("liftoff" in x for x in labels) and any("|F_Dt| > W" in x for x in labels)
    ylabels = " ".join(a.get_ylabel() for a in fig.axes)
    assert "unclipped" in ylabels and "F_contact" in ylabels
    F.plt.close(fig)


# --- the CLI summary ------------------------------------------------------------------------

@pytest.mark.parametrize("width", [80, 200])
def test_reproduce_summary_wraps_instead_of_cutting(width, monkeypatch, tmp_path):
    from rich.console import Console
    from typer.testing import CliRunner

    import suspensionlab.apps.cli as cli

    claims = [{"id": f"X-{i}", "claim": "a claim worded at some length " * 4 + f"end{i}",
               "ours": "0.565-0.634, 0.648-0.688, 0.708-0.754 [bold]x[/] " * 2 + f"fin{i}",
               "holds": i % 2 == 0, "paper": "", "criterion": ""} for i in range(3)]
    monkeypatch.setattr(cli, "write_report", lambda *a, **k: {"claims": claims, "_elapsed_s": 1.0})
    console = Console(width=width, record=True, force_terminal=False)
    monkeypatch.setattr(cli, "console", console)
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(cli.app, ["reproduce", "--out", str(tmp_path / "rep")])
    assert result.exit_code == 0, result.output
    text = console.export_text()
    assert "…" not in text
    lines = text.splitlines()
    assert max(map(len, lines)) <= width
    flat = " ".join(" ".join(re.sub(r"[│┃]", " ", line).split()) for line in lines)
    for c in claims:
        for word in (c["claim"] + " " + c["ours"]).split():
            assert word in flat, word
    if width == 200:  # the full width is used: the table is wider than the old 110 cap
        assert max(map(len, lines)) > 110


def test_a_figure_saved_twice_is_the_same_bytes(tmp_path):
    """PNG and SVG alike: no date, and the SVG's element ids from a fixed salt (Matplotlib
    draws them at random otherwise, so two reports differed in every SVG)."""
    got = []
    for name in ("one", "two"):
        fig2, ax2 = F.plt.subplots()
        ax2.plot([0, 1, 2], [0, 1, 0], label="a line")
        ax2.legend()
        ax2.set_title("t")
        png, svg = F.save_both(fig2, tmp_path / name)
        got.append((png.read_bytes(), svg.read_bytes()))
    assert got[0][0] == got[1][0]
    assert got[0][1] == got[1][1] and b"clipPath" in got[0][1]
