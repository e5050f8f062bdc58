"""Why SAC and TD3 learned nothing on today's reward: its scale, measured.

``python -m sarf_gym.evaluation.reward_scale`` runs episodes of the training setup the old labels used
(``paper-disturbed``, random starts, ``ActionRepeat(10)``) under a few controllers and prints, for the
quadratic reward and for the log reward of the tracking formulation, the reward per agent step, the
episode return, and what separates a 0.05 tracker from a 0.01 one per agent step, as a share of the
returns' range: the signal an off-policy critic (no reward normalisation) has to resolve.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import sarf_gym  # noqa: F401
from sarf_gym import agents
from sarf_gym._utils.validation import description
from sarf_gym.rl.wrappers import ActionRepeat

__all__ = ["episode_returns", "precision_gap"]

REWARDS = {"quadratic": {}, "log": {"reward": "log", "reward_weights": {"velocity": 0.0, "torque": 0.0}}}


def episode_returns(controller: str | None, reward: str, seeds=range(4)) -> np.ndarray:
    """Returns (sum of agent-step rewards) of 5 s episodes from random starts, ``controller`` an agent name
    (held 10 ms) or None for zero torque."""
    out = []
    for seed in seeds:
        env = ActionRepeat(gym.make("ScaraRRP-v0", scenario="paper-disturbed", start="random", **REWARDS[reward]), 10)
        obs, info = env.reset(seed=seed)
        agent = agents.make(controller, env) if controller else None
        total, done = 0.0, False
        while not done:
            action = agent.act(obs, info) if agent else np.zeros(3, np.float32)
            obs, r, term, trunc, info = env.step(action)
            total += r
            done = term or trunc
        out.append(total)
    return np.array(out)


def precision_gap(reward: str, coarse: float = 0.05, fine: float = 0.01) -> float:
    """Reward per agent step (10 periods) of a constant error ``fine`` on every joint minus that of ``coarse``."""
    env = gym.make("ScaraRRP-v0", **REWARDS[reward]).unwrapped
    weights = env.config.reward_weights
    sigma = env.config.reward_sigma

    def per_step(e):
        position = 3 * (np.log1p(e / sigma) if reward == "log" else e * e)
        return -10 * weights["position"] * position

    return per_step(fine) - per_step(coarse)


def main(argv=None) -> int:
    argparse.ArgumentParser(description=description(__doc__)).parse_args(argv)
    for reward in REWARDS:
        print(f"{reward} reward (paper-disturbed, random starts, 500 agent steps of 10 ms, 4 seeds)")
        lows, highs = [], []
        for controller in (None, "pd", "smc-sat"):
            returns = episode_returns(controller, reward)
            lows.append(returns.min())
            highs.append(returns.max())
            print(
                f"  {controller or 'zero torque':12s} return {returns.mean():11.4g} (per agent step "
                f"{returns.mean() / 500:9.4g}), range {returns.min():.4g} to {returns.max():.4g}"
            )
        span = max(highs) - min(lows)
        gap = precision_gap(reward)
        print(
            f"  0.05 -> 0.01 rad on every joint gains {gap:.4g} per agent step: {gap / span:.2g} of the returns' "
            f"range ({span:.4g})"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
