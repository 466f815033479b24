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
from ...infra import outdir
from ...road.events import parse_road_spec
from ...scoring.comfort import weighting
from ...scoring.scores import SCORE_KEYS, SCORE_LABELS
from ...sim.results import SimulationError

#: the scores the league table shows, in order
TABLE_KEYS = ("aw_rms", "vdv", "mtvv", "tire_load_rms", "liftoff_time_s", "st_peak",
              "travel_use", "u_rms_mA", "u_peak_mA", "pl_peak_ratio", "hydraulic_power_W")
BAR_KEYS = ("aw_rms", "vdv", "tire_load_rms", "st_peak")


def _cell(mean: float, sd: float) -> str:
    if not np.isfinite(mean):
        return "-"
    txt = f"{mean:.4g}"
    return txt + (f" ± {sd:.2g}" if sd > 0 else "")


def league_markdown(lg, keys: tuple[str, ...] = TABLE_KEYS) -> str:
    """The league as Markdown: one table per budget, one row per road and controller, one
    column per score in ``keys``.

    Parameters
    ----------
    lg : pandas.DataFrame
        The league (:func:`league`).
    keys : tuple of str
        The score columns shown.
    """
    out = ["# suspensionlab compare: the league", ""]
    out.append("Mean ± standard deviation over seeds; lower is better for every column. "
               "`finished` counts the runs that did not diverge or were not refused. Scores: "
               "Wk r.m.s., VDV and MTVV of ISO 2631-1 on the body acceleration; r.m.s. "
               "dynamic tire load / static load W; time in the air; peak travel and the share "
               "of the travel limits used; valve current, peak |PL| / Ps and the mean supply "
               "power Ps |Q|.")
    for budget in dict.fromkeys(lg.budget):
        sub = lg[lg.budget == budget]
        out += ["", f"## Budget: {budget}", ""]
        head = ["road", "controller", "finished"] + [SCORE_LABELS[k] for k in keys]
        out.append("| " + " | ".join(h.replace("|", "\\|") for h in head) + " |")
        out.append("|" + "---|" * len(head))
        for _, r in sub.iterrows():
            cells = [r.road, r.controller, f"{r.finished}/{r.runs}"]
            cells += [_cell(r[k], r[f"{k}_sd"]) for k in keys]
            out.append("| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |")
    return "\n".join(out) + "\n"


def league_html(md: str) -> str:
    """The league's Markdown as a self-contained HTML page.

    Parameters
    ----------
    md : str
        The league as Markdown (:func:`league_markdown`).
    """
    from markdown_it import MarkdownIt

    body = MarkdownIt("commonmark").enable("table").render(md)
    css = ("body{font-family:sans-serif;margin:2em}table{border-collapse:collapse;"
           "font-size:85%}td,th{border:1px solid #bbb;padding:.2em .4em}th{background:#eee}")
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>"
            f"{html.escape('suspensionlab league')}</title><style>{css}</style></head><body>"
            f"{body}</body></html>\n")


def relative_figures(lg) -> dict[str, Any]:
    """The figures relative to passive, one per budget: none without passive or without a
    controller to compare with it.

    Parameters
    ----------
    lg : pandas.DataFrame
        The league (:func:`league`).
    """
    ctrls = set(lg.controller)
    if "passive" not in ctrls or len(ctrls) < 2:
        return {}
    return {f"relative_{b}": (fig_relative, (lg, b)) for b in dict.fromkeys(lg.budget)}


def fig_relative(lg, budget: str):
    """Bars of BAR_KEYS relative to passive, per road, one bar per controller.

    Parameters
    ----------
    lg : pandas.DataFrame
        The league (:func:`league`).
    budget : {"ideal", "rated"}
        The current budget shown.
    """
    import matplotlib.pyplot as plt

    sub = lg[lg.budget == budget].copy()
    roads = list(dict.fromkeys(sub.road))
    ctrls = [c for c in dict.fromkeys(sub.controller) if c != "passive"]
    fig, axes = plt.subplots(len(BAR_KEYS), 1, figsize=(9, 2.3 * len(BAR_KEYS)), sharex=True)
    width = 0.8 / max(1, len(ctrls))
    for ax, key in zip(np.atleast_1d(axes), BAR_KEYS):
        rel = relative_to_passive(sub, key)
        for j, c in enumerate(ctrls):
            vals = [rel[(sub.road == r).to_numpy() & (sub.controller == c).to_numpy()]
                    for r in roads]
            y = [v[0] if v.size else np.nan for v in vals]
            ax.bar(np.arange(len(roads)) + (j - (len(ctrls) - 1) / 2) * width, y, width,
                   label=c)
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set_ylabel(f"{key}\n/ passive")
        ax.grid(True, axis="y", alpha=0.3)
    ax.set_xticks(np.arange(len(roads)), roads, rotation=20, ha="right")
    np.atleast_1d(axes)[0].legend(ncol=min(6, len(ctrls)), loc="lower left",
                                  bbox_to_anchor=(0, 1.02), fontsize=8, frameon=False)
    fig.suptitle(f"scores relative to passive (budget: {budget}); below 1 is better", y=1.04)
    return fig


