"""Record every classical agent's actions and a digest of its telemetry over five 1.5 s cases:
python notes/scale/act_bits.py OUT.npz (then python notes/scale/cmp_bits.py A.npz B.npz lists the records that
differ between two checkouts)."""
import hashlib
import sys

import numpy as np

from sarf_gym import agents
from sarf_gym.evaluation import make_eval_env

out = {}
for name in agents.names():
    for scenario, start in (("paper-disturbed", "reference"), ("paper-disturbed", "rest"), ("noisy", "reference"),
                            ("payload", "rest"), ("multi-sine", "rest")):
        env = make_eval_env(scenario, 0, start, horizon=1.5, max_episode_steps=1500)
        agent = agents.make(name, env)
        obs, info = env.reset(seed=0)
        agent.reset()
        acts, tel = [], hashlib.sha256()
        done = False
        while not done:
            a = agent.act(obs, info)
            acts.append(np.asarray(a, dtype=np.float32))
            tel.update(repr(sorted((k, repr(v)) for k, v in agent.telemetry.items())).encode())
            obs, _, term, trunc, info = env.step(a)
            done = term or trunc
        out[f"{name}|{scenario}|{start}"] = np.array(acts)
        out[f"{name}|{scenario}|{start}|telemetry"] = np.frombuffer(tel.digest(), dtype=np.uint8)
np.savez(sys.argv[1], **out)
print(len(out), "records")
