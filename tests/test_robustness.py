"""Monte Carlo robustness (suspensionlab.studies.robustness): the variants, the plant/design
split, the counting and the Wilson intervals."""

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from suspensionlab.hardware import Hardware
from suspensionlab.model.params import Params
from suspensionlab.scoring.scores import scores
from suspensionlab.sim import sampled as discrete
from suspensionlab.sim.results import SimulationError
from suspensionlab.studies import robustness as rb

NOMINAL = Params()
#: the 1 kHz ECU without sensor noise: runs that differ only in the plant are comparable
QUIET_ECU = Hardware(**{**Hardware.ecu(1000.0).model_dump(), "noise": None})


# --- the variants ----------------------------------------------------------------------------

@settings(max_examples=30, deadline=None)
@given(n=st.integers(1, 40), seed=st.integers(0, 2**40), sampling=st.sampled_from(rb.SAMPLINGS))
def test_variants_inside_their_ranges_and_reproducible(n, seed, sampling):
    base = NOMINAL.replace(ms=400.0, Fc0=30.0, Ku_min=2.5e-6, Ku_max=3.5e-6)
    v = rb.variants(n, seed, base, sampling)
    assert len(v) == n and v == rb.variants(n, seed, base, sampling)
    for p in v:
        assert 0.85 * 400 <= p.ms <= 1.15 * 400
        assert base.Ku_min <= p.Ku <= base.Ku_max
        assert 0.8 * base.beta_e <= p.beta_e <= 1.2 * base.beta_e
        assert 0.9 * base.Ps <= p.Ps <= 1.1 * base.Ps
        k = p.Fc0 / base.Fc0  # the three friction terms are scaled together
        assert 0 <= k <= 3
        assert p.Fs0 == pytest.approx(k * base.Fs0) and p.sigma_f == pytest.approx(
            k * base.sigma_f)
        # nothing else moves: the design-side fields stay the base's
        assert (p.c1, p.Kt, p.mu, p.Ku_min, p.u_max_mA) == (base.c1, base.Kt, base.mu,
                                                            base.Ku_min, base.u_max_mA)
    if sampling == "uniform":  # a longer draw extends a shorter one
        assert rb.variants(n + 3, seed, base)[:n] == v


def test_variants_fill_their_ranges_and_seeds_differ():
    d = rb.draws(400, seed=5)
    lo, hi = d.min(axis=0), d.max(axis=0)
    nominal = np.array([NOMINAL.ms, NOMINAL.Ku, NOMINAL.beta_e, NOMINAL.Ps, 1.0])
    # close to both ends of each range (a range drawn too narrow, or off centre, fails)
    np.testing.assert_allclose(lo[[0, 2, 3]] / nominal[[0, 2, 3]], [0.85, 0.8, 0.9], atol=0.01)
    np.testing.assert_allclose(hi[[0, 2, 3]] / nominal[[0, 2, 3]], [1.15, 1.2, 1.1], atol=0.01)
    assert lo[1] == pytest.approx(NOMINAL.Ku_min, rel=0.01)
    assert hi[1] == pytest.approx(NOMINAL.Ku_max, rel=0.01)
    assert lo[4] < 0.03 and hi[4] > 2.97
    # independent dimensions (a shared draw would correlate them)
    assert np.all(np.abs(np.corrcoef(d.T) - np.eye(5)) < 0.15)
    assert not np.array_equal(rb.draws(5, seed=1), rb.draws(5, seed=2))


def test_latin_hypercube_is_stratified():
    q = rb.draws(20, seed=3, sampling="lhs")
    ms = (q[:, 0] / NOMINAL.ms - 0.85) / 0.3  # back to [0, 1)
    assert sorted(np.floor(ms * 20).astype(int)) == list(range(20))


@pytest.mark.parametrize("kw, match", [
    ({"n": 0}, "n must be"), ({"n": True}, "n must be"), ({"n": 2.0}, "n must be"),
    ({"n": 3, "seed": -1}, "seed must be"), ({"n": 3, "sampling": "sobol"}, "sampling"),
])
def test_bad_variant_arguments(kw, match):
    with pytest.raises(ValueError, match=match):
        rb.variants(**kw)


# --- the plant/design split --------------------------------------------------------------------

