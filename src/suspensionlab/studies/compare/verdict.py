"""What the league says: each score as a ratio to passive with its 95 % interval over seeds,
the limit breaches, a ranking, the Pareto set of comfort against road holding and a verdict
in words (``league.md`` and ``league.html``, :mod:`suspensionlab.studies.compare.league`).

Ratios are paired: each run is divided by the passive run on the same road, seed and budget
(the same road profile), and the ratios are averaged over seeds; the 95 % interval is
Student's t on those ratios (mean +- t(0.975, n - 1) s / sqrt(n)), none for one seed.

Limit breaches (:data:`BREACHES`), flagged per run and reported if any seed breaches:

- ``travel``: travel use above 1 (ST past ST_C or ST_E, eq. 8);
- ``pressure``: peak |PL| above Ps (``pl_peak_ratio`` > 1; the actuator cannot make it);
- ``current``: peak valve current above the rated current (:func:`rated_current_mA`; only an
  ``ideal``-budget run can, the ``rated`` budget clips it);
- ``air``: time in the air (the wheel off the road) above 0.

The ranking (per road and budget) is by comfort (Wk r.m.s. / passive) among the controllers
that finished every run inside the travel and pressure limits; the others follow, marked.
The Pareto set holds those controllers (passive included) that no other beats in both
comfort and road holding (r.m.s. dynamic tire load / passive).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...model.params import Params
from ...model.valve import rated_current_mA
from .run import loop_words

#: scores shown as ratios to passive (lower is better for each)
RATIO_KEYS = ("aw_rms", "vdv", "tire_load_rms", "st_peak")
#: scores shown in their own units
ABSOLUTE_KEYS = ("u_peak_mA", "pl_peak_ratio", "liftoff_time_s", "travel_use")
#: the limit breaches: name -> words for a table's flag
BREACHES = {"travel": "travel past its limits (travel use > 1)",
            "pressure": "|PL| above the supply pressure Ps",
            "current": "current above the valve's rating",
            "air": "wheel in the air"}
#: breaches that take a controller out of the ranking and the Pareto set (the current and
#: the time in the air are flagged: an ideal budget allows the current by definition, and the
#: time in the air is a road-holding outcome the tire-load ratio already carries)
DISQUALIFYING = ("travel", "pressure")
WORDS = {"aw_rms": "comfort (Wk r.m.s.)", "vdv": "VDV", "tire_load_rms":
         "road holding (r.m.s. dynamic tire load)", "st_peak": "peak travel"}


def breach_columns(df, rating_mA: float | None = None):
    """Per run: a boolean column ``breach_<name>`` for each of :data:`BREACHES`.

    Parameters
    ----------
    df : pandas.DataFrame
        The runs (:func:`suspensionlab.compare`).
    rating_mA : float, optional
        The valve's rated current, mA (default: :func:`rated_current_mA` of the defaults).
    """
    rating = rated_current_mA(Params()) if rating_mA is None else float(rating_mA)
    out = df.copy()
    ok = (out["status"] == "ok").to_numpy()

    def over(key: str, limit: float) -> np.ndarray:
        v = out[key].to_numpy(dtype=float) if key in out else np.full(len(out), np.nan)
        return ok & (np.nan_to_num(v, nan=-np.inf) > limit)

    out["breach_travel"] = over("travel_use", 1.0)
    out["breach_pressure"] = over("pl_peak_ratio", 1.0)
    out["breach_current"] = over("u_peak_mA", rating * (1 + 1e-6))
    out["breach_air"] = over("liftoff_time_s", 0.0)
    return out


def _interval(x: np.ndarray) -> tuple[float, float, float]:
    from scipy.stats import t as student

    x = x[np.isfinite(x)]
    if x.size == 0:
        return math.nan, math.nan, math.nan
    m = float(x.mean())
    if x.size < 2:
        return m, math.nan, math.nan
    h = float(student.ppf(0.975, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size))
    return m, m - h, m + h


def ratio_table(df, rating_mA: float | None = None):
    """One row per controller, road and budget: each of :data:`RATIO_KEYS` as a ratio to
    passive (``<key>_ratio`` with ``<key>_lo``, ``<key>_hi``: the 95 % interval over seeds),
    the means of :data:`ABSOLUTE_KEYS`, the runs, the seeds, the breaches (``breach_<name>``:
    any run breached, ``breach_<name>_max``: the worst value) and the gains column if the
    runs carry one; ``rank`` and ``pareto`` per road and budget (:func:`rank_and_pareto`).
    Empty without passive runs.

    Parameters
    ----------
    df : pandas.DataFrame
        The runs (:func:`suspensionlab.compare`).
    rating_mA : float, optional
        The valve's rated current, mA.
    """
    import pandas as pd

    runs = breach_columns(df, rating_mA)
    base = runs[runs.controller == "passive"].set_index(["road", "budget", "seed"])
    if base.empty:
        return pd.DataFrame()
    rows = []
    for (c, road, budget), g in runs.groupby(["controller", "road", "budget"], sort=False):
        ok = g[g.status == "ok"]
        row: dict[str, Any] = {"controller": c, "road": road, "budget": budget,
                               "runs": len(g), "finished": len(ok), "seeds": g.seed.nunique()}
        for k in RATIO_KEYS:
            den = np.array([base[k].get((road, budget, s), np.nan) for s in ok.seed], float)
            # a score passive does not have (0, e.g. no time in the air on a short road) has
            # no ratio: NaN, which the interval and the ranking skip, rather than inf
            with np.errstate(divide="ignore", invalid="ignore"):
                r = ok[k].to_numpy(dtype=float) / den
            r[~np.isfinite(r)] = np.nan
            row[f"{k}_ratio"], row[f"{k}_lo"], row[f"{k}_hi"] = _interval(r)
        for k in ABSOLUTE_KEYS:
            row[k] = float(ok[k].mean()) if len(ok) else math.nan
            row[f"{k}_max"] = float(ok[k].max()) if len(ok) else math.nan
        for b in BREACHES:
            row[f"breach_{b}"] = bool(g[f"breach_{b}"].any())
        if "gains" in g:
            row["gains"] = str(g["gains"].iloc[0])
        if "loop" in g:
            row["loop"] = str(g["loop"].iloc[0])
        rows.append(row)
    return rank_and_pareto(pd.DataFrame(rows))


def rank_and_pareto(rt):
    """Add ``admissible``, ``rank`` (1 = most comfortable admissible controller; the others
    after them) and ``pareto`` (non-dominated in comfort and road holding among the
    admissible) per road and budget.

    Parameters
    ----------
    rt : pandas.DataFrame
        Rows of :func:`ratio_table` before ranking.
    """
    rt = rt.copy()
    dq = np.zeros(len(rt), bool)
    for b in DISQUALIFYING:
        dq |= rt[f"breach_{b}"].to_numpy(bool)
    rt["admissible"] = (rt.finished == rt.runs).to_numpy() & ~dq & np.isfinite(
        rt.aw_rms_ratio.to_numpy(float))
    rt["rank"] = 0
    rt["pareto"] = False
    for _, g in rt.groupby(["road", "budget"], sort=False):
        order = g.assign(_adm=~g.admissible, _aw=g.aw_rms_ratio.fillna(np.inf)).sort_values(
            ["_adm", "_aw"], kind="stable").index
        rt.loc[order, "rank"] = np.arange(1, len(order) + 1)
        adm = g[g.admissible]
        y = adm[["aw_rms_ratio", "tire_load_rms_ratio"]].to_numpy(float)
        for i, idx in enumerate(adm.index):
            dominated = np.any(np.all(y <= y[i], axis=1) & np.any(y < y[i], axis=1))
            rt.loc[idx, "pareto"] = not dominated
    return rt


def flags(row) -> str:
    """The breaches of a row of :func:`ratio_table` (or :func:`league`) in words, "" if none.

    Parameters
    ----------
    row : mapping
        A row with ``breach_<name>`` entries (and ``u_peak_mA_max``, ``travel_use_max``,
        ``pl_peak_ratio_max``, ``liftoff_time_s_max`` where known, to give the worst value).
    """
    out = []
    get = row.get if hasattr(row, "get") else lambda k, d=None: getattr(row, k, d)
    if get("breach_travel", False):
        out.append(f"travel {get('travel_use_max', math.nan):.2f} x limit")
    if get("breach_pressure", False):
        out.append(f"|PL| {get('pl_peak_ratio_max', math.nan):.2f} x Ps")
    if get("breach_current", False):
        out.append(f"current {get('u_peak_mA_max', math.nan):.3g} mA > rating")
    if get("breach_air", False):
        out.append(f"{get('liftoff_time_s_max', math.nan):.3g} s in the air")
    return "; ".join(out)


def _r(row, key: str) -> str:
    m, lo, hi = row[f"{key}_ratio"], row[f"{key}_lo"], row[f"{key}_hi"]
    if not np.isfinite(m):
        return "-"
    return f"{m:.3g}" + (f" [{lo:.3g}, {hi:.3g}]" if np.isfinite(lo) else "")


def ratio_markdown(rt, budget: str, road: str) -> list[str]:
    """The ranked table of one road and budget as Markdown lines.

    Parameters
    ----------
    rt : pandas.DataFrame
        :func:`ratio_table`.
    budget : str
        The budget.
    road : str
        The road spec.
    """
    g = rt[(rt.budget == budget) & (rt.road == road)].sort_values("rank")
    head = ["rank", "controller", "gains", "finished", "Wk r.m.s. / passive [95 %]",
            "VDV / passive", "tire load / passive", "peak travel / passive", "travel use",
            "peak current (mA)", "peak \\|PL\\| / Ps", "time in the air (s)", "Pareto",
            "limit breaches"]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for _, r in g.iterrows():
        rank = str(int(r["rank"])) if r.admissible else f"({int(r['rank'])})"
        cells = [rank, f"**{r.controller}**" if r.pareto else r.controller,
                 r.get("gains", "hand") or "hand", f"{r.finished}/{r.runs}",
                 _r(r, "aw_rms"), _r(r, "vdv"), _r(r, "tire_load_rms"), _r(r, "st_peak"),
                 _num(r.travel_use_max, "{:.2f}", r.breach_travel),
                 _num(r.u_peak_mA_max, "{:.3g}", r.breach_current),
                 _num(r.pl_peak_ratio_max, "{:.2f}", r.breach_pressure),
                 _num(r.liftoff_time_s_max, "{:.3g}", r.breach_air),
                 "yes" if r.pareto else "", flags(r).replace("|", "\\|") or "none"]
        out.append("| " + " | ".join(str(c) for c in cells) + " |")
    return out


def _num(v: float, fmt: str, breach: bool) -> str:
    if not np.isfinite(v):
        return "-"
    return f"**{fmt.format(v)} !**" if breach else fmt.format(v)


def focus_roads(rt) -> tuple[list[str], str]:
    """The roads the verdict speaks of: the ISO 8608 roads (comfort on random roads is what
    Wk r.m.s. measures), else every road; with their description in words.

    Parameters
    ----------
    rt : pandas.DataFrame
        :func:`ratio_table`.
    """
    iso = [r for r in dict.fromkeys(rt.road) if str(r).lower().startswith("iso")]
    if iso:
        return iso, "the ISO 8608 road" + ("s " if len(iso) > 1 else " ") + ", ".join(
            f"`{r}`" for r in iso)
    roads = list(dict.fromkeys(rt.road))
    return roads, "the league's roads (geometric mean over " + ", ".join(
        f"`{r}`" for r in roads) + ")"


def summary_rows(rt, roads: list[str], budget: str):
    """Per controller: the geometric mean over ``roads`` of each ratio, the worst current,
    travel use and |PL| / Ps, and whether it is admissible on every road.

    Parameters
    ----------
    rt : pandas.DataFrame
        :func:`ratio_table`.
    roads : list of str
        The roads folded.
    budget : str
        The budget.
    """
    import pandas as pd

    g = rt[(rt.budget == budget) & rt.road.isin(roads)]
    rows = []
    for c, h in g.groupby("controller", sort=False):
        row = {"controller": c, "admissible": bool(h.admissible.all()),
               "breaches": "; ".join(f"{f} on `{r.road}`" for _, r in h.iterrows()
                                     if (f := flags(r)))}
        for k in RATIO_KEYS:
            v = h[f"{k}_ratio"].to_numpy(float)
            row[k] = float(np.exp(np.mean(np.log(v)))) if np.all(v > 0) else math.nan
            row[f"{k}_lo"] = float(h[f"{k}_lo"].iloc[0]) if len(h) == 1 else math.nan
            row[f"{k}_hi"] = float(h[f"{k}_hi"].iloc[0]) if len(h) == 1 else math.nan
        for k in ("u_peak_mA_max", "travel_use_max", "pl_peak_ratio_max"):
            row[k] = float(h[k].max())
        row["seeds"] = int(h.seeds.max())
        rows.append(row)
    return pd.DataFrame(rows)


def verdict(rt, rating_mA: float | None = None) -> str:
    """The league's verdict in one paragraph, generated from :func:`ratio_table`: per budget,
    who is most comfortable on the ISO roads (or over all roads) within the limits, at what
    cost in tire load, current and travel, where the NAC stands, the Pareto set, and the
    controllers that breach a limit; the loop the runs ran in (their ``loop``) beside each
    budget.

    Parameters
    ----------
    rt : pandas.DataFrame
        :func:`ratio_table`.
    rating_mA : float, optional
        The valve's rated current, mA.
    """
    if rt is None or len(rt) == 0:
        return ("No verdict: the league has no passive runs to compare with (add `passive` "
                "to --controllers).")
    rating = rated_current_mA(Params()) if rating_mA is None else float(rating_mA)
    roads, where = focus_roads(rt)
    loops = list(dict.fromkeys(str(x) for x in rt.loop)) if "loop" in rt else []
    in_loop = f", in {loop_words(loops[0])}" if len(loops) == 1 else ""
    parts = []
    for budget in dict.fromkeys(rt.budget):
        s = summary_rows(rt, roads, budget)
        act = s[(s.controller != "passive")]
        adm = act[act.admissible].sort_values("aw_rms")
        label = (f"the valve current limited to its rating ({rating:.3g} mA)"
                 if budget == "rated" else "the valve current unlimited") + in_loop
        if adm.empty:
            parts.append(f"**{budget.capitalize()} budget** ({label}): no active controller "
                         f"stays inside the travel and pressure limits on {where}.")
            continue
        w = adm.iloc[0]
        ci = (f" (95 % interval {w.aw_rms_lo:.3g}-{w.aw_rms_hi:.3g} over {w.seeds} seeds)"
              if np.isfinite(w.aw_rms_lo) else "")
        txt = (f"**{budget.capitalize()} budget** ({label}): on {where} the most comfortable "
               f"controller within the limits is **{w.controller}**, with a Wk r.m.s. of "
               f"{w.aw_rms:.2f} x passive{ci}, at a tire load of {w.tire_load_rms:.2f} x "
               f"passive (" + ("better" if w.tire_load_rms < 1 else "worse")
               + f" road holding), a peak current of {w.u_peak_mA_max:.3g} mA "
               f"({w.u_peak_mA_max / rating:.2g} x the rating) and {w.travel_use_max:.0%} of "
               "the travel")
        if len(adm) > 1:
            n2 = adm.iloc[1]
            txt += (f"; next is {n2.controller} ({n2.aw_rms:.2f} x passive comfort, "
                    f"{n2.tire_load_rms:.2f} x tire load)")
        nac = act[act.controller == "nac"]
        if len(nac) and nac.iloc[0].controller != w.controller:
            n = nac.iloc[0]
            pos = (f"ranks {list(adm.controller).index('nac') + 1} of {len(adm)} within the "
                   "limits" if n.admissible else "breaches a limit")
            txt += (f". The NAC {pos}: {n.aw_rms:.2f} x passive comfort, {n.tire_load_rms:.2f}"
                    f" x tire load, {n.u_peak_mA_max:.3g} mA peak")
        front = [c for c in pareto_names(s) if c != "passive"]
        txt += (". Comfort against road holding, the Pareto set is "
                + (", ".join(front) if front else "passive alone") + ".")
        bad = act[act.breaches != ""]
        if len(bad):
            txt += " Limit breaches: " + "; ".join(f"{r.controller} ({r.breaches})"
                                                   for _, r in bad.iterrows()) + "."
        parts.append(txt)
    return " ".join(parts)


def pareto_names(s) -> list[str]:
    """The admissible controllers of :func:`summary_rows` that no other admissible one beats
    in both comfort and road holding.

    Parameters
    ----------
    s : pandas.DataFrame
        :func:`summary_rows`.
    """
    adm = s[s.admissible]
    y = adm[["aw_rms", "tire_load_rms"]].to_numpy(float)
    keep = []
    for i, c in enumerate(adm.controller):
        if not np.any(np.all(y <= y[i], axis=1) & np.any(y < y[i], axis=1)):
            keep.append(c)
    return keep


def record_resolution(t_end_s: float, fs_hz: float = 1000.0,
                      params: Params | None = None) -> dict[str, float]:
    """What an ISO road's record resolves: the Welch segment of the league's spectra
    (:func:`welch_segment`), its frequency resolution, the number of averaged segments and
    the body mode's bin.

    Parameters
    ----------
    t_end_s : float
        The record's length, s.
    fs_hz : float
        The output rate, Hz (the league's 1 kHz grid).
    params : Params, optional
        For the body mode sqrt(Ks / ms) / (2 pi) (default: the defaults).
    """
    prm = params or Params()
    n = int(round(t_end_s * fs_hz)) + 1
    seg = welch_segment(n, fs_hz)
    df = fs_hz / seg
    f_body = math.sqrt(prm.Ks / prm.ms) / (2 * math.pi)
    return {"t_end_s": float(t_end_s), "segment_s": seg / fs_hz, "df_hz": df,
            "averages": max(1, int((n - seg) // (seg // 2)) + 1), "f_body_hz": f_body,
            "body_bins": f_body / df, "record_df_hz": 1.0 / t_end_s}


def welch_segment(n: int, fs_hz: float) -> int:
    """Samples per Welch segment for an n-sample record: 16 s (0.0625 Hz bins: the body mode
    near 1 Hz lies about 16 bins up) when the record holds at least two such segments (at
    least three averages with 50 % overlap), else half the record, at least 2 s (or the
    whole record if shorter).

    Parameters
    ----------
    n : int
        Samples in the record.
    fs_hz : float
        The sample rate, Hz.
    """
    want = int(16 * fs_hz)
    return int(min(n, max(want if n >= 2 * want else n // 2, int(2 * fs_hz))))
