"""Inputs that used to run silently wrong are refused up front, with one line naming the
field (issue 20, items 4, 17 and 18): a missing optional extra in every command that takes
controllers, names that differ only in case, current limits <= 0 in a tune spec."""

import copy
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from suspensionlab import Params
from suspensionlab.apps.cli import app
from suspensionlab.controllers import hinf
from suspensionlab.infra.checks import SpecError
from suspensionlab.studies.compare import plan
from suspensionlab.studies.tune.spec import spec_from_dict

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
TINY = tomllib.loads((EXAMPLES / "tune_tiny.toml").read_text())
MESSAGE = 'the hinf controller needs slycot (GPL, an optional extra): pip install ' \
          '"suspensionlab[hinf]"'


@pytest.fixture
def no_slycot(monkeypatch):
    """An environment without slycot (and with no cached design)."""
    monkeypatch.setitem(sys.modules, "slycot", None)  # `import slycot` raises ImportError
    monkeypatch.setattr(hinf, "_CACHE", {})


def _tiny(**changes) -> dict:
    d = copy.deepcopy(TINY)
    for path, value in changes.items():
        *head, last = path.split("__")
        node = d
        for k in head:
            node = node.setdefault(k, {})
        node[last] = value
    return d


# ------------------------------------------------------------- item 4: a missing extra

def test_compare_without_slycot_is_refused_with_runs_message(no_slycot):
    runner = CliRunner()
    ref = runner.invoke(app, ["run", "--system", "hinf", "--case", "1", "--t-end", "0.5"])
    r = runner.invoke(app, ["compare", "--controllers", "passive,hinf", "--roads", "case1",
                            "--budgets", "ideal", "--workers", "1"])
    assert r.exit_code == ref.exit_code == 2
    assert r.stderr.strip() == ref.stderr.strip()
    assert MESSAGE in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_every_runner_that_takes_controllers_refuses_hinf_without_slycot(no_slycot):
    from suspensionlab import Params
    from suspensionlab.studies import robustness
    from suspensionlab.studies.sweep import SweepSection

    with pytest.raises(ValueError, match="needs slycot"):
        plan("passive,hinf", "case1")
    with pytest.raises(SpecError, match=r"spec.study.controller: the hinf controller needs "
                       "slycot"):
        spec_from_dict(_tiny(study__controller="hinf", parameters={
            "hinf_noise": {"low": 0.01, "high": 0.1}}))
    with pytest.raises(ValueError, match="needs slycot"):
        SweepSection(systems=["passive", "hinf"], cases=[1])
    with pytest.raises(ValueError, match="needs slycot"):
        robustness.run([("h", "hinf", Params())], ["case1"], n=2, workers=1)


def test_a_gym_policy_of_hinf_without_slycot_is_refused(no_slycot):
    import suspensionlab.gym as sg

    env = sg.QuarterCarEnv(road="case1", t_end=0.1)
    with pytest.raises(ImportError, match="needs slycot"):
        sg.ControllerPolicy("hinf", env)


# ------------------------------------------------------- item 17: case, current limits

@pytest.mark.parametrize("controllers, roads, match", [
    ("passive,PASSIVE", "case1", "controllers: 'PASSIVE' and 'passive' are one"),
    ("passive", "case1,CASE1", "roads: 'CASE1' and 'case1' are one"),
    ("passive", "iso:C@20:len=20,ISO:c@20:LEN=20", "roads: 'ISO:c@20:LEN=20' and"),
    ("passive", "iso:C@20:len=20:seed=1,iso:C@20:seed=1:len=20",
     "'iso:C@20:seed=1:len=20' is the road 'iso:C@20:len=20:seed=1' again"),
])
def test_names_differing_only_in_case_are_refused_not_run_twice(controllers, roads, match):
    with pytest.raises(ValueError, match=match):
        plan(controllers, roads)


def test_a_tune_spec_road_given_twice_in_two_cases_is_refused():
    with pytest.raises(SpecError, match=r"roads.specs\[1\]: 'CASE1' given twice"):
        spec_from_dict(_tiny(roads__specs=["case1", "CASE1"], roads__t_end={}))


@pytest.mark.parametrize("value", [-5.0, 0.0, 0])
def test_a_tune_current_limit_at_or_below_zero_is_refused(value):
    with pytest.raises(SpecError, match="spec.constraints.current_limit_mA"):
        spec_from_dict(_tiny(constraints__current_limit_mA=value))
    with pytest.raises(SpecError, match="spec.hardware.u_max_mA"):
        spec_from_dict(_tiny(hardware__u_max_mA=value))


# ------------------------------------------- items 17, 18: the gym environments, Gymnasium's bar

def _envs():
    import suspensionlab.gym as sg

    return [sg.QuarterCarEnv(road="case1", t_end=0.003),
            sg.FullCarEnv(road="bump:0.02x1@10", t_end=0.003)]


