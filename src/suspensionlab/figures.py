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


def plot_controller(res: Result, path: str | Path) -> Path:
    """The controller's internals for one run: u, PL, z1..z4, beta_hat, weight norms, rho_f."""
    t = res.t
    fig, ax = plt.subplots(3, 2, figsize=(10, 7.5), sharex=True)
    ax[0, 0].plot(t, res.u, color="tab:red", lw=1.2, label="u")
    ax[0, 0].set_ylabel("valve current u (mA)")
    ax[0, 1].plot(t, res.PL / 1e6, color="tab:red", lw=1.2, label="PL")
    for y in (res.params.Ps, -res.params.Ps):
        ax[0, 1].axhline(y / 1e6, color="k", ls=":", lw=1)
    ax[0, 1].set_ylabel("PL (MPa), +-Ps dotted")
    for i, c in zip(range(1, 5), ("tab:blue", "tab:orange", "tab:green", "tab:purple")):
        z = res[f"z{i}"]
        peak = max(float(abs(z).max()), 1e-300)
        ax[1, 0].plot(t, z / peak, color=c, lw=1, label=f"z{i} / {peak:.2g}")
    ax[1, 0].set_ylabel("backstepping errors (normalised)")
    ax[1, 1].plot(t, res.beta_hat, color="tab:brown", lw=1.2, label="beta_hat")
    lo, hi = res.params.beta_bounds
    ax[1, 1].axhline(lo, color="k", ls=":", lw=1)
    ax[1, 1].axhline(hi, color="k", ls=":", lw=1)
    ax[1, 1].set_ylabel("beta_hat (1/(mA s))")
    for i, c in zip((2, 3, 4), ("tab:blue", "tab:orange", "tab:green")):
        ax[2, 0].plot(t, res[f"W{i}_norm"], color=c, lw=1.2, label=f"|W{i}|")
    ax[2, 0].set_ylabel("RBF weight norms")
    ax[2, 1].plot(t, res.rho_f, color="tab:red", lw=1.2, label="rho_f")
    ax[2, 1].set_ylabel("rho_f (1/s)")
    for a in ax.ravel():
        a.grid(alpha=0.3)
        a.legend(loc="upper right", fontsize=7, frameon=False)
    for a in ax[2]:
        a.set_xlabel("time (s)")
    fig.suptitle(f"{res.system} controller on {res.road.name}")
    fig.tight_layout()
    return _save(fig, path)


# --- the paper's figures (section 4) -------------------------------------------------------

def _style(ax, xlabel="time (s)"):
    ax.set_xlabel(xlabel)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8, frameon=False)


def _window(ax, res: Result, pad: float = 0.3):
    w = res.road.amplitude_windows()
    if w:
        ax.set_xlim(max(0.0, w[0][0] - pad), min(res.t[-1], w[-1][1] + 1.2))


def fig_tracking(nac: Result, kind: str = "position"):
    """Figures 5 and 6: the filter output, the sprung mass and their error."""
    fig, ax = plt.subplots(2, 1, figsize=(6.5, 5), sharex=True,
                           gridspec_kw={"height_ratios": [2, 1]})
    if kind == "position":
        a, b, unit, scale = nac.xf, nac.xs, "cm", 100.0
        la, lb = "filter output xf", "sprung mass xs"
    else:
        a, b, unit, scale = nac.vf, nac.vs, "cm/s", 100.0
        la, lb = "filter output dxf/dt", "sprung mass vs"
    ax[0].plot(nac.t, a * scale, color="k", lw=1.2, ls="--", label=la)
    ax[0].plot(nac.t, b * scale, color="tab:red", lw=1.4, label=lb)
    ax[0].set_ylabel(f"{kind} ({unit})")
    ax[1].plot(nac.t, (b - a) * scale, color="tab:purple", lw=1.2, label="error")
    ax[1].set_ylabel(f"error ({unit})")
    for x in ax:
        _style(x)
        _window(x, nac)
    ax[0].set_xlabel("")
    return fig


def fig_tire_force(runs: dict, case: int):
    """Figures 7 and 10: F_Dt against W, liftoff (dark) and overload (light) shaded."""
    fig, ax = plt.subplots(figsize=(6.5, 4))
    W = runs["nac", case].params.W
    for s in ("passive", "annc", "nac"):
        r = runs[s, case]
        ax.plot(r.t, r.F_Dt, **STYLE[s])
        for a, b in r.metrics["overload_intervals"]:
            ax.axvspan(a, b, color=STYLE[s]["color"], alpha=0.08, lw=0)
        for a, b in r.metrics["liftoff_intervals"]:
            ax.axvspan(a, b, color=STYLE[s]["color"], alpha=0.22, lw=0)
    ax.axhline(W, color="k", ls=":", lw=1, label="W = (ms + mu) g")
    ax.axhline(-W, color="k", ls=":", lw=1)
    ax.set_ylabel("dynamic tire force F_Dt (N)")
    _style(ax)
    ax.legend(loc="lower right", fontsize=8, frameon=True, framealpha=0.9)
    _window(ax, runs["nac", case])
    return fig


def fig_position(runs: dict, case: int):
    """Figures 8, 11, 14, 16: the sprung-mass position."""
    fig, ax = plt.subplots(figsize=(6.5, 4))
    r0 = runs["nac", case]
    ax.plot(r0.t, r0.xr * 100, color="0.75", lw=1, label="road xr")
    for s in ("passive", "annc", "nac"):
        ax.plot(runs[s, case].t, runs[s, case].xs * 100, **STYLE[s])
    ax.set_ylabel("sprung-mass position xs (cm)")
    _style(ax)
    _window(ax, r0)
    return fig


def fig_travel(runs: dict, case: int):
    """Figures 9, 13, 15, 17: the suspension travel with ST_C and ST_E."""
    fig, ax = plt.subplots(figsize=(6.5, 4))
    r0 = runs["nac", case]
    for s in ("passive", "annc", "nac"):
        ax.plot(runs[s, case].t, runs[s, case].ST * 100, **STYLE[s])
    ax.axhline(r0.params.ST_C * 100, color="k", ls=":", lw=1, label="ST_C, ST_E")
    ax.axhline(r0.params.ST_E * 100, color="k", ls=":", lw=1)
    ax.set_ylabel("suspension travel ST (cm)")
    _style(ax)
    _window(ax, r0)
    return fig


def fig_frequency(sweep: list[dict], band: tuple[float, float]):
    """Figure 12: sprung-mass acceleration amplitude against road frequency."""
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for s in ("passive", "annc", "nac"):
        rows = [r for r in sweep if r["system"] == s]
        if rows:
            ax.plot([r["omega"] for r in rows], [r["accel_amplitude"] for r in rows],
                    marker="o", ms=3, **STYLE[s])
    ax.axvspan(*band, color="tab:green", alpha=0.12, lw=0, label="18-50 rad/s")
    ax.set_xscale("log")
    ax.set_xlabel("road frequency (rad/s)")
    ax.set_ylabel("sprung-mass acceleration amplitude (m/s^2)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, frameon=False)
    return fig


def save_both(fig, stem: Path) -> tuple[Path, Path]:
    """Save a figure as PNG and SVG (atomically) and close it."""
    png = Path(f"{stem}.png")
    svg = Path(f"{stem}.svg")
    atomic_write(png, lambda f: fig.savefig(f, format="png", dpi=150, bbox_inches="tight",
                                            metadata={"Software": None}), binary=True)
    atomic_write(svg, lambda f: fig.savefig(f, format="svg", bbox_inches="tight",
                                            metadata={"Date": None}), binary=True)
    plt.close(fig)
    return png, svg
