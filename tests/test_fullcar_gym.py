"""suspensionlab/FullCar-v0 (suspensionlab.gym.full): the gymnasium API, the plant it steps
against the quarter car, the corners' wiring, the reward and the policies."""

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import suspensionlab.gym as sg
from suspensionlab.hardware import Hardware
from suspensionlab.scoring import comfort
from suspensionlab.vehicle.comfort import K_FACTORS, seat_acceleration
from suspensionlab.vehicle.params import CORNERS

SHORT = "pothole:0.02x1.0@15:t0=0.02:wheels=fl"
CLEAN = Hardware(rate_hz=1000.0, u_max_mA=3.7)  # no noise, ADC, DAC or delay


def test_check_env_and_registration():
    assert "suspensionlab/FullCar-v0" in gym.registry
    env = gym.make("suspensionlab/FullCar-v0", road=SHORT, t_end=0.2)
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=1)
    assert obs.shape == (18,) and obs.dtype == np.float32
    assert env.action_space.shape == (4,) and env.action_space.high[0] == pytest.approx(
        3.7293, rel=1e-4)
    env.close()
    assert sg.FullCarEnv(road=SHORT, gyros=False).observation_space.shape == (16,)


def _run(env, actions, seed=0):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, *_ = env.step(a)
        out.append(obs)
    return np.array(out, dtype=np.float64)


def test_in_phase_corners_are_the_quarter_car_env():
    """A Case in phase on the default car, clean sensors: every corner's four readings equal
    QuarterCarEnv's under the same held currents (zero, then 1.5 mA), to the integrators'
    tolerance; the gyros read zero. Catches a wrong sensor, corner or current slot."""
    n = 300
    acts = [np.zeros(4)] * 100 + [np.full(4, 1.5)] * (n - 100)
    full = _run(sg.FullCarEnv(road="case1", hardware=CLEAN, t_end=n / 1000), acts)
    quarter = _run(sg.QuarterCarEnv(road="case1", hardware=CLEAN, t_end=n / 1000),
                   [a[:1] for a in acts])
    scale = np.max(np.abs(quarter), axis=0)
    for i, w in enumerate(CORNERS):
        err = np.max(np.abs(full[:, 4 * i:4 * i + 4] - quarter), axis=0) / scale
        assert np.all(err < 1e-6), (w, err)
    assert np.max(np.abs(full[:, 16:])) < 1e-9
    assert np.max(np.abs(quarter[:, 3])) > 1e5  # the current built pressure


