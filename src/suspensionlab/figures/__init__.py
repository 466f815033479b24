"""Figures: runs, the paper's figures and the full car, styled as journal figures.

- :mod:`.run`: a run's signals and the paper's figures (labelled axes, limits as lines);
- :mod:`.vehicle`: the full car's corners and warp.

Imports: vehicle, sim and below.
"""

from .run import plot_controller, plot_run, plt, save_both

__all__ = ["plot_run", "plot_controller", "save_both", "plt"]
