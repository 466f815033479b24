"""``suspensionlab tune``: multi-objective tuning of a controller (docs/tune.md).

- :mod:`.spec`: the TOML spec and its checks;
- :mod:`.study`: the Optuna study: evaluation over the sampled hardware loop, resumable runs;
- :mod:`.pareto`: the trials table, the Pareto set and the output files.
"""

from .spec import TuneSpec, hardware_for, load_spec, spec_from_dict
from .study import TuneFailed, evaluate, export, run

__all__ = ["TuneSpec", "load_spec", "spec_from_dict", "hardware_for", "run", "export",
           "evaluate", "TuneFailed"]
