"""Gymnasium wrappers for training agents on ScaraRRP-v0 (usable from rl-baselines3-zoo's ``env_wrapper``).

- :class:`ActionRepeat`: the agent acts at a lower rate (every ``repeat`` control periods); the rewards of
  the repeated steps are summed. The evaluation runs such an agent on the same 1 kHz env, holding its
  action for ``repeat`` steps (:mod:`sarf_gym.agents.rl`).
- :class:`ResidualAction`: the agent's action is added to a classical agent's (residual RL): the applied
  action is ``base(obs, info) + scale * action``, the base controller running at every control period.

Wrap ``ResidualAction`` first, then ``ActionRepeat``, so that the base runs at 1 kHz under the held
residual.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from sarf_gym.validation import integer, positive

__all__ = ["ActionRepeat", "ResidualAction"]


class ActionRepeat(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Repeat each action ``repeat`` times; sum the rewards; stop early if the episode ends."""

    def __init__(self, env: gym.Env, repeat: int = 10):
        repeat = integer("repeat", repeat)
        gym.utils.RecordConstructorArgs.__init__(self, repeat=repeat)
        gym.Wrapper.__init__(self, env)
        self.repeat = repeat

    def step(self, action):
        total = 0.0
        for _ in range(self.repeat):
            obs, reward, terminated, truncated, info = self.env.step(action)
            total += float(reward)
            if terminated or truncated:
                break
        return obs, total, terminated, truncated, info


class ResidualAction(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Apply ``clip(base(obs, info) + scale * action, -1, 1)``; ``base`` is a registered agent name."""

    def __init__(self, env: gym.Env, base: str = "computed-torque", scale: float = 0.2, **base_kwargs):
        from sarf_gym import agents

        positive("scale", scale)
        gym.utils.RecordConstructorArgs.__init__(self, base=base, scale=scale, **base_kwargs)
        gym.Wrapper.__init__(self, env)
        self.base_name = base
        self.base = agents.make(base, env, **base_kwargs)
        self.scale = float(scale)
        self._obs = None
        self._info = None

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.base.reset(seed=kwargs.get("seed"))
        self._obs, self._info = obs, info
        return obs, info

    def step(self, action):
        if self._obs is None:
            raise gym.error.ResetNeeded("ResidualAction: call reset() before step()")
        combined = self.base.act(self._obs, self._info) + self.scale * np.asarray(action, dtype=np.float32)
        obs, reward, terminated, truncated, info = self.env.step(np.clip(combined, -1.0, 1.0).astype(np.float32))
        self._obs, self._info = obs, info
        return obs, reward, terminated, truncated, info
