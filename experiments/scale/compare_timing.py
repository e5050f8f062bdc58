"""Per-step compute of two runs of the main job, agent by agent: the median over episodes of the ratio of
their ``compute_time_per_step_us`` (new / old), and of the same check for every non-timing metric.

    python experiments/scale/compare_timing.py OLD/metrics.csv NEW/metrics.csv

An agent whose code did not change measures how much slower or faster the machine was; an agent whose code
changed, set beside those, measures the change. The second part counts the non-timing rows that differ: every
speed-up in ``docs/tried.md`` ("Scale and speed") left them all equal.
"""

import argparse
import collections
import csv
import statistics


def load(path) -> dict[tuple, float]:
    with open(path, newline="") as f:
        return {
            (r["agent"], r["scenario"], r["start"], r["seed"], r["joint"], r["metric"], r.get("train_seed", "")): float(
                r["value"]
            )
            for r in csv.DictReader(f)
        }


def compare(old: dict, new: dict) -> tuple[dict[str, list[float]], collections.Counter, int]:
    """(compute ratios new / old per agent, non-timing rows changed per agent, non-timing rows compared)."""
    ratios, changed, compared = collections.defaultdict(list), collections.Counter(), 0
    for key, value in old.items():
        if key not in new:
            continue
        if key[5] == "compute_time_per_step_us":
            if key[4] == "1":
                ratios[key[0]].append(new[key] / value)
            continue
        compared += 1
        if new[key] != value and not (value != value and new[key] != new[key]):  # NaN == NaN here
            changed[key[0]] += 1
    return dict(ratios), changed, compared


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", metavar="OLD/metrics.csv")
    parser.add_argument("new", metavar="NEW/metrics.csv")
    args = parser.parse_args(argv)
    ratios, changed, compared = compare(load(args.old), load(args.new))
    for agent, values in sorted(ratios.items(), key=lambda kv: statistics.median(kv[1])):
        print(
            f"{agent:36s} compute per step new / old: median {statistics.median(values):5.2f} "
            f"({len(values)} episodes)   non-timing rows changed: {changed[agent]}"
        )
    print(f"non-timing rows compared {compared}, changed {sum(changed.values())}")


if __name__ == "__main__":
    main()
