"""The whole vehicle: a full car (7 degrees of freedom) with four electrohydraulic corners
(docs/vehicle.md).

- :mod:`.params`: :class:`~.params.FullCarParams` (geometry, inertias, four quarter cars);
- :mod:`.fullcar`: the compiled model and its closed-loop templates;
- :mod:`.road4`: roads for four wheels (rear delay, ISO left/right coherence, one-sided events);
- :mod:`.simulate`: the full-car systems, run by ``simulate(system, vehicle="full", ...)``;
- :mod:`.result`: :class:`~.result.FullCarResult`.
"""
