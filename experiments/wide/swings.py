"""Per case, the share of 10 ms holds at which the torque reverses and the median swing there (N m), from
the reference start, after 1 s:

    python notes/wide/swings.py DIR...
"""
import sys

import numpy as np

from sarf_gym.agents.rl import SB3Agent
from sarf_gym.evaluation import make_eval_env, rollout

for path in sys.argv[1:]:
    for scenario in ("paper-disturbed", "multi-sine", "chirp"):
        env = make_eval_env(scenario, 0, "reference")
        traj = rollout(env, SB3Agent.load(path, env=env), 0)
        tau = np.asarray(traj.torque)
        held = tau[traj.t[: len(tau)] >= 1.0][::10]  # one torque per hold
        inc = np.diff(held, axis=0)
        reverses = np.sign(inc[1:]) != np.sign(inc[:-1])
        swing = np.minimum(np.abs(inc[1:]), np.abs(inc[:-1]))
        medians = [float(np.median(swing[reverses[:, j], j])) if reverses[:, j].any() else 0.0 for j in range(3)]
        print(f"{path} {scenario}: holds reversing {np.round(reverses.mean(axis=0), 2).tolist()}, "
              f"median swing at a reversal {np.round(medians, 3).tolist()} N m")
