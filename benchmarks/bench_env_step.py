"""Raw ``env.unwrapped.step`` rate of ScaraRRP-v0 against gymnasium's Pendulum-v1, measured in one run.

A thin entry point in a checkout: the benchmark is :mod:`sarf_gym.benchmarks.env_step`. ``--help`` lists the flags.
"""

from sarf_gym.benchmarks.env_step import main

if __name__ == "__main__":
    main()
