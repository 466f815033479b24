"""The paper's reported numbers and claims (docs/model.md section 7) beside this project's.

``evaluate_claims(runs)`` takes the runs of the three systems on Cases 1-4 and returns one row
per claim: what the paper reports, what we measure, the criterion that decides the verdict,
and whether the claim holds here. Several criteria test only the direction of a comparison
("less with the NAC than the ANNC"), not the paper's number; the criterion says so.

Definitions the paper leaves open (documented in docs/claims.md):

- compensation = 1 - max|xs| / max|xr|, for Case 2 per window (bump before 2 s, pothole after);
- tire-force margin = 1 - max|F_Dt| / W ("below the weight by ...");
- ST decay = 1 - st_oscillation / max|ST|, with st_oscillation the RMS of ST after the road
  input ends (the paper's "oscillation reduction"), and the tire-force oscillation likewise the
  RMS of F_Dt / W after the road input ends;
- Table 3 tracking errors: max|xs - xf| / max|xf| and max|vs - vf| / max|vf| on Case 1 (the
  stand-in for the road of ref. [37]).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ...scoring.metrics import road_end
from ...sim.results import Result

Runs = dict[tuple[str, int], Result]


def _tire_margin(r: Result) -> float:
    return 100.0 * (1.0 - r.metrics["tire_load_ratio_max"])


def st_decay_pct(r: Result) -> float:
    """ST decay, %: 100 (1 - st_oscillation / max|ST|), st_oscillation the r.m.s. of ST after the
    road input.

    Parameters
    ----------
    r : Result
        A run.
    """
    m = r.metrics
    peak = max(abs(m["st_min"]), abs(m["st_max"]))
    return 100.0 * (1.0 - m["st_oscillation"] / peak)


def tire_oscillation(r: Result) -> float:
    """The r.m.s. of F_Dt / W after the road input ends (dimensionless).

    Parameters
    ----------
    r : Result
        A run.
    """
    t_free = road_end(r.road.amplitude_windows())
    m = r.t >= t_free
    return float(np.sqrt(np.mean((r.F_Dt[m] / r.params.W) ** 2)))


def tracking_errors(r: Result) -> dict[str, Any]:
    """Table 3: position and velocity tracking errors of the NAC (y = xs - xf).

    Parameters
    ----------
    r : Result
        A NAC run (it has the filter's xf, vf).
    """
    e = r.xs - r.xf
    ev = r.vs - r.vf
    i = int(np.argmax(np.abs(e)))
    j = int(np.argmax(np.abs(ev)))
    return {"pos_err_max_m": float(e[i]), "pos_err_t_s": float(r.t[i]),
            "pos_err_pct": 100.0 * abs(e[i]) / float(np.max(np.abs(r.xf))),
            "vel_err_max_m_s": float(ev[j]), "vel_err_t_s": float(r.t[j]),
            "vel_err_pct": 100.0 * abs(ev[j]) / float(np.max(np.abs(r.vf)))}


def _fmt_iv(iv: list[list[float]]) -> str:
    return ", ".join(f"{a:.3f}-{b:.3f}" for a, b in iv) or "none"


def _row(cid: str, case: int | None, claim: str, paper: str, ours: str, holds: bool,
         criterion: str) -> dict:
    return {"id": cid, "case": case, "claim": claim, "paper": paper, "ours": ours,
            "holds": bool(holds), "criterion": criterion}


def evaluate_claims(runs: Runs) -> list[dict[str, Any]]:
    """One row per claim of docs/model.md section 7 (and the physical checks of issue 3).

    Parameters
    ----------
    runs : dict of (str, int) to Result
        Every system's run on Cases 1-4, keyed (system, case)
        (:func:`~suspensionlab.studies.paper.experiments.run_all`).
    """
    R = runs
    m = {k: v.metrics for k, v in R.items()}
    cwin = {k: v.compensation_windows for k, v in R.items()}
    rows = []
    te = tracking_errors(R["nac", 1])
    rows.append(_row("T3-pos", 1, "NAC max position tracking error (Table 3)",
                     "10 % (-0.009 m at 1.2 s)",
                     f"{te['pos_err_pct']:.1f} % ({te['pos_err_max_m']:.4f} m at "
                     f"{te['pos_err_t_s']:.2f} s)", te["pos_err_pct"] <= 10.0,
                     "ours <= the paper's 10 %"))
    rows.append(_row("T3-vel", 1, "NAC max velocity tracking error (Table 3)",
                     "13 % (0.01 m/s at 1.15, 1.25 s)",
                     f"{te['vel_err_pct']:.1f} % ({te['vel_err_max_m_s']:.4f} m/s at "
                     f"{te['vel_err_t_s']:.2f} s)", te["vel_err_pct"] <= 13.0,
                     "ours <= the paper's 13 %"))
    # Case 1
    margins = {s: _tire_margin(R[s, 1]) for s in ("nac", "annc", "passive")}
    rows.append(_row("C1-tire", 1, "peak |F_Dt| below W for NAC, ANNC, passive (all hold the road)",
                     "68 %, 48 %, 69 % below W",
                     ", ".join(f"{margins[s]:.0f} %" for s in ("nac", "annc", "passive"))
                     + " below W", all(v > 0 for v in margins.values()),
                     "every peak below W (margin > 0); the margins are not compared"))
    osc_n, osc_a = tire_oscillation(R["nac", 1]), tire_oscillation(R["annc", 1])
    red = 100.0 * (1.0 - osc_n / osc_a)
    rows.append(_row("C1-tire-osc", 1, "less tire-force oscillation with the NAC than the ANNC",
                     "39 % less", f"{red:.0f} % less", red > 0,
                     "direction only: any reduction > 0 holds (the paper's 39 % is not "
                     "required)"))
    rows.append(_row("C1-comp", 1, "compensation NAC and ANNC", "80 %, 99.6 %",
                     f"{m['nac', 1]['compensation_pct']:.1f} %, "
                     f"{m['annc', 1]['compensation_pct']:.1f} %",
                     60 <= m["nac", 1]["compensation_pct"] <= 90
                     and m["annc", 1]["compensation_pct"] > 95,
                     "NAC within 60-90 %, ANNC above 95 %"))
    imp = 100.0 * (1.0 - m["nac", 1]["max_abs_xs"] / m["passive", 1]["max_abs_xs"])
    rows.append(_row("C1-vs-passive", 1, "NAC improves the sprung-mass peak over passive",
                     "75 % better", f"{imp:.0f} % smaller peak", imp > 0,
                     "direction only: NAC peak max|xs| below the passive's"))
    rows.append(_row("C1-st", 1, "peak ST smaller with the NAC than the ANNC",
                     "-0.052 m vs -0.059 m at 0.62 s",
                     f"{m['nac', 1]['st_min']:.4f} m vs {m['annc', 1]['st_min']:.4f} m",
                     abs(m["nac", 1]["st_min"]) < abs(m["annc", 1]["st_min"]),
                     "direction only: NAC |min ST| below the ANNC's"))
    dn, dp = st_decay_pct(R["nac", 1]), st_decay_pct(R["passive", 1])
    rows.append(_row("C1-st-osc", 1, "ST oscillation reduced more by the NAC than passive",
                     "85 % vs 50 %", f"{dn:.0f} % vs {dp:.0f} %", dn > dp,
                     "direction only: NAC ST decay above the passive's"))
    # Case 2
    lo = m["nac", 2]["liftoff_intervals"]
    longest = max((b - a for a, b in lo), default=0.0)
    rows.append(_row("C2-nac-contact", 2, "NAC keeps contact but for instants (<= 10 ms)",
                     "brief liftoff at 0.68 s and 2.12-2.13 s",
                     f"liftoff {_fmt_iv(lo)} (longest {longest * 1e3:.0f} ms)",
                     longest <= 0.010, "every NAC liftoff <= 10 ms"))
    ov_a = m["annc", 2]["overload_intervals"]
    rows.append(_row("C2-annc-lift", 2, "ANNC exceeds W (loses road holding)",
                     "0.56-0.61, 0.68-0.72, 2.12-2.18, 2.24-2.26 s",
                     _fmt_iv(ov_a), bool(ov_a) or m["annc", 2]["rh_max"] >= 1,
                     "some |F_Dt| > W interval (or a liftoff); the times are not compared"))
    ov_p = m["passive", 2]["overload_intervals"]
    rows.append(_row("C2-passive-lift", 2, "passive exceeds W", "0.57-0.61 s", _fmt_iv(ov_p),
                     bool(ov_p) or m["passive", 2]["rh_max"] >= 1,
                     "some |F_Dt| > W interval (or a liftoff); the times are not compared"))
    cw = cwin["nac", 2]
    pw = cwin["passive", 2]
    rows.append(_row("C2-comp", 2, "NAC compensation bump / pothole; passive about 60 %",
                     "75 % / 88 %; passive ~60 %",
                     f"{cw[0]:.1f} % / {cw[1]:.1f} %; passive {pw[0]:.0f} % / {pw[1]:.0f} %",
                     all(60 <= c <= 90 for c in cw) and max(pw) < min(cw),
                     "both NAC windows within 60-90 %; passive's better window below the "
                     "NAC's worse"))
    dn2, da2 = st_decay_pct(R["nac", 2]), st_decay_pct(R["annc", 2])
    rows.append(_row("C2-st-osc", 2, "ST oscillation reduced more by the NAC than the ANNC",
                     "87 % vs 57 %", f"{dn2:.0f} % vs {da2:.0f} %", dn2 > da2,
                     "direction only: NAC ST decay above the ANNC's"))
    # Case 3
    rows.append(_row("C3-nac", 3, "NAC keeps ST above ST_C = -0.06 m; compensation",
                     "above -0.06 m; 72 %",
                     f"min ST {m['nac', 3]['st_min']:.4f} m; "
                     f"{m['nac', 3]['compensation_pct']:.1f} %",
                     m["nac", 3]["st_min"] > R["nac", 3].params.ST_C,
                     "NAC min ST > ST_C; compensation reported, not tested"))
    rows.append(_row("C3-annc", 3, "ANNC reaches ST_C; compensation about 99 %",
                     "0.58-0.68 s; 99 %",
                     f"{_fmt_iv(m['annc', 3]['st_limit_intervals'])}; "
                     f"{m['annc', 3]['compensation_pct']:.1f} %",
                     m["annc", 3]["st_min"] <= R["annc", 3].params.ST_C,
                     "ANNC min ST <= ST_C; times and compensation reported, not tested"))
    # Case 4
    rows.append(_row("C4-nac", 4, "NAC keeps ST below ST_E = 0.08 m; compensation vs passive",
                     "below 0.08 m; 75.5 % vs passive 22.5 %",
                     f"max ST {m['nac', 4]['st_max']:.4f} m; "
                     f"{m['nac', 4]['compensation_pct']:.1f} % vs passive "
                     f"{m['passive', 4]['compensation_pct']:.1f} %",
                     m["nac", 4]["st_max"] < R["nac", 4].params.ST_E,
                     "NAC max ST < ST_E; compensations reported, not tested"))
    rows.append(_row("C4-annc", 4, "ANNC reaches ST_E; compensation about 99 %",
                     "about 0.60-0.67 s; 99 %",
                     f"{_fmt_iv(m['annc', 4]['st_limit_intervals'])}; "
                     f"{m['annc', 4]['compensation_pct']:.1f} %",
                     m["annc", 4]["st_max"] >= R["annc", 4].params.ST_E,
                     "ANNC max ST >= ST_E; times and compensation reported, not tested"))
    # issue-level checks across cases
    cases = sorted({c for (_, c) in R})
    annc_c = [min(cwin["annc", c]) for c in cases]
    rows.append(_row("X-annc-comp", None, "ANNC compensation above 95 % in every case "
                     "(Cases 1-4; Case 2: the lower of its bump and pothole windows)",
                     "99-99.6 %", ", ".join(f"{v:.1f}" for v in annc_c) + " %",
                     all(v > 95 for v in annc_c), "every value above 95 %"))
    nac_c = [c for k in cases for c in cwin["nac", k]]
    rows.append(_row("X-nac-comp", None, "NAC compensation between 60 % and 90 % in every case "
                     "and window (Case 1, Case 2 bump, Case 2 pothole, Case 3, Case 4)",
                     "72-88 %", ", ".join(f"{v:.1f}" for v in nac_c) + " %",
                     all(60 <= v <= 90 for v in nac_c), "every value within 60-90 %"))
    below = all(max(cwin["passive", c])
                < min(cwin["nac", c]) for c in cases)
    rows.append(_row("X-passive-below", None, "passive compensation below the NAC's in every "
                     "case (Cases 1-4, whole run)",
                     "22.5-60 % vs 72-88 %",
                     ", ".join(f"{m['passive', c]['compensation_pct']:.0f}" for c in cases)
                     + " %", below,
                     "in every case the passive's best window below the NAC's worst"))
    for s in ("nac", "annc"):
        pl = [m[s, c]["pl_max_abs"] / R[s, c].params.Ps for c in cases]
        u = [m[s, c]["u_max_abs"] for c in cases]
        rows.append(_row(f"X-{s}-pl", None, f"{s.upper()}: |PL| < Ps in every case",
                         "not reported", "max |PL|/Ps " + ", ".join(f"{v:.2f}" for v in pl)
                         + f"; peak u {', '.join(f'{v:.3g}' for v in u)} mA",
                         all(v < 1 for v in pl), "max |PL| / Ps < 1 in Cases 1-4"))
    return rows


# --- the two tire-contact readings (errata E4) -----------------------------------------------

#: The paper's printed Case 2 intervals (s), by system: the ANNC's and the passive's "exceeds
#: W" intervals and the NAC's liftoff instants (its Figure 10 text; ``report.PAPER``).
PAPER_CASE2_INTERVALS: dict[str, list[list[float]]] = {
    "passive": [[0.57, 0.61]],
    "annc": [[0.56, 0.61], [0.68, 0.72], [2.12, 2.18], [2.24, 2.26]],
    "nac": [[0.68, 0.68], [2.12, 2.13]],
}
#: The paper prints times to 0.01 s: an instant t (a zero-length printed interval) is read as
#: [t - 0.005, t + 0.005] s, the times that print as t.
PRINT_HALF_RESOLUTION = 0.005
#: The readings of eq. 2 compared (``Params.tire_contact``); the first is the default.
TIRE_READINGS = ("unilateral", "linear")
#: Our Case 2 interval sets set against the printed ones; the first decides the verdict.
READING_QUANTITIES = ("liftoff_intervals", "overload_intervals")
READING_MEASURE = (
    "mismatch = the total length (s) of the symmetric difference between the union of our "
    "intervals and the union of the printed ones, summed over passive, ANNC and NAC (0: a "
    "perfect match); beside it the Jaccard overlap |ours AND printed| / |ours OR printed| per "
    "system (1: a perfect match; 1 when both are empty) and its mean over the three. A printed "
    f"instant t is read as [t - {PRINT_HALF_RESOLUTION:g}, t + {PRINT_HALF_RESOLUTION:g}] s "
    "(the paper prints times to 0.01 s). The reading with the smaller total mismatch of the "
    "liftoff intervals (Rh > 1) matches better; the overload intervals (|F_Dt| > W) and the "
    "Jaccard means are reported beside it as a check.")


def interval_union(iv: list[list[float]]) -> list[list[float]]:
    """The intervals ``iv`` ([t0, t1] pairs, any order, possibly overlapping) as disjoint,
    sorted [t0, t1] pairs covering the same set.

    Parameters
    ----------
    iv : list of [float, float]
        Intervals [t0, t1], s.
    """
    out: list[list[float]] = []
    for a, b in sorted([float(a), float(b)] for a, b in iv):
        if b < a:
            raise ValueError(f"interval [{a}, {b}] ends before it starts")
        if out and a <= out[-1][1]:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return out


def interval_length(iv: list[list[float]]) -> float:
    """The total length (s) of the set the intervals cover (overlaps counted once).

    Parameters
    ----------
    iv : list of [float, float]
        Intervals [t0, t1], s.
    """
    return sum(b - a for a, b in interval_union(iv))


def interval_overlap(a: list[list[float]], b: list[list[float]]) -> float:
    """The length (s) of the intersection of two interval sets.

    Parameters
    ----------
    a, b : list of [float, float]
        Two interval sets [t0, t1], s.
    """
    ua, ub = interval_union(a), interval_union(b)
    return sum(max(0.0, min(y, v) - max(x, u)) for x, y in ua for u, v in ub)


def interval_mismatch(ours: list[list[float]], paper: list[list[float]]) -> float:
    """The length (s) of the symmetric difference of two interval sets: the time one of them
    covers and the other does not.

    Parameters
    ----------
    ours, paper : list of [float, float]
        Two interval sets [t0, t1], s: the reproduction's and the paper's.
    """
    both = interval_overlap(ours, paper)
    return interval_length(ours) + interval_length(paper) - 2.0 * both


def interval_jaccard(ours: list[list[float]], paper: list[list[float]]) -> float:
    """The Jaccard overlap |A and B| / |A or B| of two interval sets, in [0, 1]; 1 when both
    cover nothing.

    Parameters
    ----------
    ours, paper : list of [float, float]
        Two interval sets [t0, t1], s: the reproduction's and the paper's.
    """
    both = interval_overlap(ours, paper)
    either = interval_length(ours) + interval_length(paper) - both
    return 1.0 if either <= 0.0 else both / either


def printed_intervals(iv: list[list[float]],
                      half: float = PRINT_HALF_RESOLUTION) -> list[list[float]]:
    """Printed intervals as the measure reads them: an instant t becomes [t - half, t + half].

    Parameters
    ----------
    iv : list of [float, float]
        Intervals [t0, t1], s.
    half : float
        Half the resolution of the paper's printed times, s.
    """
    return [[a - half, a + half] if a == b else [a, b] for a, b in iv]


def compare_readings(by_reading: dict[str, Runs]) -> dict[str, Any]:
    """The claims and the Case 2 intervals under each tire-contact reading.

    Parameters
    ----------
    by_reading : dict
        ``{"unilateral": runs, "linear": runs}``, each run dict as :func:`evaluate_claims`
        takes (the three systems on Cases 1-4), with ``Params.tire_contact`` set to the key.

    Returns
    -------
    dict
        ``readings``; ``claims`` (per claim id: the verdict and our number under each reading);
        ``held`` (claims that hold, per reading); ``case2`` (per system and quantity the
        printed and our intervals, the mismatch and the Jaccard overlap; ``totals`` per
        quantity and reading); ``measure`` (how the verdict is computed); ``better`` (the
        reading that matches the printed intervals better, or ``"tie"``); ``agree`` (whether
        every quantity and both measures point the same way); ``verdict`` (in words).
    """
    readings = [r for r in TIRE_READINGS if r in by_reading]
    if len(readings) < 2:
        raise ValueError(f"compare_readings needs the runs of both readings {TIRE_READINGS}, "
                         f"got {sorted(by_reading)}")
    for rd in readings:
        wrong = sorted({res.params.tire_contact for res in by_reading[rd].values()} - {rd})
        if wrong:
            raise ValueError(f"the {rd!r} runs were made with tire_contact = {wrong[0]!r}")
    rows = {rd: evaluate_claims(by_reading[rd]) for rd in readings}
    base = readings[0]
    per_id = {rd: {c["id"]: c for c in rows[rd]} for rd in readings}
    claims = [{"id": c["id"], "claim": c["claim"],
               **{rd: per_id[rd][c["id"]]["holds"] for rd in readings},
               **{f"ours_{rd}": per_id[rd][c["id"]]["ours"] for rd in readings}}
              for c in rows[base]]
    table = []
    totals: dict[str, dict[str, dict[str, float]]] = {}
    for q in READING_QUANTITIES:
        q_rows = []
        for s, printed in PAPER_CASE2_INTERVALS.items():
            row: dict[str, Any] = {"system": s, "quantity": q, "paper": printed}
            for rd in readings:
                ours = by_reading[rd][s, 2].metrics[q]
                row[rd] = {"intervals": ours,
                           "mismatch_s": interval_mismatch(ours, printed_intervals(printed)),
                           "jaccard": interval_jaccard(ours, printed_intervals(printed))}
            q_rows.append(row)
        totals[q] = {rd: {"mismatch_s": sum(r[rd]["mismatch_s"] for r in q_rows),
                          "mean_jaccard": sum(r[rd]["jaccard"] for r in q_rows) / len(q_rows)}
                     for rd in readings}
        table += q_rows
    better = _better(totals[READING_QUANTITIES[0]], "mismatch_s", min)
    votes = {_better(totals[q], key, pick) for q in READING_QUANTITIES
             for key, pick in (("mismatch_s", min), ("mean_jaccard", max))}
    held = {rd: sum(c["holds"] for c in rows[rd]) for rd in readings}
    changed = [c["id"] for c in claims if len({c[rd] for rd in readings}) > 1]
    return {"readings": readings, "default": base, "claims": claims, "held": held,
            "changed": changed,
            "case2": {"rows": table, "totals": totals, "primary": READING_QUANTITIES[0],
                      "instant_half_width_s": PRINT_HALF_RESOLUTION},
            "measure": READING_MEASURE, "better": better, "agree": votes == {better},
            "verdict": _reading_verdict(totals, table, better, votes == {better}, held,
                                        changed)}


def _per_system(table: list[dict], rd: list[str]) -> str:
    """Which reading is closer to the printed liftoff intervals, system by system."""
    names = {"nac": "NAC", "annc": "ANNC", "passive": "passive"}
    closer: dict[str, list[str]] = {}
    for row in table:
        if row["quantity"] == READING_QUANTITIES[0]:
            pick = _better({r: row[r] for r in rd}, "mismatch_s", min)
            closer.setdefault(pick, []).append(names[row["system"]])
    return ("Per system, on the liftoff intervals: "
            + "; ".join(f"{r} closer for {', '.join(closer[r])}" if r != "tie"
                        else f"a tie for {', '.join(closer[r])}" for r in (*rd, "tie")
                        if r in closer) + ". ")


def _better(tot: dict[str, dict[str, float]], key: str, pick) -> str:
    """The reading whose ``key`` is best by ``pick`` (min or max); "tie" if equal."""
    vals = {rd: v[key] for rd, v in tot.items()}
    best = pick(vals.values())
    winners = [rd for rd, v in vals.items() if v == best]
    return winners[0] if len(winners) == 1 else "tie"


def _reading_verdict(totals, table, better: str, agree: bool, held: dict[str, int],
                     changed: list[str]) -> str:
    q0, q1 = READING_QUANTITIES
    t0, t1 = totals[q0], totals[q1]
    rd = list(t0)

    def nums(t: dict) -> str:
        return " vs ".join(f"{t[r]['mismatch_s'] * 1e3:.0f} ms ({r})" for r in rd)

    lead = (f"The {better} reading matches the paper's printed Case 2 intervals better"
            if better != "tie" else "Neither reading matches the paper's printed Case 2 "
            "intervals better")
    return (f"{lead}: the total mismatch of the liftoff intervals (Rh > 1) against the printed "
            f"ones is {nums(t0)}, mean Jaccard overlap "
            + " vs ".join(f"{t0[r]['mean_jaccard']:.2f}" for r in rd)
            + f"; for the |F_Dt| > W intervals {nums(t1)}, mean Jaccard "
            + " vs ".join(f"{t1[r]['mean_jaccard']:.2f}" for r in rd) + ". "
            + (f"On both interval sets the total mismatch and the mean Jaccard both favour "
               f"the {better} reading. " if agree
               else "The two measures on the two interval sets do not all favour the same "
               "reading; the verdict is the liftoff mismatch's. ")
            + _per_system(table, rd)
            + "Claims that hold: " + ", ".join(f"{held[r]} ({r})" for r in rd)
            + ("; no verdict changes between the readings." if not changed else
               "; verdicts that change: " + ", ".join(changed) + "."))
