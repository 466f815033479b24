"""Matplotlib figures, styled as journal figures (labelled axes with units, limits as lines)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .results import Result, atomic_write  # noqa: E402

STYLE = {"passive": dict(color="0.45", ls="--", lw=1.2, label="passive"),
         "annc": dict(color="tab:blue", ls="-.", lw=1.2, label="ANNC (unfiltered)"),
         "nac": dict(color="tab:red", ls="-", lw=1.5, label="NAC (filtered)")}


def _save(fig, path: Path) -> Path:
    path = Path(path)
    fmt = path.suffix.lstrip(".") or "png"
    atomic_write(path, lambda f: fig.savefig(f, format=fmt, dpi=150, bbox_inches="tight",
                                             metadata={"Date": None} if fmt == "svg" else None),
                 binary=True)
    plt.close(fig)
    return path


def plot_run(res: Result, path: str | Path) -> Path:
    """xs, ST with its limits, and F_Dt / W with the liftoff line, for one run."""
    fig, ax = plt.subplots(3, 1, figsize=(6.5, 7), sharex=True)
    t = res.t
    ax[0].plot(t, res.xr * 100, color="0.6", lw=1, label="road xr")
    ax[0].plot(t, res.xs * 100, color="tab:red", lw=1.4, label="sprung mass xs")
    ax[0].set_ylabel("position (cm)")
    ax[1].plot(t, res.ST * 100, color="tab:red", lw=1.4, label="ST")
    for lim, name in ((res.params.ST_C, "ST_C"), (res.params.ST_E, "ST_E")):
        ax[1].axhline(lim * 100, color="k", ls=":", lw=1)
        ax[1].annotate(name, (t[-1], lim * 100), ha="right", va="bottom", fontsize=8)
    ax[1].set_ylabel("suspension travel (cm)")
    ax[2].plot(t, res.F_Dt / res.params.W, color="tab:red", lw=1.4, label="F_Dt / W")
    for y in (1, -1):
        ax[2].axhline(y, color="k", ls=":", lw=1)
    for a, b in res.metrics["liftoff_intervals"]:
        ax[2].axvspan(a, b, color="tab:orange", alpha=0.3, lw=0)
    ax[2].set_ylabel("dynamic tire force / W (-)")
    ax[2].set_xlabel("time (s)")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(loc="upper right", fontsize=8)
    fig.suptitle(f"{res.system} on {res.road.name}")
    return _save(fig, path)
