"""The training sweep's cost: a trial's overhead under Ray Tune, measured here, and the full RL sweep's wall
time projected on 1, 8 and 64 machines from the per-trial costs of the committed agents.

    python -m sarf_gym.benchmarks.sweep               # runs a 2-trial sweep in a loopback-only network namespace
    python -m sarf_gym.benchmarks.sweep --no-measure  # the projection alone, with the last measured overhead

Run in a checkout (or with ``root`` a directory holding ``agents/models``): the committed agents' costs are
read from there. Measured: a 2-trial PPO grid (``sarf-sweep grid``, run as ``python -m sarf_gym.rl.sweep`` in a
temporary directory; the YAML's hyperparameters, ``--timesteps`` agent steps, one checkpoint) on a local Ray
of 2 CPUs, started as the tests do (``unshare -n``, 127.0.0.1; needs root). A trial's overhead is Tune's
``time_total_s`` minus the training's own ``wall_time_s`` (worker start, imports, checkpoints, the final
scoring episode); the driver's is its wall time minus the longest trial (Ray start, Tune's set-up and
teardown).

Projected: the sweep of the issue, every trained label of ``agents/models`` x 10 seeds x 6 scenarios,
one trial per core on machines like this one (2 cores), longest trials first (LPT). Assumptions:
a trial costs what the committed agents' ``metadata.json`` say (trained on paper-disturbed; other
scenarios cost the same per step), corrected to one core each (:data:`CONCURRENCY`: how many trainings
shared this 2-core machine, from the README's budget table); machines are identical and do not slow
each other (storage is shared and its traffic, a few MB per checkpoint, is neglected); no trial fails.
"""

from __future__ import annotations

import argparse
import heapq
import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from sarf_gym._utils.validation import description, distinct, int_argument

__all__ = [
    "SEEDS",
    "SCENARIOS",
    "CORES",
    "CONCURRENCY",
    "LAST_MEASURED",
    "per_trial_costs",
    "makespan",
    "measure_overhead",
    "main",
]

SEEDS, SCENARIOS, CORES = 10, 6, 2
#: Trainings run at once on this 2-core machine when the committed agents were trained (README, "What each
#: trained agent took"): each had min(1, 2 / n) of a core, so a trial on a core of its own takes that share.
#: A label not listed had a core of its own (2 at a time).
CONCURRENCY = {"td3-tracking": 3, "ppo-residual-fuzzy-vsc-nominal-kd": 3}
#: Used with --no-measure: the overheads of the last measured run (update after running it).
LAST_MEASURED = {"trial_overhead_s": 6.5, "driver_overhead_s": 14.1}  # 2026-12-16, 20 k-step trials


def per_trial_costs(root: Path | None = None) -> dict[str, float]:
    """Seconds of one core per trial, by label: the mean wall time of its committed seeds under ``root`` (the
    current directory by default)."""
    costs = {}
    models = (Path.cwd() if root is None else Path(root)) / "agents" / "models"
    if not models.is_dir():
        raise SystemExit(f"{models} is not a directory: the projection needs the committed agents (run in a checkout)")
    for label_dir in sorted(models.iterdir()):
        walls = [json.loads(p.read_text())["wall_time_s"] for p in label_dir.glob("*/seed*/metadata.json")]
        if walls:
            share = min(1.0, CORES / CONCURRENCY.get(label_dir.name, CORES))
            costs[label_dir.name] = share * sum(walls) / len(walls)
    return costs


def makespan(durations: list[float], slots: int) -> float:
    """Longest-processing-time-first schedule of ``durations`` on ``slots`` identical slots."""
    loads = [0.0] * slots
    heapq.heapify(loads)
    for d in sorted(durations, reverse=True):
        heapq.heappush(loads, heapq.heappop(loads) + d)
    return max(loads)


