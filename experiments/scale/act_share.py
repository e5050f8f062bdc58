"""How much of the main job's episode time is the agents' own ``act`` calls, from a results directory.

    python experiments/scale/act_share.py [results/metrics.csv]

Each episode's ``compute_time_per_step_us`` is the mean wall time of its ``act`` calls; times its steps
(``rms_error``'s window: every step of the 5 s horizon at 1 kHz, 5000, unless it ended early) it is that
episode's act time. Summed by agent and in all, as core-seconds, to set beside the run's episode time x
workers (the rest is the env step, the rollout's recording and the metrics).
"""

import argparse
import collections
import csv

STEPS = 5000  # the evaluation episodes' length (5 s at 1 kHz); a diverged episode has fewer, counted as these


def act_seconds(path) -> tuple[dict[str, float], collections.Counter]:
    """(core-seconds of act per agent, episodes per agent)."""
    act = collections.defaultdict(float)
    episodes = collections.Counter()
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            if row["metric"] == "compute_time_per_step_us" and row["joint"] == "1":
                act[row["agent"]] += float(row["value"]) * 1e-6 * STEPS
                episodes[row["agent"]] += 1
    return dict(act), episodes


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("metrics", nargs="?", default="results/metrics.csv")
    args = parser.parse_args(argv)
    act, episodes = act_seconds(args.metrics)
    total = sum(act.values())
    for agent, seconds in sorted(act.items(), key=lambda kv: -kv[1]):
        print(f"{agent:36s} {episodes[agent]:5d} episodes  {seconds:7.1f} core-s of act  ({seconds / total:5.1%})")
    print(f"{'all':36s} {sum(episodes.values()):5d} episodes  {total:7.1f} core-s of act")


if __name__ == "__main__":
    main()
