"""SB3 training FPS on ScaraRRP-v0 against the same algorithm on Pendulum-v1, in one run.

A thin entry point in a checkout: the benchmark is :mod:`sarf_gym.benchmarks.sb3_fps`.
``--help`` lists the flags; the benchmark's public names are importable from here as before.
"""

from sarf_gym.benchmarks.sb3_fps import *  # noqa: F403  (the benchmark's public names)
from sarf_gym.benchmarks.sb3_fps import main

if __name__ == "__main__":
    main()
