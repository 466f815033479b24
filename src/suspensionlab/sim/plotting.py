"""How one quarter-car run is drawn: :meth:`Result.plot` and
:func:`suspensionlab.figures.plot_run` share this one source.

It sits on the sim floor so that a Result can draw itself without importing the figures
floor above it; Matplotlib is imported only when a figure is drawn (``import suspensionlab``
does not load it).
"""

from __future__ import annotations

from typing import Any

#: How the systems of the paper are named in figure titles (others: their own name).
SYSTEM_LABELS = {"nac": "NAC (filtered)", "annc": "ANNC (unfiltered)", "passive": "passive"}


def legend_right(ax: Any, **kw: Any) -> None:
    """Legend outside the axes, to the right: it can never hide a curve or a limit line.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes.
    **kw
        More options of ``Axes.legend``.
    """
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8,
              frameon=False, **kw)


def draw_run(res: Any, fig: Any = None) -> Any:
    """xs, ST with its limits, and F_Dt / W with the liftoff intervals, for one run.

    Parameters
    ----------
    res : Result
        The run (a quarter-car result: ``xs``, ``xr``, ``ST``, ``F_Dt``, its params' W,
        ST_C, ST_E).
    fig : matplotlib.figure.Figure, optional
        An empty figure to draw into; default: a new one from ``matplotlib.pyplot.figure``
        (so that Jupyter shows it; close it with ``plt.close(fig)`` in a long loop).

    Returns
    -------
    matplotlib.figure.Figure
        The figure: three panels sharing the time axis (s).
    """
    if fig is None:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(7.5, 7))
    ax = fig.subplots(3, 1, sharex=True)
    t = res.t
    prm = res.params
    ax[0].plot(t, res.xr * 100, color="0.6", lw=1, label="road xr")
    ax[0].plot(t, res.xs * 100, color="tab:red", lw=1.4, label="sprung mass xs")
    ax[0].set_ylabel("position (cm)")
    ax[1].plot(t, res.ST * 100, color="tab:red", lw=1.4, label="ST = xs - xu")
    ax[1].axhline(prm.ST_C * 100, color="k", ls=":", lw=1,
                  label=f"ST_C = {prm.ST_C * 100:g} cm,\nST_E = {prm.ST_E * 100:g} cm")
    ax[1].axhline(prm.ST_E * 100, color="k", ls=":", lw=1)
    ax[1].set_ylabel("suspension travel (cm)")
    ax[2].plot(t, res.F_Dt / prm.W, color="tab:red", lw=1.4,
               label="F_Dt / W\n(eq. 4, unclipped)")
    ax[2].axhline(1, color="k", ls=":", lw=1, label="±1: |F_Dt| = W")
    ax[2].axhline(-1, color="k", ls=":", lw=1)
    for i, (a, b) in enumerate(res.metrics["liftoff_intervals"]):
        ax[2].axvspan(a, b, color="tab:orange", alpha=0.3, lw=0,
                      label="liftoff\n(F_contact = 0)" if i == 0 else None)
    ax[2].set_ylabel("dynamic tire force / W (-)")
    ax[2].set_xlabel("time (s)")
    for a in ax:
        a.grid(alpha=0.3)
        legend_right(a)
    fig.suptitle(f"{SYSTEM_LABELS.get(res.system, res.system)} on "
                 f"{res.road.description or res.road.name}", fontsize=10)
    fig.tight_layout()
    return fig
