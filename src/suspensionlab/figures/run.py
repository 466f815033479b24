"""Matplotlib figures, styled as journal figures (labelled axes with units, limits as lines)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ..infra.outdir import atomic_write
from ..sim.plotting import SYSTEM_LABELS, draw_run, legend_right
from ..sim.results import Result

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


_NAME = SYSTEM_LABELS
_legend_right = legend_right


def plot_run(res: Result, path: str | Path | None = None):
    """xs, ST with its limits, and F_Dt / W with the liftoff intervals, for one run
    (:func:`suspensionlab.sim.plotting.draw_run`, as :meth:`Result.plot`).

    Parameters
    ----------
    res : Result
        The run.
    path : str or Path, optional
        Write the figure there (atomically; the format from the suffix, default PNG) and
        close it.

    Returns
    -------
    matplotlib.figure.Figure or Path
        The figure when no ``path`` is given; else the path written.
    """
    fig = draw_run(res)
    return fig if path is None else _save(fig, path)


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

def _style(ax, xlabel="time (s)", ncol=4):
    """Axis label and grid; the legend goes in a row above the axes, clear of every curve and
    limit line (the paper's figures are read for their peaks, which a legend inside hides)."""
    ax.set_xlabel(xlabel)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.02), ncol=ncol, borderaxespad=0.0,
              fontsize=8, frameon=False, columnspacing=1.5, handlelength=2.5)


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
        la, lb, le = "filter output xf", "sprung mass xs", "xs - xf"
    else:
        a, b, unit, scale = nac.vf, nac.vs, "cm/s", 100.0
        la, lb, le = "filter output dxf/dt", "sprung mass vs", "vs - dxf/dt"
    ax[0].plot(nac.t, a * scale, color="k", lw=1.2, ls="--", label=la)
    ax[0].plot(nac.t, b * scale, color="tab:red", lw=1.4, label=lb)
    ax[0].set_ylabel(f"{kind} ({unit})")
    ax[1].plot(nac.t, (b - a) * scale, color="tab:purple", lw=1.2)
    ax[1].set_ylabel(f"error {le} ({unit})")
    _style(ax[0], xlabel="", ncol=2)
    ax[1].set_xlabel("time (s)")
    ax[1].grid(alpha=0.3)
    for x in ax:
        _window(x, nac)
    return fig


def fig_tire_force(runs: dict, case: int):
    """Figures 7 and 10: the dynamic tire force F_Dt of eq. 4 (unclipped) against +-W, and
    below it the contact force F_contact = W + max(F_Dt, -W) (never below 0); liftoff (dark)
    and |F_Dt| > W (light) shaded in each system's colour."""
    fig, ax = plt.subplots(2, 1, figsize=(6.5, 5.4), sharex=True,
                           gridspec_kw={"height_ratios": [2.2, 1]})
    W = runs["nac", case].params.W
    for s in ("passive", "annc", "nac"):
        r = runs[s, case]
        ax[0].plot(r.t, r.F_Dt / 1e3, **STYLE[s])
        ax[1].plot(r.t, r["F_contact"] / 1e3, **{**STYLE[s], "label": None})
        for a, b in r.metrics["overload_intervals"]:
            for x in ax:
                x.axvspan(a, b, color=STYLE[s]["color"], alpha=0.08, lw=0)
        for a, b in r.metrics["liftoff_intervals"]:
            for x in ax:
                x.axvspan(a, b, color=STYLE[s]["color"], alpha=0.22, lw=0)
    for y in (W, -W):
        ax[0].axhline(y / 1e3, color="k", ls=":", lw=1,
                      label="±W, W = (ms + mu) g" if y > 0 else None)
    ax[1].axhline(W / 1e3, color="k", ls=":", lw=1)
    ax[1].axhline(0.0, color="k", lw=0.6)
    # legend entries for the shaded bands (drawn in each system's colour), when there are any
    ms = [runs[s, case].metrics for s in ("passive", "annc", "nac")]
    if any(m["liftoff_intervals"] for m in ms):
        ax[0].fill_between([], [], color="0.3", alpha=0.35, lw=0,
                           label="dark band: liftoff (F_contact = 0)")
    if any(m["overload_intervals"] for m in ms):
        ax[0].fill_between([], [], color="0.3", alpha=0.12, lw=0,
                           label="light band: |F_Dt| > W")
    ax[0].set_ylabel("F_Dt (kN), eq. 4,\nunclipped")
    ax[1].set_ylabel("F_contact (kN)\n= W + max(F_Dt, -W)")
    ax[1].set_ylim(bottom=-0.05 * ax[1].get_ylim()[1])
    _style(ax[0], xlabel="", ncol=2)
    ax[1].set_xlabel("time (s)")
    ax[1].grid(alpha=0.3)
    for x in ax:
        _window(x, runs["nac", case])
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
    prm = r0.params
    ax.axhline(prm.ST_C * 100, color="k", ls=":", lw=1,
               label=f"ST_C = {prm.ST_C * 100:g}, ST_E = {prm.ST_E * 100:g} cm")
    ax.axhline(prm.ST_E * 100, color="k", ls=":", lw=1)
    ax.set_ylabel("suspension travel ST = xs - xu (cm)")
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
    ax.axvspan(*band, color="tab:green", alpha=0.12, lw=0,
               label=f"{band[0]:g}-{band[1]:g} rad/s (felt most)")
    ax.set_xscale("log")
    ax.set_ylabel("sprung-mass acceleration amplitude (m/s^2)")
    _style(ax, xlabel="road frequency (rad/s)")
    ax.grid(alpha=0.3, which="both")
    return fig


def save_both(fig, stem: Path) -> tuple[Path, Path]:
    """Save a figure as PNG and SVG (atomically) and close it; the same figure gives the same
    bytes every time (no date, and a fixed salt for the SVG's element ids, which Matplotlib
    otherwise draws at random)."""
    png = Path(f"{stem}.png")
    svg = Path(f"{stem}.svg")
    atomic_write(png, lambda f: fig.savefig(f, format="png", dpi=150, bbox_inches="tight",
                                            metadata={"Software": None}), binary=True)
    with plt.rc_context({"svg.hashsalt": "suspensionlab"}):
        atomic_write(svg, lambda f: fig.savefig(f, format="svg", bbox_inches="tight",
                                                metadata={"Date": None}), binary=True)
    plt.close(fig)
    return png, svg