def fig_psd(runs: dict[str, Any], road: str):
    """Welch PSD of the body acceleration with |Wk|^2 scaled onto the axis.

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
    f_w = None
    for name, res in runs.items():
        fs = 1.0 / (res.t[1] - res.t[0])
        f, pxx = welch(res["as"], fs=fs, nperseg=min(res.t.size, 4096))
        ax.loglog(f[1:], pxx[1:], label=name, lw=1)
        f_w = f[1:]
    if f_w is not None:
        ax2 = ax.twinx()
        ax2.semilogx(f_w, np.abs(weighting("Wk", f_w)), "k--", lw=1, label="|Wk|")
        ax2.set_ylabel("|Wk| (dashed)")
        ax2.set_ylim(0, 1.2)
    ax.set_xlim(0.3, 100)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("PSD of body acceleration ((m/s^2)^2/Hz)")
    ax.set_title(f"body acceleration on {road}")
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
    n = min(res.t.size, 4096)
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

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    for name, res in runs.items():
        f, h = transmissibility(res, "as")
        a1.loglog(f, h, label=name, lw=1)
        f, h = transmissibility(res, "tire")
        a2.loglog(f, h, label=name, lw=1)
    for ax, lab in ((a1, "body acceleration / road ((m/s^2)/m)"),
                    (a2, "dynamic tire load / road (N/m)")):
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


def fig_comfort_vs_holding(lg):
    """Wk r.m.s. against r.m.s. tire load / W, per controller, averaged over the roads.

    Parameters
    ----------
    lg : pandas.DataFrame
        The league (:func:`league`).
    """
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 5))
    colours = {c: f"C{i % 10}" for i, c in enumerate(dict.fromkeys(lg.controller))}
    for budget, marker in zip(dict.fromkeys(lg.budget), "os^"):
        sub = lg[lg.budget == budget].groupby("controller", sort=False)[
            ["aw_rms", "tire_load_rms"]].mean()
        for c, r in sub.iterrows():
            ax.scatter(r.tire_load_rms, r.aw_rms, marker=marker, color=colours[c],
                       label=c if budget == lg.budget.iloc[0] else None)
            ax.annotate(f"{c} ({budget})", (r.tire_load_rms, r.aw_rms), fontsize=7,
                        xytext=(3, 3), textcoords="offset points")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False,
              title="o ideal, s rated", title_fontsize=7)
    ax.set_xlabel("r.m.s. dynamic tire load / W (road holding; lower is better)")
    ax.set_ylabel("Wk r.m.s. (m/s^2; comfort; lower is better)")
    ax.grid(True, alpha=0.3)
    ax.set_title("comfort against road holding (mean over the league's roads)")
    return fig


def spectral_runs(controllers, road: str, params=None) -> dict[str, Any]:
    """One run per controller (seed 0, ideal budget) on ``road``, keeping the signals.

    Parameters
    ----------
    controllers : sequence of str
        The controllers.
    road : str
        A road spec (seed 0).
    params : Params, dict or path, optional
        The parameters (default: the calibrated defaults).
    """

    sp = parse_road_spec(road)
    out = {}
    for c in controllers:
        try:
            out[c] = simulate(c, road=sp.build(0), t_end=sp.default_t_end(), params=params,
                              dt_out=1e-3)
        except (SimulationError, ValueError):
            continue  # reported in the league as diverged/refused
    return out


FULL_CAR_HEADER = (
    "# suspensionlab compare --vehicle full: the league\n\nComfort at the driver's seat "
    "point (ISO 2631-1 Wk, vertical); road holding, travel and current: the worst of the "
    "four corners; supply power: the sum (docs/vehicle.md).")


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

    lg = league(df)
    md = league_markdown(lg)
    if vehicle == "full":
        md = md.replace("# suspensionlab compare: the league", FULL_CAR_HEADER, 1)
    names = ["runs.csv", "league.csv", "league.md", "league.html"]
    figs = relative_figures(lg)
    figs["comfort_vs_holding"] = (fig_comfort_vs_holding, (lg,))
    # a league is replaced as a whole or not at all: built in a temporary sibling, swapped in
    with outdir.command_output(out, "compare", whole=True) as out, \
            outdir.staged(out, "compare") as stage:
        iso = [r for r in dict.fromkeys(df.road) if r.lower().startswith("iso")]
        spectral = (spectral_runs(list(dict.fromkeys(df.controller)), iso[0], params)
                    if iso and vehicle != "full" else {})
        if spectral:
            figs["psd"] = (fig_psd, (spectral, iso[0]))
            figs["transmissibility"] = (fig_transmissibility, (spectral, iso[0]))
        outdir.atomic_write(stage / "runs.csv", lambda f: df.to_csv(f, index=False))
        outdir.atomic_write(stage / "league.csv", lambda f: lg.to_csv(f, index=False))
        outdir.atomic_write(stage / "league.md", lambda f: f.write(md))
        outdir.atomic_write(stage / "league.html", lambda f: f.write(league_html(md)))
        (stage / "figures").mkdir(exist_ok=True)
        for k, (fn, args) in figs.items():
            save_both(fn(*args), stage / "figures" / k)
    written = {n: out / n for n in names}
    written.update({k: out / "figures" / f"{k}.png" for k in figs})
    return written


def league(df):
    """Mean and spread (standard deviation over seeds; 0 for one seed) of every score per
    controller, road and budget, with the number of runs and of finished runs.

    Parameters
    ----------
    df : pandas.DataFrame
        The runs, one row each (:func:`suspensionlab.compare`).
    """
    keys = ["controller", "road", "budget"]
    g = df.groupby(keys, sort=False)
    mean = g[list(SCORE_KEYS)].mean()
    std = g[list(SCORE_KEYS)].std(ddof=0).fillna(0.0)
    out = mean.join(std.add_suffix("_sd"))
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