@pytest.mark.parametrize("i", [0, 1])
def test_gym_actions_of_another_type_or_shape_are_refused(i):
    env = _envs()[i]
    env.reset(seed=0)
    n = env.action_space.shape[0]
    for bad in ("1.0", True, 1 + 0j, np.array(["1.0"] * n), np.ones(n, dtype=bool),
                np.ones(n, dtype=complex), [None] * n):
        with pytest.raises(TypeError, match="action must be"):
            env.step(bad)
    for bad in (np.zeros(n + 1), np.zeros((1, n)), 0.0):
        with pytest.raises(ValueError, match="shape"):
            env.step(bad)
    env.step(np.zeros(n, dtype=np.int64))  # integers are real numbers: fine


@pytest.mark.parametrize("i", [0, 1])
def test_gym_step_before_reset_and_after_the_end_is_an_error(i):
    from gymnasium.error import ResetNeeded

    env = _envs()[i]
    a = np.zeros(env.action_space.shape, np.float32)
    with pytest.raises(ResetNeeded, match="reset"):
        env.step(a)
    env.reset(seed=0)
    trunc = False
    while not trunc:
        *_, trunc, _ = env.step(a)
    with pytest.raises(ResetNeeded, match="episode is over"):
        env.step(a)
    env.reset(seed=1)
    env.step(a)  # a new episode steps again


@pytest.mark.parametrize("i", [0, 1])
def test_gym_reset_refuses_bool_seeds_and_unknown_options(i):
    env = _envs()[i]
    with pytest.raises(TypeError, match="seed"):
        env.reset(seed=True)
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=-1)
    with pytest.raises(ValueError, match="unknown reset option.*'warp'"):
        env.reset(seed=0, options={"warp": 1})
    env.reset(seed=0, options={})


@pytest.mark.parametrize("t_end, kind", [(True, ValueError), ("2", ValueError),
                                         (float("nan"), ValueError), (0.0, ValueError)])
def test_gym_make_refuses_t_end_that_is_not_seconds(t_end, kind):
    import gymnasium as gym

    import suspensionlab.gym  # noqa: F401 - registers the environments

    for name in ("suspensionlab/QuarterCar-v0", "suspensionlab/FullCar-v0"):
        with pytest.raises(kind, match="t_end"):
            gym.make(name, road="case1" if "Quarter" in name else "bump:0.02x1@10",
                     t_end=t_end)


@pytest.mark.parametrize("seat", [(np.nan, 0.0), (0.2, "0.3"), (True, 0.0), (0.2,)])
def test_a_seat_position_that_is_not_two_finite_metres_is_refused(seat):
    import suspensionlab.gym as sg

    with pytest.raises(ValueError, match="seat"):
        sg.FullCarEnv(road="bump:0.02x1@10", t_end=0.01, seat=seat)


@pytest.mark.parametrize("field, value", [("comfort_ref", 0), ("holding_ref", -1.0),
                                          ("comfort_weight", float("nan")),
                                          ("travel_penalty", -1.0), ("liftoff_penalty", True)])
def test_a_reward_that_would_divide_by_zero_or_flip_sign_is_refused(field, value):
    import suspensionlab.gym as sg

    with pytest.raises((ValueError, TypeError), match=f"Reward.{field}"):
        sg.Reward(**{field: value})


# -------------------------------------------------- item 18: one rule for a law that gives NaN

def test_a_law_returning_nan_stops_every_runner_with_the_time_and_the_state():
    import numba

    from suspensionlab import compare, simulate
    from suspensionlab.controllers import register, unregister
    from suspensionlab.sim.results import SimulationError
    from suspensionlab.sim.sampled import simulate_sampled

    @numba.njit
    def nan_law(t, y, xc, p, dxc, wk):
        return np.nan

    register("nan_law", nan_law, measures=("vs",))
    try:
        with pytest.raises(SimulationError, match=r"law returned NaN.* at t = 0 s.*state: xs=0"):
            simulate("nan_law", case=1, t_end=0.2)
        with pytest.raises(SimulationError, match=r"at t = 0 s.*state: xs=0"):
            simulate_sampled("nan_law", case=1, t_end=0.2)
        row = compare(["nan_law"], ["case1"], budgets="ideal", workers=1, t_end=0.2).iloc[0]
        assert row.status == "diverged" and "at t = 0 s" in row.detail
    finally:
        unregister("nan_law")


# ------------------------------------------------ item 18: a full disk during tune is named

def test_a_full_disk_during_tune_is_named_and_the_study_resumes(tmp_path, monkeypatch):
    import sqlite3

    from optuna.exceptions import StorageInternalError

    from suspensionlab.studies.tune import study as tune

    spec = spec_from_dict(_tiny(study__trials=2))
    out = tmp_path / "study"
    real = tune._tell

    def full(study, trial, result, keys):
        try:
            raise sqlite3.OperationalError("database or disk is full")
        except sqlite3.OperationalError as exc:
            raise StorageInternalError("An exception is raised during the commit. This "
                                       "typically happens due to invalid data in the commit, "
                                       "e.g. exceeding max length.") from exc

    monkeypatch.setattr(tune, "_tell", full)
    with pytest.raises(tune.TuneFailed, match=r"the disk holding .* is full .* rerun the same "
                       "command to resume") as err:
        tune.run(spec, out, workers=1)
    assert "\n" not in str(err.value)
    monkeypatch.setattr(tune, "_tell", real)
    df = tune.run(spec, out, workers=1)
    assert len(df) == 2 and (df.state == "COMPLETE").all()


