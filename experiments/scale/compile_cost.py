"""What numba's first compile costs a process: NUMBA_CACHE_DIR=$(mktemp -d) python notes/scale/compile_cost.py

Runs one paper-disturbed episode, twice, of agents that between them reach every compiled kernel (the
single env's RK4, the fuzzy gain, the nominal torque, the GAP-EKF and GAP-LS steps, the measured step and
its filters) and one trained policy. With an empty cache directory the first episode of each pays the
compile; run it again with the same directory for the cost with every kernel loaded from disk.
"""
import time

from sarf_gym.evaluation.benchmark import Episode, run_episode, saved_rl_agents

AGENTS = ("pd", "smc-sat", "fuzzy-vsc-nominal", "rbf-fuzzy-vsc", "rbf-fuzzy-vsc-ls", "rbf-fuzzy-vsc-measured")


def main() -> None:
    started = time.perf_counter()
    models = saved_rl_agents("agents/models")
    runs = [(name, None) for name in AGENTS] + [("ppo-tracking", str(models["ppo-tracking"][0]))]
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
