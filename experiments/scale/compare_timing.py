"""Per-step compute of two runs of the main job, agent by agent: the median over episodes of the ratio of
their ``compute_time_per_step_us`` (new / old), and of the same check for every non-timing metric.

    python notes/scale/compare_timing.py OLD/metrics.csv NEW/metrics.csv

An agent whose code did not change measures how much slower or faster the machine was; an agent whose code
changed, set beside those, measures the change. The second part counts the non-timing rows that differ.
"""
import collections
import csv
import statistics
import sys


def load(path):
    with open(path, newline="") as f:
        return {(r["agent"], r["scenario"], r["start"], r["seed"], r["joint"], r["metric"], r.get("train_seed", "")):
                float(r["value"]) for r in csv.DictReader(f)}


if len(sys.argv) != 3:
    sys.exit(__doc__)
old, new = load(sys.argv[1]), load(sys.argv[2])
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
for agent, values in sorted(ratios.items(), key=lambda kv: statistics.median(kv[1])):
    print(f"{agent:36s} compute per step new / old: median {statistics.median(values):5.2f} "
          f"({len(values)} episodes)   non-timing rows changed: {changed[agent]}")
print(f"non-timing rows compared {compared}, changed {sum(changed.values())}")
