"""The cost of observation noise in the batched ScaraRRP-v0, against no noise, in one run.

A thin entry point in a checkout: the benchmark is :mod:`sarf_gym.benchmarks.observation_noise`.
``--help`` lists the flags; the benchmark's public names are importable from here as before.
"""

from sarf_gym.benchmarks.observation_noise import *  # noqa: F403  (the benchmark's public names)
from sarf_gym.benchmarks.observation_noise import main

if __name__ == "__main__":
    main()
