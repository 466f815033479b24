"""Hostile arguments to ``simulate``: each is refused with a one-line TypeError/ValueError
naming the argument, or gives a correct result; never another exception, a hang, or a silent
coercion (a bool or a string is never a number)."""

import importlib
import inspect
import json
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from suspensionlab import Result, SimulationError, simulate
from suspensionlab.model.params import Params

simmod = importlib.import_module("suspensionlab.sim.checks")  # where MAX_RESULT_BYTES lives
# a tiny run: before Case 1's bump, on the passive suspension, a bounded step budget
BASE = dict(case=1, t_end=0.05, dt_out=0.01, max_steps=20_000)


def refused(exc_info, name: str) -> None:
    msg = str(exc_info.value)
    assert "\n" not in msg and name in msg, (name, msg)


# --- the examples of the issue (items 12, 15, 18, 22) ---

@pytest.mark.parametrize("kwargs,exc,name", [
    ({"case": 2.7}, TypeError, "case"),
    ({"case": True}, TypeError, "case"),
    ({"case": "abc"}, TypeError, "case"),
    ({"case": "2"}, TypeError, "case"),
    ({"case": 5}, ValueError, "case"),
    ({"t_end": True}, TypeError, "t_end"),
    ({"t_end": "1"}, TypeError, "t_end"),
    ({"t_end": None}, TypeError, "t_end"),
    ({"t_end": float("nan")}, ValueError, "t_end"),
    ({"dt_out": 1.0, "t_end": 0.5}, ValueError, "dt_out"),
    ({"x0": [0.01, 0.0]}, TypeError, "x0"),
    ({"x0": {"xs": True}}, TypeError, "x0: xs"),
    ({"x0": {"xs": "0.01"}}, TypeError, "x0: xs"),
    ({"x0": {"nope": 0.0}}, ValueError, "x0: unknown state"),
    ({"x0": {"xs": 1e300}}, ValueError, "x0: xs"),
    ({"params": 123}, TypeError, "params"),
    ({"params": [("ms", 300.0)]}, TypeError, "params"),
    ({"atol_scale": 0}, ValueError, "atol_scale"),
    ({"atol_scale": True}, TypeError, "atol_scale"),
    ({"rtol": 0.0}, ValueError, "rtol"),
    ({"rtol": np.bool_(True)}, TypeError, "rtol"),
    ({"max_steps": -5}, ValueError, "max_steps"),
    ({"max_steps": 1.5}, TypeError, "max_steps"),
    ({"max_steps": True}, TypeError, "max_steps"),
    ({"max_step": -1.0}, ValueError, "max_step"),
    ({"method": None}, TypeError, "method"),
    ({"method": "euler"}, ValueError, "method"),
    ({"backend": "gpu"}, ValueError, "backend"),
    ({"dt": 1e-4}, ValueError, "dt"),
    ({"scipy_method": "Radau"}, ValueError, "scipy_method"),
    ({"backend": "scipy", "scipy_method": "Euler"}, ValueError, "scipy_method"),
    ({"backend": "scipy", "method": "rk4", "dt": 1e-4}, ValueError, "method"),
    ({"method": "rk4", "dt": True}, TypeError, "dt"),
    ({"method": "rk4", "dt": 1.0}, ValueError, "dt"),
])
def test_wrong_arguments_refused(kwargs, exc, name):
    with pytest.raises(exc) as e:
        simulate("passive", **{**BASE, **kwargs})
    refused(e, name)


@pytest.mark.parametrize("system", [None, 123, ["nac"]])
def test_system_must_be_a_name(system):
    with pytest.raises(TypeError) as e:
        simulate(system)
    refused(e, "system")


def test_max_steps_is_not_blamed_on_vt():
    with pytest.raises(ValueError) as e:
        simulate("nac", case=1, max_steps=-5)
    refused(e, "max_steps")
    assert "Vt" not in str(e.value)
    # a run that is merely long is not blamed on Vt either
    with pytest.raises(ValueError, match="more than max_steps = 1000") as e:
        simulate("nac", case=1, max_steps=1000)
    assert "Vt" not in str(e.value)


def test_numpy_scalars_are_numbers():
    """np.int64(1) was refused as a t_end."""
    a = simulate("passive", case=np.int64(2), t_end=np.int64(1), dt_out=np.float32(0.0625),
                 rtol=np.float64(1e-6), max_steps=np.int32(100_000))
    b = simulate("passive", case=2, t_end=1.0, dt_out=0.0625, rtol=1e-6)
    assert np.array_equal(a.xs, b.xs) and a.road.name == "case2"


@pytest.mark.parametrize("kwargs", [
    {"t_end": 1e9},                            # 1e12 output samples
    {"dt_out": 1e-9},                          # 3e9 output samples
    {"t_end": 1e300, "dt_out": 1e-300},        # overflows a float count
])
def test_unbounded_output_refused_with_its_size(kwargs):
    with pytest.raises(ValueError, match=r"output samples .* GiB, above the 4 GiB") as e:
        simulate("passive", case=1, **kwargs)
    refused(e, "t_end")


@pytest.mark.parametrize("system,kwargs,match", [
    ("passive", {"t_end": 1e6, "dt_out": 10.0}, r"max_step = 0\.01 s needs at least 1e\+08"),
    ("passive", {"method": "rk4", "dt": 1e-12}, r"rk4 with dt = 1e-12 s needs at least 3e\+12"),
    ("nac", {"t_end": 1e5, "dt_out": 1.0}, r"fastest mode is 8\.1\d*e\+03 rad/s"),
])
def test_unbounded_work_refused_with_its_size(system, kwargs, match):
    with pytest.raises(ValueError, match=match) as e:
        simulate(system, case=1, **kwargs)
    refused(e, "max_steps")