# ---------------------------------------- item 3: units typed wrong warn, or are refused early

def _csv(tmp_path, rows, name="road.csv"):
    p = tmp_path / name
    p.write_text("t,xr\n" + "\n".join(f"{t},{x}" for t, x in rows) + "\n")
    return p


def test_a_road_table_in_milliseconds_warns_that_it_starts_after_t_end(tmp_path):
    from suspensionlab import simulate
    from suspensionlab.road.profile import from_csv
    from suspensionlab.sim.checks import PhysicalRangeWarning

    # a 50-mm bump from 500 to 700 ms, its times written in ms: it "starts" at 500 s
    ms = from_csv(_csv(tmp_path, [(0, 0), (500, 0), (600, 0.05), (700, 0), (4000, 0)]))
    assert ms.start_time() == 500.0
    with pytest.warns(PhysicalRangeWarning, match=r"starts moving at t = 500 s, after t_end "
                      r"= 3 s.*in ms\?"):
        simulate("passive", road=ms, t_end=3.0)
    s = from_csv(_csv(tmp_path, [(0, 0), (0.5, 0), (0.6, 0.05), (0.7, 0), (4, 0)], "s.csv"))
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", PhysicalRangeWarning)
        simulate("passive", road=s, t_end=3.0)  # the same road in seconds: no warning


def test_a_bump_higher_than_the_whole_travel_warns(tmp_path):
    from suspensionlab import simulate
    from suspensionlab.road.events import parse_road_spec
    from suspensionlab.sim.checks import PhysicalRangeWarning

    road = parse_road_spec("bump:5x2.5@20").build()
    with pytest.warns(PhysicalRangeWarning, match=r"reaches \|xr\| = 5 m, more than the "
                      r"suspension's whole travel ST_E - ST_C = 0.14 m"):
        simulate("passive", road=road, t_end=1.0)


def test_a_spring_in_kn_per_m_warns_with_the_ride_frequency():
    from suspensionlab import simulate
    from suspensionlab.sim.checks import PhysicalRangeWarning, physical_notes

    assert physical_notes(Params()) == []  # the paper's car: 1.21 Hz ride, 9.4 Hz wheel hop
    with pytest.warns(PhysicalRangeWarning, match=r"Ks = 16.812 N/m .* ride frequency at "
                      r"0.0383 Hz"):
        simulate("passive", case=1, t_end=0.2, params={"Ks": 16.812})
    assert any("wheel-hop" in n for n in physical_notes(Params(Kt=1000.0)))  # 2.8 Hz


def test_a_league_row_that_did_not_finish_says_why():
    from suspensionlab.studies.compare.league import league

    df = compare_rows()
    lg = league(df)
    row = lg[lg.controller == "nac"].iloc[0]
    assert row.finished == 0 and row.why.startswith("refused: ") and "max_steps" in row.why
    assert lg[lg.controller == "passive"].iloc[0].why == ""


def compare_rows():
    from suspensionlab import compare

    # 600 s of the NAC with a small max_step cannot finish: a refused row, with its reason
    return compare(["passive", "nac"], ["case1"], budgets="ideal", workers=1,
                   params={"Vt": 135.4e-13})


def test_a_run_too_long_to_finish_is_refused_up_front_with_its_size():
    from suspensionlab import simulate

    with pytest.raises(ValueError, match=r"needs at least 1.47e\+07 steps for t_end = 3000 s, "
                       r"more than max_steps = 10000000"):
        simulate("nac", case=2, t_end=3000.0)


# ------------------------------------------------------------- item 14: from the fuzz

def test_make_params_takes_a_dict_base_and_refuses_other_bases():
    from suspensionlab.model.params import make_params

    p = make_params({"ms": 300.0}, base={"Ks": 17000.0})
    assert (p.ms, p.Ks) == (300.0, 17000.0)
    with pytest.raises(TypeError, match="base must be a Params or a dict"):
        make_params({"ms": 300.0}, base=[("Ks", 1.0)])


def test_a_road_sample_at_1e300_s_is_refused(tmp_path):
    import warnings

    from suspensionlab.road.profile import from_csv

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow warning on the way to the refusal
        with pytest.raises(ValueError, match=r"row 3: t = 1e\+300 s is beyond 1e\+07 s"):
            from_csv(_csv(tmp_path, [(0, 0), (1e300, 0.01)]))


# ------------------------------------------ item 17: the sampled loop never runs past t_end

def test_a_sampled_run_shorter_than_one_period_is_refused_and_none_runs_past_t_end():
    from suspensionlab.sim.sampled import simulate_sampled

    with pytest.raises(ValueError, match=r"t_end \(3 s\) is shorter than one sample period "
                       r"\(10 s = 1 / rate_hz"):
        simulate_sampled("skyhook", case=1, t_end=3.0, rate_hz=0.1)
    r = simulate_sampled("passive", case=1, t_end=25.0, rate_hz=0.1)
    assert r.t[-1] == pytest.approx(20.0)  # the last whole period at or before t_end
