"""simulate_batch: the same numbers as simulate, in parallel."""

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from suspensionlab import simulate, simulate_batch
from suspensionlab.model.params import ParameterError, Params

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


def test_parameter_columns_hold_the_value_used():
    """A variant that does not override a parameter another one does shows the base value,
    never NaN; an int override shows the float used."""
    base = Params().replace(Cs=1200.0)
    df = simulate_batch("passive", [{"ms": 260}, {"Cs": 1500.0}, {}], case=1, params=base)
    assert df["ms"].tolist() == [260.0, 290.0, 290.0]
    assert df["Cs"].tolist() == [1200.0, 1500.0, 1200.0]
    assert not df[["ms", "Cs"]].isna().any().any()


@pytest.mark.parametrize("kw", [
    {"rtol": 0.0}, {"t_end": 0.0}, {"t_end": 0.5, "dt_out": 1.0}, {"t_end": float("nan")},
    {"t_end": True}, {"dt_out": "0.001"}, {"rtol": None}, {"max_step": -1.0},
    {"max_steps": -5}, {"max_steps": True}, {"max_steps": 5}, {"t_end": 1e9},
    {"t_end": 1e4, "dt_out": 1e-6},
])
def test_batch_makes_the_checks_of_simulate(kw):
    """Each of these came back as status "ok" with NaN metrics (or tried to allocate the
    grid); now refused before any work, with simulate's own message."""
    with pytest.raises((TypeError, ValueError)) as single:
        simulate("passive", case=1, **kw)
    with pytest.raises(type(single.value)) as batch:
        simulate_batch("passive", [{}], case=1, **kw)
    assert str(batch.value) == str(single.value)


@pytest.mark.parametrize("variants,match", [
    (None, "list of dicts"), (123, "list of dicts"), ("ms", "list of dicts"),
    ([{"ms": 300.0}, 5], "variant 1 must be a dict"), ({"ms": 300.0}, "not one dict"),
])
def test_bad_variant_containers(variants, match):
    with pytest.raises(TypeError, match=match):
        simulate_batch("passive", variants, case=1)


def test_blocks_shrink_to_the_memory_cap():
    from suspensionlab.sim.batch import MAX_BATCH_BYTES, _block_size
    from suspensionlab.sim.systems import get_system

    nac = get_system("nac")
    assert _block_size(nac, 3001, 256, 2) == 256
    small = _block_size(nac, 2_000_000, 256, 2)  # 128 MB of kept signals per variant
    assert 1 <= small < 256 and small * 2_000_000 * 8 * 8 <= MAX_BATCH_BYTES
    with pytest.raises(ValueError, match="output samples per variant need"):
        _block_size(nac, 10**8, 256, 2)
