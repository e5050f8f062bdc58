"""What numba's first compile costs a process, and what its on-disk cache saves.

    NUMBA_CACHE_DIR=$(mktemp -d) python experiments/scale/compile_cost.py [--agents NAME ...] [--label LABEL]

Runs one paper-disturbed episode, twice, of agents that between them reach every compiled kernel (the
single env's RK4, the fuzzy gain, the nominal torque, the GAP-EKF and GAP-LS steps, the measured step and
its filters) and one trained policy. With an empty cache directory the first episode of each pays the
compile; run it again with the same directory for the cost with every kernel loaded from disk.
``--agents`` and ``--label`` choose fewer (``--label ''`` runs no trained policy).
"""

import argparse
import time

from sarf_gym.evaluation.benchmark import Episode, run_episode, saved_rl_agents

AGENTS = ("pd", "smc-sat", "fuzzy-vsc-nominal", "rbf-fuzzy-vsc", "rbf-fuzzy-vsc-ls", "rbf-fuzzy-vsc-measured")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", nargs="+", default=list(AGENTS))
    parser.add_argument("--label", default="ppo-tracking", help="a trained label (its first seed); '' for none")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    runs = [(name, None) for name in args.agents]
    if args.label:
        runs.append((args.label, str(saved_rl_agents("agents/models", "agents/retired")[args.label][0])))
    for name, model in runs:
        times = []
        for _ in range(2):
            t = time.perf_counter()
            run_episode(Episode(name, model, "paper-disturbed", "reference", 0), False)
            times.append(time.perf_counter() - t)
        print(f"{name}: first episode {times[0]:.1f} s, second {times[1]:.1f} s")
    print(f"all: {time.perf_counter() - started:.1f} s")


if __name__ == "__main__":
    main()
