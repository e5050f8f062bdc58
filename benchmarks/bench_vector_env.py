"""The batched ScaraRRP-v0 against SyncVectorEnv, and SB3 PPO's FPS on it against DummyVecEnv.

A thin entry point in a checkout: the benchmark is :mod:`sarf_gym.benchmarks.vector_env`.
``--help`` lists the flags; the benchmark's public names are importable from here as before.
"""

from sarf_gym.benchmarks.vector_env import *  # noqa: F403  (the benchmark's public names)
from sarf_gym.benchmarks.vector_env import main

if __name__ == "__main__":
    main()
