"""Where a trained agent's torque reverses: each joint's reversals per second of time spent in bins of q2
(multi-sine and chirp, from the reference start, after 1 s).

    python experiments/wide/where_reversals.py DIR...
"""

import sys

import numpy as np

from sarf_gym.evaluation import make_eval_env, rollout
from sarf_gym.evaluation.metrics import REVERSAL_TOLERANCE, TRANSIENT
from sarf_gym.rl.sb3_agent import SB3Agent

BINS = np.array([-1.5, -0.5, -0.1, 0.3, 0.7, 1.1, 1.5, 2.5])


def reversal_rates(path, scenario):
    """(share of time per q2 bin, reversals per second per joint and bin (3, bins))."""
    env = make_eval_env(scenario, 0, "reference")
    traj = rollout(env, SB3Agent.load(path, env=env), 0)
    tau = np.asarray(traj.torque)
    t, q2 = traj.t[: len(tau)], traj.q[: len(tau), 1]
    keep = t >= TRANSIENT
    inc = np.diff(tau[keep], axis=0)
    q2_inc = q2[keep][1:]
    time_in_bin = np.histogram(q2_inc, BINS)[0]
    rates = []
    for j in range(3):
        moving = np.flatnonzero(np.abs(inc[:, j]) > REVERSAL_TOLERANCE)  # the metric's rule, per q2 bin
        signs = np.sign(inc[moving, j])
        reversing = moving[1:][signs[1:] != signs[:-1]]
        rates.append(np.histogram(q2_inc[reversing], BINS)[0] / np.maximum(time_in_bin, 1) * 1000)
    return time_in_bin / len(q2_inc), np.array(rates)


def main(argv=None) -> None:
    for path in sys.argv[1:] if argv is None else argv:
        for scenario in ("multi-sine", "chirp"):
            share, rates = reversal_rates(path, scenario)
            print(f"{path} {scenario}, q2 bins {BINS.tolist()}")
            print("   time share", np.round(share, 2).tolist())
            for j in range(3):
                print(f"   joint {j + 1} rev/s", np.round(rates[j], 1).tolist())


if __name__ == "__main__":
    main()
