"""The result of one simulation: time series, metrics, tables and atomic export."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from ..infra.outdir import atomic_write
from ..model.params import Params
from ..road.profile import Road
from ..scoring import metrics as _metrics
from .plotting import draw_run

# the columns every result has, in this order (passive runs have PL = Av = u = 0)
BASE_COLUMNS = ("t", "xs", "vs", "xu", "vu", "PL", "Av", "xr", "vr", "F_Dt", "F_contact",
                "Rh", "ST", "u", "as")


class SimulationError(RuntimeError):
    """A run that diverged or could not finish; carries the time and the state.

    Parameters
    ----------
    message : str
        What happened, e.g. "nac: the state diverged".
    t : float
        When, s.
    state : dict
        Every state by name at that time.
    hint : str, optional
        What to do about it; shown after the time, before the state.
    """

    def __init__(self, message: str, t: float, state: dict[str, float],
                 hint: str | None = None):
        shown = ", ".join(f"{k}={v:.6g}" for k, v in state.items())
        advice = f"; {hint}" if hint else ""
        super().__init__(f"{message} at t = {t:.6g} s{advice}; state: {shown}")
        self.t = t
        self.state = state
        self.hint = hint


class SimulationInterrupted(KeyboardInterrupt):
    """Ctrl-C (SIGINT) stopped a run inside its compiled loop; carries the time reached and
    the state there. A KeyboardInterrupt, so a script stops as on any Ctrl-C.

    Parameters
    ----------
    message : str
        Which run, e.g. "nac on case2".
    t : float
        The time the run reached, s.
    t_end : float
        The time it was to reach, s.
    state : dict
        Every state by name at ``t`` (empty for a batch, which keeps no final states).
    """

    status = "interrupted"

    def __init__(self, message: str, t: float, t_end: float, state: dict[str, float]):
        super().__init__(f"{message}: interrupted at t = {t:.6g} s of {t_end:.6g} s")
        self.t = t
        self.t_end = t_end
        self.state = state


@dataclass(frozen=True)
class SolverStats:
    """What the integrator did.

    Attributes
    ----------
    method : str
        "dopri5", "rk4", a SciPy method name ("RK45", ...), or "zoh <period> s" for a
        sampled loop.
    backend : str
        "numba" or "scipy".
    accepted_steps : int
        Steps taken (for the scipy backend: ``len(sol.t) - 1`` summed over the segments
        between road breakpoints).
    rejected_steps : int or None
        Steps rejected by the error control; None where the backend does not report it
        (scipy).
    rhs_evaluations : int
        Right-hand-side evaluations.
    """

    method: str
    backend: str
    accepted_steps: int
    rejected_steps: int | None
    rhs_evaluations: int


class SignalAccess:
    """Column access to a result's ``signals``: ``res.t``, ``res["xs"]`` and ``res.xs``."""

    signals: dict[str, np.ndarray]

    @property
    def t(self) -> np.ndarray:
        return self.signals["t"]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signals[name]

    def __getattr__(self, name: str) -> np.ndarray:
        sig = self.__dict__.get("signals")
        if sig is not None and name in sig:
            return sig[name]
        raise AttributeError(name)


