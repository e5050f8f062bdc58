"""A label's median on the held-out reference distribution against its paper-disturbed figure.

    python experiments/rl/heldout_median.py LABEL [LABEL ...] [--models DIR] [--references N] [--trained-seeds K]

For each start: the median over every trained seed and the first N (default 20) held-out references of seed 0
(``sarf_gym.tasks.heldout``, 3 s episodes on paper-disturbed, as the battery plays them) of the worst joint's
RMS error after 1 s, beside the median over the trained seeds on paper-disturbed itself (5 s), and their
ratio (the RL aim: at most 1.5 from both starts). The episodes of a label run batched."""

import argparse
from pathlib import Path

import numpy as np

from sarf_gym.evaluation.batched_rollout import run_rl_episodes_batched
from sarf_gym.evaluation.battery import HORIZON
from sarf_gym.evaluation.benchmark import Episode, saved_rl_agents


def worst_errors(jobs) -> np.ndarray:
    results = run_rl_episodes_batched(jobs, keep_trajectory=False)
    return np.array([max(row[6] for row in rows if row[5] == "rms_error_after_1s") for rows, _ in results])


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("labels", nargs="+")
    parser.add_argument("--models", default=str(Path("agents") / "models"))
    parser.add_argument("--references", type=int, default=20)
    parser.add_argument("--trained-seeds", type=int, default=None, help="the first K trained seeds (default: all)")
    args = parser.parse_args(argv)
    agents = saved_rl_agents(args.models)
    for label in args.labels:
        for start in ("reference", "rest"):
            paths = agents[label][: args.trained_seeds]
            held = [
                Episode(label, str(path), "paper-disturbed", start, 0, options=(("horizon", HORIZON),), reference=index)
                for path in paths
                for index in range(args.references)
            ]
            paper = [Episode(label, str(path), "paper-disturbed", start, 0) for path in paths]
            h, p = float(np.median(worst_errors(held))), float(np.median(worst_errors(paper)))
            print(
                f"{label} from {start}: held-out median {h:.3e} over {len(held)} episodes, "
                f"paper-disturbed median {p:.3e} over {len(paper)} seeds, ratio {h / p:.2f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
