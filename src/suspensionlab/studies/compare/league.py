"""The arena's league table and figures, written by ``suspensionlab compare --out DIR``.

Files (the league is built in a temporary sibling of the directory and swapped in as a
whole, so a folder never holds two leagues; a folder holding files of the user's is refused;
one ``compare`` at a time writes a folder: :mod:`suspensionlab.infra.outdir`):

- ``runs.csv``: one row per run (:func:`suspensionlab.studies.compare.run.compare`);
- ``league.csv``, ``league.md``, ``league.html``: mean and spread over seeds per controller,
  road and budget (:func:`suspensionlab.studies.compare.league.league`);
- ``figures/relative_<budget>.png|svg``: bars of the main scores relative to passive;
- ``figures/psd.png|svg``: the PSD of the body acceleration on an ISO road, with |Wk|;
- ``figures/transmissibility.png|svg``: road to body acceleration and road to tire load;
- ``figures/comfort_vs_holding.png|svg``: Wk r.m.s. against r.m.s. tire load.

The spectral figures re-run each controller once (seed 0, ideal budget) on the first ISO road
of the league and estimate H(f) = |P_xy(f) / P_xx(f)| (Welch, SciPy) from the road
displacement xr to the body acceleration and to the dynamic tire load F_contact - W.
"""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

import numpy as np

from ...api import simulate
from ...figures.run import save_both
from ...figures.style import controller_colour, controller_label
from ...infra import outdir
from ...infra.version import provenance, provenance_line
from ...model.params import Params
from ...model.valve import rated_current_mA
from ...presets import hardware as preset_hardware
from ...road.events import parse_road_spec
from ...scoring.comfort import weighting
from ...scoring.scores import SCORE_KEYS, SCORE_LABELS
from ...sim.results import SimulationError
from .run import Job, loop_words, mismatch_line, preset_gains, simulate_job
from .verdict import (
    BREACHES,
    breach_columns,
    flags,
    focus_roads,
    pareto_names,
    ratio_markdown,
    ratio_table,
    record_resolution,
    summary_rows,
    verdict,
    welch_segment,
)

#: the scores the league table shows, in order
TABLE_KEYS = ("aw_rms", "vdv", "mtvv", "tire_load_rms", "liftoff_time_s", "st_peak",
              "travel_use", "u_rms_mA", "u_peak_mA", "pl_peak_ratio", "hydraulic_power_W")
BAR_KEYS = ("aw_rms", "vdv", "tire_load_rms", "st_peak")


def _cell(mean: float, sd: float) -> str:
    if not np.isfinite(mean):
        return "-"
    txt = f"{mean:.4g}"
    return txt + (f" ± {sd:.2g}" if sd > 0 else "")


def league_markdown(lg, keys: tuple[str, ...] = TABLE_KEYS, loop: str | None = None) -> str:
    """The league as Markdown: one table per budget, one row per road and controller, one
    column per score in ``keys``.

    Parameters
    ----------
    lg : pandas.DataFrame
        The league (:func:`league`).
    keys : tuple of str
        The score columns shown.
    loop : str, optional
        The loop the runs ran in (a row's ``loop``), named beside each budget.
    """
    out = ["# suspensionlab compare: the league", ""]
    out.append("Mean ± standard deviation over seeds; lower is better for every column. "
               "`finished` counts the runs that did not diverge or were not refused. Scores: "
               "Wk r.m.s., VDV and MTVV of ISO 2631-1 on the body acceleration; r.m.s. "
               "dynamic tire load divided by the static tire load (ms + mu) g; time in the "
               "air; peak travel and the share of the travel limits used; valve current, "
               "peak |PL| / Ps and the mean supply power Ps |Q| in watts. A `!` marks a "
               "limit breach (any seed): travel use above 1, |PL| above Ps, a current above "
               "the valve's rating, time in the air.")
    for budget in dict.fromkeys(lg.budget):
        sub = lg[lg.budget == budget]
        out += ["", f"## Budget: {budget}" + (f", in {loop_words(loop, short=True)}"
                                              if loop else ""), ""]
        head = (["road", "controller", "finished"] + [SCORE_LABELS[k] for k in keys]
                + ["limit breaches"])
        out.append("| " + " | ".join(h.replace("|", "\\|") for h in head) + " |")
        out.append("|" + "---|" * len(head))
        for _, r in sub.iterrows():
            cells = [r.road, r.controller, f"{r.finished}/{r.runs}"]
            cells += [_cell(r[k], r[f"{k}_sd"]) + (" !" if r.get(f"breach_{_FLAG.get(k)}")
                                                   else "") for k in keys]
            cells.append(flags(r) or "none")
            out.append("| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |")
    return "\n".join(out) + "\n"


