"""Where an agent's ``act`` spends its time: one paper-disturbed episode profiled.

    python experiments/scale/act_profile.py NAME [MODEL_DIR] [--top 25]

NAME a classical agent, or an RL label with MODEL_DIR one of its trained seeds (e.g.
agents/retired/ppo-residual-rbf-fuzzy-vsc-measured/randomised/seed0). Prints the mean act time of two
unprofiled episodes (after a warm-up one), then cProfile's top functions by own time over a third."""

import argparse
import cProfile
import pstats
import time

from sarf_gym.evaluation.benchmark import Episode, build_agent
from sarf_gym.evaluation.rollout import make_eval_env


def episode(env, agent) -> float:
    obs, info = env.reset(seed=0)
    agent.reset()
    total, steps, done = 0.0, 0, False
    while not done:
        started = time.perf_counter()
        action = agent.act(obs, info)
        total += time.perf_counter() - started
        steps += 1
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    return 1e6 * total / steps


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("name")
    parser.add_argument("model", nargs="?", default=None, metavar="MODEL_DIR")
    parser.add_argument("--top", type=int, default=25, help="functions printed")
    args = parser.parse_args(argv)
    name, model = args.name, args.model
    env = make_eval_env("paper-disturbed", 0, "reference")
    agent, _ = build_agent(Episode(name, model, "paper-disturbed", "reference", 0), env)
    episode(env, agent)  # numba's first calls, torch's warm-up
    print(f"{name}: act {episode(env, agent):.1f} and {episode(env, agent):.1f} us a step")
    profile = cProfile.Profile()
    profile.runcall(episode, env, agent)
    pstats.Stats(profile).sort_stats("tottime").print_stats(args.top)


if __name__ == "__main__":
    main()
