"""``suspensionlab reproduce``: every figure and number of the paper's section 4, side by side
with the paper, as report.md, a self-contained report.html, metrics.json and runs/*.parquet.

The report is built in a temporary sibling directory and renamed into place, so an interrupted
run never leaves a half-written report.
"""

from __future__ import annotations

import base64
import html
import json
import math
import os
import re
import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .claims import evaluate_claims, st_decay_pct, tracking_errors
from .experiments import CASES, HUMAN_BAND, SWEEP_AMPLITUDE, SYSTEMS, Plan, run_all
from .params import Params
from .results import atomic_write_text

SCHEMA_PATH = Path(__file__).with_name("metrics.schema.json")

# what the paper reports per case (MODEL.md section 7), by system and metric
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
    "kappa_Rh": "E20", "mu_beta": "E20", "rbf_range": "E20", "P_relief": "E25",
    "u_max_mA": "E25",
}


# --- a tiny document model rendered both to Markdown and to HTML ----------------------------

class Doc:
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

    def raw_html(self, text: str) -> None:
        self.blocks.append(("raw", text))

    def markdown(self) -> str:
        out = []
        for b in self.blocks:
            if b[0] == "h":
                out.append("#" * b[1] + " " + b[2])
            elif b[0] == "p":
                out.append(b[1])
            elif b[0] == "table":
                out.append("| " + " | ".join(b[1]) + " |")
                out.append("|" + "---|" * len(b[1]))
                for r in b[2]:
                    out.append("| " + " | ".join(str(c).replace("|", "/") for c in r) + " |")
            elif b[0] == "fig":
                alt = b[3].split(".")[0]
                out.append(f"![{alt}]({b[1]})\n\n*{b[3]}* ([SVG]({b[2]}))")
        return "\n\n".join(out) + "\n"

    def html(self, root: Path, title: str) -> str:
        body = []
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
            elif b[0] == "raw":
                body.append(b[1])
        css = ("body{font-family:Georgia,serif;max-width:60em;margin:2em auto;padding:0 1em;"
               "line-height:1.45}table{border-collapse:collapse;margin:1em 0;font-size:90%}"
               "td,th{border:1px solid #bbb;padding:.25em .5em;vertical-align:top}"
               "th{background:#eee}figure{margin:1.5em 0}img{max-width:100%}"
               "figcaption{font-size:90%;color:#333}.holds{color:#060}.fails{color:#a00}"
               "code{background:#f4f4f4}")
        return (f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>"
                f"{html.escape(title)}</title><style>{css}</style></head><body>"
                + "\n".join(body) + "</body></html>\n")


def _inline(text: str) -> str:
    """Escape, then render `code`, **bold**, *italic* and [links](url)."""
    t = html.escape(text)
    t = re.sub(r"`([^`]+)`", r"<code>\1</code>", t)
    t = re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", t)
    t = re.sub(r"(?<![\w*])\*([^*]+)\*(?![\w*])", r"<i>\1</i>", t)
    t = re.sub(r"\[([^\]]+)\]\(([^)]+)\)", r'<a href="\2">\1</a>', t)
    return t


def errata_html(md: str) -> str:
    """The errata document as HTML with an anchor per entry (#e1, #e2, ...)."""
    out = []
    for para in md.split("\n\n"):
        para = para.strip()
        if not para:
            continue
        if para.startswith("#"):
            level = len(para) - len(para.lstrip("#"))
            out.append(f"<h{level + 1}>{_inline(para.lstrip('#').strip())}</h{level + 1}>")
            continue
        m = re.match(r"\*\*(E\d+)\.", para)
        aid = f' id="{m.group(1).lower()}"' if m else ""
        if para.startswith("- "):
            items = "".join(f"<li>{_inline(i.strip())}</li>"
                            for i in re.split(r"\n- ", para[2:]))
            out.append(f"<ul{aid}>{items}</ul>")
        else:
            out.append(f"<p{aid}>{_inline(' '.join(para.splitlines()))}</p>")
    return "\n".join(out)


def errata_entries(md: str) -> list[tuple[str, str]]:
    """(id, title) of every errata entry, from its bold lead: ``**E14. Title.**``."""
    return [(m.group(1), m.group(2).strip().rstrip("."))
            for m in re.finditer(r"^\*\*(E\d+)\. (.+?)\*\*", md, flags=re.M)]


def find_errata() -> Path | None:
    for base in (Path.cwd(), Path(__file__).resolve().parents[2]):
        p = base / "docs" / "errata.md"
        if p.is_file():
            return p
    return None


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