#: the score whose cell a breach marks with "!"
_FLAG = {"travel_use": "travel", "pl_peak_ratio": "pressure", "u_peak_mA": "current",
         "liftoff_time_s": "air"}


def league_html(md: str, root: str | Path | None = None) -> str:
    """The league's Markdown as a self-contained HTML page: the figures it links
    (``figures/*.png`` under ``root``) embedded as data, each still linked to its file.

    Parameters
    ----------
    md : str
        The league as Markdown (:func:`league_document` or :func:`league_markdown`).
    root : str or Path, optional
        The folder the figure links are relative to (without it, images stay links).
    """
    import base64
    import re

    from markdown_it import MarkdownIt

    body = MarkdownIt("commonmark").enable("table").render(md)
    if root is not None:
        def embed(m: re.Match) -> str:
            src = html.unescape(m.group(1))
            f = Path(root) / src
            if not (src.startswith("figures/") and f.suffix == ".png" and f.is_file()):
                return m.group(0)
            data = base64.b64encode(f.read_bytes()).decode()
            return f'src="data:image/png;base64,{data}"'

        body = re.sub(r'src="([^"]+)"', embed, body)
    css = ("body{font-family:sans-serif;margin:2em;max-width:90em}table{border-collapse:"
           "collapse;font-size:85%;margin:.8em 0}td,th{border:1px solid #bbb;padding:.2em .4em}"
           "th{background:#eee}img{max-width:100%}p{line-height:1.4}")
    return (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>"
            f"{html.escape('suspensionlab league')}</title><style>{css}</style></head><body>"
            f"{body}</body></html>\n")


def relative_figures(lg, rt=None) -> dict[str, Any]:
    """The figures relative to passive, one per budget: none without passive or without a
    controller to compare with it.

    Parameters
    ----------
    lg : pandas.DataFrame
        The league (:func:`league`).
    rt : pandas.DataFrame, optional
        The ratios with their intervals (:func:`~.verdict.ratio_table`): error bars.
    """
    ctrls = set(lg.controller)
    if "passive" not in ctrls or len(ctrls) < 2:
        return {}
    return {f"relative_{b}": (fig_relative, (lg, b, rt)) for b in dict.fromkeys(lg.budget)}


#: the bars' scores in words, with what the ratio means
BAR_LABELS = {"aw_rms": "comfort:\nWk r.m.s.", "vdv": "comfort:\nVDV",
              "tire_load_rms": "road holding:\nr.m.s. tire load", "st_peak": "peak travel"}


