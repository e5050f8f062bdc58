"""The cost of observation noise in the batched ScaraRRP-v0: a step with the ``noisy`` scenario's noise

A thin entry point in a checkout: the benchmark is :mod:`sarf_gym.benchmarks.observation_noise`. ``--help`` lists the flags.
"""

from sarf_gym.benchmarks.observation_noise import main

if __name__ == "__main__":
    main()
