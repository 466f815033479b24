"""Figures of the full car (matplotlib, Agg backend; docs/vehicle.md, section 12)."""

from __future__ import annotations

from collections.abc import Mapping

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402

from ..vehicle.plotting import COLORS, CORNER_NAMES, draw_corner_motion  # noqa: E402

_COLORS = COLORS
_NAMES = CORNER_NAMES


def fig_corner_motion(runs: Mapping[str, object], title: str = ""):
    """The car's motion: body roll and pitch (mrad), the four travels ST (mm, with the
    travel limits ST_C and ST_E) and the four tire loads F_contact / W (0: the wheel is off
    the road), one line per run (:func:`suspensionlab.vehicle.plotting.draw_corner_motion`,
    as :meth:`FullCarResult.plot`).

    Parameters
    ----------
    runs : mapping of label to FullCarResult
        Runs to overlay (their own time spans; a run may end earlier than the others).
    title : str
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    return draw_corner_motion(runs, title)


def warp(r, name: str = "PL") -> np.ndarray:
    """The warp combination x_fl - x_fr - x_rl + x_rr of a corner signal (a rigid body's
    corner displacements have none, docs/vehicle.md section 4)."""
    return r[f"{name}_fl"] - r[f"{name}_fr"] - r[f"{name}_rl"] + r[f"{name}_rr"]
