"""The controller league, ``suspensionlab compare``: one study under one name.

- :mod:`.run`: the plan of runs, one run per job and :func:`compare` (the DataFrame of rows);
- :mod:`.league`: the league table (:func:`league`), its figures and files
  (:func:`write_league`);
- :mod:`.full`: the full car's road specs and runs.
"""

from .league import relative_to_passive, write_league
from .run import BUDGETS, Job, compare, plan, run_job

# league is the module (its function is league.league): a face never hides a module
__all__ = ["compare", "plan", "run_job", "Job", "BUDGETS", "relative_to_passive",
           "write_league"]