def case_rows(runs: dict, case: int) -> list[list[str]]:
    rows = []
    for s in SYSTEMS:
        m = runs[s, case].metrics
        pap = PAPER.get(case, {}).get(s, {})
        comp = ", ".join(f"{c:.1f} %" for c in runs[s, case].compensation_windows)
        rows += [
            [_NAME[s], "compensation (1 - max|xs|/max|xr|)", comp, pap.get("compensation", "")],
            [_NAME[s], "peak |F_Dt| / W", f"{m['tire_load_ratio_max']:.3f} "
             f"({100 * (1 - m['tire_load_ratio_max']):.0f} % below W)", pap.get("tire", "")],
            [_NAME[s], "liftoff intervals (s)", _iv(m["liftoff_intervals"]),
             pap.get("liftoff", "")],
            [_NAME[s], "|F_Dt| > W intervals (s)", _iv(m["overload_intervals"]),
             pap.get("overload", "")],
            [_NAME[s], "ST min / max (m)", f"{m['st_min']:.4f} / {m['st_max']:.4f}",
             pap.get("st", "")],
            [_NAME[s], "ST at a limit (s)", _iv(m["st_limit_intervals"]), ""],
            [_NAME[s], "ST decay after the road (%)", f"{st_decay_pct(runs[s, case]):.0f}", ""],
            [_NAME[s], "max |PL| / Ps, peak u (mA)",
             f"{m['pl_max_abs'] / runs[s, case].params.Ps:.2f}, {m['u_max_abs']:.3g}", ""],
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
        7: "Case 1 dynamic tire force against the static load W. No system reaches W (as in "
           "the paper's Figure 7); peaks are "
           + ", ".join(f"{_NAME[s]} {100 * (1 - m[s, 1]['tire_load_ratio_max']):.0f} %"
                       for s in SYSTEMS) + " below W (paper: 68, 48, 69 %).",
        8: f"Case 1 sprung-mass position. Compensation NAC "
           f"{m['nac', 1]['compensation_pct']:.1f} %, ANNC "
           f"{m['annc', 1]['compensation_pct']:.1f} %, passive "
           f"{m['passive', 1]['compensation_pct']:.1f} % (paper's Figure 8: 80 % and 99.6 %); "
           f"the NAC decays smoothly to 0 as in the paper.",
        9: f"Case 1 suspension travel. Peaks NAC {m['nac', 1]['st_min']:.4f} m, ANNC "
           f"{m['annc', 1]['st_min']:.4f} m (paper's Figure 9: -0.052 and -0.059 m at "
           f"0.62 s).",
        10: "Case 2 dynamic tire force; darker bands are liftoff (contact force zero), lighter "
            "bands |F_Dt| > W. NAC liftoff " + _iv(m["nac", 2]["liftoff_intervals"])
            + " s; the paper's Figure 10 shows the NAC in contact but for instants at 0.68 s "
              "and 2.12-2.13 s. This is the claim the project does not reproduce "
              "(docs/claims.md).",
        11: "Case 2 sprung-mass position. NAC compensation "
            + " / ".join(f"{x:.1f} %" for x in runs["nac", 2].compensation_windows)
            + " (bump / pothole; paper's Figure 11: 75 % / 88 %), passive "
            + " / ".join(f"{x:.0f} %" for x in runs["passive", 2].compensation_windows)
            + " (paper: about 60 %).",
        12: f"Sprung-mass acceleration amplitude at steady state under a "
            f"{SWEEP_AMPLITUDE * 1000:g} mm sinusoidal road. In the 18-50 rad/s band the "
            f"filtered NAC's acceleration is {ratio:.1f} times the unfiltered ANNC's on "
            f"average: higher, as in the paper's Figure 12 (the price of road holding and "
            f"travel).",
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
    metrics document."""
    from . import figures as F

    prm = params or Params()
    plan = Plan.quick() if quick else Plan.full()
    if total:
        total(len(SYSTEMS) * len(CASES) + len(SYSTEMS) * len(plan.omegas) + 17)
    t0 = time.perf_counter()
    runs, sweep = run_all(plan, prm, progress)
    claims = evaluate_claims(runs)
    claim_by_id = {c["id"]: c for c in claims}
    out = Path(out).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
    try:
        (tmp / "figures").mkdir()
        (tmp / "runs").mkdir()
        for (s, c), r in sorted(runs.items()):
            r.to_parquet(tmp / "runs" / f"{s}_case{c}.parquet")
        figs = {5: F.fig_tracking(runs["nac", 1], "position"),
                6: F.fig_tracking(runs["nac", 1], "velocity"),
                7: F.fig_tire_force(runs, 1), 10: F.fig_tire_force(runs, 2),
                12: F.fig_frequency(sweep, HUMAN_BAND)}
        for num, c in ((8, 1), (11, 2), (14, 3), (16, 4)):
            figs[num] = F.fig_position(runs, c)
        for num, c in ((9, 1), (13, 2), (15, 3), (17, 4)):
            figs[num] = F.fig_travel(runs, c)
        paths = {}
        for num in sorted(figs):
            paths[num] = F.save_both(figs[num], tmp / "figures" / f"figure{num:02d}")
            if progress:
                progress(f"figure {num}")
        errata = find_errata()
        if errata:
            shutil.copyfile(errata, tmp / "errata.md")
        doc = _document(runs, sweep, claims, claim_by_id, prm, paths, tmp, quick)
        metrics = _metrics_doc(runs, sweep, claims, prm, plan, quick)
        atomic_write_text(tmp / "metrics.json", json.dumps(metrics, indent=1, sort_keys=True)
                          + "\n")
        atomic_write_text(tmp / "report.md", doc.markdown())
        if errata:
            doc.h(2, "Errata (docs/errata.md)", "errata")
            doc.raw_html(errata_html(errata.read_text()))
        atomic_write_text(tmp / "report.html", doc.html(tmp, "suspensionlab: NAC reproduced"))
        _swap_into_place(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    metrics["_elapsed_s"] = time.perf_counter() - t0
    return metrics


def _swap_into_place(tmp: Path, out: Path) -> None:
    """Rename the finished report over ``out``; an old report is removed only afterwards."""
    old = None
    if out.exists():
        old = out.with_name(f".{out.name}.old-{os.getpid()}")
        os.replace(out, old)
    os.replace(tmp, out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _metrics_doc(runs, sweep, claims, prm: Params, plan: Plan, quick: bool) -> dict:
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
    })


def _document(runs, sweep, claims, claim_by_id, prm, paths, root: Path, quick: bool) -> Doc:
    errata_link = "errata.md" if (root / "errata.md").exists() else "docs/errata.md"
    d = Doc()
    d.h(1, "suspensionlab: the NAC electrohydraulic active suspension, reproduced")
    held = sum(c["holds"] for c in claims)
    mode = "Quick mode: coarser output grid and fewer sweep frequencies." if quick else ""
    d.p(f"suspensionlab {__version__}. Every experiment of the paper's section 4 on the "
        f"corrected model (`{errata_link}`), {held} of {len(claims)} claims hold; see the "
        f"closing table. {mode}")
    caps = _captions(runs, sweep, claim_by_id)
    d.h(2, "Figures")
    for num in sorted(paths):
        png, svg = paths[num]
        d.h(3, f"Figure {num}", f"figure{num}")
        d.fig(str(png.relative_to(root)), str(svg.relative_to(root)), f"Figure {num}. "
              + caps[num])
    d.h(2, "Table 2: parameters in force", "table2")
    rows = []
    for r in prm.table():
        link = (f"[{ERRATA_LINKS[r['name']]}]({errata_link}#{ERRATA_LINKS[r['name']].lower()})"
                if r["name"] in ERRATA_LINKS else "")
        v = r["value"]
        rows.append([f"`{r['name']}`", f"{v:.6g}" if isinstance(v, float) else str(v),
                     r["unit"], r["label"], link])
    d.table(["parameter", "value", "unit", "label", "errata"], rows)
    te = tracking_errors(runs["nac", 1])
    d.h(2, "Table 3: NAC tracking errors beside the HGO of ref. [37]", "table3")
    d.table(["", "NAC (ours, Case 1)", "NAC (paper)", "HGO (paper)"],
            [["max position error", f"{te['pos_err_pct']:.1f} % ({te['pos_err_max_m']:.4f} m"
              f" at {te['pos_err_t_s']:.2f} s)", "10 % (-0.009 m at 1.2 s)", "< 1 %"],
             ["max velocity error", f"{te['vel_err_pct']:.1f} % ({te['vel_err_max_m_s']:.4f} "
              f"m/s at {te['vel_err_t_s']:.2f} s)", "13 % (0.01 m/s)", "18 %"],
             ["noise", "no (noise-free simulation)", "no", "yes"]])
    d.p(f"The road of ref. [37] is not given; Case 1 is the stand-in "
        f"([E23]({errata_link}#e23)).")
    for c in CASES:
        d.h(2, f"Case {c}: {runs['nac', c].road.description}", f"case{c}")
        d.table(["system", "quantity", "ours", "paper"], case_rows(runs, c))
    if (root / "errata.md").exists():
        d.h(2, "Departures from the printed paper", "departures")
        d.p("Every place the implementation departs from the paper's printed text, with the "
            "printed form, the implemented form and why, is an entry of the errata:")
        d.table(["entry", "departure"],
                [[f"[{eid}]({errata_link}#{eid.lower()})", title]
                 for eid, title in errata_entries((root / "errata.md").read_text())])
    d.h(2, "Claims", "claims")
    d.table(["id", "claim", "paper", "ours", "verdict"],
            [[c["id"], c["claim"], c["paper"], c["ours"],
              "holds" if c["holds"] else "**does not hold**"] for c in claims])
    d.p("Definitions the paper leaves open (compensation, ST decay, tire-force oscillation) are "
        "in `docs/claims.md` and `suspensionlab.claims`; every departure from the printed "
        f"equations is in [the errata]({errata_link}).")
    return d
