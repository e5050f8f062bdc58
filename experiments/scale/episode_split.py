"""Each label's episode split into its act and the rest, alone.

    python experiments/scale/episode_split.py [--agents NAME ...] [--labels LABEL ...]

For every registered classical agent and the first trained seed of every RL label, the best of two
paper-disturbed and of two noisy episodes from the reference start (env built, agent built, rollout and
metrics, as ``run_episode``), then an estimate of the label's share of the main job: 20 episodes of a
classical agent, 100 of an RL label (five trained seeds), weighted 0.7 / 0.3 (the run's 14 of 20 runs
on deterministic scenarios, 6 noisy). An estimate for one process on an idle core: the run's own split is
``act_share.py``'s. ``--agents`` and ``--labels`` choose fewer (``--labels`` alone: no classical agent).
"""

import argparse
import time

from sarf_gym import agents as registry
from sarf_gym.evaluation.benchmark import Episode, build_agent, saved_rl_agents
from sarf_gym.evaluation.metrics import episode_metrics
from sarf_gym.evaluation.rollout import make_eval_env, rollout


def best_episode(name, model, scenario) -> tuple[float, float]:
    """(wall, act) seconds of the faster of two episodes."""
    best = None
    for _ in range(2):
        started = time.perf_counter()
        env = make_eval_env(scenario, 0, "reference")
        agent, _ = build_agent(Episode(name, model, scenario, "reference", 0), env)
        traj = rollout(env, agent, 0)
        episode_metrics(traj)
        wall = time.perf_counter() - started
        if best is None or wall < best[0]:
            best = (wall, float(traj.compute_time.sum()))
    return best


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", nargs="*", default=None, help="classical agents (default: every registered one)")
    parser.add_argument("--labels", nargs="*", default=None, help="RL labels (default: every committed one)")
    args = parser.parse_args(argv)
    saved = saved_rl_agents("agents/models", "agents/retired")
    chosen = args.agents is not None or args.labels is not None
    labels = [(name, None) for name in (args.agents or [] if chosen else registry.names())]
    labels += [(label, str(saved[label][0])) for label in (args.labels or [] if chosen else saved)]
    total = act_total = 0.0
    for name, model in labels:
        (w1, a1), (w2, a2) = best_episode(name, model, "paper-disturbed"), best_episode(name, model, "noisy")
        count = 20 if model is None else 100
        wall, act = count * (0.7 * w1 + 0.3 * w2), count * (0.7 * a1 + 0.3 * a2)
        total, act_total = total + wall, act_total + act
        print(
            f"{name:36s} paper-disturbed {1e3 * w1:4.0f} ms (act {1e3 * a1:3.0f}), noisy {1e3 * w2:4.0f} ms "
            f"(act {1e3 * a2:3.0f}); in the run about {wall:5.1f} core-s, act {act:4.1f}, the rest {wall - act:4.1f}"
        )
    print(f"all: about {total:.0f} core-s, act {act_total:.0f}, the rest {total - act_total:.0f}")


if __name__ == "__main__":
    main()
