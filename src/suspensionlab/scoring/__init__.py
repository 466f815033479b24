"""Scores of a run: the paper's metrics, ISO 2631-1 comfort and the arena's scores.

- :mod:`.metrics`: the performance measures of one run (docs/model.md sections 2 and 7);
- :mod:`.comfort`: ISO 2631-1:1997 frequency weighting, r.m.s., VDV, MTVV (docs/comfort.md);
- :mod:`.scores`: what a ride engineer reads off a road test (:func:`~.scores.scores`).

Imports: nothing of the package.
"""

from . import comfort, metrics, scores
from .scores import SCORE_KEYS, SCORE_LABELS

# scores is the module (its function is scores.scores): a face never hides a module
__all__ = ["comfort", "metrics", "scores", "SCORE_KEYS", "SCORE_LABELS"]
