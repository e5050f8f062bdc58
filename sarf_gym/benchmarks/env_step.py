"""Raw ``env.unwrapped.step`` rate of ScaraRRP-v0 against gymnasium's Pendulum-v1, measured in one run.

    python -m sarf_gym.benchmarks.env_step [--steps 20000] [--repeats 7]     # or: python benchmarks/bench_env_step.py

Both envs are stepped with a fixed zero action (``action_space.sample()`` costs twice a Pendulum step and
would swamp the figure), in alternating blocks so that a busy neighbour slows both alike; the medians and
their ratio are printed. Absolute rates drift 1.5-2x between runs on a shared machine; the ratio is the
figure to compare.
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np

import sarf_gym  # noqa: F401  (registers ScaraRRP-v0)
from sarf_gym._utils.validation import description, int_argument

__all__ = ["steps_per_second", "main"]


def steps_per_second(env, action, n_steps: int) -> float:
    env.reset(seed=0)
    step = env.step
    t0 = time.perf_counter()
    for _ in range(n_steps):
        _, _, terminated, truncated, _ = step(action)
        if terminated or truncated:
            env.reset()
    return n_steps / (time.perf_counter() - t0)


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=description(__doc__))
    parser.add_argument("--steps", type=int_argument(1), default=20000, help="steps per timed block, >= 1")
    parser.add_argument("--repeats", type=int_argument(1), default=7, help="timed blocks per env (median reported), >= 1")
    args = parser.parse_args(argv)

    scara = gym.make("ScaraRRP-v0").unwrapped
    pendulum = gym.make("Pendulum-v1").unwrapped
    a_scara = np.zeros(3, dtype=np.float32)
    a_pend = np.zeros(1, dtype=np.float32)
    rates = {"ScaraRRP-v0": [], "Pendulum-v1": []}
    steps_per_second(scara, a_scara, min(args.steps, 1000))  # warm-up
    steps_per_second(pendulum, a_pend, min(args.steps, 1000))
    for _ in range(args.repeats):
        rates["ScaraRRP-v0"].append(steps_per_second(scara, a_scara, args.steps))
        rates["Pendulum-v1"].append(steps_per_second(pendulum, a_pend, args.steps))
    med = {k: statistics.median(v) for k, v in rates.items()}
    ratio = med["ScaraRRP-v0"] / med["Pendulum-v1"]
    print(f"{'env':<14} {'steps/s (median)':>17} {'us/step':>9}")
    for name, rate in med.items():
        print(f"{name:<14} {rate:>17,.0f} {1e6 / rate:>9.2f}")
    print(f"ratio ScaraRRP-v0 / Pendulum-v1 = {ratio:.2f}  (aim: >= 1.0)")
    return {"scara": med["ScaraRRP-v0"], "pendulum": med["Pendulum-v1"], "ratio": ratio}


if __name__ == "__main__":
    main()
