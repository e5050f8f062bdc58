"""How fast a trained agent reaches the reference: the largest error of each joint in 0.5 s windows of one
episode on paper-disturbed, from the reference start and from rest.

    python experiments/rl/reach_from_rest.py agents/models/LABEL/randomised/seedN [--scenario paper-disturbed]

The RMS error after 1 s of an agent that reaches slowly from rest keeps the end of its reach; this table
shows where the reach ends (``docs/tried.md``, "Reach from rest").
"""

import argparse

import numpy as np

from sarf_gym.evaluation import make_eval_env, rollout
from sarf_gym.rl.sb3_agent import SB3Agent


def windows(path, scenario: str, start: str, width: float = 0.5) -> list[tuple[float, np.ndarray]]:
    """``[(window start, max |e| per joint)]`` over one evaluation episode."""
    env = make_eval_env(scenario, 0, start)
    traj = rollout(env, SB3Agent.load(path, env=env), 0)
    e, t = np.abs(traj.q - traj.q_des), traj.t
    return [(float(t0), e[(t >= t0) & (t < t0 + width)].max(axis=0)) for t0 in np.arange(0, t[-1], width)]


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("path", metavar="DIR")
    parser.add_argument("--scenario", default="paper-disturbed")
    args = parser.parse_args(argv)
    for start in ("reference", "rest"):
        print(start, "max|e| per 0.5 s window, per joint:")
        for t0, worst in windows(args.path, args.scenario, start):
            print(f"  {t0:.1f}", " ".join(f"{v:.1e}" for v in worst))


if __name__ == "__main__":
    main()