@pytest.mark.filterwarnings("ignore:simulate_sampled:RuntimeWarning")  # a limit cycle at 1 kHz
def test_the_controller_keeps_its_design_while_the_plant_varies(monkeypatch):
    heavy = NOMINAL.replace(ms=1.15 * NOMINAL.ms)
    calls = []
    real = discrete.simulate_sampled

    def spy(system, **kw):
        calls.append(kw)
        return real(system, **kw)

    monkeypatch.setattr(rb, "simulate_sampled", spy)
    df = rb.run([("nac", "nac", NOMINAL)], ["case1"], plants=[NOMINAL, heavy], t_end=1.0,
                hardware=QUIET_ECU, workers=1)
    assert [c["params"] for c in calls] == [NOMINAL, NOMINAL]  # the design stays nominal
    assert [c["plant_params"] for c in calls] == [NOMINAL, heavy]  # the plant is the variant
    assert list(df.ms) == [NOMINAL.ms, heavy.ms]
    monkeypatch.undo()
    # the heavy body responds differently from the nominal one ...
    assert df.aw_rms[1] != pytest.approx(df.aw_rms[0], rel=1e-3)
    # ... exactly as the nominal design on the heavy plant does, and not as a controller
    # designed on the heavy plant (what sharing one Params for both would give)
    split = scores(real("nac", case=1, t_end=1.0, params=NOMINAL, plant_params=heavy,
                        hardware=QUIET_ECU, seed=rb.noise_seed(0, 1)))
    shared = scores(real("nac", case=1, t_end=1.0, params=heavy, hardware=QUIET_ECU,
                         seed=rb.noise_seed(0, 1)))
    assert df.aw_rms[1] == pytest.approx(split["aw_rms"], rel=1e-12)
    assert shared["aw_rms"] != pytest.approx(split["aw_rms"], rel=1e-6)


def test_continuous_reference_designs_on_the_true_plant():
    # hardware=None: simulate has one Params, so the design takes the variant's plant fields
    from suspensionlab import simulate

    heavy = NOMINAL.replace(ms=1.15 * NOMINAL.ms, Fc0=0.0, Fs0=0.0, sigma_f=0.0)
    design = NOMINAL.replace(c1=150.0)
    df = rb.run([("nac", "nac", design)], ["case1"], plants=[heavy], hardware=None,
                t_end=1.0, workers=1)
    want = scores(simulate("nac", case=1, t_end=1.0, dt_out=1e-3,
                           params=design.replace(ms=heavy.ms, Fc0=0.0, Fs0=0.0, sigma_f=0.0)))
    assert df.aw_rms[0] == pytest.approx(want["aw_rms"], rel=1e-12)
    assert df.status[0] == "ok" and not df.limit_cycle[0]


def test_a_profile_name_takes_the_rated_current_of_the_design(monkeypatch):
    calls = []

    def record(system, **kw):
        calls.append(kw)
        raise SimulationError("stand-in", 0.0, {})

    monkeypatch.setattr(rb, "simulate_sampled", record)
    high_ku = NOMINAL.replace(Ku=NOMINAL.Ku_max)
    rb.run([("nac", "nac", NOMINAL)], ["case1"], plants=[high_ku], t_end=0.5, workers=1)
    hw = calls[0]["hardware"]
    assert hw.rate_hz == 1000.0  # the default: the 1 kHz ECU
    assert hw.u_max_mA == pytest.approx(Hardware.ecu(1000.0, NOMINAL).u_max_mA)


# --- divergence, order, size -------------------------------------------------------------------

def test_a_diverging_variant_is_counted_not_a_crash():
    # the paper-gain NAC sampled at 200 Hz with no current limit diverges near t = 0.53 s
    df = rb.run([("nac-200Hz", "nac", NOMINAL), ("passive", "passive", NOMINAL)], ["case1"],
                n=2, seed=1, hardware=Hardware(rate_hz=200.0), t_end=0.7, workers=1)
    nac = df[df.label == "nac-200Hz"]
    assert list(nac.status) == ["diverged", "diverged"] and nac.diverged.all()
    assert nac.liftoff.isna().all() and nac.aw_rms.isna().all()
    assert "diverged" in nac.detail.iloc[0]
    s = rb.summary(df).set_index(["label", "road"])
    assert s.loc[("nac-200Hz", "any"), "p_divergence"] == 1.0
    assert s.loc[("nac-200Hz", "any"), "finished"] == 0
    assert math.isnan(s.loc[("nac-200Hz", "any"), "p_liftoff"])  # nothing finished to count
    assert s.loc[("passive", "any"), "p_divergence"] == 0.0
    assert s.loc[("passive", "any"), "finished"] == 2


