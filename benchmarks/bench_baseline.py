"""Wall time of a 5 s paper episode (env + a learning agent, online learning included) against 5 s of

A thin entry point in a checkout: the benchmark is :mod:`sarf_gym.benchmarks.baseline`. ``--help`` lists the flags.
"""

from sarf_gym.benchmarks.baseline import main

if __name__ == "__main__":
    main()
