"""``suspensionlab reproduce``: every figure and number of the paper's section 4, side by side
with the paper, as report.md, a self-contained report.html, metrics.json and ``runs/*.parquet``.

The report is built in a temporary sibling directory and renamed into place, so an interrupted
run never leaves a half-written report.
"""

from __future__ import annotations

import base64
import html
import json
import math
import re
import shutil
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..figures import run as F
from ..infra import outdir as _outdir
from ..infra.outdir import atomic_write_text
from ..infra.parallel import Task, run_in_pool
from ..infra.version import __version__, provenance, provenance_line
from ..model.params import Params
from ..studies import onhardware as H
from ..studies.paper.claims import (
    TIRE_READINGS,
    compare_readings,
    evaluate_claims,
    st_decay_pct,
    tracking_errors,
)
from ..studies.paper.experiments import (
    CASES,
    HUMAN_BAND,
    SWEEP_AMPLITUDE,
    SYSTEMS,
    Plan,
    case_tasks,
    collect,
    progress_message,
    reporter,
    sweep_tasks,
    with_warm_up,
)

SCHEMA_PATH = Path(__file__).with_name("metrics.schema.json")

# what the paper reports per case (docs/model.md section 7), by system and metric
PAPER = {
    1: {"nac": {"compensation": "80 %", "tire": "68 % below W", "st": "-0.052 m at 0.62 s"},
        "annc": {"compensation": "99.6 %", "tire": "48 % below W", "st": "-0.059 m at 0.62 s"},
        "passive": {"compensation": "(NAC 75 % better)", "tire": "69 % below W"}},
    2: {"nac": {"compensation": "75 % / 88 %", "liftoff": "instants at 0.68, 2.12-2.13 s"},
        "annc": {"overload": "0.56-0.61, 0.68-0.72, 2.12-2.18, 2.24-2.26 s"},
        "passive": {"compensation": "about 60 %", "overload": "0.57-0.61 s"}},
    3: {"nac": {"compensation": "72 %", "st": "above -0.06 m"},
        "annc": {"compensation": "about 99 %", "st": "reaches -0.06 m, 0.58-0.68 s"}},
    4: {"nac": {"compensation": "75.5 %", "st": "below 0.08 m"},
        "annc": {"compensation": "99 %", "st": "reaches 0.08 m, about 0.60-0.67 s"},
        "passive": {"compensation": "22.5 %"}},
}

ERRATA_LINKS = {
    "Vt": "E1", "Ct": "E2", "design_gains": "E14", "Ku": "E9", "sigma_f": "E8", "Fc0": "E8",
    "Fs0": "E8", "Csf": "E8", "v_eps": "E8", "dp_eps": "E5", "kappa_st": "E20",
    "kappa_Rh": "E20", "mu_beta": "E20", "rbf_range": "E20", "rbf_centers": "E20",
    "rbf_widths": "E20", "P_relief": "E25", "K_relief": "E25", "u_max_mA": "E25",
}

# what None means for the parameters that may be None (Table 2)
NONE_MEANS = {"P_relief": "none: no relief valve", "u_max_mA": "none: unsaturated, as in the paper",
              "rbf_centers": "none: from rbf_range", "rbf_widths": "none: from rbf_range"}

PAPER_CITATION = (
    'A. M. Al Aela, J.-P. Kenne and H. Angue Mintsa, "A Novel Adaptive and Nonlinear '
    'Electrohydraulic Active Suspension Control System with Zero Dynamic Tire Liftoff", '
    "*Machines* 2020, 8(3), 38, "
    "[doi:10.3390/machines8030038](https://doi.org/10.3390/machines8030038)")

REF37 = ('J. Rath, M. Defoort, H. Karimi and K. Veluvolu, "Output feedback active suspension '
         'control with higher order terminal sliding mode", *IEEE Trans. Ind. Electron.* 64, '
         "1392-1403 (2017)")

# the project's documents a report embeds as its closing sections: (file stem, anchor of the
# section in the report, sections of the document left out)
EMBEDDED_DOCS = (("model", "model", ()), ("errata", "errata", ()),
                 ("claims", "claims-doc", ("Results",)))
_DOC_ANCHOR = {name: anchor for name, anchor, _ in EMBEDDED_DOCS}


# --- a tiny document model rendered both to Markdown and to HTML ----------------------------

def _md_cell(value: Any) -> str:
    """A table cell for GitHub/CommonMark tables: one line, ``|`` escaped."""
    return " ".join(str(value).split()).replace("|", r"\|")


def _markdown_it():
    from markdown_it import MarkdownIt

    return MarkdownIt("commonmark", {"html": True}).enable("table")


