"""The training sweep's cost: a trial's overhead under Ray Tune, measured here, and the full RL sweep's wall

A thin entry point in a checkout: the benchmark is :mod:`sarf_gym.benchmarks.sweep`, run with this checkout as its
root. ``--help`` lists the flags.
"""

from pathlib import Path

from sarf_gym.benchmarks.sweep import main

ROOT = Path(__file__).resolve().parents[1]

if __name__ == "__main__":
    main(root=ROOT)
