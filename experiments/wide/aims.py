"""The RL issue's aims for the pure RL labels, from a results directory's metrics.csv.

    python experiments/wide/aims.py [results/metrics.csv] [LABEL ...]

Per label and case (paper-disturbed from both starts, multi-sine and chirp from the reference): the
worst-joint RMS error after 1 s and the worst-joint torque reversals per second, as the mean over trained
seeds (and evaluation seeds), with each trained seed's figure; then the aims, met or missed. The aims:
<= 1.2e-3 on paper-disturbed from both starts, <= 2.4e-3 on multi-sine and on the chirp, <= 5 reversals
per second on each of these cases.
"""

import collections
import csv
import sys

import numpy as np

CASES = [("paper-disturbed", "reference"), ("paper-disturbed", "rest"), ("multi-sine", "reference"), ("chirp", "reference")]
LIMITS = {"paper-disturbed": 1.2e-3, "multi-sine": 2.4e-3, "chirp": 2.4e-3}
REVERSALS = 5.0


def worst_by_episode(path):
    """{(agent, scenario, start, train_seed, seed, metric): worst joint's value}."""
    worst = {}
    for row in csv.DictReader(open(path)):
        if row["metric"] not in ("rms_error_after_1s", "torque_reversals_per_s"):
            continue
        key = (row["agent"], row["scenario"], row["start"], row["train_seed"], row["seed"], row["metric"])
        worst[key] = max(worst.get(key, -np.inf), float(row["value"]))
    return worst


def case_figures(worst, agent, scenario, start, metric):
    """Per trained seed, the mean over evaluation seeds."""
    by_seed = collections.defaultdict(list)
    for (a, s, st, train_seed, _, m), value in worst.items():
        if (a, s, st, m) == (agent, scenario, start, metric):
            by_seed[int(train_seed)].append(value)
    return {seed: float(np.mean(v)) for seed, v in sorted(by_seed.items())}


def main(argv=None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    path = argv[0] if argv and argv[0].endswith(".csv") else "results/metrics.csv"
    worst = worst_by_episode(path)
    # by default every trained label that is not a residual (the pure RL agents)
    labels = [a for a in argv if not a.endswith(".csv")] or sorted(
        {key[0] for key in worst if key[3] != "" and "residual" not in key[0]}
    )
    for agent in labels:
        print(agent)
        met = []
        for scenario, start in CASES:
            err = case_figures(worst, agent, scenario, start, "rms_error_after_1s")
            rev = case_figures(worst, agent, scenario, start, "torque_reversals_per_s")
            if not err:
                continue
            e, r = np.mean(list(err.values())), np.mean(list(rev.values()))
            met.append((f"{scenario}/{start} error", e <= LIMITS[scenario]))
            met.append((f"{scenario}/{start} reversals", r <= REVERSALS))
            seeds = " ".join(f"{err[s]:.2e}/{rev[s]:.0f}" for s in err)
            print(f"  {scenario:16s} {start:9s} {e:.2e} / {r:5.1f} rev/s   seeds: {seeds}")
        print("  missed: " + (", ".join(name for name, ok in met if not ok) or "none"))


if __name__ == "__main__":
    main()