def measure_overhead(timesteps: int) -> dict:
    if shutil.which("unshare") is None:
        raise SystemExit("unshare is not installed: Ray runs only in a loopback-only network namespace here")
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        sweep = [
            sys.executable,
            "-m",
            "sarf_gym.rl.sweep",
            "grid",
            "--algos",
            "ppo",
            "--seeds",
            "0",
            "1",
            "--timesteps",
            str(timesteps),
            "--checkpoint-freq",
            str(timesteps // 2),
            "--eval-freq",
            "1000000000",
            "--cpus",
            "2",
            "--name",
            "bench",
            "--storage",
            f"{tmp}/storage",
            "--out",
            f"{tmp}/models",
        ]
        env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_")} | {"RAY_USAGE_STATS_ENABLED": "0"}
        started = time.perf_counter()
        subprocess.run(
            ["unshare", "-n", "sh", "-c", "ip link set lo up && exec " + shlex.join(sweep)],
            check=True,
            env=env,
            cwd=tmp,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        driver = time.perf_counter() - started
        summary = json.loads(Path(f"{tmp}/models/sweeps/bench.json").read_text())
        trials = []
        for trial in summary["trials"]:
            last = Path(trial["path"], "result.json").read_text().splitlines()[-1]
            trials.append((json.loads(last)["time_total_s"], trial["wall_time_s"]))
    return {
        "timesteps": timesteps,
        "driver_wall_s": driver,
        "trials": trials,
        "trial_overhead_s": sum(total - wall for total, wall in trials) / len(trials),
        "driver_overhead_s": driver - max(total for total, _ in trials),
    }


def main(argv=None, *, root: Path | str | None = None) -> dict:
    """Measure (unless ``--no-measure``) and project; ``root`` holds ``agents/models`` (default: the current
    directory)."""
    root = Path.cwd() if root is None else Path(root)
    parser = argparse.ArgumentParser(description=description(__doc__))
    parser.add_argument(
        "--timesteps",
        type=int_argument(2),
        default=20_000,
        help="agent steps of each measured trial, >= 2 (one checkpoint halfway)",
    )
    parser.add_argument("--no-measure", action="store_true", help="skip the measured sweep")
    parser.add_argument(
        "--machines",
        nargs="+",
        type=int_argument(1),
        default=[1, 8, 64],
        help="machine counts to project on, each >= 1 and once; the first is the reference",
    )
    args = parser.parse_args(argv)
    try:
        distinct("--machines", args.machines)
    except ValueError as exc:
        parser.error(str(exc))
    measured = LAST_MEASURED if args.no_measure else measure_overhead(args.timesteps)
    if not args.no_measure:
        print(
            f"2-trial PPO grid of {args.timesteps} agent steps on a local Ray (2 CPUs): driver {measured['driver_wall_s']:.1f} s"
        )
        for total, wall in measured["trials"]:
            print(f"  trial: {total:.1f} s in Tune, of which training {wall:.1f} s")
        print(f"  overhead per trial {measured['trial_overhead_s']:.1f} s, per sweep {measured['driver_overhead_s']:.1f} s")
    costs = per_trial_costs(root)
    durations = [cost + measured["trial_overhead_s"] for cost in costs.values() for _ in range(SEEDS * SCENARIOS)]
    print(
        f"full RL sweep: {len(costs)} labels x {SEEDS} seeds x {SCENARIOS} scenarios = {len(durations)} trials; "
        "core-minutes per trial: " + ", ".join(f"{k} {v / 60:.1f}" for k, v in costs.items())
    )
    print(f"total {sum(durations) / 3600:.1f} core-hours; one trial per core, {CORES} cores per machine")
    print("| machines | cores | wall time | speed-up |")
    print("|---:|---:|---:|---:|")
    rows = {}
    for machines in args.machines:
        wall = makespan(durations, machines * CORES) + measured["driver_overhead_s"]
        rows[machines] = wall
        shown = f"{wall / 3600:.1f} h" if wall >= 7200 else f"{wall / 60:.0f} min"
        print(f"| {machines} | {machines * CORES} | {shown} | {rows[args.machines[0]] / wall:.1f} |")
    longest = max(durations)
    print(f"(no machine count can beat the longest trial, {longest / 60:.0f} min)")
    return {"measured": measured, "costs": costs, "walls": rows}


if __name__ == "__main__":
    main()