def fig_relative(lg, budget: str, rt=None):
    """Bars of BAR_KEYS relative to passive, per road, one bar per controller (in its colour;
    the 95 % interval over seeds as an error bar where there are several seeds).

    Parameters
    ----------
    lg : pandas.DataFrame
        The league (:func:`league`).
    budget : {"ideal", "rated"}
        The current budget shown.
    rt : pandas.DataFrame, optional
        The ratios with their intervals (:func:`~.verdict.ratio_table`).
    """
    import matplotlib.pyplot as plt

    sub = lg[lg.budget == budget].copy()
    roads = list(dict.fromkeys(sub.road))
    ctrls = [c for c in dict.fromkeys(sub.controller) if c != "passive"]
    fig, axes = plt.subplots(len(BAR_KEYS), 1, figsize=(10, 2.4 * len(BAR_KEYS)), sharex=True)
    width = 0.8 / max(1, len(ctrls))
    for ax, key in zip(np.atleast_1d(axes), BAR_KEYS):
        rel = relative_to_passive(sub, key)
        for j, c in enumerate(ctrls):
            y, lo, hi = [], [], []
            for r in roads:
                m = (sub.road == r).to_numpy() & (sub.controller == c).to_numpy()
                y.append(rel[m][0] if m.any() else np.nan)
                row = (rt[(rt.road == r) & (rt.budget == budget) & (rt.controller == c)]
                       if rt is not None and len(rt) else None)
                if row is not None and len(row) and np.isfinite(row[f"{key}_lo"].iloc[0]):
                    lo.append(row[f"{key}_ratio"].iloc[0] - row[f"{key}_lo"].iloc[0])
                    hi.append(row[f"{key}_hi"].iloc[0] - row[f"{key}_ratio"].iloc[0])
                else:
                    lo.append(0.0)
                    hi.append(0.0)
            x = np.arange(len(roads)) + (j - (len(ctrls) - 1) / 2) * width
            ax.bar(x, y, width, label=controller_label(c), color=controller_colour(c))
            if any(lo) or any(hi):
                ax.errorbar(x, y, yerr=[lo, hi], fmt="none", ecolor="k", lw=0.7, capsize=1.5)
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set_ylabel(f"{BAR_LABELS.get(key, key)}\n/ passive", fontsize=8)
        ax.set_yscale("log")
        _plain_log(ax)
        ax.grid(True, axis="y", which="both", alpha=0.3)
    ax.set_xticks(np.arange(len(roads)), roads, rotation=20, ha="right")
    np.atleast_1d(axes)[0].legend(ncol=min(5, len(ctrls)), loc="lower left",
                                  bbox_to_anchor=(0, 1.02), fontsize=8, frameon=False)
    fig.suptitle(f"scores relative to passive (budget: {budget}; log scale; below 1 is "
                 "better; bars: 95 % interval over seeds)", fontsize=10)
    fig.tight_layout()
    return fig


def _plain_log(ax, axis: str = "y") -> None:
    """Log-axis ticks as plain numbers (0.5, 1, 2), not powers of ten."""
    from matplotlib.ticker import FuncFormatter, LogLocator

    fmt = FuncFormatter(lambda v, _: f"{v:.3g}")
    for a in ([ax.yaxis] if axis == "y" else [ax.xaxis]) if axis != "both" else [ax.xaxis,
                                                                                ax.yaxis]:
        a.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        a.set_major_formatter(fmt)
        a.set_minor_formatter(FuncFormatter(lambda v, _: ""))


def fig_psd(runs: dict[str, Any], road: str):
    """Welch PSD of the body acceleration with |Wk| on a second axis.

    Parameters
    ----------
    runs : dict of str to Result
        One run per controller (:func:`spectral_runs`).
    road : str
        The road spec they ran on (the title).
    """
    import matplotlib.pyplot as plt
    from scipy.signal import welch

    fig, ax = plt.subplots(figsize=(8, 4))
    f_w, df = None, None
    for name, res in runs.items():
        fs = 1.0 / (res.t[1] - res.t[0])
        f, pxx = welch(res["as"], fs=fs, nperseg=welch_segment(res.t.size, fs))
        ax.loglog(f[1:], pxx[1:], label=controller_label(name), lw=1,
                  color=controller_colour(name))
        f_w, df = f[1:], f[1] - f[0]
    if f_w is not None:
        ax2 = ax.twinx()
        ax2.semilogx(f_w, np.abs(weighting("Wk", f_w)), "k--", lw=1, label="|Wk|")
        ax2.set_ylabel("ISO 2631-1 weighting |Wk| (dashed)")
        ax2.set_ylim(0, 1.2)
    ax.set_xlim(0.3, 100)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("PSD of body acceleration ((m/s²)²/Hz)")
    ax.set_title(f"body acceleration on {road}" + (f" (resolution {df:.3g} Hz)" if df else ""))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, ncol=2, loc="lower left")
    return fig


def transmissibility(res, signal: str) -> tuple[np.ndarray, np.ndarray]:
    """(f, |P_xy / P_xx|) from the road xr to ``signal`` ("as" or "tire": F_contact - W).

    Parameters
    ----------
    res : Result
        A run on a random road.
    signal : {"as", "tire"}
        The body acceleration (m/s^2) or the dynamic tire load F_contact - W (N).
    """
    from scipy.signal import csd, welch

    fs = 1.0 / (res.t[1] - res.t[0])
    y = res["as"] if signal == "as" else res["F_contact"] - res.params.W
    n = welch_segment(res.t.size, fs)
    f, pxx = welch(res["xr"], fs=fs, nperseg=n)
    _, pxy = csd(res["xr"], y, fs=fs, nperseg=n)
    # only where the road has content: above the ISO band Pxx -> 0 and the ratio is noise
    keep = (f > 0) & (pxx > 1e-8 * np.max(pxx))
    return f[keep], np.abs(pxy[keep] / pxx[keep])