@dataclass(frozen=True, eq=False)
class Result(SignalAccess):
    """The time series of one run on a uniform output grid, with its inputs and metrics.

    Built by :func:`suspensionlab.sim.simulate` (and ``simulate_sampled``); not meant to be
    built by hand. A signal is read as ``res["xs"]`` or ``res.xs``.

    Attributes
    ----------
    system : str
        "passive", "nac", "annc" (or their sampled variants).
    road : Road
        The road it ran on.
    params : Params
        The parameters it ran with.
    signals : dict of str to ndarray
        Every signal on the output grid, SI units (u in mA): ``t`` (s), the states (``xs``,
        ``vs``, ``xu``, ``vu``, ``PL``, ``Av``, and for the controllers ``xf``, ``XL``, the
        RBF weights and ``beta_hat``) and the derived signals (``xr``, ``vr``, ``F_Dt`` the
        unclipped tire force, ``F_contact`` the contact force >= 0, ``Rh``, ``ST``, ``u``,
        ``as``, and for the controllers the errors ``z1``-``z4`` and their internals).
    stats : SolverStats
        What the integrator did.
    extra_columns : tuple of str
        The controller's signals beyond :data:`BASE_COLUMNS`.
    diagnostics : dict
        Checks made by the producer of the result (``simulate_sampled`` stores its
        full-rate ``limit_cycle`` here).
    t : ndarray
        The output times, s.
    columns : tuple of str
        Every column of :meth:`to_dataframe`.
    metrics : dict
        The metric dict (:mod:`suspensionlab.scoring.metrics`; units in ``METRIC_UNITS``).
    compensation_windows : list of float
        Compensation (%) per road window.
    limit_cycle : LimitCycle
        Whether the valve current keeps oscillating once the road input is over
        (:func:`suspensionlab.scoring.metrics.detect_limit_cycle`); true when detected.

    Examples
    --------
    >>> from suspensionlab import simulate
    >>> res = simulate("passive", case=1, t_end=1.0)
    >>> res  # doctest: +ELLIPSIS
    Result(system='passive', road='case1', samples=1001, t_end=1 s, status='ok', solver=...)
    >>> res.xs.shape, res["xs"] is res.xs, res.metrics["liftoff_intervals"]
    ((1001,), True, [])
    """

    system: str
    road: Road
    params: Params
    signals: dict[str, np.ndarray]
    stats: SolverStats
    extra_columns: tuple[str, ...] = field(default=())
    diagnostics: dict[str, Any] = field(default_factory=dict)

    def __repr__(self) -> str:
        name = self.road.name if len(self.road.name) <= 40 else self.road.name[:37] + "..."
        status = "limit cycle" if self.limit_cycle else "ok"
        return (f"Result(system={self.system!r}, road={name!r}, samples={self.t.size}, "
                f"t_end={float(self.t[-1]):g} s, status={status!r}, "
                f"solver='{self.stats.method}, {self.stats.accepted_steps} steps')")

    @property
    def columns(self) -> tuple[str, ...]:
        return BASE_COLUMNS + self.extra_columns

    @cached_property
    def metrics(self) -> dict[str, Any]:
        """The metric dict (see :mod:`suspensionlab.scoring.metrics` for the definitions)."""
        return _metrics.compute(self.t, self.signals, self.params.W, self.params.ST_C,
                                self.params.ST_E, self.road.amplitude_windows())

    @cached_property
    def limit_cycle(self) -> _metrics.LimitCycle:
        """Whether u keeps oscillating after the road input (true when detected)."""
        stored = self.diagnostics.get("limit_cycle")
        if stored is not None:
            return stored
        t_from = _metrics.road_input_end(self.road.breakpoints(np.inf))
        return _metrics.detect_limit_cycle(self.t, self.signals["u"], t_from)

    @cached_property
    def compensation_windows(self) -> list[float]:
        """Compensation (%) per road window (Case 2: [bump, pothole]; docs/model.md section 7)."""
        return _metrics.compensation_windows(self.t, self.signals["xs"], self.signals["xr"],
                                             self.road.amplitude_windows())

    def plot(self, fig: Any = None) -> Any:
        """The run as a Matplotlib figure: xs and the road, ST with its limits, F_Dt / W with
        the liftoff intervals (:func:`suspensionlab.sim.plotting.draw_run`; the same figure
        ``suspensionlab run --out`` writes).

        Parameters
        ----------
        fig : matplotlib.figure.Figure, optional
            An empty figure to draw into (default: a new ``matplotlib.pyplot`` figure, which
            Jupyter shows).

        Returns
        -------
        matplotlib.figure.Figure
            The figure; ``fig.savefig("run.png")`` writes it.
        """
        return draw_run(self, fig)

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

    def to_parquet(self, path: str | Path) -> Path:
        """Write the time series as Parquet, atomically.

        Parameters
        ----------
        path : str or Path
            The file to write.
        """
        return atomic_write(path, lambda f: self.to_dataframe().to_parquet(f, index=False),
                            binary=True)

    def metrics_json(self) -> str:
        """The metrics as strict JSON (RFC 8259): NaN and infinities become null."""
        return json.dumps(json_safe(self.metrics), indent=2, allow_nan=False)


def json_safe(obj: Any) -> Any:
    """``obj`` with NaN and infinities replaced by None and NumPy scalars and arrays made
    Python, recursively, so that ``json.dumps(..., allow_nan=False)`` accepts it.

    Parameters
    ----------
    obj : object
        A dict, list, tuple, NumPy array or scalar, or anything else (kept).
    """
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if np.isfinite(obj) else None
    return obj



