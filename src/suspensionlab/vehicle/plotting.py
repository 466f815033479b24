"""How full-car runs are drawn: :meth:`FullCarResult.plot` and
:func:`suspensionlab.figures.vehicle.fig_corner_motion` share this one source (on the vehicle
floor, so that a result draws itself without importing the figures floor above it).
Matplotlib is imported only when a figure is drawn.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from .params import CORNERS

COLORS = ("0.45", "tab:green", "tab:red", "tab:purple", "tab:blue", "tab:orange")
"""The colours of the overlaid runs, in order."""
CORNER_NAMES = {"fl": "front left", "fr": "front right", "rl": "rear left", "rr": "rear right"}


def draw_corner_motion(runs: Mapping[str, Any], title: str = "", fig: Any = None) -> Any:
    """The car's motion: body roll and pitch (mrad), the four travels ST (mm, with the
    travel limits ST_C and ST_E) and the four tire loads F_contact / W (0: the wheel is off
    the road), one line per run.

    Parameters
    ----------
    runs : mapping of label to FullCarResult
        Runs to overlay (their own time spans; a run may end earlier than the others).
    title : str
        The figure's title.
    fig : matplotlib.figure.Figure, optional
        An empty figure to draw into (default: a new ``matplotlib.pyplot`` figure, which
        Jupyter shows).

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not runs:
        raise ValueError("fig_corner_motion needs at least one run")
    if fig is None:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(13, 9.5), layout="constrained")
    else:
        fig.set_layout_engine("constrained")
    gs = fig.add_gridspec(3, 4)
    ax_roll = fig.add_subplot(gs[0, 0:2])
    ax_pitch = fig.add_subplot(gs[0, 2:4], sharex=ax_roll)
    ax_st = [fig.add_subplot(gs[1, i], sharex=ax_roll) for i in range(4)]
    ax_f = [fig.add_subplot(gs[2, i], sharex=ax_roll) for i in range(4)]
    for (label, r), c in zip(runs.items(), COLORS):
        t = r.t
        kw = dict(color=c, lw=1.1, label=label)
        ax_roll.plot(t, 1e3 * r["roll"], **kw)
        ax_pitch.plot(t, 1e3 * r["pitch"], **kw)
        for i, w in enumerate(CORNERS):
            prm = r.params.corners[i]
            ax_st[i].plot(t, 1e3 * r[f"ST_{w}"], **kw)
            ax_f[i].plot(t, r[f"F_contact_{w}"] / prm.W, **kw)
    first = next(iter(runs.values()))
    for i, w in enumerate(CORNERS):
        prm = first.params.corners[i]
        for lim in (prm.ST_C, prm.ST_E):
            ax_st[i].axhline(1e3 * lim, color="k", lw=0.7, ls=":")
        ax_f[i].axhline(0.0, color="k", lw=0.7, ls=":")
        ax_f[i].axhline(1.0, color="0.7", lw=0.6)
        ax_st[i].set_title(f"travel ST_{w} ({CORNER_NAMES[w]})", fontsize=9)
        ax_f[i].set_title(f"tire load F_contact_{w} / W", fontsize=9)
        ax_f[i].set_xlabel("time (s)")
    ax_st[0].set_ylabel("ST (mm); limits dotted")
    ax_f[0].set_ylabel("F_contact / W (-)")
    ax_roll.set_title("roll phi (left side up > 0)", fontsize=9)
    ax_pitch.set_title("pitch theta (nose down > 0)", fontsize=9)
    ax_roll.set_ylabel("angle (mrad)")
    for ax in (ax_roll, ax_pitch, *ax_st, *ax_f):
        ax.grid(alpha=0.3)
    ax_roll.legend(ncol=min(4, len(runs)), fontsize=8, loc="upper right")
    ends = [float(r.t[-1]) for r in runs.values()]
    ax_roll.set_xlim(0.0, max(ends))
    if title:
        fig.suptitle(title, fontsize=11)
    return fig