def fig_transmissibility(runs: dict[str, Any], road: str):
    """Road-to-body-acceleration and road-to-tire-load transmissibility, one line per controller.

    Parameters
    ----------
    runs : dict of str to Result
        One run per controller (:func:`spectral_runs`).
    road : str
        The road spec they ran on (the title).
    """
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    for name, res in runs.items():
        kw = dict(label=controller_label(name), lw=1, color=controller_colour(name))
        f, h = transmissibility(res, "as")
        a1.loglog(f, h, **kw)
        f, h = transmissibility(res, "tire")
        a2.loglog(f, h, **kw)
    for ax, lab in ((a1, "body acceleration / road height ((m/s²)/m)"),
                    (a2, "dynamic tire load / road height (N/m)")):
        ax.set_xlim(0.3, 30)
        ys = [ln.get_ydata()[(ln.get_xdata() >= 0.3) & (ln.get_xdata() <= 30)]
              for ln in ax.get_lines()]
        ys = np.concatenate([y[np.isfinite(y) & (y > 0)] for y in ys]) if ys else []
        if len(ys):
            ax.set_ylim(0.5 * np.min(ys), 2.0 * np.max(ys))
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel(lab)
        ax.grid(True, which="both", alpha=0.3)
    a1.legend(fontsize=8, ncol=2)
    fig.suptitle(f"transmissibility estimated on {road} (Welch, H1 = Pxy/Pxx)")
    return fig


def _place_labels(ax, xs, ys, texts, colours) -> None:
    """Names beside their points, each moved up (display coordinates) until its box overlaps
    no label placed before it: two names never overprint, whatever the points."""
    fig = ax.figure
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    tr = ax.transData
    pts = tr.transform(np.column_stack([xs, ys]))
    placed = []
    for i in np.argsort(pts[:, 1]):
        x, y = pts[i] + (6.0, 0.0)
        t = ax.annotate(texts[i], (xs[i], ys[i]), xytext=tuple(tr.inverted().transform((x, y))),
                        textcoords="data", fontsize=7, color=colours[i], va="center")
        box = t.get_window_extent(r)
        while any(box.overlaps(b) for b in placed):
            y += box.height + 1.0
            t.set_position(tuple(tr.inverted().transform((x, y))))
            box = t.get_window_extent(r)
        if abs(y - pts[i][1]) > 2:  # a leader line to a moved name
            ax.plot([xs[i], tr.inverted().transform((x, y))[0]],
                    [ys[i], tr.inverted().transform((x, y))[1]], color="0.7", lw=0.4,
                    label="_leader")
        placed.append(box)


