"""Each agent's compute cost a step: its single-step ``act`` timed on observations recorded from its own
episode, apart from any batch.

    steps, actions = record("smc-dob", None, horizon=1.0)          # a classical agent (model None)
    seconds = act_time("smc-dob", None, steps, repeats=3)          # its act a step, the best of 3 replays
    env_seconds = env_step_time(actions, 1.0, repeats=3)           # the env's step on the same actions

The episode is paper-disturbed from the reference start, seed 0. Replayed in order from a reset, an agent
whose state follows its own actions (a learner, an observer, a hold) sees exactly the episode it made, so
the figure is the cost of its ``act`` in that episode, without a rollout's or a batch's share. A trained
agent is an RL label's seed (``model`` its directory), built as the benchmark builds it. A batched RL
episode's ``compute_time`` is a share of one call for many rows (:mod:`sarf_gym.evaluation.batched_rollout`),
so this is the figure a per-agent compute column takes; ``python benchmarks/bench_act.py`` prints it for
every agent against the env step.
"""

from __future__ import annotations

import time

import numpy as np

from sarf_gym.evaluation.benchmark import Episode, build_agent
from sarf_gym.evaluation.rollout import make_eval_env

__all__ = ["record", "act_time", "env_step_time", "act_times"]


def _episode(name: str, model: str | None, trust_pickle: bool = False) -> Episode:
    return Episode(name, model, "paper-disturbed", "reference", 0, trust_pickle=trust_pickle and model is not None)


def record(name: str, model: str | None, horizon: float, trust_pickle: bool = False):
    """``(steps, actions)`` of one episode of the agent: the ``(obs, info)`` it acted on, and its actions."""
    env = make_eval_env("paper-disturbed", 0, "reference", horizon=horizon)
    agent, _ = build_agent(_episode(name, model, trust_pickle), env)
    obs, info = env.reset(seed=0)
    agent.reset(seed=0)
    steps, actions = [], []
    done = False
    while not done:
        action = agent.act(obs, info)
        steps.append((obs, info))
        actions.append(action)
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    return steps, actions


def act_time(name: str, model: str | None, steps, repeats: int, actions=None, trust_pickle: bool = False) -> float:
    """Seconds a step of the agent's ``act`` over the recorded ``steps`` (best of ``repeats`` replays). With the
    recorded ``actions`` each replayed action is checked against its record (outside the timed call): a
    ValueError if the replay left the episode."""
    env = make_eval_env("paper-disturbed", 0, "reference")
    best = float("inf")
    clock = time.perf_counter
    for _ in range(repeats):
        agent, _ = build_agent(_episode(name, model, trust_pickle), env)
        agent.reset(seed=0)
        total = 0.0
        for k, (obs, info) in enumerate(steps):
            start = clock()
            action = agent.act(obs, info)
            total += clock() - start
            if actions is not None and not np.array_equal(action, actions[k]):
                raise ValueError(f"{name}: the replayed action of step {k} differs from the recorded one")
        best = min(best, total / len(steps))
    return best


def env_step_time(actions, horizon: float, repeats: int) -> float:
    """Seconds a step of ``env.unwrapped.step`` on ``actions`` (best of ``repeats``)."""
    best = float("inf")
    for _ in range(repeats):
        env = make_eval_env("paper-disturbed", 0, "reference", horizon=horizon).unwrapped
        env.reset(seed=0)
        start = time.perf_counter()
        for action in actions:
            env.step(action)
        best = min(best, (time.perf_counter() - start) / len(actions))
    return best


def act_times(agents, horizon: float = 1.0, repeats: int = 3, check: bool = True, trust_pickle: bool = False) -> dict:
    """``{name: seconds a step}`` of :func:`act_time` for ``agents``, pairs ``(name, model)`` (model None for a
    classical agent, else a trained seed's directory), each recorded on its own episode of ``horizon`` s.
    With ``check=False`` an agent whose replay leaves its recorded episode (one that draws from a generator
    of its own that ``reset(seed)`` does not reseed) is timed on the replay all the same. ``trust_pickle``
    loads trained agents saved in SB3's pickled files only (the benchmark's ``--trust-pickle``)."""
    out = {}
    for name, model in agents:
        steps, actions = record(name, model, horizon, trust_pickle)
        out[name] = act_time(name, model, steps, repeats, actions if check else None, trust_pickle)
    return out