def test_one_diverging_variant_among_others(monkeypatch):
    real = discrete.simulate_sampled
    bad_ms = 300.0

    def sometimes(system, **kw):
        if kw["plant_params"].ms == bad_ms:
            raise SimulationError("stand-in divergence", 0.1, {"xs": 1e9})
        return real(system, **kw)

    monkeypatch.setattr(rb, "simulate_sampled", sometimes)
    plants = [NOMINAL, NOMINAL.replace(ms=bad_ms), NOMINAL.replace(ms=280.0)]
    df = rb.run([("lk", "lk", NOMINAL)], ["case1"], plants=plants, t_end=0.5,
                hardware=QUIET_ECU, workers=1)
    assert list(df.status) == ["ok", "diverged", "ok"]
    s = rb.summary(df).iloc[0]
    assert (s.n_divergence, s.variants, s.finished) == (1, 3, 2)
    assert s.p_divergence == pytest.approx(1 / 3)


def test_parallel_equals_serial():
    kw = dict(entries=[("passive", "passive", NOMINAL), ("sky", "skyhook", NOMINAL)],
              roads=["case1", "case3"], n=3, seed=4, t_end=0.5, hardware=QUIET_ECU)
    serial = rb.run(workers=1, **kw)
    parallel = rb.run(workers=2, **kw)
    pd.testing.assert_frame_equal(serial, parallel)
    assert list(serial.label) == ["passive"] * 6 + ["sky"] * 6
    assert list(serial.variant[:6]) == [0, 0, 1, 1, 2, 2]
    assert list(serial.road[:2]) == ["case1", "case3"]


def test_too_large_is_refused_up_front(monkeypatch):
    monkeypatch.setattr(rb, "simulate_sampled",
                        lambda *a, **k: pytest.fail("a run started"))
    ents = [(f"e{i}", "nac", NOMINAL) for i in range(3)]
    with pytest.raises(ValueError, match=r"300000 runs \(3 entries x 100000 variants x 1 "):
        rb.run(ents, ["case1"], n=100_000)
    with pytest.raises(ValueError, match="controller samples"):
        rb.run(ents[:1], ["iso:C@20:len=5000:n=200"], n=3000, hardware="ecu-2kHz")


@pytest.mark.parametrize("entries, roads, kw, match", [
    ([], ["case1"], {}, "non-empty list"),
    ([("a", "nac")], ["case1"], {}, "entry 1"),
    ([("a", "warp", NOMINAL)], ["case1"], {}, "unknown system 'warp'"),
    ([("a", "nac", NOMINAL), ("a", "lqr", NOMINAL)], ["case1"], {}, "'a' given twice"),
    ([("a", "nac", NOMINAL)], ["case9"], {}, "case"),
    ([("a", "nac", NOMINAL)], ["case1"], {"hardware": "ecu-3kHz"}, "ecu-3kHz|profile"),
    ([("a", "nac", NOMINAL)], ["case1"], {"workers": 0}, "workers"),
    ([("a", "nac", NOMINAL)], ["case1"], {"t_end": 700.0}, "at most 600"),
])
def test_bad_arguments_are_refused_before_any_run(monkeypatch, entries, roads, kw, match):
    monkeypatch.setattr(rb, "simulate_sampled",
                        lambda *a, **k: pytest.fail("a run started"))
    with pytest.raises((ValueError, TypeError), match=match):
        rb.run(entries, roads, n=2, **kw)


# --- counting and intervals --------------------------------------------------------------------

def test_wilson_interval_values():
    # textbook values (Wilson 1927; e.g. Brown, Cai, DasGupta 2001)
    lo, hi = rb.wilson(5, 10)
    assert (float(lo), float(hi)) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    lo, hi = rb.wilson([0, 10], [10, 10])
    np.testing.assert_allclose(lo, [0.0, 10 / (10 + rb.Z95**2)], rtol=1e-12)
    np.testing.assert_allclose(hi, [rb.Z95**2 / (10 + rb.Z95**2), 1.0], rtol=1e-12)
    assert np.isnan(rb.wilson(0, 0)[0])
    with pytest.raises(ValueError):
        rb.wilson(3, 2)


