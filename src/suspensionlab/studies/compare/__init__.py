"""The controller league, ``suspensionlab compare``: one study under one name.

- :mod:`.run`: the plan of runs, one run per job and :func:`compare` (the DataFrame of rows);
- :mod:`.league`: the league table (:func:`league`), its figures and files
  (:func:`write_league`);
- :mod:`.full`: the full car's road specs and runs.
"""

from .run import BUDGETS, Job, compare, plan, run_job

# the league's tables and figures (matplotlib) are imported where they are written, from
# .league: `import suspensionlab` runs compare without drawing
__all__ = ["compare", "plan", "run_job", "Job", "BUDGETS"]
