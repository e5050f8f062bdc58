"""Raw ``env.unwrapped.step`` rate of ScaraRRP-v0 against gymnasium's Pendulum-v1, in one run.

A thin entry point in a checkout: the benchmark is :mod:`sarf_gym.benchmarks.env_step`.
``--help`` lists the flags; the benchmark's public names are importable from here as before.
"""

from sarf_gym.benchmarks.env_step import *  # noqa: F403  (the benchmark's public names)
from sarf_gym.benchmarks.env_step import main

if __name__ == "__main__":
    main()
