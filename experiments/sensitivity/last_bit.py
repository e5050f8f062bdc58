"""How far an episode's score moves when only the last bits of a learning agent's arithmetic change.

    python experiments/sensitivity/last_bit.py [--agents rbf-fuzzy-vsc-measured rbf-fuzzy-vsc] [--scenarios ...]
        [--starts reference rest]

Runs each agent on every scenario and start of the benchmark (seed 0) twice: with its networks on the
numba backend (the default) and on the numpy reference, the same arithmetic in another order (they agree
to 1e-10 a step, ``tests/agents/rbf_fuzzy_vsc/test_gap_ekf.py``). Prints the worst-joint RMS error after 1 s of both and their
ratio. Where the ratio is far from 1, the cell's value is decided by rounding, not by the controller: the
closed loop amplifies a 1e-16 difference into another outcome.
"""

import argparse

import numpy as np

from sarf_gym import agents
from sarf_gym.evaluation import EVAL_SCENARIOS, STARTS, episode_metrics, make_eval_env, rollout


def score(agent_name: str, scenario: str, start: str, backend: str) -> float:
    env = make_eval_env(scenario, 0, start)
    traj = rollout(env, agents.make(agent_name, env, backend=backend), 0)
    env.close()
    return float(np.max(episode_metrics(traj)["rms_error_after_1s"]))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", nargs="+", default=["rbf-fuzzy-vsc-measured", "rbf-fuzzy-vsc"])
    parser.add_argument("--scenarios", nargs="+", default=list(EVAL_SCENARIOS))
    parser.add_argument("--starts", nargs="+", default=list(STARTS))
    args = parser.parse_args(argv)
    print(f"{'agent':24s} {'scenario':16s} {'start':9s} {'numba':>10s} {'numpy':>10s} {'ratio':>8s}")
    for agent_name in args.agents:
        for scenario in args.scenarios:
            for start in args.starts:
                a, b = (score(agent_name, scenario, start, backend) for backend in ("numba", "numpy"))
                ratio = max(a, b) / min(a, b) if min(a, b) > 0 else float("inf")
                flag = "  <- decided by rounding" if ratio > 1.1 else ""
                print(f"{agent_name:24s} {scenario:16s} {start:9s} {a:10.3g} {b:10.3g} {ratio:8.2f}{flag}")


if __name__ == "__main__":
    main()
