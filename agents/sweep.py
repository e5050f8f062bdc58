"""Training sweeps as Ray Tune trials: a grid (algorithm x seed x scenario x label) or an Optuna search.

    python agents/sweep.py grid --algos ppo sac td3 --seeds 0 1 2
    python agents/sweep.py search --algo ppo --trials 16 --timesteps 100000
    python agents/sweep.py grid --algos ppo --address auto          # on a running Ray cluster

A thin entry point: the sweeps are :mod:`sarf_gym.rl.sweep` (installed as ``sarf-sweep``), run with this
checkout as its root (agents into ``agents/models``, sweep state into ``agents/logs/sweeps``). Every trial
runs :func:`sarf_gym.rl.training.train`, as ``agents/train.py`` does. ``--help`` lists the flags.
"""

from __future__ import annotations

import sys
from pathlib import Path

from sarf_gym.rl.sweep import main

ROOT = Path(__file__).resolve().parents[1]

if __name__ == "__main__":
    sys.exit(main(root=ROOT, prog="python agents/sweep.py"))