def test_scipy_backend_reports_its_steps():
    r = simulate("passive", case=1, t_end=1.0, backend="scipy")
    assert r.stats.accepted_steps > 20 and r.stats.rejected_steps is None
    assert r.stats.rhs_evaluations >= 6 * r.stats.accepted_steps
    assert r.stats.method == "RK45"


def test_docstrings_document_every_argument():
    doc = inspect.getdoc(simulate)
    for name in inspect.signature(simulate).parameters:
        assert f"\n{name} :" in doc, name
    for exc in ("TypeError", "ValueError", "ParameterError", "SimulationError"):
        assert exc in doc.split("Raises")[1], exc
    rdoc = inspect.getdoc(Result)
    assert "Attributes" in rdoc and "Examples" in rdoc
    for name in ("system", "road", "params", "signals", "stats", "metrics", "limit_cycle"):
        assert f"\n{name} :" in rdoc, name


def test_result_repr_is_short():
    r = simulate("nac", case=2)
    text = repr(r)
    assert len(text) < 300, text
    for part in ("'nac'", "'case2'", "samples=3001", "t_end=3 s", "status='ok'"):
        assert part in text, text


def test_metrics_json_is_strict():
    r = simulate("passive", case=1, t_end=0.6)  # ends before the road: st_oscillation NaN
    assert math.isnan(r.metrics["st_oscillation"])

    def refuse(name):
        raise ValueError(name)

    m = json.loads(r.metrics_json(), parse_constant=refuse)
    assert m["st_oscillation"] is None and m["max_abs_xs"] == r.metrics["max_abs_xs"]


# --- generated: one argument at a time replaced by a hostile value ---

HOSTILE = st.one_of(
    st.booleans(), st.none(), st.text(max_size=4),
    st.lists(st.floats(allow_nan=False), max_size=2),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-10**20, 10**20),
    st.sampled_from([0, 1, -1, 1e-300, 1e300, -1e300, 2.7, 3, 1e-3, 0.5]),
    st.floats(-1e6, 1e6).map(np.float64), st.integers(-10, 10**6).map(np.int64),
    st.booleans().map(np.bool_),
    st.dictionaries(st.sampled_from(["xs", "vu", "bogus"]), st.floats(allow_nan=True),
                    max_size=2),
)
NUMBER_ARGS = ("t_end", "dt_out", "rtol", "atol_scale", "max_step", "max_steps")
NAMED = {"method": "dopri5", "backend": "numba", "scipy_method": None, "case": 1,
         "x0": None, "params": None, "dt": None}


def _is_number(v) -> bool:
    return (not isinstance(v, (bool, np.bool_))
            and isinstance(v, (int, float, np.integer, np.floating)))


@given(name=st.sampled_from(NUMBER_ARGS + tuple(NAMED)), value=HOSTILE)
def test_generated_arguments(name, value):
    kwargs = {**BASE, name: value}
    try:
        with pytest.MonkeyPatch.context() as mp:  # keep accepted runs small
            mp.setattr(simmod, "MAX_RESULT_BYTES", 64 * 2**20)
            res = simulate("passive", **kwargs)
    except (TypeError, ValueError) as exc:
        msg = str(exc)
        assert "\n" not in msg, msg
        key = "param" if name == "params" else name
        assert key in msg, (name, value, msg)
        return
    except SimulationError as exc:
        # the up-front estimate is a lower bound: a budget of a few steps can still run out
        assert name == "max_steps" and "too many steps" in str(exc), (name, value, str(exc))
        return
    # accepted: only a genuine value of the right type, and the run is the one asked for
    assert isinstance(res, Result)
    if (name in NUMBER_ARGS or name == "case") and value is None:  # documented defaults
        assert name in ("case", "atol_scale"), name
        assert res.road.name == "case1"
    elif name in NUMBER_ARGS or name == "case":
        assert _is_number(value), (name, value)
        if name == "case":
            assert res.road.name == f"case{int(value)}"
        else:
            plain = int(value) if name == "max_steps" else float(value)
            same = simulate("passive", **{**kwargs, name: plain})
            assert np.array_equal(res.xs, same.xs)
    elif name == "x0":
        assert value is None or (isinstance(value, dict) and set(value) <= {"xs", "vu"}
                                 and all(np.isfinite(v) for v in value.values()))
        if value:
            k, v = next(iter(value.items()))
            assert res[k][0] == v
    elif name == "params":
        assert value is None or isinstance(value, (dict, Params))
    elif name in ("method", "backend"):
        assert value in ("dopri5", "rk4", "rosenbrock", "auto", "numba", "scipy"), value
    else:
        assert value is None, (name, value)
    assert np.all(np.isfinite(res.xs))


@given(dt=HOSTILE)
def test_generated_rk4_steps(dt):
    try:
        res = simulate("passive", method="rk4", dt=dt, **BASE)
    except (TypeError, ValueError) as exc:
        assert "\n" not in str(exc) and "dt" in str(exc), (dt, str(exc))
        return
    assert dt is None or _is_number(dt)
    assert res.stats.method == "rk4" and np.all(np.isfinite(res.xs))
