"""Wall time of a 5 s paper episode with a learning agent against 5 s of simulated time.

A thin entry point in a checkout: the benchmark is :mod:`sarf_gym.benchmarks.baseline`.
``--help`` lists the flags; the benchmark's public names are importable from here as before.
"""

from sarf_gym.benchmarks.baseline import *  # noqa: F403  (the benchmark's public names)
from sarf_gym.benchmarks.baseline import main

if __name__ == "__main__":
    main()
