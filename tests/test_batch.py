"""simulate_batch: the same numbers as simulate, in parallel."""

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from suspensionlab import simulate, simulate_batch
from suspensionlab.params import ParameterError

KEYS = ("max_abs_xs", "st_min", "st_max", "rh_max", "tire_load_ratio_max", "pl_max_abs",
        "u_max_abs", "rms_accel", "st_oscillation", "compensation_pct")


@pytest.mark.parametrize("system,case", [("passive", 2), ("nac", 3), ("annc", 4)])
def test_batch_equals_simulate(system, case):
    variants = [{"ms": 260.0}, {"ms": 290.0, "Kt": 2.0e5}, {"Cs": 1500.0}]
    df = simulate_batch(system, variants, case=case)
    assert list(df["status"]) == ["ok"] * 3
    for i, v in enumerate(variants):
        m = simulate(system, case=case, params=v).metrics
        for k in KEYS:
            assert df[k][i] == pytest.approx(m[k], rel=1e-12, abs=1e-15), (i, k)
        assert df["liftoff_intervals"][i] == m["liftoff_intervals"]


@settings(max_examples=8, deadline=None)
@given(st.lists(st.floats(200.0, 400.0), min_size=1, max_size=6))
def test_batch_order_and_identity(masses):
    df = simulate_batch("passive", [{"ms": m} for m in masses], case=1)
    assert list(df["ms"]) == masses
    # heavier body, smaller body acceleration on the same bump (monotone physics)
    order = np.argsort(masses)
    acc = df["rms_accel"].to_numpy()[order]
    assert np.all(np.diff(acc) <= 1e-12) or len(set(masses)) < len(masses)


def test_dataframe_variants_and_threads():
    frame = pd.DataFrame({"ms": [250.0, 300.0], "Ku": [2.9e-6, 3.2e-6]})
    a = simulate_batch("nac", frame, case=1, threads=1)
    b = simulate_batch("nac", frame.to_dict(orient="records"), case=1)
    assert a["max_abs_xs"].tolist() == b["max_abs_xs"].tolist()


def test_diverging_variant_is_reported_not_raised():
    df = simulate_batch("nac", [{}, {"kappa_Rh": 200.0}], case=2, max_steps=300_000)
    assert df["status"][0] == "ok"
    assert df["status"][1] != "ok" and 0.5 < df["t_stop"][1] < 1.0
    assert df["max_abs_xs"][1] is None or np.isnan(df["max_abs_xs"][1])


def test_bad_variants_rejected_before_work():
    with pytest.raises(ParameterError, match=r"variant 1: ms: .*allowed range"):
        simulate_batch("passive", [{}, {"ms": -5.0}], case=1)
    with pytest.raises(ParameterError, match="unknown parameter"):
        simulate_batch("passive", [{"mass": 1.0}], case=1)
    with pytest.raises(ValueError, match="empty"):
        simulate_batch("passive", [], case=1)
