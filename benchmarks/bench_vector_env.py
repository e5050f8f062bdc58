"""The batched ScaraRRP-v0 (both backends) against SyncVectorEnv of single envs, and SB3 PPO's training

A thin entry point in a checkout: the benchmark is :mod:`sarf_gym.benchmarks.vector_env`. ``--help`` lists the flags.
"""

from sarf_gym.benchmarks.vector_env import main

if __name__ == "__main__":
    main()
