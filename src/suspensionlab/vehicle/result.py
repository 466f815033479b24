"""The result of one full-car run: the quarter car's :class:`~suspensionlab.sim.results.Result`
access style (``res["ST_fl"]``, ``res.t``, ``res.params``, ``res.metrics``) over body and
per-corner columns.

:class:`~suspensionlab.sim.results.Result` cannot hold it: its metrics, columns and compensation
are those of one corner (``xs``, ``ST``...), so the full car has its own small class.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from ..infra.outdir import atomic_write
from ..scoring import metrics as _metrics
from ..sim.results import SignalAccess, SolverStats, json_safe
from .params import CORNERS, FullCarParams
from .plotting import draw_corner_motion
from .road4 import Road4

BODY_COLUMNS = ("heave", "heave_rate", "heave_acc", "pitch", "pitch_rate", "pitch_acc",
                "roll", "roll_rate", "roll_acc")
"""Body columns: heave z (m), pitch theta (rad, nose down > 0), roll phi (rad, left up > 0),
their rates and accelerations (SI)."""
CORNER_COLUMNS = ("xs", "vs", "xu", "vu", "PL", "Av", "xr", "vr", "F_Dt", "F_contact", "Rh",
                  "ST", "u", "as")
"""The quarter car's base columns; each full-car column is one of them + ``_fl`` ...
``_rr`` (``xs``, ``vs``: the body point above the corner; ``as``: its acceleration)."""


@dataclass(frozen=True, eq=False)
class FullCarResult(SignalAccess):
    """The time series of one full-car run on a uniform output grid, with inputs and metrics.

    Attributes
    ----------
    system : str
        The controller at every corner ("passive", "nac", ..., "skyhook_modal").
    road : Road4
        The four roads.
    params : FullCarParams
        The car.
    signals : dict of str to ndarray
        ``t``, :data:`BODY_COLUMNS`, the corner columns (:data:`CORNER_COLUMNS` + suffix)
        and the controllers' states and signals (``<name>_<corner>``).
    stats : SolverStats
        What the integrator did.
    extra_columns : tuple of str
        The controllers' signal columns beyond the body and corner columns.
    diagnostics : dict
        Checks made by the producer of the result.
    """

    system: str
    road: Road4
    params: FullCarParams
    signals: dict[str, np.ndarray]
    stats: SolverStats
    extra_columns: tuple[str, ...] = field(default=())
    diagnostics: dict[str, Any] = field(default_factory=dict)

    def __repr__(self) -> str:
        return (f"FullCarResult(system={self.system!r}, road={self.road.name[:40]!r}, "
                f"samples={self.t.size}, t_end={float(self.t[-1]):g} s, "
                f"status={self.status!r}, "
                f"solver='{self.stats.method}, {self.stats.accepted_steps} steps')")

    @cached_property
    def limit_cycles(self) -> dict[str, _metrics.LimitCycle]:
        """Per corner: does its valve current u keep oscillating once that corner's road
        input is over (:func:`suspensionlab.scoring.metrics.detect_limit_cycle`, as the
        quarter car's ``Result.limit_cycle``)."""
        out = {}
        for w in CORNERS:
            t_from = _metrics.road_input_end(self.road[w].breakpoints(np.inf))
            out[w] = _metrics.detect_limit_cycle(self.t, self.signals[f"u_{w}"], t_from)
        return out

    @property
    def status(self) -> str:
        """``"ok"``, or ``"limit cycle (fl, rr)"`` naming the corners whose valve current
        limit-cycles (:attr:`limit_cycles`), as the quarter car's Result repr says."""
        bad = [w for w, lc in self.limit_cycles.items() if lc]
        return f"limit cycle ({', '.join(bad)})" if bad else "ok"

    def plot(self, fig: Any = None) -> Any:
        """The run as a Matplotlib figure: body roll and pitch, the four travels with their
        limits and the four tire loads
        (:func:`suspensionlab.vehicle.plotting.draw_corner_motion`).

        Parameters
        ----------
        fig : matplotlib.figure.Figure, optional
            An empty figure to draw into (default: a new ``matplotlib.pyplot`` figure, which
            Jupyter shows).

        Returns
        -------
        matplotlib.figure.Figure
            The figure; ``fig.savefig("car.png")`` writes it.
        """
        return draw_corner_motion({self.system: self}, f"{self.system} on {self.road.name}",
                                  fig)

    @property
    def columns(self) -> tuple[str, ...]:
        corner = tuple(f"{c}_{w}" for w in CORNERS for c in CORNER_COLUMNS)
        return ("t",) + BODY_COLUMNS + corner + self.extra_columns

    def corner(self, wheel: str) -> dict[str, np.ndarray]:
        """One corner's signals under the quarter car's names (``xs``, ``ST``, ...).

        Parameters
        ----------
        wheel : {"fl", "fr", "rl", "rr"}
            The corner.
        """
        if wheel not in CORNERS:
            raise KeyError(f"wheel must be one of {', '.join(CORNERS)} (got {wheel!r})")
        s = {"t": self.t}
        for c in CORNER_COLUMNS:
            s[c] = self.signals[f"{c}_{wheel}"]
        return s

    def corner_metrics(self, wheel: str) -> dict[str, Any]:
        """The quarter car's metric dict (:mod:`suspensionlab.scoring.metrics`) of one corner.

        Parameters
        ----------
        wheel : {"fl", "fr", "rl", "rr"}
            The corner.
        """
        prm = self.params.corners[CORNERS.index(wheel)]
        return _metrics.compute(self.t, self.corner(wheel), prm.W, prm.ST_C, prm.ST_E,
                                self.road.amplitude_windows(wheel))

    @cached_property
    def metrics(self) -> dict[str, Any]:
        """Body metrics (peak and r.m.s. heave, pitch and roll, their rates and
        accelerations) and every corner's quarter-car metric with the corner's suffix
        (``rms_accel_fl``, ``liftoff_intervals_rr``, ...)."""
        s = self.signals
        m: dict[str, Any] = {}
        for b in ("heave", "pitch", "roll"):
            m[f"max_abs_{b}"] = float(np.max(np.abs(s[b])))
            m[f"max_abs_{b}_rate"] = float(np.max(np.abs(s[f"{b}_rate"])))
            m[f"rms_{b}_acc"] = float(np.sqrt(np.mean(s[f"{b}_acc"] ** 2)))
        m["any_liftoff"] = False
        for w in CORNERS:
            cm = self.corner_metrics(w)
            for k, v in cm.items():
                m[f"{k}_{w}"] = v
            m["any_liftoff"] = m["any_liftoff"] or bool(cm["liftoff_intervals"])
        return m

    def to_dataframe(self):
        """A pandas DataFrame with one column per signal (SI units, u in mA)."""
        import pandas as pd

        return pd.DataFrame({c: self.signals[c] for c in self.columns})

    def to_csv(self, path: str | Path) -> Path:
        """Write the time series as CSV, atomically.

        Parameters
        ----------
        path : str or Path
            The file to write.
        """
        return atomic_write(path, lambda f: self.to_dataframe().to_csv(f, index=False))

    def metrics_json(self) -> str:
        """The metrics as strict JSON (NaN and infinities become null)."""
        import json

        return json.dumps(json_safe(self.metrics), indent=2, allow_nan=False)