class Doc:
    """Blocks (headings, paragraphs, tables, figures, embedded Markdown) rendered both as
    CommonMark-with-tables (report.md) and as self-contained HTML (report.html), with the same
    anchors, so that every ``#id`` link works in either."""

    def __init__(self) -> None:
        self.blocks: list[tuple] = []

    def h(self, level: int, text: str, anchor: str | None = None) -> None:
        self.blocks.append(("h", level, text, anchor))

    def p(self, text: str) -> None:
        self.blocks.append(("p", text))

    def table(self, header: list[str], rows: list[list[Any]]) -> None:
        self.blocks.append(("table", header, rows))

    def fig(self, png: str, svg: str, caption: str) -> None:
        self.blocks.append(("fig", png, svg, caption))

    def md(self, text: str) -> None:
        """A Markdown document embedded as is (rendered to HTML by markdown-it)."""
        self.blocks.append(("md", text))

    def toc(self) -> None:
        """A table of contents here: a link to every anchored level-2 heading of the document,
        the ones added after this call included."""
        self.blocks.append(("toc",))

    def _sections(self) -> list[tuple[str, str]]:
        return [(b[2], b[3]) for b in self.blocks if b[0] == "h" and b[1] == 2 and b[3]]

    def markdown(self) -> str:
        out = []
        for b in self.blocks:
            if b[0] == "h":
                aid = f'<a id="{b[3]}"></a>' if b[3] else ""
                out.append("#" * b[1] + " " + aid + b[2])
            elif b[0] == "p":
                out.append(b[1])
            elif b[0] == "table":
                # one block: a blank line between rows would end the table
                lines = ["| " + " | ".join(_md_cell(h) for h in b[1]) + " |",
                         "|" + "---|" * len(b[1])]
                lines += ["| " + " | ".join(_md_cell(c) for c in r) + " |" for r in b[2]]
                out.append("\n".join(lines))
            elif b[0] == "fig":
                alt = b[3].split(".")[0]
                out.append(f"![{alt}]({b[1]})\n\n*{b[3]}* ([SVG]({b[2]}))")
            elif b[0] == "md":
                out.append(b[1].strip("\n"))
            elif b[0] == "toc":
                out.append("**Contents**\n\n" + "\n".join(
                    f"- [{text}](#{anchor})" for text, anchor in self._sections()))
        return "\n\n".join(out) + "\n"

    def html(self, root: Path, title: str) -> str:
        body = []
        md = None
        for b in self.blocks:
            if b[0] == "h":
                aid = f' id="{b[3]}"' if b[3] else ""
                body.append(f"<h{b[1]}{aid}>{_inline(b[2])}</h{b[1]}>")
            elif b[0] == "p":
                body.append(f"<p>{_inline(b[1])}</p>")
            elif b[0] == "table":
                head = "".join(f"<th>{_inline(h)}</th>" for h in b[1])
                rows = "".join("<tr>" + "".join(f"<td>{_inline(str(c))}</td>" for c in r)
                               + "</tr>" for r in b[2])
                body.append(f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody>"
                            "</table>")
            elif b[0] == "fig":
                data = base64.b64encode((root / b[1]).read_bytes()).decode()
                body.append(f'<figure><img alt="{html.escape(b[3].split(".")[0])}" '
                            f'src="data:image/png;base64,{data}"/><figcaption>'
                            f"{_inline(b[3])}</figcaption></figure>")
            elif b[0] == "md":
                md = md or _markdown_it()
                body.append(md.render(b[1]))
            elif b[0] == "toc":
                items = "".join(f'<li><a href="#{html.escape(anchor)}">{_inline(text)}</a></li>'
                                for text, anchor in self._sections())
                body.append(f'<nav><p><strong>Contents</strong></p><ul>{items}</ul></nav>')
        css = ("body{font-family:Georgia,serif;max-width:60em;margin:2em auto;padding:0 1em;"
               "line-height:1.45}table{border-collapse:collapse;margin:1em 0;font-size:90%}"
               "td,th{border:1px solid #bbb;padding:.25em .5em;vertical-align:top}"
               "th{background:#eee}figure{margin:1.5em 0}img{max-width:100%}"
               "figcaption{font-size:90%;color:#333}.holds{color:#060}.fails{color:#a00}"
               "code{background:#f4f4f4}pre{background:#f4f4f4;padding:.5em;overflow-x:auto;"
               "font-size:85%}")
        return (f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>"
                f"{html.escape(title)}</title><style>{css}</style></head><body>"
                + "\n".join(body) + "</body></html>\n")


def _inline(text: str) -> str:
    """Escape, then render `code`, **bold**, *italic* and [links](url)."""
    t = html.escape(text, quote=False)
    t = re.sub(r"`([^`]+)`", r"<code>\1</code>", t)
    t = re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", t)
    t = re.sub(r"(?<![\w*])\*([^*]+)\*(?![\w*])", r"<i>\1</i>", t)
    t = re.sub(r"\[([^\]]+)\]\(([^)]+)\)", r'<a href="\2">\1</a>', t)
    return t


# --- the project's documents, shipped inside the package ------------------------------------

def packaged_doc(name: str) -> str:
    """The text of the project's document ``docs/<name>.md`` (``model``, ``errata``,
    ``claims``, ``numerics``), as installed in the package ``suspensionlab._docs``.

    Raises
    ------
    FileNotFoundError
        If the installation lacks it (the message says how to fix that).
    """
    from importlib import resources

    try:
        return resources.files("suspensionlab._docs").joinpath(f"{name}.md").read_text(
            encoding="utf-8")
    except (ModuleNotFoundError, FileNotFoundError):
        pass
    # run from a checkout without an install that maps suspensionlab._docs (PYTHONPATH=src,
    # or an editable install made before the documents were packaged): the same file
    src = Path(__file__).resolve().parents[3] / "docs" / f"{name}.md"
    if src.is_file():
        return src.read_text(encoding="utf-8")
    raise FileNotFoundError(f"suspensionlab's document {name}.md is missing from this "
                            "installation (package suspensionlab._docs); reinstall suspensionlab")


_DOC_LINK = re.compile(r"\]\((model|errata|claims)\.md(#[\w-]+)?\)")