def fig_comfort_vs_holding(lg, rt=None):
    """Comfort against road holding, one panel per budget: Wk r.m.s. / passive against the
    r.m.s. dynamic tire load / passive (geometric mean over the ISO roads, or over all roads
    if there are none), each controller in its colour, the Pareto set joined by a line;
    without passive, the absolute scores.

    Parameters
    ----------
    lg : pandas.DataFrame
        The league (:func:`league`).
    rt : pandas.DataFrame, optional
        The ratios (:func:`~.verdict.ratio_table`); default: computed from ``lg`` is not
        possible (it needs the runs), so the absolute scores are shown.
    """
    import matplotlib.pyplot as plt

    budgets = list(dict.fromkeys(lg.budget))
    fig, axes = plt.subplots(1, len(budgets), figsize=(6.2 * len(budgets), 5), squeeze=False)
    ratios = rt is not None and len(rt) > 0
    roads, where = focus_roads(rt) if ratios else (list(dict.fromkeys(lg.road)), "")
    for ax, budget in zip(axes[0], budgets):
        if ratios:
            s = summary_rows(rt, roads, budget)
            x, y = s.tire_load_rms.to_numpy(float), s.aw_rms.to_numpy(float)
            names = list(s.controller)
            front = pareto_names(s)
        else:
            sub = lg[lg.budget == budget].groupby("controller", sort=False)[
                ["aw_rms", "tire_load_rms"]].mean()
            x, y = sub.tire_load_rms.to_numpy(float), sub.aw_rms.to_numpy(float)
            names, front = list(sub.index), []
        cols = [controller_colour(c) for c in names]
        ok = np.isfinite(x) & np.isfinite(y)
        for xi, yi, c, n, good in zip(x, y, cols, names, ok):
            if good:
                ax.scatter(xi, yi, color=c, s=40, zorder=3,
                           marker="D" if n in front else "o", edgecolors="k", linewidths=0.4)
        if len(front) > 1:
            fx = np.array([x[names.index(c)] for c in front])
            fy = np.array([y[names.index(c)] for c in front])
            o = np.argsort(fx)
            ax.plot(fx[o], fy[o], color="0.5", lw=0.8, ls="--", zorder=2,
                    label="Pareto set (within the travel and pressure limits)")
            ax.legend(fontsize=7, loc="upper right", frameon=False)
        if ratios:
            ax.axhline(1.0, color="0.6", lw=0.7)
            ax.axvline(1.0, color="0.6", lw=0.7)
        keep = [i for i in range(len(names)) if ok[i]]
        if keep:
            ax.set_xscale("log")
            ax.set_yscale("log")
            _plain_log(ax, "both")
            _place_labels(ax, x[keep], y[keep], [controller_label(names[i]) for i in keep],
                          [cols[i] for i in keep])
        ax.set_title(f"budget: {budget}", fontsize=10)
        ax.set_xlabel("road holding: r.m.s. dynamic tire load" + (" / passive" if ratios
                                                                  else " / static load")
                      + " (lower is better)")
        ax.set_ylabel("comfort: Wk r.m.s." + (" / passive" if ratios else " (m/s²)")
                      + " (lower is better)")
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle("comfort against road holding" + (f" on {where.replace('`', '')}" if where
                                                   else " (mean over the league's roads)")
                 + "; diamonds: the Pareto set", fontsize=10)
    fig.tight_layout()
    return fig


def spectral_runs(controllers, road: str, params=None,
                  gains: dict[str, str | None] | None = None, hardware: str | None = None,
                  budget: str = "ideal") -> dict[str, Any]:
    """One run per controller (seed 0, ideal budget) on ``road``, keeping the signals.

    Parameters
    ----------
    controllers : sequence of str
        The controllers.
    road : str
        A road spec (seed 0).
    params : Params, dict or path, optional
        The parameters (default: the calibrated defaults).
    gains : dict of str to str, optional
        Controller -> the preset of its gains in the league (its ideal-budget runs'), laid
        over ``params``.
    hardware : str, optional
        The league's ECU loop (a profile of :data:`~.run.LOOPS`): each run is the league's
        own run of ``budget`` (:func:`~.run.simulate_job`); None: the continuous loop, as
        always.
    budget : {"ideal", "rated"}
        The budget of the runs in an ECU loop.
    """
    sp = parse_road_spec(road)
    base = params if isinstance(params, Params) else None
    out = {}
    if hardware is not None:
        for c in controllers:
            job = Job(c, sp.text, 0, budget, sp.default_t_end(),
                      preset=(gains or {}).get(c), hardware=hardware)
            try:
                out[c] = simulate_job(job, base)
            except (SimulationError, ValueError, TypeError):
                continue  # reported in the league as diverged/refused
        return out
    for c in controllers:
        prm = params
        preset = (gains or {}).get(c)
        if preset:
            prm = (base or Params()).replace(**preset_gains(preset))
        try:
            out[c] = simulate(c, road=sp.build(0), t_end=sp.default_t_end(), params=prm,
                              dt_out=1e-3)
        except (SimulationError, ValueError):
            continue  # reported in the league as diverged/refused
    return out


FULL_CAR_HEADER = (
    "# suspensionlab compare --vehicle full: the league\n\nComfort at the driver's seat "
    "point (ISO 2631-1 Wk, vertical); road holding, travel and current: the worst of the "
    "four corners; supply power: the sum (docs/vehicle.md).")


def league_loop(df) -> str | None:
    """The loop of a league's rows (their ``loop``; None if they do not say).

    Parameters
    ----------
    df : pandas.DataFrame
        The runs (:func:`suspensionlab.compare`).
    """
    if "loop" not in df or not len(df):
        return None
    return ", ".join(dict.fromkeys(str(x) for x in df.loop))