def test_mirror_actions_mirror_the_car():
    """A current at fl only, then at fr only (flat road): the readings of fl and fr swap and
    the roll rate changes sign; pitch rate is the same."""
    acts_l = [np.array([2.0, 0, 0, 0])] * 150
    acts_r = [np.array([0, 2.0, 0, 0])] * 150
    a = _run(sg.FullCarEnv(road="flat", hardware=CLEAN, t_end=0.15), acts_l)
    b = _run(sg.FullCarEnv(road="flat", hardware=CLEAN, t_end=0.15), acts_r)
    np.testing.assert_allclose(a[:, 0:4], b[:, 4:8], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(a[:, 8:12], b[:, 12:16], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(a[:, 16], b[:, 16], rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(a[:, 17], -b[:, 17], rtol=1e-6, atol=1e-12)
    assert np.max(np.abs(a[:, 17])) > 1e-4


def test_streamed_comfort_equals_the_standard_on_the_record():
    """The reward's streamed Wk (seat) and We (roll, pitch) equal comfort.weight of the
    recorded episode's signals, and av combines them with the ISO factors."""
    env = sg.FullCarEnv(road=SHORT, hardware=CLEAN, t_end=0.3)
    env.record = True
    env.reset(seed=0)
    aw, av = [], []
    rng = np.random.default_rng(0)
    done = False
    while not done:
        _, _, te, tr, info = env.step(rng.uniform(-1, 1, 4))
        aw.append(info["aw"])
        av.append(info["av"])
        done = te or tr
    res = env.result()
    wk = comfort.weight(seat_acceleration(res), 1000.0, "Wk")
    np.testing.assert_allclose(aw, wk[1:], rtol=1e-9, atol=1e-9 * np.max(np.abs(wk)))
    wr = comfort.weight(res["roll_acc"], 1000.0, "We")
    wp = comfort.weight(res["pitch_acc"], 1000.0, "We")
    ref = np.sqrt(wk ** 2 + (K_FACTORS["rx"] * wr) ** 2 + (K_FACTORS["ry"] * wp) ** 2)
    np.testing.assert_allclose(av, ref[1:], rtol=1e-8, atol=1e-9 * np.max(ref))
    # the recorded current at t_k is the one held from t_k on
    assert res.t.size == env.k + 1


def test_liftoff_and_travel_penalties():
    """Only the penalties weighted: minus the total reward is the number of wheel-samples in
    the air (a 4 cm pothole under the left front wheel lifts it)."""
    rw = sg.Reward(comfort_weight=0.0, holding_weight=0.0, travel_penalty=0.0,
                   liftoff_penalty=1.0)
    env = sg.FullCarEnv(road="pothole:0.04x1.0@15:t0=0.02:wheels=fl", hardware=CLEAN,
                        t_end=0.4, reward=rw)
    env.record = True
    res, total = sg.episode(env, lambda o: np.zeros(4, np.float32), seed=0)
    air = sum(int(np.sum(res[f"F_contact_{w}"][1:] <= 0.0)) for w in CORNERS)
    assert air > 0 and -total == air
    assert np.all(res["F_contact_fr"] > 0)


def test_seeds_and_vector_env():
    env = sg.FullCarEnv(road="iso:C@20:len=10", t_end=0.05)
    a = _run(env, [np.zeros(4)] * 20, seed=3)
    b = _run(env, [np.zeros(4)] * 20, seed=3)
    c = _run(env, [np.zeros(4)] * 20, seed=4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    envs = gym.vector.SyncVectorEnv([lambda: sg.FullCarEnv(road=SHORT, t_end=0.05)
                                     for _ in range(2)])
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (2, 18)
    obs, r, te, tr, _ = envs.step(np.zeros((2, 4), np.float32))
    assert obs.shape == (2, 18) and np.all(np.isfinite(r))
    envs.close()


def test_random_and_skyhook_policy_episodes():
    """A random policy and the per-corner skyhook behind the sensors run an ISO episode
    and score as a full-car league row; skyhook lowers the seat's Wk r.m.s. against the
    valves held closed (zero current)."""
    env = sg.FullCarEnv(road="iso:C@20:len=10")
    space = env.action_space
    space.seed(0)
    rand = sg.score_full(env, lambda o: space.sample(), seed=0, label="random")
    zero = sg.score_full(env, lambda o: np.zeros(4, np.float32), seed=0, label="zero")
    sky = sg.score_full(env, sg.FullCarPolicy("skyhook", env), seed=0, label="skyhook")
    u = float(env.hardware.u_max_mA)
    for row in (rand, zero, sky):
        assert row["status"] == "ok" and math.isfinite(row["reward"])
        assert math.isfinite(row["vtv"]) and row["u_peak_mA"] <= u + 1e-9
    assert rand["u_peak_mA"] > 0.5 * u
    assert 0 < sky["u_peak_mA"] <= u + 1e-9
    assert sky["aw_rms"] < 0.9 * zero["aw_rms"]
    assert sky["t_end_s"] == pytest.approx(0.5)


def test_bad_input_is_refused():
    env = sg.FullCarEnv(road=SHORT, t_end=0.05)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="four finite"):
        env.step(np.array([np.nan, 0, 0, 0]))
    with pytest.raises(ValueError, match="four finite"):
        env.step(np.zeros(1))
    with pytest.raises(ValueError, match="u_max_mA"):
        sg.FullCarEnv(road=SHORT, hardware=Hardware(rate_hz=1000.0))
    with pytest.raises(ValueError, match="t_end"):
        sg.FullCarEnv(road=SHORT, t_end=True)
    with pytest.raises(ValueError, match="wheels"):
        sg.FullCarEnv(road="case1:wheels=nose")
    with pytest.raises(ValueError, match="gyros"):
        sg.FullCarEnv(road=SHORT, gyros=1)
