"""Wall time of the benchmark's default run (``python baselines/evaluate.py``), serial against workers.

A thin entry point in a checkout: the benchmark is :mod:`sarf_gym.benchmarks.evaluate`, run with this checkout
as its root. ``--help`` lists the flags; the benchmark's public names are importable from
here as before.
"""

from pathlib import Path

from sarf_gym.benchmarks import evaluate as _benchmark
from sarf_gym.benchmarks.evaluate import *  # noqa: F403  (the benchmark's public names)

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> dict:
    """:func:`sarf_gym.benchmarks.evaluate.main` with this checkout as its root."""
    return _benchmark.main(argv, root=ROOT)


if __name__ == "__main__":
    main()
