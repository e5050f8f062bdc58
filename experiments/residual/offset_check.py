"""Does a base undo a constant residual? Worst-joint RMS error after 1 s on paper-disturbed (reference start)
of smc-dob, smc-sat and rbf-fuzzy-vsc-measured (or the agents named) with a constant offset added to
their action: 0, 0.01 and 0.05 of the torque limit (1 and 5 N m on every joint; 0.05 is a residual's whole
range). A base that estimates the disturbance from the torque it commanded itself cancels the offset, and so
any residual on top of it (``docs/tried.md``, "Residual RL").

    python experiments/residual/offset_check.py [AGENT ...]
"""

import sys

import numpy as np

from sarf_gym import agents
from sarf_gym.evaluation.metrics import rms_after
from sarf_gym.evaluation.rollout import make_eval_env


class Offset:
    def __init__(self, base, offset):
        self.base, self.offset, self.telemetry = base, np.float32(offset), {}

    def reset(self, seed=None):
        self.base.reset(seed)

    def act(self, obs, info):
        return np.clip(self.base.act(obs, info) + self.offset, -1.0, 1.0).astype(np.float32)


def worst_error(name: str, offset: float) -> float:
    from sarf_gym.evaluation.rollout import rollout

    env = make_eval_env("paper-disturbed", 0, "reference")
    traj = rollout(env, Offset(agents.make(name, env), offset), 0)
    return float(np.max(rms_after(traj.step_times, traj.error)))


def main(argv=None) -> None:
    for name in (sys.argv[1:] if argv is None else argv) or ("smc-dob", "smc-sat", "rbf-fuzzy-vsc-measured"):
        print(name, {offset: f"{worst_error(name, offset):.3g}" for offset in (0.0, 0.01, 0.05)})


if __name__ == "__main__":
    main()
