"""Score residual agents and their bases with the benchmark's own episode code (run_episode: the evaluation
env, rollout and metrics of ``python baselines/evaluate.py``): worst-joint RMS error after 1 s and torque
reversals per second, per scenario and start, one line per trained seed.

    python experiments/residual/probe.py --agents smc-dob agents/models/ppo-residual-smc-dob/randomised/seed0 \
        [--scenarios paper-disturbed] [--starts reference rest]

An argument that is a directory is a trained agent (its label from metadata.json), otherwise a registered agent.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from sarf_gym.evaluation.benchmark import Episode, run_episode


def worst(rows, metric: str) -> float:
    return max(value for _a, _s, _st, _seed, _j, m, value, _ts in rows if m == metric)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--agents", nargs="+", required=True)
    parser.add_argument("--scenarios", nargs="+", default=["paper-disturbed"])
    parser.add_argument("--starts", nargs="+", default=["reference", "rest"])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    print("| agent | train seed | scenario | start | RMS e after 1 s | reversals [/s] | act [us/step] |")
    print("|---|---|---|---|---:|---:|---:|")
    for name in args.agents:
        path = Path(name)
        if path.is_dir():
            label, model = json.loads((path / "metadata.json").read_text())["label"], str(path)
        else:
            label, model = name, None
        for scenario in args.scenarios:
            for start in args.starts:
                rows, _ = run_episode(Episode(label, model, scenario, start, args.seed), keep_trajectory=False)
                err, rev = worst(rows, "rms_error_after_1s"), worst(rows, "torque_reversals_per_s")
                act_us, seed = worst(rows, "compute_time_per_step_us"), rows[0][7] or "-"
                print(f"| {label} | {seed} | {scenario} | {start} | {err:.3g} | {rev:.3g} | {act_us:.3g} |", flush=True)


if __name__ == "__main__":
    main()
