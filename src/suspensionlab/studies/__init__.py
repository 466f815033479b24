"""Studies built on the simulator.

- :mod:`.compare`: the controller league (``compare``): every controller on the same roads and
  scores, its league table and figures, quarter car and full car;
- :mod:`.paper`: the paper's section 4 experiments and its claims beside this project's;
- :mod:`.tune`: multi-objective tuning of a controller over the sampled hardware loop;
- :mod:`.sweep`: Monte Carlo and grid sweeps on Dask, resumable;
- :mod:`.robustness`: a design run on many true plants;
- :mod:`.onhardware`: the NAC on hardware beside the baselines.

Imports: everything below (api, figures, vehicle, sim, ...), never apps.
"""
