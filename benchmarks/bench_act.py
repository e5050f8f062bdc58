"""Each agent's single-step ``act`` on recorded observations, and the RL labels' batched episodes against their
episodes one by one.

A thin entry point in a checkout: the benchmark is :mod:`sarf_gym.benchmarks.act_time`, run with this
checkout as its root (``agents/models``). ``--help`` lists the flags.
"""

from pathlib import Path

from sarf_gym.benchmarks import act_time as _benchmark
from sarf_gym.benchmarks.act_time import *  # noqa: F403  (the benchmark's public names)

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> dict:
    """:func:`sarf_gym.benchmarks.act_time.main` with this checkout as its root."""
    return _benchmark.main(argv, root=ROOT)


if __name__ == "__main__":
    main()
