"""Train an SB3 agent on ScaraRRP-v0 with the hyperparameters of ``agents/hyperparams/{algo}.yml``.

    python agents/train.py --algo sac [--scenario paper-disturbed] [--seed 0] [--timesteps 30000]
    python agents/train.py --algo ppo --residual computed-torque     # residual RL on a classical base
    python agents/train.py --algo ppo --hyperparams ppo-tracking --batched --seed 1   # a committed label

A thin entry point: the training is :mod:`sarf_gym.rl.training` (installed as ``sarf-train``), run with this
checkout as its root (models into ``agents/models``, logs into ``agents/logs``). ``--help`` lists the flags.
"""

from __future__ import annotations

import sys
from pathlib import Path

from sarf_gym.rl.training import main

ROOT = Path(__file__).resolve().parents[1]

if __name__ == "__main__":
    sys.exit(main(root=ROOT, prog="python agents/train.py"))
