"""Gymnasium wrappers for training agents on ScaraRRP-v0 (usable from rl-baselines3-zoo's ``env_wrapper``).

- :class:`ActionRepeat`: the agent acts at a lower rate (every ``repeat`` control periods); the rewards of
  the repeated steps are summed. The evaluation runs such an agent on the same 1 kHz env, holding its
  action for ``repeat`` steps (:mod:`sarf_gym.rl.sb3_agent`).
- :class:`ResidualAction`: the agent's action is added to a classical agent's (residual RL): the applied
  action is ``base(obs, info) + scale * action``, the base controller running at every control period.
- :class:`BatchedResidualAction`: both at once on the batched env (N arms, a batched base from
  :mod:`sarf_gym.agents.batched`): the residual is held for ``repeat`` control periods while the base acts
  at every one, and the rewards of the period are summed.

Wrap ``ResidualAction`` first, then ``ActionRepeat``, so that the base runs at 1 kHz under the held
residual. The base always sees the standard 15 observation entries (an env with ``tracking_features``
appends its features after them).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from sarf_gym._utils.validation import integer, positive

__all__ = ["ActionRepeat", "ResidualAction", "BatchedResidualAction", "hold_residuals"]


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

    def __init__(self, env: gym.Env, base: str = "computed-torque", scale: float = 0.2, ramp: bool = False, **base_kwargs):
        from sarf_gym import agents

        positive("scale", scale)
        if ramp is not False:
            raise ValueError(
                f"ramp={ramp!r}: the ramped residual needs the hold, which only BatchedResidualAction "
                f"knows (train with --batched)"
            )
        gym.utils.RecordConstructorArgs.__init__(self, base=base, scale=scale, **base_kwargs)
        gym.Wrapper.__init__(self, env)
        self.base_name = base
        self.base = agents.make(base, env, **base_kwargs)
        self.base.records_telemetry = False  # nothing reads a base's telemetry (about 10 us a step of the measured one)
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
        combined = self.base.act(self._obs[:15], self._info) + self.scale * np.asarray(action, dtype=np.float32)
        obs, reward, terminated, truncated, info = self.env.step(np.clip(combined, -1.0, 1.0).astype(np.float32))
        self._obs, self._info = obs, info
        return obs, reward, terminated, truncated, info


def hold_residuals(previous: np.ndarray, residual: np.ndarray, repeat: int, ramp: bool) -> np.ndarray:
    """The residual applied at each of the ``repeat`` periods of a hold, row k for period k: ``residual``
    itself, or with ``ramp`` the share ``float32((k + 1) / repeat)`` of the way there from ``previous``
    (reached on the last period). Training (:class:`BatchedResidualAction`) and evaluation
    (:class:`sarf_gym.rl.sb3_agent.SB3Agent`) both take it, so that they apply the same bits."""
    if not ramp:
        return np.broadcast_to(residual, (repeat, *np.shape(residual)))
    shares = np.array([np.float32((k + 1) / repeat) for k in range(repeat)], dtype=np.float32)
    return previous + (residual - previous) * shares.reshape(repeat, *([1] * np.ndim(residual)))


class BatchedResidualAction(gym.vector.VectorWrapper):
    """Residual RL on the batched env: per agent step, ``repeat`` control periods of
    ``clip(base.act(obs) + scale * action, -1, 1)``, the base acting at every period, the rewards summed.

    It is ``ActionRepeat(ResidualAction(env))`` on N arms, for a :class:`ScaraRRPVectorEnv` with
    same-step autoreset (as SB3 wants it; :mod:`sarf_gym.rl.vec_env` then adapts it). An arm whose episode
    ends inside a period reports that step's final observation and info, and its reward sums the steps up to
    there; unlike ``ActionRepeat`` (which stops), its new episode then runs the rest of the period under
    the held residual, so its next observation is a few control periods into the new episode. Episodes
    whose length is a multiple of ``repeat`` (the 5 s horizon and 10 periods) end on the period's last step
    unless they diverge.

    ``ramp=True`` filters the residual (a first-order hold): over the ``repeat`` periods after an agent step
    it goes linearly from the previous step's residual (0 at an episode's start) to the new one, reaching it
    on the last period, instead of stepping to it; :class:`sarf_gym.rl.sb3_agent.SB3Agent` applies the same
    ramp in evaluation (``residual["ramp"]`` of its metadata).
    """

    def __init__(self, env, base: str = "smc-sat", scale: float = 0.05, repeat: int = 10, ramp: bool = False, **base_kwargs):
        from sarf_gym.agents.batched import make_batched

        if not (isinstance(scale, (int, float)) and np.isfinite(scale) and scale > 0):
            raise ValueError(f"scale must be a finite number > 0, got {scale!r}")
        if isinstance(repeat, bool) or not isinstance(repeat, int) or repeat < 1:
            raise ValueError(f"repeat must be an integer >= 1, got {repeat!r}")
        if not isinstance(ramp, bool):
            raise ValueError(f"ramp must be True or False, got {ramp!r}")
        if env.metadata["autoreset_mode"].value != "SameStep":
            raise ValueError("BatchedResidualAction needs a batched env with autoreset_mode='same_step'")
        super().__init__(env)
        self.base_name = base
        self.base = make_batched(base, env, **base_kwargs)
        self.scale = float(scale)
        self.repeat = repeat
        self.ramp = ramp
        self._obs = None
        self._residual = np.zeros((env.num_envs, 3), dtype=np.float32)  # the last agent step's, per arm

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        mask = None if options is None else options.get("reset_mask")
        self.base.reset(mask)
        self._residual[slice(None) if mask is None else mask] = 0.0
        self._obs = obs if mask is None or self._obs is None else np.where(mask[:, None], obs, self._obs)
        return obs, info

    def step(self, actions):
        if self._obs is None:
            raise gym.error.ResetNeeded("BatchedResidualAction: call reset() before step()")
        residual = self.scale * np.asarray(actions, dtype=np.float32)
        n = self.num_envs
        total = np.zeros(n)
        ended = np.zeros(n, dtype=bool)
        terminated, truncated = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        final_obs, final_info = None, None
        applied = hold_residuals(self._residual, residual, self.repeat, self.ramp)
        for k in range(self.repeat):
            combined = np.clip(self.base.act(self._obs[:, :15]) + applied[k], -1.0, 1.0).astype(np.float32)
            obs, reward, term, trunc, info = self.env.step(combined)
            total += np.where(ended, 0.0, reward)
            now = (term | trunc) & ~ended
            if now.any():
                terminated |= term & now
                truncated |= trunc & now
                final_obs = _merge_rows(final_obs, info["final_obs"], now)
                final_info = _merge_info(final_info, info["final_info"], now)
                ended |= now
                self.base.reset(now)
            self._obs = obs
        self._residual = np.where(ended[:, None], 0.0, residual).astype(np.float32)
        if final_obs is not None:
            info["final_obs"], info["_final_obs"] = final_obs, ended.copy()
            info["final_info"], info["_final_info"] = final_info, ended.copy()
        else:
            for key in ("final_obs", "_final_obs", "final_info", "_final_info"):
                info.pop(key, None)
        return obs, total, terminated, truncated, info


def _merge_rows(kept, new, rows):
    return np.where(rows[:, None], new, np.full_like(new, np.nan) if kept is None else kept)


def _merge_info(kept, new, rows):
    """``new``'s entries for ``rows``, ``kept``'s (from an earlier step of the period) for the others."""
    if kept is None:
        return new
    merged = {}
    for key, value in new.items():
        if isinstance(value, dict):
            merged[key] = _merge_info(kept[key], value, rows)
        elif key.startswith("_"):
            merged[key] = kept[key] | value
        else:
            pick = rows if np.ndim(value) == 1 else rows[:, None]
            merged[key] = np.where(pick, value, kept[key])
    return merged