@settings(max_examples=30, deadline=None)
@given(n=st.integers(1, 5000), frac=st.floats(0, 1))
def test_wilson_matches_scipy(n, frac):
    from scipy.stats import binomtest

    k = int(round(frac * n))
    ci = binomtest(k, n).proportion_ci(method="wilson")
    lo, hi = rb.wilson(k, n)
    assert (float(lo), float(hi)) == pytest.approx((ci.low, ci.high), abs=1e-12)


def _frame():
    """10 variants x 2 roads of entry A, crafted: liftoff on road r1 for variants 0-3, on r2
    for 2-5 (6 variants in all); variant 9 diverges on r2; travel limit never; limit cycle on
    both roads of variant 0."""
    rows = []
    for v in range(10):
        for r in ("r1", "r2"):
            div = v == 9 and r == "r2"
            lift = (v < 4) if r == "r1" else (2 <= v < 6)
            rows.append({"label": "A", "system": "nac", "variant": v, "road": r,
                         "status": "diverged" if div else "ok", "diverged": div,
                         "liftoff": None if div else lift,
                         "travel_limit": None if div else False,
                         "limit_cycle": None if div else v == 0,
                         "aw_rms": math.nan if div else float(v) + (10 if r == "r2" else 0)})
    df = pd.DataFrame(rows)
    for c in ("liftoff", "travel_limit", "limit_cycle"):
        df[c] = df[c].astype("boolean")
    return df


def test_summary_counts_each_variant_once_over_any_road():
    s = rb.summary(_frame()).set_index("road")
    a = s.loc["any"]
    assert (a.variants, a.finished) == (10, 9)
    assert (a.n_liftoff, a.p_liftoff) == (6, pytest.approx(6 / 9))  # 0-5, once each
    assert (a.n_divergence, a.p_divergence) == (1, 0.1)
    assert (a.n_travel_limit, a.p_travel_limit_lo) == (0, 0.0)
    assert a.p_travel_limit_hi == pytest.approx(rb.Z95**2 / (9 + rb.Z95**2))
    assert a.n_limit_cycle == 1
    lo, hi = rb.wilson(6, 9)
    assert (a.p_liftoff_lo, a.p_liftoff_hi) == (pytest.approx(float(lo)),
                                               pytest.approx(float(hi)))
    assert math.isnan(a.median_aw_rms)  # two roads: scores do not pool
    r1, r2 = s.loc["r1"], s.loc["r2"]
    assert (r1.n_liftoff, r1.finished, r1.p_liftoff) == (4, 10, 0.4)
    assert (r2.n_liftoff, r2.finished, r2.n_divergence, r2.variants) == (4, 9, 1, 10)
    assert r1.median_aw_rms == 4.5 and r2.median_aw_rms == 14.0  # finished runs only
    assert list(s.index) == ["any", "r1", "r2"]


def test_an_unassessed_limit_cycle_is_not_counted_as_none():
    df = _frame()
    r3 = df[df.road == "r1"].assign(road="r3", limit_cycle=pd.NA)  # e.g. an ISO road
    r3["limit_cycle"] = r3["limit_cycle"].astype("boolean")
    s = rb.summary(pd.concat([df, r3], ignore_index=True)).set_index("road")
    assert (s.loc["r3", "m_limit_cycle"], s.loc["r3", "finished"]) == (0, 10)
    assert math.isnan(s.loc["r3", "p_limit_cycle"])
    assert (s.loc["any", "n_limit_cycle"], s.loc["any", "m_limit_cycle"]) == (1, 9)
    only = rb.summary(r3).iloc[0]
    assert (only.m_limit_cycle, only.finished) == (0, 10) and math.isnan(only.p_limit_cycle)


def test_limit_cycle_not_assessed_on_a_road_without_a_quiet_tail():
    df = rb.run([("sky", "skyhook", NOMINAL)], ["iso:C@20:len=20", "case1"], plants=[NOMINAL],
                hardware=QUIET_ECU, workers=1, t_end=1.0)
    assert df.limit_cycle.isna().tolist() == [True, False]
    assert df.status.tolist() == ["ok", "ok"]


def test_summary_refuses_a_frame_without_the_events():
    with pytest.raises(ValueError, match="lacks the column"):
        rb.summary(pd.DataFrame({"label": ["a"]}))