def _gains_section(df) -> list[str]:
    if "gains" not in df:
        return []
    g = df.dropna(subset=["gains"]).groupby(["controller", "budget"], sort=False)["gains"].first()
    if g.empty:
        return []
    tuned = g[g != "hand"]
    out = ["## Gains", ""]
    loop = league_loop(df)
    if len(tuned):
        out.append("Each controller runs at its **tuned gains** where a tuning study shipped "
                   "them (presets of `suspensionlab tune` in the 1 kHz ECU loop, on the "
                   "NAC's roads and constraints: docs/baselines.md, docs/hardware.md), and at "
                   "its hand-picked gains otherwise; `--gains hand` runs every controller at "
                   "its hand-picked gains (the paper's for the NAC)."
                   + (f" Every run here is in {loop_words(loop)}." if loop and "," not in loop
                      else ""))
        bad = mismatch_line(df)
        if bad:
            out += ["", f"**Not in the loop they were tuned in:** {bad}."]
        other = _budget_mismatches(df)
        if other:
            out += ["", other]
        if loop and loop != "continuous":
            hand: dict[str, list[str]] = {}
            for (c, b), x in g.items():
                if c != "passive" and x == "hand":
                    hand.setdefault(c, []).append(b)
            if hand:
                out += ["", "At hand-picked gains (chosen for the continuous loop; no tuned "
                        "preset for the budget) in this ECU loop: "
                        + ", ".join(f"{c} ({', '.join(b)})" for c, b in hand.items()) + "."]
    else:
        out.append("Every controller runs at its hand-picked gains (`--gains hand`, or "
                   "`--params`); the default league (`--gains tuned`) runs each at its tuned "
                   "preset (docs/baselines.md).")
    out += ["", "| controller | ideal | rated |", "|---|---|---|"]
    for c in dict.fromkeys(df.controller):
        cells = [str(g.get((c, b), "-")) for b in ("ideal", "rated")]
        out.append(f"| {c} | " + " | ".join(
            "hand-picked" if x == "hand" else (f"`{x}`" if x != "-" else x) for x in cells)
            + " |")
    return out + [""]


def _budget_mismatches(df) -> str:
    """One line naming the presets run at a budget other than the one they were tuned for
    (the NAC's rated preset serves both budgets), "" if none."""
    seen = []
    for g, b in dict.fromkeys(zip(df.gains, df.budget)):
        if not isinstance(g, str) or g == "hand":
            continue
        try:
            hw = preset_hardware(g)
        except ValueError:  # a broken provenance: the Gains table names the preset anyway
            continue
        if hw is not None and (hw.u_max_mA is None) != (b == "ideal"):
            seen.append(f"`{g}` (tuned with the current "
                        + ("unlimited" if hw.u_max_mA is None else "at its rating")
                        + f", run here at the {b} budget)")
    return "Tuned for the other budget: " + ", ".join(seen) + "." if seen else ""


