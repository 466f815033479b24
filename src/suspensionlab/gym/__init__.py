"""gymnasium environments of suspensionlab (docs/gym.md), registered on import:

- ``suspensionlab/QuarterCar-v0``: :class:`~suspensionlab.gym.quarter.QuarterCarEnv`, the
  electrohydraulic quarter car behind a 1 kHz ECU (sensors in, valve current out);
- ``suspensionlab/FullCar-v0``: :class:`~suspensionlab.gym.full.FullCarEnv`, the full car
  (four corners' sensors and pitch/roll gyros in, four valve currents out).

>>> import gymnasium as gym
>>> import suspensionlab.gym
>>> env = gym.make("suspensionlab/QuarterCar-v0", road="case1")
>>> obs, info = env.reset(seed=0)
>>> obs.shape, bool(env.action_space.high[0] > 3.7)
((4,), True)
>>> gym.make("suspensionlab/FullCar-v0", road="case1").reset(seed=0)[0].shape
(18,)
"""

from __future__ import annotations

import gymnasium as _gym

from .full import FULL_OBSERVATIONS, FullCarEnv, FullCarPolicy, score_full
from .policies import ControllerPolicy, episode, score
from .quarter import OBSERVATIONS, QuarterCarEnv, Reward

__all__ = ["QuarterCarEnv", "Reward", "ControllerPolicy", "episode", "score", "OBSERVATIONS",
           "ENV_IDS", "FullCarEnv", "FullCarPolicy", "score_full", "FULL_OBSERVATIONS"]

ENV_IDS = ("suspensionlab/QuarterCar-v0", "suspensionlab/FullCar-v0")

if ENV_IDS[0] not in _gym.registry:
    _gym.register(id=ENV_IDS[0], entry_point="suspensionlab.gym.quarter:QuarterCarEnv",
                  disable_env_checker=False)
if ENV_IDS[1] not in _gym.registry:
    _gym.register(id=ENV_IDS[1], entry_point="suspensionlab.gym.full:FullCarEnv",
                  disable_env_checker=False)
