"""max |e| per joint in 0.5 s windows of one trained agent on paper-disturbed, from both starts:
python notes/integral/reach_from_rest.py agents/models/LABEL/randomised/seedN"""
import sys

import numpy as np

from sarf_gym.agents.rl import SB3Agent
from sarf_gym.evaluation import make_eval_env, rollout

path = sys.argv[1]
for start in ("reference", "rest"):
    env = make_eval_env("paper-disturbed", 0, start)
    agent = SB3Agent.load(path, env=env)
    tr = rollout(env, agent, 0)
    e = tr.q - tr.q_des
    t = tr.t
    print(start, "max|e| per 0.5 s window, per joint:")
    for t0 in np.arange(0, 5, 0.5):
        m = (t >= t0) & (t < t0 + 0.5)
        print(f"  {t0:.1f}", " ".join(f"{v:.1e}" for v in np.abs(e[m]).max(axis=0)))
