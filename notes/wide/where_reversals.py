"""Where a trained agent's torque reverses: per joint, reversals in bins of q2 (multi-sine and chirp, from the reference)."""
import sys
import numpy as np
from sarf_gym.agents.rl import SB3Agent
from sarf_gym.evaluation import make_eval_env, rollout
bins = np.array([-1.5, -0.5, -0.1, 0.3, 0.7, 1.1, 1.5, 2.5])
for path in sys.argv[1:]:
    for scen in ("multi-sine", "chirp"):
        env = make_eval_env(scen, 0, "reference")
        agent = SB3Agent.load(path, env=env)
        tr = rollout(env, agent, 0)
        tau = tr.torque; n = len(tau); t, q2 = tr.t[:n], tr.q[:n, 1]
        keep = t >= 1.0
        inc = np.diff(tau[keep], axis=0); qk = q2[keep][1:]
        out = []
        for j in range(3):
            m = np.abs(inc[:, j]) > 1e-6
            s = np.sign(inc[m, j]); rev = np.zeros(len(inc), bool); idx = np.flatnonzero(m)
            rev[idx[1:][s[1:] != s[:-1]]] = True
            h_rev, _ = np.histogram(qk[rev], bins); h_t, _ = np.histogram(qk, bins)
            out.append(h_rev / np.maximum(h_t, 1) * 1000)
        print(path.split('/')[-3], path[-1], scen, "q2 bins", bins.tolist())
        print("   time share", np.round(np.histogram(qk, bins)[0] / len(qk), 2).tolist())
        for j in range(3): print(f"   joint {j+1} rev/s", np.round(out[j], 1).tolist())
