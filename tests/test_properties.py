"""Property tests (hypothesis): invariances a correct model must have, whatever the inputs."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from suspensionlab import simulate
from suspensionlab.road import Road, bump_window, flat, sinusoid


@settings(max_examples=10, deadline=None)
@given(ms=st.floats(200, 400), kt=st.floats(1.2e5, 3e5), cs=st.floats(300, 3000),
       kst=st.floats(0, 10), krh=st.floats(0, 5), system=st.sampled_from(["nac", "annc"]))
def test_rest_is_an_equilibrium_for_any_parameters(ms, kt, cs, kst, krh, system):
    res = simulate(system, road=flat(), t_end=0.5,
                   params={"ms": ms, "Kt": kt, "Cs": cs, "kappa_st": kst, "kappa_Rh": krh})
    for name in ("xs", "xu", "PL", "Av", "u", "z4"):
        assert np.max(np.abs(res[name])) <= 1e-12


@settings(max_examples=8, deadline=None)
@given(k=st.floats(0.2, 3.0), omega=st.floats(3.0, 80.0))
def test_passive_is_linear_below_liftoff(k, omega):
    """Scaling a small road scales the passive response (eqs. 1-4 are linear in contact)."""
    a = 1e-3
    r1 = simulate("passive", road=sinusoid(a, omega), t_end=2.0, rtol=1e-10)
    r2 = simulate("passive", road=sinusoid(k * a, omega), t_end=2.0, rtol=1e-10)
    assert not r2.metrics["liftoff_intervals"]
    assert np.max(np.abs(r2.xs - k * r1.xs)) <= 1e-6 * np.max(np.abs(k * r1.xs))


@pytest.mark.parametrize("system", ["passive", "nac", "annc"])
@pytest.mark.parametrize("shift_periods", [1, 3])
def test_time_invariance(system, shift_periods):
    """The same bump a whole number of road periods later gives the same response later."""
    w = 8 * math.pi
    dt_shift = shift_periods * 2 * math.pi / w
    r1 = simulate(system, road=bump_window(0.03, 0.5, 0.75, w), t_end=1.5)
    r2 = simulate(system, road=bump_window(0.03, 0.5 + dt_shift, 0.75 + dt_shift, w),
                  t_end=1.5 + dt_shift)
    k = int(round(dt_shift / 1e-3))
    for name in ("xs", "ST", "F_Dt"):
        a, b = r1[name], r2[name][k:]
        assert np.max(np.abs(a - b)) <= 1e-5 * np.max(np.abs(a)), name


def test_road_sum_is_superposition_for_passive():
    """A road of two windows equals the sum of two one-window roads (linear passive model,
    no liftoff)."""
    w = 8 * math.pi
    both = Road("two", windows=np.array([[0.5, 0.75, 0.005, w], [1.5, 1.75, -0.004, w]]))
    r = simulate("passive", road=both, t_end=3.0, rtol=1e-10)
    r1 = simulate("passive", road=bump_window(0.005, 0.5, 0.75, w), t_end=3.0, rtol=1e-10)
    r2 = simulate("passive", road=bump_window(-0.004, 1.5, 1.75, w), t_end=3.0, rtol=1e-10)
    assert np.max(np.abs(r.xs - (r1.xs + r2.xs))) <= 1e-6 * np.max(np.abs(r.xs))