def embed_doc(text: str, skip: tuple[str, ...] = ()) -> tuple[str, str]:
    """A project document as a report section: (its title, its body with every heading one
    level down, links between the documents turned into links within the report, and the
    sections whose titles start with one of ``skip`` left out)."""
    lines = text.strip("\n").split("\n")
    title = lines[0].lstrip("#").strip()
    out: list[str] = []
    fence = dropping = False
    for line in lines[1:]:
        if line.startswith("```"):
            fence = not fence
        elif not fence and re.match(r"#{1,5} ", line):
            if line.startswith("## "):
                head = re.sub(r"<a id=\"[^\"]*\"></a>", "", line[3:]).strip()
                dropping = any(head.startswith(s) for s in skip)
            line = "#" + line
        if not dropping:
            out.append(line)
    body = _DOC_LINK.sub(lambda m: "](" + (m.group(2) or "#" + _DOC_ANCHOR[m.group(1)]) + ")",
                         "\n".join(out))
    return title, body


def errata_entries(md: str) -> list[tuple[str, str]]:
    """(id, title) of every errata entry, from its heading ``### <a id="e14"></a>E14. Title``."""
    return [(m.group(1), m.group(2).strip().rstrip("."))
            for m in re.finditer(r"^#+ (?:<a id=\"[^\"]*\"></a>)?(E\d+)\. (.+)$", md, flags=re.M)]


# --- numbers --------------------------------------------------------------------------------

def _clean(x: Any) -> Any:
    """JSON-ready: numpy scalars to Python, NaN to None, tuples to lists; floats rounded to 12
    significant digits so the file is stable across platforms' last-bit differences."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        v = float(x)
        return None if not math.isfinite(v) else float(f"{v:.12g}")
    return x


_NAME = {"nac": "NAC", "annc": "ANNC", "passive": "passive"}


def _iv(iv: list) -> str:
    return ", ".join(f"{a:.3f}-{b:.3f}" for a, b in iv) or "none"


def _vs_w(ratio: float) -> str:
    """A peak |F_Dt| / W as a margin: '61 % below W', '124 % above W'."""
    pct = 100.0 * (1.0 - ratio)
    if round(pct) == 0:
        return "at W"
    return f"{abs(pct):.0f} % {'below' if pct > 0 else 'above'} W"


def _case_title(road) -> str:
    """The road's description without its own 'Case N:' lead (the heading supplies it)."""
    return re.sub(r"^Case \d+:\s*", "", road.description or road.name)


def case_rows(runs: dict, case: int) -> list[list[str]]:
    rows = []
    for s in SYSTEMS:
        r = runs[s, case]
        m = r.metrics
        pap = PAPER.get(case, {}).get(s, {})
        win = r.compensation_windows
        comp = (", ".join(f"{c:.1f} %" for c in win) if len(win) != 2 else
                f"{win[0]:.1f} % (bump), {win[1]:.1f} % (pothole)")
        actuator = (f"{m['pl_max_abs'] / r.params.Ps:.2f}, {m['u_max_abs']:.3g}"
                    if s != "passive" else "none (no actuator)")
        rows += [
            [_NAME[s], "compensation (1 - max|xs|/max|xr|)", comp, pap.get("compensation", "")],
            [_NAME[s], "peak |F_Dt| / W (F_Dt of eq. 4, unclipped)",
             f"{m['tire_load_ratio_max']:.3f} ({_vs_w(m['tire_load_ratio_max'])})",
             pap.get("tire", "")],
            [_NAME[s], "min F_contact / W (contact force; 0: wheel in the air)",
             f"{float(np.min(r['F_contact'])) / r.params.W:.3f}", ""],
            [_NAME[s], "liftoff intervals, F_contact = 0 (s)", _iv(m["liftoff_intervals"]),
             pap.get("liftoff", "")],
            [_NAME[s], "|F_Dt| > W intervals (s)", _iv(m["overload_intervals"]),
             pap.get("overload", "")],
            [_NAME[s], "ST min / max (m)", f"{m['st_min']:.4f} / {m['st_max']:.4f}",
             pap.get("st", "")],
            [_NAME[s], "ST at a limit ST_C or ST_E (s)", _iv(m["st_limit_intervals"]), ""],
            [_NAME[s], "ST decay after the road (%)", f"{st_decay_pct(r):.0f}", ""],
            [_NAME[s], "max |PL| / Ps, peak u (mA)", actuator, ""],
            [_NAME[s], "RMS sprung acceleration (m/s^2)", f"{m['rms_accel']:.3f}", ""],
        ]
    return rows


