"""Discrete road events (bump, pothole, step) and the road spec strings (docs/roads.md)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from suspensionlab.road import Road, case
from suspensionlab.road import events as ev

HEIGHTS = st.floats(0.001, 0.2)
LENGTHS = st.floats(0.2, 10.0)
SPEEDS = st.floats(1.0, 40.0)
STARTS = st.floats(0.0, 3.0)  # any t0: a windows row would not start at 0 for most of them


def edges(road, t0, t1, eps=1e-10):
    x, v = road(np.array([t0 - eps, t0, t0 + eps, t1 - eps, t1, t1 + eps]) if t0 >= eps
                else np.array([t0, t0, t0 + eps, t1 - eps, t1, t1 + eps]))
    return x, v


@given(HEIGHTS, LENGTHS, SPEEDS, STARTS)
def test_bump_shape(h, length, speed, t0):
    road = ev.bump(h, length, speed, t0=t0)
    t1 = t0 + length / speed
    assert sorted(road.breakpoints(t1 + 1.0)) == sorted({t0, t1} - {0.0})
    # peak H half-way, xr = H/2 (1 - cos(2 pi v (t - t0) / L)) inside
    t = np.linspace(t0, t1, 201)[:-1]
    x, v = road(t)
    w = 2 * math.pi * speed / length
    assert np.allclose(x, h / 2 * (1 - np.cos(w * (t - t0))), rtol=0, atol=1e-15 + 1e-12 * h)
    assert np.allclose(v, h / 2 * w * np.sin(w * (t - t0)), rtol=0, atol=1e-12 * h * w)
    assert road((t0 + t1) / 2)[0][0] == pytest.approx(h, rel=1e-12)
    assert np.max(v) == pytest.approx(math.pi * h * speed / length, rel=1e-3)
    # starts and ends at zero displacement and zero velocity: continuous at both edges
    x, v = edges(road, t0, t1)
    assert np.all(np.abs(x) <= 1e-12 * h) and x[1] == 0.0
    assert np.all(np.abs(v) <= 1e-5 * h * w)
    # nothing outside [t0, t1)
    out = np.r_[t0 * np.array([0, 0.5, 0.99]) if t0 > 1e-6 else [], np.linspace(t1, t1 + 2, 5)]
    assert np.all(road(out)[0] == 0) and np.all(road(out)[1] == 0)


def test_bump_is_case2_first_bump():
    # a = 2.5 cm, 16 pi rad/s from 0.5 s: H = 5 cm, L / v = 0.125 s
    b, c = ev.bump(0.05, 2.5, 20.0), case(2)
    t = np.linspace(0.0, 1.5, 6001)
    assert np.allclose(b(t)[0], c(t)[0], rtol=0, atol=1e-15)
    assert np.allclose(b(t)[1], c(t)[1], rtol=0, atol=1e-13)
    assert b.name == "bump-0.05x2.5m-20mps" and "0.05 m high" in b.description


@given(HEIGHTS, LENGTHS, SPEEDS, STARTS)
def test_pothole_is_a_negative_bump(d, length, speed, t0):
    p, b = ev.pothole(d, length, speed, t0=t0), ev.bump(d, length, speed, t0=t0)
    t1 = t0 + length / speed
    t = np.linspace(max(t0 - 0.5, 0), t1 + 0.5, 301)
    assert np.array_equal(p(t)[0], -b(t)[0]) and np.array_equal(p(t)[1], -b(t)[1])
    assert p((t0 + t1) / 2)[0][0] == pytest.approx(-d, rel=1e-12)


@given(st.floats(-0.1, 0.1).filter(lambda h: abs(h) > 1e-4), SPEEDS, STARTS,
       st.floats(0.02, 0.5))
def test_step_ramp(h, speed, t0, ramp):
    road = ev.step(h, speed, t0=t0, ramp_length=ramp)
    t1 = t0 + ramp / speed
    w = math.pi * speed / ramp
    t = np.linspace(t0, t1, 101)[:-1]
    x, v = road(t)
    assert np.allclose(x, h / 2 * (1 - np.cos(w * (t - t0))), atol=1e-12 * abs(h))
    assert np.max(np.abs(v)) == pytest.approx(math.pi * abs(h) * speed / (2 * ramp), rel=1e-3)
    x, v = edges(road, t0, t1)
    assert np.all(np.abs(x[:3]) <= 1e-12 * abs(h))  # starts at 0
    assert np.allclose(x[3:], h, rtol=1e-9)  # reaches H, continuous at the ramp's end
    assert np.all(np.abs(v) <= 1e-5 * abs(h) * w)  # velocity continuous at both ends
    later = road(np.array([t1 + 1.0, t1 + 100.0]))
    assert np.all(later[0] == h) and np.all(later[1] == 0)


def test_step_default_ramp_and_name():
    road = ev.step(0.02, 10.0)
    assert road.breakpoints(10.0).tolist() == [0.5, 0.5 + 0.1 / 10.0]
    assert road.name == "step+0.02m-10mps"
    assert ev.step(-0.02, 10.0, t0=1.0).name == "step-0.02m-10mps-t1s"


@pytest.mark.parametrize("call, match", [
    (lambda: ev.bump(0.0, 2.5, 20.0), r"bump height \(m\) must be > 0"),
    (lambda: ev.bump(-0.05, 2.5, 20.0), r"bump height \(m\) must be > 0"),
    (lambda: ev.bump(True, 2.5, 20.0), "must be a number"),
    (lambda: ev.bump("0.05", 2.5, 20.0), "must be a number"),
    (lambda: ev.bump(0.05, 0.0, 20.0), r"bump length \(m\) must be > 0"),
    (lambda: ev.bump(0.05, math.inf, 20.0), "finite"),
    (lambda: ev.bump(0.05, 2.5, 0.0), r"bump speed \(m/s\) must be > 0"),
    (lambda: ev.bump(0.05, 2.5, 150.0), "give the speed in m/s"),
    (lambda: ev.bump(0.05, 2.5, 20.0, t0=-0.1), r"bump t0 \(s\) must be >= 0"),
    (lambda: ev.pothole(-0.04, 1.0, 15.0), r"pothole depth \(m\) must be > 0"),
    (lambda: ev.step(0.0, 10.0), "nonzero"),
    (lambda: ev.step(0.02, 10.0, ramp_length=0.0), r"ramp_length \(m\) must be > 0"),
    (lambda: ev.step(math.nan, 10.0), "finite"),
])
def test_events_refuse_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


# --------------------------------------------------------------------------- road specs

def same_road(a: Road, b: Road) -> bool:
    return all(np.array_equal(x, y) for x, y in zip(a.arrays, b.arrays)) and a.name == b.name


def test_specs_build_the_roads_they_name():
    from suspensionlab.road.iso import iso8608

    assert same_road(ev.parse_road_spec("case3").build(), case(3))
    assert same_road(ev.parse_road_spec(" CASE2 ").build(), case(2))
    assert same_road(ev.parse_road_spec("bump:0.05x2.5@20").build(), ev.bump(0.05, 2.5, 20))
    assert same_road(ev.parse_road_spec("pothole:0.04x1.0@15:t0=1").build(),
                     ev.pothole(0.04, 1.0, 15, t0=1.0))
    assert same_road(ev.parse_road_spec("step:-0.02@10:ramp=0.2").build(),
                     ev.step(-0.02, 10, ramp_length=0.2))
    assert same_road(ev.parse_road_spec("iso:c@20:len=50:seed=3").build(),
                     iso8608("C", 20, 50, seed=3))
    sine = ev.parse_road_spec("sine:0.01@2Hz").build()
    assert sine.sines[0, 2] == 0.01 and sine.sines[0, 3] == pytest.approx(4 * math.pi)
    assert ev.parse_road_spec("flat").build().name == "flat"


def test_spec_seeds_and_input_end():
    spec = ev.parse_road_spec("iso:C@20:len=40")
    assert spec.seeded and not spec.seed_given and spec.input_end == pytest.approx(2.0)
    a, b, a2 = spec.build(seed=1), spec.build(seed=2), spec.build(seed=1)
    assert same_road(a, a2) and not np.array_equal(a.table_c, b.table_c)
    assert same_road(spec.build(), spec.build(seed=0))  # default seed 0
    fixed = ev.parse_road_spec("iso:C@20:len=40:seed=5")
    assert fixed.seed_given and same_road(fixed.build(seed=1), fixed.build(seed=9))
    assert ev.parse_road_spec("iso:C@10").input_end == pytest.approx(20.0)  # 200 m default
    assert ev.parse_road_spec("case2").input_end == 2.125
    assert ev.parse_road_spec("bump:0.05x2.5@20").input_end == pytest.approx(0.625)
    assert ev.parse_road_spec("step:0.02@10").input_end == pytest.approx(0.51)
    assert ev.parse_road_spec("sine:0.01@2Hz").input_end == math.inf
    assert not ev.parse_road_spec("bump:0.05x2.5@20").seeded


@pytest.mark.parametrize("text, match", [
    ("", "empty"),
    ("   ", "empty"),
    ("case5", "unknown case '5'"),
    ("case", "unknown case ''"),
    ("foo:1", "unknown road kind 'foo'"),
    ("bump", r"'' is not of the form '0.05x2.5@20'"),
    ("iso:C20", r"'C20' is not of the form 'C@20'"),
    ("iso:Z@20", "one of A-H"),
    ("iso:C@0", r"speed \(m/s\) must be > 0"),
    ("iso:C@72kmh", r"'C@72kmh' is not of the form"),
    ("iso:C@200", "give the speed in m/s"),
    ("iso:C@20:len=-5", r"length \(m\) must be > 0"),
    ("iso:C@20:len=abc", r"option len='abc' is not a number"),
    ("iso:C@20:seed=1.5", "seed='1.5' must be a non-negative integer"),
    ("iso:C@20:seed=-1", "seed='-1' must be a non-negative integer"),
    ("iso:C@20:seed=1:seed=2", "option 'seed' given twice"),
    ("iso:C@20:foo=1", "unknown option 'foo' for iso"),
    ("iso:C@20:len", "option 'len' is not key=value"),
    ("iso:C@20:nmin=3", "n_min < n_max"),
    ("iso:C@20:len=1e9", "samples"),
    ("bump:0.05x@20", r"'0.05x@20' is not of the form"),
    ("bump:0.05x2.5@20:ramp=1", "unknown option 'ramp' for bump"),
    ("bump:nanx2.5@20", "is not of the form"),
    ("bump:0x2.5@20", r"bump height \(m\) must be > 0"),
    ("pothole:-0.04x1@15", r"pothole depth \(m\) must be > 0"),
    ("step:0@10", "nonzero"),
    ("step:0.02@10:ramp=0", r"ramp_length \(m\) must be > 0"),
    ("sine:0.01@2", r"'0.01@2' is not of the form '0.01@2Hz'"),
    ("sine:0.01@0Hz", r"frequency \(Hz\) must be > 0"),
])
def test_bad_specs_name_the_culprit(text, match):
    with pytest.raises(ValueError, match=match) as err:
        ev.parse_road_spec(text)
    msg = str(err.value)
    assert "\n" not in msg
    if text.strip():
        assert msg.startswith(f"road spec {text.strip()!r}:")


def test_spec_must_be_a_string():
    with pytest.raises(ValueError, match="must be a string"):
        ev.parse_road_spec(3)


@settings(max_examples=20)
@given(HEIGHTS, LENGTHS, SPEEDS)
def test_bump_spec_round_trip(h, length, speed):
    text = f"bump:{h!r}x{length!r}@{speed!r}"
    assert same_road(ev.parse_road_spec(text).build(), ev.bump(h, length, speed))


def test_events_run_through_the_engine():
    # the bump built from sine rows gives the passive car the same ride as Case 2's bump
    from suspensionlab import simulate

    a = simulate("passive", road=ev.bump(0.05, 2.5, 20.0), t_end=1.5)
    b = simulate("passive", case=2, t_end=1.5)
    assert np.allclose(a.signals["xs"], b.signals["xs"], rtol=0, atol=1e-9)
    s = simulate("passive", road=ev.step(0.02, 10.0), t_end=3.0)
    assert s.signals["xs"][-1] == pytest.approx(0.02, rel=0.05)  # the body follows the step up
