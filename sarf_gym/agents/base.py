"""The one agent interface the evaluation runs, for classical controllers and RL policies alike.

An agent is built for one environment (it reads the torque limits, the control period and, if it uses
a model, ``env.unwrapped.nominal_plant``), then::

    agent.reset(seed=None)           # at each episode start
    action = agent.act(obs, info)    # each step: an action of the env's action space

``info`` is what the env returned with ``obs``; only agents marked ``uses_privileged_info`` read
``info["privileged"]`` (simulation-only truth). Agents that need no ``info`` also offer SB3's
``predict(obs, state=None, episode_start=None, deterministic=True) -> (action, state)``.
``agent.telemetry`` holds what the agent exposes about its last step (sliding variables, gains, network
outputs) for the evaluation's figures; it is a dict of floats or small arrays, replaced every step.
"""

from __future__ import annotations

import copy
import math

import numpy as np

__all__ = ["Agent", "split_observation"]

OBS_SIZE = 15


def check_env(env) -> None:
    """Agents drive one ScaraRRP-v0 env (wrapped or not): a ValueError naming what was given otherwise."""
    from sarf_gym.envs.scara_rrp import ScaraRRPEnv

    if not isinstance(getattr(env, "unwrapped", None), ScaraRRPEnv):
        raise ValueError(
            f"agents drive one ScaraRRP-v0 env (gym.make('ScaraRRP-v0', ...), wrapped or not), got {env!r}"
            + (" (a vector env: build the agent on one of its single envs)" if hasattr(env, "num_envs") else "")
        )


def split_observation(obs) -> list[float]:
    """The 15 observation entries as Python floats, after checking shape, type and finiteness."""
    shape = getattr(obs, "shape", None)
    if shape != (OBS_SIZE,):
        raise ValueError(f"observation must have shape ({OBS_SIZE},), got {shape if shape is not None else type(obs).__name__}")
    if not isinstance(obs, np.ndarray) or obs.dtype.kind not in "fiu":
        raise ValueError(
            f"observation must be a numpy array of real numbers, got {type(obs).__name__} of dtype {getattr(obs, 'dtype', None)}"
        )
    values = obs.tolist()
    # one sum per step instead of 15 tests: NaN and inf propagate through it, so a finite sum proves every
    # entry finite (a sum that overflows sends finite entries to the test of each, which passes them)
    if not math.isfinite(sum(values)):
        for i, v in enumerate(values):
            if not math.isfinite(v):
                raise ValueError(f"observation entry {i} is {v}: agents need finite observations")
    return values


class Agent:
    """Base class: subclasses implement :meth:`act` and, if they keep state, :meth:`reset`."""

    #: registry name, set by subclasses
    name = "agent"
    #: True if :meth:`act` reads ``info`` (so :meth:`predict` cannot be offered)
    needs_info = False
    #: True if the agent reads ``info["privileged"]`` (simulation-only ground truth)
    uses_privileged_info = False
    #: False where nothing reads :attr:`telemetry` (a residual's base): an agent may then leave it empty
    records_telemetry = True

    def __init__(self, env):
        check_env(env)
        base = env.unwrapped
        self.action_space = env.action_space
        self.dt = float(base.dt)
        self.torque_limit = tuple(float(v) for v in base.config.torque_limit)
        self._inv_limit = tuple(1.0 / v for v in self.torque_limit)
        self.telemetry: dict = {}

    def reset(self, seed: int | None = None) -> None:
        self.telemetry = {}

    def act(self, obs, info) -> np.ndarray:
        raise NotImplementedError

    def torque_to_action(self, tau1: float, tau2: float, tau3: float) -> np.ndarray:
        """Normalise a torque to the env's action (the env clips to [-1, 1])."""
        lim = self._inv_limit
        return np.array((tau1 * lim[0], tau2 * lim[1], tau3 * lim[2]), dtype=np.float32)

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        """SB3-style prediction; returns ``(action, state)``.

        ``obs`` is one observation ``(15,)`` or a batch ``(n, 15)`` from a VecEnv of n arms (as SB3's
        ``evaluate_policy`` passes it); ``episode_start`` (a bool or ``(n,)`` bools) resets the arms whose
        episode starts. An agent with memory (a sliding surface's s', learned networks) keeps one copy of
        its state per arm: the arms of a batch are independent episodes. ``deterministic`` is taken for
        SB3's signature only: every agent here acts deterministically (a trained policy by its mean action).
        """
        if self.needs_info:
            raise TypeError(f"agent {self.name!r} needs the env's info: call act(obs, info) instead of predict")
        batch = np.asarray(obs)
        if batch.ndim == 1:
            if episode_start is not None and bool(np.any(episode_start)):
                self.reset()
            return self.act(obs, None), state
        if batch.ndim != 2 or batch.shape[1] != OBS_SIZE:
            raise ValueError(f"observation must have shape ({OBS_SIZE},) or (n, {OBS_SIZE}), got {batch.shape}")
        starts = np.broadcast_to(np.asarray(False if episode_start is None else episode_start, dtype=bool), batch.shape[:1])
        arms = self._arm_copies(batch.shape[0])
        actions = np.empty((batch.shape[0], 3), dtype=np.float32)
        for i, arm in enumerate(arms):
            if starts[i]:
                arm.reset()
            actions[i] = arm.act(batch[i], None)
        return actions, state

    def _arm_copies(self, n: int) -> list:
        """This agent for arm 0 and fresh copies of it for arms 1..n-1 (made once per batch size)."""
        copies = getattr(self, "_batch_arms", None)
        if copies is None or len(copies) != n:
            self._batch_arms = None  # the arms of another batch size are not copied into the new ones
            copies = [self] + [copy.deepcopy(self) for _ in range(n - 1)]
            for arm in copies[1:]:
                arm._batch_arms = None
                arm.reset()
            self._batch_arms = copies
        return copies

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name!r}>"
