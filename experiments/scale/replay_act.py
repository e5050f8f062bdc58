"""Whether an RL agent's act costs less replayed alone than inside its episode.

    python experiments/scale/replay_act.py [--labels LABEL ...] [--reps 3]

For the first trained seed of four labels on paper-disturbed from the reference start: the mean ``act`` time
of three rollouts (``compute_time``, as the benchmark times it, between env steps), then of three replays of
the same agent, reset, on the episode's recorded observations alone (no env step between calls), with the
check that every replayed action equals the episode's. A batched evaluation that kept an honest per-agent
compute column would have to time such a replay, so its act cost stays whatever the batch saves.
"""

import argparse
import time

import numpy as np

from sarf_gym.evaluation.benchmark import Episode, build_agent, saved_rl_agents
from sarf_gym.evaluation.rollout import make_eval_env, rollout

LABELS = ("ppo-tracking", "ppo-tracking-integral", "sac-tracking", "td3-tracking")


def recorded(env, agent):
    """The episode's observations and the agent's actions on them."""
    observations, actions = [], []
    obs, info = env.reset(seed=0)
    agent.reset(seed=0)
    done = False
    while not done:
        action = agent.act(obs, info)
        observations.append(obs)
        actions.append(action)
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    return observations, actions


def replayed(agent, observations, actions) -> tuple[float, bool]:
    agent.reset(seed=0)
    clock, total, same = time.perf_counter, 0.0, True
    for obs, action in zip(observations, actions):
        start = clock()
        again = agent.act(obs, None)
        total += clock() - start
        same = same and np.array_equal(again, action)
    return 1e6 * total / len(actions), same


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--labels", nargs="+", default=list(LABELS))
    parser.add_argument("--reps", type=int, default=3, help="rollouts and replays timed (the best is printed)")
    args = parser.parse_args(argv)
    models = saved_rl_agents("agents/models", "agents/retired")
    for label in args.labels:
        episode = Episode(label, str(models[label][0]), "paper-disturbed", "reference", 0)
        env = make_eval_env(episode.scenario, episode.seed, episode.start)
        agent, _ = build_agent(episode, env)
        rollout(env, agent, 0)  # torch's and numba's first calls
        observations, actions = recorded(env, agent)
        inside = min(1e6 * rollout(env, agent, 0).compute_time.mean() for _ in range(args.reps))
        replays = [replayed(agent, observations, actions) for _ in range(args.reps)]
        print(
            f"{label}: act {inside:.1f} us a step in its episode, {min(r[0] for r in replays):.1f} replayed; "
            f"replayed actions equal: {all(r[1] for r in replays)}"
        )


if __name__ == "__main__":
    main()
