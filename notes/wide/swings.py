"""Per case, the share of 10 ms holds at which the torque reverses and the median swing there (N m), from the reference start:
    python notes/wide/swings.py DIR..."""
import sys
import numpy as np
from sarf_gym.agents.rl import SB3Agent
from sarf_gym.evaluation import make_eval_env, rollout
for path in sys.argv[1:]:
    for scen in ("paper-disturbed", "multi-sine", "chirp"):
        env = make_eval_env(scen, 0, "reference")
        agent = SB3Agent.load(path, env=env)
        tr = rollout(env, agent, 0)
        tau = tr.torque; n = len(tau); t = tr.t[:n]
        x = tau[t >= 1.0]
        a = x[::10]  # one per hold
        inc = np.diff(a, axis=0)
        rev = np.sign(inc[1:]) != np.sign(inc[:-1])
        swing = np.minimum(np.abs(inc[1:]), np.abs(inc[:-1]))
        print(path.split('/')[-3], path[-1], scen, "holds reversing", np.round(rev.mean(axis=0), 2).tolist(),
              "median swing at reversal (N m)", [float(np.round(np.median(swing[rev[:, j], j]), 3)) if rev[:, j].any() else 0 for j in range(3)],
              "torque std", np.round(x.std(axis=0), 1).tolist())