def league_document(df, lg, rt, figures: dict[str, str], prov: dict[str, Any] | None = None,
                    params: Params | None = None) -> str:
    """The whole ``league.md``: the provenance, the verdict, the record's resolution, the
    gains, per budget and road the ranked ratios to passive with their 95 % intervals, the
    Pareto set and the limit breaches, the figures and the absolute scores.

    Parameters
    ----------
    df : pandas.DataFrame
        The runs (:func:`suspensionlab.compare`).
    lg : pandas.DataFrame
        The league (:func:`league`).
    rt : pandas.DataFrame
        The ratios (:func:`~.verdict.ratio_table`; may be empty without passive).
    figures : dict of str to str
        Figure name -> its PNG's path relative to the league folder (its SVG beside it).
    prov : dict, optional
        The provenance (:func:`suspensionlab.infra.version.provenance`).
    params : Params, optional
        The league's parameters (the current rating, the body mode).
    """
    prm = params or Params()
    rating = rated_current_mA(prm)
    loop = league_loop(df)
    out = ["# suspensionlab compare: the league", "",
           "**Provenance.** " + provenance_line(prov) + ".", ""]
    if loop:
        out += [f"**Loop.** Every run is in {loop_words(loop)}"
                + (" (`--hardware ideal`)." if loop == "continuous" else
                   f" (`--hardware {loop}`; passive, which samples nothing, runs as the "
                   "tuner's passive reference; the sensor noise is seeded with the road's "
                   "seed)."), ""]
    out += ["## Verdict", "", verdict(rt, rating), ""]
    iso = [r for r in dict.fromkeys(df.road) if str(r).lower().startswith("iso")]
    if iso:
        out += ["## What the records resolve", ""]
        for r in iso:
            t_end = float(df[df.road == r].t_end_s.iloc[0])
            n_seeds = int(df[df.road == r].seed.nunique())
            q = record_resolution(t_end, 1000.0, prm)
            out.append(f"- `{r}`: {q['t_end_s']:g} s per record, {n_seeds} seed(s). The "
                       f"spectra (Welch, Hann window, {q['segment_s']:g}-s segments, 50 % "
                       f"overlap, {q['averages']} averages) resolve {q['df_hz']:.3g} Hz; the "
                       f"body mode sqrt(Ks / ms) / 2 pi = {q['f_body_hz']:.2f} Hz lies "
                       f"{q['body_bins']:.0f} bins up. The scores use the whole record "
                       f"(resolution 1 / T = {q['record_df_hz']:.3g} Hz)."
                       + (" Too short to resolve the body mode: lengthen it (`:len=`)."
                          if q["body_bins"] < 4 else ""))
        out.append("")
    out += _gains_section(df)
    if len(rt):
        out += ["## Ranking, ratios to passive and limit breaches", "",
                "Each score divided by the passive suspension's on the same road, seed and "
                "budget, averaged over the seeds, with its 95 % interval (Student's t over "
                "the seeds; none for one seed); lower is better. `rank` orders by comfort "
                "(Wk r.m.s. / passive) the controllers that finished every run within the "
                "travel and pressure limits; the others follow in parentheses. **Bold** "
                "names and `Pareto: yes` are the Pareto set of comfort against road holding "
                "(no other controller within the limits has both a lower Wk r.m.s. and a "
                "lower tire load). Limit breaches (any seed; the value flagged `!`): "
                + "; ".join(BREACHES.values()) + f" (the rating: {rating:.3g} mA).", ""]
        for budget in dict.fromkeys(rt.budget):
            out += [f"### Budget: {budget}" + (f", in {loop_words(loop, short=True)}"
                                               if loop else ""), ""]
            for road in dict.fromkeys(rt[rt.budget == budget].road):
                out += [f"#### {road}", ""] + ratio_markdown(rt, budget, road) + [""]
    if figures:
        out += ["## Figures", ""]
        for name, png in figures.items():
            svg = png[:-4] + ".svg"
            out += [f"### {FIGURE_TITLES.get(name.split('_')[0], name)}"
                    + (f" ({name.split('_', 1)[1]})" if "_" in name and
                       name.startswith("relative") else ""), "",
                    f"[![{name}]({png})]({png})", "", f"Files: [{png}]({png}), [SVG]({svg}).",
                    ""]
    out += [league_markdown(lg, loop=loop).replace("# suspensionlab compare: the league",
                                        "## Absolute scores", 1).replace("\n## Budget",
                                                                         "\n### Budget")]
    return "\n".join(out).rstrip("\n") + "\n"


FIGURE_TITLES = {"relative": "Scores relative to passive", "psd": "Body acceleration spectra",
                 "transmissibility": "Transmissibility",
                 "comfort": "Comfort against road holding"}


