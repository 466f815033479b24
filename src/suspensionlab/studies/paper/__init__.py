"""The paper's section 4: its experiments (:mod:`.experiments`, every system on Cases 1-4 and
the frequency sweep) and its reported numbers and claims beside this project's
(:mod:`.claims`)."""

from .claims import evaluate_claims
from .experiments import Plan, run_all, run_cases

__all__ = ["Plan", "run_all", "run_cases", "evaluate_claims"]
