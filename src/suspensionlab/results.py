"""The result of one simulation: time series, metrics, tables and atomic export."""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from . import metrics as _metrics
from .params import Params
from .road import Road

# the columns every result has, in this order (passive runs have PL = Av = u = 0)
BASE_COLUMNS = ("t", "xs", "vs", "xu", "vu", "PL", "Av", "xr", "vr", "F_Dt", "F_contact",
                "Rh", "ST", "u", "as")


class SimulationError(RuntimeError):
    """A run that diverged or could not finish; carries the time and the state."""

    def __init__(self, message: str, t: float, state: dict[str, float]):
        shown = ", ".join(f"{k}={v:.6g}" for k, v in state.items())
        super().__init__(f"{message} at t = {t:.6g} s; state: {shown}")
        self.t = t
        self.state = state


@dataclass(frozen=True)
class SolverStats:
    method: str
    backend: str
    accepted_steps: int
    rejected_steps: int
    rhs_evaluations: int


@dataclass(frozen=True, eq=False)
class Result:
    """Time series of one run on a uniform output grid, with its inputs."""

    system: str
    road: Road
    params: Params
    signals: dict[str, np.ndarray]
    stats: SolverStats
    extra_columns: tuple[str, ...] = field(default=())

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

    @property
    def columns(self) -> tuple[str, ...]:
        return BASE_COLUMNS + self.extra_columns

    @cached_property
    def metrics(self) -> dict[str, Any]:
        """The metric dict (see :mod:`suspensionlab.metrics` for the definitions)."""
        return _metrics.compute(self.t, self.signals, self.params.W, self.params.ST_C,
                                self.params.ST_E, self.road.amplitude_windows())

    @cached_property
    def compensation_windows(self) -> list[float]:
        """Compensation (%) per road window (Case 2: [bump, pothole]; MODEL.md section 7)."""
        return _metrics.compensation_windows(self.t, self.signals["xs"], self.signals["xr"],
                                             self.road.amplitude_windows())

    def to_dataframe(self):
        """A pandas DataFrame with one column per signal (SI units, u in mA)."""
        import pandas as pd

        return pd.DataFrame({c: self.signals[c] for c in self.columns})

    def to_csv(self, path: str | Path) -> Path:
        """Write the time series as CSV, atomically."""
        return atomic_write(path, lambda f: self.to_dataframe().to_csv(f, index=False))

    def to_parquet(self, path: str | Path) -> Path:
        """Write the time series as Parquet, atomically."""
        return atomic_write(path, lambda f: self.to_dataframe().to_parquet(f, index=False),
                            binary=True)

    def metrics_json(self) -> str:
        return json.dumps(self.metrics, indent=2, allow_nan=True)


def atomic_write(path: str | Path, writer, binary: bool = False) -> Path:
    """Write through a temporary file in the same directory, then rename over ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb" if binary else "w", newline=None if binary else "") as f:
            writer(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    return atomic_write(path, lambda f: f.write(text))