def _captions(runs: dict, sweep: list, claims: dict) -> dict[int, str]:
    te = tracking_errors(runs["nac", 1])
    m = {k: v.metrics for k, v in runs.items()}
    acc = {s: {r["omega"]: r["accel_amplitude"] for r in sweep if r["system"] == s}
           for s in SYSTEMS}
    in_band = [w for w in acc["nac"] if HUMAN_BAND[0] <= w <= HUMAN_BAND[1]]
    ratio = (np.mean([acc["nac"][w] / acc["annc"][w] for w in in_band]) if in_band
             else float("nan"))
    c = {
        5: f"NAC on Case 1 (the stand-in for the road of ref. [37]): filter output xf, sprung "
           f"mass xs and their error. Largest error {te['pos_err_max_m'] * 100:.2f} cm at "
           f"{te['pos_err_t_s']:.2f} s, {te['pos_err_pct']:.1f} % of max|xf|; the paper's "
           f"Figure 5 shows -0.9 cm (10 %) at 1.2 s on its unstated road.",
        6: f"Velocity counterpart of Figure 5: largest error {te['vel_err_max_m_s']:.3f} m/s "
           f"at {te['vel_err_t_s']:.2f} s ({te['vel_err_pct']:.0f} % of max|dxf/dt|); the "
           f"paper's Figure 6 reports 0.01 m/s (13 %) at 1.15 and 1.25 s.",
        7: "Case 1 dynamic tire force F_Dt (eq. 4, unclipped) against the static load W, and "
           "below it the contact force F_contact = W + max(F_Dt, -W). "
           + ("No system reaches W (as in the paper's Figure 7); "
              if all(m[s, 1]["tire_load_ratio_max"] < 1 for s in SYSTEMS) else "")
           + "peak |F_Dt|: "
           + ", ".join(f"{_NAME[s]} {_vs_w(m[s, 1]['tire_load_ratio_max'])}" for s in SYSTEMS)
           + " (paper: 68, 48, 69 % below W).",
        8: f"Case 1 sprung-mass position. Compensation NAC "
           f"{m['nac', 1]['compensation_pct']:.1f} %, ANNC "
           f"{m['annc', 1]['compensation_pct']:.1f} %, passive "
           f"{m['passive', 1]['compensation_pct']:.1f} % (paper's Figure 8: 80 % and 99.6 %); "
           f"the NAC decays smoothly to 0 as in the paper.",
        9: f"Case 1 suspension travel. Peaks NAC {m['nac', 1]['st_min']:.4f} m, ANNC "
           f"{m['annc', 1]['st_min']:.4f} m (paper's Figure 9: -0.052 and -0.059 m at "
           f"0.62 s).",
        10: "Case 2 dynamic tire force F_Dt (eq. 4, unclipped: below -W the tire would have "
            "to pull the wheel down) and, below it, the contact force F_contact = "
            "W + max(F_Dt, -W), which is zero while the wheel is in the air. Dark bands: "
            "liftoff; light bands: |F_Dt| > W; each in its system's colour. NAC liftoff "
            + _iv(m["nac", 2]["liftoff_intervals"])
            + " s; the paper's Figure 10 shows the NAC in contact but for instants at 0.68 s "
              "and 2.12-2.13 s. This is the claim the project does not reproduce (claim "
              "C2-nac-contact; [why](#claims-case2)).",
        11: "Case 2 sprung-mass position. NAC compensation "
            + " / ".join(f"{x:.1f} %" for x in runs["nac", 2].compensation_windows)
            + " (bump / pothole; paper's Figure 11: 75 % / 88 %), passive "
            + " / ".join(f"{x:.0f} %" for x in runs["passive", 2].compensation_windows)
            + " (paper: about 60 %).",
        12: f"Sprung-mass acceleration amplitude at steady state under a "
            f"{SWEEP_AMPLITUDE * 1000:g} mm sinusoidal road. In the 18-50 rad/s band the "
            f"filtered NAC's acceleration is {ratio:.1f} times the unfiltered ANNC's on "
            f"average: "
            + ("higher, as in the paper's Figure 12 (the price of road holding and travel)."
               if ratio > 1 else "not higher, unlike the paper's Figure 12."),
        13: f"Case 2 suspension travel. ST decay after the road: NAC "
            f"{st_decay_pct(runs['nac', 2]):.0f} %, ANNC {st_decay_pct(runs['annc', 2]):.0f} % "
            f"(paper's Figure 13: oscillation reduced 87 % vs 57 %).",
        14: f"Case 3 sprung-mass position. NAC compensation "
            f"{m['nac', 3]['compensation_pct']:.1f} % (paper's Figure 14: 72 %), ANNC "
            f"{m['annc', 3]['compensation_pct']:.1f} % (paper: about 99 %).",
        15: f"Case 3 suspension travel. NAC minimum {m['nac', 3]['st_min']:.4f} m, above "
            f"ST_C = -0.06 m; the ANNC reaches it during "
            f"{_iv(m['annc', 3]['st_limit_intervals'])} s (paper's Figure 15: 0.58-0.68 s).",
        16: f"Case 4 sprung-mass position. NAC compensation "
            f"{m['nac', 4]['compensation_pct']:.1f} %, passive "
            f"{m['passive', 4]['compensation_pct']:.1f} % (paper's Figure 16: 75.5 % and "
            f"22.5 %).",
        17: f"Case 4 suspension travel. NAC maximum {m['nac', 4]['st_max']:.4f} m, below "
            f"ST_E = 0.08 m; the ANNC reaches it during "
            f"{_iv(m['annc', 4]['st_limit_intervals'])} s (paper's Figure 17: about "
            f"0.60-0.67 s).",
    }
    return c


def write_report(out: Path, quick: bool = False, params: Params | None = None,
                 progress: Callable[[str], None] | None = None,
                 total: Callable[[int], None] | None = None) -> dict[str, Any]:
    """Run every experiment and write the report into ``out`` (atomically). Returns the
    metrics document.

    ``out`` follows the output-directory rule of :mod:`suspensionlab.infra.outdir`: it is created
    if missing, and an existing directory is replaced only if it is a previous report
    holding nothing else; otherwise :class:`~suspensionlab.infra.outdir.OutputDirError` is raised
    before any work starts. One command at a time writes it (a lock); an interrupted run
    leaves the previous report, or no folder at all.

    Parameters
    ----------
    out : Path
        The report directory.
    quick : bool
        Coarser output grid, fewer sweep frequencies.
    params : Params, optional
        The parameters (default: the calibrated defaults).
    progress : callable(str), optional
        Called with a message after each step.
    total : callable(int), optional
        Called once with the number of steps.
    """
    with _outdir.command_output(out, "reproduce", whole=True) as out:
        return _write_report(out, quick, params, progress, total)


