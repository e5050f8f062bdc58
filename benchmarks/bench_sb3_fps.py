"""SB3 training FPS on ScaraRRP-v0 (as :mod:`sarf_gym.training` sets it up) next to the same algorithm and

A thin entry point in a checkout: the benchmark is :mod:`sarf_gym.benchmarks.sb3_fps`. ``--help`` lists the flags.
"""

from sarf_gym.benchmarks.sb3_fps import main

if __name__ == "__main__":
    main()
