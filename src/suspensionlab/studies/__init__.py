"""Studies built on the simulator: automatic tuning (:mod:`.tune`) and Monte Carlo robustness
(:mod:`.robustness`)."""
