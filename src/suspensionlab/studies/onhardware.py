"""The NAC on hardware: the shipped presets beside the paper-gain NAC and the best baseline,
in the ECU loop, on the paper's Cases and an ISO 8608 road, and the targets of the hardware
preset as verdicts (docs/hardware.md).

The targets (issue "A NAC that real hardware can run"), each checked at the preset's own
loop (:meth:`suspensionlab.hardware.Hardware.ecu` at 1 kHz: one sample of delay, the rated
current, realistic noise, 12-bit converters, the Kalman estimator):

- ``H-no-lc``: no limit cycle (:func:`suspensionlab.scoring.metrics.detect_limit_cycle` with the
  threshold :func:`suspensionlab.sim.sampled.limit_cycle_threshold_mA`, 5 % of the rating) on
  Cases 1-4;
- ``H-current``: peak commanded valve current, over every sample, within the rating on
  Cases 1-4 (the applied current is clipped at the rating by the driver, so it cannot fail);
- ``H-C3-travel``, ``H-C4-travel``: the paper's travel claims, min ST > ST_C on Case 3 and
  max ST < ST_E on Case 4;
- ``H-iso-comfort``: on ISO 8608 class C at 20 m/s, Wk r.m.s. at least 20 % below the
  passive suspension's, without a worse r.m.s. tire load.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Hashable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field, replace
from typing import Any

import pandas as pd

from .. import presets
from ..controllers.registry import run_registered, snapshot
from ..hardware import Hardware
from ..infra.parallel import Task, run_in_pool
from ..model.params import Params
from ..road.events import parse_road_spec
from ..scoring.scores import SCORE_KEYS, empty_scores, scores
from ..sim.results import SimulationError
from ..sim.sampled import design_at_rate, simulate_sampled
from .paper.experiments import warm_after, with_warm_up

#: The roads of the comparison: the paper's Cases and one ISO road (seed 0).
ROADS = ("case1", "case2", "case3", "case4", "iso:C@20:len=100")
ISO_ROAD = "iso:C@20:len=100"
#: The sample rates the preset is shown at.
RATES_HZ = (500.0, 1000.0, 2000.0)
COMFORT_TARGET = 0.8  # Wk r.m.s. at most 80 % of the passive's


@dataclass(frozen=True)
class Entry:
    """A controller in the comparison: its label, system and design parameters.

    Parameters
    ----------
    label : str
        The name in the tables (e.g. "NAC hardware-1kHz").
    system : str
        The system ("passive", "nac", a registered controller).
    params : Params
        Its design parameters (a preset's, or the calibrated defaults).
    predictor : bool
        Run it with the ECU's delay predictor (``Hardware(predictor=True)``, docs/robust.md).
    hardware : dict
        Hardware options over the ECU's (the preview sensor of a preview controller).
    """

    label: str
    system: str
    params: Params
    # keyword-only: a positional options dict once landed in ``predictor``
    predictor: bool = field(default=False, kw_only=True)
    hardware: dict = field(default_factory=dict, kw_only=True)

    def __post_init__(self) -> None:
        if not isinstance(self.predictor, bool):
            raise TypeError(f"Entry {self.label!r}: predictor must be True or False "
                            f"(got {type(self.predictor).__name__})")
        if not isinstance(self.hardware, dict):
            raise TypeError(f"Entry {self.label!r}: hardware must be a dict of Hardware "
                            f"fields (got {type(self.hardware).__name__})")


def default_entries() -> list[Entry]:
    """The hardware preset, the robust NAC (with the delay predictor), the paper-gain NAC and
    the 1 kHz LQR baseline, and passive."""

    out = [Entry("passive", "passive", Params())]
    names = presets.names()
    if "hardware-1kHz" in names:
        out.append(Entry("NAC hardware-1kHz", "nac", presets.load("hardware-1kHz")))
    if "nac-robust-1kHz" in names:  # tuned with the predictor on: it runs with it
        out.append(Entry("NAC nac-robust-1kHz", "nac", presets.load("nac-robust-1kHz"),
                         predictor=True))
    out.append(Entry("NAC paper gains", "nac", Params()))
    if "lqr-1kHz" in names:
        out.append(Entry("LQR lqr-1kHz", "lqr", presets.load("lqr-1kHz")))
    out.append(Entry("LQR arena weights", "lqr", Params()))
    # the predictive controllers (docs/predictive.md); the preview at 0.25 s x 20 m/s
    out.append(Entry("LQ preview 0.25 s", "lqr_preview", Params(), hardware=PREVIEW))
    out.append(Entry("MPC", "mpc", Params()))
    out.append(Entry("MPC preview 0.25 s", "mpc_preview", Params(), hardware=PREVIEW))
    return out


#: The preview sensor of the predictive entries: 5 m ahead at 20 m/s (0.25 s).
PREVIEW = {"preview_m": 5.0, "preview_speed_mps": 20.0}


def at_rate(entry: Entry, rate_hz: float) -> Params:
    """The entry's design parameters at an ECU rate: a controller designed in discrete time
    (a gain named ``*_rate_hz``, as ``mpc_rate_hz``) is designed at ``rate_hz``.

    Parameters
    ----------
    entry : Entry
        The controller.
    rate_hz : float
        The ECU's rate, Hz.
    """
    return design_at_rate(entry.system, entry.params, rate_hz)


def _t_end(spec: str) -> float:

    return parse_road_spec(spec).default_t_end()


def run_one(entry: Entry, road: str, hardware: Hardware, seed: int = 0) -> dict[str, Any]:
    """One run in the loop: a row with the entry, road, status, scores and loop verdicts.

    Parameters
    ----------
    entry : Entry
        The controller: label, system, design parameters.
    road : str
        A road spec.
    hardware : Hardware
        The loop.
    seed : int
        The seed of the road (if seeded) and of the sensor noise.
    """

    row: dict[str, Any] = {"entry": entry.label, "system": entry.system, "road": road,
                           "rate_hz": float(hardware.rate_hz), "status": "ok", "detail": ""}
    rd = parse_road_spec(road).build(seed)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # the verdict is in the row
            res = simulate_sampled(entry.system, road=rd, t_end=_t_end(road),
                                   params=entry.params, hardware=hardware, seed=seed)
    except (SimulationError, ValueError, TypeError) as exc:
        # a run the loop refuses (a preview longer than the controller takes at this rate)
        # is a row that says why, as in compare, not a crash of the whole table
        row.update(status="diverged" if isinstance(exc, SimulationError) else "refused",
                   detail=str(exc)[:200], limit_cycle=math.nan,
                   lc_assessed=False, lc_rms_mA=math.nan, lc_threshold_mA=math.nan,
                   u_peak_sampled_mA=math.nan, u_cmd_peak_mA=math.nan, st_min=math.nan,
                   st_max=math.nan, **empty_scores())
        return row
    lc = res.limit_cycle if entry.system != "passive" else None
    row.update(scores(res))
    # the limit-cycle test needs a quiet road after the input: on an ISO road it is not made
    assessed = lc is not None and lc.assessed
    row.update(limit_cycle=bool(lc) if assessed else (False if lc is None else math.nan),
               lc_assessed=assessed, lc_rms_mA=lc.rms_late_mA if assessed else math.nan,
               lc_threshold_mA=lc.threshold_mA if lc is not None else math.nan,
               u_peak_sampled_mA=res.diagnostics["u_peak_sampled_mA"],
               u_cmd_peak_mA=res.diagnostics["u_cmd_peak_mA"],
               st_min=float(res["ST"].min()), st_max=float(res["ST"].max()))
    return row


def _job(args):
    return run_one(*args)


def jobs(entries: Sequence[Entry], roads: Sequence[str] = ROADS,
         rates_hz: Sequence[float] = (1000.0,)) -> list[tuple[Entry, str, Hardware, int]]:
    """The runs of :func:`compare`, in the order of its rows: (entry at the rate, road, its
    loop, seed) for every rate, entry and road.

    Parameters
    ----------
    entries : sequence of Entry
        The controllers.
    roads : sequence of str
        Road specs.
    rates_hz : sequence of float
        ECU sample rates, Hz.
    """
    return [(replace(e, params=at_rate(e, rate)),
             r, Hardware.ecu(rate, params=e.params, predictor=e.predictor, **e.hardware), 0)
            for rate in rates_hz for e in entries for r in roads]


def tasks(runs: Sequence[tuple[Entry, str, Hardware, int]], prefix: Hashable = "hardware"
          ) -> list[Task]:
    """One task per run of :func:`jobs` (key ``(prefix, i)``), each after the compile of the
    group its system loads in the ECU loop
    (:func:`suspensionlab.studies.paper.experiments.warm_group`: its ECU group, passive's
    continuous one), for :func:`~suspensionlab.infra.parallel.run_tasks`; :func:`table` of
    their results in key order is :func:`compare`'s table.

    Parameters
    ----------
    runs : sequence of tuple
        What :func:`jobs` returned.
    prefix : hashable
        The first part of the keys.
    """
    # the controllers registered here that the runs use travel with the work (spawn)
    blob = snapshot({job[0].system for job in runs})
    out = []
    for i, job in enumerate(runs):
        out.append(Task((prefix, i), run_registered, (blob, _job, job),
                        after=warm_after(job[0].system, ecu=True), cost=0.1))
    return out


def table(rows: Sequence[dict[str, Any]]) -> pd.DataFrame:
    """The rows of :func:`run_one` as :func:`compare`'s table: with each score's ratio to the
    passive run on the same road and rate.

    Parameters
    ----------
    rows : sequence of dict
        The rows, in the order of :func:`jobs`.
    """
    df = pd.DataFrame(list(rows))
    pas = df[df.system == "passive"].set_index(["road", "rate_hz"])
    for key in ("aw_rms", "tire_load_rms"):
        ref = [pas.loc[(r, f), key] if (r, f) in pas.index else math.nan
               for r, f in zip(df.road, df.rate_hz)]
        df[f"{key}_vs_passive"] = df[key].to_numpy() / pd.Series(ref).to_numpy()
    return df


def compare(entries: Sequence[Entry] | None = None, roads: Sequence[str] = ROADS,
            rates_hz: Sequence[float] = (1000.0,), workers: int = 2,
            executor: Executor | None = None) -> pd.DataFrame:
    """Every entry on every road at every rate, each in :meth:`Hardware.ecu` at that rate.

    Parameters
    ----------
    entries : sequence of Entry, optional
        The controllers (default: :func:`default_entries`).
    roads : sequence of str
        Road specs (:func:`suspensionlab.road.parse_road_spec`).
    rates_hz : sequence of float
        ECU sample rates, Hz.
    workers : int
        Worker processes (<= 1 and no ``executor``: in this process).
    executor : concurrent.futures.Executor, optional
        A pool of ``workers`` processes to run in (default: one started here, if
        ``workers`` > 1).
    """

    runs = jobs(list(entries or default_entries()), roads, rates_hz)
    if executor is None and workers <= 1:
        rows = [_job(j) for j in runs]
    else:
        work = tasks(runs)  # each controller's kernels compiled once, first (a cold start)
        got = run_in_pool(with_warm_up(work), workers, executor, size=len(work))
        rows = [got[t.key] for t in work]
    return table(rows)


def targets(df: pd.DataFrame, label: str = "NAC hardware-1kHz",
            rate_hz: float = 1000.0) -> list[dict[str, Any]]:
    """The verdicts of the module docstring for ``label`` at ``rate_hz``; each a dict with
    id, claim, measured, holds.

    Parameters
    ----------
    df : pandas.DataFrame
        The rows of :func:`compare`.
    label : str
        The entry judged.
    rate_hz : float
        The sample rate judged, Hz.
    """
    d = df[(df.entry == label) & (df.rate_hz == rate_hz)].set_index("road")
    if d.empty:
        raise ValueError(f"no runs of {label!r} at {rate_hz:g} Hz")
    prm = Params()
    cases = [f"case{i}" for i in range(1, 5)]
    ok = all(d.loc[c, "status"] == "ok" for c in cases)
    lim = Hardware.ecu(rate_hz).u_max_mA
    out = []

    def add(cid, claim, measured, holds):
        out.append({"id": cid, "claim": claim, "measured": measured, "holds": bool(holds)})

    lcs = [c for c in cases if bool(d.loc[c, "limit_cycle"])]
    rms = ", ".join(f"{d.loc[c, 'lc_rms_mA']:.2g}" for c in cases)
    thr = d.loc["case1", "lc_threshold_mA"] if "lc_threshold_mA" in d else math.nan
    add("H-no-lc", "no limit cycle on Cases 1-4",
        "diverged" if not ok else (
            f"limit cycle on {', '.join(lcs)} (current r.m.s. after the road {rms} mA; "
            f"threshold {thr:.3g} mA)" if lcs else
            f"none (current r.m.s. after the road {rms} mA; threshold {thr:.3g} mA)"),
        ok and not lcs)
    # what the controller asks for: the driver clips the applied current at the rating
    peaks = [d.loc[c, "u_cmd_peak_mA"] for c in cases]
    add("H-current", f"peak commanded current within the rating ({lim:.3g} mA) on Cases 1-4",
        ", ".join(f"{v:.3g}" for v in peaks) + " mA",
        ok and all(v <= lim * (1 + 1e-9) for v in peaks))
    add("H-C3-travel", "Case 3: min ST > ST_C = -0.06 m (the paper's travel claim)",
        f"min ST {d.loc['case3', 'st_min']:.4f} m", d.loc["case3", "st_min"] > prm.ST_C)
    add("H-C4-travel", "Case 4: max ST < ST_E = 0.08 m (the paper's travel claim)",
        f"max ST {d.loc['case4', 'st_max']:.4f} m", d.loc["case4", "st_max"] < prm.ST_E)
    aw = d.loc[ISO_ROAD, "aw_rms_vs_passive"]
    tl = d.loc[ISO_ROAD, "tire_load_rms_vs_passive"]
    add("H-iso-comfort", "ISO C at 20 m/s: Wk r.m.s. <= 0.8 x passive, tire load <= passive",
        f"Wk r.m.s. {aw:.3f} x passive, r.m.s. tire load {tl:.3f} x passive",
        aw <= COMFORT_TARGET and tl <= 1.0)
    return out


COLUMNS = ("entry", "road", "rate_hz", "status", *SCORE_KEYS, "limit_cycle", "lc_assessed",
           "u_peak_sampled_mA", "u_cmd_peak_mA", "aw_rms_vs_passive",
           "tire_load_rms_vs_passive")
