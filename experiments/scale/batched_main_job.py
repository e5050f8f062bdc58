"""The main job with its RL episodes batched, against the main job as it runs, in one invocation.

    python experiments/scale/batched_main_job.py [--workers N] [--skip-reference] [-- EVALUATE ARGS ...]

Runs ``python baselines/evaluate.py`` (its options after ``--``; the full run by default, without figures
unless given) twice into temporary directories: as it is, and with a runner that sends each RL label's
episodes of a scenario to a worker as one task (:func:`~sarf_gym.evaluation.batched_rollout.run_rl_episodes_batched`,
one batched env), the classical agents' episodes one by one as before. It prints both wall times and
whether their ``metrics.csv`` rows are equal but for the timing metric (``compute_time_per_step_us``: a
batched row's is its share of a batched call). The batched runner is what ``run_episodes`` would do with
the RL episodes grouped; the benchmark itself does not batch yet.
"""

import argparse
import csv
import multiprocessing
import os
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from sarf_gym.evaluation import benchmark, cli
from sarf_gym.evaluation.batched_rollout import episode_units, run_rl_episodes_batched

ROOT = Path(__file__).resolve().parents[2]
TIMING = "compute_time_per_step_us"


def run_unit(tasks):
    """The results of one unit: a classical episode alone, or a label's episodes of one scenario batched."""
    if tasks[0][0].model is None:
        return [benchmark.run_episode(*task) for task in tasks]
    return run_rl_episodes_batched([e for e, _ in tasks], [k for _, k in tasks], benchmark.build_agent)


def batched_runner(tasks, workers: int):
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(["sarf_gym.evaluation.benchmark", "sarf_gym.rl.sb3_agent", "stable_baselines3"])
    with ProcessPoolExecutor(workers, mp_context=context) as pool:
        futures = {pool.submit(run_unit, [tasks[i] for i in unit]): unit for unit in episode_units([e for e, _ in tasks])}
        for future in as_completed(futures):
            yield from zip(futures[future], future.result())


def evaluate(argv, workers: int, batched: bool) -> float:
    original = cli.run_episodes

    def run_episodes(jobs, first_seed, progress=True, workers=workers, runner=None):
        return original(jobs, first_seed, progress=False, workers=workers, runner=lambda t: batched_runner(t, workers))

    if batched:
        cli.run_episodes = run_episodes
    try:
        start = time.perf_counter()
        cli.main([*argv, "--workers", str(workers)], root=ROOT, prog="python baselines/evaluate.py")
        return time.perf_counter() - start
    finally:
        cli.run_episodes = original


def untimed_rows(out: Path) -> list:
    with open(out / "metrics.csv") as f:
        return [row for row in csv.reader(f) if row[5] != TIMING]


def main(argv=None) -> None:
    argv = sys.argv[1:] if argv is None else list(argv)
    extra = argv[argv.index("--") + 1 :] if "--" in argv else []
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--skip-reference", action="store_true", help="run the batched form only")
    parser.add_argument("--reference-first", action="store_true", help="run the main job as it runs first")
    args = parser.parse_args(argv[: argv.index("--")] if "--" in argv else argv)
    extra = extra or ["--no-figures"]
    with tempfile.TemporaryDirectory() as tmp:
        batched_out, reference_out = Path(tmp) / "batched", Path(tmp) / "reference"
        order = [True] if args.skip_reference else [not args.reference_first, args.reference_first]
        walls = {}
        for batched in order:  # the other jobs on the machine change its speed: --reference-first swaps the order
            before = os.getloadavg()[0]
            walls[batched] = evaluate([*extra, "--out", str(batched_out if batched else reference_out)], args.workers, batched)
            name = "RL episodes batched by label and scenario" if batched else "the main job as it runs"
            load = f"load average {before:.1f} before, {os.getloadavg()[0]:.1f} after"
            print(f"{name}, --workers {args.workers}: {walls[batched]:.1f} s ({load})", flush=True)
        if args.skip_reference:
            return
        print(f"ratio as it runs / batched: {walls[False] / walls[True]:.2f}")
        same = untimed_rows(batched_out) == untimed_rows(reference_out)
        print(f"metrics.csv rows equal but for {TIMING}: {same}")


if __name__ == "__main__":
    main()