def write_league(df, out: str | Path, params=None,
                 vehicle: str = "quarter") -> dict[str, Path]:
    """Write the league files and figures of ``df`` (rows of :func:`compare`) into ``out``
    (for the full car, without the quarter car's spectral figures).

    Parameters
    ----------
    df : pandas.DataFrame
        The runs, one row each (:func:`suspensionlab.compare`).
    out : str or Path
        The output folder (claimed for ``compare``: :mod:`suspensionlab.infra.outdir`).
    params : Params, dict or path, optional
        The parameters of the spectral runs.
    vehicle : {"quarter", "full"}
        The vehicle the runs are of.
    """

    prm = params if isinstance(params, Params) else None
    rating = rated_current_mA(prm or Params())
    lg = league(df, rating)
    rt = ratio_table(df, rating) if vehicle != "full" else ratio_table(df.iloc[:0], rating)
    prov = provenance()
    names = ["runs.csv", "league.csv", "league.md", "league.html"]
    figs = relative_figures(lg, rt)
    figs["comfort_vs_holding"] = (fig_comfort_vs_holding, (lg, rt))
    iso = [r for r in dict.fromkeys(df.road) if r.lower().startswith("iso")]
    # the spectra run the ideal budget: the gains of the ideal rows (a rated-only league: its
    # rated gains, which the spectra then run with the valve unlimited)
    spec_budget = "ideal" if (df.budget == "ideal").any() else df.budget.iloc[0]
    gains = ({c: g for c, g in df[df.budget == spec_budget].groupby("controller")[
        "gains"].first().items() if g != "hand"} if "gains" in df else {})
    # a league is replaced as a whole or not at all: built in a temporary sibling, swapped in
    with outdir.command_output(out, "compare", whole=True) as out, \
            outdir.staged(out, "compare") as stage:
        loop = league_loop(df)
        ecu = loop if loop and loop != "continuous" and "," not in loop else None
        spectral = (spectral_runs(list(dict.fromkeys(df.controller)), iso[0], params, gains,
                                  hardware=ecu, budget=spec_budget)
                    if iso and vehicle != "full" else {})
        if spectral:
            figs["psd"] = (fig_psd, (spectral, iso[0]))
            figs["transmissibility"] = (fig_transmissibility, (spectral, iso[0]))
        if vehicle == "full":
            md = league_markdown(lg).replace("# suspensionlab compare: the league",
                                             FULL_CAR_HEADER, 1)
            md = md.replace("\n\n", f"\n\n**Provenance.** {provenance_line(prov)}.\n\n", 1)
        else:
            md = league_document(df, lg, rt, {k: f"figures/{k}.png" for k in figs}, prov, prm)
        (stage / "figures").mkdir(exist_ok=True)
        for k, (fn, args) in figs.items():
            save_both(fn(*args), stage / "figures" / k)
        outdir.atomic_write(stage / "runs.csv", lambda f: df.to_csv(f, index=False))
        outdir.atomic_write(stage / "league.csv", lambda f: lg.to_csv(f, index=False))
        outdir.atomic_write(stage / "league.md", lambda f: f.write(md))
        outdir.atomic_write(stage / "league.html", lambda f: f.write(league_html(md, stage)))
    written = {n: out / n for n in names}
    written.update({k: out / "figures" / f"{k}.png" for k in figs})
    return written


def league(df, rating_mA: float | None = None):
    """Mean and spread (standard deviation over seeds; 0 for one seed) of every score per
    controller, road and budget, with the number of runs and of finished runs, the limit
    breaches (``breach_<name>``: any run breached, :data:`~.verdict.BREACHES`) and the worst
    value of each flagged score (``<key>_max``).

    Parameters
    ----------
    df : pandas.DataFrame
        The runs, one row each (:func:`suspensionlab.compare`).
    rating_mA : float, optional
        The valve's rated current, mA (default: that of the default parameters).
    """
    keys = ["controller", "road", "budget"]
    runs = breach_columns(df, rating_mA)
    g = runs.groupby(keys, sort=False)
    mean = g[list(SCORE_KEYS)].mean()
    std = g[list(SCORE_KEYS)].std(ddof=0).fillna(0.0)
    out = mean.join(std.add_suffix("_sd"))
    flagged = [k for k in ("travel_use", "pl_peak_ratio", "u_peak_mA", "liftoff_time_s")
               if k in runs]  # the full car scores its corners under other names
    out = out.join(g[flagged].max().add_suffix("_max"))
    out = out.join(g[[f"breach_{b}" for b in BREACHES]].any())
    out["runs"] = g.size()
    out["finished"] = g["status"].apply(lambda s: int((s == "ok").sum()))
    # why a run did not finish (refused, diverged): its first reason, on the row itself
    out["why"] = g[["status", "detail"]].apply(
        lambda r: next((f"{s}: {d}" for s, d in zip(r.status, r.detail) if s != "ok"), ""))
    return out.reset_index()


def relative_to_passive(lg, key: str) -> np.ndarray:
    """Each row's mean ``key`` divided by the passive suspension's on the same road and
    budget (NaN where passive was not run).

    Parameters
    ----------
    lg : pandas.DataFrame
        The league (:func:`league`).
    key : str
        The score.
    """
    base = lg[lg.controller == "passive"].set_index(["road", "budget"])[key]
    return lg[key].to_numpy() / np.array([base.get((r, b), np.nan)
                                          for r, b in zip(lg.road, lg.budget)])
