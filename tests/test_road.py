import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from suspensionlab.road import Road, case, from_csv, from_samples, sinusoid


def test_case_formulas():
    r = case(1)
    xr, vr = r(np.array([0.4, 0.5, 0.625, 0.75, 0.8]))
    assert xr == pytest.approx([0, 0, 0.05, 0, 0], abs=1e-12)
    r2 = case(2)
    xr2, _ = r2(np.array([0.5625, 2.0625]))
    assert xr2 == pytest.approx([0.05, -0.05])
    assert case(3)(0.625)[0][0] == pytest.approx(0.07)
    assert case(4)(0.625)[0][0] == pytest.approx(-0.08)
    with pytest.raises(ValueError):
        case(5)


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_cases_continuous_with_breakpoints(n):
    r = case(n)
    bps = r.breakpoints(3.0)
    assert len(bps) == 2 * len(r.windows)
    for b in bps:
        lo = r(b - 1e-9)
        hi = r(b + 1e-9)
        assert abs(lo[0][0] - hi[0][0]) < 1e-9  # xr continuous
        assert abs(lo[1][0] - hi[1][0]) < 1e-6  # vr continuous too


@given(st.floats(0.0, 3.0))
def test_vr_is_derivative_of_xr(t):
    r = case(2)
    h = 1e-6
    if any(abs(t - b) < 2 * h for b in r.breakpoints(3.0)):
        return
    num = (r(t + h)[0][0] - r(t - h)[0][0]) / (2 * h)
    assert r(t)[1][0] == pytest.approx(num, abs=1e-5)


def test_window_that_ends_before_it_starts():
    with pytest.raises(ValueError, match="ends .* before it starts"):
        Road("bad", windows=np.array([[1.0, 0.5, 0.01, 3.0]]))


def test_table_road_spline_and_derivative(tmp_path):
    t = np.linspace(0, 2, 41)
    x = 0.01 * np.sin(3 * t)
    f = tmp_path / "road.csv"
    f.write_text("t,xr\n" + "\n".join(f"{a},{b}" for a, b in zip(t, x)))
    r = from_csv(f)
    tt = np.linspace(0.1, 1.9, 50)
    xr, vr = r(tt)
    assert xr == pytest.approx(0.01 * np.sin(3 * tt), abs=2e-5)
    h = 1e-6
    num = (r(tt + h)[0] - r(tt - h)[0]) / (2 * h)
    assert vr == pytest.approx(num, abs=1e-6)
    # held at the end values outside the table
    assert r(5.0)[0][0] == pytest.approx(x[-1]) and r(5.0)[1][0] == 0.0


def test_table_rejects_bad_data():
    with pytest.raises(ValueError, match="strictly increasing"):
        from_samples([0, 1, 1], [0, 0, 0])
    with pytest.raises(ValueError, match="non-finite"):
        from_samples([0, 1], [0, math.nan])


def test_sinusoid():
    r = sinusoid(0.01, 10.0)
    assert r(0.3)[0][0] == pytest.approx(0.01 * math.sin(3.0))
    assert r(0.3)[1][0] == pytest.approx(0.1 * math.cos(3.0))
