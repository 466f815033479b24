import os

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile("ci", max_examples=30, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture(scope="session")
def cases():
    from suspensionlab import simulate

    out = {}
    for system in ("passive", "nac", "annc"):
        for c in (1, 2, 3, 4):
            out[system, c] = simulate(system, case=c)
    return out
