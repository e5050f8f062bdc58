"""Ray Tune's overhead per trial, measured, and the full RL sweep projected on 1, 8 and 64 machines.

A thin entry point in a checkout: the benchmark is :mod:`sarf_gym.benchmarks.sweep`, run with this checkout
as its root. ``--help`` lists the flags; the benchmark's public names are importable from
here as before.
"""

from pathlib import Path

from sarf_gym.benchmarks import sweep as _benchmark
from sarf_gym.benchmarks.sweep import *  # noqa: F403  (the benchmark's public names)

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> dict:
    """:func:`sarf_gym.benchmarks.sweep.main` with this checkout as its root."""
    return _benchmark.main(argv, root=ROOT)


if __name__ == "__main__":
    main()
