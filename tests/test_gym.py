"""The gymnasium environment (suspensionlab.gym): API, physics against the hardware loop,
seeding, reward, policies."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import suspensionlab.gym as sg
from suspensionlab.hardware import Hardware
from suspensionlab.scoring import comfort
from suspensionlab.sim.sampled import simulate_sampled

QUIET = Hardware.ecu(1000.0, noise=None, adc_bits=None)  # deterministic: no noise, no ADC
LQR = {"lqr_u_ref_mA": 1.0}


def test_check_env_passes():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "use a normalised action space" advice
        check_env(sg.QuarterCarEnv(road="case1", t_end=0.3), skip_render_check=True)


def test_registered_on_import():
    env = gym.make("suspensionlab/QuarterCar-v0", road="case1", t_end=0.05)
    obs, _ = env.reset(seed=1)
    assert obs.shape == (4,) and obs.dtype == np.float32
    assert env.unwrapped.action_space.high[0] == pytest.approx(3.7297, rel=1e-3)


@pytest.mark.parametrize("system, params", [("lqr", LQR), ("mpc", None)])
def test_the_policy_in_the_env_is_the_hardware_loop(system, params):
    """LQR, and the constrained MPC with its QP (docs/predictive.md), behind the env's
    sensors through ControllerPolicy, are the same run as the compiled ECU loop with the
    Kalman estimator: same currents, same body motion."""
    env = sg.QuarterCarEnv(road="case1", params=params, hardware=QUIET, t_end=1.0)
    res, _ = sg.episode(env, sg.ControllerPolicy(system, env), seed=0)
    ref = simulate_sampled(system, case=1, t_end=1.0, params=params, hardware=QUIET)
    n = min(len(res.t), len(ref.t))
    assert np.allclose(res.t[:n], ref.t[:n])
    # (the loop's last u is what it would apply after t_end; the episode ends before)
    assert np.allclose(res["u"][:n - 1], ref["u"][:n - 1], rtol=1e-6, atol=1e-9)
    assert np.allclose(res["xs"][:n], ref["xs"][:n], rtol=1e-6, atol=1e-10)


def test_streamed_wk_is_the_standard_weighting():
    env = sg.QuarterCarEnv(road="case1", hardware=QUIET, t_end=0.5)
    env.record = True
    pol = sg.ControllerPolicy("skyhook", env)
    obs, info = env.reset(seed=0)
    aws = [info["aw"]]
    done = False
    while not done:
        obs, _, term, trunc, info = env.step(pol(obs))
        aws.append(info["aw"])
        done = term or trunc
    a = env.result()["as"]
    assert np.allclose(aws, comfort.weight(a, 1000.0, "Wk"), atol=1e-9)


def test_seeded_episodes_repeat():
    env = sg.QuarterCarEnv(road="iso:C@20:len=5", t_end=0.1)
    acts = np.random.default_rng(0).uniform(-3, 3, (100, 1)).astype(np.float32)

    def run(seed):
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for a in acts:
            out.append(env.step(a)[0])
        return np.array(out), env.road_seed

    (a, ra), (b, rb), (c, rc) = run(3), run(3), run(4)
    assert ra == rb and np.array_equal(a, b)
    assert rc != ra and not np.array_equal(a, c)


def test_random_and_skyhook_episodes_run_and_score():
    env = sg.QuarterCarEnv(road="case3", t_end=1.0)
    env.action_space.seed(0)
    rand = sg.score(env, lambda o: env.action_space.sample(), seed=0, label="random")
    sky = sg.score(env, sg.ControllerPolicy("skyhook", env), seed=0, label="skyhook")
    for row in (rand, sky):
        assert np.isfinite(row["reward"]) and row["reward"] < 0
        assert row["u_peak_mA"] <= 3.73 and np.isfinite(row["aw_rms"])
    assert env.k == env.n_steps == 1000


def test_reward_penalises_limits_and_liftoff():
    r = sg.Reward()
    base = r(0.5, 0.05, False, False)
    assert base == pytest.approx(-(0.25 + 0.25))
    assert r(0.5, 0.05, True, False) == pytest.approx(base - 10)
    assert r(0.5, 0.05, False, True) == pytest.approx(base - 10)


def test_vector_env_steps():
    envs = gym.vector.SyncVectorEnv([lambda: sg.QuarterCarEnv(road="case1", t_end=0.02)
                                     for _ in range(3)])
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (3, 4)
    obs, r, term, trunc, _ = envs.step(np.zeros((3, 1), np.float32))
    assert r.shape == (3,) and not term.any()


@pytest.mark.parametrize("bad", [np.array([np.nan]), np.array([1.0, 2.0])])
def test_bad_action_is_refused(bad):
    env = sg.QuarterCarEnv(road="case1", t_end=0.05)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(bad)


def test_an_unrated_valve_is_refused():
    with pytest.raises(ValueError, match="u_max_mA"):
        sg.QuarterCarEnv(hardware=Hardware(rate_hz=1000.0))
