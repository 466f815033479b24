"""gymnasium environments of suspensionlab (docs/gym.md), registered on import:

- ``suspensionlab/QuarterCar-v0``: :class:`~suspensionlab.gym.quarter.QuarterCarEnv`, the
  electrohydraulic quarter car behind a 1 kHz ECU (sensors in, valve current out).

>>> import gymnasium as gym
>>> import suspensionlab.gym
>>> env = gym.make("suspensionlab/QuarterCar-v0", road="case1")
>>> obs, info = env.reset(seed=0)
>>> obs.shape, env.action_space.high[0] > 3.7
((4,), True)
"""

from __future__ import annotations

import gymnasium as _gym

from .policies import ControllerPolicy, episode, score
from .quarter import OBSERVATIONS, QuarterCarEnv, Reward

__all__ = ["QuarterCarEnv", "Reward", "ControllerPolicy", "episode", "score", "OBSERVATIONS",
           "ENV_IDS"]

ENV_IDS = ("suspensionlab/QuarterCar-v0",)

if ENV_IDS[0] not in _gym.registry:
    _gym.register(id=ENV_IDS[0], entry_point="suspensionlab.gym.quarter:QuarterCarEnv",
                  disable_env_checker=False)
