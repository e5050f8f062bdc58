"""Stable-Baselines3 ``VecEnv`` over the batched ScaraRRP-v0, so that SB3 trains on N arms at once::

    from sarf_gym.rl.vec_env import make_sb3_vec_env
    venv = make_sb3_vec_env(num_envs=16, scenario="paper-disturbed", start="random")
    PPO("MlpPolicy", venv).learn(100_000)

It runs the batched env with same-step autoreset, which is SB3's convention: a finished env is reset at
once, its last observation goes to ``infos[i]["terminal_observation"]`` and a time-limit end is flagged
``infos[i]["TimeLimit.truncated"]``. Needs the ``rl`` extra (stable-baselines3).
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from sarf_gym.envs.scara_rrp_vector import ScaraRRPVectorEnv

__all__ = ["SB3VecEnv", "InverseDynamicsActions", "make_sb3_vec_env"]


class SB3VecEnv(VecEnv):
    def __init__(self, vector_env: ScaraRRPVectorEnv):
        if vector_env.metadata["autoreset_mode"].value != "SameStep":
            raise ValueError("SB3VecEnv needs a ScaraRRPVectorEnv with autoreset_mode='same_step'")
        self.venv = vector_env
        super().__init__(vector_env.num_envs, vector_env.single_observation_space, vector_env.single_action_space)
        self._actions = None

    def reset(self):
        seed = self._seeds[0] if self._seeds and self._seeds[0] is not None else None
        options = self._options[0] if self._options and self._options[0] else None
        obs, info = self.venv.reset(seed=seed, options=options)
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs

    def step_async(self, actions) -> None:
        self._actions = actions  # as given, like DummyVecEnv: the batched env checks and names bad ones

    def step_wait(self):
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        dones = terminated | truncated
        infos = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = info["final_obs"][i]
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, reward.astype(np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.venv, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name, value, indices=None) -> None:
        raise AttributeError("SB3VecEnv: the batched env's attributes are shared by all envs; set them on .venv")

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        raise AttributeError(f"SB3VecEnv: the batched env has no per-env method {method_name!r}")

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * len(self._get_indices(indices))


class InverseDynamicsActions(VecEnvWrapper):
    """The policy's actions as acceleration commands (:mod:`sarf_gym.rl.action_maps`): each arm gets
    ``InverseDynamicsMap.torque`` at the q and q' of its last observation (entries 0-5), with the nominal
    plant and torque limit of the batched env ``venv`` wraps."""

    def __init__(self, venv: SB3VecEnv):
        from sarf_gym.rl.action_maps import InverseDynamicsMap

        super().__init__(venv)
        batched = venv.venv
        self.map = InverseDynamicsMap(batched.nominal_plant, batched.config.torque_limit)
        self._obs = None

    def reset(self):
        self._obs = self.venv.reset()
        return self._obs

    def step_async(self, actions) -> None:
        self.venv.step_async(self.map.torque(self._obs, actions))

    def step_wait(self):
        obs, reward, dones, infos = self.venv.step_wait()
        self._obs = obs  # same-step autoreset: a new episode's first observation where one ended
        return obs, reward, dones, infos


def make_sb3_vec_env(num_envs: int, **options) -> SB3VecEnv:
    """An SB3 ``VecEnv`` of ``num_envs`` batched arms with the given ScaraRRP-v0 options."""
    return SB3VecEnv(ScaraRRPVectorEnv(num_envs=num_envs, autoreset_mode="same_step", **options))
