"""How large a trained agent's torque swings are where it chatters: per case, the share of its 10 ms holds at
which the torque reverses and the median swing at a reversal (N m), from the reference start, after 1 s.

    python experiments/wide/swings.py DIR... [--scenarios paper-disturbed multi-sine chirp]
"""

import argparse

import numpy as np

from sarf_gym.evaluation import make_eval_env, rollout
from sarf_gym.rl.sb3_agent import SB3Agent


def swings(path, scenario: str) -> tuple[np.ndarray, list[float]]:
    """(share of holds reversing per joint, median swing at a reversal per joint in N m)."""
    env = make_eval_env(scenario, 0, "reference")
    traj = rollout(env, SB3Agent.load(path, env=env), 0)
    tau = np.asarray(traj.torque)
    held = tau[traj.t[: len(tau)] >= 1.0][::10]  # one torque per hold
    inc = np.diff(held, axis=0)
    reverses = np.sign(inc[1:]) != np.sign(inc[:-1])
    swing = np.minimum(np.abs(inc[1:]), np.abs(inc[:-1]))
    medians = [float(np.median(swing[reverses[:, j], j])) if reverses[:, j].any() else 0.0 for j in range(3)]
    return reverses.mean(axis=0), medians


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("paths", nargs="+", metavar="DIR")
    parser.add_argument("--scenarios", nargs="+", default=["paper-disturbed", "multi-sine", "chirp"])
    args = parser.parse_args(argv)
    for path in args.paths:
        for scenario in args.scenarios:
            share, medians = swings(path, scenario)
            print(
                f"{path} {scenario}: holds reversing {np.round(share, 2).tolist()}, "
                f"median swing at a reversal {np.round(medians, 3).tolist()} N m"
            )


if __name__ == "__main__":
    main()