def _write_report(out: Path, quick: bool, params: Params | None,
                  progress: Callable[[str], None] | None,
                  total: Callable[[int], None] | None) -> dict[str, Any]:

    prm = params or Params()
    plan = Plan.quick() if quick else Plan.full()
    docs = {name: packaged_doc(name) for name, _, _ in EMBEDDED_DOCS}  # before the work
    # the cases once more under the other reading of eq. 2 (errata E4); the sweep and the
    # figures stay under the reading in force
    other = next(r for r in TIRE_READINGS if r != prm.tire_contact)
    other_label = f"{other} tire: "
    entries, hw_runs = _hardware_jobs(quick)
    t0 = time.perf_counter()
    tmp = _outdir.make_temp_dir(out)  # out: claimed, locked and replaceable (write_report)
    try:
        (tmp / "figures").mkdir()
        (tmp / "runs").mkdir()
        # one task graph on one pool (docs/numerics.md "Cold start"): each kernel group is
        # compiled once, the longest first, and each run and figure starts as soon as what
        # it needs is there; the workers keep what they loaded from one stage to the next
        hw_tasks = H.tasks(hw_runs)
        tasks = report_tasks(plan, prm, prm.replace(tire_contact=other), other_label,
                             hw_tasks, tmp / "figures")
        if total:  # the lines _progress prints: a compile line only if something compiles
            total(sum(progress_message(t.key) is not None for t in tasks)
                  + any(t.key[0] == "warm" for t in tasks) + bool(hw_tasks) + len(FIGURES))
        done = _progress(tasks, {t.key for t in hw_tasks}, progress)
        got = run_in_pool(tasks, plan.workers, done=done)
        runs, sweep = collect(got)
        readings = compare_readings({prm.tire_contact: runs,
                                     other: collect(got, other_label)[0]})
        claims = evaluate_claims(runs)
        claim_by_id = {c["id"]: c for c in claims}
        hw = _hardware_result(entries, [got[t.key] for t in hw_tasks])
        for (s, c), r in sorted(runs.items()):
            r.to_parquet(tmp / "runs" / f"{s}_case{c}.parquet")
        paths = {num: got["figure", num] for num in FIGURES}
        prov = provenance()
        doc = _document(runs, sweep, claims, claim_by_id, prm, paths, tmp, quick, docs,
                        readings, hw, prov)
        metrics = _metrics_doc(runs, sweep, claims, prm, plan, quick, readings)
        metrics["provenance"] = prov
        metrics["hardware"] = {"targets": hw["targets"], "label": hw["label"],
                               "runs": _clean(hw["table"].to_dict(orient="records"))}
        atomic_write_text(tmp / "metrics.json", json.dumps(metrics, indent=1, sort_keys=True)
                          + "\n")
        atomic_write_text(tmp / "report.md", doc.markdown())
        atomic_write_text(tmp / "report.html", doc.html(tmp, "suspensionlab: NAC reproduced"))
        _outdir.seal(tmp, "reproduce")
        _swap_into_place(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    metrics["_elapsed_s"] = time.perf_counter() - t0
    return metrics


def _swap_into_place(tmp: Path, out: Path) -> None:
    """Rename the finished report over ``out``; the old report is replaced only if it holds
    nothing but what its marker lists, and only its listed files are removed afterwards."""
    _outdir.swap_into_place(tmp, out)


def _metrics_doc(runs, sweep, claims, prm: Params, plan: Plan, quick: bool,
                 readings: dict | None = None) -> dict:
    return _clean({
        "suspensionlab_version": __version__,
        "quick": quick,
        "plan": {"dt_out_s": plan.dt_out, "sweep_omegas_rad_s": list(plan.omegas),
                 "sweep_settle_s": plan.sweep_settle, "sweep_amplitude_m": SWEEP_AMPLITUDE},
        "params": {r["name"]: {"value": r["value"], "unit": r["unit"], "label": r["label"]}
                   for r in prm.table()},
        "runs": {f"{s}/case{c}": {"system": s, "case": c, "metrics": runs[s, c].metrics,
                                  "compensation_pct_windows": runs[s, c].compensation_windows,
                                  "st_decay_pct": st_decay_pct(runs[s, c])}
                 for (s, c) in sorted(runs)},
        "table3": tracking_errors(runs["nac", 1]),
        "sweep": sweep,
        "claims": claims,
        **({"tire_readings": readings} if readings is not None else {}),
    })


def _reading_guide(d: Doc, prm: Params) -> None:
    d.h(2, "How to read this report", "reading")
    d.p("Figures and tables carry the paper's numbers. The paper's Figures 1-4 are diagrams "
        "(the quarter car, the landing tire, the filter's flow chart, the structure of the "
        "NAC), not results, so the reproduction starts at Figure 5. Every figure and table "
        "puts this project's numbers (\"ours\") beside the paper's.")
    d.table(["term", "meaning"], [
        ["NAC", "the paper's \"novel adaptive control\": the filtered active suspension, the "
                "nonlinear control filter (eqs. 15-17) driving the adaptive RBF-network "
                "backstepping (eqs. 19-50)"],
        ["ANNC", "the same adaptive backstepping without the filter (unfiltered): it holds the "
                 "body still whatever the road does"],
        ["passive", "spring, damper and tire alone, no actuator"],
        ["F_Dt", "the dynamic tire force of eq. 4, -Kt (xu - xr) - Ct (vu - vr), unclipped: "
                 "below -W the tire would have to pull the wheel down"],
        ["F_contact", "the contact force W + max(F_Dt, -W): never below 0, zero exactly while "
                      "the wheel is in the air (liftoff)"],
        ["W", f"the static tire load (ms + mu) g = {prm.W:.0f} N"],
        ["ST", f"suspension travel xs - xu; limits ST_C = {prm.ST_C:g} m, "
               f"ST_E = {prm.ST_E:g} m (eq. 8)"],
        ["compensation", "1 - max|xs| / max|xr|; Case 2 per window: the bump and the pothole"],
        ["ref. [37]", "the paper's reference 37: " + REF37],
        ["HGO", "the controller of ref. [37] as the paper names it: a sliding-mode output "
                "feedback built on a high-gain observer; its numbers in Table 3 are quoted "
                "from the paper"],
        ["E1-E26", "the errata entries: where the implementation departs from the printed "
                   "paper ([Errata](#errata))"],
    ])


def _param_value(r: dict[str, Any]) -> str:
    v = r["value"]
    if v is None:
        return NONE_MEANS.get(r["name"], "none")
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def _hardware_jobs(quick: bool) -> tuple[list, list]:
    """The section "NAC on hardware": the shipped presets, the paper-gain NAC and the LQR in
    the 1 kHz ECU loop on the Cases and ISO C at 20 m/s (the preset and passive also at 500 Hz
    and 2 kHz unless quick; :mod:`suspensionlab.studies.onhardware`). Returns (the entries,
    the runs of :func:`~suspensionlab.studies.onhardware.jobs`)."""
    entries = H.default_entries()
    runs = H.jobs(entries, rates_hz=(1000.0,))
    label = _preset_label(entries)
    if label is not None and not quick:
        pre = [e for e in entries if e.label in (label, "passive")]
        runs += H.jobs(pre, rates_hz=(500.0, 2000.0))
    return entries, runs


def _preset_label(entries: list) -> str | None:
    return next((e.label for e in entries if "hardware-1kHz" in e.label), None)


def _hardware_result(entries: list, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The section's table (the rows of :func:`_hardware_jobs`' runs, in their order), the
    preset's label and its targets (:func:`suspensionlab.studies.onhardware.targets`)."""
    df = H.table(rows)
    label = _preset_label(entries)
    return {"table": df, "label": label,
            "targets": H.targets(df, label) if label is not None else []}


#: The paper's figures the report draws: number -> (kind, case) (:func:`_figure`).
FIGURES = {5: ("tracking", 1), 6: ("tracking", 1), 7: ("tire_force", 1),
           10: ("tire_force", 2), 12: ("frequency", 0),
           8: ("position", 1), 11: ("position", 2), 14: ("position", 3), 16: ("position", 4),
           9: ("travel", 1), 13: ("travel", 2), 15: ("travel", 3), 17: ("travel", 4)}


def _figure(num: int, stem: Path, keys: tuple, *results: Any) -> tuple[Path, Path]:
    """Draw the paper's Figure ``num`` from the results of the tasks ``keys`` and save it
    as ``stem``.png and .svg (a task: it runs in a worker)."""
    kind, case = FIGURES[num]
    if kind == "frequency":
        sweep = sorted(results, key=lambda r: (SYSTEMS.index(r["system"]), r["omega"]))
        fig = F.fig_frequency(sweep, HUMAN_BAND)
    else:
        runs = {(k[2], k[3]): r for k, r in zip(keys, results)}
        if kind == "tracking":
            fig = F.fig_tracking(runs["nac", case], "position" if num == 5 else "velocity")
        elif kind == "tire_force":
            fig = F.fig_tire_force(runs, case)
        elif kind == "position":
            fig = F.fig_position(runs, case)
        else:
            fig = F.fig_travel(runs, case)
    return F.save_both(fig, stem)


def _figure_tasks(plan: Plan, folder: Path) -> list[Task]:
    """A task per figure of :data:`FIGURES` (key ``("figure", num)``), after the runs it draws
    (the Case runs' and sweep's keys of :func:`case_tasks` and :func:`sweep_tasks`)."""
    out = []
    for num, (kind, case) in sorted(FIGURES.items()):
        if kind == "frequency":
            keys = tuple(("sweep", s, w) for s in SYSTEMS for w in plan.omegas)
        elif kind == "tracking":
            keys = (("case", "", "nac", case),)
        else:
            keys = tuple(("case", "", s, case) for s in SYSTEMS)
        out.append(Task(("figure", num), _figure, (num, folder / f"figure{num:02d}", keys),
                        inputs=keys, cost=0.4))
    return out


def report_tasks(plan: Plan, params: Params, other: Params, other_label: str,
                 hardware: list[Task], figures: Path, skip_cached: bool = True
                 ) -> list[Task]:
    """The report's task graph: the compile of every kernel group the runs load (those not
    yet in the on-disk cache), the Case runs and the sweep, the Case runs under the other
    tire reading, the section "NAC on hardware" and the paper's figures.

    Parameters
    ----------
    plan : Plan
        What to run.
    params : Params
        The parameters.
    other : Params
        The parameters under the other reading of eq. 2 (errata E4).
    other_label : str
        The label of those Case runs (their keys and progress lines).
    hardware : list of Task
        The hardware runs (:func:`suspensionlab.studies.onhardware.tasks`).
    figures : Path
        The folder the figures are saved in.
    skip_cached : bool
        Leave out the compiles already in the on-disk cache
        (:func:`~suspensionlab.studies.paper.experiments.with_warm_up`).

    Returns
    -------
    list of Task
        The graph, for :func:`~suspensionlab.infra.parallel.run_in_pool`.
    """
    return with_warm_up([*case_tasks(plan, params), *sweep_tasks(plan, params),
                         *case_tasks(plan, other, other_label), *hardware,
                         *_figure_tasks(plan, figures)], skip_cached=skip_cached)


def _progress(tasks: list[Task], hardware: set, progress: Callable[[str], None] | None
              ) -> Callable[[Any, Any], None] | None:
    """The progress lines of the report's tasks: the runs' and the compile's
    (:func:`~suspensionlab.studies.paper.experiments.reporter`), "NAC on hardware" once its
    last run is in, and each figure."""
    if progress is None:
        return None
    runs = reporter(tasks, progress)
    left = set(hardware)

    def done(key: Any, value: Any) -> None:
        if key in left:
            left.discard(key)
            if not left:
                progress("NAC on hardware")
        elif isinstance(key, tuple) and key[0] == "figure":
            progress(f"figure {key[1]}")
        else:
            runs(key, value)

    return done


def _hardware_section(d: Doc, hw: dict[str, Any]) -> None:
    d.h(2, "NAC on hardware", "hardware")
    d.p("Each controller closed the way a 1 kHz ECU would (`Hardware.ecu(1000.0)`: one sample "
        "of computation delay, the rated valve current 3.73 mA, realistic sensor noise, "
        "12-bit ADC and DAC, a Kalman filter for the states it does not measure; "
        "docs/hardware.md). `hardware-1kHz` is the NAC preset the tuner found "
        "(`suspensionlab.presets`), `nac-robust-1kHz` the NAC tuned on the uncertain plant "
        "and run with the ECU's delay predictor (docs/robust.md), "
        "`lqr-1kHz` the LQR tuned the same way; the paper-gain "
        "NAC and the arena's LQR are the continuous designs put in the same loop. Ratios "
        "are to the passive suspension on the same road.")
    df = hw["table"]
    rows = []
    for _, r in df[df.system != "passive"].iterrows():
        rows.append([r["entry"], f"{r['rate_hz']:g}", r["road"], r["status"],
                     f"{r['aw_rms_vs_passive']:.3f}", f"{r['tire_load_rms_vs_passive']:.3f}",
                     f"{r['travel_use']:.2f}", f"{r['liftoff_time_s']:.3f}",
                     f"{r['u_cmd_peak_mA']:.3g}",
                     "n/a" if r["status"] != "ok" or not r["lc_assessed"] else
                     ("yes" if bool(r["limit_cycle"]) else "no")])
    d.table(["controller", "rate (Hz)", "road", "status", "Wk r.m.s. / passive",
             "tire load / passive", "travel use", "time in the air (s)",
             "peak commanded u (mA)", "limit cycle"], rows)
    d.p("n/a: the limit-cycle test needs a quiet road after the input, which an ISO road "
        "does not have. The section uses the shipped presets and the default parameters "
        "whatever `--params` says.")
    if hw["targets"]:
        d.p(f"The targets of the hardware preset ({hw['label']}, 1 kHz):")
        d.table(["id", "target", "measured", "verdict"],
                [[t["id"], t["claim"], t["measured"],
                  "holds" if t["holds"] else "**does not hold**"] for t in hw["targets"]])
    else:
        d.p("No hardware preset is installed: the targets are not evaluated.")


def _document(runs, sweep, claims, claim_by_id, prm, paths, root: Path, quick: bool,
              docs: dict[str, str], readings: dict | None = None,
              hw: dict[str, Any] | None = None, prov: dict[str, Any] | None = None) -> Doc:
    d = Doc()
    d.h(1, "suspensionlab: the NAC electrohydraulic active suspension, reproduced")
    held = sum(c["holds"] for c in claims)
    mode = ("Quick mode (`--quick`): coarser output grid and fewer sweep frequencies."
            if quick else "")
    d.p(f"This report reproduces the results (section 4) of {PAPER_CITATION}, with "
        f"suspensionlab {__version__} on the corrected model ([the model as implemented]"
        f"(#model), [errata](#errata)): {held} of {len(claims)} claims hold "
        f"([Claims](#claims)). {mode}".rstrip())
    d.p("**Provenance.** " + provenance_line(prov) + " (metrics.json: `provenance`). The "
        "project documents this report cites as `docs/...` (the calibration's "
        "`docs/calibration.json`, the sensitivity study's `docs/sensitivity.log`, the study "
        "logs) are installed with the package, in `suspensionlab._docs` (`python -c \"import "
        "importlib.resources as r; print(r.files('suspensionlab._docs'))\"`).")
    d.toc()
    _reading_guide(d, prm)
    caps = _captions(runs, sweep, claim_by_id)
    d.h(2, "Figures", "figures")
    for num in sorted(paths):
        png, svg = paths[num]
        d.h(3, f"Figure {num}", f"figure{num}")
        d.fig(str(png.relative_to(root)), str(svg.relative_to(root)), f"Figure {num}. "
              + caps[num])
    d.h(2, "Table 2: parameters in force", "table2")
    d.p("The paper's Table 2 with what it leaves out. Evidence labels "
        "([what they mean](#evidence-labels)): `paper` as printed, `corrected` printed but "
        "replaced, `assumed` not in the paper and chosen, `calibrated` not in the paper and "
        "fitted, `overridden` changed by the user.")
    rows = []
    for r in prm.table():
        eid = ERRATA_LINKS.get(r["name"])
        rows.append([f"`{r['name']}`", _param_value(r), r["unit"], r["label"],
                     r["description"], f"[{eid}](#{eid.lower()})" if eid else ""])
    d.table(["parameter", "value", "unit", "label", "description", "errata"], rows)
    te = tracking_errors(runs["nac", 1])
    d.h(2, "Table 3: NAC tracking errors beside the HGO of ref. [37]", "table3")
    d.table(["", "NAC (ours, Case 1)", "NAC (paper)", "HGO (paper)"],
            [["max position error", f"{te['pos_err_pct']:.1f} % ({te['pos_err_max_m']:.4f} m"
              f" at {te['pos_err_t_s']:.2f} s)", "10 % (-0.009 m at 1.2 s)", "< 1 %"],
             ["max velocity error", f"{te['vel_err_pct']:.1f} % ({te['vel_err_max_m_s']:.4f} "
              f"m/s at {te['vel_err_t_s']:.2f} s)", "13 % (0.01 m/s)", "18 %"],
             ["noise", "no (noise-free simulation)", "no", "yes"]])
    d.p("HGO is the high-gain-observer-based sliding-mode controller of the paper's reference "
        "37 (see [How to read this report](#reading)); its numbers are the paper's. The road "
        "of ref. [37] is not given; Case 1 is the stand-in ([E23](#e23)). The errors are "
        "max|xs - xf| / max|xf| and max|vs - vf| / max|vf|.")
    for c in CASES:
        d.h(2, f"Case {c}: {_case_title(runs['nac', c].road)}", f"case{c}")
        d.table(["system", "quantity", "ours", "paper"], case_rows(runs, c))
    d.h(2, "Departures from the printed paper", "departures")
    d.p("Every place the implementation departs from the paper's printed text, with the "
        "printed form, the implemented form and why, is an entry of the errata:")
    d.table(["entry", "departure"],
            [[f"[{eid}](#{eid.lower()})", title] for eid, title in errata_entries(docs["errata"])])
    d.h(2, "Claims", "claims")
    d.p("Each claim of the paper, the criterion that decides its verdict here, and the "
        "verdict. A criterion marked \"direction only\" tests the sign of a comparison (e.g. "
        "less oscillation with the NAC than the ANNC), not the paper's number.")
    d.table(["id", "claim", "paper", "ours", "criterion", "verdict"],
            [[c["id"], c["claim"], c["paper"], c["ours"], c.get("criterion", ""),
              "holds" if c["holds"] else "**does not hold**"] for c in claims])
    d.p("The definitions the paper leaves open (compensation, ST decay, tire-force "
        "oscillation) are in [the model, section 7](#model-7) and [the claims document]"
        "(#claims-doc) (`suspensionlab.studies.paper.claims` computes them); every departure "
        "from the printed equations is in [the errata](#errata).")
    if readings is not None:
        _tire_readings_section(d, readings, prm)
    if hw is not None:
        _hardware_section(d, hw)
    add_reference_sections(d, docs)
    return d


_QUANTITY = {"liftoff_intervals": "liftoff, Rh > 1 (s)", "overload_intervals": "|F_Dt| > W (s)"}


def _printed(iv: list) -> str:
    return ", ".join(f"{a:.2f} (instant)" if a == b else f"{a:.2f}-{b:.2f}" for a, b in iv)


def _tire_readings_section(d: Doc, tr: dict, prm: Params) -> None:
    """The claims and Case 2's intervals under both readings of eq. 2 (errata E4)."""
    rd = tr["readings"]
    d.h(2, "Tire contact: the two readings", "tire-readings")
    d.p("Eq. 2 can be read two ways ([E4](#e4)): `unilateral` (the default: contact force "
        "W + max(F_Dt, -W), the road pushes but never pulls) and `linear` (F_Dt acts in full, "
        "the tire may pull; liftoff read as Rh > 1). The twelve case runs are repeated under "
        f"the other reading; everything above (figures, sweep, the headline count) is under "
        f"the reading in force, `{prm.tire_contact}`. Claims that hold: "
        + ", ".join(f"{tr['held'][r]} of {len(tr['claims'])} ({r})" for r in rd) + ".")
    d.table(["id"] + [f"{r} verdict" for r in rd],
            [[c["id"]] + ["holds" if c[r] else "**does not hold**" for r in rd]
             for c in tr["claims"]])
    d.p("Case 2 against the paper's printed intervals (passive and ANNC: \"exceeds W\"; "
        "NAC: liftoff instants), each printed set against both of our interval sets, the "
        "liftoff intervals (Rh > 1) and the |F_Dt| > W intervals. Measure: "
        + tr["measure"])
    rows = []
    for r in tr["case2"]["rows"]:
        rows.append([_NAME[r["system"]], _QUANTITY[r["quantity"]], _printed(r["paper"])]
                    + [x for k in rd for x in (_iv(r[k]["intervals"]),
                                               f"{r[k]['mismatch_s'] * 1e3:.0f} ms, "
                                               f"{r[k]['jaccard']:.2f}")])
    for q, tot in tr["case2"]["totals"].items():
        rows.append(["**total**", _QUANTITY[q], ""]
                    + [x for k in rd for x in ("", f"{tot[k]['mismatch_s'] * 1e3:.0f} ms, "
                                                   f"mean {tot[k]['mean_jaccard']:.2f}")])
    d.table(["system", "quantity", "paper (printed)"]
            + [x for k in rd for x in (f"ours, {k}", f"{k}: mismatch, Jaccard")], rows)
    d.p("**Verdict.** " + tr["verdict"])


def add_reference_sections(d: Doc, docs: dict[str, str]) -> None:
    """The project's documents (``EMBEDDED_DOCS``) as the report's closing sections, so that
    the report is complete whatever the install and its ``#e14``-style links stay within it."""
    for name, anchor, skip in EMBEDDED_DOCS:
        title, body = embed_doc(docs[name], skip)
        d.h(2, title, anchor)
        if name == "claims":
            d.p("(The project's discussion of the claims, written for the default parameters; "
                "the Claims table above is this run's.)")
        d.md(body)
