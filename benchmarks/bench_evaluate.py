"""Wall time of the benchmark's default run (``python baselines/evaluate.py``), serial against worker processes.

A thin entry point in a checkout: the benchmark is :mod:`sarf_gym.benchmarks.evaluate`, run with this checkout as its
root. ``--help`` lists the flags.
"""

from pathlib import Path

from sarf_gym.benchmarks.evaluate import main

ROOT = Path(__file__).resolve().parents[1]

if __name__ == "__main__":
    main(root=ROOT)
